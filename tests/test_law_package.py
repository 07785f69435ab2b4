"""A law written the way the built-in ones are, in a package of its own, registered with one line:
tune, compare, the cache guard, the config error message and the docs table all find it, and no
file outside its package changes."""

import hashlib
import sys
import textwrap
from pathlib import Path

import numpy as np
import pytest

import fosmc
from fosmc import _cache_guard
from fosmc.config import load_config
from fosmc.controllers import registry

LAW = '''
"""Computed torque with a PD on the error, written as a built-in law is."""
from dataclasses import dataclass

from fosmc._lazy import lazy_module
from fosmc.controllers.classic import ClassicLaw
from fosmc.controllers.gains import check_range
from fosmc.slots import field_slots

K = lazy_module("fosmc.controllers.blocks")
C = lazy_module("fosmc.controllers.classic_blocks")


@dataclass(frozen=True)
class PDGains:
    kp: float = 3600.0
    kd: float = 120.0

    def __post_init__(self):
        check_range("kp", self.kp, 0.0)
        check_range("kd", self.kd, 0.0)


PDSlot = field_slots(PDGains)


def pd_step(P, L, S, X):
    n = L[0]
    io = K.io(X, n)
    cb = C.classic_blocks(P, L, S)
    g, a = cb.gains, cb.work[0]
    kp, kd = g[PDSlot.KP], g[PDSlot.KD]
    for i in range(n):
        e, de = io.q[i] - io.qd[i], io.dq[i] - io.dqd[i]
        a[i] = io.ddqd[i] - kd * de - kp * e
        io.s[i] = de + (kp / kd) * e
    C.inverse_dynamics(io.M0, io.b0, a, io.tau, io.e2, io.xi)
    cb.counter[0] += 1.0


class PDLaw(ClassicLaw):
    kind = "pdtest"
    label = "PD computed torque (test package)"
    source = "a test of the law registry"
    gains_class = PDGains
    key_prefix = "pdtest_"
    kernel = staticmethod(pd_step)
    search_space = {"pdtest_kp": (100.0, 1e5, True), "pdtest_kd": (5.0, 500.0, True)}
    tuned_by_default = ("pdtest_kp", "pdtest_kd")
    compare_entries = {"PD test": {}}
'''


def _tree_digest(root: Path) -> str:
    """Every source file of the fosmc package (the caches aside)."""
    h = hashlib.sha1()
    for f in sorted(root.rglob("*")):
        if f.is_file() and "__pycache__" not in f.parts and f.suffix not in (".nbi", ".nbc"):
            h.update(str(f.relative_to(root)).encode())
            h.update(f.read_bytes())
    return h.hexdigest()


@pytest.fixture
def law_package(tmp_path, monkeypatch):
    pkg = tmp_path / "mylaws"
    pkg.mkdir()
    (pkg / "__init__.py").write_text("")
    (pkg / "pd.py").write_text(textwrap.dedent(LAW))
    monkeypatch.syspath_prepend(str(tmp_path))
    before = _tree_digest(Path(fosmc.__file__).parent)
    import mylaws.pd

    registry.register(mylaws.pd.PDLaw)  # the one line
    yield mylaws.pd
    registry.unregister("pdtest")
    for name in ("mylaws.pd", "mylaws"):
        sys.modules.pop(name, None)
    assert _tree_digest(Path(fosmc.__file__).parent) == before  # nothing outside the package changed


def test_a_packaged_law_is_found_by_every_tool(law_package):
    from fosmc.experiments import compare
    from fosmc.tune import law_space

    space, tuned = law_space("pdtest")
    assert space == law_package.PDLaw.search_space and tuned == ("pdtest_kp", "pdtest_kd")
    assert compare.all_entries()["PD test"] == {"controller.kind": "pdtest"}
    assert Path(law_package.__file__) in _cache_guard.law_files()
    with pytest.raises(fosmc.ConfigError, match=r"'asta' or 'pdtest'"):
        load_config("paper", {"controller.kind": "nope"})
    table = registry.markdown_table()
    assert "| `pdtest` | PD computed torque (test package) | a test of the law registry |" in table
    assert "`pdtest_kp` = 3600" in table


def test_a_packaged_law_runs_and_equals_its_numpy_form(law_package):
    cfg = load_config("paper", {"controller.kind": "pdtest", "sim.t_final": 0.05})
    r = fosmc.run(cfg)
    sc = fosmc.build_scenario(cfg)
    M, b = np.empty((2, 2)), np.empty(2)
    k = 123
    sc.controller.nominal.mass_and_bias(r.q[k], r.dq[k], M, b)
    _, _, ddqd = sc.reference.evaluate(r.t[k : k + 1])
    e, de = r.q[k] - r.qd[k], r.dq[k] - r.dqd[k]
    np.testing.assert_allclose(r.tau[k], M @ (ddqd[0] - 120.0 * de - 3600.0 * e) + b, rtol=1e-12)


def test_a_packaged_law_gets_its_own_cache_stamp(law_package, tmp_path):
    """Its compiled kernel inlines fosmc's blocks: when those change, its cache goes."""
    cache = Path(law_package.__file__).parent / "__pycache__"
    stale = cache / "pd.pd_step-99.py311.nbi"
    stale.write_text("stale")
    (cache / _cache_guard.STAMP).write_text("an older fosmc")
    assert _cache_guard.ensure_fresh_law_cache(Path(law_package.__file__))
    assert not stale.exists()
    assert (cache / _cache_guard.STAMP).read_text() == _cache_guard.kernel_digest()
    assert not _cache_guard.ensure_fresh_law_cache(Path(law_package.__file__))  # fresh now
