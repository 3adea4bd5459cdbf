"""Figure of a curve comparison (`lce_core.analysis.comparison`).

One panel per compared curve with every run against the load (the reference in
black), and a last panel with each run's localisation ratio ρ (smallest det F over
its cell's mean) and the comparison's threshold: where a run's ρ has fallen, its
curve no longer describes the material.
"""

from __future__ import annotations

from lce_core.analysis.comparison import DEFAULT_LOCALISATION_RATIO, LOCALISATION, load_values
from lce_core.figures.writer import new_figure, write_figure


def comparison_figure(labels, histories, reference: str, curves, up_to, ratio: float, out, title: str = ""):
    """Write `out` (PNG): the curves of every run, and ρ, against the load."""
    panels = list(curves) + [LOCALISATION]
    fig, axes = new_figure(1, len(panels), figsize=(4.2 * len(panels), 3.6), squeeze=False)
    for k, (label, ds) in enumerate(zip(labels, histories)):
        if ds.sizes.get("time", 0) < 2:
            continue
        x = load_values(ds)
        # the reference underneath, wide and grey-black, so the runs on top stay visible
        ref = label == reference
        style = {"color": "k", "lw": 2.5, "alpha": 0.55, "zorder": 1} if ref else {"color": f"C{k % 10}", "lw": 1.0}
        for ax, name in zip(axes[0], panels):
            if name in ds:
                ax.plot(x, ds[name].values, label=label + (" (reference)" if ref else ""), **style)
    axis = "φ [kV]" if any("phi" in ds for ds in histories) else "stretch"
    for ax, name in zip(axes[0], panels):
        unit = next((str(ds[name].attrs.get("units", "")) for ds in histories if name in ds), "")
        ax.set_ylabel(f"{name} [{unit}]" if unit else name)
        ax.set_xlabel(axis)
        for top in up_to:
            ax.axvline(top, color="0.7", ls=":", lw=0.8)
    line = axes[0][-1].axhline(ratio, color="C3", ls="--", lw=0.8, label=f"ρ = {ratio:g}")
    axes[0][-1].legend(handles=[line], fontsize="x-small")
    axes[0][0].legend(fontsize="x-small")
    write_figure(fig, out, title=title)


def draw_comparison(name: str, spec: dict, labels, histories, out):
    """The figure of comparison `name` (its config entry `spec`), from the histories
    `lce_core.analysis.comparison.write_comparison` read."""
    ratio = spec.get("localisation_ratio", DEFAULT_LOCALISATION_RATIO)
    title = f"comparison {name} (reference {spec['reference']})"
    return comparison_figure(
        list(labels), histories, spec["reference"], spec["curves"], spec["up_to"], ratio, out, title
    )
