"""Paper figures from sweep datasets and run snapshots (seaborn/matplotlib).

Axes follow the paper: voltage [kV] on the vertical axis against λ1 or θ [deg];
legends name the swept parameter. Every figure is written as PNG and PDF
(`lce_core.figures.writer`): `out` is the path of either, or of both without a
suffix. `paper_figure` and `snapshot_figure` are the bodies of the workflow's
`figure` and `snapshot` rules.
"""

from __future__ import annotations

import json
from pathlib import Path

import numpy as np
import seaborn as sns
import xarray as xr
from matplotlib.collections import PolyCollection
from matplotlib.colors import ListedColormap, Normalize
from matplotlib.lines import Line2D
from matplotlib.patches import Rectangle

from lce_core.figures.writer import new_figure, write_figure

LABELS = {
    "lambda1": r"$\lambda_1$",
    "theta": r"$\theta$ [deg]",
    "principal_stretch": r"largest principal stretch",
    "tip_rotation": "tip rotation [deg]",
    "midline_amplitude": r"max $|u_y|$ on mid-line [m]",
}
AXIS_LABELS = {
    "theta0": r"$\theta_0$ [deg]",
    "r": "r",
    "rate": "ramp rate [1/s]",
    "strain_rate": r"$\dot\lambda$ [1/s]",
    "electrode_height": r"$y_e/L_y$",
    "aspect_ratio": r"$L_x/L_y$",
    "rotational_viscosity": r"$\gamma_1$ [Pa s]",
    "amplitude": r"seed $\varepsilon$ [$L_y$]",
    "shape": "seed shape",
}


FORMATS = ("png", "pdf")  # every figure of this module, beside each other


# cell colours of the mode maps: none (or mixed), modes 1, 2, 3, and 4 and above
MODE_COLOURS = ListedColormap(["0.85", "tab:blue", "tab:orange", "tab:green", "tab:red"])


def _mode_cells(ax, mode):
    """Colour the cells of `ax` (one per entry of the 2-D array `mode`, rows up) by mode number;
    the mappable, for a colour bar."""
    rows, cols = mode.shape
    values = np.clip(np.nan_to_num(mode, nan=0.0), 0, 4)
    return ax.pcolormesh(np.arange(cols + 1), np.arange(rows + 1), values, cmap=MODE_COLOURS, vmin=-0.5, vmax=4.5)


# thresholds marked on the response curves: table column → (marker, legend label)
MARKS = {"freedericksz_mid_kV": ("o", "Fréedericksz mid"), "critical_kV": ("*", "critical (tangent)")}


def _mark_thresholds(ax, row: dict, y, phi, color):
    """Mark a run's thresholds on its curve (response y against φ [kV]): Fréedericksz
    mid voltage, the critical point of the stability analysis with its mode number,
    and the rotation reversals of a bending run."""
    ok = np.isfinite(y) & np.isfinite(phi)
    if ok.sum() < 2:
        return
    y, phi = y[ok], phi[ok]
    points = [(col, row.get(col)) for col in MARKS]
    reversals = row.get("rotation_reversals_kV")
    if isinstance(reversals, str) and reversals:
        points += [("reversal", float(v)) for v in reversals.split(";")]
    for col, kv in points:
        if kv is None or not np.isfinite(kv) or not phi[0] <= kv <= phi[-1]:
            continue
        marker = MARKS[col][0] if col in MARKS else "v"
        at = float(np.interp(kv, phi, y))
        ax.plot(at, kv, marker=marker, color=color, mec="k", mew=0.5, ms=7 if marker == "*" else 5, zorder=5)
        if col == "critical_kV" and row.get("critical_mode"):
            ax.annotate(
                f"m{int(row['critical_mode'])}", (at, kv), fontsize=6, xytext=(3, 2), textcoords="offset points"
            )


