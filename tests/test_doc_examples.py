"""The examples in module docstrings run."""

import doctest

import pytest

import fosmc.fractional
import fosmc.models.compiled
import fosmc.realtime


@pytest.mark.parametrize("module", [fosmc.fractional, fosmc.models.compiled, fosmc.realtime],
                         ids=lambda m: m.__name__)
def test_docstring_examples(module):
    result = doctest.testmod(module)
    assert result.attempted > 0 and result.failed == 0
