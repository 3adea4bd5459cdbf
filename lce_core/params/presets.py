"""The presets: which values a case starts from before its case file.

The declared defaults (`sections`) are the published scripts'; a preset is a
change of them, as data. Each case type then makes its own changes
(`Setup.preset` in its file in `lce_core.cases`).
"""

from __future__ import annotations

import copy

from lce_core.cases import case_type, tables
from lce_core.params.sections import SECTIONS

PRESETS = {
    # the published scripts: the declared defaults
    "published": {},
    # Tables 1-2 (six branches). Quantities the tables do not state (μ_a, η0,
    # inertia) keep the published scripts' values; every output records the
    # preset and all parameters.
    "paper": {"material": {"branches": tables.PAPER_BRANCHES}},
}


def base_values(preset: str, case: str) -> dict:
    """section → {name: value} of case type `case` under `preset`, before the case file."""
    values = {name: section.defaults() for name, section in SECTIONS.items()}
    for name, changes in PRESETS[preset].items():
        values[name].update(copy.deepcopy(changes))
    return case_type(case).preset(preset, values)
