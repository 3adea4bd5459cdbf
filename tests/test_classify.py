"""Labels of eigenvectors of the stability tangent: by spatial structure, not by the B-norm's θ share.

B weighs 1 rad of θ like 1 Ly of displacement, so the θ share of an
eigenvector's B-norm changes with that choice of units; the labels must not.
Each eigenvector (computed, or built from smooth fields) is classified with
its θ block scaled by 0.1, 1 and 10. Mode numbers of mid-line deflections are
checked on beam modes computed by finite differences, independent of the
closed form that `buckling_mode` projects on.
"""

import math
from pathlib import Path

import numpy as np
import pytest
from mpi4py import MPI

from lce_core.cases.thresholds import MIXED_MODE, SINGLE_MODE_SHARE, buckling_mode, clamped_modes
from lce_core.params.case import load_case
from lce_core.solve.solver import LCESolver
from lce_core.stability import StabilityAnalysis
from lce_core.stability.rate import relaxed_rate
from lce_core.stability.tangent import RateTangent

CASES = Path(__file__).resolve().parent.parent / "config" / "cases"
THETA_WEIGHTS = (0.1, 1.0, 10.0)


# ------------------------------------------------------------------ mode numbers (numpy)
def _beam_modes(length, n_modes, n_inner=400):
    """Clamped-clamped beam modes w'''' = β⁴ w by central differences (w = w' = 0 at both
    ends by a mirrored ghost node), on x in [0, length], lowest first."""
    h = length / (n_inner + 1)
    D = (
        np.diag(np.full(n_inner, 6.0))
        + np.diag(np.full(n_inner - 1, -4.0), 1)
        + np.diag(np.full(n_inner - 1, -4.0), -1)
        + np.diag(np.ones(n_inner - 2), 2)
        + np.diag(np.ones(n_inner - 2), -2)
    )
    D[0, 0] = D[-1, -1] = 7.0  # the ghost w_-1 = w_1 (zero slope) folded in
    _, vec = np.linalg.eigh(D / h**4)
    x = np.linspace(0.0, length, n_inner + 2)
    modes = np.zeros((n_modes, x.size))
    modes[:, 1:-1] = vec[:, :n_modes].T
    return x, modes / np.linalg.norm(modes, axis=1, keepdims=True)


@pytest.fixture(scope="module")
def beam():
    length = 2.7
    x_fd, fd = _beam_modes(length, 8)
    x = np.linspace(0.0, length, 101)  # the default mid-line sampling
    return x, np.array([np.interp(x, x_fd, f) for f in fd])


def test_single_beam_modes_get_their_numbers_up_to_eight(beam):
    x, modes = beam
    assert buckling_mode(x, modes[0])[0] == 1
    assert buckling_mode(x, -modes[5])[0] == 6  # beyond the four shapes of old
    assert [buckling_mode(x, m)[0] for m in modes] == list(range(1, 9))


def test_a_deflection_no_mode_dominates_is_mixed_and_a_dominant_mode_wins(beam):
    x, modes = beam
    unit = modes / np.sqrt(np.trapezoid(modes**2, x, axis=1))[:, None]
    # squared shares 1/2 + 1/2: mixed; 0.9 + 0.1: the dominant mode
    assert buckling_mode(x, math.sqrt(0.5) * unit[0] + math.sqrt(0.5) * unit[1])[0] == MIXED_MODE
    mode, coef = buckling_mode(x, math.sqrt(0.9) * unit[0] - math.sqrt(0.1) * unit[1])
    assert mode == 1
    assert coef[:2] ** 2 == pytest.approx([0.9, 0.1], abs=2e-3)
    assert buckling_mode(x, math.sqrt(0.1) * unit[0] + math.sqrt(0.9) * unit[1])[0] == 2
    # either side of the threshold on the squared share
    below, above = SINGLE_MODE_SHARE - 0.02, SINGLE_MODE_SHARE + 0.02
    assert buckling_mode(x, math.sqrt(below) * unit[2] + math.sqrt(1 - below) * unit[6])[0] == MIXED_MODE
    assert buckling_mode(x, math.sqrt(above) * unit[2] + math.sqrt(1 - above) * unit[6])[0] == 3


def test_mode_coefficients_keep_their_length_and_unresolved_shapes_get_no_number(beam):
    x, modes = beam
    assert buckling_mode(x, modes[6])[1].shape == (4,)  # tables compare them element by element
    # 21 points resolve four shapes (four samples a half-wave): mode 6 there is no mode
    coarse = np.linspace(x[0], x[-1], 21)
    mode, coef = buckling_mode(coarse, np.interp(coarse, x, modes[5]))
    assert mode == MIXED_MODE and coef.shape == (4,)
    assert buckling_mode(coarse, np.interp(coarse, x, modes[3]))[0] == 4