def voltage_response(datasets: dict, out, responses=("theta", "lambda1"), title=""):
    """One row per sweep; one panel per response with voltage [kV] vertical; the
    extracted thresholds are marked on each curve (see `_mark_thresholds`)."""
    sns.set_theme(style="whitegrid", context="paper")
    fig, axes = new_figure(
        len(datasets), len(responses), figsize=(4.2 * len(responses), 3.4 * len(datasets)), squeeze=False, sharey="row"
    )
    for row, (name, ds) in enumerate(datasets.items()):
        axis = json.loads(ds.attrs["axes"])[0]
        values = ds[f"run_{axis}"].values
        table = json.loads(ds.attrs.get("thresholds_json", "[]"))
        palette = sns.color_palette("viridis", len(values))
        for col, resp in enumerate(responses):
            ax = axes[row, col]
            raw = ds["raw_phi"].values / 1e3
            for i, v in enumerate(values):
                if resp in ("lambda1", "theta"):
                    y = ds[f"raw_{resp}"].values[i]
                    ax.plot(y, raw[i], color=palette[i], label=f"{v:g}")
                    if i < len(table):
                        _mark_thresholds(ax, table[i], y, raw[i], palette[i])
                elif resp in ds:
                    y = ds[resp].isel({axis: list(ds[axis].values).index(v)}).values
                    ax.plot(y, ds["phi"].values / 1e3, color=palette[i], label=f"{v:g}")
                    if i < len(table):
                        _mark_thresholds(ax, table[i], y, ds["phi"].values / 1e3, palette[i])
            ax.set_xlabel(LABELS.get(resp, resp))
            ax.set_ylabel(r"$\phi$ [kV]")
            ax.set_title(f"({chr(97 + row * len(responses) + col)}) {name}", fontsize=9)
        axes[row, -1].legend(title=AXIS_LABELS.get(axis, axis), fontsize=7, title_fontsize=8)
    keys = [Line2D([], [], ls="", marker=m, color="0.5", mec="k", mew=0.5, label=lab) for m, lab in MARKS.values()]
    keys.append(Line2D([], [], ls="", marker="v", color="0.5", mec="k", mew=0.5, label="rotation reversal"))
    axes[0, 0].legend(handles=keys, fontsize=6, loc="lower right")
    return write_figure(fig, out, formats=FORMATS, title=title, title_size=10)


def mode_map(ds: xr.Dataset, out, title="", which="critical"):
    """Mode selection (Figs 14, 16): ramp rate × electrode height, a panel per Lx/Ly;
    each cell coloured by the critical mode from the tangent and labelled with its
    critical voltage [kV]. Where no eigenvalue crossed zero (an imperfect
    bifurcation), the cell shows the mode of the smallest stability margin and its
    voltage as "~kV", hatched. `which` = "observed": the visible mode instead
    (observed_mode, observed_visible_kV; hatched where no mode became visible)."""
    sns.set_theme(style="white", context="paper")
    ratios = ds["aspect_ratio"].values if "aspect_ratio" in ds.dims else [None]
    rates, heights = ds["rate"].values, ds["electrode_height"].values
    fig, axes = new_figure(1, len(ratios), figsize=(3.6 * len(ratios) + 1.6, 3.2), squeeze=False, layout="constrained")
    for ax, ratio in zip(axes[0], ratios):
        sub = ds.sel(aspect_ratio=ratio) if ratio is not None else ds

        def grid(v, sub=sub):
            if v not in sub:
                return np.full((len(heights), len(rates)), np.nan)
            return sub[v].transpose("electrode_height", "rate").values

        if which == "observed":
            mode, kv = grid("observed_mode"), grid("observed_visible_kV")
            crossed = np.isfinite(kv)
            kv_shown = kv
        else:
            mode, kv = grid("critical_mode"), grid("critical_kV")
            crossed = np.isfinite(kv)
            mode = np.where(crossed, mode, grid("margin_mode"))
            kv_shown = np.where(crossed, kv, grid("margin_kV"))
        mesh = _mode_cells(ax, mode)
        for i in range(len(heights)):
            for j in range(len(rates)):
                if not crossed[i, j]:
                    ax.add_patch(Rectangle((j, i), 1, 1, fill=False, hatch="//", edgecolor="0.4", lw=0))
                if np.isfinite(kv_shown[i, j]):
                    ax.text(
                        j + 0.5,
                        i + 0.5,
                        f"{_mode_name(mode[i, j])}\n{'' if crossed[i, j] else '~'}{kv_shown[i, j]:.2f}",
                        ha="center",
                        va="center",
                        fontsize=8,
                    )
        ax.set_xticks(np.arange(len(rates)) + 0.5, [f"{r:g}" for r in rates])
        ax.set_yticks(np.arange(len(heights)) + 0.5, [f"{h:.2f}" for h in heights])
        ax.set_xlabel("ramp rate [1/s]")
        ax.set_ylabel(AXIS_LABELS["electrode_height"])
        ax.set_title(rf"$L_x/L_y$ = {ratio:g}" if ratio is not None else "", fontsize=9)
    cb = fig.colorbar(mesh, ax=axes[0].tolist(), ticks=range(5))
    cb.set_label(
        "visible mode (0: none)" if which == "observed" else "critical mode (0: none or mixed; 4: 4 and above)"
    )
    return write_figure(fig, out, formats=FORMATS, title=title, title_size=9)


