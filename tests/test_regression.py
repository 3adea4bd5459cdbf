"""The coarse Fréedericksz threshold table matches the committed reference."""
import pandas as pd
import pytest

from lce_core.regression import COLUMNS, REFERENCE, TOLERANCES, compute


@pytest.mark.slow
def test_thresholds_match_reference_table():
    ref = pd.read_csv(REFERENCE)
    new = compute()
    assert list(new["run"]) == list(ref["run"])
    for col, tol in TOLERANCES.items():
        diff = (new[col] - ref[col]).abs()
        assert (diff <= tol).all(), f"{col}: new {list(new[col])} vs reference {list(ref[col])} (tol {tol} kV)"
    # the physics the table encodes: larger θ0 turns earlier (Fig 7a)
    assert new.set_index("theta0").loc[30.0, "freedericksz_mid_kV"] < new.set_index("theta0").loc[5.0, "freedericksz_mid_kV"]
    assert set(COLUMNS) <= set(ref.columns)
