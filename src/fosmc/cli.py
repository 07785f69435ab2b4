"""Command line: thin wrappers, each calling one library function."""

from __future__ import annotations

import json
import math
import os
import sys
import time
import warnings
from pathlib import Path
from typing import Callable

import click

# pydantic looks for plugins among the entry points of every installed package when the first
# config model is defined (40 ms with the test extras installed); fosmc's configs need none
os.environ.setdefault("PYDANTIC_DISABLE_PLUGINS", "__all__")

from .errors import ConfigWarning, DivergenceError, FosmcError, StepSizeWarning

EXIT_CODES = """\b
Exit status:
  0  done
  1  a run diverged (its partial result is saved) or a study has failed runs
  2  bad input: a config key, model file, option or output directory (the message names it)
  3  an internal error in fosmc (a traceback follows: please report it)
  130 interrupted (Ctrl-C); a study keeps every run that finished"""


class _ErrorBoundary(click.Group):
    """Every command runs inside one boundary: fosmc's own errors are the user's input (one
    line naming the key, exit 2), a divergence is exit 1, anything else is a bug (exit 3)."""

    def invoke(self, ctx: click.Context):
        try:
            return super().invoke(ctx)
        except (click.exceptions.Exit, click.exceptions.Abort, click.ClickException, SystemExit):
            raise
        except DivergenceError as e:
            _fail(str(e), 1)
        except FosmcError as e:
            _fail(str(e))
        except KeyboardInterrupt:
            click.echo("interrupted", err=True)
            sys.exit(130)
        except Exception:  # noqa: BLE001 - the one place an unexpected error is reported as a bug
            import traceback

            traceback.print_exc()
            click.echo("error: this is a bug in fosmc, not in your input: please report it to the fosmc "
                       "maintainers with the command you ran and the traceback above", err=True)
            sys.exit(3)


def _announcing(command: Callable) -> Callable:
    """Run the command with the first kernel compile announced on stderr (fosmc.warmup)."""
    import functools

    @functools.wraps(command)
    def wrapper(*args, **kwargs):
        from .warmup import announce_compiles

        with announce_compiles():
            return command(*args, **kwargs)

    return wrapper


def _overrides(items: tuple[str, ...]) -> dict:
    from .config import parse_override

    return dict(parse_override(i) for i in items)


def _fail(message: str, code: int = 2) -> None:
    click.echo(f"error: {message}", err=True)
    sys.exit(code)


@click.group(cls=_ErrorBoundary, epilog="\b\nExamples:\n  fosmc reproduce --out results/paper\n  fosmc run paper --set controller.beta=0.9 --out runs/beta09\n  fosmc config show paper\n\n" + EXIT_CODES)
@click.version_option(package_name="fosmc")
def main() -> None:
    """Fractional-order fixed-time sliding-mode control of Euler-Lagrange systems.

    Implements AFoIFxTSM / FoIFxTSM (Ahmed et al., Fractal Fract. 2023, 7(10), 712), the
    AFTFOSMC baseline reconstruction, the paper's 2-DOF arm and its Section 5 simulations.
    """
    warnings.showwarning = _show_warning


def _show_warning(message, category, filename, lineno, file=None, line=None) -> None:
    """fosmc's own warnings as one plain line ("warning: ..."), others as Python prints them."""
    if issubclass(category, (ConfigWarning, StepSizeWarning)):
        click.echo(f"warning: {message}", err=True)
    else:
        sys.stderr.write(warnings.formatwarning(message, category, filename, lineno, line))


@main.command(epilog="\b\nExamples:\n  fosmc run paper --out runs/paper\n  fosmc run paper --set controller.kind=aftfosmc --set 'plant.masses=[0.9, 2.7]' --out runs/b\n  fosmc run my.toml --out runs/mine --no-plots\n  fosmc run paper --set sim.t_final=100 --log-every 10 --out runs/long\n  fosmc run hardware --out runs/hardware\n  fosmc run paper --set controller.discretization=implicit --set sim.control_dt=1e-3 --out runs/1khz\n\n" + EXIT_CODES)
@click.argument("config")
@click.option("--set", "sets", multiple=True, metavar="KEY=VALUE", help="Override a config key; VALUE is a TOML value.")
@click.option("--out", "out", required=True, type=click.Path(file_okay=False), help="Output directory.")
@click.option("--plots/--no-plots", default=True, help="Write the standard PNG plots (default: yes).")
@click.option("--overwrite", is_flag=True,
              help="Replace an --out that holds another run (its files are removed; other files are never deleted).")
