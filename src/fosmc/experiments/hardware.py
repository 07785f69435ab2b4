"""``fosmc claims hardware``: which law survives a real loop, measured side by side.

Four laws: AFoIFxTSM as published (explicit), AFoIFxTSM semi-implicit, the AFTFOSMC
reconstruction R-B as it is (explicit), and R-B with the same semi-implicit treatment. Seven
studies, each a resumable [`fosmc.sweep`][fosmc.sweep] study in ``<out>/hardware/<name>/``:

* ``step``        the control period h in {1e-4 ... 5e-3} s (plant at 1e-4 s), no limits;
* ``limit``       the torque box |tau| <= {none, 40, 30, 20} N m at h = 1e-4 s;
* ``mass``        the plant's masses and inertias F in {0.45 ... 2} times the model's, at
                  h = 1e-4 and 1e-3 s; linearised predictions: the explicit law is stable for
                  F > a (a = sigma3 h^(1-beta)/Gamma(2-beta), the fractional term's feedthrough),
                  the implicit one for lambda(M^-1 M0) = 1/F < 2, i.e. F > 1/2;
* ``initial``     initial errors of +-3 and +-10 rad (every sign combination), without a limit
                  and under 40 N m, 30 s at h = 1e-4 s;
* ``switching``   sign switching with eta_bar in {0.1, 20}: chattering index and the adaptive
                  estimates over 100 s, with and without a 5 N m disturbance step at 50 s;
* ``montecarlo``  +-30 % mass/inertia and a 0-0.5 kg payload on the ``hardware`` config;
* ``estimator``   the ``hardware`` config's law with each estimator (``ESTIMATORS``) x encoder
                  resolution (2^12 ... 2^20 counts per revolution) x delay (0, 1, 2 periods):
                  chattering, max |e| over the second half, RMS torque.

The implicit laws run with ``startup = "ramp"`` and ``adapt_dead_zone = 0.05`` (``hardware``'s:
above the steady ||s|| of these loops, so the estimates adapt only to errors the gain cannot
hold); where a torque box acts, with the reference governor
(``governor_acceleration = 2``). On ``hardware`` they use that config's settings. Verdicts are
computed from the tables against the targets of the issue that asked for this study, whichever
way they come out.
"""

from __future__ import annotations

import json
import math
from dataclasses import dataclass
from pathlib import Path
from typing import Any

import numpy as np
from matplotlib.figure import Figure

from ..controllers.integral_surface import feedthrough_ratio
from ..sweep import StudySpec
from .text import markdown_table, number

LAW_KEY = "controller.kind,controller.discretization,controller.startup,controller.adapt_dead_zone"
LAWS = {  # label -> the linked values of LAW_KEY
    "AFoIFxTSM explicit": ["afoifxtsm", "explicit", "kick", 0.0],
    "AFoIFxTSM implicit": ["afoifxtsm", "implicit", "ramp", 0.05],
    "AFTFOSMC explicit": ["aftfosmc", "explicit", "kick", 0.0],
    "AFTFOSMC implicit": ["aftfosmc", "implicit", "ramp", 0.05],
}
COLORS = dict(zip(LAWS, ("tab:blue", "tab:green", "tab:red", "tab:orange")))
BOX_KEY = "actuator.torque_limit,controller.governor_acceleration"
ETA_KEY = "controller.eta1,controller.eta2,controller.eta3"
STEP_KEY = "disturbance.step,disturbance.step_time"
STEPS = [1e-4, 2e-4, 5e-4, 1e-3, 2e-3, 5e-3]
LIMITS = [None, 40.0, 30.0, 20.0]
SCALES = [0.45, 0.5, 0.55, 0.7, 0.85, 1.0, 1.5, 2.0]
OFFSETS = [(a * x, b * x) for x in (3.0, 10.0) for a in (1, -1) for b in (1, -1)]
QD0 = (0.65, 1.75)  # the paper reference at t = 0
EST_KEY = ("estimator.kind,estimator.cutoff,estimator.accel_noise,estimator.disturbance_noise,estimator.lipschitz,"
           "estimator.predict_delay")
ESTIMATORS = {  # label -> the linked values of EST_KEY (each tuned by hand on hardware; docs/real-arm.md)
    "difference, 50 Hz": ["difference", 50.0, None, None, None, False],
    "levant, L = 1000": ["levant", None, None, None, 1000.0, False],
    "kalman, 0.3 rad/s²": ["kalman", None, 0.3, None, None, True],
    "eso (hardware's)": ["eso", None, 0.02, 1.0, None, True],
}
EST_COLORS = dict(zip(ESTIMATORS, ("tab:gray", "tab:purple", "tab:blue", "tab:green")))
COUNTS = [12, 14, 16, 20]  # encoder bits: 2^bits counts per revolution
DELAYS = [0, 1, 2]


