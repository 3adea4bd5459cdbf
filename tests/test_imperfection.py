"""Imperfections as case data: validated entries, the perturbed mesh and director, a stress-free
reference, provenance, and a seeded strip that buckles into the seeded mode."""

import json
import math
from pathlib import Path
from types import SimpleNamespace

import numpy as np
import pytest
import xarray as xr
from dolfinx import fem
from mpi4py import MPI
from scipy.optimize import minimize_scalar

from lce_core.cases import setup_for
from lce_core.cases.thresholds import buckling_mode, clamped_modes
from lce_core.fem.boundary import Boundary, rectangle_mesh
from lce_core.fem.state import MixedState
from lce_core.params import ParameterError, build_case, load_case, reference
from lce_core.params.sections import Imperfection
from lce_core.study.sweeps import expand

ROOT = Path(__file__).resolve().parent.parent
EULER = ROOT / "config" / "cases" / "euler-strip.yaml"


def phi(n, x, length):
    """Clamped-clamped mode n scaled to max |φ| = 1, written here independently of
    lce_core.params.imperfection: the peak by a bounded scalar search around the grid's largest."""
    s = np.linspace(0.0, length, 4001)
    i = int(np.argmax(np.abs(clamped_modes(s, length, n)[n - 1])))
    lo, hi = s[max(i - 1, 0)], s[min(i + 1, s.size - 1)]
    res = minimize_scalar(
        lambda t: -abs(clamped_modes([t], length, n)[n - 1][0]), bounds=(lo, hi), method="bounded",
        options={"xatol": 1e-12},
    )  # fmt: skip
    return clamped_modes(x, length, n)[n - 1] / max(-res.fun, np.abs(clamped_modes(s, length, n)[n - 1]).max())


def _case(case, imperfection, **sections):
    return build_case({"case": case, "imperfection": imperfection, **sections})


def _mesh(case):
    return rectangle_mesh(setup_for(case), MPI.COMM_SELF)


COARSE = {"geometry": {"nx": 20, "ny": 3}}


# -- the mesh -----------------------------------------------------------------


def test_a_mode_2_entry_moves_every_node_height_by_eps_ly_phi2():
    eps = 2e-3
    perfect = _case("compression", [], **COARSE)
    seeded = _case("compression", [{"kind": "geometric", "shape": "mode2", "amplitude": eps}], **COARSE)
    x0, x = _mesh(perfect).geometry.x, _mesh(seeded).geometry.x
    lx = perfect.geometry["aspect_ratio"]  # lengths in Ly: ε Ly φ is ε φ
    assert np.array_equal(x[:, 0], x0[:, 0])  # only the heights move
    assert np.allclose(x[:, 1], x0[:, 1] + eps * phi(2, x0[:, 0], lx), rtol=0, atol=1e-15)
    assert np.abs(x[:, 1] - x0[:, 1]).max() == pytest.approx(eps, rel=1e-2)  # max |φ| = 1 (nodes near the peak)
    ends = np.isclose(x0[:, 0], 0.0) | np.isclose(x0[:, 0], lx)
    assert np.array_equal(x[ends, 1], x0[ends, 1])  # the clamped ends stay on their lines, exactly


def test_two_geometric_entries_add():
    a, b = 1e-3, 4e-4
    entries = [
        {"kind": "geometric", "shape": "mode1", "amplitude": a},
        {"kind": "geometric", "shape": "mode3", "amplitude": b},
    ]
    x0 = _mesh(_case("compression", [], **COARSE)).geometry.x
    x = _mesh(_case("compression", entries, **COARSE)).geometry.x
    lx = 20.0
    assert np.allclose(x[:, 1] - x0[:, 1], a * phi(1, x0[:, 0], lx) + b * phi(3, x0[:, 0], lx), rtol=0, atol=1e-15)