@click.option("--log-every", type=click.IntRange(min=1), default=None, metavar="K",
              help="Keep every K-th sample in the result and plots (sim.log_every); metrics use every sample.")
@click.option("--animate", "animate_", is_flag=True, help="Also write animation.gif: the arm moving (see fosmc animate).")
def run(config: str, sets: tuple[str, ...], out: str, plots: bool, overwrite: bool, log_every: int | None,
        animate_: bool) -> None:
    """Run one simulation of CONFIG (a TOML path or a built-in name such as 'paper').

    Writes result.npz/result.json, config.toml, summary.json and plots into --out, all at once
    (a killed run leaves the earlier contents of --out, or the new ones, never a mix). An --out
    that holds a different run is refused unless --overwrite. A diverging run saves what it
    computed and exits with status 1.
    """
    from .config import load_config
    from .outdir import check_overwrite, check_target, is_empty, refuse_existing, same_run
    from .plot_worker import PlotWorker

    target = check_target(out)
    overrides = _overrides(sets)
    if log_every is not None:
        overrides["sim.log_every"] = log_every
    cfg = load_config(config, overrides)
    if not is_empty(target):
        if overwrite:
            check_overwrite(target)
        elif not same_run(target, cfg.to_toml()):
            refuse_existing(target, "--out", "a different run" if (target / "result.json").is_file() else "other files")
    worker = PlotWorker() if plots else None  # matplotlib loads in it while the run computes
    try:
        _run_and_write(cfg, target, plots, worker, animate_)
    finally:
        if worker is not None:
            worker.close()


def _percent(bar) -> Callable[[float], None]:
    """A progress callback taking the completed fraction, for a click bar of length 100."""
    shown = [0]

    def update(frac: float) -> None:
        k = int(frac * 100)
        bar.update(k - shown[0])
        shown[0] = k

    return update


def _run_and_write(cfg, out: Path, plots: bool, worker, animation: bool = False) -> None:
    from .build import build_scenario
    from .outdir import staged
    from .outputs import write_run
    from .simulate import simulate

    from .warmup import announce_compiles

    t0 = time.perf_counter()
    with announce_compiles():  # (numba is imported here, after the plot worker was forked)
        scenario = build_scenario(cfg)  # every check before the first step, before the progress bar
        with click.progressbar(length=100, label=f"simulating {cfg.name}", file=sys.stderr) as bar:
            try:
                result = simulate(scenario, progress=_percent(bar))
            except DivergenceError as e:
                with staged(out) as tmp:
                    write_run(e.result, cfg, tmp, with_plots=False)
                _fail(f"{e}\npartial result saved in {out}", 1)
    with staged(out) as tmp:
        # without a forked worker (no fork, or other threads running: after a Dask client in this
        # process, say) the plots are drawn here
        by_worker = worker is not None and worker.forked
        summary = write_run(result, cfg, tmp, with_plots=plots and not by_worker, plot_processes=2)
        if plots and by_worker:
            worker.draw(tmp)
        if animation:
            from .animate import animate_result

            with click.progressbar(length=100, label="animating", file=sys.stderr) as bar:
                pct = _percent(bar)
                animate_result(result, cfg, tmp / "animation.gif", progress=lambda done, total: pct(done / total))
    click.echo(f"wrote {out} in {time.perf_counter() - t0:.1f} s")
    click.echo(json.dumps({k: summary[k] for k in ("e_rms", "sum_rms", "settling_time", "tau_peak", "xi_final")}))


@main.command(epilog="\b\nExamples:\n  fosmc reproduce --out results/paper\n  fosmc reproduce --out /tmp/quick --t-final 1\n  fosmc reproduce --studies --out results/paper")
@click.option("--out", "out", default="results/paper", show_default=True, type=click.Path(file_okay=False))
@click.option("--t-final", type=float, default=None, help="Shorten every run (quick look only; Table 3 needs 10 s).")
@click.option("--studies", is_flag=True, help="Also test the paper's claims (fosmc claims) into OUT/claims/ and rank "
              "the laws (fosmc compare --quick) into OUT/compare/.")