def _seed_cells(ds: xr.Dataset):
    """The panels (ramp rate × γ1) of a seeded sweep (axes rate, rotational_viscosity, shape,
    amplitude), each a function of (shape, amplitude) → the threshold `v` there."""
    rates = ds["rate"].values if "rate" in ds.dims else [None]
    gammas = ds["rotational_viscosity"].values if "rotational_viscosity" in ds.dims else [None]

    def pick(v, rate, gamma):
        if v not in ds:
            return None
        sub = ds[v]
        if rate is not None:
            sub = sub.sel(rate=rate)
        if gamma is not None:
            sub = sub.sel(rotational_viscosity=gamma)
        return sub.transpose("shape", "amplitude").values.astype(float)

    return rates, gammas, pick


def seeded_modes(ds: xr.Dataset, out, title=""):
    """Which mode a seeded run shows (config/seeded.yaml): a panel per ramp rate (columns) and
    γ1 (rows); in each, a cell per seed shape × amplitude ε, coloured by the observed mode
    (mid-line amplitude first reaching δ) and labelled "observed / predicted" with both
    visible voltages [kV] (each run's predicted_mode and predicted_visible_kV: predicted_from
    says from what)."""
    sns.set_theme(style="white", context="paper")
    rates, gammas, pick = _seed_cells(ds)
    shapes, amps = ds["shape"].values, ds["amplitude"].values
    fig, axes = new_figure(
        len(gammas), len(rates), figsize=(3.4 * len(rates) + 1.4, 2.4 * len(gammas) + 0.4), squeeze=False,
        layout="constrained",
    )  # fmt: skip
    mesh = None
    for row, gamma in enumerate(gammas):
        for col, rate in enumerate(rates):
            ax = axes[row, col]
            observed, observed_kv = pick("observed_mode", rate, gamma), pick("observed_visible_kV", rate, gamma)
            predicted, predicted_kv = pick("predicted_mode", rate, gamma), pick("predicted_visible_kV", rate, gamma)
            if observed is None:
                observed = observed_kv = np.full((len(shapes), len(amps)), np.nan)
            if predicted is None:
                predicted = predicted_kv = np.full_like(observed, np.nan)
            mesh = _mode_cells(ax, observed)
            for i in range(len(shapes)):
                for j in range(len(amps)):
                    if predicted[i, j] != observed[i, j] and np.isfinite(predicted[i, j]):
                        ax.add_patch(Rectangle((j, i), 1, 1, fill=False, hatch="//", edgecolor="0.3", lw=0))
                    ax.text(
                        j + 0.5, i + 0.5,
                        f"{_mode_label(observed[i, j])} / {_mode_label(predicted[i, j])}\n"
                        f"{_kv(observed_kv[i, j])} / {_kv(predicted_kv[i, j])}",
                        ha="center", va="center", fontsize=7,
                    )  # fmt: skip
            ax.set_xticks(np.arange(len(amps)) + 0.5, [f"{a:g}" for a in amps])
            ax.set_yticks(np.arange(len(shapes)) + 0.5, [str(s) for s in shapes])
            ax.set_xlabel(AXIS_LABELS["amplitude"])
            head = [
                f"rate {rate:g} 1/s" if rate is not None else "",
                rf"$\gamma_1$ = {gamma:g} Pa s" if gamma is not None else "",
            ]
            ax.set_title(", ".join(h for h in head if h), fontsize=9)
    cb = fig.colorbar(mesh, ax=axes.ravel().tolist(), ticks=range(5))
    cb.set_label("observed mode (cell text: observed / predicted, kV; hatched: they differ)")
    return write_figure(fig, out, formats=FORMATS, title=title, title_size=9)


