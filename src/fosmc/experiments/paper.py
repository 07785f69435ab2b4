"""Section 5 of the paper: Table 3, Figures 3-8, sensitivity runs and a report.

Every run is the built-in ``paper`` config with a few overrides, so each one can be repeated
by hand with ``fosmc run paper --set KEY=VALUE ...``.
"""

from __future__ import annotations

import csv
import json
import time
from dataclasses import dataclass
from pathlib import Path
from typing import Any, Callable

import numpy as np

from .. import metrics, plots
from ..config import load_config
from ..many import run_many
from ..outputs import write_run
from ..result import Result
from ..simulate import versions

PRINTED_TABLE3 = {
    "AFoIFxTSM": {"e11_rms": 0.0079, "e12_rms": 0.0136, "sum_rms": 0.0215, "sum_rms_as_printed": 0.0125},
    "AFTFOSMC": {"e11_rms": 0.0093, "e12_rms": 0.0153, "sum_rms": 0.0246, "sum_rms_as_printed": 0.0246},
}


@dataclass(frozen=True)
class PaperRun:
    key: str
    label: str
    overrides: dict[str, Any]
    purpose: str


RUNS = (
    PaperRun("proposed", "AFoIFxTSM", {}, "Table 3, Figs. 3-8 (beta = 0.99)"),
    PaperRun("aftfosmc", "AFTFOSMC (R-B)", {"controller.kind": "aftfosmc"}, "Table 3 baseline, Figs. 4-8"),
    PaperRun("beta_0.9", "beta = 0.9", {"controller.beta": 0.9}, "Fig. 3"),
    PaperRun("beta_0.8", "beta = 0.8", {"controller.beta": 0.8}, "Fig. 3"),
    PaperRun("ablation", "ablation R-A", {"controller.kind": "ablation"}, "alternative baseline R-A (docs/controllers.md)"),
    PaperRun("eta_20", "eta = 20 (text)", {"controller.eta1": 20.0, "controller.eta2": 20.0, "controller.eta3": 20.0},
            "sensitivity: eta-bar printed in the text"),
    PaperRun("masses_additive", "m = m0 + m^", {"plant.masses": [0.9, 2.7]}, "sensitivity: additive mass reading"),
    PaperRun("m11_printed", "printed M11", {"plant.m11": "printed"}, "sensitivity: the paper's M11 typo"),
    PaperRun("gl", "GL operators", {"controller.fractional_method": "gl"}, "cross-check: fast Grunwald-Letnikov"),
    PaperRun("oustaloup", "Oustaloup operators", {"controller.fractional_method": "oustaloup"},
            "cross-check: Oustaloup filters (FOMCON defaults)"),
)

# What the reproduction assumes where the paper is silent or ambiguous, numbered as in
# docs/reproduction.md (the report cites them by row).
ASSUMPTIONS = (
    ("1-3", "Signs, norms and the signed power as restored: x^[a] = |x|^a sign(x), Euclidean norms."),
    ("4", "D^(beta-1) is the RL integral of order 1 - beta with zero history; D^beta is its time derivative."),
    ("5", "M11 uses m2 (l1^2 + r2^2) (the printed m1 (r1^2 + l1^2) is a typo; run 'm11_printed' shows its effect)."),
    ("6", "The printed C(q, q') is already the vector C q'."),
    ("7", "True masses m = (0.5, 1.5), nominal (0.4, 1.2); J, l, r exact (run 'masses_additive' uses 0.9, 2.7)."),
    ("8", "eta-bar = 0.1 from Table 1 (run 'eta_20' uses the text's 20)."),
    ("9-10", "Trajectory constants and q(0) = (0.5, 2.0) as printed."),
    ("11", "q'(0) = 0, xi_hat(0) = 0, integrals and fractional history start at zero."),
    ("12", "Horizon T = 10 s; RMS over all samples of [0, 10] s (an RMS over [0, 9] s is also listed)."),
    ("13", "h = 1e-4 s, controller sampled and held, plant by RK4 with tau_d continuous; fractional "
           "operators by the SOE product-integration scheme (GL and Oustaloup as cross-checks)."),
    ("14", "Table 3's third row is the sum of the two RMS values (0.0125 is a transposition of 0.0215)."),
    ("15", "AFTFOSMC is the reconstruction R-B with gains mapped from the proposed method (not tuned)."),
    ("17", "Fig. 3 uses the adaptive law with the Table 1 gains."),
    ("18", "Plain sign(s), no boundary layer."),
    ("19", "The Theta_i of eq. (38) are not needed: T4 is state-dependent and is not evaluated."),
    ("20", "The torque peak at t = 0 depends on the operator's step-0 value; it is reported, not matched."),
)


