"""Checkpoints of a run, so that a killed or time-limited job resumes where it stopped.

A checkpoint is everything a step changes: the solver state (fields, previous
step, Newmark vectors, Maxwell branches, predictor), the step controller, the
history so far, the stability monitor and the case's own probe state. Each
rank pickles its part into DIR/checkpoint.part/; once every rank has written,
rank 0 adds the manifest and moves the directory to DIR/checkpoint/, the
previous one out of the way through DIR/checkpoint.old/.

A directory with a manifest is complete, whatever its name: the manifest is
written (atomically) after every rank's file, and a directory is discarded
manifest first. So a kill at any moment leaves at least one complete
checkpoint among checkpoint/, checkpoint.part/ and checkpoint.old/ once the
first one was written (between the two renames only the last two), and
`read` takes the newest complete one, and puts it back as DIR/checkpoint/.

Resuming needs the same case (a digest of every parameter) and the same
number of ranks. DIR/checkpoint/ is not a declared workflow output: Snakemake
leaves it in place when a job fails, and the run removes it once it has
ended (but when it failed or was interrupted: then it is kept for `--resume`).

Every step that can fail on one rank alone (writing or reading its file)
ends in an exchange of the ranks' errors, so that all of them raise
`CheckpointError` together rather than some waiting for the others.
"""

from __future__ import annotations

import json
import pickle
import shutil
from pathlib import Path

NAME, PART, OLD = "checkpoint", "checkpoint.part", "checkpoint.old"
MANIFEST = "manifest.json"


class CheckpointError(RuntimeError):
    """A checkpoint exists but cannot continue this run, or could not be written."""


def _together(comm, what: str, action, *args):
    """`action` on this rank, then every rank's error: CheckpointError on all ranks if any failed."""
    error = ""
    try:
        action(*args)
    except Exception as exc:  # noqa: BLE001 - every rank has to learn of it
        error = f"rank {comm.rank}: {type(exc).__name__}: {exc}"
    errors = [e for e in comm.allgather(error) if e]
    if errors:
        raise CheckpointError(f"{what}: {errors[0]}")


def _discard(d: Path):
    """Remove a checkpoint directory, its manifest first: a kill part-way leaves no
    directory that claims to be complete."""
    (d / MANIFEST).unlink(missing_ok=True)
    shutil.rmtree(d, ignore_errors=True)


def _manifest(d: Path) -> dict | None:
    try:
        return json.loads((d / MANIFEST).read_text())
    except (OSError, ValueError):
        return None


def write(out_dir, comm, payload: dict, step: int, t: float, case):
    out = Path(out_dir)
    part, final, old = out / PART, out / NAME, out / OLD
    rank0 = comm.rank == 0

    def start():
        if rank0:
            _discard(part)
            part.mkdir(parents=True)

    def dump():
        tmp = part / f"rank{comm.rank}.pkl.tmp"
        with open(tmp, "wb") as f:
            pickle.dump(payload, f, protocol=pickle.HIGHEST_PROTOCOL)
        tmp.replace(part / f"rank{comm.rank}.pkl")

    def publish():
        if not rank0:
            return
        meta = {"ranks": comm.size, "step": step, "time_s": t, "case_digest": case.digest()}
        tmp = part / (MANIFEST + ".tmp")
        tmp.write_text(json.dumps(meta))
        tmp.replace(part / MANIFEST)
        _discard(old)
        if final.exists():
            final.replace(old)
        part.replace(final)
        _discard(old)

    what = f"checkpoint of step {step} not written"
    _together(comm, what, start)
    _together(comm, what, dump)
    _together(comm, what, publish)


def _newest(out: Path) -> tuple[Path, dict] | None:
    """The complete checkpoint of the highest step (DIR/checkpoint first among equals)."""
    found = [(d, m) for d in (out / NAME, out / PART, out / OLD) if (m := _manifest(d)) is not None]
    return max(found, key=lambda dm: dm[1]["step"], default=None)  # max keeps the first of equals


def read(out_dir, comm, case) -> dict | None:
    """This rank's payload of the newest complete checkpoint in DIR, or None when there is none.

    Raises CheckpointError, on every rank, when it belongs to another case or
    rank count or cannot be read; the checkpoint is then left as it is.
    """
    out = Path(out_dir)
    found = comm.bcast(_newest(out) if comm.rank == 0 else None, root=0)  # rank 0's view decides
    if found is None:
        return None
    where, meta = found
    if meta["ranks"] != comm.size:
        raise CheckpointError(
            f"{where} was written on {meta['ranks']} rank(s); resume on the same "
            f"number (this run has {comm.size}) or remove it to start over"
        )
    if meta["case_digest"] != case.digest():
        raise CheckpointError(f"{where} belongs to a different case (parameters changed); remove it to start over")
    loaded = {}

    def load():
        with open(where / f"rank{comm.rank}.pkl", "rb") as f:
            loaded["payload"] = pickle.load(f)

    _together(comm, f"{where} cannot be read (remove it to start over)", load)

    def restore_name():
        # a kill between the renames of `write` left it as .part or .old
        if comm.rank == 0 and where.name != NAME:
            final = out / NAME
            if final.exists():
                _discard(final)
            where.replace(final)

    _together(comm, f"{where} cannot be moved to {out / NAME}", restore_name)
    return loaded["payload"]


def step_of(out_dir) -> int | None:
    """The step of the newest complete checkpoint in DIR (None: there is none)."""
    found = _newest(Path(out_dir))
    return None if found is None else found[1]["step"]


def remove(out_dir, comm):
    comm.barrier()
    if comm.rank == 0:
        for name in (NAME, PART, OLD):
            _discard(Path(out_dir) / name)
