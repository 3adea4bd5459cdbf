"""Common parts of the case types (nondimensional: lengths in Ly).

A case type describes its problem; it builds nothing. Its geometry is the
rectangle [0, Lx/Ly] × [0, 1] with the knots where cells cluster
(`grading_knots`) and an optional map of the node coordinates (`map_nodes`); its
Dirichlet conditions are `Fix` records (`fixes`). `lce_core.fem.boundary`
turns both into dolfinx objects, so this package, and the parameters built on
it, load without dolfinx or PETSc.
"""

from __future__ import annotations

import json
from collections.abc import Callable
from dataclasses import dataclass

import numpy as np

from lce_core.cases import thresholds as th

TOL = 1e-8  # nondimensional distance within which a node lies on a line


def on_x(value):
    """Marker of the line x = value (nondimensional coordinates)."""
    return lambda x: np.isclose(x[0], value, atol=TOL)


def on_y(value):
    """Marker of the line y = value."""
    return lambda x: np.isclose(x[1], value, atol=TOL)


def everywhere(x):
    return np.ones(x.shape[1], dtype=bool)


@dataclass(frozen=True)
class Profile:
    """A prescribed field u = scale(t) · shape(X): `shape` maps coordinates (3, n) to
    values, interpolated once; `scale` is a function of the time t [s]."""

    shape: Callable
    scale: Callable[[float], float]


@dataclass(frozen=True)
class Fix:
    """One Dirichlet condition of a case type.

    field: "u", "theta" or "phi"; component: 0 or 1 for one component of u, None
    for the whole field. where: marker on the nondimensional coordinates.
    entities: "boundary" (boundary facets), "facets" (every facet, the interior
    ones too) or "vertices". value: a number, "load" (the ramped load, e.g. the
    electrode potential φ̃), a function of the time t [s] (a number each step),
    or a `Profile`. name: to refer to the dofs later (reactions).
    """

    field: str
    where: Callable
    value: float | str | Callable | Profile = 0.0
    component: int | None = None
    entities: str = "boundary"
    name: str = ""


class Setup:
    """Geometry, boundary conditions and probes of one case type.

    Coordinates are nondimensional (x/Ly, y/Ly); the sample is [0, Lx/Ly] × [0, 1].
    The class attributes and class methods describe the case type before any
    case exists (presets, duration, thresholds of its histories).
    """

    name = ""  # the `case` key of case files
    plane_stress = False
    electric = True  # loaded by the potential of an electrode (else by a stretch)
    clamped_ends: tuple[str, ...] = ()  # "left", "right": where graded meshes cluster in x

    @classmethod
    def preset(cls, preset: str, values: dict) -> dict:
        """The case type's changes to the shared base values of a preset (sections →
        {name: value}); returns `values`."""
        return values

    @classmethod
    def duration(cls, case) -> float:
        """Total time T [s] of the load ramp: φ_max at the normalized rate."""
        return case.loading["phi_max"] / case.scales.potential / case.loading["rate"]

    @classmethod
    def thresholds(cls, ds, load) -> dict:
        """Threshold quantities of one run's history `ds` (load axis values `load`:
        kV or stretch), name → value; the aggregation adds the generic ones."""
        return {}

    def __init__(self, case):
        self.case = case
        self.lx = case.geometry["aspect_ratio"]
        self.ly = 1.0

    # -- geometry -------------------------------------------------------
    def grading_knots(self):
        """(x knots, y knots) where a graded mesh (`geometry.grading`) clusters its cells,
        in the uniform mesh's coordinates: the clamped ends in x, the electrodes in y."""
        xs = [{"left": 0.0, "right": self.lx}[side] for side in self.clamped_ends]
        ys = [0.0, self.ly] if self.electric else []
        return xs, ys

    def map_nodes(self, x):
        """Move the node coordinates x (n, 3) of the graded rectangle in place (default: none)."""

    # -- loading --------------------------------------------------------
    def load_value(self, t):
        """Prescribed load at time t [s]: normalized potential φ̃ or stretch."""
        ld = self.case.loading
        if self.electric:
            return ld["rate"] * t
        return 1.0 + ld["strain_rate"] * t

    def fixes(self) -> list[Fix]:
        """The Dirichlet conditions, in the order they are applied."""
        raise NotImplementedError

    @staticmethod
    def clamp(where) -> list[Fix]:
        """u = 0 on the boundary facets where `where` holds (both components)."""
        return [Fix("u", where, component=i) for i in range(2)]

    def probe_points(self):
        """Probe name → nondimensional point; λ1 at (Lx/2, Ly/2), θ at (Lx/2, 3Ly/4)."""
        return {"lambda1": (0.5 * self.lx, 0.5 * self.ly), "theta": (0.5 * self.lx, 0.75 * self.ly)}

    # -- history --------------------------------------------------------
    def extra_history(self, solver):
        """Case-specific values recorded at every step (name → value or array)."""
        return {}

    def history_variables(self):
        """Units and long names of `extra_history` scalars: name → (units, long_name)."""
        return {}

    def checkpoint_state(self) -> dict:
        """State a case keeps between steps (e.g. for unwrapping angles), for checkpoints."""
        return {}

    def restore_checkpoint(self, state: dict):
        for k, v in state.items():
            setattr(self, k, v)

    def mode_profile(self, solver, w):
        """(x, u_y) along the case's mid-line for a mode shape `w` on the mixed space, from
        which a global mode's clamped-clamped mode number is read; None where the case
        has no such mode numbering."""
        return None

    def history_profiles(self):
        """Array-valued history: name → (coord, coord values, units, long_name, coord units)."""
        return {}


def director_thresholds(ds, load) -> dict:
    """Onset, mid and completion voltages [kV] of the director rotation at the θ probe."""
    theta0 = float(json.loads(ds.attrs["parameters_json"])["material.theta0"])
    return {f"freedericksz_{k}_kV": v for k, v in th.freedericksz_thresholds(load, ds["theta"].values, theta0).items()}