def _spec(name: str, description: str, base: str = "paper", **kw) -> StudySpec:
    return StudySpec(name=f"hardware_{name}", description=description, base=base, **kw)


def studies(quick: bool) -> dict[str, StudySpec]:
    """The six studies (``quick``: short horizons, few points; indicative only)."""
    laws = list(LAWS.values())
    box = [[lim, 0.0 if lim is None else 2.0] for lim in LIMITS]
    t = (lambda full, short: short if quick else full)  # noqa: E731
    return {
        "step": _spec("step", "control period h, no limits", set={"sim.t_final": t(10.0, 2.0)},
                      grid={LAW_KEY: laws, "sim.control_dt": t(STEPS, [1e-4, 1e-3, 5e-3])}),
        "limit": _spec("limit", "torque box at h = 1e-4 s", set={"sim.t_final": t(10.0, 2.0)},
                       grid={LAW_KEY: laws, BOX_KEY: t(box, box[:2])}),
        "mass": _spec("mass", "plant/model mass-and-inertia scale F",
                      set={"sim.t_final": t(10.0, 2.0), "controller.nominal_masses": [0.5, 1.5]},
                      grid={LAW_KEY: laws, "uncertainty.mass_scale,uncertainty.inertia_scale":
                            [[F, F] for F in t(SCALES, [0.5, 0.85, 1.0])], "sim.control_dt": [1e-4, 1e-3]}),
        "initial": _spec("initial", "initial errors of +-3 and +-10 rad, no limit and 40 N m",
                         set={"sim.t_final": t(30.0, 12.0)},
                         grid={LAW_KEY: laws, "initial.q0": [[QD0[0] + a, QD0[1] + b] for a, b in
                                                             t(OFFSETS, OFFSETS[::4])],
                               BOX_KEY: [box[0], box[1]]}),
        "switching": _spec("switching", "sign switching: chattering and xi_hat over 100 s, with and without a step",
                           set={"sim.t_final": t(100.0, 20.0), "sim.log_every": 10},
                           grid={LAW_KEY: laws, ETA_KEY: [[0.1] * 3, [20.0] * 3],
                                 STEP_KEY: [[None, None], [[5.0, 5.0], t(50.0, 10.0)]]}),
        "montecarlo": _spec("montecarlo", "+-30 % mass/inertia and payload Monte Carlo on hardware", base="hardware",
                            n=t(500, 20), seed=0,
                            set={"uncertainty.mass": 0.3, "uncertainty.inertia": 0.3,
                                 "uncertainty.payload_com": [1.0, 0.0, 0.0]},
                            grid={"controller.kind,controller.discretization": [v[:2] for v in laws]},
                            random={"uncertainty.seed": {"integers": [0, 1_000_000_000]},
                                    "uncertainty.payload_mass": {"uniform": [0.0, 0.5]}}),
        "estimator": _spec("estimator", "estimator x encoder resolution x delay on hardware", base="hardware",
                           set={"sim.t_final": t(10.0, 4.0)},
                           grid={"controller.kind,controller.discretization": [LAWS["AFoIFxTSM implicit"][:2]],
                                 EST_KEY: list(ESTIMATORS.values()),
                                 "sensor.q_resolution": [2 * math.pi / 2**b for b in t(COUNTS, [14, 16])],
                                 "sensor.delay": t(DELAYS, [0, 1])}),
    }


# --- reading the tables -------------------------------------------------------------------------
def law_of(df) -> list[str]:
    names = {(v[0], v[1]): k for k, v in LAWS.items()}
    return [names[(k, d)] for k, d in zip(df["controller.kind"], df["controller.discretization"])]


def _max(df, prefix: str) -> np.ndarray:
    cols = [c for c in df.columns if c.startswith(prefix + "_") and c[len(prefix) + 1 :].isdigit()]
    return df[cols].max(axis=1, skipna=False).to_numpy(dtype=float)


def _prepare(df):
    d = df.copy()
    d["law"] = law_of(d)
    d["ok"] = d["status"] == "ok"
    d["late"] = _max(d, "e_peak_late")
    d["settle"] = _max(d, "settling_time")
    d["converged"] = d["ok"] & np.isfinite(d["settle"])  # within BAND from some time to the end
    return d


def _value(v):
    """A table cell as the override it was (lists are stored as JSON text)."""
    return json.loads(v) if isinstance(v, str) and v[:1] in "[{" else v


def _missing(v) -> bool:
    return v is None or (isinstance(v, float) and math.isnan(v))