def _rel(ours: float, printed: float) -> float:
    return (ours - printed) / printed


def table3(results: dict[str, Result]) -> dict[str, dict[str, float]]:
    rows = {}
    for method, key in (("AFoIFxTSM", "proposed"), ("AFTFOSMC", "aftfosmc")):
        e = metrics.rms(results[key].e1)
        ours = {"e11_rms": float(e[0]), "e12_rms": float(e[1]), "sum_rms": float(e.sum())}
        printed = PRINTED_TABLE3[method]
        rows[method] = {
            **ours,
            **{f"{k}_printed": printed[k] for k in ("e11_rms", "e12_rms", "sum_rms")},
            "sum_rms_as_printed": printed["sum_rms_as_printed"],
            **{f"{k}_rel_dev": _rel(ours[k], printed[k]) for k in ours},
        }
    return rows


def _write_table3(rows: dict[str, dict[str, float]], out: Path) -> None:
    (out / "table3.json").write_text(json.dumps(rows, indent=2))
    keys = ["e11_rms", "e12_rms", "sum_rms"]
    with open(out / "table3.csv", "w", newline="") as fh:
        w = csv.writer(fh)
        w.writerow(["method", "metric", "ours", "printed", "rel_dev"])
        for method, row in rows.items():
            for k in keys:
                w.writerow([method, k, f"{row[k]:.6f}", row[f"{k}_printed"], f"{row[f'{k}_rel_dev']:+.4f}"])
    lines = ["| metric | AFoIFxTSM (ours) | printed | dev. | AFTFOSMC R-B (ours) | printed | dev. |",
             "|---|---|---|---|---|---|---|"]
    names = {"e11_rms": "e11 RMS", "e12_rms": "e12 RMS", "sum_rms": "e11 RMS + e12 RMS"}
    for k in keys:
        p, b = rows["AFoIFxTSM"], rows["AFTFOSMC"]
        lines.append(
            f"| {names[k]} | {p[k]:.4f} | {p[k + '_printed']:.4f} | {100 * p[k + '_rel_dev']:+.1f} % "
            f"| {b[k]:.4f} | {b[k + '_printed']:.4f} | {100 * b[k + '_rel_dev']:+.1f} % |"
        )
    lines.append("")
    lines.append("The paper prints 0.0125 for the proposed method's third row; 0.0079 + 0.0136 = 0.0215 "
                 "is compared instead (a digit transposition).")
    (out / "table3.md").write_text("\n".join(lines) + "\n")


def _fig3_numbers(results: dict[str, Result]) -> list[dict[str, Any]]:
    rows = []
    for key, beta in (("beta_0.8", 0.8), ("beta_0.9", 0.9), ("proposed", 0.99)):
        r = results[key]
        late = r.t >= 0.5 * r.t[-1]
        rows.append({
            "beta": beta,
            "e_rms": metrics.rms(r.e1).tolist(),
            "max_abs_e_second_half": np.max(np.abs(r.e1[late]), axis=0).tolist(),
            "e_final": r.e1[-1].tolist(),
            "settling_time_1e-3": metrics.settling_time(r.t, r.e1, 1e-3),
        })
    return rows


def _chattering_windows(r: Result, start: float = 1.0) -> dict[str, Any]:
    """Total variation of tau in each whole second after ``start``: median and worst window."""
    edges = np.arange(start, r.t[-1] + 1e-9, 1.0)
    tv = [np.abs(np.diff(r.tau[(r.t >= a) & (r.t < a + 1.0)], axis=0)).sum(0) for a in edges[:-1]]
    if not tv:
        return {"median": [None] * r.tau.shape[1], "worst": [None] * r.tau.shape[1], "worst_window": None}
    tv = np.array(tv)
    worst = int(np.argmax(tv.sum(1)))
    return {"median": np.median(tv, 0).tolist(), "worst": tv[worst].tolist(),
            "worst_window": [float(edges[worst]), float(edges[worst] + 1.0)]}