@_announcing
def reproduce(out: str, t_final: float | None, studies: bool) -> None:
    """Reproduce Section 5: Table 3, Figures 3-8, sensitivity runs and report.md; with --studies
    also the claim studies (OUT/claims/report.md) and the quick leaderboard of every law
    (OUT/compare/leaderboard.md), a few minutes each on 2 cores."""
    from .experiments.paper import reproduce as do_reproduce
    from .outdir import check_target

    check_target(out)
    t0 = time.perf_counter()

    def progress(key: str, i: int, total: int) -> None:
        # plain lines, so progress is visible in logs and CI as well as in a terminal
        click.echo(f"[{i + 1}/{total + 1}] {key:16s} {time.perf_counter() - t0:6.1f} s", err=True)

    if t_final is not None and not (t_final > 0 and t_final < float("inf")):
        _fail(f"--t-final = {t_final!r} is out of range: must be a finite number of seconds > 0")
    res = do_reproduce(out, progress=progress, t_final=t_final)
    click.echo((Path(out) / "table3.md").read_text())
    for key, msg in res["failures"].items():
        click.echo(f"run {key} failed: {msg}", err=True)
    click.echo(f"wrote {out}/report.md in {res['wall_time']:.1f} s")
    if studies:
        from .experiments.claims import run_claims

        def claim_progress(name: str, done: int, total: int) -> None:
            if done == total:
                click.echo(f"[claims] {name}: {total} runs  {time.perf_counter() - t0:6.1f} s", err=True)

        claims_res = run_claims(Path(out) / "claims", progress=claim_progress)
        click.echo(f"wrote {claims_res['report']} in {claims_res['wall_time']:.1f} s")
        from .experiments.compare import compare as do_compare

        board = do_compare(Path(out) / "compare", quick=True)  # the quick leaderboard: a few minutes
        click.echo(f"wrote {board['leaderboard']} in {board['wall_time']:.1f} s")


@main.group(epilog="\b\nExamples:\n  fosmc config list\n  fosmc config show paper\n  fosmc config show paper --set controller.beta=0.9 > my.toml")
def config() -> None:
    """Inspect built-in and user configs."""


@config.command("show", epilog="\b\nExample:\n  fosmc config show paper --set sim.dt=5e-5")
@click.argument("name")
@click.option("--set", "sets", multiple=True, metavar="KEY=VALUE", help="Override a key before printing.")
@_announcing
def config_show(name: str, sets: tuple[str, ...]) -> None:
    """Print the validated config NAME (built-in name or TOML path) as TOML. It is checked
    exactly as ``fosmc run`` checks it (model files, gains, initial state) without running it."""
    from .build import check_config
    from .config import load_config

    cfg = load_config(name, _overrides(sets))
    check_config(cfg)
    click.echo(cfg.to_toml(), nl=False)


@config.command("list", epilog="\b\nExample:\n  fosmc config list")
def config_list() -> None:
    """List the built-in configs."""
    from .config import builtin_names, load_config

    for name in builtin_names():
        click.echo(f"{name:12s} {load_config(name).description}")


@main.command(epilog="\b\nExamples:\n  fosmc sweep beta --out studies/beta\n  fosmc sweep robustness --set study.n=200 --out studies/robustness\n  fosmc sweep my_study.toml --out studies/mine --workers 2 --signals\n  fosmc sweep beta --out studies/beta-dask --scheduler local-cluster\n\n" + EXIT_CODES)
@click.argument("study")
@click.option("--out", "out", required=True, type=click.Path(file_okay=False), help="Output directory (results.parquet).")
@click.option("--set", "sets", multiple=True, metavar="KEY=VALUE", help="Override a study key, e.g. study.n=200.")
@click.option("--workers", type=click.IntRange(min=1), default=None,
              help="Worker processes, >= 1 (default: study.workers, else every core).")
@click.option("--signals/--no-signals", default=False, help="Also save every run's signals under OUT/signals/.")
@click.option("--scheduler", default=None, metavar="ADDRESS",
              help="Run on a Dask cluster: a scheduler address, or 'local-cluster' (needs fosmc[distributed]).")
@click.option("--rebuild", is_flag=True,
              help="The table cannot be read: move it aside, keep the rows that can be recovered, run the rest.")
@click.option("--yes", is_flag=True, help="Start a study of a million runs or more (it is refused without this).")
@click.option("--compact/--no-compact", default=True, show_default=True,
              help="When the study completes, merge its table's parts into one file.")
