import numpy as np
from matplotlib.figure import Figure

from fosmc import plots
from fosmc.config import load_config
from fosmc.build import run


def test_envelope_keeps_extremes():
    t = np.linspace(0, 1, 100_001)
    y = np.sin(2 * np.pi * 50 * t)
    tt, yy = plots.envelope(t, y, 2000)
    assert tt.size <= 2001 and np.all(np.diff(tt) >= 0)
    assert yy.max() > 0.999 and yy.min() < -0.999


def test_envelope_covers_the_whole_run_and_every_extreme():
    rng = np.random.default_rng(0)
    for n in (4001, 9901, 10_001, 100_001, 123_457):
        t = np.arange(n) * 1e-3
        y = rng.standard_normal(n)
        tt, yy = plots.envelope(t, y, 4000)
        assert tt.size <= 4001 and tt[-1] == t[-1] and np.all(np.diff(tt) >= 0)
        # every stretch of ceil(n / 2000) samples keeps its own min and max
        width = -(-n // 2000)
        for k in range(0, n, width):
            part = y[k : k + width]
            assert part.min() in yy and part.max() in yy


def test_all_paper_figures_build(tmp_path):
    a = run(load_config("paper", {"sim.t_final": 0.2}))
    b = run(load_config("paper", {"sim.t_final": 0.2, "controller.kind": "aftfosmc"}))
    pair = {"A": a, "B": b}
    figs = [plots.fig3_beta(pair), plots.fig4_positions(pair), plots.fig5_errors(pair), plots.fig6_torque(pair, 0),
            plots.fig6_torque(pair, 1), plots.fig7_surfaces(pair), plots.fig8_estimates(pair)]
    for i, fig in enumerate(figs):
        assert isinstance(fig, Figure) and len(fig.axes) >= 2
        paths = plots.save_figure(fig, tmp_path / f"f{i}", ("png", "pdf"))
        assert all((tmp_path / p).stat().st_size > 1000 for p in paths)


def test_symlog_tick_labels_keep_their_sign():
    assert [plots._signed_tick(v) for v in (-1e5, -1e4, -1000.0, -10.0, 0.0, 10.0, 100.0, 1e4, 2e5)] == [
        "\u22121e5", "\u22121e4", "\u22121000", "\u221210", "0", "10", "100", "1e4", "2e5"]


def test_transient_torque_panel_is_linear_unless_a_kick_needs_symlog():
    kick = run(load_config("paper", {"sim.t_final": 0.2}))  # the explicit law's t = 0 kick: 1e4 N m
    calm = run(load_config("hardware", {"sim.t_final": 1.0}))  # inside the 40 N m box
    assert np.abs(kick.tau[:, 0]).max() > plots.SYMLOG_ABOVE >= np.abs(calm.tau).max()
    ax_kick = plots.fig6_torque({"a": kick}, 0).axes[0]
    ax_calm = plots.fig6_torque({"a": calm}, 0).axes[0]
    assert ax_kick.get_yscale() == "symlog" and ax_calm.get_yscale() == "linear"
    # the plotted data reach the run's extremes, and the linear axis holds them with ticks between
    y = ax_calm.lines[0].get_ydata()
    assert y.max() == calm.tau[:, 0].max() and y.min() == calm.tau[calm.t <= 1.0, 0].min()
    lo, hi = ax_calm.get_ylim()
    assert lo <= y.min() and hi >= y.max() and len(ax_calm.get_yticks()) >= 4
