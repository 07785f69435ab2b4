"""``fosmc animate``: a run drawn moving, as a GIF or an MP4, headless (matplotlib's Agg canvas;
no display, no OpenGL).

The arm is a stick figure from forward kinematics: the planar two-link arm of the paper (links
l1 and 2 r2 long), or, for a URDF/MJCF robot, the kinematic tree of [`fosmc.models.tree`][fosmc.models.tree]
in 3-D (a segment from each joint to its children's joints, and from each leaf joint to twice
its link's centre of mass). The reference pose q_d(t) is drawn as a faint ghost; each frame
shows the time and the tracking error ||q - q_d||.

GIF frames are written by Pillow (a matplotlib dependency); MP4 frames are piped to the ffmpeg
binary that ``imageio-ffmpeg`` ships (``pip install 'fosmc[animate]'``, from PyPI).
"""

from __future__ import annotations

import time
from dataclasses import dataclass
from pathlib import Path
from typing import Callable

import numpy as np

from .errors import ConfigError, OutputError

FORMATS = (".gif", ".mp4")


@dataclass(frozen=True)
class Skeleton:
    """How to draw a robot: ``points(q)`` gives the (m, 3) drawn points, ``segments`` the pairs
    of point indices joined by a link, ``tip`` the index of the end-effector point."""

    points: Callable[[np.ndarray], np.ndarray]
    segments: tuple[tuple[int, int], ...]
    tip: int
    planar: bool


def two_link_skeleton(l1: float, r2: float) -> Skeleton:
    """The paper's arm in its plane: base, elbow, and the tip 2 r2 beyond the elbow."""

    def points(q):
        elbow = l1 * np.array([np.cos(q[0]), np.sin(q[0]), 0.0])
        return np.array([np.zeros(3), elbow, elbow + 2 * r2 * np.array([np.cos(q[0] + q[1]), np.sin(q[0] + q[1]), 0.0])])

    return Skeleton(points, ((0, 1), (1, 2)), 2, True)


def tree_skeleton(params: np.ndarray) -> Skeleton:
    """A URDF/MJCF tree: point 0 the world origin, points 1..n the joint frames, then one point
    per leaf link (its drawn end); the tip is the last leaf's end."""
    from .models.tree import HEAD, PARENT, STRIDE, forward_kinematics, link_tips

    n = int(params[0])
    pos, rot = forward_kinematics(params, np.zeros(n))
    leaves = sorted(link_tips(params, pos, rot))
    segments = [(int(params[HEAD + k * STRIDE + PARENT]) + 1, k + 1) for k in range(n)]
    segments += [(k + 1, n + 1 + i) for i, k in enumerate(leaves)]

    def points(q):
        pos, rot = forward_kinematics(params, q)
        tips = link_tips(params, pos, rot)
        return np.vstack([np.zeros((1, 3)), pos, *[tips[k][None] for k in leaves]])

    tip = n + len(leaves) if leaves else n
    return Skeleton(points, tuple(segments), tip, False)


def skeleton_of(cfg) -> Skeleton:
    """The skeleton of a config's plant (its model file, or the paper's arm)."""
    p = cfg.plant
    if p.kind == "two_link":
        return two_link_skeleton(p.l1, p.r2)
    from .build import load_model

    model = load_model(p.model, p.kind, gravity=p.gravity, locked=p.locked_joints)
    return tree_skeleton(model.tree().params)


def frame_indices(t: np.ndarray, fps: float, every: int | None) -> np.ndarray:
    """The samples drawn: every ``every``-th logged sample, or by default as many as play the run
    in real time at ``fps`` frames per second."""
    if every is None:
        dt = float(np.median(np.diff(t))) if t.size > 1 else 1.0
        every = max(1, int(round(1.0 / (fps * dt))))
    return np.arange(0, t.size, every)


class _GifFrames:
    """Frames kept as palette images (Pillow), written as one looping GIF at the end."""

    def __init__(self, path: Path, fps: float):
        self.path, self.fps, self.frames = path, fps, []

    def add(self, rgb: np.ndarray) -> None:
        from PIL import Image

        self.frames.append(Image.fromarray(rgb).quantize(colors=64, method=Image.Quantize.FASTOCTREE))  # 5x faster than ADAPTIVE

    def close(self) -> None:
        first, *rest = self.frames
        first.save(self.path, save_all=True, append_images=rest, duration=int(round(1000 / self.fps)), loop=0,
                   format="GIF")


class _Mp4Frames:
    """Frames piped to ffmpeg (the binary of imageio-ffmpeg) as they are drawn."""

    def __init__(self, path: Path, fps: float, size: tuple[int, int]):
        try:
            import imageio_ffmpeg
        except ImportError:
            raise ConfigError("--out *.mp4 needs ffmpeg: pip install 'fosmc[animate]' (imageio-ffmpeg, from PyPI), "
                              "or write a .gif") from None
        self.gen = imageio_ffmpeg.write_frames(str(path), size, fps=fps, codec="libx264", pix_fmt_out="yuv420p",
                                               macro_block_size=1, quality=7)
        self.gen.send(None)

    def add(self, rgb: np.ndarray) -> None:
        self.gen.send(np.ascontiguousarray(rgb))

    def close(self) -> None:
        self.gen.close()


