import numpy as np

from fosmc.config import load_config
from fosmc.result import SIGNALS, Result
from fosmc.build import run


def test_save_load_round_trip(tmp_path):
    r = run(load_config("paper", {"sim.t_final": 0.02}))
    r.save(tmp_path / "r")
    back = Result.load(tmp_path / "r")
    for name in SIGNALS:
        np.testing.assert_array_equal(getattr(back, name), getattr(r, name))
    assert back.info.config == r.info.config
    assert back.info.versions == r.info.versions
    assert back.status == "ok" and back.label == "AFoIFxTSM"
