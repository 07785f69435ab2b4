"""Write pick_place.csv: a pick-and-place motion of the 6-DOF arm (examples/arm6) as a robot would
record it, at 100 Hz: t, q1..q6 and dq1..dq6.

The motion: from home to above the part, down to it, a pause to grip, up, across to above the
bin, down, a pause to release, up and home. Its waypoints are timed by the limits below with
fosmc's waypoint profile (a quintic spline from rest to rest, one time scale), segment by segment
so that the arm stops at each waypoint, as a taught pick-and-place does; the pauses are held.

    python examples/pick-and-place/make_trajectory.py [OUT.csv]
"""

from __future__ import annotations

import sys
from pathlib import Path

import numpy as np

from fosmc.references import sample, waypoint_reference, waypoint_times

HERE = Path(__file__).resolve().parent
RATE = 100.0  # Hz: the recording
MAX_VELOCITY = [1.0, 0.8, 1.0, 1.5, 1.5, 2.0]  # rad/s
MAX_ACCELERATION = 3.0  # rad/s^2
MAX_JERK = 30.0  # rad/s^3
PAUSE = 0.5  # s, to grip or release
HOME = [0.0, -1.2, 1.5, -0.3, 0.5, 0.0]
ABOVE_PART = [0.5, -0.9, 1.7, -0.8, 0.6, 0.3]
AT_PART = [0.5, -0.7, 1.9, -1.2, 0.6, 0.3]
ABOVE_BIN = [-0.6, -1.0, 1.6, -0.6, 0.4, -0.4]
IN_BIN = [-0.6, -0.8, 1.8, -1.0, 0.4, -0.4]
MOVES = [(HOME, ABOVE_PART), (ABOVE_PART, AT_PART), "pause", (AT_PART, ABOVE_PART), (ABOVE_PART, ABOVE_BIN),
         (ABOVE_BIN, IN_BIN), "pause", (IN_BIN, ABOVE_BIN), (ABOVE_BIN, HOME)]


def trajectory() -> tuple[np.ndarray, np.ndarray, np.ndarray]:
    """t, q, dq at RATE over the whole motion (each move at rest at both ends, the pauses held)."""
    ts, qs, dqs, t0, here = [], [], [], 0.0, np.array(HOME)
    for move in MOVES:
        if move == "pause":
            duration, ref = PAUSE, None
        else:
            start, goal = np.array(move[0]), np.array(move[1])
            times = waypoint_times([start, goal], MAX_VELOCITY, MAX_ACCELERATION, MAX_JERK)
            ref, duration, here = waypoint_reference(times, [start, goal]), float(times[-1]), goal
        t = np.arange(int(np.ceil(duration * RATE))) / RATE
        if ref is None:
            q, dq = np.tile(here, (t.size, 1)), np.zeros((t.size, 6))
        else:
            q, dq, _ = sample(ref, t)
        ts.append(t0 + t)
        qs.append(q)
        dqs.append(dq)
        t0 += t.size / RATE
    ts.append(np.array([t0]))
    qs.append(here[None])
    dqs.append(np.zeros((1, 6)))
    return np.concatenate(ts), np.concatenate(qs), np.concatenate(dqs)


def write(path: Path) -> Path:
    t, q, dq = trajectory()
    header = ", ".join(["t"] + [f"q{i + 1}" for i in range(6)] + [f"dq{i + 1}" for i in range(6)])
    np.savetxt(path, np.column_stack([t, q, dq]), delimiter=", ", header=header, comments="", fmt="%.10g")
    return path


if __name__ == "__main__":
    out = write(Path(sys.argv[1]) if len(sys.argv) > 1 else HERE / "pick_place.csv")
    print(f"wrote {out}")
