"""Stand-ins shared by the monitor's unit tests: modes in R³ whose kind is read off their shape."""

import math

import numpy as np


def classified(v, global_mode: int, local_share: float, n_coefficients: int = 4) -> dict:
    """The classification of a numpy vector v: a director fold unless its second component
    carries at least half its norm, else a global mode `global_mode`."""
    fold = abs(v[1]) < 0.5 * np.linalg.norm(v)
    return dict(
        instability="director-fold" if fold else "buckling",
        mode=0 if fold else global_mode,
        parity=math.nan,
        location=(0.0, 0.0),
        director_share=1.0 if fold else 0.0,
        local_share=local_share,
        mode_coefficients=np.zeros(n_coefficients),
    )