def render(result, skeleton: Skeleton, out: str | Path, *, fps: float = 30.0, every: int | None = None,
           title: str = "", progress: Callable[[int, int], None] | None = None) -> dict:
    """Write the animation of ``result`` to ``out`` (.gif or .mp4); returns the frame count, the
    drawn end-effector positions (frames, 3), the samples drawn and the render time.

    The axes (ticks, labels, 3-D panes) are drawn once; each frame restores that background and
    draws only the arm, the ghost, the tip's trail and the label (matplotlib's blitting), which
    is what keeps a 3-D animation at a few milliseconds per frame."""
    import matplotlib

    matplotlib.use("Agg")
    import matplotlib.pyplot as plt

    out = Path(out)
    if out.suffix.lower() not in FORMATS:
        raise ConfigError(f"--out {str(out)!r}: the animation is written as .gif or .mp4")
    if not (np.isfinite(fps) and fps > 0):
        raise ConfigError(f"--fps = {fps!r} is out of range: must be > 0")
    if every is not None and not (isinstance(every, int) and every >= 1):
        raise ConfigError(f"--every = {every!r} is out of range: must be an integer >= 1")
    t0 = time.perf_counter()
    idx = frame_indices(result.t, fps, every)
    q, qd = result.q[idx], result.qd[idx]
    arm = np.array([skeleton.points(x) for x in q])
    ghost = np.array([skeleton.points(x) for x in qd])
    both = np.concatenate([arm.reshape(-1, 3), ghost.reshape(-1, 3)])
    lo, hi = both.min(0), both.max(0)
    centre, half = (lo + hi) / 2, max((hi - lo).max() / 2, 1e-3) * 1.1
    err = np.linalg.norm(result.e1[idx], axis=1)
    fig = plt.figure(figsize=(5, 5), dpi=100)
    dims = 2 if skeleton.planar else 3
    if dims == 2:
        ax = fig.add_subplot()
        ax.set_aspect("equal")
        ax.set_xlim(centre[0] - half, centre[0] + half)
        ax.set_ylim(centre[1] - half, centre[1] + half)
    else:
        ax = fig.add_subplot(projection="3d")
        for set_lim, c in zip((ax.set_xlim, ax.set_ylim, ax.set_zlim), centre):
            set_lim(c - half, c + half)
        ax.set_box_aspect((1, 1, 1))
        ax.set_zlabel("z (m)")
    ax.set_xlabel("x (m)")
    ax.set_ylabel("y (m)")
    ax.set_title(title or "fosmc run (dashed: reference)", fontsize=9)

    def lines(style):
        return [ax.plot(*([[0.0]] * dims), animated=True, **style)[0] for _ in skeleton.segments]

    ghost_lines = lines({"color": "0.6", "lw": 3, "alpha": 0.5, "ls": "--"})
    arm_lines = lines({"color": "tab:blue", "lw": 3, "marker": "o", "ms": 4})
    trail = ax.plot(*([[0.0]] * dims), color="tab:orange", lw=1, animated=True)[0]
    text = ax.text2D if dims == 3 else ax.text
    label = text(0.02, 0.95, "", transform=ax.transAxes, animated=True)
    dynamic = [*ghost_lines, *arm_lines, trail, label]

    def draw(f: int) -> None:
        for line_set, pts in ((arm_lines, arm[f]), (ghost_lines, ghost[f])):
            for line, (a, b) in zip(line_set, skeleton.segments):
                seg = pts[[a, b]].T
                line.set_data(seg[0], seg[1])
                if dims == 3:
                    line.set_3d_properties(seg[2])
        path = arm[max(0, f - 60) : f + 1, skeleton.tip].T
        trail.set_data(path[0], path[1])
        if dims == 3:
            trail.set_3d_properties(path[2])
        label.set_text(f"t = {result.t[idx[f]]:6.3f} s   ||e|| = {err[f]:.2e} rad")

    canvas = fig.canvas
    canvas.draw()  # the static part; animated artists are left out
    background = canvas.copy_from_bbox(fig.bbox)
    width, height = canvas.get_width_height()
    out.parent.mkdir(parents=True, exist_ok=True)
    tmp = out.with_name(out.stem + ".partial" + out.suffix)
    frames = _GifFrames(tmp, fps) if out.suffix.lower() == ".gif" else _Mp4Frames(tmp, fps, (width, height))
    try:
        for f in range(len(idx)):
            draw(f)
            canvas.restore_region(background)
            for artist in dynamic:
                ax.draw_artist(artist)
            frames.add(np.asarray(canvas.buffer_rgba())[:, :, :3])
            if progress is not None:
                progress(f + 1, len(idx))
        frames.close()
        tmp.replace(out)
    except (OSError, RuntimeError) as e:
        tmp.unlink(missing_ok=True)
        raise OutputError(f"could not write {out}: {e}") from None
    finally:
        plt.close(fig)
    return {"path": str(out), "frames": len(idx), "tip": arm[:, skeleton.tip].copy(), "seconds": time.perf_counter() - t0,
            "samples": idx}


def animate_run(run_dir: str | Path, out: str | Path, *, fps: float = 30.0, every: int | None = None,
                progress: Callable[[int, int], None] | None = None) -> dict:
    """The animation of the run saved in ``run_dir`` (result.npz and config.toml)."""
    from .config import load_config
    from .result import Result

    run_dir = Path(run_dir)
    if not (run_dir / "result.npz").is_file() or not (run_dir / "config.toml").is_file():
        raise ConfigError(f"{run_dir}: not a run directory (it needs result.npz and config.toml, as fosmc run writes)")
    return animate_result(Result.load(run_dir), load_config(run_dir / "config.toml"), out, fps=fps, every=every,
                          progress=progress)


def animate_result(result, cfg, out: str | Path, *, fps: float = 30.0, every: int | None = None,
                   progress: Callable[[int, int], None] | None = None) -> dict:
    """The animation of ``result``, a run of ``cfg`` (see [`render`][fosmc.animate.render])."""
    return render(result, skeleton_of(cfg), out, fps=fps, every=every, title=f"{cfg.name} (dashed: reference)",
                  progress=progress)
