"""Case parameters: one declaration per parameter, presets, validation, units and scales.

- `sections`: every parameter declared once (value before any preset, unit,
  bounds, why the upper bound, meaning), a pydantic model per section;
- `presets`: the values a case starts from (`published`, `paper`, then the
  case type's own changes);
- `validate`: a section (or a list section) checked against its declaration, `ParameterError`;
- `case`: `Case`, `Scales`, `build_case`, `load_case`, `units_of`;
- `reference`: the parameter reference (Markdown) generated from the declarations;
- `imperfection`: the shapes φ(x) of the `imperfection:` entries (numpy only).
"""

from lce_core.params.case import EPS0, Case, Scales, build_case, load_case, units_of
from lce_core.params.presets import PRESETS, base_values
from lce_core.params.sections import (
    LISTS,
    SECTIONS,
    Branch,
    Geometry,
    Imperfection,
    Loading,
    Material,
    Numerics,
    Output,
    declaration,
)
from lce_core.params.validate import ParameterError

__all__ = [
    "EPS0",
    "LISTS",
    "PRESETS",
    "SECTIONS",
    "Branch",
    "Case",
    "Geometry",
    "Imperfection",
    "Loading",
    "Material",
    "Numerics",
    "Output",
    "ParameterError",
    "Scales",
    "base_values",
    "build_case",
    "declaration",
    "load_case",
    "units_of",
]
