"""Case files: presets resolve, bad input is refused with a message naming the field."""
from pathlib import Path

import pytest

from lce_core.parameters import ParameterError, build_case, load_case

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


@pytest.mark.parametrize("data, needle", [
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
])
def test_bad_input_names_the_field_and_allowed_values(data, needle):
    with pytest.raises(ParameterError, match=None) as err:
        build_case(data)
    assert needle in str(err.value)


def test_missing_case_file_is_a_parameter_error(tmp_path):
    with pytest.raises(ParameterError, match="does not exist"):
        load_case(tmp_path / "nope.yaml")
