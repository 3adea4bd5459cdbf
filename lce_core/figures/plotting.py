"""Figures from history files: voltage [kV] on the vertical axis, as in the paper."""

from __future__ import annotations

from pathlib import Path

import matplotlib

matplotlib.use("Agg")
import matplotlib.pyplot as plt  # noqa: E402
import xarray as xr  # noqa: E402


def write_png(fig, out, title: str = ""):
    """Title (if any), tight layout, `out` as PNG at 150 dpi (its directory created); closes `fig`."""
    if title:
        fig.suptitle(title)
    fig.tight_layout()
    out = Path(out)
    out.parent.mkdir(parents=True, exist_ok=True)
    fig.savefig(out, dpi=150)
    plt.close(fig)


def plot_histories(dirs, out, labels=None):
    """Two panels: φ [kV] against λ1 and against θ [deg] for each run directory."""
    fig, axes = plt.subplots(1, 2, figsize=(9, 4), sharey=True)
    for i, d in enumerate(dirs):
        ds = xr.open_dataset(Path(d) / "history.nc", engine="h5netcdf")
        label = labels[i] if labels and i < len(labels) else Path(d).name
        kv = ds["phi"] / 1e3
        axes[0].plot(ds["lambda1"], kv, label=label)
        axes[1].plot(ds["theta"], kv, label=label)
        ds.close()
    axes[0].set_xlabel(r"$\lambda_1$ = F$_{11}$ at (L$_x$/2, L$_y$/2)")
    axes[1].set_xlabel(r"$\theta$ [deg] at (L$_x$/2, 3L$_y$/4)")
    axes[0].set_ylabel(r"$\phi$ [kV]")
    for ax in axes:
        ax.grid(alpha=0.3)
    axes[1].legend(fontsize=8)
    write_png(fig, out)