@_announcing
def sweep(study: str, out: str, sets: tuple[str, ...], workers: int | None, signals: bool, scheduler: str | None,
          rebuild: bool, yes: bool, compact: bool) -> None:
    """Run STUDY (a study TOML, or a built-in: beta, chattering, fixed_time, robustness, step_map)
    into OUT/results.parquet.

    One row per run (run_id, the varied keys, status, message, every metric). While the study
    runs the table is a Parquet dataset (a directory of parts, one per flush, so a flush costs
    what it adds), merged into one file when the study completes. Running the same command again
    skips the runs already in the table, so an interrupted study (Ctrl-C, SIGTERM, a kill)
    resumes; Ctrl-C and SIGTERM first write every finished run. A run that fails is
    recorded with its error and the study goes on; the exit status is 1 when any run ended in
    'error' (diverged runs are results, not failures). One study at a time per OUT, and OUT must
    hold this study (or none).
    """
    from .outdir import check_target
    from .sweep import LARGE_STUDY, count, estimate_seconds, load_study
    from .sweep import sweep as do_sweep

    check_target(out)
    spec = load_study(study, _overrides(sets))
    total = count(spec)
    n_workers = workers or spec.workers or os.cpu_count() or 1
    eta = _duration(estimate_seconds(spec, total, n_workers))
    click.echo(f"study {spec.name}: {total:,} runs, about {eta} on {n_workers} worker(s) (rough: the grid may change "
               "a run's length)", err=True)
    if total >= LARGE_STUDY and not yes:
        _fail(f"study {spec.name} plans {total:,} runs (about {eta}): add --yes to start it, or shrink study.n / "
              "study.grid")
    with click.progressbar(length=total, label=f"study {spec.name}", file=sys.stderr, show_eta=True,
                           show_pos=True) as bar:
        seen, shown = [0], [0.0]

        def progress(done: int, todo: int) -> None:
            if seen[0] == 0 and done == 0:
                bar.update(total - todo)  # runs already in the table
            # drawn at most 10 times a second: a study of short runs finishes hundreds a second
            if done == todo or time.monotonic() - shown[0] >= 0.1:
                bar.update(done - seen[0])
                seen[0], shown[0] = done, time.monotonic()

        info = do_sweep(spec, out, workers=workers, signals=signals, scheduler=scheduler, progress=progress,
                        rebuild=rebuild, compact=compact)
    counts = {k: info["status"].get(k, 0) for k in ("ok", "diverged", "error")}
    click.echo(f"{info['ran']} runs done, {info['skipped']} already in {info['path']} ({info['wall_time']:.1f} s); "
               f"table: {counts['ok']} ok, {counts['diverged']} diverged, {counts['error']} error "
               f"({info['flushes']} flushes, longest {info['longest_flush']:.2f} s)")
    if counts["error"]:
        _fail(f"{counts['error']} run(s) ended in error: see the 'message' column of {info['path']}", 1)