def seeded_mode_map(ds: xr.Dataset, out, title=""):
    """Mode selection from a seed (Figs 14, 16): ramp rate × electrode height per panel; a row per
    seed (shape, amplitude ε), a pair of columns per Lx/Ly: the observed mode (mid-line amplitude
    first reaching δ) and the predicted one, each cell labelled with its visible voltage [kV].
    With a response ladder in the dataset (`lce_core.analysis.seeding.response_ladder`) the rows
    are the ladder's seeds, predicted from the linear response whether run or not, and the
    observed panels of seeds that were not run stay empty; else the rows are the seeded runs and
    the prediction is each run's predicted_mode."""
    sns.set_theme(style="white", context="paper")
    ratios = ds["aspect_ratio"].values if "aspect_ratio" in ds.dims else [None]
    ladder = "response_predicted_mode" in ds
    run_amps = [a for a in ds["amplitude"].values if a > 0] if "amplitude" in ds.dims else []
    if ladder:
        seeds = [(sh, a) for sh in ds["seed_shape"].values for a in ds["seed_amplitude"].values]
    else:
        seeds = [(sh, a) for sh in ds["shape"].values for a in run_amps]
    rates, heights = ds["rate"].values, ds["electrode_height"].values
    fig, axes = new_figure(
        len(seeds), 2 * len(ratios), figsize=(2.6 * 2 * len(ratios) + 1.4, 2.0 * len(seeds) + 0.4), squeeze=False,
        layout="constrained",
    )  # fmt: skip
    blank = np.full((len(heights), len(rates)), np.nan)

    def cells(var, sel, ratio):
        if var not in ds:
            return blank
        sub = ds[var].sel(sel)
        if ratio is not None:
            sub = sub.sel(aspect_ratio=ratio)
        return sub.transpose("electrode_height", "rate").values.astype(float)

    mesh = None
    for row, (shape, amp) in enumerate(seeds):
        was_run = any(np.isclose(amp, a) for a in run_amps)
        run_sel = {"shape": shape, "amplitude": amp} if was_run else None
        for c, ratio in enumerate(ratios):
            panels = {
                "observed": [
                    cells(v, run_sel, ratio) if run_sel else blank for v in ("observed_mode", "observed_visible_kV")
                ],
                "predicted": [
                    cells(v, {"seed_shape": shape, "seed_amplitude": amp}, ratio)
                    for v in ("response_predicted_mode", "response_predicted_visible_kV")
                ]
                if ladder
                else [cells(v, run_sel, ratio) for v in ("predicted_mode", "predicted_visible_kV")],
            }
            for k, (which, (mode, kv)) in enumerate(panels.items()):
                ax = axes[row, 2 * c + k]
                mesh = _mode_cells(ax, mode)
                for i in range(len(heights)):
                    for j in range(len(rates)):
                        ax.text(j + 0.5, i + 0.5, f"{_mode_label(mode[i, j])}\n{_kv(kv[i, j])}", ha="center",
                                va="center", fontsize=6)  # fmt: skip
                ax.set_xticks(np.arange(len(rates)) + 0.5, [f"{r:g}" for r in rates], fontsize=6)
                ax.set_yticks(np.arange(len(heights)) + 0.5, [f"{h:.2f}" for h in heights], fontsize=6)
                ratio_text = rf"$L_x/L_y$ {ratio:g}, " if ratio is not None else ""
                state = "" if which == "predicted" or run_sel else " (not run)"
                ax.set_title(f"{which}{state}: {ratio_text}{shape}, ε {amp:g}", fontsize=7)
                if row == len(seeds) - 1:
                    ax.set_xlabel("ramp rate [1/s]", fontsize=7)
                if c == 0 and k == 0:
                    ax.set_ylabel(AXIS_LABELS["electrode_height"], fontsize=7)
    cb = fig.colorbar(mesh, ax=axes.ravel().tolist(), ticks=range(5), shrink=0.5)
    cb.set_label("visible mode (cell text: mode, visible voltage in kV)")
    return write_figure(fig, out, formats=FORMATS, title=title, title_size=9)