def _limit_label(v) -> str:
    return "none" if _missing(v) else f"{float(v):g} N m"


def _largest(values) -> float | None:
    """The largest finite value (None when there is none: nothing settled)."""
    v = np.asarray(values, dtype=float)
    v = v[np.isfinite(v)]
    return float(v.max()) if v.size else None


# --- verdict thresholds (the targets the study checks the implicit law against) -------------------
STEP_RMS_SPREAD = 0.10  # its Σ RMS at h = 1 ms within this share of its value at 1e-4 s
EXPLICIT_MATCH = 0.05  # at h = 1e-4 s, its Σ RMS within this share of the published (explicit) law's
MASS_EDGE = 0.55  # it converges for every plant at least this heavy (F = plant / model)
DEADLINES = {"none": {3.0: 5.0, 10.0: 5.0}, "40 N m": {3.0: 10.0, 10.0: 30.0}}  # s to |e| <= 1e-3, by error
OVERSHOOT_MAX = 0.1  # rad, under the box
CHATTERING_RATIO = 0.01  # its chattering index at most this share of the explicit law's
XI_DRIFT_MAX = 0.01  # its estimates change less than this share over the last half of 100 s
RESETTLE_MAX = 5.0  # s after a disturbance step, its estimates within 1 % of their final value
SMOOTH_CHATTERING = 500.0  # N m/s per joint: hardware's estimator at 2^16 counts, one period of delay ...
SMOOTH_LATE = 5e-4  # rad: ... at this accuracy over the second half
COARSE_BITS, COARSE_LATE = 14, 2e-3  # every delay at 2^14 counts still within this
ESTIMATOR_GAIN = 10.0  # hardware's estimator chatters at least this many times less than the differenced velocity


@dataclass(frozen=True)
class Check:
    """One target: the sentence the report prints (with its ✓/✗) and whether it is met."""

    text: str
    met: bool


def _mark(met: bool) -> str:
    return "✓" if met else "✗"


@dataclass(frozen=True)
class StudyFacts:
    """What one study measured: ``table`` (per law or case, the numbers facts.json keeps), the
    report's table (``header``, ``rows``) and the target checks."""

    table: dict[str, Any]
    header: list[str]
    rows: list[list[str]]
    checks: list[Check]


# --- the studies: facts (from the table), then the figure -------------------------------------------
def _step_facts(d) -> StudyFacts:
    rows, facts = [], {}
    for law in LAWS:
        k = d[d["law"] == law].sort_values("sim.control_dt")
        facts[law] = {float(h): (float(r) if ok else None) for h, r, ok in zip(k["sim.control_dt"], k["sum_rms"], k["ok"])}
        rows.append([law] + [number(facts[law][h]) if facts[law][h] is not None else "diverged"
                             for h in sorted(facts[law])])
    imp, exp = facts["AFoIFxTSM implicit"], facts["AFoIFxTSM explicit"]
    checks = []
    if all(v is not None for v in imp.values()):
        checks.append(Check(f"implicit converges at every h ({', '.join(f'{h:g}' for h in sorted(imp))} s): ✓", True))
    else:
        checks.append(Check(f"implicit diverges at h = {[h for h, v in imp.items() if v is None]}: ✗", False))
    if 1e-4 in imp and 1e-3 in imp and imp[1e-4] and imp[1e-3]:
        r = imp[1e-3] / imp[1e-4] - 1
        met = abs(r) <= STEP_RMS_SPREAD
        checks.append(Check(f"implicit RMS at 1 ms within {STEP_RMS_SPREAD * 100:g} % of its 1e-4 value: {r:+.1%} "
                            f"{_mark(met)}", met))
    if imp.get(1e-4) and exp.get(1e-4):
        r = imp[1e-4] / exp[1e-4] - 1
        met = abs(r) <= EXPLICIT_MATCH
        checks.append(Check(f"implicit at h = 1e-4 within {EXPLICIT_MATCH * 100:g} % of the explicit law's RMS: "
                            f"{r:+.2%} {_mark(met)}", met))
    header = ["law"] + [f"h = {h:g}" for h in sorted(next(iter(facts.values())))]
    return StudyFacts(facts, header, rows, checks)


def _step_figure(d) -> Figure:
    fig = Figure(figsize=(6.5, 3.8), layout="constrained")
    ax = fig.subplots()
    for law in LAWS:
        k = d[d["law"] == law].sort_values("sim.control_dt")
        ok = k[k["ok"]]
        ax.loglog(ok["sim.control_dt"], ok["sum_rms"], "o-", color=COLORS[law], label=law)
        bad = k[~k["ok"]]
        ax.plot(bad["sim.control_dt"], np.full(len(bad), 1.0), "x", color=COLORS[law], ms=9)
    ax.set_xlabel("control period h (s)")
    ax.set_ylabel("Σ RMS error (rad); x: diverged")
    ax.grid(alpha=0.3, which="both")
    ax.legend(fontsize=8)
    return fig


