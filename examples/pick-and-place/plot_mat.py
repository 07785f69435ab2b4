"""Load a run exported as MATLAB .mat (`fosmc export data RUN --format mat`) back with scipy and
plot it: each joint's q against q_d, and the torques. No fosmc needed, only scipy and matplotlib.

    python examples/pick-and-place/plot_mat.py runs/pick-place.mat [OUT.png]
"""

from __future__ import annotations

import sys
from pathlib import Path

import matplotlib

matplotlib.use("Agg")
import matplotlib.pyplot as plt  # noqa: E402
import numpy as np  # noqa: E402
from scipy.io import loadmat  # noqa: E402


def load(path: str | Path) -> dict:
    """The `fosmc` struct of the file as a dict of arrays (t as a vector)."""
    s = loadmat(str(path), squeeze_me=True, struct_as_record=False)["fosmc"]
    names = [str(n) for n in np.atleast_1d(s.joint_names)]
    return {"t": np.atleast_1d(s.t), "q": np.atleast_2d(s.q), "qd": np.atleast_2d(s.qd), "tau": np.atleast_2d(s.tau),
            "e1": np.atleast_2d(s.e1), "joint_names": names}


def plot(run: dict, out: str | Path) -> Path:
    n = run["q"].shape[1]
    fig, axes = plt.subplots(2, n, figsize=(2.6 * n, 5.0), sharex=True)
    for j in range(n):
        axes[0, j].plot(run["t"], run["qd"][:, j], "k--", lw=1.0, label="q_d")
        axes[0, j].plot(run["t"], run["q"][:, j], lw=1.0, label="q")
        axes[0, j].set_title(run["joint_names"][j], fontsize=9)
        axes[1, j].plot(run["t"], run["tau"][:, j], lw=0.8)
        axes[1, j].set_xlabel("t (s)")
    axes[0, 0].set_ylabel("rad")
    axes[1, 0].set_ylabel("tau (N m)")
    axes[0, 0].legend(fontsize=7)
    fig.suptitle(f"pick and place: max |e| {np.abs(run['e1']).max():.2e} rad")
    fig.tight_layout()
    fig.savefig(out, dpi=110)
    plt.close(fig)
    return Path(out)


if __name__ == "__main__":
    src = Path(sys.argv[1])
    print(f"wrote {plot(load(src), sys.argv[2] if len(sys.argv) > 2 else src.with_suffix('.png'))}")
