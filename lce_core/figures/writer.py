"""Figures without pyplot: `new_figure` makes one, `write_figure` writes it (PNG, PDF).

A `matplotlib.figure.Figure` made directly belongs to no pyplot window and needs
no backend: `savefig` draws each file with the renderer of its format (Agg for
PNG), so the figures are the same headless, in a notebook or under whatever
backend a caller has chosen, and nothing in lce_core.figures selects one. Such
a figure is freed like any other object: there is nothing to close.
"""

from __future__ import annotations

from pathlib import Path

from matplotlib.figure import Figure

DPI = 150  # resolution of PNG output; a PDF is vector (its few raster parts at the figure's own dpi)
RASTER = {".png"}


def new_figure(nrows: int = 1, ncols: int = 1, *, figsize, layout=None, **subplots):
    """(figure, axes) as `pyplot.subplots` gives them, for a figure outside pyplot.

    `layout` is the figure's layout engine (None: `write_figure` applies a tight
    layout; "constrained": the figure lays itself out); `subplots` go to
    `Figure.subplots` (squeeze, sharex, sharey, ...)."""
    fig = Figure(figsize=figsize, layout=layout)
    return fig, fig.subplots(nrows, ncols, **subplots)


def write_figure(fig: Figure, out, *, formats=None, title: str = "", title_size=None, dpi: int = DPI) -> list[Path]:
    """Write `fig`: its title (if any), a tight layout (unless the figure has a layout
    engine of its own), then one file per format, directories created.

    `formats` None: the one file `out`, its format from its suffix (.png, .pdf, ...);
    else `out` with its suffix replaced by each format ("png", "pdf"). `dpi` is the
    resolution of PNG files. Returns the paths written."""
    if title:
        fig.suptitle(title, **({} if title_size is None else {"fontsize": title_size}))
    if fig.get_layout_engine() is None:
        fig.tight_layout()
    out = Path(out)
    paths = [out] if formats is None else [out.with_suffix(f".{f.lstrip('.')}") for f in formats]
    for path in paths:
        path.parent.mkdir(parents=True, exist_ok=True)
        fig.savefig(path, dpi=dpi if path.suffix.lower() in RASTER else "figure")
    return paths