def _limits(d):
    d = d.copy()
    d["limit"] = [_limit_label(v) for v in d["actuator.torque_limit"]]
    d["sat"] = _max(d, "saturation_fraction")
    order = [_limit_label(v) for v in LIMITS if _limit_label(v) in set(d["limit"])]
    return d, order


def _limit_facts(d) -> StudyFacts:
    d, order = _limits(d)
    rows, facts = [], {}
    for law in LAWS:
        k = d[d["law"] == law].set_index("limit")
        facts[law] = {lim: {"status": str(k.loc[lim, "status"]), "converged": bool(k.loc[lim, "converged"]),
                            "sum_rms": float(k.loc[lim, "sum_rms"]), "saturated": float(k.loc[lim, "sat"])}
                      for lim in order if lim in k.index}
        rows.append([law] + [("lost" if not f["converged"] else f"{f['sum_rms']:.4g} ({f['saturated']:.1%})")
                             for f in (facts[law].get(lim, {"converged": False}) for lim in order)])
    imp = facts["AFoIFxTSM implicit"]
    met = all(f["converged"] for f in imp.values())
    checks = [Check(f"implicit converges under every box ({', '.join(order)}): " + _mark(met), met)]
    return StudyFacts(facts, ["law (Σ RMS, time saturated)"] + order, rows, checks)


def _limit_figure(d) -> Figure:
    d, order = _limits(d)
    fig = Figure(figsize=(6.5, 3.8), layout="constrained")
    ax = fig.subplots()
    for i, law in enumerate(LAWS):
        k = d[d["law"] == law].set_index("limit")
        vals = [float(k.loc[lim, "sum_rms"]) if lim in k.index and k.loc[lim, "converged"] else np.nan for lim in order]
        ax.bar(np.arange(len(order)) + 0.2 * i - 0.3, vals, width=0.2, color=COLORS[law], label=law)
    ax.set_xticks(range(len(order)), order)
    ax.set_ylabel("Σ RMS error (rad); missing: lost")
    ax.grid(alpha=0.3, axis="y")
    ax.legend(fontsize=8)
    return fig


def _converges_from(k) -> float | None:
    """The smallest scale F from which every larger scale converged (None: none does)."""
    for F in sorted(k["F"]):
        if set(k.loc[k["F"] >= F, "converged"]) == {True}:
            return F
    return None


def _mass_facts(d) -> StudyFacts:
    d = d.copy()
    d["F"] = d["uncertainty.mass_scale"].astype(float)
    rows, facts = [], {}
    for h in sorted(set(d["sim.control_dt"])):
        for law in LAWS:
            k = d[(d["law"] == law) & (d["sim.control_dt"] == h)].sort_values("F")
            edge = _converges_from(k)
            facts[f"{law} h={h:g}"] = {"converged": k.loc[k["converged"], "F"].to_numpy().tolist(), "from": edge}
            rows.append([law, f"{h:g}", "none" if edge is None else f"F ≥ {edge:g}",
                         ", ".join(f"{F:g}" for F in k.loc[~k["converged"], "F"]) or "—"])
    checks = []
    for h in sorted(set(d["sim.control_dt"])):
        f = facts[f"AFoIFxTSM implicit h={h:g}"]
        ok = f["from"] is not None and f["from"] <= MASS_EDGE
        checks.append(Check(f"implicit at h = {h:g}: plants down to F = {MASS_EDGE:g} converge: "
                            f"{_mark(ok)} (converges from F = {f['from']})", ok))
    return StudyFacts(facts, ["law", "h (s)", "converges for", "fails at F ="], rows, checks)


def _mass_figure(d) -> Figure:
    d = d.copy()
    d["F"] = d["uncertainty.mass_scale"].astype(float)
    fig = Figure(figsize=(7.5, 3.6), layout="constrained")
    axes = fig.subplots(1, 2, sharey=True)
    for ax, h in zip(axes, sorted(set(d["sim.control_dt"]))):
        for j, law in enumerate(LAWS):
            k = d[(d["law"] == law) & (d["sim.control_dt"] == h)].sort_values("F")
            ax.scatter(k["F"], np.full(len(k), j), c=np.where(k["converged"], "tab:green", "tab:red"), s=40)
        a = feedthrough_ratio(1.0, 0.99, 100.0, 1.1, h)[0]  # the paper's sigma3 = 1, beta = 0.99
        ax.axvline(a, color="tab:blue", ls="--", lw=1, label=f"explicit edge F = a = {a:.2f}")
        ax.axvline(0.5, color="tab:green", ls="--", lw=1, label="implicit edge F = 1/2")
        ax.set_title(f"h = {h:g} s", fontsize=9)
        ax.set_xlabel("F (plant masses and inertias / model's)")
        ax.set_yticks(range(len(LAWS)), list(LAWS), fontsize=7)
        ax.grid(alpha=0.3)
        ax.legend(fontsize=7)
    return fig


