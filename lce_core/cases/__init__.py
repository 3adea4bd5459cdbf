"""Case types: geometry, boundary conditions, electrodes and probes.

Each case type is a `Setup` subclass; `setup_for(case)` picks it by name.
"""
from .base import Setup
from .freedericksz import Freedericksz

SETUPS = {"freedericksz": Freedericksz}


def setup_for(case) -> Setup:
    try:
        cls = SETUPS[case.case]
    except KeyError:
        raise NotImplementedError(f"case type {case.case!r} is not available; "
                                  f"available: {', '.join(SETUPS)}") from None
    return cls(case)
