"""Stability of the quasi-static equilibrium branch, from the tangent of the incremental problem.

- `tangent`: the operator, the symmetric part of the quasi-static tangent (inertia and
  viscous regularisation out), its pencil mass B and the negatives the saddle point owes;
- `analysis`: one state's assessment, the unstable count by inertia and the lowest
  eigenpairs by shift-invert (`StabilityAnalysis` → `Assessment`);
- `classify`: what an eigenvector describes (director fold, localised, global mode
  and its number) and the B-overlap of two;
- `locate`: the critical point of a rise of the count, by bisection in load;
- `monitor`: a run's stability, step by step (events, branch switching, output, checkpoint);
- `modes`: eigenvectors as fields (the critical mode's output).
"""

from lce_core.stability.analysis import Assessment, StabilityAnalysis
from lce_core.stability.locate import CriticalPoint, locate_critical
from lce_core.stability.modes import fill_mode_functions, mode_functions
from lce_core.stability.monitor import StabilityMonitor

__all__ = [
    "Assessment",
    "CriticalPoint",
    "StabilityAnalysis",
    "StabilityMonitor",
    "fill_mode_functions",
    "locate_critical",
    "mode_functions",
]