def _initial_frame(d):
    d = d.copy()
    d["limit"] = [_limit_label(v) for v in d["actuator.torque_limit"]]
    d["size"] = [max(abs(q[0] - QD0[0]), abs(q[1] - QD0[1])) for q in map(_value, d["initial.q0"])]
    d["over"] = _max(d, "overshoot")
    return d


def _initial_facts(d) -> StudyFacts:
    d = _initial_frame(d)
    rows, facts, checks = [], {}, []
    for lim in DEADLINES:
        for law in LAWS:
            k = d[(d["law"] == law) & (d["limit"] == lim)]
            met = [bool(ok and s is not None and np.isfinite(s) and s <= DEADLINES[lim][round(z)] and o <= OVERSHOOT_MAX)
                   for ok, s, z, o in zip(k["ok"], k["settle"], k["size"], k["over"])]
            facts[f"{law}, {lim}"] = {"cases": int(len(k)), "met": int(sum(met)), "diverged": int((~k["ok"]).sum()),
                                      "settle_max": _largest(k.loc[k["ok"], "settle"]),
                                      "overshoot_max": float(k.loc[k["ok"], "over"].max()) if k["ok"].any() else None}
            f = facts[f"{law}, {lim}"]
            rows.append([law, lim, f"{f['met']}/{f['cases']}", str(f["diverged"]), number(f["settle_max"], ".3g"),
                         number(f["overshoot_max"], ".2g")])
    rules = {"none": f"|e| ≤ 1e-3 rad by {DEADLINES['none'][3.0]:g} s",
             "40 N m": f"±3 rad by {DEADLINES['40 N m'][3.0]:g} s and ±10 rad by {DEADLINES['40 N m'][10.0]:g} s, "
                       f"overshoot ≤ {OVERSHOOT_MAX:g} rad"}
    for lim, rule in rules.items():
        f = facts.get(f"AFoIFxTSM implicit, {lim}")
        if f:
            met = f["met"] == f["cases"]
            checks.append(Check(f"implicit, limit {lim}: {rule}: {f['met']}/{f['cases']} {_mark(met)}", met))
    header = ["law", "limit", "met the deadline", "diverged", "slowest settling (s)", "largest overshoot (rad)"]
    return StudyFacts(facts, header, rows, checks)


def _initial_figure(d) -> Figure:
    d = _initial_frame(d)
    fig = Figure(figsize=(7.5, 3.6), layout="constrained")
    axes = fig.subplots(1, 2, sharey=True)
    for ax, lim in zip(axes, DEADLINES):
        for law in LAWS:
            k = d[(d["law"] == law) & (d["limit"] == lim)]
            ok = k[k["ok"]]
            ax.scatter(ok["size"] + 0.15 * list(LAWS).index(law), ok["settle"], color=COLORS[law], s=18, label=law)
        ax.set_title(f"torque limit: {lim}", fontsize=9)
        ax.set_xlabel("initial error (rad, max over joints)")
        ax.set_ylabel("settling time to 1e-3 rad (s)")
        ax.grid(alpha=0.3)
        ax.legend(fontsize=7)
    return fig


def _switching_frame(d):
    d = d.copy()
    d["eta"] = d["controller.eta1"].astype(float)
    d["stepped"] = [not _missing(_value(s)) for s in d["disturbance.step"]]
    d["chat"] = _max(d, "chattering")
    T = d["t_final"].astype(float)
    xi_end = d[["xi_final_1", "xi_final_2", "xi_final_3"]].to_numpy(dtype=float)
    rate = d[["xi_rate_1", "xi_rate_2", "xi_rate_3"]].to_numpy(dtype=float)
    xi_half = xi_end - rate * (T.to_numpy()[:, None] / 2)
    d["xi_change"] = np.linalg.norm(xi_end - xi_half, axis=1) / np.maximum(np.linalg.norm(xi_half, axis=1), 1e-300)
    d["resettle"] = d["xi_settled_after"].astype(float) - T / 2
    return d


