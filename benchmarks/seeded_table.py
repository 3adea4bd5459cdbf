"""The seeded runs of a study against their predictions, as a markdown table.

    python benchmarks/seeded_table.py results/seeded [--sweep seeded] [--halved seeded_halved]

One row per seeded run of `--sweep` (thresholds/<sweep>.csv): the observed mode and
visible voltage, the predicted ones and their distance (Δ = predicted / observed − 1),
the grown-seed prediction (rate_predicted_*) beside it, and, with `--halved`, the same
run of that sweep (the steps halved) with the change of either voltage. Then the
largest |Δ| and the largest change, and whether every row agrees in mode.
"""

from __future__ import annotations

import argparse
import math
from pathlib import Path

import pandas as pd

KEY = ["rate", "rotational_viscosity", "electrode_height", "aspect_ratio", "shape", "amplitude"]


def _mode_at(mode, kv) -> str:
    try:
        mode, kv = float(mode), float(kv)
    except (TypeError, ValueError):
        return "none"
    return "none" if not math.isfinite(mode) or mode == 0 else f"mode {int(mode)} at {kv:.3f} kV"


def _pct(a, b) -> float:
    return 100.0 * (a / b - 1.0) if math.isfinite(a) and math.isfinite(b) else math.nan


def table(root: Path, sweep: str, halved: str | None) -> tuple[str, dict]:
    t = pd.read_csv(root / "thresholds" / f"{sweep}.csv")
    key = [k for k in KEY if k in t]
    h = pd.read_csv(root / "thresholds" / f"{halved}.csv").set_index(key) if halved else None
    head = [*key, "observed", "predicted", "Δ", "grown seed: Δ"]
    if h is not None:
        head += ["halved: observed (change)", "predicted (change)"]
    lines = ["| " + " | ".join(head) + " |", "|" + " --- |" * len(head)]
    worst = {"Δ": 0.0, "change": 0.0, "modes_agree": True, "rows": 0}
    for _, r in t[t["amplitude"] > 0].sort_values(key).iterrows():
        obs, pred = r["observed_visible_kV"], r.get("predicted_visible_kV", math.nan)
        cells = [f"{r[k]:g}" if isinstance(r[k], float) else str(r[k]) for k in key]
        d = _pct(pred, obs)
        grown = _pct(r.get("rate_predicted_visible_kV", math.nan), obs)
        cells += [_mode_at(r["observed_mode"], obs), _mode_at(r.get("predicted_mode"), pred), f"{d:+.2f} %",
                  f"{grown:+.1f} %" if math.isfinite(grown) else "–"]  # fmt: skip
        worst["rows"] += 1
        worst["Δ"] = max(worst["Δ"], abs(d)) if math.isfinite(d) else math.inf
        worst["modes_agree"] &= r["observed_mode"] == r.get("predicted_mode")
        if h is not None:
            at = tuple(r[k] for k in key)
            if at in h.index:
                q = h.loc[at]
                c_obs = _pct(q["observed_visible_kV"], obs)
                c_pred = _pct(q.get("predicted_visible_kV", math.nan), pred)
                cells += [f"{_mode_at(q['observed_mode'], q['observed_visible_kV'])} ({c_obs:+.2f} %)",
                          f"{_mode_at(q.get('predicted_mode'), q.get('predicted_visible_kV'))} ({c_pred:+.2f} %)"]  # fmt: skip
                for c in (c_obs, c_pred):
                    worst["change"] = max(worst["change"], abs(c)) if math.isfinite(c) else math.inf
            else:
                cells += ["not run", ""]
        lines.append("| " + " | ".join(cells) + " |")
    return "\n".join(lines), worst


def main(argv=None) -> int:
    ap = argparse.ArgumentParser(description=__doc__, formatter_class=argparse.RawDescriptionHelpFormatter)
    ap.add_argument("results", type=Path)
    ap.add_argument("--sweep", default="seeded")
    ap.add_argument("--halved", default=None)
    args = ap.parse_args(argv)
    for sweep in filter(None, (args.sweep, args.halved)):
        if not (args.results / "thresholds" / f"{sweep}.csv").is_file():
            ap.error(f"no table {args.results}/thresholds/{sweep}.csv: run the sweep {sweep} first")
    text, worst = table(args.results, args.sweep, args.halved)
    print(text)
    print(
        f"\n{worst['rows']} seeded rows; modes agree on every row: {bool(worst['modes_agree'])}; "
        f"largest |Δ| {worst['Δ']:.2f} %"
        + (f"; largest change with halved steps {worst['change']:.2f} %" if args.halved else "")
    )
    return 0


if __name__ == "__main__":
    raise SystemExit(main())
