"""The progress of a run through Python `logging`, on the logger named `lce_core.run`.

Two handlers carry it: the console (standard output, rank 0 only, INFO and
above), installed once per process, and DIR/run.log (rank 0 only, every
level), attached for the duration of one run. Messages meant for run.log
alone (a traceback behind a one-line status) go out at DEBUG, below the
console's level.
"""

from __future__ import annotations

import logging
import sys
from pathlib import Path

NAME = "lce_core.run"
logger = logging.getLogger(NAME)
logger.addHandler(logging.NullHandler())  # ranks without a console stay silent

_FORMAT = logging.Formatter("%(message)s")


class _Stdout(logging.StreamHandler):
    """Writes to whatever `sys.stdout` is when a message comes, not the one at set-up:
    pytest and notebooks replace it between runs of one process."""

    def __init__(self):
        super().__init__(sys.stdout)

    @property
    def stream(self):
        return sys.stdout

    @stream.setter
    def stream(self, value):
        pass


def setup_console(comm) -> None:
    """Print the progress on rank 0's standard output; a second call changes nothing."""
    # this logger's handlers are its output: a root handler configured elsewhere
    # would print every line a second time, and on every rank
    logger.propagate = False
    if comm.rank != 0 or any(isinstance(h, _Stdout) for h in logger.handlers):
        return
    handler = _Stdout()
    handler.setLevel(logging.INFO)
    handler.setFormatter(_FORMAT)
    logger.addHandler(handler)
    logger.setLevel(logging.DEBUG)


class RunLog:
    """One run's log: `log(msg)` prints on rank 0 and appends to DIR/run.log.

    A callable, so that the solver and the stability monitor take it as their
    `log` argument.
    """

    def __init__(self, comm, path: Path | None, append=False):
        self.comm = comm
        self._file = None
        if path and comm.rank == 0:
            self._file = logging.FileHandler(path, mode="a" if append else "w", encoding="utf-8")
            self._file.setLevel(logging.DEBUG)
            self._file.setFormatter(_FORMAT)
            logger.addHandler(self._file)
            logger.setLevel(logging.DEBUG)

    def __call__(self, msg: str):
        logger.info(msg)

    def file_only(self, msg: str):
        """Append to run.log without printing (a traceback behind a one-line status)."""
        logger.debug(msg[:-1] if msg.endswith("\n") else msg)  # the handler ends the line

    def close(self):
        if self._file:
            logger.removeHandler(self._file)
            self._file.close()
            self._file = None