@main.command(epilog="\b\nExamples:\n  fosmc claims --out studies/claims\n  fosmc claims fixed_time beta --out studies/claims --quick\n  fosmc claims hardware --out studies/claims\n  fosmc claims robustness --out studies/claims --scheduler local-cluster")
@click.argument("names", nargs=-1)
@click.option("--out", "out", default="results/claims", show_default=True, type=click.Path(file_okay=False))
@click.option("--quick", is_flag=True, help="Few points and short horizons (a look, not a verdict).")
@click.option("--workers", type=click.IntRange(min=1), default=None, help="Worker processes, >= 1 (default: every core).")
@click.option("--scheduler", default=None, metavar="ADDRESS", help="Dask scheduler address or 'local-cluster'.")
@_announcing
def claims(names: tuple[str, ...], out: str, quick: bool, workers: int | None, scheduler: str | None) -> None:
    """Test the paper's claims: NAMES among fixed_time, beta, chattering, step_map, robustness,
    hardware (default: all). Writes OUT/<name>/results.parquet + a figure each (hardware: seven
    studies in OUT/hardware/<study>/ and their map, OUT/hardware/map.png), and OUT/report.md with the measured verdicts. Re-running
    resumes the studies."""
    from .experiments.claims import run_claims
    from .outdir import check_target

    check_target(out)
    t0 = time.perf_counter()

    def progress(name: str, done: int, total: int) -> None:
        if done == total or done % max(total // 10, 1) == 0:
            click.echo(f"[{name}] {done}/{total} runs  {time.perf_counter() - t0:6.1f} s", err=True)

    res = run_claims(out, list(names) or None, quick=quick, workers=workers, scheduler=scheduler, progress=progress)
    for name, c in res["claims"].items():
        click.echo(f"{name}: {c['verdict']}\n")
    click.echo(f"wrote {res['report']} in {res['wall_time']:.1f} s")


@main.command(epilog="\b\nExamples:\n  fosmc run examples/arm6/config.toml --out runs/arm6\n  fosmc animate runs/arm6 --out runs/arm6/arm6.gif\n  fosmc animate runs/paper --out paper.mp4 --fps 25 --every 40")
@click.argument("run_dir", type=click.Path(exists=True, file_okay=False))
@click.option("--out", "out", required=True, type=click.Path(dir_okay=False), help="The animation: a .gif or an .mp4 file.")
@click.option("--fps", type=click.FloatRange(min=0, min_open=True), default=30.0, show_default=True,
              help="Frames per second of the animation.")
@click.option("--every", type=click.IntRange(min=1), default=None, metavar="K",
              help="Draw every K-th logged sample (default: as many as play the run in real time at --fps).")
def animate(run_dir: str, out: str, fps: float, every: int | None) -> None:
    """Draw the run in RUN_DIR (written by fosmc run) moving: the arm from forward kinematics (a
    3-D stick figure of a URDF/MJCF robot, the planar arm of the paper), the reference pose as
    a dashed ghost, the time and the tracking error on every frame. Headless: no display or
    OpenGL. A .gif needs nothing more; an .mp4 needs ffmpeg (pip install 'fosmc[animate]')."""
    from .animate import animate_run

    with click.progressbar(length=100, label=f"animating {Path(run_dir).name}", file=sys.stderr) as bar:
        pct = _percent(bar)
        res = animate_run(run_dir, out, fps=fps, every=every, progress=lambda done, total: pct(done / total))
    click.echo(f"wrote {res['path']}: {res['frames']} frames in {res['seconds']:.1f} s")


@main.command(epilog="\b\nExamples:\n  fosmc compare --quick --out results/compare-quick\n  fosmc compare --out results/compare --workers 2\n  fosmc run results/compare/gains/super-twisting-implicit-hardware.toml --out runs/sta")
@click.option("--out", "out", required=True, type=click.Path(file_okay=False), help="Output directory (resumable).")
@click.option("--quick", is_flag=True, help="A small budget (3 trials x 2 draws, 4 evaluation draws): minutes, not hours.")
@click.option("--workers", type=click.IntRange(min=1), default=2, show_default=True, help="Runs at once.")
@click.option("--scheduler", default=None, help="Run on Dask: 'local-cluster' or a scheduler address.")
@click.option("--effort-budget", type=float, default=1000.0, show_default=True, metavar="N_M_PER_S",
              help="On hardware: the chattering index (N m/s, worst joint) a tuned law may reach; trials over it are "
                   "infeasible, and the real-loop scenarios rank the laws within it.")
@_announcing
def compare(out: str, quick: bool, workers: int, scheduler: str | None, effort_budget: float) -> None:
    """Tune every law with the same budget (trials, draws, objective, seeds, torque limit), on
    the ideal loop and on hardware, and rank them on one scenario matrix: the paper's ideal
    loop, hardware, a +-30 % mass/inertia + payload Monte Carlo on both, initial errors up to
    +-3 rad, 500 Hz control, measurement noise (hardware scenarios run the hardware-tuned gains).

    On hardware every law is tuned and ranked under one control-activity budget
    (--effort-budget), with hardware's estimator as part of the shared loop; OUT/pareto-hardware.png
    draws every tuning trial's sum RMS against its chattering, the front marked.

    Writes OUT/leaderboard.{md,csv,parquet,png}, OUT/pairs.csv (paired significance tests),
    OUT/gains/<entry>.toml and <entry>-hardware.toml (the tuned gains, runnable) and
    OUT/runs.parquet. Running the same command again resumes: no trial and no run is repeated
    (Ctrl-C keeps every finished run).
    """
    from .experiments.compare import compare as do_compare

    t0 = time.perf_counter()
    shown = [0.0]

    def progress(stage: str, done: int, total: int) -> None:
        now = time.perf_counter() - t0
        if stage == "tuning" or done == total or now - shown[0] >= 5.0:  # a line per entry, runs every 5 s
            shown[0] = now
            click.echo(f"[{stage}] {done}/{total}  {now:6.1f} s", err=True)

    click.echo(f"effort budget on hardware: chattering index <= {effort_budget:g} N m/s (worst joint)", err=True)
    res = do_compare(out, quick=quick, workers=workers, backend="dask" if scheduler else "threads",
                     scheduler=scheduler, progress=progress, effort_budget=effort_budget)
    click.echo(f"{res['entries']} entries, {res['runs']} runs ({res['new_runs']} new) in {res['wall_time']:.0f} s")
    click.echo(f"wrote {res['leaderboard']}")


@main.command(epilog="\b\nExamples:\n  fosmc tune paper --out tuning/paper --trials 50\n  fosmc tune paper --out tuning/p --trials 30 --param sigma3 --param sigma5 --range sigma3=0.1,1 --effort 1e-3\n  fosmc tune hardware --set controller.kind=sta --set uncertainty.mass=0.3 --draws 8 --objective cvar --out tuning/sta\n  fosmc run tuning/paper/best.toml --out runs/tuned")
@click.argument("config")
@click.option("--out", "out", required=True, type=click.Path(file_okay=False), help="Output directory (tune.db, best.toml).")
@click.option("--trials", type=click.IntRange(min=1), default=50, show_default=True, help="Trials to add to the study.")
@click.option("--param", "params", multiple=True, metavar="GAIN",
              help="Gain to tune (repeat; default: the law's usual ones, e.g. sigma3 sigma4 sigma5 mu1 mu2).")
@click.option("--range", "ranges", multiple=True, metavar="GAIN=LO,HI", help="Search range of a gain (admissible values only).")
@click.option("--effort", type=float, default=0.0, show_default=True, help="Weight of the mean RMS torque (N m).")
@click.option("--chattering", type=float, default=0.0, show_default=True, help="Weight of the mean chattering index.")
@click.option("--effort-budget", type=float, default=None, metavar="N_M_PER_S",
              help="A trial whose chattering index (worst joint, mean over the draws) exceeds this is infeasible.")
@click.option("--draws", type=click.IntRange(min=0), default=0, show_default=True,
              help="Score each trial over this many seeded [uncertainty] draws (0: the config as it is).")
@click.option("--objective", "aggregate", type=click.Choice(["mean", "worst", "cvar"]), default="mean",
              show_default=True, help="How the draws' objectives combine.")
@click.option("--cvar-alpha", type=float, default=0.2, show_default=True, help="Share of worst draws CVaR averages.")
@click.option("--max-diverged", type=float, default=0.0, show_default=True,
              help="Reject gains whose diverged share of the draws exceeds this.")
@click.option("--seed", type=int, default=0, show_default=True, help="Sampler seed.")
@click.option("--workers", type=click.IntRange(min=1), default=1, show_default=True,
              help="Threads: trials at once, or with --draws the draws of a trial at once.")
@click.option("--set", "sets", multiple=True, metavar="KEY=VALUE", help="Override a key of CONFIG first.")
@_announcing
def tune(config: str, out: str, trials: int, params: tuple[str, ...], ranges: tuple[str, ...], effort: float,
         chattering: float, effort_budget: float | None, draws: int, aggregate: str, cvar_alpha: float, max_diverged: float, seed: int,
         workers: int, sets: tuple[str, ...]) -> None:
    """Tune the controller gains of CONFIG with Optuna (TPE) for
    sum RMS error + EFFORT * mean RMS torque + CHATTERING * mean chattering index,
    on the config itself or, with --draws N, over N seeded uncertainty draws (mean, worst or
    CVaR of the draws; gains diverging in more than --max-diverged of them are rejected).

    The study lives in OUT/tune.db (SQLite): the same command again adds trials to it. Diverging
    trials are pruned. Writes OUT/best.toml (run it with fosmc run), OUT/tune.json and
    OUT/trials.csv.
    """
    from .config import load_config
    from .tune import Objective, Robustness
    from .tune import tune as do_tune

    cfg = load_config(config, _overrides(sets))
    parsed = {}
    for item in ranges:
        name, _, values = item.partition("=")
        lo_hi = _numbers((values,), f"--range {name}")
        if len(lo_hi) != 2:
            _fail(f"--range {item!r}: expected GAIN=LO,HI, e.g. sigma3=0.1,1")
        parsed[name.strip()] = (lo_hi[0], lo_hi[1])
    robust = Robustness(draws=draws, aggregate=aggregate, cvar_alpha=cvar_alpha, max_diverged=max_diverged)
    with click.progressbar(length=trials, label=f"tuning {cfg.name}", file=sys.stderr, show_eta=True) as bar:
        seen = [0]

        def progress(done: int, total: int) -> None:
            bar.update(done - seen[0])
            seen[0] = done

        res = do_tune(cfg, out, trials=trials, params=list(params) or None, ranges=parsed,
                      objective=Objective(effort, chattering, effort_budget), robust=robust, seed=seed, workers=workers,
                      progress=progress)
    click.echo(f"{res['trials']} trials in the study ({res['complete']} converged, {res['pruned']} pruned); "
               f"best objective {res['best_value']:.6g}")
    click.echo(json.dumps(res["best_params"]))
    click.echo(f"wrote {res['best_config']}")


def _duration(seconds: float) -> str:
    """A rough duration in the unit a person reads it in."""
    for unit, size in (("days", 86400.0), ("h", 3600.0), ("min", 60.0)):
        if seconds >= 2 * size:
            return f"{seconds / size:.0f} {unit}"
    return f"{seconds:.0f} s"


def _numbers(items: tuple[str, ...], name: str) -> list[float]:
    """Finite values given as repeated options and/or comma- or space-separated lists."""
    out = []
    for item in items:
        for part in item.replace(",", " ").split():
            try:
                value = float(part)
            except ValueError:
                _fail(f"{name}: {part!r} is not a number")
            if not math.isfinite(value):
                _fail(f"{name}: {part!r} is not a finite number")
            out.append(value)
    return out


@main.command(epilog="\b\nExamples:\n  fosmc warmup\n  fosmc warmup --all")
@click.option("--all", "all_laws", is_flag=True, help="Also the hardware run, every built-in law (explicit and implicit), the Python-driven engine and RealTimeController, not only the paper run and its baseline.")
def warmup(all_laws: bool) -> None:
    """Compile the kernels a run needs, once per machine and install (about a minute on 2 cores
    from an empty cache; seconds once they are cached): `make reproduce` and `make test` do it
    first."""
    from .warmup import tasks, warmup as do_warmup

    total = len(tasks(all_laws))
    t0 = time.perf_counter()
    with click.progressbar(length=total, label="compiling fosmc's kernels", file=sys.stderr,
                           item_show_func=lambda label: label) as bar:
        def progress(task, i, n):
            bar.update(1 if i else 0, task.label)

        done = do_warmup(all_laws, progress=progress)
        bar.update(1)
    slowest = max(done, key=lambda d: d[1])
    click.echo(f"{len(done)} kernel sets ready in {time.perf_counter() - t0:.1f} s (slowest: {slowest[0]}, "
               f"{slowest[1]:.1f} s)")


@main.group(epilog="\b\nExamples:\n  fosmc model inspect examples/arm6/arm6.urdf\n  fosmc model inspect examples/arm6/arm6.xml --q 0,0.5,1,0,0,0 --json")
def model() -> None:
    """Check robot models (URDF through Pinocchio, MJCF through MuJoCo)."""


@main.group(epilog="\b\nExamples:\n  fosmc export data runs/hardware --format mat\n  fosmc export c hardware --out build/hardware-c")
def export() -> None:
    """Take results and controllers out of fosmc: `fosmc export data RUN_DIR --format csv|mat|parquet`,
    `fosmc export c CONFIG --out DIR`."""


@export.command("c", epilog="\b\nExamples:\n  fosmc export c hardware --out build/hardware-c\n  fosmc export c examples/arm6/config.toml --set plant.kind=pinocchio --set plant.model=examples/arm6/arm6.urdf --out build/arm6-c\n  cc -std=c99 -O2 -c build/hardware-c/fosmc_controller.c build/hardware-c/fosmc_params.c\n\n" + EXIT_CODES)
@click.argument("config_name", metavar="CONFIG")
@click.option("--out", "out", required=True, type=click.Path(), help="The directory to write (a new one, or an earlier export with --overwrite).")
@click.option("--set", "sets", multiple=True, metavar="KEY=VALUE", help="Override a config key; VALUE is a TOML value.")
@click.option("--overwrite", is_flag=True, help="Replace an earlier export in --out.")
@click.option("--check", is_flag=True, help="Also compile it with the system C compiler (C99, -Wall -Wextra -Wpedantic -Werror), in double and float.")
@_announcing
def export_c_cmd(config_name: str, out: str, sets: tuple[str, ...], overwrite: bool, check: bool) -> None:
    """Write CONFIG's controller (law, estimator, reference, nominal model, actuator box) as a
    self-contained C99 library in --out: fosmc_controller.h/.c, fosmc_layout.h, fosmc_params.c.
    Two calls run it: fosmc_init(&s), then fosmc_step(&s, t, q, dq, tau) once per control
    period (docs/deploy.md)."""
    from .c_export import export_c
    from .config import load_config

    done = export_c(load_config(config_name, _overrides(sets)), out, overwrite=overwrite)
    i = done.info
    click.echo(f"wrote {done.path}: {i['law']} ({i['discretization']}), {i['joints']} joints, period "
               f"{i['control_dt']:g} s, estimator {i['estimator']}; state {i['state_bytes']} bytes")
    if check:
        import tempfile

        from .c_library import compile_objects

        for real in ("double", "float"):
            with tempfile.TemporaryDirectory() as tmp:
                compile_objects(done.path, real=real, out=Path(tmp))
        click.echo("compiles warning-free with -std=c99 -O2 -Wall -Wextra -Wpedantic -Werror (double and float)")


@export.command("data", epilog="\b\nExamples:\n  fosmc export data runs/hardware --format mat\n  fosmc export data runs/hardware --format csv --out hardware.csv\n  fosmc export data studies/beta --format mat --out beta.mat")
@click.argument("source", type=click.Path(exists=True, file_okay=False))
@click.option("--format", "fmt", required=True, type=click.Choice(["csv", "mat", "parquet"]),
              help="csv (one column per signal and joint, units in the header), mat (a struct MATLAB loads), parquet.")
@click.option("--out", "out", default=None, type=click.Path(), help="The file to write (default: beside SOURCE, SOURCE.<format>).")
@click.option("--overwrite", is_flag=True, help="Replace an existing --out file.")
def export_data_cmd(source: str, fmt: str, out: str | None, overwrite: bool) -> None:
    """Write the run in SOURCE (a `fosmc run` directory) or the study in SOURCE (a `fosmc sweep`
    directory) as CSV, MATLAB .mat or Parquet: every logged signal with its units and joint names
    (a run's .mat also holds its RunInfo, summary and config)."""
    from .export import export_data

    path = export_data(source, fmt, out, overwrite=overwrite)
    click.echo(f"wrote {path}")


@model.command("inspect", epilog="\b\nExamples:\n  fosmc model inspect examples/paper-arm/arm.urdf --gravity 0,-9.8,0 --q 0.5,2\n  fosmc model inspect examples/arm3/arm3.xml --q 0.1 --q 0.2 --q 0.3 --dq 1,0,0 --json\n  fosmc model inspect examples/arm7-gripper/arm7.urdf --lock finger_left=0.02 --lock finger_right=0.02")
@click.argument("path", type=click.Path(exists=True, dir_okay=False))
@click.option("--q", "q", multiple=True, metavar="Q", help="Joint positions: repeat, or give a list like 0.1,0.2 (default 0).")
@click.option("--dq", "dq", multiple=True, metavar="DQ", help="Joint velocities, like --q (default 0).")
@click.option("--gravity", default=None, metavar="GX,GY,GZ", help="World gravity (default: Pinocchio's -9.81 z / the MJCF's).")
@click.option("--lock", "lock", multiple=True, metavar="JOINT[=VALUE]",
              help="Freeze a joint at a position (rad or m; without one: 0, or its nearer limit), as "
                   "plant.locked_joints does; repeat for several. Naming either joint of a <mimic> pair freezes both.")
@click.option("--json", "as_json", is_flag=True, help="Print JSON instead of text.")
def model_inspect(path: str, q: tuple[str, ...], dq: tuple[str, ...], gravity: str | None, lock: tuple[str, ...],
                  as_json: bool) -> None:
    """Print the joints of the model at PATH (types and the file's position, velocity and effort
    limits) and M, C (matrix), G and C dq + G at (q, dq). Continuous joints take their angle.

    A .urdf is read by Pinocchio (fosmc[pinocchio]), anything else by MuJoCo (fosmc[mujoco]).
    """
    from .models.inspect import format_report, inspect_model

    g = _numbers((gravity,), "--gravity") if gravity else None
    if g is not None and len(g) != 3:
        _fail("--gravity needs 3 values, e.g. 0,0,-9.81")
    locked: dict[str, float | None] = {}
    for item in lock:
        name, sep, value = item.partition("=")
        if not name:
            _fail(f"--lock {item!r}: expected JOINT or JOINT=VALUE, e.g. --lock finger_left=0.02")
        locked[name] = _numbers((value,), f"--lock {name}")[0] if sep else None
    info = inspect_model(path, _numbers(q, "--q"), _numbers(dq, "--dq"), gravity=g, locked=locked)
    click.echo(json.dumps(info, indent=2) if as_json else format_report(info))


if __name__ == "__main__":  # pragma: no cover
    main()
