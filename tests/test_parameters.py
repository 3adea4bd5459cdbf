"""Case files: presets resolve, bad input is refused with a message naming the field."""

import math
import re
from pathlib import Path

import pytest
import yaml

from lce_core.cases import CASE_TYPES
from lce_core.params import PRESETS, SECTIONS, Branch, ParameterError, build_case, load_case, reference
from lce_core.params.sections import LISTS, declaration
from lce_core.params.validate import check_section
from lce_core.study.sweeps import expand

CASES = Path(__file__).resolve().parent.parent / "config" / "cases"


def test_published_freedericksz_preset_matches_the_published_scripts():
    c = load_case(CASES / "freedericksz-published.yaml")
    m = c.material
    assert m["mu0"] == 0.7e6 and m["mu_a"] == pytest.approx(0.1e6)
    assert [b["mu"] / 1e6 for b in m["branches"]] == pytest.approx([5.044, 2.915, 1.601, 0.7327, 0.4539])
    assert [b["tau"] for b in m["branches"]] == [0.2, 1.0, 6.0, 42.0, 336.0]
    assert c.Ly == pytest.approx(0.034e-3)
    # one unit of the normalized potential is 3.61 kV for this geometry
    assert c.scales.potential == pytest.approx(3.61e3, rel=2e-3)
    assert c.duration == pytest.approx(12e3 / c.scales.potential / 1.0)


def test_paper_preset_has_six_branches_of_table_2():
    c = build_case({"case": "freedericksz", "preset": "paper"})
    mu = [b["mu"] / c.material["mu0"] for b in c.material["branches"]]
    assert mu == pytest.approx([7.206, 4.164, 2.288, 1.047, 0.648, 0.409])
    assert c.material["branches"][-1]["tau"] == 2500.0


@pytest.mark.parametrize(
    "data, needle",
    [
        ({"case": "freedericksz", "material": {"mu_zero": 1.0}}, "material.mu_zero"),
        ({"case": "freedericksz", "material": {"r": "big"}}, "material.r"),
        ({"case": "freedericksz", "material": {"mu0": -1.0}}, "material.mu0"),
        ({"case": "freedericksz", "geometry": {"cell": "hexagon"}}, "quadrilateral, triangle"),
        ({"case": "freedericksz", "loading": {"steps": 2.5}}, "loading.steps"),
        ({"case": "cantilever"}, "freedericksz, bending, buckling, uniaxial"),
        ({"case": "freedericksz", "preset": "mine"}, "published, paper"),
        ({"case": "freedericksz", "material": {"branches": [{"mu": 1.0}]}}, "branches[0]"),
        ({"case": "freedericksz", "numerics": {"inertia": "yes"}}, "numerics.inertia"),
        ({"case": "freedericksz", "geometry": {"electrode_height": 1.5}}, "electrode_height"),
    ],
)
def test_bad_input_names_the_field_and_allowed_values(data, needle):
    with pytest.raises(ParameterError, match=None) as err:
        build_case(data)
    assert needle in str(err.value)


def test_missing_case_file_is_a_parameter_error(tmp_path):
    with pytest.raises(ParameterError, match="does not exist"):
        load_case(tmp_path / "nope.yaml")


ROOT = CASES.parent.parent


def test_quadrature_degree_400_is_refused_naming_the_range_and_the_reason():
    with pytest.raises(ParameterError) as err:
        build_case({"case": "freedericksz", "numerics": {"quadrature_degree": 400}})
    msg = str(err.value)
    assert "numerics.quadrature_degree must lie in [1, 12]" in msg and "got 400" in msg
    assert "49 points" in msg  # the reason


def _numeric_fields():
    """(key as messages name it, its Spec, case mapping setting the field to a value) for every numeric field."""
    for sec, section in SECTIONS.items():
        for name, spec in section.specs().items():
            if spec.kind in ("real", "whole"):
                yield f"{sec}.{name}", spec, (lambda v, s=sec, n=name: {s: {n: v}})
    other = {"mu": 1e6, "tau": 1.0}
    for name, spec in Branch.specs().items():
        yield (
            f"material.branches[0].{name}",
            spec,
            lambda v, n=name: {"material": {"branches": [dict(other, **{n: v})]}},
        )