def _boundary(case):
    msh = _mesh(case)
    state = MixedState(msh, case, case.type.plane_stress)
    return Boundary(setup_for(case).fixes(), state.W, msh, fem.Constant(msh, 0.0))


def test_the_perturbed_bilayer_keeps_the_clamps_and_electrodes_of_the_perfect_one():
    """The markers are the unperturbed rectangle's: y = y_e must still find the embedded
    electrode's row of nodes once every height has moved (by up to 0.05 Ly here)."""
    geometry = {"nx": 20, "ny": 4, "aspect_ratio": 10.0}
    perfect = _boundary(_case("buckling", [], geometry=geometry))
    seeded = _boundary(
        _case("buckling", [{"kind": "geometric", "shape": "mode2", "amplitude": 0.05}], geometry=geometry)
    )
    assert len(perfect.bcs) == len(seeded.bcs) == 7
    for p, s in zip(perfect.bcs, seeded.bcs):
        dofs_p, dofs_s = p.dof_indices()[0], s.dof_indices()[0]
        assert dofs_p.size > 0 and np.array_equal(dofs_p, dofs_s)


# -- the director ---------------------------------------------------------------


def test_theta_at_t0_is_theta0_plus_eps_phi_at_the_theta_dofs():
    eps = 3.0  # degrees
    case = _case("freedericksz", [{"kind": "director", "shape": "mode2", "amplitude": eps}])
    state = MixedState(_mesh(case), case, False)
    x = state.V1.tabulate_dof_coordinates()[:, 0]
    theta = state.w.x.array[state.theta_map]
    expected = math.radians(case.material["theta0"]) + math.radians(eps) * phi(2, x, case.geometry["aspect_ratio"])
    assert np.allclose(theta, expected, rtol=0, atol=1e-15)
    assert np.ptp(theta) > math.radians(eps)  # a mode 2: ±ε about θ0
    assert np.array_equal(state.w_n.x.array, state.w.x.array)  # the committed state is the same


def test_two_director_entries_and_a_geometric_one_add_each_to_its_own():
    entries = [
        {"kind": "director", "shape": "mode1", "amplitude": 2.0},
        {"kind": "geometric", "shape": "mode1", "amplitude": 1e-3},
        {"kind": "director", "shape": "mode3", "amplitude": 0.5},
    ]
    case = _case("freedericksz", entries)
    msh = _mesh(case)
    state = MixedState(msh, case, False)
    x = state.V1.tabulate_dof_coordinates()[:, 0]
    lx = case.geometry["aspect_ratio"]
    dtheta = math.radians(2.0) * phi(1, x, lx) + math.radians(0.5) * phi(3, x, lx)
    theta0 = math.radians(case.material["theta0"])
    assert np.allclose(state.w.x.array[state.theta_map] - theta0, dtheta, rtol=0, atol=1e-15)
    x0 = _mesh(_case("freedericksz", [])).geometry.x
    assert np.allclose(msh.geometry.x[:, 1] - x0[:, 1], 1e-3 * phi(1, x0[:, 0], lx), rtol=0, atol=1e-15)


def test_a_director_imperfection_is_a_stress_free_reference():
    """At zero load, F = I and θ = θ0(x): the network is unstressed, the Maxwell branches
    included, because the kernel receives θ0 per point; what is left of the residual is the
    texture's Frank torque K_F ∇²δθ0 (eq 67 measures the distortion of n itself), some
    1e-10. With a uniform θ0 in the branches the same state is stressed at O(ε)."""
    from lce_core.solve.solver import LCESolver

    case = _case("freedericksz", [{"kind": "director", "shape": "mode2", "amplitude": 2.0}])
    s = LCESolver(case, comm=MPI.COMM_SELF)
    assert s.viscous.nb == 5 and s.viscous.texture is not None
    s.update_constitutive(0.01)
    assert s.residual_norm() < 1e-9
    assert np.abs(s.viscous.stress.x.array).max() < 1e-13
    s.viscous.texture = None  # the branches' n0 uniform again: not the reference of the forms
    s.update_constitutive(0.01)
    assert np.abs(s.viscous.stress.x.array).max() > 1e-2
    assert s.residual_norm() > 1e-2