def _switching_table(d) -> dict[str, dict]:
    facts = {}
    for law in LAWS:
        for eta in sorted(set(d["eta"])):
            k = d[(d["law"] == law) & (d["eta"] == eta)]
            calm, step = k[~k["stepped"]], k[k["stepped"]]
            facts[f"{law}, eta={eta:g}"] = {
                "diverged": int((~k["ok"]).sum()),
                "chattering": float(calm["chat"].iloc[0]) if len(calm) and calm["ok"].iloc[0] else None,
                "xi_change": float(calm["xi_change"].iloc[0]) if len(calm) and calm["ok"].iloc[0] else None,
                "resettle": float(step["resettle"].iloc[0]) if len(step) and step["ok"].iloc[0] else None}
    return facts


def _switching_facts(d) -> StudyFacts:
    d = _switching_frame(d)
    facts = _switching_table(d)
    rows = []
    for law in LAWS:
        for eta in sorted(set(d["eta"])):
            f = facts[f"{law}, eta={eta:g}"]
            rows.append([law, f"{eta:g}", number(f["chattering"], ".3g"), number(f["xi_change"], ".2%"),
                         number(max(f["resettle"], 0.0) if f["resettle"] is not None else None, ".3g"), str(f["diverged"])])
    checks = []
    ratio_rule = f"(≤ 1/{1 / CHATTERING_RATIO:g})"
    for eta in sorted(set(d["eta"])):
        im, ex = facts.get(f"AFoIFxTSM implicit, eta={eta:g}"), facts.get(f"AFoIFxTSM explicit, eta={eta:g}")
        if im and im["chattering"] is not None:
            ratio = im["chattering"] / ex["chattering"] if ex and ex["chattering"] else None
            met = ratio is None or ratio <= CHATTERING_RATIO
            checks.append(Check(f"η̄ = {eta:g}: implicit chattering {im['chattering']:.3g} N m/s"
                                + (f", {ratio:.2g} of the explicit law's: {_mark(met)} {ratio_rule}"
                                   if ratio is not None else ", the explicit law diverged (its chattering grew without "
                                   f"bound): ✓ {ratio_rule}"), met))
        if im and im["xi_change"] is not None:
            met = im["xi_change"] < XI_DRIFT_MAX
            checks.append(Check(f"η̄ = {eta:g}: ξ̂ changes {im['xi_change']:.2%} over the last half: "
                                f"{_mark(met)} (< {XI_DRIFT_MAX * 100:g} %)", met))
        if im and im["resettle"] is not None:
            met = im["resettle"] <= RESETTLE_MAX
            checks.append(Check(f"η̄ = {eta:g}: after the step ξ̂ is within 1 % of its final value "
                                f"{max(im['resettle'], 0.0):.3g} s later: {_mark(met)} (≤ {RESETTLE_MAX:g} s)", met))
    header = ["law", "η̄", "chattering (N m/s)", "ξ̂ change, last half", "ξ̂ settles after the step (s)", "diverged"]
    return StudyFacts(facts, header, rows, checks)


def _switching_figure(d) -> Figure:
    d = _switching_frame(d)
    facts = _switching_table(d)
    fig = Figure(figsize=(7.5, 3.6), layout="constrained")
    a1, a2 = fig.subplots(1, 2)
    for i, law in enumerate(LAWS):
        for eta in sorted(set(d["eta"])):
            f = facts[f"{law}, eta={eta:g}"]
            x = i + (0.2 if eta > 1 else -0.2)
            if f["diverged"]:
                for ax in (a1, a2):
                    ax.annotate("diverged", (x, 1.0), xycoords=("data", "axes fraction"), rotation=90, ha="center",
                                va="top", fontsize=7, color=COLORS[law])
            if f["chattering"]:
                a1.bar(x, f["chattering"], width=0.35, color=COLORS[law], alpha=1.0 if eta > 1 else 0.5)
            if f["xi_change"] is not None:
                a2.bar(x, max(f["xi_change"], 1e-6), width=0.35, color=COLORS[law], alpha=1.0 if eta > 1 else 0.5)
    for ax, label in ((a1, "chattering index (N m/s)"), (a2, "|Δξ̂| / |ξ̂| over the last half (1e-6: none)")):
        ax.set_yscale("log")
        ax.set_xticks(range(len(LAWS)), [law.replace(" ", "\n") for law in LAWS], fontsize=7)
        ax.set_ylabel(label)
        ax.grid(alpha=0.3, axis="y")
    fig.suptitle("sign switching, 100 s: pale bars η̄ = 0.1, solid η̄ = 20", fontsize=9)
    return fig