@pytest.mark.parametrize("key, spec, case", [pytest.param(*f, id=f[0]) for f in _numeric_fields()])
def test_every_numeric_field_has_a_range_that_is_enforced_at_its_bounds(key, spec, case):
    assert spec.lower is not None, f"{key} has no lower bound"
    assert spec.upper is not None and spec.why, f"{key} has no upper bound with its reason"
    for bound, is_open, outward in ((spec.lower, spec.lower_open, -math.inf), (spec.upper, spec.upper_open, math.inf)):
        step = 1 if outward > 0 else -1
        outside = bound + step if spec.kind == "whole" else math.nextafter(bound, outward)
        with pytest.raises(ParameterError) as err:
            build_case({"case": "freedericksz", **case(outside)})
        assert key in str(err.value) and spec.why in str(err.value), str(err.value)
        if is_open:
            with pytest.raises(ParameterError, match=re.escape(key)):
                build_case({"case": "freedericksz", **case(bound)})
            inside = bound - step if spec.kind == "whole" else math.nextafter(bound, -outward)
        else:
            inside = bound
        build_case({"case": "freedericksz", **case(inside)})


# the runs of every workflow config with sweeps (config/convergence.yaml has none of its own)
CONFIGURED = {
    "config.yaml": 29,
    "paper.yaml": 55,
    "seeded.yaml": 116,
    "mode-map.yaml": 168,
    "mode-map-coarse.yaml": 24,
    "mode-map-corners.yaml": 48,
}


def _configured_runs():
    for cfg in CONFIGURED:
        config = yaml.safe_load((ROOT / "config" / cfg).read_text())
        for sweep in config["sweeps"].values():
            for run in expand(sweep):
                yield cfg, ROOT / sweep["case"], run["overrides"]


def test_every_case_file_and_every_configured_run_is_inside_the_bounds():
    files = sorted(CASES.glob("*.yaml"))
    assert len(files) >= 6
    for path in files:
        load_case(path)
    runs = list(_configured_runs())
    with_sweeps = {p.name for p in (ROOT / "config").glob("*.yaml") if "sweeps" in yaml.safe_load(p.read_text())}
    assert with_sweeps == set(CONFIGURED)
    assert {cfg: sum(1 for c, _, _ in runs if c == cfg) for cfg in CONFIGURED} == CONFIGURED
    for _, path, overrides in runs:
        load_case(path, overrides)


def test_a_bare_off_in_yaml_is_the_choice_off(tmp_path):
    """YAML 1.1 reads `stability: off` as false; the choice field still means "off"."""
    f = tmp_path / "c.yaml"
    f.write_text("case: buckling\nnumerics:\n  stability: off\n")
    assert load_case(f).numerics["stability"] == "off"
    assert load_case(f, {"numerics.stability": False}).numerics["stability"] == "off"
    with pytest.raises(ParameterError, match="numerics.stability must be one of off, inertia, eigen"):
        load_case(f, {"numerics.stability": True})


def test_stopping_at_an_instability_needs_the_stability_analysis(tmp_path):
    f = tmp_path / "c.yaml"
    f.write_text("case: buckling\nnumerics:\n  stability: off\n  stop_at: pullin\n")
    with pytest.raises(ParameterError, match="numerics.stop_at = pullin needs the stability analysis"):
        load_case(f)
    assert load_case(f, {"numerics.stability": "inertia"}).numerics["stop_at"] == "pullin"
    with pytest.raises(ParameterError, match="numerics.stop_at must be one of never, critical, pullin"):
        load_case(f, {"numerics.stop_at": "crease"})


@pytest.mark.parametrize("preset", PRESETS)
@pytest.mark.parametrize("case", CASE_TYPES)
def test_every_case_type_under_every_preset_resolves_to_declared_parameters(case, preset):
    c = build_case({"case": case, "preset": preset})
    for name, section in SECTIONS.items():
        assert set(getattr(c, name)) <= set(section.model_fields)
        section.model_validate(section.defaults())  # the defaults pass their own declarations


