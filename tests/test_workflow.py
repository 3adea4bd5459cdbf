"""Sweep expansion and the Snakemake workflow's fail-fast checks (dry runs only)."""

import os
import re
import subprocess
from pathlib import Path

import pytest
import yaml
from conftest import snakemake

from lce_core.study.sweeps import expand, overrides_args
from lce_core.study.workflow_config import config_error, mpi_launcher

ROOT = Path(__file__).resolve().parent.parent


def test_runs_are_the_cartesian_product_and_their_ids_name_the_parameters():
    runs = expand(
        {
            "case": "c.yaml",
            "set": {"loading.steps": 10},
            "grid": {"material.theta0": [5.0, 30.0], "loading.rate": [1.0, 0.1, 0.01]},
        }
    )
    assert len(runs) == 6
    assert runs[0]["id"] == "theta0~5__rate~1"
    assert runs[-1]["overrides"] == {"loading.steps": 10, "material.theta0": 30.0, "loading.rate": 0.01}
    assert overrides_args({"a.b": 1})[-1] == "a.b=1"


def _snake(*args, env=None):
    return subprocess.run(
        [snakemake(), "--cores", "1", "--directory", str(ROOT), "--snakefile", str(ROOT / "Snakefile"), *args],
        capture_output=True,
        text=True,
        cwd=ROOT,
        env=env,
    )


def _write(tmp_path, config):
    cfg = tmp_path / "config.yaml"
    cfg.write_text(yaml.safe_dump(config))
    return str(cfg)


def _dry(tmp_path, config):
    return _snake("-n", "--configfile", _write(tmp_path, config))


def _jobs(out):
    """Job counts of a dry run's 'Job stats' table: {'simulate': 19, ..., 'total': 34}."""
    return {m[1]: int(m[2]) for m in re.finditer(r"^(\w+)\s+(\d+)$", out, re.M)}


def _errors(out):
    """Lines of a refused dry run other than Snakemake's note about the profile it uses."""
    return [
        line for line in out.splitlines() if line.strip() and not line.startswith("Using workflow specific profile")
    ]


def _default():
    return yaml.safe_load((ROOT / "config" / "config.yaml").read_text())


def test_a_typo_in_a_case_key_stops_the_workflow_before_any_job(tmp_path):
    cfg = _default()
    cfg["sweeps"]["freedericksz_theta0"]["grid"] = {"material.thetaO": [5.0]}
    r = _dry(tmp_path, cfg)
    assert r.returncode != 0
    assert "material.thetaO" in r.stdout + r.stderr


def test_a_typo_in_a_config_key_is_refused_in_one_line_naming_the_allowed_keys(tmp_path):
    cfg = _default()
    cfg["voltage_point"] = cfg.pop("voltage_points")
    r = _dry(tmp_path, cfg)
    assert r.returncode != 0
    lines = _errors(r.stdout + r.stderr)
    assert len(lines) < 5, "\n".join(lines)
    assert (
        "unknown key voltage_point; allowed: results, ranks, voltage_points, sweeps, figures, snapshots"
        in r.stdout + r.stderr
    )


def _schema():
    return yaml.safe_load((ROOT / "workflow" / "schemas" / "config.schema.yaml").read_text())


def _bad(path, value):
    cfg = _default()
    *head, last = path
    node = cfg
    for key in head:
        node = node[key]
    if value is None:
        del node[last]
    else:
        node[last] = value
    return cfg


@pytest.mark.parametrize(
    "path, value, message",
    [
        (
            ["figures", "fig5_uniaxial", "titel"],
            "x",
            "config: unknown key figures.fig5_uniaxial.titel; allowed: kind, sweeps, responses, title",
        ),
        (["ranks"], "two", "config: ranks must be an integer (MPI ranks per simulation), got 'two'"),
        (["ranks"], 0, "config: ranks must lie in [1, 1024] (MPI ranks per simulation), got 0"),
        (["voltage_points"], 10**6, "config: voltage_points must lie in [2, 100000]"),
        (
            ["figures", "fig5_uniaxial", "kind"],
            "bars",
            "config: figures.fig5_uniaxial.kind must be one of voltage_response, stress_stretch, mode_map, "
            "eigenvalue_paths, growth_rates, seeded_modes, visible_voltage, seeded_mode_map, mode_amplitudes, visible_mode_map, seed_response (what is drawn), got 'bars'",
        ),
        (
            ["figures", "fig13_buckling", "responses", 1],
            "thetta",
            "config: figures.fig13_buckling.responses[1] must be one of lambda1, theta,",
        ),
        (["sweeps", "uniaxial", "case"], "uniaxial.txt", "config: sweeps.uniaxial.case must match"),
        (["sweeps", "uniaxial", "case"], None, "config: sweeps.uniaxial lacks the required key case"),
        (
            ["sweeps", "uniaxial", "grid", "loading.steps"],
            [],
            "config: sweeps.uniaxial.grid.loading.steps must have at least 1 item",
        ),
    ],
)
def test_config_errors_are_one_line_naming_the_field_and_what_is_allowed(path, value, message):
    err = config_error(_bad(path, value), _schema())
    assert err is not None and "\n" not in err
    assert err.startswith(message), err