def _montecarlo_facts(d) -> StudyFacts:
    rows, facts = [], {}
    for law in LAWS:
        k = d[d["law"] == law]
        ok = k[k["ok"]]
        f = {"runs": int(len(k)), "diverged": int((~k["ok"]).sum()), "not_converged": int((~k["converged"]).sum()),
             "sum_rms_median": float(ok["sum_rms"].median()) if len(ok) else None,
             "sum_rms_p95": float(ok["sum_rms"].quantile(0.95)) if len(ok) else None,
             "late_max": float(ok["late"].max()) if len(ok) else None}
        facts[law] = f
        rows.append([law, f"{f['diverged']}/{f['runs']}", str(f["not_converged"]), number(f["sum_rms_median"]),
                     number(f["sum_rms_p95"]), number(f["late_max"], ".2g")])
    f = facts["AFoIFxTSM implicit"]
    met = f["diverged"] == 0
    checks = [Check(f"implicit on hardware: {f['diverged']} of {f['runs']} draws diverge: {_mark(met)} "
                    f"(target 0); {f['not_converged']} end above 1e-3 rad", met)]
    header = ["law", "diverged", "not within 1e-3 rad", "median Σ RMS", "p95 Σ RMS", "worst late max |e| (rad)"]
    return StudyFacts(facts, header, rows, checks)


def _montecarlo_figure(d) -> Figure:
    fig = Figure(figsize=(7.5, 3.6), layout="constrained")
    a1, a2 = fig.subplots(1, 2)
    for law in LAWS:
        ok = d[(d["law"] == law) & d["ok"]]
        if len(ok):
            a1.hist(ok["sum_rms"], bins=30, alpha=0.6, color=COLORS[law], label=law)
            a2.hist(np.log10(ok["late"]), bins=30, alpha=0.6, color=COLORS[law], label=law)
    a1.set_xlabel("Σ RMS error (rad), runs that did not diverge")
    a2.set_xlabel("log10 max |e| over the second half (rad)")
    for ax in (a1, a2):
        ax.grid(alpha=0.3)
        ax.legend(fontsize=7)
    return fig


def _estimator_frame(d):
    d = d.copy()
    names = {v[0]: k for k, v in ESTIMATORS.items()}  # one entry per kind
    d["estimator"] = [names[k] for k in d["estimator.kind"]]
    d["bits"] = np.round(np.log2(2 * math.pi / d["sensor.q_resolution"].astype(float))).astype(int)
    d["delay"] = d["sensor.delay"].astype(int)
    d["chat"] = _max(d, "chattering")
    d["tau"] = _max(d, "tau_rms")
    return d


def _estimator_facts(d) -> StudyFacts:
    d = _estimator_frame(d)
    facts: dict[str, Any] = {}
    rows = []
    for est in ESTIMATORS:
        for (bits, delay), k in d[d["estimator"] == est].groupby(["bits", "delay"]):
            r = k.iloc[0]
            f = {"ok": bool(r["ok"]), "chattering": float(r["chat"]) if r["ok"] else None,
                 "late_max": float(r["late"]) if r["ok"] else None, "tau_rms": float(r["tau"]) if r["ok"] else None}
            facts[f"{est}, 2^{bits}, delay {delay}"] = f
            rows.append([est, f"2^{bits}", str(delay), number(f["chattering"], ".3g"), number(f["late_max"], ".2g"),
                         number(f["tau_rms"], ".3g")])
    checks = []
    ours, diff = "eso (hardware's)", "difference, 50 Hz"
    f = facts.get(f"{ours}, 2^16, delay 1")
    if f is not None:
        met = f["ok"] and f["chattering"] <= SMOOTH_CHATTERING and f["late_max"] <= SMOOTH_LATE
        checks.append(Check(f"hardware's estimator at 2^16 counts, one period of delay: chattering "
                            f"{number(f['chattering'], '.3g')} N m/s (≤ {SMOOTH_CHATTERING:g}), max |e| "
                            f"{number(f['late_max'], '.2g')} rad (≤ {SMOOTH_LATE:g}): {_mark(met)}", met))
    coarse = {k: v for k, v in facts.items() if k.startswith(f"{ours}, 2^{COARSE_BITS},")}
    if coarse:
        worst = max((v["late_max"] if v["ok"] else math.inf) for v in coarse.values())
        met = worst <= COARSE_LATE
        checks.append(Check(f"at 2^{COARSE_BITS} counts it converges for every delay: worst max |e| "
                            f"{number(worst, '.2g')} rad (≤ {COARSE_LATE:g}): {_mark(met)}", met))
    ratios = []
    for key, v in facts.items():
        if key.startswith(ours) and v["ok"]:
            other = facts.get(key.replace(ours, diff))
            if other and other["ok"] and other["chattering"]:
                ratios.append(other["chattering"] / v["chattering"])
    if ratios:
        met = min(ratios) >= ESTIMATOR_GAIN
        checks.append(Check(f"it chatters {min(ratios):.3g}–{max(ratios):.3g} times less than the differenced velocity "
                            f"at the same encoder and delay (≥ {ESTIMATOR_GAIN:g}): {_mark(met)}", met))
    header = ["estimator", "counts/rev", "delay", "chattering (N m/s)", "max |e|, 2nd half (rad)", "RMS τ (N m)"]
    return StudyFacts(facts, header, rows, checks)


