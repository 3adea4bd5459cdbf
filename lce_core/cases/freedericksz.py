"""Fréedericksz transition and uniform thinning (Section 7.2, Figs 6-8).

Free-standing single layer; top electrode φ ramps up, bottom electrode φ = 0,
bottom edge u_y = 0, everything else free (Fig 4a). The bottom mid-point also
has u_x = 0: the x-translation is otherwise a null space of the quasi-static
problem, and pinning it at the symmetry point changes no stress.
"""

from lce_core.cases.base import Fix, Setup, director_thresholds, on_x, on_y


class Freedericksz(Setup):
    name = "freedericksz"

    @classmethod
    def thresholds(cls, ds, load):
        return director_thresholds(ds, load)

    def fixes(self):
        bottom, top = on_y(0.0), on_y(self.ly)
        mid = lambda x: on_x(0.5 * self.lx)(x) & bottom(x)  # noqa: E731
        return [
            Fix("u", bottom, component=1),
            Fix("u", mid, component=0, entities="vertices"),
            Fix("phi", top, "load"),
            Fix("phi", bottom),
        ]