def test_the_kernel_takes_theta0_per_point():
    """dtheta0 = δθ0 per row is the kernel with θ0 + δθ0 as its constant, row by row."""
    from lce_core.model.branch_kernel import BranchKernel

    def kernel(theta0):
        values = dict(theta0=theta0, mua_ratio=0.3, r=1.8, a0=0.3, ap=0.05, m=0.7)
        return BranchKernel(SimpleNamespace(**{k: SimpleNamespace(value=v) for k, v in values.items()}))

    rng = np.random.default_rng(5)
    rows = 9  # two blocks of four lanes and a short one
    x = np.tile([1.0, 0.0, 0.0, 1.0, 1.0, 0.4], (rows, 1)) + 0.2 * rng.uniform(-1, 1, (rows, 6))
    d = rng.uniform(-0.5, 0.5, rows)
    textured = kernel(0.6).energy(x, dtheta0=d)
    by_row = np.concatenate([kernel(0.6 + d[r]).energy(x[r : r + 1]) for r in range(rows)])
    assert np.array_equal(textured, by_row)
    assert not np.allclose(textured, kernel(0.6).energy(x))  # the texture does change the energy


# -- provenance and sweeps --------------------------------------------------------


def test_zero_amplitude_is_no_imperfection_and_every_output_records_the_list(tmp_path):
    """A short Fréedericksz run (five branches) with zero-amplitude entries of both kinds
    has the bitwise history of the case without the section; the list is in its attributes."""
    from lce_core.run.runner import EXIT_OK, run_case

    short = {
        "geometry": {"nx": 6, "ny": 2},
        "loading": {"phi_max": 2000.0, "steps": 3},
        "numerics": {"stability": "off"},
        "output": {"fields": False},
    }
    zero = [
        {"kind": "director", "shape": "mode2", "amplitude": 0.0},
        {"kind": "geometric", "shape": "mode1", "amplitude": 0.0},
    ]
    plain, off = _case("freedericksz", [], **short), _case("freedericksz", zero, **short)
    assert plain.digest() == off.digest()  # they compute the same history
    histories = []
    for name, case in (("plain", plain), ("off", off)):
        code, status = run_case(case, tmp_path / name, comm=MPI.COMM_SELF, write_fields=False)
        assert code == EXIT_OK, status
        with xr.open_dataset(tmp_path / name / "history.nc", engine="h5netcdf") as ds:
            histories.append(ds.load())
    a, b = histories
    assert a.sizes["time"] == 4 and set(a.data_vars) == set(b.data_vars)
    assert "wall_time" in a.data_vars
    for v in set(a.data_vars) - {"wall_time"}:  # the one clock; NaN (the first prediction error) equals NaN
        numeric = a[v].dtype.kind in "fc"
        assert np.array_equal(a[v].values, b[v].values, equal_nan=numeric), v
    assert np.abs(a["theta"].values[-1] - a["theta"].values[0]) > 0  # the run did something
    assert json.loads(a.attrs["param_imperfection"]) == []
    assert json.loads(b.attrs["param_imperfection"]) == off.imperfection
    assert json.loads(b.attrs["parameters_json"])["imperfection"][0]["kind"] == "director"


def test_an_active_imperfection_changes_the_digest_and_is_a_sweep_axis():
    sweep = {
        "case": str(EULER),
        "set": {"imperfection.0.shape": "mode2"},
        "grid": {"imperfection.0.amplitude": [0.0, 1e-3]},
    }
    cases = [load_case(sweep["case"], run["overrides"]) for run in expand(sweep)]
    assert [c.imperfection for c in cases] == [
        [{"kind": "geometric", "shape": "mode2", "k": 1, "amplitude": a}] for a in (0.0, 1e-3)
    ]
    assert cases[0].digest() == load_case(EULER).digest() != cases[1].digest()
    assert cases[1].flat()["imperfection"] == cases[1].imperfection


