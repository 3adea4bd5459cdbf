"""Bilayer actuators: cantilever bending (Section 7.3) and clamped-clamped buckling (7.4).

Two LCE layers with identical director fields. Top electrode φ ramps up; the
electrode embedded at y_e and the bottom are grounded, so only the upper layer
carries a field (Fig 4b, c). The mesh is graded so that a row of nodes lies on
y = y_e whatever the number of cells.
"""

import math

import numpy as np

from lce_core.cases import tables
from lce_core.cases import thresholds as th
from lce_core.cases.base import Fix, Setup, director_thresholds, on_x, on_y
from lce_core.cases.visibility import visibility_thresholds


def electrode_row(ny: int, electrode_height: float) -> int:
    """The node row k that the mesh puts on y_e: round(y_e/Ly · ny), kept inside."""
    return min(max(round(electrode_height * ny), 1), ny - 1)


class Bilayer(Setup):
    published_mesh = {}  # the published scripts' mesh of the subclass

    @classmethod
    def preset(cls, preset, values):
        if preset == "published":
            values["material"].update(tables.PUBLISHED_BILAYER_MATERIAL)
            values["loading"].update(phi_max=6e3)
            values["geometry"].update(cls.published_mesh)
        values["numerics"]["stability"] = "eigen"  # global modes: their shapes are the result
        return values

    @property
    def y_e(self):
        return self.case.geometry["electrode_height"] * self.ly

    def grading_knots(self):
        xs, ys = super().grading_knots()
        geo = self.case.geometry
        ys.append(self.ly * electrode_row(geo["ny"], geo["electrode_height"]) / geo["ny"])
        return xs, ys

    def map_nodes(self, x):
        ny = self.case.geometry["ny"]
        k = electrode_row(ny, self.case.geometry["electrode_height"])
        yk, ye = k / ny, self.y_e
        y = x[:, 1].copy()
        # piecewise-linear map [0, yk] → [0, ye], [yk, 1] → [ye, 1]: node row k sits on y_e
        x[:, 1] = np.where(y <= yk, y * ye / yk, ye + (y - yk) * (1.0 - ye) / (1.0 - yk))

    def fixes(self):
        out = self.clamp(on_x(0.0))
        if "right" in self.clamped_ends:
            out += self.clamp(on_x(self.lx))
        return out + [
            Fix("phi", on_y(self.ly), "load"),
            Fix("phi", on_y(self.y_e), entities="facets"),
            Fix("phi", on_y(0.0)),
        ]

    def extra_points(self):
        return {}

    def probe_points(self):
        pts = super().probe_points()
        pts.update(self.extra_points())
        return pts

    def extra_history(self, solver):
        F = solver.probe_gradient("lambda1")
        C = F.T @ F
        return {"principal_stretch": float(math.sqrt(max(np.linalg.eigvalsh(C).max(), 1.0)))}

    def history_variables(self):
        return {"principal_stretch": ("1", "largest principal stretch at (Lx/2, Ly/2)")}


class Bending(Bilayer):
    """Cantilever: left edge clamped; tip displacement and rotation recorded."""

    name = "bending"
    clamped_ends = ("left",)
    published_mesh = {"nx": 80, "ny": 8, "cell": "triangle"}

    @classmethod
    def thresholds(cls, ds, load):
        out = director_thresholds(ds, load)
        turns = th.direction_changes(load, ds["tip_rotation"].values)
        out["rotation_reversals_kV"] = ";".join(f"{v:.3f}" for v in turns)
        out["n_rotation_reversals"] = len(turns)
        return out

    def extra_points(self):
        return {"tip_bottom": (self.lx, 0.0), "tip_mid": (self.lx, 0.5 * self.ly), "tip_top": (self.lx, self.ly)}

    def extra_history(self, solver):
        out = super().extra_history(solver)
        u = solver.probe_displacements(["tip_bottom", "tip_mid", "tip_top"])
        d = np.array([0.0, self.ly]) + u[2] - u[0]  # deformed end section
        angle = math.degrees(math.atan2(-d[0], d[1]))
        last = getattr(self, "_last_rotation", 0.0)  # unwrap: a curling beam passes ±180°
        angle += 360.0 * round((last - angle) / 360.0)
        self._last_rotation = angle
        out["tip_rotation"] = angle
        out["tip_ux"], out["tip_uy"] = (u[1] * self.case.Ly).tolist()
        return out

    def checkpoint_state(self):
        return {"_last_rotation": getattr(self, "_last_rotation", 0.0)}

    def history_variables(self):
        v = super().history_variables()
        v.update(
            tip_rotation=("deg", "rotation of the free end section, counter-clockwise positive"),
            tip_ux=("m", "x displacement of the free end at mid-height"),
            tip_uy=("m", "y displacement of the free end at mid-height"),
        )
        return v


class Buckling(Bilayer):
    """Both lateral edges clamped; transverse displacement of the mid-line recorded."""

    name = "buckling"
    clamped_ends = ("left", "right")
    published_mesh = {"nx": 100, "ny": 10, "cell": "quadrilateral"}

    @classmethod
    def thresholds(cls, ds, load):
        out = director_thresholds(ds, load)
        amp = ds["midline_amplitude"].values
        out["buckling_critical_kV"] = th.slope_change(load, amp)
        # the mode of the buckled shape once it has formed (amplitude at half its
        # maximum), before late events such as a collapsing cell distort it
        k = int(np.argmax(amp >= 0.5 * amp.max()))
        mode, coef = th.buckling_mode(ds["x"].values, ds["midline_deflection"].values[k])
        out["buckling_mode"] = mode
        out["mode_coefficients"] = ";".join(f"{c:.3f}" for c in coef)
        Ly = ds.attrs["param_geometry_Lx"] / ds.attrs["param_geometry_aspect_ratio"]
        out["max_deflection_over_Ly"] = float(amp[-1] / Ly)
        out.update(visibility_thresholds(ds, load))
        return out

    def midline_x(self):
        n = self.case.output["midline_points"]
        return np.linspace(0.0, self.lx, n)

    def midline_y(self):
        return self.y_e

    def midline_points(self):
        x = self.midline_x()
        return np.stack([x, np.full(x.size, self.midline_y())], axis=1)

    def extra_history(self, solver):
        out = super().extra_history(solver)
        out["midline_deflection"] = solver.displacement_at(self.midline_points())[:, 1] * self.case.Ly
        return out

    def mode_profile(self, solver, w):
        return self.midline_x(), solver.displacement_at(self.midline_points(), w)[:, 1]

    def history_profiles(self):
        return {
            "midline_deflection": (
                "x",
                self.midline_x() * self.case.Ly,
                "m",
                "transverse displacement u_y along y = y_e",
                "m",
            )
        }
