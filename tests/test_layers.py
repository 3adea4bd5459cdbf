"""The package's layers: no import runs up a layer, and the pure layers load without dolfinx.

Each subpackage of lce_core may import only itself and the subpackages listed
for it here (the layers below it). The table is the architecture: a new
dependency that points up (the parameters needing the solver, the aggregation
needing PETSc) fails this test before it fails a cluster job.
"""

from __future__ import annotations

import ast
import subprocess
import sys
from pathlib import Path

import pytest

PACKAGE = Path(__file__).resolve().parent.parent / "lce_core"

BELOW = {
    "cases": set(),
    "params": {"cases"},
    "model": {"params", "cases"},
    "fem": {"model", "params", "cases"},
    "solve": {"fem", "model", "params", "cases"},
    "stability": {"solve", "fem", "model", "params", "cases"},
    "run": {"stability", "solve", "fem", "model", "params", "cases"},
    "calibrate": {"fem", "model", "params", "cases"},
    "study": {"params", "cases"},
    "analysis": {"study", "params", "cases"},
    "figures": {"analysis", "study", "params", "cases"},
}
# the layers a user, a rule script or the config check loads without a solver
PURE = ("cases", "params", "study", "analysis", "figures")
NATIVE = ("dolfinx", "dolfinx_solver", "petsc4py", "slepc4py", "mpi4py", "ufl", "basix", "ffcx")


def _lce_imports(path: Path):
    """(line, lce_core module) of every import statement in a file, at any depth."""
    for node in ast.walk(ast.parse(path.read_text())):
        if isinstance(node, ast.ImportFrom) and node.module and node.level == 0:
            names = [node.module] if node.module != "lce_core" else [f"lce_core.{a.name}" for a in node.names]
            yield from ((node.lineno, n) for n in names if n.startswith("lce_core"))
        elif isinstance(node, ast.ImportFrom) and node.level > 0:
            yield node.lineno, "relative"
        elif isinstance(node, ast.Import):
            yield from ((node.lineno, a.name) for a in node.names if a.name.startswith("lce_core"))


def test_every_module_sits_in_a_declared_layer():
    packages = {p.name for p in PACKAGE.iterdir() if p.is_dir() and (p / "__init__.py").exists()}
    assert packages == set(BELOW), f"declare the layer of {packages ^ set(BELOW)} in BELOW"
    loose = sorted(p.name for p in PACKAGE.glob("*.py") if p.name not in ("__init__.py", "cli.py"))
    assert not loose, f"modules outside every layer: {loose}"


@pytest.mark.parametrize("layer", sorted(BELOW))
def test_no_import_runs_up_a_layer(layer):
    wrong = []
    for path in sorted((PACKAGE / layer).rglob("*.py")):
        for line, name in _lce_imports(path):
            parts = name.split(".")
            target = parts[1] if len(parts) > 1 else ""
            if name == "relative":
                wrong.append(f"{path.relative_to(PACKAGE)}:{line}: relative import (write lce_core.<layer>...)")
            elif target == "__version__":
                continue  # the root package: its version only
            elif target != layer and target not in BELOW[layer]:
                wrong.append(f"{path.relative_to(PACKAGE)}:{line}: {name} (allowed: {sorted(BELOW[layer])})")
    assert not wrong, "\n".join(wrong)


def _native_modules_after(statement: str) -> list[str]:
    code = f"{statement}\nimport sys\nprint(sorted({{m.split('.')[0] for m in sys.modules}} & set({NATIVE!r})))"
    r = subprocess.run([sys.executable, "-c", code], capture_output=True, text=True)
    assert r.returncode == 0, r.stderr
    return ast.literal_eval(r.stdout.strip().splitlines()[-1])


@pytest.mark.parametrize("layer", PURE)
def test_pure_layers_load_without_dolfinx_petsc_or_mpi(layer):
    modules = sorted(p.stem for p in (PACKAGE / layer).glob("*.py") if p.stem != "__init__")
    statement = "; ".join(f"import lce_core.{layer}.{m}" for m in modules) or f"import lce_core.{layer}"
    assert _native_modules_after(statement) == []


def test_lce_show_and_the_workflow_config_check_load_no_solver(tmp_path):
    """`lce show` resolves a case file, and the workflow validates every run's case,
    without loading dolfinx, PETSc or MPI (a login node, a rule that is not a simulation)."""
    case = PACKAGE.parent / "config" / "cases" / "buckling-published.yaml"
    show = f"from lce_core.cli import main; main(['show', {str(case)!r}])"
    assert _native_modules_after(show) == []
    check = (
        "from lce_core.params import load_case; from lce_core.study import sweeps, workflow_config; "
        f"load_case({str(case)!r})"
    )
    assert _native_modules_after(check) == []


def test_the_layer_check_sees_an_upward_import(tmp_path):
    """The walker finds an upward import wherever it is written (here inside a function)."""
    bad = tmp_path / "bad.py"
    bad.write_text("def f():\n    from lce_core.solve.solver import LCESolver\n    return LCESolver\n")
    assert list(_lce_imports(bad)) == [(2, "lce_core.solve.solver")]


def test_the_public_api_loads_a_case_without_the_solver():
    statement = (
        "import lce_core; "
        f"c = lce_core.load_case({str(PACKAGE.parent / 'config' / 'cases' / 'uniaxial-paper.yaml')!r}); "
        "assert c.case == 'uniaxial' and callable(lce_core.read_history)"
    )
    assert _native_modules_after(statement) == []
