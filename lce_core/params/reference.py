"""The parameter reference (Markdown), generated from the declarations.

`markdown()` is the whole page docs/parameters.md: a table per section (field,
default, unit, range, meaning with the reason of the upper bound), then what
each preset and case type changes. The docs build calls it.
"""

from __future__ import annotations

from lce_core.cases import CASE_TYPES
from lce_core.params.declare import Section, Spec
from lce_core.params.presets import PRESETS, base_values
from lce_core.params.sections import LISTS, SECTIONS

_INTRO = """\
# Parameters

Every parameter of a case file, one table per section, from its declaration
in `lce_core/params/sections.py`. *Default* is the value a parameter takes
when neither the preset nor the case type sets it (the published scripts'; "—":
only the case types that use it set it); the [last
section](#presets-and-case-types) lists what they change. A value outside
*range* is refused with a message that names the field, the range, the meaning
and the reason of the bound. Units: SI; "1": dimensionless.
"""


def _value(value) -> str:
    if value is None:
        return "—"
    if isinstance(value, bool):
        return "true" if value else "false"
    if isinstance(value, (int, float)):
        return f"{value:g}"
    if isinstance(value, str):
        return f"`{value}`" if value else "`''`"
    if isinstance(value, list) and value and all(isinstance(v, dict) for v in value):
        columns = "; ".join(f"{k} " + ", ".join(_value(v[k]) for v in value) for k in value[0])
        return f"{len(value)} × {{{', '.join(value[0])}}}: {columns}"
    return f"`{value}`"


def _cell(text: str) -> str:
    return text.replace("|", "\\|").replace("\n", " ")


def _range(spec: Spec) -> str:
    if spec.kind == "choice":
        return ", ".join(f"`{c}`" for c in spec.choices)
    if spec.kind == "flag":
        return "true, false"
    if spec.kind == "options":
        return "name: value mapping"
    if spec.kind == "list":
        return f"list of {{{', '.join(spec.item.model_fields)}}}"
    return spec.bounds


def _table(prefix: str, section: type[Section]) -> list[str]:
    lines = ["| field | default | unit | range | meaning |", "| --- | --- | --- | --- | --- |"]
    for spec in section.specs().values():
        meaning = spec.description + (f". Upper bound: {spec.why}" if spec.why else "")
        row = [f"`{prefix}.{spec.name}`", _value(spec.default), spec.unit, _range(spec), meaning]
        lines.append("| " + " | ".join(_cell(c) for c in row) + " |")
    return lines


def _changes(preset: str, case: str) -> str:
    """What preset and case type change in the declared defaults."""
    base = base_values(preset, case)
    out = []
    for name, section in SECTIONS.items():
        defaults = section.defaults()
        for key, value in base[name].items():
            if key not in defaults or defaults[key] != value:
                out.append(f"`{name}.{key}` = {_value(value)}")
        out += [f"`{name}.{key}` unset" for key in defaults if key not in base[name]]
    return "; ".join(out) or "none"


def markdown() -> str:
    """The parameter reference: one table per section, then the presets and case types."""
    lines = [_INTRO]
    for name, section in SECTIONS.items():
        lines += [f"## {name}", "", _cell(section.__doc__ or ""), "", *_table(name, section), ""]
        for spec in section.specs().values():
            if spec.item is not None:
                item = f"{name}.{spec.name}[i]"
                lines += [f"### {item}", "", _cell(spec.item.__doc__ or ""), "", *_table(item, spec.item), ""]
    for name, item in LISTS.items():
        lines += [
            f"## {name}",
            "",
            _cell(item.__doc__ or ""),
            "",
            f"A list, empty by default (no {name}); each entry is a mapping of these fields, each with its default:",
            "",
            *_table(f"{name}[i]", item),
            "",
        ]
    lines += [
        "## Presets and case types",
        "",
        "A case file's `preset` (default `published`) and its `case` type change these defaults:",
        "",
        "| case | " + " | ".join(f"preset `{p}`" for p in PRESETS) + " |",
        "| --- |" + " --- |" * len(PRESETS),
    ]
    lines += [f"| `{case}` | " + " | ".join(_cell(_changes(p, case)) for p in PRESETS) + " |" for case in CASE_TYPES]
    return "\n".join(lines) + "\n"
