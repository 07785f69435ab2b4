import numpy as np
import pytest

from fosmc.batch import decimate_result, perturbed_configs, simulate_batch
from fosmc.config import load_config
from fosmc.build import run


def _base(**kw):
    return load_config("paper", {"sim.t_final": 0.2, **kw})


def test_batch_equals_single_runs_and_keeps_order():
    cfgs = perturbed_configs(_base(), 4, seed=3, mass_spread=0.3, q0_spread=0.05)
    batch = simulate_batch(cfgs, logging="full", workers=2)
    assert [o.index for o in batch.outcomes] == [0, 1, 2, 3] and not batch.failed
    for cfg, o in zip(cfgs, batch.outcomes):
        single = run(cfg)
        np.testing.assert_array_equal(o.result.q, single.q)
        np.testing.assert_array_equal(o.result.tau, single.tau)
        assert o.summary["e_rms"] == pytest.approx(np.sqrt(np.mean(single.e1**2, axis=0)).tolist(), rel=1e-12)


def test_perturbed_configs_differ_in_masses_initial_state_and_seed():
    cfgs = perturbed_configs(_base(), 5, seed=7, mass_spread=0.3, q0_spread=0.1)
    masses = np.array([c.plant.masses for c in cfgs])
    assert np.all(np.abs(masses / np.array([0.5, 1.5]) - 1) <= 0.3) and len({tuple(m) for m in masses}) == 5
    assert [c.seed for c in cfgs] == [7, 8, 9, 10, 11]
    assert all(c.controller.nominal_masses == (0.4, 1.2) for c in cfgs)
    again = perturbed_configs(_base(), 5, seed=7, mass_spread=0.3, q0_spread=0.1)
    assert again == cfgs


def test_one_failing_run_is_reported_and_the_others_finish():
    good = _base()
    diverging = _base(**{"sim.max_abs_torque": 10.0})
    cfgs = [good, diverging, good]
    seen = []
    batch = simulate_batch(cfgs, logging="metrics", workers=2, progress=lambda done, total: seen.append(done))
    status = [o.status for o in batch.outcomes]
    assert status == ["ok", "diverged", "ok"]
    assert "exceeds the bound 10" in batch.outcomes[1].message
    assert batch.outcomes[1].summary["status"] == "diverged"
    assert all(o.result is None for o in batch.outcomes) and sorted(seen) == [1, 2, 3]
    assert len(batch.failed) == 1


def test_decimated_logging():
    batch = simulate_batch([_base()], logging="decimated", decimate=100, workers=1)
    r = batch.outcomes[0].result
    assert r.t.size == 21 and r.t[-1] == pytest.approx(0.2)
    full = run(_base())
    np.testing.assert_array_equal(decimate_result(full, 100).q, r.q)


def test_bad_batch_arguments():
    with pytest.raises(ValueError, match="logging = 'all' is not one of"):
        simulate_batch([_base()], logging="all")
    with pytest.raises(ValueError, match="decimate = 0 is out of range"):
        simulate_batch([_base()], decimate=0)
    with pytest.raises(ValueError, match="mass_spread = 1.5 is out of range"):
        perturbed_configs(_base(), 2, mass_spread=1.5)


def test_batch_runs_differ_in_disturbance_and_seed():
    cfgs = [_base(**{"disturbance.kind": "constant", "disturbance.value": [a, -a], "seed": i})
            for i, a in enumerate((0.0, 5.0, 20.0))]
    batch = simulate_batch(cfgs, logging="full", workers=2)
    taus = [o.result.tau[-1] for o in batch.outcomes]
    # a larger constant disturbance needs a larger compensating torque at the end of the run
    assert taus[0][0] > taus[1][0] > taus[2][0]
    assert [o.result.info.seed for o in batch.outcomes] == [0, 1, 2]