def _properties(node, prefix=""):
    """(dotted key, schema) of every property of a JSON schema; `<name>` stands for any key of a mapping."""
    for key, sub in node.get("properties", {}).items():
        yield prefix + key, sub
        yield from _properties(sub, prefix + key + ".")
    extra = node.get("additionalProperties")
    if isinstance(extra, dict):
        yield from _properties(extra, prefix + "<name>.")
        for option in extra.get("oneOf", []):
            yield from _properties(option, prefix + "<column>.")


def test_the_schema_is_draft_2020_12_and_describes_every_property():
    import jsonschema

    schema = _schema()
    assert schema["$schema"] == "https://json-schema.org/draft/2020-12/schema"
    jsonschema.Draft202012Validator.check_schema(schema)
    props = dict(_properties(schema))
    assert len(props) > 20
    assert [k for k, sub in props.items() if not sub.get("description")] == []
    # a default is a valid value of its property
    for key, sub in props.items():
        if "default" in sub:
            assert not list(jsonschema.Draft202012Validator(sub).iter_errors(sub["default"])), key
    # the defaults the code applies when a key is left out
    assert props["figures.<name>.responses"]["default"] == ["theta", "lambda1"]
    assert props["regression.ignore"]["default"] == []


def test_a_schema_of_another_draft_or_an_invalid_one_is_refused():
    import jsonschema

    old = dict(_schema(), **{"$schema": "http://json-schema.org/draft-07/schema#"})
    with pytest.raises(jsonschema.SchemaError, match="2020-12"):
        config_error(_default(), old)
    broken = dict(_schema(), required="results")  # `required` must be a list
    with pytest.raises(jsonschema.SchemaError):
        config_error(_default(), broken)


def test_the_default_and_paper_configs_are_valid():
    assert config_error(_default(), _schema()) is None
    assert config_error(yaml.safe_load((ROOT / "config" / "paper.yaml").read_text()), _schema()) is None


def _runs(config):
    return sum(len(expand(sw)) for sw in config["sweeps"].values())


def test_the_default_config_alone_plans_the_default_sweep():
    r = _snake("-n", "-F")
    assert r.returncode == 0, r.stderr[-2000:]
    cfg = _default()
    jobs = _jobs(r.stdout)
    # θ0 = 5° of one Fréedericksz sweep is r = 1.5 and rate 1 of the others: computed once
    assert _runs(cfg) == 29 and jobs["simulate"] == 27
    assert jobs["aggregate"] == len(cfg["sweeps"])


def test_a_config_file_on_the_command_line_is_the_whole_study():
    paper = yaml.safe_load((ROOT / "config" / "paper.yaml").read_text())
    r = _snake("-n", "-F", "--configfile", "config/paper.yaml")
    assert r.returncode == 0, r.stderr[-2000:]
    jobs = _jobs(r.stdout)
    assert _runs(paper) == 55
    # six runs are shared by two sweeps; of the 16 convergence levels, 4 are runs of the
    # sweeps (the shipped buckling-mode2 level is not fig16_rate's rate 10 run, which
    # computes growth rates); the 8 runs of the comparison are new
    levels = sum(len(s["levels"]) for s in paper["convergence"].values())
    compared = sum(len(c["runs"]) for c in paper["comparisons"].values())
    assert levels == 16 and compared == 8 and jobs["simulate"] == 49 + 12 + 8
    assert jobs["aggregate"] == len(paper["sweeps"]) + levels + compared
    assert jobs["convergence"] == len(paper["convergence"])
    assert jobs["comparison"] == len(paper["comparisons"])
    assert jobs["snapshot"] == len(paper["snapshots"])
    assert jobs["figure"] == len(paper["figures"])
    for sweep in _default()["sweeps"]:
        assert f"/runs/{sweep}/" not in r.stdout, sweep


