"""Figure of a convergence study (table of `lce_core.analysis.convergence.study_table`).

One row per threshold: the value against the refinement measure (h or dt, log
axis) with the Richardson-extrapolated value, and, log-log, |value - extrapolated|
with a line of the observed slope p through the finest level.
"""

from __future__ import annotations

import math

import numpy as np

from lce_core.figures.writer import new_figure, write_figure

MEASURE_LABELS = {"h": "mean cell size h [m]", "dt": r"time step $\Delta t$ [s]"}


def _values_panel(ax, d, measure, name, unit, ext):
    ax.plot(d[measure], d["value"], "o-", color="C0")
    if math.isfinite(ext):
        ax.axhline(ext, ls="--", color="C1", label=f"extrapolated {ext:.5g}")
        ax.legend(fontsize="small")
    ax.set_xscale("log")
    ax.set_xlabel(MEASURE_LABELS[measure])
    ax.set_ylabel(f"{name} [{unit}]")


def _error_panel(ax, d, measure, ext, order, note):
    x, err = d[measure].to_numpy(float), np.abs(d["value"].to_numpy(float) - ext)
    ok = np.isfinite(err) & (err > 1e-10 * abs(ext))  # below round-off: the level is the limit
    if not ok.any():
        ax.text(
            0.5, 0.5, f"no extrapolation:\n{note}", ha="center", va="center", transform=ax.transAxes, fontsize="small"
        )
        ax.set_xticks([])
        ax.set_yticks([])
        return
    ax.loglog(x[ok], err[ok], "o-", color="C0", label="|value - extrapolated|")
    if math.isfinite(order):
        i = np.nonzero(ok)[0][-1]
        xs = np.array([x[ok].min(), x[ok].max()])
        ax.loglog(xs, err[i] * (xs / x[i]) ** order, ":", color="C3", label=f"slope p = {order:.2f}")
    ax.legend(fontsize="small")
    ax.set_xlabel(MEASURE_LABELS[measure])


def convergence_figure(table, measure: str, out, title: str = ""):
    """Write `out` (PNG) for a study table; one row of two panels per threshold."""
    names = list(dict.fromkeys(table["threshold"]))
    fig, axes = new_figure(len(names), 2, figsize=(8.8, 3.0 * len(names)), squeeze=False)
    for (ax_v, ax_e), name in zip(axes, names):
        d = table[table["threshold"] == name].sort_values("level")
        ext, order, note = float(d["extrapolated"].iloc[0]), float(d["order"].iloc[0]), str(d["note"].iloc[0])
        _values_panel(ax_v, d, measure, name, d["unit"].iloc[0], ext)
        _error_panel(ax_e, d, measure, ext, order, note)
        ax_e.set_title(f"p = {order:.2f}" if math.isfinite(order) else note, fontsize="small")
    write_figure(fig, out, title=title)
