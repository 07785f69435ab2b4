"""The one-figure summary of ``fosmc claims hardware``: which law works in which condition.

A grid of the four laws against the harshest case of each study, every cell classified from the
study's facts (the same tables the report prints), not re-measured:

* **works**: converged and, where the study has a target, met it (the deadline, no divergence,
  chattering within ``SMOOTH_CHATTERING``);
* **partly**: bounded but short of the target (some cases missed, chattering above it, or a
  few Monte Carlo draws diverged);
* **fails**: diverged or lost the arm (in the Monte Carlo: at least half the draws).

A column is drawn only when its study and case ran (``--quick`` runs fewer cases).
"""

from __future__ import annotations

from collections.abc import Callable
from dataclasses import dataclass
from typing import Any

import numpy as np
from matplotlib.colors import ListedColormap
from matplotlib.figure import Figure
from matplotlib.patches import Patch

from .hardware import LAWS, MASS_EDGE, SMOOTH_CHATTERING

WORKS, PARTLY, FAILS = 0, 1, 2
VERDICT_COLORS = ("#a6dba0", "#fee08b", "#d6604d")  # works, partly, fails
VERDICT_NAMES = ("works", "partly", "fails")


@dataclass(frozen=True)
class Cell:
    """One law in one condition: its class (``WORKS``, ``PARTLY``, ``FAILS``) and the number shown."""

    verdict: int
    text: str


def _step(h: float) -> Callable[[dict, str], Cell | None]:
    def cell(table: dict, law: str) -> Cell | None:
        if h not in table.get(law, {}):
            return None
        v = table[law][h]
        return Cell(FAILS, "diverged") if v is None else Cell(WORKS, f"{v:.3g}")
    return cell


def _limit(label: str) -> Callable[[dict, str], Cell | None]:
    def cell(table: dict, law: str) -> Cell | None:
        f = table.get(law, {}).get(label)
        if f is None:
            return None
        return Cell(WORKS, f"{f['sum_rms']:.3g}") if f["converged"] else Cell(FAILS, "lost")
    return cell


def _mass(h: float) -> Callable[[dict, str], Cell | None]:
    def cell(table: dict, law: str) -> Cell | None:
        f = table.get(f"{law} h={h:g}")
        if f is None:
            return None
        edge = f["from"]
        if edge is None:
            return Cell(FAILS, "none")
        return Cell(WORKS if edge <= MASS_EDGE else FAILS, f"F ≥ {edge:g}")
    return cell


def _initial(limit: str) -> Callable[[dict, str], Cell | None]:
    def cell(table: dict, law: str) -> Cell | None:
        f = table.get(f"{law}, {limit}")
        if f is None or not f["cases"]:
            return None
        if f["met"] == f["cases"]:
            return Cell(WORKS, f"{f['met']}/{f['cases']}")
        if f["diverged"]:
            return Cell(FAILS, f"{f['diverged']}/{f['cases']} div.")
        return Cell(PARTLY, f"{f['met']}/{f['cases']}")
    return cell


def _switching(eta: float) -> Callable[[dict, str], Cell | None]:
    def cell(table: dict, law: str) -> Cell | None:
        f = table.get(f"{law}, eta={eta:g}")
        if f is None:
            return None
        if f["chattering"] is None:
            return Cell(FAILS, "diverged")
        return Cell(WORKS if f["chattering"] <= SMOOTH_CHATTERING else PARTLY, f"{f['chattering']:.2g}")
    return cell


def _montecarlo(table: dict, law: str) -> Cell | None:
    f = table.get(law)
    if f is None or not f["runs"]:
        return None
    if f["diverged"] == 0:
        return Cell(WORKS, f"{f['sum_rms_median']:.3g}")
    return Cell(FAILS if 2 * f["diverged"] >= f["runs"] else PARTLY, f"{f['diverged']}/{f['runs']} div.")


# (study, column label, cell rule): the harshest case each study runs, in the page's order
COLUMNS: tuple[tuple[str, str, Callable[[dict, str], Cell | None]], ...] = (
    ("step", "h = 1 ms\n(Σ RMS)", _step(1e-3)),
    ("step", "h = 5 ms\n(Σ RMS)", _step(5e-3)),
    ("limit", "40 N·m box\n(Σ RMS)", _limit("40 N m")),
    ("limit", "20 N·m box\n(Σ RMS)", _limit("20 N m")),
    ("mass", "plant/model F\nconverges, 1 ms", _mass(1e-3)),
    ("initial", "±3, ±10 rad\nno box", _initial("none")),
    ("initial", "±3, ±10 rad\n40 N·m", _initial("40 N m")),
    ("switching", "sign, η̄ = 0.1\n(N·m/s)", _switching(0.1)),
    ("montecarlo", "±30 % MC on\nhardware (Σ RMS)", _montecarlo),
)


def map_cells(tables: dict[str, dict[str, Any]]) -> tuple[list[str], dict[str, list[Cell]]]:
    """The columns that ran and, per law, its cells (``tables``: study name -> its facts table)."""
    labels: list[str] = []
    cells: dict[str, list[Cell]] = {law: [] for law in LAWS}
    for study, label, rule in COLUMNS:
        if study not in tables:
            continue
        column = {law: rule(tables[study], law) for law in LAWS}
        if any(c is None for c in column.values()):
            continue
        labels.append(label)
        for law, c in column.items():
            cells[law].append(c)
    return labels, cells


def map_figure(tables: dict[str, dict[str, Any]]) -> Figure:
    """The grid of ``map_cells``, coloured by verdict, each cell with its number."""
    labels, cells = map_cells(tables)
    laws = list(LAWS)
    grid = np.array([[c.verdict for c in cells[law]] for law in laws], dtype=float).reshape(len(laws), len(labels))
    fig = Figure(figsize=(1.6 + 0.95 * max(len(labels), 1), 3.2), layout="constrained")
    ax = fig.subplots()
    ax.imshow(grid, cmap=ListedColormap(VERDICT_COLORS), vmin=-0.5, vmax=2.5, aspect="auto")
    for i, law in enumerate(laws):
        for j, c in enumerate(cells[law]):
            ax.text(j, i, c.text, ha="center", va="center", fontsize=9.5,
                    color="white" if c.verdict == FAILS else "black")
    ax.set_xticks(range(len(labels)), labels, fontsize=8.5)
    ax.set_yticks(range(len(laws)), laws, fontsize=9.5)
    ax.tick_params(which="both", length=0)
    ax.set_xticks(np.arange(len(labels) + 1) - 0.5, minor=True)
    ax.set_yticks(np.arange(len(laws) + 1) - 0.5, minor=True)
    ax.grid(which="minor", color="white", lw=2)
    for side in ax.spines.values():
        side.set_visible(False)
    handles = [Patch(color=col, label=name) for col, name in zip(VERDICT_COLORS, VERDICT_NAMES)]
    ax.legend(handles=handles, loc="lower center", bbox_to_anchor=(0.5, 1.0), ncol=3, fontsize=9, frameon=False)
    return fig
