"""mkdocs hook: the parts of the documentation that are generated from the code.

Each generated part replaces a marker line in its page when the site is built:

- docs/outputs.md, `<!-- history-variables -->`: the table of the history
  variables every run records (`lce_core.run.history.HISTORY_VARIABLES`);
- docs/parameters.md, `<!-- parameter-reference -->`: the parameter reference
  (`lce_core.params.reference.markdown()`);
- docs/config.md, `<!-- config-readme -->`: config/README.md, the reference of
  the workflow config's keys, which lives beside the configs.

A page or a marker that is missing, or a generator that fails, stops the build
with an error, so `mkdocs build --strict` (part of `make lint`) catches it.
"""

from __future__ import annotations

import sys
from pathlib import Path

from mkdocs.exceptions import PluginError

ROOT = Path(__file__).resolve().parent.parent


def _cell(text: str) -> str:
    """Text for one cell of a markdown table."""
    return str(text).replace("|", "\\|").replace("\n", " ")


def history_variables() -> str:
    from lce_core.run.history import HISTORY_VARIABLES

    rows = ["| variable | units | meaning |", "| --- | --- | --- |"]
    rows += [
        f"| `{name}` | {_cell(units)} | {_cell(long_name)} |" for name, (units, long_name) in HISTORY_VARIABLES.items()
    ]
    return "\n".join(rows)


def _without_title(text: str) -> str:
    """Markdown without its leading level-1 heading: the page that includes it has its own."""
    lines = text.strip().splitlines()
    if lines and lines[0].startswith("# "):
        lines = lines[1:]
    return "\n".join(lines).strip()


def parameter_reference() -> str:
    from lce_core.params.reference import markdown

    return _without_title(markdown())


def config_readme() -> str:
    return _without_title((ROOT / "config" / "README.md").read_text(encoding="utf-8"))


# page (relative to docs/) → (marker line, generator of the markdown that replaces it)
GENERATED = {
    "outputs.md": ("<!-- history-variables -->", history_variables),
    "parameters.md": ("<!-- parameter-reference -->", parameter_reference),
    "config.md": ("<!-- config-readme -->", config_readme),
}


def on_config(config, **kwargs):
    # the package as it is in this tree, also when it is not installed
    if str(ROOT) not in sys.path:
        sys.path.insert(0, str(ROOT))
    return config


def on_files(files, config, **kwargs):
    missing = [page for page in GENERATED if files.get_file_from_path(page) is None]
    if missing:
        raise PluginError(f"docs/hooks.py: page(s) with generated parts missing from docs/: {', '.join(missing)}")
    return files


def on_page_markdown(markdown, page, config, files, **kwargs):
    entry = GENERATED.get(page.file.src_uri)
    if entry is None:
        return markdown
    marker, generate = entry
    lines = markdown.splitlines()
    where = [i for i, line in enumerate(lines) if line.strip() == marker]
    if len(where) != 1:
        found = "is missing" if not where else f"occurs {len(where)} times"
        raise PluginError(f"docs/{page.file.src_uri}: the marker line {marker} {found}")
    try:
        generated = generate()
    except Exception as exc:  # any failure of the generator fails the build, named
        raise PluginError(f"docs/{page.file.src_uri}: generating {marker} failed: {exc!r}") from exc
    if not generated.strip():
        raise PluginError(f"docs/{page.file.src_uri}: generating {marker} gave nothing")
    lines[where[0]] = generated
    return "\n".join(lines) + "\n"
