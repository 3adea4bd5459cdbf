"""Parameter sweeps: expand a sweep's grid into runs with self-describing ids.

A sweep names a case file, fixed overrides (`set`) and a grid of axes (dotted
case keys → value lists); its runs are the Cartesian product of the grid. A
run id names its parameters, e.g. `theta0~30__rate~0.1`, so every output path
says what it holds.
"""

from __future__ import annotations

import itertools


def axis_name(key: str) -> str:
    """Short dimension name of a dotted case key: `material.theta0` → `theta0`."""
    return key.rsplit(".", 1)[-1]


def _fmt(v) -> str:
    return f"{v:g}" if isinstance(v, float) else str(v)


def expand(sweep: dict) -> list[dict]:
    """Runs of one sweep: [{'id', 'params' (axis → value), 'overrides' (dotted → value)}]."""
    grid = sweep.get("grid", {})
    keys = list(grid)
    runs = []
    for values in itertools.product(*(grid[k] for k in keys)):
        params = {axis_name(k): v for k, v in zip(keys, values)}
        rid = "__".join(f"{axis_name(k)}~{_fmt(v)}" for k, v in zip(keys, values)) or "base"
        overrides = dict(sweep.get("set", {}))
        overrides.update(dict(zip(keys, values)))
        runs.append({"id": rid, "params": params, "overrides": overrides})
    return runs


def one_run_sweep(case: str, fixed: dict | None, overrides: dict) -> dict:
    """A sweep of exactly one run: `overrides` as a grid of one value each (so the run id
    names them, e.g. `nx~40__ny~4`) on top of the `fixed` overrides. Convergence levels
    and the runs of a comparison are sweeps of this kind."""
    sweep = {"case": case, "grid": {k: [v] for k, v in overrides.items()}}
    if fixed:
        sweep["set"] = dict(fixed)
    return sweep


def run_table(config: dict) -> dict:
    """{sweep: {run id: run}} for every sweep of a workflow config."""
    return {name: {r["id"]: r for r in expand(sw)} for name, sw in config["sweeps"].items()}


def overrides_args(overrides: dict) -> list[str]:
    """`--set key=value` arguments for `lce run`."""
    out = []
    for k, v in overrides.items():
        out += ["--set", f"{k}={v}"]
    return out
