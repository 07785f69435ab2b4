"""The rail-mounted SCARA of config.toml in three cases, under each law: healthy; the shoulder's
motor at 50 % effectiveness plus a 1 N m bias from t = 3 s; that plus the elbow locking at
t = 4 s. Writes into --out:

* ``table.md`` and ``table.csv``: per law and case, the joint RMS errors after the transient, the
  tool's task-space RMS and largest error (m), and each joint's first alarm of the momentum
  observer with its delay after the fault;
* ``task_error.png``: the tool's distance from where the reference puts it, per case and law;
* ``detection.json``: the alarm times;
* ``runs/<law>-<case>/``: each run as ``fosmc run`` writes it (result, summary, plots).

    python examples/scara-faults/run.py --out runs/scara-faults [--t-final 8] [--no-run-plots]
"""

from __future__ import annotations

import argparse
import csv
import json
import sys
import warnings
from pathlib import Path

import numpy as np

from fosmc.config import config_from_dict, load_config
from fosmc.errors import ConfigWarning
from fosmc.many import Job, run_many
from fosmc.outputs import write_run

HERE = Path(__file__).resolve().parent
SHOULDER = [{"kind": "effectiveness", "joint": "shoulder", "time": 3.0, "factor": 0.5},
            {"kind": "bias", "joint": "shoulder", "time": 3.0, "value": 1.0}]
CASES = {"healthy": [], "shoulder": SHOULDER, "shoulder+lock": [*SHOULDER, {"kind": "lock", "joint": "elbow",
                                                                             "time": 4.0}]}
# computed torque with PID is config.toml's law; AFoIFxTSM in its semi-implicit form (1 kHz); the
# passivity-based integral SMC with a fractional (lambda = 0.7) and an ordinary (lambda = 1) integral,
# its damping and switching gains per joint (the rail carries 11 kg, the elbow 0.15 kg m^2)
PISMC = {"controller.kind": "pismc", "controller.kd": [200.0, 10.0, 3.0],
         "controller.switching_gain": [5.0, 0.5, 0.2]}
LAWS = {"ctc-pid": {}, "afoifxtsm": {"controller.kind": "afoifxtsm", "controller.discretization": "implicit"},
        "pismc-0.7": {**PISMC, "controller.order": 0.7}, "pismc-1": {**PISMC, "controller.order": 1.0}}


def config(law: str, faults=(), t_final: float | None = None):
    """config.toml under ``law`` with ``faults`` (the [[fault]] tables). The other laws do not
    read the computed-torque gains config.toml gives: the warning saying so is expected here."""
    extra = dict(LAWS[law], **({"sim.t_final": t_final} if t_final else {}))
    with warnings.catch_warnings():
        warnings.simplefilter("ignore", ConfigWarning)
        data = load_config(HERE / "config.toml", extra).to_dict()
        data["fault"] = [dict(f) for f in faults]
        return config_from_dict(data)


def configs(t_final: float | None):
    """(law, case, Config) for every law and case."""
    for law in LAWS:
        for case, faults in CASES.items():
            yield law, case, config(law, faults, t_final)


def main(argv=None) -> int:
    ap = argparse.ArgumentParser(description=__doc__.split("\n\n")[0])
    ap.add_argument("--out", required=True, help="output folder")
    ap.add_argument("--t-final", type=float, default=None, help="shorter runs (s; the faults start at 3 and 4 s)")
    ap.add_argument("--no-run-plots", action="store_true", help="skip each run's standard plots")
    args = ap.parse_args(argv)
    out = Path(args.out)
    out.mkdir(parents=True, exist_ok=True)
    runs = list(configs(args.t_final))
    records = run_many([Job(config=cfg, key=f"{law}-{case}") for law, case, cfg in runs], logging="full",
                       progress=lambda done, total: print(f"[{done}/{total}] runs done", flush=True))
    rows, results = [], {}
    for (law, case, cfg), rec in zip(runs, records):
        if rec.status != "ok":
            print(f"{law} {case}: {rec.status}: {rec.message}", file=sys.stderr)
            rows.append({"law": law, "case": case, "status": rec.status})
            continue
        write_run(rec.result, cfg, out / "runs" / rec.key, with_plots=not args.no_run_plots, summary=rec.summary)
        results[(law, case)] = rec.result
        rows.append(_row(law, case, rec.summary, CASES[case]))
    _write_table(rows, out)
    (out / "detection.json").write_text(json.dumps(
        {f"{r['law']}-{r['case']}": r.get("alarms") for r in rows}, indent=2))
    _figure(results, out / "task_error.png")
    print(f"wrote {out / 'table.md'}, {out / 'task_error.png'}, {out / 'detection.json'}")
    return 0 if all(r.get("status", "ok") == "ok" for r in rows) else 1