def _estimator_figure(d) -> Figure:
    d = _estimator_frame(d)
    delays = sorted(set(d["delay"]))
    fig = Figure(figsize=(3.2 * len(delays) + 1, 5.6), layout="constrained")
    axes = fig.subplots(2, len(delays), squeeze=False, sharex=True)
    for j, delay in enumerate(delays):
        for est in ESTIMATORS:
            k = d[(d["estimator"] == est) & (d["delay"] == delay)].sort_values("bits")
            ok = k[k["ok"]]
            axes[0, j].semilogy(ok["bits"], ok["chat"], "o-", color=EST_COLORS[est], label=est)
            axes[1, j].semilogy(ok["bits"], ok["late"], "o-", color=EST_COLORS[est], label=est)
        axes[0, j].axhline(SMOOTH_CHATTERING, color="red", ls=":", lw=1)
        axes[0, j].set_title(f"delay {delay} period{'s' if delay != 1 else ''}", fontsize=9)
        axes[1, j].set_xlabel("encoder bits (2^bits counts/rev)")
    axes[0, 0].set_ylabel("chattering index, worst joint (N m/s)")
    axes[1, 0].set_ylabel("max |e|, second half (rad)")
    for ax in axes.flat:
        ax.grid(alpha=0.3, which="both")
    axes[0, -1].legend(fontsize=7)
    return fig


FACTS = {"step": _step_facts, "limit": _limit_facts, "mass": _mass_facts, "initial": _initial_facts,
         "switching": _switching_facts, "montecarlo": _montecarlo_facts, "estimator": _estimator_facts}
FIGURES = {"step": _step_figure, "limit": _limit_figure, "mass": _mass_figure, "initial": _initial_figure,
           "switching": _switching_figure, "montecarlo": _montecarlo_figure, "estimator": _estimator_figure}
TITLES = {"step": "Control period (plant at 1e-4 s, no limits)", "limit": "Torque box (h = 1e-4 s)",
          "mass": "Plant lighter or heavier than the model", "initial": "Large initial errors (h = 1e-4 s)",
          "switching": "Sign switching and the adaptive estimates", "montecarlo": "Monte Carlo on `hardware`",
          "estimator": "Estimators, encoders and delay on `hardware`"}


def report(facts: dict[str, StudyFacts]) -> str:
    """The verdict in Markdown: the count of targets met, the map of every law in every study's
    harshest case, then per study its figure, table and checks."""
    parts, checks_all = [], []
    for name, f in facts.items():
        checks_all += f.checks
        table = markdown_table(f.rows, f.header)
        parts.append(f"### {TITLES[name]}\n\n![{name}](hardware/{name}/{name}.png)\n\n{table}\n\n"
                     + "".join(f"- {c.text}\n" for c in f.checks))
    met = sum(c.met for c in checks_all)
    missed = len(checks_all) - met
    return (f"{met} of {len(checks_all)} targets of the implicit AFoIFxTSM met"
            + (f"; {missed} missed, each listed with the measurement that misses it" if missed else "")
            + ".\n\n![which law works where](hardware/map.png)\n\n" + "\n".join(parts))


def analyse(dfs: dict[str, Any], out: Path, specs: dict[str, StudySpec]) -> tuple[str, dict[str, Any]]:
    """Facts of every study, its figure into ``out/<name>/<name>.png``, the map of them all into
    ``out/map.png`` ([`fosmc.experiments.hardware_map`][fosmc.experiments.hardware_map]), and the
    report; returns the verdict (Markdown) and the facts (JSON-ready)."""
    from .hardware_map import map_figure  # it reads this module's laws and targets

    facts = {}
    for name, df in dfs.items():
        d = _prepare(df)
        facts[name] = FACTS[name](d)
        FIGURES[name](d).savefig(out / name / f"{name}.png", dpi=130)
    map_figure({name: f.table for name, f in facts.items()}).savefig(out / "map.png", dpi=130)
    return report(facts), {name: {"table": f.table, "checks": [c.text for c in f.checks]} for name, f in facts.items()}