def _override_sites(schema, config, where=""):
    """(where, mapping, its schema) of every mapping of a workflow config that its schema
    describes as overrides `section.key: value` (sweeps' set and grid, comparison runs,
    convergence levels)."""
    if "section.key" in schema.get("description", "") and isinstance(config, dict):
        yield where, config, schema
    elif isinstance(config, dict):
        for key, value in config.items():
            sub = schema.get("properties", {}).get(key, schema.get("additionalProperties"))
            if isinstance(sub, dict):
                yield from _override_sites(sub, value, f"{where}.{key}")
    elif isinstance(config, list) and isinstance(schema.get("items"), dict):
        for i, value in enumerate(config):
            yield from _override_sites(schema["items"], value, f"{where}[{i}]")


DECLARED = {f"{sec}.{name}" for sec, section in SECTIONS.items() for name in section.model_fields}


@pytest.mark.parametrize("config", sorted((ROOT / "config").glob("*.yaml")), ids=lambda p: p.name)
def test_every_override_in_a_workflow_config_is_a_declared_parameter_with_a_valid_value(config):
    """The schema says where a workflow config overrides case parameters; the keys
    there are the declared ones, and each value passes its declaration alone."""
    schema = yaml.safe_load((ROOT / "workflow" / "schemas" / "config.schema.yaml").read_text())
    sites = list(_override_sites(schema, yaml.safe_load(config.read_text())))
    assert sites, f"{config.name}: no overrides found (has the schema's wording changed?)"
    for where, overrides, site in sites:
        names = site.get("propertyNames", {})  # should the schema ever list the keys, they are the declared ones
        assert set(names.get("enum", DECLARED)) == DECLARED
        assert all(re.fullmatch(names.get("pattern", ".*"), k) for k in DECLARED)
        for key, value in overrides.items():
            sec, _, name = key.partition(".")
            if sec in LISTS:  # an entry's field, imperfection.<i>.<name>
                assert declaration(key) is not None, f"{config.name}{where}: {key} is not a declared parameter"
                section, name = LISTS[sec], name.rpartition(".")[2]
            else:
                assert key in DECLARED, f"{config.name}{where}: {key} is not a declared parameter"
                section = SECTIONS[sec]
            values = value if site.get("additionalProperties", {}).get("type") == "array" else [value]
            for v in values:  # ParameterError names the key if the value is refused
                check_section(sec, section, {name: v})


def test_the_reference_lists_every_parameter_with_its_unit_and_range():
    text = reference.markdown()
    for sec, section in SECTIONS.items():
        for spec in section.specs().values():
            row = next(line for line in text.splitlines() if line.startswith(f"| `{sec}.{spec.name}` |"))
            assert spec.bounds in row and spec.description.split(" (")[0] in row.replace("\\|", "|")
            assert f"| {spec.unit} |" in row
    assert "| `material.branches[i].tau` | — | s | (0, 1e+12] |" in text
    assert "| `geometry.electrode_height` | 0.5 | 1 | (0, 1) |" in text


@pytest.mark.parametrize(
    "data, message",
    [
        (
            {"material": {"branches": [{"mu": 1.0, "tau": 1.0, "eta": 2.0}]}},
            "material.branches[0] must have exactly the keys mu [Pa], tau [s]",
        ),
        ({"material": {"branches": 3}}, "material.branches must be a list of {mu, tau} mappings, got 3"),
        ({"material": {"branches": [{"mu": 1.0, "tau": 0.0}]}}, "material.branches[0].tau must lie in (0, 1e+12] s"),
        ({"material": {"mu0": float("inf")}}, "material.mu0 must be a finite number [Pa]"),
        ({"numerics": {"petsc_options": {"ksp_type": ["preonly"]}}}, "numerics.petsc_options must be a mapping"),
        ({"numerics": {"inertia": 1}}, "numerics.inertia must be true or false"),
        ({"loading": {"steps": "3"}}, "loading.steps must be a number [1]"),
        ({"geometry": "fine"}, "geometry must be a mapping of Lx, aspect_ratio"),
        ({"numerics": {"quadrature_degree": 0, "quadrature": 4}}, "unknown key numerics.quadrature; allowed: "),
    ],
)
def test_a_refusal_is_one_line_from_the_declaration(data, message):
    with pytest.raises(ParameterError) as err:
        build_case({"case": "freedericksz", **data})
    assert message in str(err.value) and "\n" not in str(err.value)
