"""Case types: geometry, boundary conditions, electrodes and probes.

Each case type is a `Setup` subclass; `setup_for(case)` picks it by name.
"""
from .base import Setup
from .bilayer import Bending, Buckling
from .compression import Compression
from .freedericksz import Freedericksz
from .uniaxial import Uniaxial

SETUPS = {"freedericksz": Freedericksz, "bending": Bending, "buckling": Buckling, "uniaxial": Uniaxial,
          "compression": Compression}


def setup_for(case) -> Setup:
    try:
        cls = SETUPS[case.case]
    except KeyError:
        raise NotImplementedError(f"case type {case.case!r} is not available; "
                                  f"available: {', '.join(SETUPS)}") from None
    return cls(case)
