"""Command line: `lce run CASE.yaml --out DIR`, `lce show CASE.yaml`, `lce plot DIR ...`,
`lce fit DATA.csv --case CASE.yaml`, `lce regress NEW.csv REFERENCE.csv`.

Each command imports what it needs when it runs: `show` and `regress` load no
solver (dolfinx, PETSc, MPI), so they work on a login node."""

from __future__ import annotations

import argparse
import sys
from pathlib import Path

import yaml


def _parse_set(items):
    out = {}
    for item in items or []:
        if "=" not in item:
            raise SystemExit(f"lce: --set takes section.key=value, got {item!r}")
        key, value = item.split("=", 1)
        value = yaml.safe_load(value)
        if isinstance(value, str):
            try:  # YAML 1.1 reads 1e-5 (no dot) as a string
                value = float(value)
            except ValueError:
                pass
        out[key] = value
    return out


def cmd_run(args):
    import dolfinx_solver  # noqa: F401  (must precede dolfinx/petsc4py)
    from mpi4py import MPI

    from lce_core.params.case import ParameterError, load_case
    from lce_core.run.runner import EXIT_BAD_INPUT, EXIT_SIGINT, EXIT_SIGTERM, run_case

    try:
        case = load_case(args.case, _parse_set(args.set))
    except ParameterError as exc:
        if MPI.COMM_WORLD.rank == 0:
            print(f"lce: invalid case {args.case}: {exc}", file=sys.stderr)
        return EXIT_BAD_INPUT
    fields = False if args.no_fields else None
    code, _ = run_case(case, args.out, write_fields=fields, resume=args.resume)
    # a diverged or failed run is data (its status is in history.nc); an interrupted one is
    # not finished: its exit code makes the workflow resume it from its checkpoint
    unfinished = (EXIT_BAD_INPUT, EXIT_SIGINT, EXIT_SIGTERM)
    if args.record_only and code not in unfinished and (Path(args.out) / "history.nc").exists():
        return 0
    return code


def cmd_show(args):
    from lce_core.params.case import ParameterError, load_case

    try:
        case = load_case(args.case, _parse_set(args.set))
    except ParameterError as exc:
        print(f"lce: invalid case {args.case}: {exc}", file=sys.stderr)
        return 2
    for k, v in case.flat().items():
        print(f"{k:32s} {v}")
    print(f"{'duration [s]':32s} {case.duration}")
    print(f"{'potential scale [V]':32s} {case.scales.potential}")
    return 0


def cmd_plot(args):
    from lce_core.figures.plotting import plot_histories

    missing = [d for d in args.dirs if not (Path(d) / "history.nc").exists()]
    if missing:
        print(f"lce: no history.nc in {', '.join(missing)}", file=sys.stderr)
        return 2
    plot_histories(args.dirs, args.out, labels=args.label)
    return 0


def cmd_fit(args):
    import dolfinx_solver  # noqa: F401

    from lce_core.calibrate.fit import UniaxialFit, read_data
    from lce_core.params.case import ParameterError, load_case

    try:
        case = load_case(args.case)
        data = read_data(args.data)
    except ParameterError as exc:
        print(f"lce: {exc}", file=sys.stderr)
        return 2
    fit = UniaxialFit(case, data, fit_tau=args.fit_tau)
    branches, sol = fit.run()
    print(
        f"fitted {len(branches)} branches in {fit.evaluations} model evaluations, "
        f"rms residual {float((sol.fun**2).mean()) ** 0.5 * fit.scale:.4g} Pa"
    )
    text = yaml.safe_dump({"material": {"branches": branches}}, sort_keys=False)
    print(text)
    if args.out:
        Path(args.out).write_text(text)
    return 0


def main(argv=None):
    argv = sys.argv[1:] if argv is None else list(argv)
    if argv[:1] == ["regress"]:  # its own parser (lce_core.analysis.regression)
        from lce_core.analysis.regression import main as regress

        return regress(argv[1:])
    ap = argparse.ArgumentParser(prog="lce", description="Electro-viscoelastic nematic LCE simulations")
    sub = ap.add_subparsers(dest="command", required=True)
    sub.add_parser(
        "regress", help="compare a threshold table with a reference, threshold by threshold (lce regress -h)"
    )
    r = sub.add_parser("run", help="run one case file")
    r.add_argument("case")
    r.add_argument("--out", required=True, help="output directory")
    r.add_argument("--set", action="append", metavar="SECTION.KEY=VALUE", help="override a case value")
    r.add_argument("--no-fields", action="store_true", help="skip the ParaView field output (output.fields: false)")
    r.add_argument(
        "--resume",
        action="store_true",
        help="continue from DIR/checkpoint if there is one (same case, same number of ranks)",
    )
    r.add_argument(
        "--record-only", action="store_true", help="exit 0 whenever a history was written (sweeps: divergence is data)"
    )
    r.set_defaults(func=cmd_run)
    s = sub.add_parser("show", help="print the resolved parameters of a case file")
    s.add_argument("case")
    s.add_argument("--set", action="append", metavar="SECTION.KEY=VALUE")
    s.set_defaults(func=cmd_show)
    p = sub.add_parser("plot", help="voltage against λ1 and θ for run directories")
    p.add_argument("dirs", nargs="+")
    p.add_argument("--out", required=True, help="figure path (.png or .pdf)")
    p.add_argument("--label", action="append")
    p.set_defaults(func=cmd_plot)
    f = sub.add_parser("fit", help="fit branch moduli (and τ) to uniaxial stress-stretch data")
    f.add_argument("data", help="CSV: stretch, engineering_stress [Pa], strain_rate [1/s], theta0 [deg]")
    f.add_argument("--case", required=True, help="case file giving the material to start from")
    f.add_argument("--fit-tau", action="store_true", help="also fit the relaxation times")
    f.add_argument("--out", help="write the fitted branches as a case-file fragment (YAML)")
    f.set_defaults(func=cmd_fit)
    args = ap.parse_args(argv)
    return args.func(args)


if __name__ == "__main__":
    sys.exit(main())
