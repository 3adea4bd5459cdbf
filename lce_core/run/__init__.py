"""One run of a case.

- `runner`: the step loop (`Run`, its `Outcome`s and exit codes; `run_case`);
- `history`: history.nc, self-describing, with its provenance;
- `log`: the progress on the console and in DIR/run.log (the `lce_core.run` logger);
- `fields`: field output for ParaView and the snapshots for figure panels;
- `checkpoint`: the per-rank checkpoints behind `--resume`;
- `together`: how the ranks stop together (a failure on one of them, SIGINT, SIGTERM).
"""