# -- validation -----------------------------------------------------------------


@pytest.mark.parametrize(
    "case, entries, message",
    [
        ("freedericksz", [{"kind": "thermal"}], "imperfection[0].kind must be one of geometric, director"),
        (
            "freedericksz",
            [{}, {"shape": "mode4"}],
            "imperfection[1].shape must be one of mode1, mode2, mode3, eigenvector",
        ),
        ("freedericksz", [{"amplitude": -1e-3}], "imperfection[0].amplitude must lie in [0, 45]"),
        ("freedericksz", [{"amplitude": 0.2}], "imperfection[0].amplitude must lie in [0, 0.1] for kind geometric"),
        ("freedericksz", [{"kind": "director", "amplitude": 46}], "imperfection[0].amplitude must lie in [0, 45]"),
        ("freedericksz", [{"amplitude": "small"}], "imperfection[0].amplitude must be a number"),
        ("compression", [{"shape": "eigenvector", "k": 0}], "imperfection[0].k must lie in [1, 50]"),
        ("compression", [{"shape": "eigenvector", "k": 2.5}], "imperfection[0].k must be a whole number"),
        ("freedericksz", [{"mode": 2}], "unknown key imperfection[0].mode; allowed: kind, shape, k, amplitude"),
        ("freedericksz", [3], "imperfection[0] must be a mapping of kind, shape, k, amplitude"),
        ("freedericksz", {"kind": "geometric"}, "imperfection must be a list of {kind, shape, k, amplitude}"),
        (
            "freedericksz",
            [{"shape": "eigenvector"}],
            "imperfection[0].shape = eigenvector needs a buckling mode profile, which case type freedericksz "
            "has not (it has: buckling, compression)",
        ),
        (
            "compression",
            [{"kind": "director", "shape": "mode1", "amplitude": 1.0}],
            "imperfection[0].kind = director needs a free director",
        ),
        (
            "compression",
            [{"kind": "director", "shape": "eigenvector"}],
            "imperfection[0].kind must be geometric with shape eigenvector",
        ),
    ],
)
def test_a_malformed_entry_is_refused_in_one_line_naming_the_field(case, entries, message):
    with pytest.raises(ParameterError) as err:
        build_case({"case": case, "imperfection": entries})
    assert message in str(err.value) and "\n" not in str(err.value), str(err.value)


def test_an_eigenvector_without_a_spectrum_is_refused():
    entry = [{"shape": "eigenvector", "k": 2, "amplitude": 1e-3}]
    with pytest.raises(ParameterError, match=r"imperfection\[0\]\.shape = eigenvector needs the spectrum"):
        build_case({"case": "buckling", "numerics": {"stability": "off"}, "imperfection": entry})
    assert build_case({"case": "buckling", "imperfection": entry}).imperfection[0]["k"] == 2


@pytest.mark.parametrize("k, mode", [(1, 1), (2, 2)])
def test_an_eigenvector_seed_is_the_softest_shapes_mid_line_scaled_to_its_amplitude(k, mode):
    """The k-th eigenvector of the unloaded clamped strip is its k-th bending mode: the seed
    moves the nodes by ε times that shape, largest excursion +ε, the ends not at all."""
    from lce_core.cases.thresholds import buckling_mode
    from lce_core.stability.seeds import eigenvector_offset

    eps = 1e-3
    case = _case("compression", [{"shape": "eigenvector", "k": k, "amplitude": eps}], geometry={"nx": 40, "ny": 2})
    offset = eigenvector_offset(case, MPI.COMM_SELF)
    lx = case.geometry["aspect_ratio"]
    x = np.linspace(0.0, lx, 201)
    d = offset(x)
    assert d.max() == pytest.approx(eps, rel=1e-12) and abs(d.min()) <= eps
    assert abs(d[0]) < 1e-3 * eps and abs(d[-1]) < 1e-3 * eps
    assert buckling_mode(x, d)[0] == mode
    from lce_core.solve.solver import LCESolver

    perfect = _mesh(_case("compression", [], geometry={"nx": 40, "ny": 2})).geometry.x
    seeded = LCESolver(case, comm=MPI.COMM_SELF, eigen_offset=offset).msh.geometry.x
    assert np.allclose(seeded[:, 1] - perfect[:, 1], offset(perfect[:, 0]), rtol=0, atol=1e-15)


