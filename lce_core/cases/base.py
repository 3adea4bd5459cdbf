"""Common parts of the case types (nondimensional: lengths in Ly)."""

from __future__ import annotations

import json

import dolfinx_solver  # noqa: F401  (sets up PETSc; must precede dolfinx)
import numpy as np
from dolfinx import fem, mesh

from lce_core.cases import thresholds as th
from lce_core.fem import grading


class Setup:
    """Geometry, boundary conditions and probes of one case type.

    Coordinates are nondimensional (x/Ly, y/Ly); the sample is [0, Lx/Ly] × [0, 1].
    The class attributes and class methods describe the case type before any
    mesh exists (presets, duration, thresholds of its histories).
    """

    name = ""  # the `case` key of case files
    plane_stress = False
    electric = True  # loaded by the potential of an electrode (else by a stretch)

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
    def mesh(self, comm):
        g = self.case.geometry
        cell = mesh.CellType.quadrilateral if g["cell"] == "quadrilateral" else mesh.CellType.triangle
        msh = mesh.create_rectangle(
            comm, [np.array([0.0, 0.0]), np.array([self.lx, self.ly])], [g["nx"], g["ny"]], cell
        )
        return grading.grade(msh, self.case, self.lx, self.ly)  # geometry.grading (1: uniform)

    # -- loading --------------------------------------------------------
    def load_value(self, t):
        """Prescribed load at time t [s]: normalized potential φ̃ or stretch."""
        ld = self.case.loading
        if self.electric:
            return ld["rate"] * t
        return 1.0 + ld["strain_rate"] * t

    def on_load(self, solver, t):
        """Update boundary data that is not the `load` Constant itself (before each step)."""

    def probe_points(self):
        """Probe name → nondimensional point; λ1 at (Lx/2, Ly/2), θ at (Lx/2, 3Ly/4)."""
        return {"lambda1": (0.5 * self.lx, 0.5 * self.ly), "theta": (0.5 * self.lx, 0.75 * self.ly)}

    # -- helpers for subclasses ----------------------------------------
    @staticmethod
    def facets(msh, marker):
        fdim = msh.topology.dim - 1
        return mesh.locate_entities_boundary(msh, fdim, marker)

    @staticmethod
    def dofs_on(W_sub, msh, marker, boundary=True):
        """Dofs of a (sub)space on the facets (or entities) where marker holds."""
        fdim = msh.topology.dim - 1
        if boundary:
            ents = mesh.locate_entities_boundary(msh, fdim, marker)
            return fem.locate_dofs_topological(W_sub, fdim, ents)
        msh.topology.create_connectivity(fdim, msh.topology.dim)
        ents = mesh.locate_entities(msh, fdim, marker)
        return fem.locate_dofs_topological(W_sub, fdim, ents)

    def clamp(self, W, msh, marker):
        """u = 0 on the boundary facets where marker holds (both components)."""
        zero = fem.Constant(msh, 0.0)
        Wu = W.sub(0)
        return [fem.dirichletbc(zero, self.dofs_on(Wu.sub(i), msh, marker), Wu.sub(i)) for i in range(2)]

    @staticmethod
    def vertex_dofs(W_sub, msh, marker):
        verts = mesh.locate_entities(msh, 0, marker)
        return fem.locate_dofs_topological(W_sub, 0, verts)

    def boundary_conditions(self, W, msh, load):
        """Dirichlet conditions; `load` is the Constant holding the current load value."""
        raise NotImplementedError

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
