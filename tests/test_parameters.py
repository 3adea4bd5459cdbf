"""Case files: presets resolve, bad input is refused with a message naming the field."""

import math
from pathlib import Path

import pytest
import yaml

from lce_core.params.case import BRANCH_FIELDS, SECTIONS, UPPER_BOUNDS, ParameterError, build_case, load_case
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
    """(section, name, case mapping setting the field to a value) for every numeric field."""
    for sec, fields in SECTIONS.items():
        for name, (_, _, kind, _) in fields.items():
            if kind in (int, float):
                yield f"{sec}.{name}", kind, fields[name][3], (lambda v, s=sec, n=name: {s: {n: v}})
    for name, (_, _, kind, _) in BRANCH_FIELDS.items():
        other = {"mu": 1e6, "tau": 1.0}
        yield (
            f"material.branches.{name}",
            kind,
            BRANCH_FIELDS[name][3],
            lambda v, n=name, o=other: {"material": {"branches": [dict(o, **{n: v})]}},
        )


# Bounds that build_case narrows to an open interval: the value at the bound is refused too.
OPEN = {"geometry.electrode_height"}


@pytest.mark.parametrize("key, kind, lower, case", [pytest.param(*f, id=f[0]) for f in _numeric_fields()])
def test_every_numeric_field_has_a_range_that_is_enforced_at_its_bounds(key, kind, lower, case):
    assert key in UPPER_BOUNDS, f"{key} has no upper bound"
    upper, why = UPPER_BOUNDS[key]
    assert lower is not None, f"{key} has no lower bound"
    field = key.replace("branches.", "branches[0].")
    for bound, outward in ((lower, -math.inf), (upper, math.inf)):
        outside = bound + (1 if outward > 0 else -1) if kind is int else math.nextafter(bound, outward)
        with pytest.raises(ParameterError) as err:
            build_case({"case": "freedericksz", **case(outside)})
        assert field in str(err.value) and why in str(err.value), str(err.value)
        if key in OPEN:
            inside = math.nextafter(bound, -outward)
            with pytest.raises(ParameterError):
                build_case({"case": "freedericksz", **case(bound)})
        else:
            inside = bound
        build_case({"case": "freedericksz", **case(inside)})


def _configured_runs():
    for cfg in ("config.yaml", "paper.yaml"):
        config = yaml.safe_load((ROOT / "config" / cfg).read_text())
        for sweep in config["sweeps"].values():
            for run in expand(sweep):
                yield ROOT / sweep["case"], run["overrides"]


def test_every_case_file_and_every_configured_run_is_inside_the_bounds():
    files = sorted(CASES.glob("*.yaml"))
    assert len(files) >= 6
    for path in files:
        load_case(path)
    runs = list(_configured_runs())
    assert len(runs) == 23 + 79
    for path, overrides in runs:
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
