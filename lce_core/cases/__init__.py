"""Case types: each one file, a `Setup` subclass with everything that makes the type.

Geometry, boundary conditions, electrodes, probes, its preset values, its
history variables and its thresholds live in the case type's file; the rest
of the code reaches them through `case_type(name)` / `setup_for(case)`.
Adding a case type: one file here and one line in `_TYPES`.
"""

from lce_core.cases.base import Setup
from lce_core.cases.bilayer import Bending, Buckling
from lce_core.cases.compression import Compression
from lce_core.cases.freedericksz import Freedericksz
from lce_core.cases.uniaxial import Uniaxial

_TYPES = (Freedericksz, Bending, Buckling, Uniaxial, Compression)

SETUPS = {cls.name: cls for cls in _TYPES}
CASE_TYPES = tuple(SETUPS)


def case_type(name: str) -> type[Setup]:
    try:
        return SETUPS[name]
    except KeyError:
        raise NotImplementedError(f"case type {name!r} is not available; available: {', '.join(SETUPS)}") from None


def setup_for(case) -> Setup:
    return case_type(case.case)(case)