def test_the_closed_form_modes_are_orthogonal_up_to_mode_eight():
    x = np.linspace(0.0, 1.0, 20001)
    m = clamped_modes(x, 1.0, n_modes=8)
    gram = np.trapezoid(m[:, None, :] * m[None, :, :], x, axis=2)
    norm = np.sqrt(np.diag(gram))
    assert np.abs(gram / np.outer(norm, norm) - np.eye(8)).max() < 1e-6
    assert np.abs(m[:, [0, -1]]).max() < 1e-9 * np.abs(m).max()  # clamped: w = 0 at both ends


# ------------------------------------------------------------------ eigenvectors (dolfinx)
def _scaled(solver, vec, weight):
    """The vector with its θ block multiplied by `weight` (u, p, φ untouched)."""
    out = vec.copy()
    a = out.getArray()
    a[solver.theta_map] *= weight
    out.setArray(a)
    return out


def _labels(stab, vec):
    """(instability, mode) at each θ weight, and the B-share of θ at each."""
    labels, shares = [], []
    for k in THETA_WEIGHTS:
        info = stab.classify(_scaled(stab.solver, vec, k))
        labels.append((info["instability"], info["mode"]))
        shares.append(info["director_share"])
    return labels, shares


@pytest.fixture(scope="module")
def bilayer():
    """buckling-published on 40 × 4 at 1.5 kV (30 V steps): the quasi-static tangent's
    lowest modes are beam modes 1 and 2 coupled to a smooth director field, and with
    its branches relaxed (the rate operator at s → 0+) the director folds node by node."""
    case = load_case(CASES / "buckling-published.yaml", {"geometry.nx": 40, "geometry.ny": 4, "loading.steps": 200})
    solver = LCESolver(case, comm=MPI.COMM_SELF)
    dt = case.duration / case.loading["steps"]
    solver.update_constitutive(dt)
    while solver.setup.load_value(solver.t) * case.scales.potential < 1500.0 - 1e-6:
        assert solver.try_step(dt) is not None
    quasi_static = StabilityAnalysis(solver, "eigen", 2, dt)
    relaxed = StabilityAnalysis(
        solver, "eigen", 2, tangent=RateTangent(solver, relaxed_rate(solver.constants.branches))
    )
    yield solver, quasi_static, relaxed
    quasi_static.destroy()
    relaxed.destroy()


def test_a_computed_director_fold_stays_a_fold_whatever_the_weight_of_theta(bilayer):
    _, _, relaxed = bilayer
    negative = relaxed.assess(all_negative=True).negative()
    lam, fold = min(negative, key=lambda p: p[0])
    labels, shares = _labels(relaxed, fold)
    assert labels == [("director-fold", 0)] * 3
    assert shares[0] < 0.5 < shares[1]  # the θ-share rule: a fold at weight 1, not at 0.1
    assert relaxed.classifier.measures(fold)["theta_local"] > 0.9  # θ on a few nodes


def test_computed_buckling_modes_keep_their_labels_whatever_the_weight_of_theta(bilayer):
    _, quasi_static, _ = bilayer
    a = quasi_static.assess(eigen=True)
    assert a.unstable_count == 0
    for k, vec in enumerate(a.vectors[:2]):
        labels, shares = _labels(quasi_static, vec)
        assert labels == [("buckling", k + 1)] * 3
        assert shares[-1] > 0.5  # θ weighted ×10: over half of the B-norm, yet a buckle
    # mode 2 is over half θ by the B-norm as it is (the old rule dropped it as a fold)
    assert quasi_static.classify(a.vectors[1])["director_share"] > 0.5


def test_a_computed_euler_buckle_with_the_director_held_is_a_buckle():
    case = load_case(
        CASES / "euler-strip.yaml",
        {"geometry.nx": 40, "geometry.ny": 2, "loading.shortening": 0.02, "loading.steps": 10},
    )
    solver = LCESolver(case, comm=MPI.COMM_SELF)
    rate = case.loading["strain_rate"]
    shortening = 1.5 * math.pi**2 / 3.0 / 20**2  # past the first Euler load, below the second
    while solver.t < shortening / rate * (1.0 - 1e-12):
        assert solver.try_step(min(2e-3 / rate, shortening / rate - solver.t)) is not None
    stab = StabilityAnalysis(solver, "eigen", 2)
    (lam, vec), *_ = stab.assess(all_negative=True).negative()
    assert lam < 0
    labels, shares = _labels(stab, vec)
    assert labels == [("buckling", 1)] * 3
    assert max(shares) < 1e-12  # the held director has no B-norm
    stab.destroy()


def _synthetic(solver, vec, uy, theta):
    """A vector on the mixed space with u = (0, uy(x, y)) and θ = theta(x, y) at the nodes."""
    vec.set(0.0)
    X = solver.Vu.tabulate_dof_coordinates()
    Xt = solver.V1.tabulate_dof_coordinates()
    a = vec.getArray()
    a[solver.u_map.reshape(-1, 2)[:, 1]] = uy(X[:, 0], X[:, 1])
    a[solver.theta_map] = theta(Xt[:, 0], Xt[:, 1])
    vec.setArray(a)
    return vec