def _row(law: str, case: str, s: dict, faults: list) -> dict:
    """The case's numbers; an alarm's delay is counted from the latest fault before it (None: an
    alarm before any fault, a false alarm)."""
    alarms = s["detection"]["alarm_time"]
    delays = []
    for a in alarms:
        before = [f["time"] for f in faults if a is not None and f["time"] <= a + 1e-9]
        delays.append(a - max(before) if before else None)
    return {"law": law, "case": case, "status": "ok", "e_rms": s["e_rms"], "task_rms": s["task_rms"],
            "task_max": s["task_max"], "alarms": alarms, "delays": delays}


def _fmt(x, spec: str) -> str:
    return "none" if x is None else format(x, spec)


def _write_table(rows: list[dict], out: Path) -> None:
    head = ("law", "case", "e_rms rail (m)", "e_rms shoulder (rad)", "e_rms elbow (rad)", "tool RMS (m)",
            "tool max (m)", "alarm rail (s)", "alarm shoulder (s)", "alarm elbow (s)")
    lines = ["| " + " | ".join(head) + " |", "|" + "---|" * len(head)]
    with open(out / "table.csv", "w", newline="") as fh:
        w = csv.writer(fh)
        w.writerow(head)
        for r in rows:
            if r["status"] != "ok":
                lines.append(f"| {r['law']} | {r['case']} | {r['status']} |" + " |" * (len(head) - 3))
                w.writerow([r["law"], r["case"], r["status"]])
                continue
            alarms = [_fmt(a, ".3f") + ("" if a is None else (" (false alarm)" if d is None else
                                                               f" (+{d * 1e3:.0f} ms)")) for a, d in zip(r["alarms"], r["delays"])]
            cells = [r["law"], r["case"], *(_fmt(e, ".2e") for e in r["e_rms"]), _fmt(r["task_rms"], ".2e"),
                     _fmt(r["task_max"], ".2e"), *alarms]
            lines.append("| " + " | ".join(cells) + " |")
            w.writerow([r["law"], r["case"], *r["e_rms"], r["task_rms"], r["task_max"], *r["alarms"]])
    note = ("\nErrors after the transient (t >= 1 s). Alarm: the momentum observer's first alarm per joint "
            "(in brackets, how long after the latest fault before it); none: no alarm.\n")
    (out / "table.md").write_text("\n".join(lines) + "\n" + note)


def _figure(results: dict, path: Path) -> None:
    from matplotlib.figure import Figure

    fig = Figure(figsize=(12, 3.6))
    axes = fig.subplots(1, len(CASES), sharey=True)
    for ax, case in zip(axes, CASES):
        for law in LAWS:
            r = results.get((law, case))
            if r is None:
                continue
            d = np.linalg.norm(r.frame_position - r.frame_reference, axis=1) * 1e3
            ax.semilogy(r.t, np.maximum(d, 1e-6), lw=0.8, label=law)
        for f in CASES[case]:
            ax.axvline(f["time"], color="grey", lw=0.6, ls="--")
        ax.set_title(case)
        ax.set_xlabel("t (s)")
        ax.grid(alpha=0.3)
    axes[0].set_ylabel("tool error |x - x_d| (mm)")
    axes[0].legend(fontsize=8)
    fig.suptitle("rail-mounted SCARA: the tool's tracking error (dashed: the faults)")
    fig.tight_layout()
    fig.savefig(path, dpi=110)


if __name__ == "__main__":
    sys.exit(main())
