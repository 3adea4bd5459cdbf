"""Sweep expansion and the Snakemake workflow's fail-fast checks (dry runs only)."""
import re
import shutil
import subprocess
import sys
from pathlib import Path

import pytest
import yaml

from lce_core.sweeps import expand, overrides_args

ROOT = Path(__file__).resolve().parent.parent


def test_runs_are_the_cartesian_product_and_their_ids_name_the_parameters():
    runs = expand({"case": "c.yaml", "set": {"loading.steps": 10},
                   "grid": {"material.theta0": [5.0, 30.0], "loading.rate": [1.0, 0.1, 0.01]}})
    assert len(runs) == 6
    assert runs[0]["id"] == "theta0~5__rate~1"
    assert runs[-1]["overrides"] == {"loading.steps": 10, "material.theta0": 30.0, "loading.rate": 0.01}
    assert overrides_args({"a.b": 1})[-1] == "a.b=1"


def _snakemake():
    exe = Path(sys.executable).parent / "snakemake"
    return str(exe) if exe.exists() else shutil.which("snakemake")


def _dry(tmp_path, config):
    cfg = tmp_path / "config.yaml"
    cfg.write_text(yaml.safe_dump(config))
    return subprocess.run([_snakemake(), "-n", "--cores", "1", "--configfile", str(cfg),
                           "--directory", str(ROOT), "--snakefile", str(ROOT / "Snakefile")],
                          capture_output=True, text=True, cwd=ROOT)


pytestmark = pytest.mark.skipif(_snakemake() is None, reason="snakemake not installed")


def _default():
    return yaml.safe_load((ROOT / "config" / "config.yaml").read_text())


def test_a_typo_in_a_case_key_stops_the_workflow_before_any_job(tmp_path):
    cfg = _default()
    cfg["sweeps"]["freedericksz_theta0"]["grid"] = {"material.thetaO": [5.0]}
    r = _dry(tmp_path, cfg)
    assert r.returncode != 0
    assert "material.thetaO" in r.stdout + r.stderr


def test_a_typo_in_a_config_key_is_refused_by_the_schema(tmp_path):
    cfg = _default()
    cfg["voltage_point"] = cfg.pop("voltage_points")
    r = _dry(tmp_path, cfg)
    assert r.returncode != 0
    assert "voltage_point" in r.stdout + r.stderr


def test_paper_config_lists_every_figure():
    r = subprocess.run([_snakemake(), "-n", "--cores", "1", "--configfile", "config/paper.yaml", "--quiet", "rules"],
                       capture_output=True, text=True, cwd=ROOT)
    assert r.returncode == 0, r.stderr[-2000:]
    r = subprocess.run([_snakemake(), "-n", "--cores", "1", "--configfile", "config/paper.yaml", "-p"],
                       capture_output=True, text=True, cwd=ROOT)
    out = r.stdout + r.stderr
    for fig in yaml.safe_load((ROOT / "config" / "paper.yaml").read_text())["figures"]:
        assert f"results/paper/figures/{fig}.png" in out, fig


def test_a_bad_regression_tolerance_is_refused_by_the_schema(tmp_path):
    cfg = _default()
    cfg["regression"]["tolerances"]["buckling_mode"] = "exakt"
    r = _dry(tmp_path, cfg)
    assert r.returncode != 0
    assert "buckling_mode" in r.stdout + r.stderr or "exakt" in r.stdout + r.stderr


def test_the_regress_target_compares_the_threshold_table_with_the_reference():
    r = subprocess.run([_snakemake(), "-n", "--cores", "1", "-p", "--forcerun", "regression", "regress"],
                       capture_output=True, text=True, cwd=ROOT)
    out = r.stdout + r.stderr
    assert r.returncode == 0, out[-2000:]
    jobs = dict(line.split() for line in out.splitlines() if re.fullmatch(r"regress(ion)?\s+\d+", line.strip()))
    assert jobs == {"regression": "1", "regress": "1"}
    assert "compare the threshold table with tests/reference/thresholds.csv" in out