def mode_amplitudes(datasets: dict, out, title="", columns: int = 4):
    """|amplitude| of the clamped-clamped modes 1-3 in the mid-line shape [Ly] against voltage
    (log scale), a panel per run (`columns` to a row), with the visibility amplitude δ: which
    mode the shape shows, and whether it grows (a straight rise on the log axis) or is forced
    (a slow one)."""
    sns.set_theme(style="whitegrid", context="paper")
    panels = [
        (name, ds, i) for name, ds in datasets.items() if "raw_mode_amplitudes" in ds for i in range(ds.sizes["run"])
    ]
    n = max(len(panels), 1)
    ncols = min(columns, n)
    nrows = -(-n // ncols)
    fig, axes = new_figure(nrows, ncols, figsize=(3.4 * ncols, 2.9 * nrows), squeeze=False, sharey=True)
    for ax in axes.flat[len(panels) :]:
        ax.set_visible(False)
    for ax, (name, ds, i) in zip(axes.flat, panels):
        kv = ds["raw_phi"].values[i] / 1e3
        amps = ds["raw_mode_amplitudes"].values[i]
        for k in range(min(3, amps.shape[1])):
            ax.plot(kv, np.abs(amps[:, k]), lw=1.0, color=f"C{k}", label=f"mode {k + 1}")
        rows = json.loads(ds.attrs.get("thresholds_json", "[]") or "[]")
        ax.set_yscale("log")
        ax.set_ylim(1e-5, 1.0)
        ax.set_xlabel(r"$\phi$ [kV]")
        run = str(ds["run"].values[i])
        ax.set_title(f"{name}\n{_short_run(run)}", fontsize=7)
        row = next((r for r in rows if r.get("run") == run), {})
        if np.isfinite(v := float(row.get("observed_visible_kV") or np.nan)):
            ax.axvline(v, color="k", ls=":", lw=0.8, label=f"visible: mode {row.get('observed_mode')}")
        ax.axhline(float(ds["run_visibility_amplitude"].values[i]), color="0.4", ls="--", lw=0.8, label=r"$\delta$")
        ax.legend(fontsize=5, loc="lower right")
    for ax in axes[:, 0]:
        ax.set_ylabel(r"|mode amplitude| [$L_y$]")
    return write_figure(fig, out, formats=FORMATS, title=title, title_size=10)


# shorter names of the sweep axes in panel titles
SHORT_AXES = {"rotational_viscosity": "γ1", "electrode_height": "y_e", "aspect_ratio": "Lx/Ly", "amplitude": "ε"}


def _short_run(run: str) -> str:
    """`rate~10__rotational_viscosity~0__shape~mode2` → `rate 10, γ1 0, shape mode2`."""
    parts = []
    for item in run.split("__"):
        axis, _, value = item.partition("~")
        parts.append(f"{SHORT_AXES.get(axis, axis)} {value}")
    return ", ".join(parts)


def _mode_label(mode) -> str:
    return "–" if not np.isfinite(mode) or mode == 0 else ("mixed" if mode == -3 else f"m{int(mode)}")


def _kv(v) -> str:
    return f"{v:.3f}" if np.isfinite(v) else "–"


def visible_voltage(ds: xr.Dataset, out, title=""):
    """Visible voltage [kV] against the seed amplitude ε (log axis), a panel per ramp rate: observed
    (markers, solid) and predicted (dashed) for each seed shape and γ1. Were a seed only the start
    of a growth at a steady rate s_k, the visible voltage would fall like V̇ ln(1/ε)/s_k, a straight
    line; the load's action on the crooked shape (docs/stability.md) bends it, and a seed against
    the perfect run's own amplitude delays the mode."""
    sns.set_theme(style="whitegrid", context="paper")
    rates, gammas, pick = _seed_cells(ds)
    shapes, amps = ds["shape"].values, ds["amplitude"].values
    fig, axes = new_figure(1, len(rates), figsize=(3.8 * len(rates), 3.2), squeeze=False, layout="constrained")
    seeded = np.asarray(amps, float) > 0  # the log axis shows the seeds; the perfect case (ε = 0) is a line
    for col, rate in enumerate(rates):
        ax = axes[0, col]
        for g, gamma in enumerate(gammas):
            observed, predicted = pick("observed_visible_kV", rate, gamma), pick("predicted_visible_kV", rate, gamma)
            suffix = f", γ1 {gamma:g}" if gamma is not None else ""
            if observed is not None and not seeded.all() and np.isfinite(observed[0, ~seeded][0]):
                ax.axhline(observed[0, ~seeded][0], color=f"C{2 * g}", ls=":", lw=0.8, label=f"perfect{suffix}")
            for i, shape in enumerate(shapes):
                color = f"C{2 * g + i}"
                name = f"{shape}{suffix}"
                if observed is not None:
                    ax.plot(
                        amps[seeded], observed[i, seeded], marker="o", color=color, lw=1.0, label=f"{name} observed"
                    )
                if predicted is not None:
                    ax.plot(
                        amps[seeded], predicted[i, seeded], marker="x", ls="--", color=color, lw=0.8,
                        label=f"{name} predicted",
                    )  # fmt: skip
        ax.set_xscale("log")
        ax.set_xlabel(AXIS_LABELS["amplitude"])
        ax.set_title(f"rate {rate:g} 1/s" if rate is not None else "", fontsize=9)
    axes[0, 0].set_ylabel("visible voltage [kV]")
    axes[0, -1].legend(fontsize=6)
    return write_figure(fig, out, formats=FORMATS, title=title, title_size=10)


def seed_response(ds: xr.Dataset, out, title="", mode: int = 1):
    """The path's response to a seed, per unit seed, against the seed grown at the rates: a panel
    per ramp rate (columns) and γ1 (rows); in each, for every seed ε of the mode-`mode` shape,
    R(V) = (a(V) − a_perfect(V))/ε of that mode's mid-line amplitude (solid; 1 at V = 0), and
    exp ∫ s dt from the perfect run's growth rates (dashed). Where the curves for different ε
    coincide the response is linear in the seed; where R exceeds exp ∫ s dt the load acts on
    the crooked shape besides growing it (docs/stability.md, "Which mode becomes visible")."""
    from lce_core.cases.visibility import amplification

    sns.set_theme(style="whitegrid", context="paper")
    rates, gammas, _ = _seed_cells(ds)
    fig, axes = new_figure(
        len(gammas), len(rates), figsize=(3.6 * len(rates), 3.0 * len(gammas)), squeeze=False, layout="constrained"
    )
    shape = f"mode{mode}"

    def runs_of(rate, gamma):
        keep = np.asarray(ds["run_shape"].values == shape) if "run_shape" in ds else np.ones(ds.sizes["run"], bool)
        for axis, value in (("rate", rate), ("rotational_viscosity", gamma)):
            if value is not None:
                keep &= np.isclose(ds[f"run_{axis}"].values.astype(float), value)
        return np.flatnonzero(keep)

    for row, gamma in enumerate(gammas):
        for col, rate in enumerate(rates):
            ax = axes[row, col]
            idx = runs_of(rate, gamma)
            eps = ds["run_amplitude"].values[idx].astype(float)
            perfect = idx[eps == 0]
            if perfect.size == 0:
                continue
            p = int(perfect[0])
            ok = np.isfinite(ds["raw_phi"].values[p])
            kv0 = ds["raw_phi"].values[p][ok] / 1e3
            a0 = ds["raw_mode_amplitudes"].values[p][ok, mode - 1]
            for n, (i, e) in enumerate(sorted(zip(idx[eps > 0], eps[eps > 0]), key=lambda c: c[1])):
                good = np.isfinite(ds["raw_phi"].values[i])
                kv = ds["raw_phi"].values[i][good] / 1e3
                a = ds["raw_mode_amplitudes"].values[i][good, mode - 1]
                upto = kv <= kv0[-1]
                response = (a[upto] - np.interp(kv[upto], kv0, a0)) / e
                ax.plot(kv[upto], np.abs(response), color=f"C{n}", lw=1.0, label=f"ε {e:g}")
            if "raw_growth_rates" in ds:
                t = ds["raw_time"].values[p][ok]
                grown = np.exp(
                    amplification(t, ds["raw_growth_rates"].values[p][ok], ds["raw_growth_modes"].values[p][ok], mode)
                )
                ax.plot(kv0, grown, color="k", ls="--", lw=1.0, label=r"$\exp\int s\,dt$")
            ax.set_yscale("log")
            ax.set_xlabel(r"$\phi$ [kV]")
            head = [
                f"rate {rate:g} 1/s" if rate is not None else "",
                rf"$\gamma_1$ = {gamma:g} Pa s" if gamma is not None else "",
            ]
            ax.set_title(", ".join(h for h in head if h), fontsize=9)
            ax.legend(fontsize=6)
    for ax in axes[:, 0]:
        ax.set_ylabel(f"mode-{mode} response per unit seed")
    return write_figure(fig, out, formats=FORMATS, title=title, title_size=10)


def eigenvalue_paths(datasets: dict, out, title=""):
    """Lowest eigenvalues of the quasi-static reduced Hessian against voltage, a panel per run."""
    sns.set_theme(style="whitegrid", context="paper")
    panels = [(name, ds, i) for name, ds in datasets.items() for i in range(ds.sizes["run"])]
    fig, axes = new_figure(1, len(panels), figsize=(3.6 * len(panels), 3.2), squeeze=False, sharey=True)
    for ax, (name, ds, i) in zip(axes[0], panels):
        kv = ds["raw_phi"].values[i] / 1e3
        ev = ds["raw_stability_eigenvalues"].values[i]
        for k in range(ev.shape[1]):
            ax.plot(kv, ev[:, k], lw=1.0, label=f"{k + 1}")
        ax.axhline(0.0, color="k", lw=0.6)
        axes_names = json.loads(ds.attrs["axes"])
        at = {a: ds[f"run_{a}"].values[i] for a in axes_names}  # this run's cell of the sweep
        crit = float(ds["critical_kV"].sel(at)) if "critical_kV" in ds else np.nan
        if np.isfinite(crit):
            mode = int(ds["critical_mode"].sel(at))
            ax.axvline(crit, color="tab:red", ls="--", lw=0.8)
            ax.annotate(f"mode {mode}, {crit:.2f} kV", (crit, 0.0), fontsize=7, rotation=90, va="bottom", ha="right")
        ax.set_xlabel(r"$\phi$ [kV]")
        ax.set_title(f"{name}\n{ds['run'].values[i].replace('__', ', ')}", fontsize=8)
    axes[0, 0].set_ylabel(r"eigenvalue [$\mu_0/L_y^2$]")
    axes[0, -1].legend(title="eigenvalue", fontsize=7, title_fontsize=8)
    return write_figure(fig, out, formats=FORMATS, title=title, title_size=10)


def growth_rates(datasets: dict, out, title=""):
    """Growth rates of the fastest-growing modes against the load, a panel per run, with the
    onset, step-resolution and instantaneous points (numerics.growth_rates; docs/stability.md)."""
    sns.set_theme(style="whitegrid", context="paper")
    panels = [(name, ds, i) for name, ds in datasets.items() for i in range(ds.sizes["run"])]
    fig, axes = new_figure(1, len(panels), figsize=(3.6 * len(panels), 3.2), squeeze=False, sharey=True)
    for ax, (name, ds, i) in zip(axes[0], panels):
        electric = "raw_phi" in ds
        x = ds["raw_phi"].values[i] / 1e3 if electric else ds["raw_stretch"].values[i]
        unit = "kV" if electric else "stretch"
        rates = ds["raw_growth_rates"].values[i]
        modes = ds["raw_growth_modes"].values[i] if "raw_growth_modes" in ds else np.full(rates.shape, np.nan)
        for k in range(rates.shape[1]):
            finite = np.isfinite(rates[:, k])
            ax.plot(x[finite], rates[finite, k], lw=1.0, color=f"C{k}", label=f"fastest {k + 1}")
            for m in np.unique(modes[finite, k][np.isfinite(modes[finite, k])]):
                at = finite & (modes[:, k] == m)
                ax.plot(x[at], rates[at, k], ls="none", marker=MODE_MARKERS.get(int(m), "x"), ms=3, color=f"C{k}")
        axes_names = json.loads(ds.attrs["axes"])
        cell = {a: ds[f"run_{a}"].values[i] for a in axes_names}
        for point, style in (("onset", ":"), ("step_resolution", "--"), ("instantaneous", "-.")):
            var = f"{point}_kV" if electric else f"{point}_stretch"
            if var in ds and np.isfinite(v := float(ds[var].sel(cell))):
                ax.axvline(v, color="k", ls=style, lw=0.8, label=point.replace("_", " "))
        ax.set_yscale("log")
        ax.set_xlabel(r"$\phi$ [kV]" if electric else r"stretch $\lambda$")
        ax.set_title(f"{name}\n{ds['run'].values[i].replace('__', ', ')} ({unit})", fontsize=8)
    axes[0, 0].set_ylabel(r"growth rate $s_k$ [1/s]")
    axes[0, -1].legend(fontsize=6)
    return write_figure(fig, out, formats=FORMATS, title=title, title_size=10)


# marker of a growing mode by its label (clamped-clamped mode number; 0 localised, -1 director)
MODE_MARKERS = {1: "o", 2: "s", 3: "^", 4: "D", 0: "*", -1: ".", -3: "+"}


def _mode_name(mode) -> str:
    """A cell's label: the mode number, "mixed" (-3, no shape carries 80 %), or "" (none)."""
    if not np.isfinite(mode) or mode == 0:
        return ""
    return "mixed" if mode == -3 else f"mode {int(mode)}"


def stress_stretch(ds: xr.Dataset, out, title=""):
    """Uniaxial engineering stress [MPa] against stretch: panel per θ0, colour by rate."""
    sns.set_theme(style="whitegrid", context="paper")
    axes_names = json.loads(ds.attrs["axes"])
    th0 = ds["theta0"].values if "theta0" in axes_names else [None]
    fig, axes = new_figure(1, len(th0), figsize=(3.6 * len(th0), 3.2), squeeze=False, sharey=True)
    for j, t0 in enumerate(th0):
        ax = axes[0, j]
        sub = ds.sel(theta0=t0) if t0 is not None else ds
        rates = sub["strain_rate"].values if "strain_rate" in sub.dims else [None]
        pal = sns.color_palette("rocket", len(rates))
        for i, rate in enumerate(rates):
            s = sub.sel(strain_rate=rate) if rate is not None else sub
            ax.plot(
                ds["stretch"].values,
                s["engineering_stress"].values / 1e6,
                color=pal[i],
                label=f"{rate:g} 1/s" if rate is not None else None,
            )
        ax.set_xlabel(r"stretch $\lambda$")
        ax.set_title(rf"$\theta_0$ = {t0:g}°" if t0 is not None else "", fontsize=9)
        if rates[0] is not None:
            ax.legend(fontsize=7)
    axes[0, 0].set_ylabel("engineering stress [MPa]")
    return write_figure(fig, out, formats=FORMATS, title=title, title_size=10)


def snapshots(path, out, loads=None, n_panels=6, glyphs=400, title=""):
    """Deformed body coloured by θ with director glyphs at chosen loads (Figs 6, 9, 12, 14)."""
    with xr.open_dataset(path, engine="h5netcdf") as f:
        ds = f.load()
    sel = (
        np.unique(np.linspace(0, ds.sizes["snapshot"] - 1, n_panels).round().astype(int))
        if loads is None
        else [int(np.argmin(np.abs(ds["load"].values - v))) for v in loads]
    )
    cells = ds["cells"].values
    fig, axes = new_figure(len(sel), 1, figsize=(7.0, 1.5 * len(sel) + 0.8), squeeze=False, layout="constrained")
    norm = Normalize(0.0, 180.0)
    for ax, k in zip(axes[:, 0], sel):
        x, y, t = ds["x"].values[k] * 1e3, ds["y"].values[k] * 1e3, ds["theta"].values[k]
        polys = np.stack([x[cells], y[cells]], axis=-1)
        pc = PolyCollection(polys, array=t[cells].mean(axis=1), cmap="twilight", norm=norm, edgecolor="none")
        ax.add_collection(pc)
        step = max(1, len(cells) // glyphs)
        cx, cy, ct = x[cells].mean(1)[::step], y[cells].mean(1)[::step], np.radians(t[cells].mean(1)[::step])
        ax.quiver(
            cx,
            cy,
            np.cos(ct),
            np.sin(ct),
            headwidth=0,
            headlength=0,
            headaxislength=0,
            pivot="mid",
            scale=60,
            width=0.002,
            color="k",
        )
        ax.set_aspect("equal")
        ax.autoscale_view()
        unit = "kV" if ds["load"].attrs.get("units") == "V" else ""
        val = ds["load"].values[k] / (1e3 if unit else 1.0)
        ax.set_title(f"{val:.2f} {unit}", fontsize=8)
        ax.set_xlabel("x [mm]", fontsize=7)
        ax.tick_params(labelsize=6)
    fig.colorbar(pc, ax=axes[:, 0].tolist(), label=r"$\theta$ [deg]", shrink=0.6)
    return write_figure(fig, out, formats=FORMATS, title=title, title_size=10)


def paper_figure(spec: dict, datasets, out, log=None) -> list[Path]:
    """Rule body of `figure`: the figure of kind spec["kind"] (a config `figures`
    entry) from the sweep datasets at the paths `datasets`, to `out` (PNG and PDF);
    a line naming them to `log`. Returns the paths written."""
    kind = spec["kind"]
    data = {}
    for p in datasets:
        with xr.open_dataset(p, engine="h5netcdf") as ds:
            data[Path(p).stem] = ds.load()
    first = next(iter(data.values()), None)
    title = spec.get("title", "")
    if kind == "voltage_response":
        paths = voltage_response(data, out, responses=spec.get("responses", ["theta", "lambda1"]), title=title)
    elif kind == "mode_map":
        paths = mode_map(first, out, title=title)
    elif kind == "eigenvalue_paths":
        paths = eigenvalue_paths(data, out, title=title)
    elif kind == "stress_stretch":
        paths = stress_stretch(first, out, title=title)
    elif kind == "growth_rates":
        paths = growth_rates(data, out, title=title)
    elif kind == "seeded_modes":
        paths = seeded_modes(first, out, title=title)
    elif kind == "visible_voltage":
        paths = visible_voltage(first, out, title=title)
    elif kind == "visible_mode_map":
        paths = mode_map(first, out, title=title, which="observed")
    elif kind == "mode_amplitudes":
        paths = mode_amplitudes(data, out, title=title)
    elif kind == "seeded_mode_map":
        paths = seeded_mode_map(first, out, title=title)
    elif kind == "seed_response":
        paths = seed_response(first, out, title=title)
    else:
        raise ValueError(
            f"figure kind {kind!r} is not one of voltage_response, mode_map, eigenvalue_paths, growth_rates, "
            "stress_stretch, seeded_modes, visible_voltage, seeded_mode_map, mode_amplitudes, visible_mode_map, "
            "seed_response"
        )
    if log:
        Path(log).write_text(f"{kind} from {', '.join(data)} → {', '.join(map(str, paths))}\n")
    return paths


def snapshot_figure(spec: dict, snapshots_file, out, log=None) -> list[Path]:
    """Rule body of `snapshot`: the panels of a config `snapshots` entry (loads in kV,
    title) from a run's snapshot file, to `out` (PNG and PDF); a line to `log`."""
    snap = Path(snapshots_file)
    if snap.stat().st_size == 0:
        # the simulate job leaves an empty file where the run wrote no snapshots
        raise SystemExit(
            f"{snap} is empty: the run wrote no snapshots; snapshot panels need a serial run "
            "(ranks: 1) with output.fields: true"
        )
    loads = spec.get("loads")
    paths = snapshots(snap, out, loads=[v * 1e3 for v in loads] if loads else None, title=spec.get("title", ""))
    if log:
        Path(log).write_text(f"snapshots of {snap} → {', '.join(map(str, paths))}\n")
    return paths
