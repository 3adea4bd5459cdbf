"""Figures from history files: voltage [kV] on the vertical axis, as in the paper."""

from __future__ import annotations

from pathlib import Path

import xarray as xr

from lce_core.figures.writer import new_figure, write_figure


def plot_histories(dirs, out, labels=None):
    """Two panels: φ [kV] against λ1 and against θ [deg] for each run directory;
    `out` is written in the format of its suffix (.png at 150 dpi, or .pdf)."""
    fig, axes = new_figure(1, 2, figsize=(9, 4), sharey=True)
    for i, d in enumerate(dirs):
        with xr.open_dataset(Path(d) / "history.nc", engine="h5netcdf") as ds:
            label = labels[i] if labels and i < len(labels) else Path(d).name
            kv = ds["phi"] / 1e3
            axes[0].plot(ds["lambda1"], kv, label=label)
            axes[1].plot(ds["theta"], kv, label=label)
    axes[0].set_xlabel(r"$\lambda_1$ = F$_{11}$ at (L$_x$/2, L$_y$/2)")
    axes[1].set_xlabel(r"$\theta$ [deg] at (L$_x$/2, 3L$_y$/4)")
    axes[0].set_ylabel(r"$\phi$ [kV]")
    for ax in axes:
        ax.grid(alpha=0.3)
    axes[1].legend(fontsize=8)
    write_figure(fig, out)