def test_a_smooth_coupled_buckle_is_a_buckle_even_when_most_of_its_b_norm_is_theta(bilayer):
    """A clamped-clamped mode-1 u_y and a smooth director field (the transition under the
    electrode, largest at mid-span), the θ block large enough to be most of the B-norm:
    the old rule (θ share above 1/2: a fold) dropped this buckle; its label is buckling
    mode 1 whatever θ weighs."""
    solver, quasi_static, _ = bilayer
    lx = solver.setup.lx
    vec = quasi_static.A.createVecRight()
    _synthetic(
        solver,
        vec,
        lambda x, y: clamped_modes(x, lx, 1)[0],
        lambda x, y: 3.0 * np.sin(np.pi * x / lx) * (1.0 + y),
    )
    labels, shares = _labels(quasi_static, vec)
    assert shares[1] > 0.5  # the old rule: a director fold
    assert labels == [("buckling", 1)] * 3
    vec.destroy()


def _fields(solver):
    """Nodal fields on the bilayer by name: u_y shapes and θ shapes (functions of x, y)."""
    lx = solver.setup.lx
    xs = np.linspace(0.0, lx, 2001)
    m = clamped_modes(xs, lx, 2)
    m /= np.sqrt(np.trapezoid(m**2, xs, axis=1))[:, None]
    Xu, Xt = solver.Vu.tabulate_dof_coordinates(), solver.V1.tabulate_dof_coordinates()

    def at_one_node(X, where):
        node = int(np.argmin((X[:, 0] - where[0]) ** 2 + (X[:, 1] - where[1]) ** 2))
        return lambda x, y: np.where(np.arange(x.size) == node, 1.0, 0.0)

    def front(x, y):
        # 1 on the column of nodes nearest x = 0.3 Lx: a director front one node wide
        ix = np.unique(np.round(x, 9), return_inverse=True)[1]
        return np.where(ix == ix[np.argmin(np.abs(x - 0.3 * lx))], 1.0, 0.0)

    def checkerboard(x, y):
        # ±1 alternating from node to node along x and y (the node rows of the mesh)
        ix = np.unique(np.round(x, 9), return_inverse=True)[1]
        iy = np.unique(np.round(y, 9), return_inverse=True)[1]
        return (-1.0) ** (ix + iy)

    uy = {
        "mode 1": lambda x, y: np.interp(x, xs, m[0]),
        "modes 1 + 2": lambda x, y: np.interp(x, xs, m[0] + m[1]),  # squared shares 1/2, 1/2
        "one node": at_one_node(Xu, (0.3 * lx, 0.5)),
    }
    theta = {
        "smooth": lambda x, y: np.cos(np.pi * x / lx) * (1.0 + y),
        "one node": at_one_node(Xt, (0.3 * lx, 0.5)),
        "checkerboard": checkerboard,
        "front": front,
        # smooth at the node scale (σ = 0.3 Ly, node spacing 0.25 Ly) but on a few nodes
        "bump": lambda x, y: np.exp(-((x - 0.3 * lx) ** 2 + (y - 0.5) ** 2) / (2 * 0.3**2)),
    }
    return uy, theta


@pytest.mark.parametrize(
    "uy, theta, label",
    [
        ("mode 1", "bump", ("buckling", 1)),  # u one beam mode, θ on a few nodes but smooth: a front
        ("mode 1", "front", ("buckling", 1)),  # ... or on one column of nodes (correlation 1/3)
        ("mode 1", "one node", ("director-fold", 0)),  # ... θ at a node: u is its response
        ("mode 1", "checkerboard", ("director-fold", 0)),
        ("modes 1 + 2", "smooth", ("buckling", MIXED_MODE)),  # global, smooth, no single mode
        ("modes 1 + 2", "one node", ("director-fold", 0)),  # θ localised, u not one beam mode
        ("modes 1 + 2", "checkerboard", ("director-fold", 0)),  # θ spread, but node-scale
        ("modes 1 + 2", "bump", ("director-fold", 0)),  # θ smooth but on a few nodes, u no beam mode
        ("modes 1 + 2", "front", ("director-fold", 0)),
        ("one node", "smooth", ("pullin", 0)),  # u localised, θ smooth
    ],
)
def test_labels_of_built_fields_follow_their_structure_whatever_the_weight_of_theta(bilayer, uy, theta, label):
    solver, quasi_static, _ = bilayer
    uys, thetas = _fields(solver)
    vec = _synthetic(solver, quasi_static.A.createVecRight(), uys[uy], thetas[theta])
    assert _labels(quasi_static, vec)[0] == [label] * 3
    vec.destroy()
