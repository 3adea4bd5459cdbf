"""How the ranks of a run stop together: a failure on one rank, or a stop signal, ends it on all.

Every rank of a run passes the same agreement points: the set-up, the end of
each step's computation, the end of each step's output. At each, the ranks
exchange one number, the worst of: go on, a stop signal was received, an
interrupt was raised, an exception was raised. A rank whose code raised goes
straight to its next agreement point. The others get there on their own when
what remained of their work needed no exchange with that rank: an exception
raised on every rank (a PETSc error reported by all, an error in code every
rank runs alike) or a rank's own work after the last collective operation
before the point (its part of a checkpoint, rank 0's history flush). Then
every rank learns why (the exception of the lowest rank that failed) and the
run ends on all of them alike: history written with its status, checkpoint
kept, exit code of the status.

What cannot be handled: a rank that raised before a collective operation
that the others then enter (a PETSc assembly or solve, the reductions of the
probes) leaves them waiting in it for ever, and there is no way to reach
them there. The rank that raised waits `GRACE` seconds at the agreement
point; when the others have not come, it writes the history itself (every
rank holds the records) and calls MPI_Abort (`Run.abort_alone`).

Stop signals: SIGINT (Ctrl-C) and SIGTERM (Slurm at the time limit or on
scancel; mpiexec passes both on to every rank) ask the run to stop after the
step in progress, which is then checkpointed; a second signal stops it at
once (KeyboardInterrupt), from the last checkpoint.
"""

from __future__ import annotations

import signal
import threading
import time
from dataclasses import dataclass

import numpy as np
from mpi4py import MPI

GO, SIGNALLED, INTERRUPTED, FAILED = 0, 1, 2, 3  # ordered: the worst of the ranks decides
GRACE = 60.0  # [s] the wait of a rank that raised for the others at the agreement point
POLL = 0.01  # [s]


@dataclass(frozen=True)
class Report:
    """One rank's state at an agreement point: `kind` and, unless GO, why
    (the exception as `Type: message` with its traceback, or the signal's name)."""

    rank: int
    kind: int
    text: str = ""
    traceback: str = ""


class Alone(Exception):
    """The other ranks did not reach the agreement point within GRACE: they are
    waiting in a collective operation this rank left."""


class Agreement:
    """The agreement points of one run, on a communicator of their own so that
    they cannot be confused with the collective operations of the solver."""

    def __init__(self, comm):
        self.size, self.rank = comm.size, comm.rank
        self.comm = comm.Dup() if comm.size > 1 else None  # collective: every rank creates it

    def __call__(self, report: Report) -> list[Report] | None:
        """Every rank's report when one of them is not GO, else None (all go on).

        A rank that raised waits at most GRACE seconds and raises `Alone` when
        the others do not come. A blocking and a non-blocking collective do not
        match each other, so every rank takes the non-blocking one.
        """
        if self.comm is None:
            return None if report.kind == GO else [report]
        mine = np.array([report.kind], dtype=np.int32)
        worst = np.empty_like(mine)
        request = self.comm.Iallreduce(mine, worst, op=MPI.MAX)
        if report.kind >= INTERRUPTED:
            deadline = time.monotonic() + GRACE
            while not request.Test():
                if time.monotonic() > deadline:
                    raise Alone
                time.sleep(POLL)
        else:
            request.Wait()
        if worst[0] == GO:
            return None
        return self.comm.allgather(report)

    def free(self):
        if self.comm is not None:
            self.comm.Free()
            self.comm = None


class StopSignals:
    """SIGINT and SIGTERM, while a run is going: the first sets `name` (the run stops
    at its next step boundary), the second raises KeyboardInterrupt (stop now).

    Installed only in the main thread, where Python delivers signals; elsewhere
    Ctrl-C raises KeyboardInterrupt as usual and SIGTERM ends the process.
    """

    SIGNALS = (signal.SIGINT, signal.SIGTERM)

    def __init__(self):
        self.name: str | None = None
        self._previous = {}

    def __enter__(self):
        if threading.current_thread() is threading.main_thread():
            for s in self.SIGNALS:
                self._previous[s] = signal.signal(s, self._received)
        return self

    def __exit__(self, *exc):
        for s, handler in self._previous.items():
            # None: a handler not installed from Python, which cannot be put back
            signal.signal(s, signal.SIG_DFL if handler is None else handler)
        self._previous.clear()

    def _received(self, signum, frame):
        if self.name is not None:
            raise KeyboardInterrupt
        self.name = signal.Signals(signum).name


def exit_code(signal_name: str) -> int:
    """128 + the signal's number, as a shell reports a process ended by it."""
    return 128 + signal.Signals[signal_name].value