def _one_sweep(tmp_path, sweep):
    return {
        "results": str(tmp_path / "results"),
        "ranks": 1,
        "voltage_points": 11,
        "sweeps": {"mine": sweep},
        "figures": {},
    }


def test_two_sweeps_that_share_a_run_compute_it_once(tmp_path):
    case = "config/cases/freedericksz-published.yaml"
    cfg = _one_sweep(tmp_path, {"case": case, "grid": {"material.r": [1.5, 2.0]}})
    cfg["sweeps"]["angles"] = {"case": case, "grid": {"material.theta0": [5.0, 30.0]}}  # θ0 = 5°: r = 1.5
    cfg["sweeps"]["other"] = {"case": case, "set": {"loading.steps": 50}, "grid": {"material.r": [1.5]}}
    r = _dry(tmp_path, cfg)
    assert r.returncode == 0, r.stderr[-2000:]
    jobs = _jobs(r.stdout)
    assert jobs["simulate"] == 4 and jobs["aggregate"] == 3  # 5 runs, one of them shared
    # the first sweep in the config computes it, the other reads its history
    assert ("runs/angles/theta0~5/" in r.stdout) != ("runs/mine/r~1.5/" in r.stdout)


def test_a_user_config_with_one_sweep_plans_exactly_that_sweep(tmp_path):
    cfg = _one_sweep(tmp_path, {"case": "config/cases/freedericksz-published.yaml", "grid": {"material.r": [1.5, 2.0]}})
    r = _dry(tmp_path, cfg)
    assert r.returncode == 0, r.stderr[-2000:]
    assert _jobs(r.stdout) == {"simulate": 2, "aggregate": 1, "thresholds": 1, "all": 1, "total": 5}


def test_snapshot_panels_declare_the_snapshots_file_the_simulation_writes(tmp_path):
    cfg = _one_sweep(
        tmp_path, {"case": "config/cases/freedericksz-published.yaml", "grid": {"material.theta0": [5.0, 30.0]}}
    )
    cfg["snapshots"] = {"panels": {"sweep": "mine", "run": "theta0~30"}}
    run = tmp_path / "results" / "runs" / "mine" / "theta0~30"
    r = _dry(tmp_path, cfg)
    assert r.returncode == 0, r.stderr[-2000:]
    assert _jobs(r.stdout)["snapshot"] == 1
    # the snapshot job reads the run's snapshots file, made by its simulate job
    lines = r.stdout.splitlines()
    reason = lines[lines.index(next(line for line in lines if line.endswith(": snapshot panels panels"))) + 1]
    assert reason.startswith("Reason:") and "Input files updated by another job" in reason, reason
    assert f"{run}/snapshots.nc" in reason, reason
    r = _snake("-n", str(run / "snapshots.nc"), "--configfile", _write(tmp_path, cfg))
    assert r.returncode == 0, r.stderr[-2000:]
    assert _jobs(r.stdout) == {"simulate": 1, "total": 1}


def test_the_mpi_launcher_is_the_one_next_to_the_interpreter(tmp_path):
    bindir = tmp_path / "env" / "bin"
    bindir.mkdir(parents=True)
    python = bindir / "python"
    python.touch()
    assert mpi_launcher(str(python), path="") is None
    (bindir / "mpiexec").touch(mode=0o755)
    elsewhere = tmp_path / "elsewhere"
    elsewhere.mkdir()
    (elsewhere / "mpiexec").touch(mode=0o755)
    assert mpi_launcher(str(python), path=str(elsewhere)) == str(bindir / "mpiexec")
    (bindir / "mpiexec").unlink()
    assert mpi_launcher(str(python), path=str(elsewhere)) == str(elsewhere / "mpiexec")


@pytest.mark.slow
def test_a_simulation_job_runs_without_the_environment_on_path(tmp_path):
    """`.venv/bin/snakemake` without an activated venv: the default config's first simulate
    job finds lce and MPI by itself."""
    cfg = _default()
    cfg["results"] = str(tmp_path / "results")
    sweep = next(iter(cfg["sweeps"]))
    run = expand(cfg["sweeps"][sweep])[0]["id"]
    target = tmp_path / "results" / "runs" / sweep / run / "history.nc"
    env = dict(os.environ, PATH="/usr/bin:/bin")  # no .venv/bin: no lce, no mpirun
    r = _snake(str(target), "--configfile", _write(tmp_path, cfg), env=env)  # --configfile takes 1+ values
    assert r.returncode == 0, (r.stdout + r.stderr)[-3000:]
    import xarray

    with xarray.open_dataset(target) as h:
        assert h.attrs["status"] != "" and h.sizes["time"] > 100  # completed or collapsed, as data
    # the serial run wrote its snapshots, and the job's touch() kept them
    with xarray.open_dataset(target.with_name("snapshots.nc"), engine="h5netcdf") as snaps:
        assert snaps.sizes["snapshot"] > 1