def _fmt_list(v, fmt="{:.3g}") -> str:
    return "(" + ", ".join("-" if x is None else fmt.format(x) for x in v) + ")"


def _report(out: Path, rows, summaries, fig3, failures, wall, t1, chatter) -> None:
    p, b = rows["AFoIFxTSM"], rows["AFTFOSMC"]
    within = all(abs(p[f"{k}_rel_dev"]) <= 0.10 for k in ("e11_rms", "e12_rms"))
    worse = b["e11_rms"] > p["e11_rms"] and b["e12_rms"] > p["e12_rms"]
    L = ["# Reproduction of Section 5 (Ahmed, Azar, Tounsi, Ibraheem, Fractal Fract. 2023, 7(10), 712)", ""]
    L += [f"Wall time: {wall:.1f} s. Versions: " + ", ".join(f"{k} {v}" for k, v in versions().items()) + ".", ""]
    L += ["## Table 3", "", (out / "table3.md").read_text(), ""]
    L += [f"* Proposed method within 10 % of the printed e11 and e12 RMS: **{'yes' if within else 'no'}**.",
          f"* AFTFOSMC (reconstruction R-B) worse than the proposed method on both joints: **{'yes' if worse else 'no'}**.",
          f"* RMS over [0, 9] s instead of [0, 10] s: {_fmt_list(summaries['proposed']['e_rms_9s'], '{:.5f}')} "
          "(the printed values sit between the two horizons).",
          f"* Analytic reaching-time bound T1 of eq. (23): {t1:.4f} s (not printed in the paper).", ""]
    L += ["## Fig. 6: is the control input chatter-free?", "",
          "Total variation of the torque in each whole second after t = 1 s (N m per second):", "",
          "| method | median window | worst window | worst window at |", "|---|---|---|---|"]
    for name, c in chatter.items():
        at = "-" if c["worst_window"] is None else f"[{c['worst_window'][0]:g}, {c['worst_window'][1]:g}) s"
        L.append(f"| {name} | {_fmt_list(c['median'])} | {_fmt_list(c['worst'])} | {at} |")
    L += ["", "A median of a few N m per second is the smooth tracking torque; a worst window orders of magnitude "
          "above the median is a burst of sampled-loop chattering (sign and s^[gamma1] switching at every step, "
          "amplified by the sigma3 D^beta feedthrough).", ""]
    L += ["## Fig. 3: the beta claim (assumption row 16)", "",
          "The paper says beta = 0.8 and 0.9 do not reach zero tracking error. Measured here:", "",
          "| beta | e RMS | max abs e, second half of the run | settling time (1e-3 rad) |", "|---|---|---|---|"]
    for r in fig3:
        L.append(f"| {r['beta']} | {_fmt_list(r['e_rms'], '{:.5f}')} | {_fmt_list(r['max_abs_e_second_half'], '{:.2e}')} "
                 f"| {_fmt_list(r['settling_time_1e-3'], '{:.3f}')} |")
    converged = all(max(r["max_abs_e_second_half"]) < 1e-4 for r in fig3)
    L += ["", ("**Discrepancy, not reproduced:** all three orders converge to near-zero error with nearly equal RMS. "
               "The effect in the paper's figure is probably an artefact of its fractional-order block or of using "
               "beta inconsistently between the surface (9) and the law (13); it is reported, not tuned for."
               if converged else "At least one of beta = 0.8, 0.9 keeps an error above 1e-4 rad in the second half of the run here."), ""]
    L += ["## All runs", "", "| run | purpose | e RMS | settling (s) | peak tau | chattering (N m/s, t > 1 s) | xi final | status |",
          "|---|---|---|---|---|---|---|---|"]
    for spec in RUNS:
        s = summaries.get(spec.key)
        if s is None:
            L.append(f"| {spec.key} | {spec.purpose} | - | - | - | - | - | failed: {failures.get(spec.key, '')} |")
            continue
        L.append(f"| {spec.key} | {spec.purpose} | {_fmt_list(s['e_rms'], '{:.5f}')} | {_fmt_list(s['settling_time'], '{:.3f}')} "
                 f"| {_fmt_list(s['tau_peak'], '{:.3g}')} | {_fmt_list(s['chattering'], '{:.3g}')} "
                 f"| {_fmt_list(s['xi_final'], '{:.3g}')} | {s['status']} |")
    L += ["", "Repeat any run with `fosmc run paper --set KEY=VALUE`; the overrides are in `runs/<run>/config.toml`.", ""]
    L += ["## Assumptions used (numbered as in docs/reproduction.md)", ""]
    L += [f"* row {row}: {text}" for row, text in ASSUMPTIONS]
    L += ["", "## Figures", ""]
    for name in ("fig3", "fig4", "fig5", "fig6a", "fig6b", "fig7", "fig8"):
        L.append(f"![{name}]({name}.png)")
    (out / "report.md").write_text("\n".join(L) + "\n")


