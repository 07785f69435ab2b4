"""Compiling ahead and saying so: the first compile inside announce_compiles prints one line;
`fosmc warmup` compiles what the runs need, with progress, and `fosmc run` stays quiet once the
kernels are cached."""

import io

from click.testing import CliRunner
from numba import njit

from fosmc.cli import main
from fosmc.warmup import COMPILE_NOTE, announce_compiles, tasks


def test_the_first_compile_is_announced_once():
    stream = io.StringIO()

    @njit(cache=False)
    def first_kernel_of_this_test(x):
        return x + 1.0

    @njit(cache=False)
    def second_kernel_of_this_test(x):
        return x * 2.0

    with announce_compiles(stream):
        assert first_kernel_of_this_test(1.0) == 2.0
        assert second_kernel_of_this_test(1.0) == 2.0
    assert stream.getvalue() == COMPILE_NOTE.format(name="first_kernel_of_this_test") + "\n"
    first_kernel_of_this_test.py_func(1.0)  # outside the block: nothing more is printed
    assert stream.getvalue().count("\n") == 1


def test_warmup_compiles_what_runs_need_and_a_cached_run_is_quiet(tmp_path):
    res = CliRunner().invoke(main, ["warmup"])
    assert res.exit_code == 0, res.output
    assert "2 kernel sets ready" in res.output
    res = CliRunner().invoke(main, ["run", "paper", "--set", "sim.t_final=0.01", "--no-plots", "--out",
                                    str(tmp_path / "run")])
    assert res.exit_code == 0, res.output
    assert "compiling" not in res.output  # the kernels are cached: no note


def test_warmup_all_covers_every_builtin_law_and_both_engines():
    from fosmc.controllers.registry import BUILTIN

    labels = [t.label for t in tasks(all_laws=True)]
    assert all(any(label.startswith(kind) or kind in label for label in labels) for kind in BUILTIN)
    assert any(t.engine == "python" for t in tasks(all_laws=True))
    assert any(t.realtime for t in tasks(all_laws=True))
    assert len(tasks()) == 2
    res = CliRunner().invoke(main, ["warmup", "--help"])
    assert "fosmc warmup --all" in res.output