def test_paper_config_lists_every_figure():
    r = _snake("-n", "--configfile", "config/paper.yaml", "--quiet", "rules")
    assert r.returncode == 0, r.stderr[-2000:]
    r = subprocess.run(
        [snakemake(), "-n", "--cores", "1", "--configfile", "config/paper.yaml", "-p"],
        capture_output=True,
        text=True,
        cwd=ROOT,
    )
    out = r.stdout + r.stderr
    for fig in yaml.safe_load((ROOT / "config" / "paper.yaml").read_text())["figures"]:
        assert f"results/paper/figures/{fig}.png" in out, fig


@pytest.mark.parametrize("ranks", [None, 4])
def test_the_slurm_profile_runs_each_simulation_on_the_configured_ranks_with_srun(ranks):
    """Dry run of the paper's study through profiles/slurm: every simulate job requests
    `tasks` = config ranks and launches them with `srun --mpi=pmi2 -n <ranks>` (the
    profile's `mpi`), or, for one rank, with no launcher (no `mpi` resource: the slurm
    plugin refuses an MPI job of one task and runs the job in an srun step of its own).
    The slurm executor plugin is a test dependency (pyproject.toml, [test]): the dry run
    needs it, and a missing one fails here."""
    import snakemake_executor_plugin_slurm  # noqa: F401

    paper = yaml.safe_load((ROOT / "config" / "paper.yaml").read_text())
    expected = paper["ranks"] if ranks is None else ranks
    extra = [] if ranks is None else ["--config", f"ranks={ranks}"]
    # --cores 2 (as profiles/default, which _snake's --cores 1 overrides): the profile names
    # srun for a job of more than one thread, and --cores scales threads (= ranks) down
    r = _snake(
        "-n", "-F", "-p", "--cores", "2", "--profile", "profiles/slurm", "--configfile", "config/paper.yaml", *extra
    )
    out = r.stdout + r.stderr
    assert r.returncode == 0, out[-3000:]
    assert "Using profiles profiles/slurm" in out
    jobs = _jobs(r.stdout)
    # the job's message names resources.tasks, its shell command resources.mpi and resources.tasks
    messages = re.findall(r"^Job \d+: simulate \S+ on (\d+) rank\(s\)$", r.stdout, re.M)
    launches = re.findall(r"^Shell command: OMP_NUM_THREADS=1 (.*?) \S+ -m lce_core\.cli run ", r.stdout, re.M)
    n = 49 + 12 + 8  # the sweeps' simulations, the convergence levels no sweep has, the comparison
    assert jobs["simulate"] == n and len(messages) == len(launches) == n
    assert set(messages) == {str(expected)}
    assert set(launches) == {"env -u PMI_FD" if expected == 1 else f"srun --mpi=pmi2 -n {expected}"}


def test_a_bad_regression_tolerance_is_refused_by_the_schema(tmp_path):
    cfg = _default()
    cfg["regression"]["tolerances"]["buckling_mode"] = "exakt"
    r = _dry(tmp_path, cfg)
    assert r.returncode != 0
    assert "buckling_mode" in r.stdout + r.stderr or "exakt" in r.stdout + r.stderr


def test_the_regress_target_compares_the_threshold_table_with_the_reference():
    r = _snake("-n", "-p", "--forcerun", "regression", "regress")
    out = r.stdout + r.stderr
    assert r.returncode == 0, out[-2000:]
    jobs = dict(line.split() for line in out.splitlines() if re.fullmatch(r"regress(ion)?\s+\d+", line.strip()))
    assert jobs == {"regression": "1", "regress": "1"}
    assert "compare the threshold table with tests/reference/thresholds.csv" in out


def test_config_readme_describes_every_key_of_the_schema():
    text = (ROOT / "config" / "README.md").read_text()
    keys = [key for key, _ in _properties(_schema())]
    assert len(keys) > 20
    missing = [k for k in keys if f"`{k}`" not in text]
    assert not missing, f"config/README.md does not describe {missing}"
