"""``fosmc claims hardware``: which law survives a real loop, measured side by side.

Four laws: AFoIFxTSM as published (explicit), AFoIFxTSM semi-implicit, the AFTFOSMC
reconstruction R-B as it is (explicit), and R-B with the same semi-implicit treatment. Six
studies, each a resumable :mod:`fosmc.sweep` study in ``<out>/hardware/<name>/``:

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
* ``montecarlo``  +-30 % mass/inertia and a 0-0.5 kg payload on the ``hardware`` config.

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
from pathlib import Path
from typing import Any

import numpy as np
from matplotlib.figure import Figure

from ..controllers.integral_surface import feedthrough_ratio
from ..sweep import StudySpec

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


def _fmt(x: float, spec: str = ".4g") -> str:
    return "—" if x is None or not np.isfinite(x) else format(x, spec)


def _largest(values) -> float | None:
    """The largest finite value (None when there is none: nothing settled)."""
    v = np.asarray(values, dtype=float)
    v = v[np.isfinite(v)]
    return float(v.max()) if v.size else None


def _table(rows: list[list[str]], header: list[str]) -> str:
    lines = ["| " + " | ".join(header) + " |", "|" + "---|" * len(header)]
    return "\n".join(lines + ["| " + " | ".join(r) + " |" for r in rows])


# --- the studies' analyses ---------------------------------------------------------------------
def _step(d, out: Path) -> tuple[str, dict, list[str]]:
    fig = Figure(figsize=(6.5, 3.8), layout="constrained")
    ax = fig.subplots()
    rows, facts = [], {}
    for law in LAWS:
        k = d[d["law"] == law].sort_values("sim.control_dt")
        facts[law] = {float(h): (float(r) if ok else None) for h, r, ok in zip(k["sim.control_dt"], k["sum_rms"], k["ok"])}
        ok = k[k["ok"]]
        ax.loglog(ok["sim.control_dt"], ok["sum_rms"], "o-", color=COLORS[law], label=law)
        bad = k[~k["ok"]]
        ax.plot(bad["sim.control_dt"], np.full(len(bad), 1.0), "x", color=COLORS[law], ms=9)
        rows.append([law] + [_fmt(facts[law][h]) if facts[law][h] is not None else "diverged"
                             for h in sorted(facts[law])])
    ax.set_xlabel("control period h (s)")
    ax.set_ylabel("Σ RMS error (rad); x: diverged")
    ax.grid(alpha=0.3, which="both")
    ax.legend(fontsize=8)
    fig.savefig(out / "step.png", dpi=130)
    imp, exp = facts["AFoIFxTSM implicit"], facts["AFoIFxTSM explicit"]
    checks = []
    if all(v is not None for v in imp.values()):
        checks.append(f"implicit converges at every h ({', '.join(f'{h:g}' for h in sorted(imp))} s): ✓")
    else:
        checks.append(f"implicit diverges at h = {[h for h, v in imp.items() if v is None]}: ✗")
    if 1e-4 in imp and 1e-3 in imp and imp[1e-4] and imp[1e-3]:
        r = imp[1e-3] / imp[1e-4] - 1
        checks.append(f"implicit RMS at 1 ms within 10 % of its 1e-4 value: {r:+.1%} {'✓' if abs(r) <= 0.1 else '✗'}")
    if imp.get(1e-4) and exp.get(1e-4):
        r = imp[1e-4] / exp[1e-4] - 1
        checks.append(f"implicit at h = 1e-4 within 5 % of the explicit law's RMS: {r:+.2%} {'✓' if abs(r) <= 0.05 else '✗'}")
    header = ["law"] + [f"h = {h:g}" for h in sorted(next(iter(facts.values())))]
    return _table(rows, header), facts, checks


def _limit(d, out: Path) -> tuple[str, dict, list[str]]:
    d = d.copy()
    d["limit"] = [_limit_label(v) for v in d["actuator.torque_limit"]]
    d["sat"] = _max(d, "saturation_fraction")
    order = [_limit_label(v) for v in LIMITS if _limit_label(v) in set(d["limit"])]
    fig = Figure(figsize=(6.5, 3.8), layout="constrained")
    ax = fig.subplots()
    rows, facts = [], {}
    for i, law in enumerate(LAWS):
        k = d[d["law"] == law].set_index("limit")
        vals = [float(k.loc[lim, "sum_rms"]) if lim in k.index and k.loc[lim, "converged"] else np.nan for lim in order]
        facts[law] = {lim: {"status": str(k.loc[lim, "status"]), "converged": bool(k.loc[lim, "converged"]),
                            "sum_rms": float(k.loc[lim, "sum_rms"]), "saturated": float(k.loc[lim, "sat"])}
                      for lim in order if lim in k.index}
        ax.bar(np.arange(len(order)) + 0.2 * i - 0.3, vals, width=0.2, color=COLORS[law], label=law)
        rows.append([law] + [("lost" if not f["converged"] else f"{f['sum_rms']:.4g} ({f['saturated']:.1%})")
                             for f in (facts[law].get(lim, {"converged": False}) for lim in order)])
    ax.set_xticks(range(len(order)), order)
    ax.set_ylabel("Σ RMS error (rad); missing: lost")
    ax.grid(alpha=0.3, axis="y")
    ax.legend(fontsize=8)
    fig.savefig(out / "limit.png", dpi=130)
    imp = facts["AFoIFxTSM implicit"]
    checks = [f"implicit converges under every box ({', '.join(order)}): "
              + ("✓" if all(f["converged"] for f in imp.values()) else "✗")]
    return _table(rows, ["law (Σ RMS, time saturated)"] + order), facts, checks


def _mass(d, out: Path) -> tuple[str, dict, list[str]]:
    d = d.copy()
    d["F"] = d["uncertainty.mass_scale"].astype(float)
    fig = Figure(figsize=(7.5, 3.6), layout="constrained")
    axes = fig.subplots(1, 2, sharey=True)
    rows, facts = [], {}
    for ax, h in zip(axes, sorted(set(d["sim.control_dt"]))):
        for j, law in enumerate(LAWS):
            k = d[(d["law"] == law) & (d["sim.control_dt"] == h)].sort_values("F")
            ax.scatter(k["F"], np.full(len(k), j), c=np.where(k["converged"], "tab:green", "tab:red"), s=40)
            conv = k.loc[k["converged"], "F"].to_numpy()
            edge = None
            for F in sorted(k["F"]):  # the smallest F from which every larger scale converged
                if set(k.loc[k["F"] >= F, "converged"]) == {True}:
                    edge = F
                    break
            facts[f"{law} h={h:g}"] = {"converged": conv.tolist(), "from": edge}
            rows.append([law, f"{h:g}", "none" if edge is None else f"F ≥ {edge:g}",
                         ", ".join(f"{F:g}" for F in k.loc[~k["converged"], "F"]) or "—"])
        a = feedthrough_ratio(1.0, 0.99, 100.0, 1.1, h)[0]  # the paper's sigma3 = 1, beta = 0.99
        ax.axvline(a, color="tab:blue", ls="--", lw=1, label=f"explicit edge F = a = {a:.2f}")
        ax.axvline(0.5, color="tab:green", ls="--", lw=1, label="implicit edge F = 1/2")
        ax.set_title(f"h = {h:g} s", fontsize=9)
        ax.set_xlabel("F (plant masses and inertias / model's)")
        ax.set_yticks(range(len(LAWS)), list(LAWS), fontsize=7)
        ax.grid(alpha=0.3)
        ax.legend(fontsize=7)
    fig.savefig(out / "mass.png", dpi=130)
    checks = []
    for h in sorted(set(d["sim.control_dt"])):
        f = facts[f"AFoIFxTSM implicit h={h:g}"]
        ok = f["from"] is not None and f["from"] <= 0.55
        checks.append(f"implicit at h = {h:g}: plants down to F = 0.55 converge: "
                      f"{'✓' if ok else '✗'} (converges from F = {f['from']})")
    return _table(rows, ["law", "h (s)", "converges for", "fails at F ="]), facts, checks


def _initial(d, out: Path) -> tuple[str, dict, list[str]]:
    d = d.copy()
    d["limit"] = [_limit_label(v) for v in d["actuator.torque_limit"]]
    d["size"] = [max(abs(q[0] - QD0[0]), abs(q[1] - QD0[1])) for q in map(_value, d["initial.q0"])]
    d["over"] = _max(d, "overshoot")
    fig = Figure(figsize=(7.5, 3.6), layout="constrained")
    axes = fig.subplots(1, 2, sharey=True)
    rows, facts, checks = [], {}, []
    for ax, lim in zip(axes, ["none", "40 N m"]):
        for law in LAWS:
            k = d[(d["law"] == law) & (d["limit"] == lim)]
            deadline = {3.0: 5.0, 10.0: 5.0} if lim == "none" else {3.0: 10.0, 10.0: 30.0}
            met = [bool(ok and s is not None and np.isfinite(s) and s <= deadline[round(z)] and o <= 0.1)
                   for ok, s, z, o in zip(k["ok"], k["settle"], k["size"], k["over"])]
            facts[f"{law}, {lim}"] = {"cases": int(len(k)), "met": int(sum(met)), "diverged": int((~k["ok"]).sum()),
                                      "settle_max": _largest(k.loc[k["ok"], "settle"]),
                                      "overshoot_max": float(k.loc[k["ok"], "over"].max()) if k["ok"].any() else None}
            f = facts[f"{law}, {lim}"]
            rows.append([law, lim, f"{f['met']}/{f['cases']}", str(f["diverged"]), _fmt(f["settle_max"], ".3g"),
                         _fmt(f["overshoot_max"], ".2g")])
            ok = k[k["ok"]]
            ax.scatter(ok["size"] + 0.15 * list(LAWS).index(law), ok["settle"], color=COLORS[law], s=18, label=law)
        ax.set_title(f"torque limit: {lim}", fontsize=9)
        ax.set_xlabel("initial error (rad, max over joints)")
        ax.set_ylabel("settling time to 1e-3 rad (s)")
        ax.grid(alpha=0.3)
        ax.legend(fontsize=7)
    fig.savefig(out / "initial.png", dpi=130)
    for lim, rule in (("none", "|e| ≤ 1e-3 rad by 5 s"), ("40 N m", "±3 rad by 10 s and ±10 rad by 30 s, overshoot ≤ 0.1 rad")):
        f = facts.get(f"AFoIFxTSM implicit, {lim}")
        if f:
            checks.append(f"implicit, limit {lim}: {rule}: {f['met']}/{f['cases']} {'✓' if f['met'] == f['cases'] else '✗'}")
    header = ["law", "limit", "met the deadline", "diverged", "slowest settling (s)", "largest overshoot (rad)"]
    return _table(rows, header), facts, checks


def _switching(d, out: Path) -> tuple[str, dict, list[str]]:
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
    fig = Figure(figsize=(7.5, 3.6), layout="constrained")
    a1, a2 = fig.subplots(1, 2)
    rows, facts = [], {}
    for i, law in enumerate(LAWS):
        for eta in sorted(set(d["eta"])):
            k = d[(d["law"] == law) & (d["eta"] == eta)]
            calm, step = k[~k["stepped"]], k[k["stepped"]]
            f = {"diverged": int((~k["ok"]).sum()),
                 "chattering": float(calm["chat"].iloc[0]) if len(calm) and calm["ok"].iloc[0] else None,
                 "xi_change": float(calm["xi_change"].iloc[0]) if len(calm) and calm["ok"].iloc[0] else None,
                 "resettle": float(step["resettle"].iloc[0]) if len(step) and step["ok"].iloc[0] else None}
            facts[f"{law}, eta={eta:g}"] = f
            rows.append([law, f"{eta:g}", _fmt(f["chattering"], ".3g"), _fmt(f["xi_change"], ".2%"),
                         _fmt(max(f["resettle"], 0.0) if f["resettle"] is not None else None, ".3g"), str(f["diverged"])])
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
    fig.savefig(out / "switching.png", dpi=130)
    checks = []
    for eta in sorted(set(d["eta"])):
        im, ex = facts.get(f"AFoIFxTSM implicit, eta={eta:g}"), facts.get(f"AFoIFxTSM explicit, eta={eta:g}")
        if im and im["chattering"] is not None:
            ratio = im["chattering"] / ex["chattering"] if ex and ex["chattering"] else None
            checks.append(f"η̄ = {eta:g}: implicit chattering {im['chattering']:.3g} N m/s"
                          + (f", {ratio:.2g} of the explicit law's: {'✓' if ratio <= 0.01 else '✗'} (≤ 1/100)"
                             if ratio is not None else ", the explicit law diverged (its chattering grew without "
                             "bound): ✓ (≤ 1/100)"))
        if im and im["xi_change"] is not None:
            checks.append(f"η̄ = {eta:g}: ξ̂ changes {im['xi_change']:.2%} over the last half: "
                          f"{'✓' if im['xi_change'] < 0.01 else '✗'} (< 1 %)")
        if im and im["resettle"] is not None:
            checks.append(f"η̄ = {eta:g}: after the step ξ̂ is within 1 % of its final value "
                          f"{max(im['resettle'], 0.0):.3g} s later: {'✓' if im['resettle'] <= 5.0 else '✗'} (≤ 5 s)")
    header = ["law", "η̄", "chattering (N m/s)", "ξ̂ change, last half", "ξ̂ settles after the step (s)", "diverged"]
    return _table(rows, header), facts, checks


def _montecarlo(d, out: Path) -> tuple[str, dict, list[str]]:
    fig = Figure(figsize=(7.5, 3.6), layout="constrained")
    a1, a2 = fig.subplots(1, 2)
    rows, facts = [], {}
    for law in LAWS:
        k = d[d["law"] == law]
        ok = k[k["ok"]]
        f = {"runs": int(len(k)), "diverged": int((~k["ok"]).sum()), "not_converged": int((~k["converged"]).sum()),
             "sum_rms_median": float(ok["sum_rms"].median()) if len(ok) else None,
             "sum_rms_p95": float(ok["sum_rms"].quantile(0.95)) if len(ok) else None,
             "late_max": float(ok["late"].max()) if len(ok) else None}
        facts[law] = f
        rows.append([law, f"{f['diverged']}/{f['runs']}", str(f["not_converged"]), _fmt(f["sum_rms_median"]),
                     _fmt(f["sum_rms_p95"]), _fmt(f["late_max"], ".2g")])
        if len(ok):
            a1.hist(ok["sum_rms"], bins=30, alpha=0.6, color=COLORS[law], label=law)
            a2.hist(np.log10(ok["late"]), bins=30, alpha=0.6, color=COLORS[law], label=law)
    a1.set_xlabel("Σ RMS error (rad), runs that did not diverge")
    a2.set_xlabel("log10 max |e| over the second half (rad)")
    for ax in (a1, a2):
        ax.grid(alpha=0.3)
        ax.legend(fontsize=7)
    fig.savefig(out / "montecarlo.png", dpi=130)
    f = facts["AFoIFxTSM implicit"]
    checks = [f"implicit on hardware: {f['diverged']} of {f['runs']} draws diverge: {'✓' if f['diverged'] == 0 else '✗'} "
              f"(target 0); {f['not_converged']} end above 1e-3 rad"]
    header = ["law", "diverged", "not within 1e-3 rad", "median Σ RMS", "p95 Σ RMS", "worst late max |e| (rad)"]
    return _table(rows, header), facts, checks


ANALYSES = {"step": _step, "limit": _limit, "mass": _mass, "initial": _initial, "switching": _switching,
            "montecarlo": _montecarlo}
TITLES = {"step": "Control period (plant at 1e-4 s, no limits)", "limit": "Torque box (h = 1e-4 s)",
          "mass": "Plant lighter or heavier than the model", "initial": "Large initial errors (h = 1e-4 s)",
          "switching": "Sign switching and the adaptive estimates", "montecarlo": "Monte Carlo on `hardware`"}


def analyse(dfs: dict[str, Any], out: Path, specs: dict[str, StudySpec]) -> tuple[str, dict[str, Any]]:
    """The verdict (markdown: one table and the target checks per study) and the facts."""
    parts, facts, checks_all = [], {}, []
    for name, df in dfs.items():
        table, f, checks = ANALYSES[name](_prepare(df), out / name)
        facts[name] = {"table": f, "checks": checks}
        checks_all += checks
        parts.append(f"### {TITLES[name]}\n\n![{name}](hardware/{name}/{name}.png)\n\n{table}\n\n"
                     + "".join(f"- {c}\n" for c in checks))
    met = sum("✓" in c for c in checks_all)
    missed = len(checks_all) - met
    verdict = (f"{met} of {len(checks_all)} targets of the implicit AFoIFxTSM met"
               + (f"; {missed} missed, each listed with the measurement that misses it" if missed else "")
               + ".\n\n" + "\n".join(parts))
    return verdict, facts
