"""What the columns of the threshold table mean: their units, and the kind of a run's status."""

from __future__ import annotations

# units of the threshold columns whose name does not end in a unit
_UNITS = {"buckling_mode": "mode number", "n_rotation_reversals": "count", "mode_coefficients": "1", "status": ""}
_SUFFIX_UNITS = {"_kV": "kV", "_Pa": "Pa", "_over_Ly": "1", "_mode": "mode number", "_stretch": "1"}


def unit(column: str, case: str = "") -> str:
    """Unit of a threshold column: from its suffix (_kV, _Pa, ...), or the load of the case."""
    if column in _UNITS:
        return _UNITS[column]
    for suffix, u in _SUFFIX_UNITS.items():
        if column.endswith(suffix):
            return u
    if column == "final_load":
        # the potential of an electrode, or the stretch of a mechanical case
        from lce_core.cases import case_type

        return "kV" if not case or case_type(case).electric else "1 (stretch)"
    return ""


def status_kind(status: str) -> str:
    """`collapsed at φ = 5.1e3 V ...` → `collapsed`; `failed: ...` → `failed`."""
    words = str(status).split()
    return words[0].rstrip(":") if words else ""