def reproduce(out: str | Path, *, progress: Callable[[str, int, int], None] | None = None,
              t_final: float | None = None) -> dict[str, Any]:
    """Run every PaperRun, write table3.{md,csv,json}, figures (PNG+PDF), report.md, runs/*/summary.json.

    ``t_final`` shortens every run (for quick checks only; Table 3 needs the default 10 s).
    """
    out = Path(out)
    out.mkdir(parents=True, exist_ok=True)
    start = time.perf_counter()
    results: dict[str, Result] = {}
    summaries: dict[str, dict[str, Any]] = {}
    failures: dict[str, str] = {}
    configs = [load_config("paper", {**spec.overrides, **({} if t_final is None else {"sim.t_final": t_final})})
               for spec in RUNS]

    def announce(done: int, total: int) -> None:  # runs go one at a time, in the order of RUNS
        if progress and done < total:
            progress(RUNS[done].key, done, total)

    announce(0, len(RUNS))
    records = run_many(configs, backend="serial", logging="full", progress=announce)
    for spec, cfg, rec in zip(RUNS, configs, records):
        run_dir = out / "runs" / spec.key
        if rec.status != "ok":
            if rec.result is not None:
                rec.result.save(run_dir)
            failures[spec.key] = rec.message
            continue
        r = rec.result.replace(label=spec.label)
        results[spec.key] = r
        s = dict(rec.summary, label=spec.label, e_rms_9s=metrics.rms(r.e1[r.t <= 9.0 + 1e-9]).tolist())
        summaries[spec.key] = s
        write_run(r, cfg, run_dir, with_plots=False, summary=s)
    if progress:
        progress("figures", len(RUNS), len(RUNS))
    for key in ("proposed", "aftfosmc", "beta_0.9", "beta_0.8"):
        if key not in results:
            raise RuntimeError(f"the '{key}' run failed, cannot build Table 3: {failures.get(key)}")
    rows = table3(results)
    _write_table3(rows, out)
    pair = {"AFoIFxTSM": results["proposed"], "AFTFOSMC (R-B)": results["aftfosmc"]}
    betas = {"beta = 0.8": results["beta_0.8"], "beta = 0.9": results["beta_0.9"], "beta = 0.99": results["proposed"]}
    figures = {
        "fig3": plots.fig3_beta(betas), "fig4": plots.fig4_positions(pair), "fig5": plots.fig5_errors(pair),
        "fig6a": plots.fig6_torque(pair, 0), "fig6b": plots.fig6_torque(pair, 1),
        "fig7": plots.fig7_surfaces(pair), "fig8": plots.fig8_estimates(pair),
    }
    for name, fig in figures.items():
        plots.save_figure(fig, out / name, ("png", "pdf"))
    fig3 = _fig3_numbers(results)
    (out / "fig3.json").write_text(json.dumps(fig3, indent=2))
    wall = time.perf_counter() - start
    chatter = {"AFoIFxTSM": _chattering_windows(results["proposed"]),
               "AFTFOSMC (R-B)": _chattering_windows(results["aftfosmc"])}
    (out / "chattering.json").write_text(json.dumps(chatter, indent=2))
    _report(out, rows, summaries, fig3, failures, wall, results["proposed"].info.t1_bound, chatter)
    return {"table3": rows, "fig3": fig3, "chattering": chatter, "failures": failures, "wall_time": wall}