@pytest.mark.parametrize(
    "overrides, message",
    [
        ({"imperfection.1.amplitude": 1e-3}, "imperfection has 0 entries; set imperfection.0.<name> to add one"),
        ({"imperfection.amplitude": 1e-3}, "name an entry's field, imperfection.<i>.<name>"),
        ({"imperfection.0.amp": 1e-3}, "unknown key imperfection[0].amp"),
    ],
)
def test_a_wrong_override_of_an_entry_is_refused(overrides, message):
    with pytest.raises(ParameterError) as err:
        load_case(EULER, overrides)
    assert message in str(err.value)


def test_the_bounds_of_the_entries_hold_at_their_edges():
    def ok(**entry):
        build_case({"case": "freedericksz", "imperfection": [entry]})

    ok(amplitude=0.0)
    ok(amplitude=0.1)
    ok(kind="director", amplitude=45.0)
    ok(shape="mode3", k=50)
    for entry in (
        {"amplitude": math.nextafter(0.0, -1.0)},
        {"amplitude": math.nextafter(0.1, 1.0)},
        {"kind": "director", "amplitude": math.nextafter(45.0, 46.0)},
        {"k": 51},
    ):
        with pytest.raises(ParameterError, match=r"imperfection\[0\]\."):
            ok(**entry)


def test_the_reference_lists_the_entry_fields_with_units_and_ranges():
    text = reference.markdown()
    assert "## imperfection" in text
    for spec in Imperfection.specs().values():
        row = next(line for line in text.splitlines() if line.startswith(f"| `imperfection[i].{spec.name}` |"))
        assert f"| {spec.unit} |" in row and spec.bounds in row
    assert "| `imperfection[i].amplitude` | 0 | 1 or deg | [0, 45] |" in text


# -- a seeded strip ---------------------------------------------------------------


def test_a_strip_seeded_with_mode_2_buckles_into_mode_2():
    """Past both its critical shortenings (mode 1 about 0.8 %, mode 2 about 1.65 %), with no
    stability analysis to steer it, a clamped strip seeded with 1e-3 Ly of mode 2 follows the
    seed: its mid-line deflection is mode 2, of the seed's sign, hundreds of times the seed."""
    from lce_core.solve.solver import LCESolver

    case = load_case(
        EULER,
        {
            "geometry.nx": 40,
            "geometry.ny": 2,
            "loading.shortening": 0.024,
            "loading.steps": 48,
            "numerics.stability": "off",
            "output.midline_points": 81,
            "imperfection.0.shape": "mode2",
            "imperfection.0.amplitude": 1e-3,
        },
    )
    s = LCESolver(case, comm=MPI.COMM_SELF)
    dt = case.duration / case.loading["steps"]
    for _ in range(case.loading["steps"]):
        assert s.try_step(dt) is not None, s.last_failure
    points = s.setup.midline_points()
    w = s.displacement_at(points)[:, 1]  # in Ly
    mode, coef = buckling_mode(points[:, 0], w)
    assert mode == 2 and coef[1] > 0.95, coef
    assert np.abs(w).max() > 0.3  # buckled: 0.3 Ly, not the seed (1e-3 Ly) amplified a little
