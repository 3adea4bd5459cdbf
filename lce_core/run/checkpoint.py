"""Checkpoints of a run, so that a killed or time-limited job resumes where it stopped.

A checkpoint is everything a step changes: the solver state (fields, previous
step, Newmark vectors, Maxwell branches, predictor), the step controller, the
history so far, the stability monitor and the case's own probe state. Each
rank pickles its part into DIR/checkpoint.part/; once every rank has written,
rank 0 adds a manifest and renames the directory to DIR/checkpoint/, so a kill
at any moment leaves either the previous checkpoint or the new one. Resuming
needs the same case (a digest of every parameter) and the same number of ranks.
DIR/checkpoint/ is not a declared workflow output: Snakemake leaves it in
place when a job fails, and the run removes it once it has ended.
"""

from __future__ import annotations

import json
import pickle
import shutil
from pathlib import Path

NAME, PART = "checkpoint", "checkpoint.part"


class CheckpointError(RuntimeError):
    """A checkpoint exists but cannot continue this run."""


def write(out_dir, comm, payload: dict, step: int, t: float, case):
    out = Path(out_dir)
    part, final = out / PART, out / NAME
    if comm.rank == 0:
        shutil.rmtree(part, ignore_errors=True)
        part.mkdir(parents=True)
    comm.barrier()
    tmp = part / f"rank{comm.rank}.pkl.tmp"
    with open(tmp, "wb") as f:
        pickle.dump(payload, f, protocol=pickle.HIGHEST_PROTOCOL)
    tmp.replace(part / f"rank{comm.rank}.pkl")
    comm.barrier()
    if comm.rank == 0:
        (part / "manifest.json").write_text(
            json.dumps({"ranks": comm.size, "step": step, "time_s": t, "case_digest": case.digest()})
        )
        old = out / (NAME + ".old")
        shutil.rmtree(old, ignore_errors=True)
        if final.exists():
            final.replace(old)
        part.replace(final)
        shutil.rmtree(old, ignore_errors=True)
    comm.barrier()


def read(out_dir, comm, case) -> dict | None:
    """This rank's payload of DIR/checkpoint, or None when there is none."""
    final = Path(out_dir) / NAME
    manifest = final / "manifest.json"
    if not manifest.exists():
        return None
    meta = json.loads(manifest.read_text())
    if meta["ranks"] != comm.size:
        raise CheckpointError(
            f"{final} was written on {meta['ranks']} rank(s); resume on the same "
            f"number (this run has {comm.size}) or remove it to start over"
        )
    if meta["case_digest"] != case.digest():
        raise CheckpointError(f"{final} belongs to a different case (parameters changed); remove it to start over")
    with open(final / f"rank{comm.rank}.pkl", "rb") as f:
        return pickle.load(f)


def remove(out_dir, comm):
    comm.barrier()
    if comm.rank == 0:
        for name in (NAME, PART, NAME + ".old"):
            shutil.rmtree(Path(out_dir) / name, ignore_errors=True)
