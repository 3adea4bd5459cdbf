"""lce_core: finite-strain electro-viscoelastic nematic LCE solver (dolfinx).

The public API, three calls:

    from lce_core import load_case, run_case, read_history
    case = load_case("config/cases/freedericksz-published.yaml", {"loading.steps": 50})
    code, status = run_case(case, "results/fr")
    ds = read_history("results/fr/history.nc")     # xarray, with units

`load_case` and `read_history` load no dolfinx or PETSc; `run_case` does
(importing `dolfinx_solver` first, which sets up the wheel's PETSc). The
subpackages and what each may import: docs/architecture.md.
"""

__version__ = "0.1.0"

# name → (module, name there); imported on first use, so that `import lce_core`
# (and the pure layers under it) stays free of the solver stack
_API = {
    "load_case": ("lce_core.params", "load_case"),
    "ParameterError": ("lce_core.params", "ParameterError"),
    "run_case": ("lce_core.run.runner", "run_case"),
    "read_history": ("lce_core.analysis.aggregate", "load_history"),
}
__all__ = ["__version__", *_API]


def __getattr__(name):
    if name not in _API:
        raise AttributeError(f"module 'lce_core' has no attribute {name!r}")
    import importlib

    module, attr = _API[name]
    return getattr(importlib.import_module(module), attr)
