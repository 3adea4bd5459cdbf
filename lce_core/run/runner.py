"""Run one case: the load-step loop, progress, history, checkpoints and fields.

Step sizes come from `lce_core.solve.stepping.StepController`. A run that
cannot continue ends cleanly: the history so far is written with status
`diverged at φ = ...` (or `collapsed`, `failed`) and the exit code says so.
A run asked to stop at an instability (`numerics.stop_at`) ends with status
`unstable at φ = ...` naming it, exit code 0. These ends are `Outcome`
values; an exception is an error of the run, recorded as `failed`, and a
stop signal (SIGINT, SIGTERM) ends it after the step in progress as
`interrupted`; both keep the checkpoint for `--resume`. On more than one
rank, the ranks end together (`lce_core.run.together`).
"""

from __future__ import annotations

import os
import sys
import time
import traceback
from dataclasses import dataclass
from pathlib import Path

import numpy as np
from mpi4py import MPI

from lce_core.cases.visibility import seeds_vector, shape_amplitudes
from lce_core.run import checkpoint
from lce_core.run.fields import FieldWriter
from lce_core.run.history import history_dataset, write_history
from lce_core.run.log import RunLog, setup_console
from lce_core.run.together import FAILED, GO, INTERRUPTED, SIGNALLED, Agreement, Alone, Report, StopSignals, exit_code
from lce_core.solve.solver import LCESolver
from lce_core.solve.stepping import StepController, StepFloor
from lce_core.stability import StabilityMonitor, fill_mode_functions, mode_functions
from lce_core.stability.seeds import eigenvector_offset

EXIT_OK, EXIT_FAILED, EXIT_BAD_INPUT, EXIT_DIVERGED, EXIT_COLLAPSED = 0, 1, 2, 3, 4
EXIT_SIGINT, EXIT_SIGTERM = exit_code("SIGINT"), exit_code("SIGTERM")  # interrupted: 128 + the signal


@dataclass(frozen=True)
class Outcome:
    """How a run ends: the status its history records and the exit code of `lce run`.

    `resumable`: the checkpoint stays for `--resume`; a failure keeps it (e.g. out
    of memory: the run can continue once the cause is fixed), and so does an
    interruption; every other end removes it, as there is nothing left to resume.
    """

    status: str
    code: int = EXIT_OK
    resumable: bool = False


COMPLETED = Outcome("completed")


class _End(Exception):
    """The run ends with `outcome`, raised on every rank at the same agreement point;
    `checkpoint`: the state is a step's end, to be checkpointed first (a stop signal)."""

    def __init__(self, outcome: Outcome, checkpoint: bool = False):
        super().__init__(outcome.status)
        self.outcome, self.checkpoint = outcome, checkpoint


def run_case(
    case, out_dir: str | Path, comm=MPI.COMM_WORLD, write_fields=None, flush_every=20, resume=False
) -> tuple[int, str]:
    """Run `case`, writing DIR/history.nc, DIR/run.log and the fields; returns (exit code, status).

    With `resume`, a run that finds DIR/checkpoint continues from it (see
    `lce_core.run.checkpoint`); without one it starts from the beginning.
    """
    outcome = Run(case, out_dir, comm, write_fields, flush_every, resume).execute()
    return outcome.code, outcome.status


class Run:
    """One run of a case, in phases: `set_up`, `start` (the fields, the stability
    monitor, and `resume` or the record of the initial state), `step` until an
    `Outcome`, each step's `record` and `save`, and `finish`.

    Each phase runs through `together`, which ends the run on every rank when
    one of them raised or received a stop signal (`lce_core.run.together`).
    """

    def __init__(self, case, out_dir, comm=MPI.COMM_WORLD, write_fields=None, flush_every=20, resume=False):
        self.case = case
        self.out = Path(out_dir)
        self.comm = comm
        self.write_fields = case.output["fields"] if write_fields is None else write_fields
        self.flush_every = flush_every
        self.resuming = resume
        self.steps = 0  # accepted load steps
        self.records = []
        self.saved = None  # this rank's checkpoint payload when resuming
        self.checkpoint_step = None  # the step of the last checkpoint written or resumed from
        self.settled = True  # the state is that of an accepted step (not one in progress)
        self.solver = None
        self.fields = None
        self.mode = None  # the critical eigenvector's functions written with the fields
        self.stability = None
        self.variables, self.profiles = {}, {}

    def execute(self) -> Outcome:
        """All phases; the outcome of the run."""
        with StopSignals() as self.signals:
            self.agreement = Agreement(self.comm)
            try:
                outcome = self.set_up()
                if outcome is None:
                    outcome = self.finish(self.go())
            finally:
                self.agreement.free()
        return outcome

    def go(self) -> Outcome:
        """From the start to the outcome that ends the steps."""
        try:
            self.together(self.start)
            return self.loop()
        except _End as end:
            if end.checkpoint and self.checkpoint_step != self.steps:
                try:
                    self.together(self.save_checkpoint)
                except _End as failed:  # the one before stays
                    self.log(f"no checkpoint of step {self.steps}: {failed.outcome.status}")
            return end.outcome
        except (Exception, KeyboardInterrupt) as exc:  # noqa: BLE001 - raised outside the agreement points
            report = self.report_of(exc)
            if self.comm.size > 1:
                self.abort_alone(report)  # the other ranks are anywhere: no way to end together
            outcome = self.ended([report])[0]
            return outcome

    # ending together

    def report_of(self, exc: BaseException) -> Report:
        """This rank's report of an exception that it is handling."""
        if isinstance(exc, KeyboardInterrupt):
            return Report(self.comm.rank, INTERRUPTED, self.signals.name or "SIGINT", traceback.format_exc())
        return Report(self.comm.rank, FAILED, f"{type(exc).__name__}: {exc}", traceback.format_exc())

    def together(self, action, *args, boundary=False):
        """`action(*args)` on this rank, then an agreement point: `_End` on every rank when
        it raised on any of them; at a step's `boundary` also when a stop signal came.
        The value of `action` otherwise."""
        report, result = Report(self.comm.rank, GO), None
        try:
            result = action(*args)
        except (Exception, KeyboardInterrupt) as exc:  # noqa: BLE001 - every rank has to learn of it
            report = self.report_of(exc)
        else:
            if boundary and self.signals.name:
                report = Report(self.comm.rank, SIGNALLED, self.signals.name)
        try:
            reports = self.agreement(report)
        except Alone:
            self.abort_alone(report)
        if reports is not None:
            raise _End(*self.ended(reports))
        return result

    def ended(self, reports: list[Report], log=True) -> tuple[Outcome, bool]:
        """The outcome the ranks' reports at an agreement point give (the worst kind, from its
        lowest rank), logged; and whether the state is to be checkpointed first."""
        worst = max(r.kind for r in reports)
        ranks = [r.rank for r in reports if r.kind == worst]
        first = next(r for r in reports if r.rank == ranks[0])
        if worst == FAILED:
            status = f"failed: {first.text}"
            if len(ranks) < self.comm.size:  # on some ranks only: which
                status += f" (rank{'s' if len(ranks) > 1 else ''} {', '.join(map(str, ranks))} of {self.comm.size})"
            outcome = Outcome(status, EXIT_FAILED, resumable=True)
        else:
            outcome = Outcome(f"interrupted {self.where()} ({first.text})", exit_code(first.text), resumable=True)
        if log:
            self.log(f"run ended: {outcome.status}")
            if first.traceback:
                self.log.file_only(first.traceback)  # the cause, for run.log
        return outcome, worst == SIGNALLED

    def where(self) -> str:
        """`at φ = … V, step N`: the last step recorded."""
        if self.solver is None or not self.records:
            return "before the first step"
        load = self.solver.setup.load_value(self.records[-1]["time"])
        return f"at {_load_label(self.solver, load)}, step {len(self.records) - 1}"

    def abort_alone(self, report: Report):
        """This rank raised where the others cannot follow it (they wait in a collective
        operation it left, `lce_core.run.together`): it writes the history with its
        status and ends the run on every rank with MPI_Abort."""
        outcome, _ = self.ended([report], log=False)
        status = (
            f"{outcome.status}; the other ranks could not be reached (waiting in a collective operation): run aborted"
        )
        rank = self.comm.rank
        print(f"rank {rank}: {status}\n{report.traceback}", file=sys.stderr, flush=True)
        self.log(f"run ended: {status}")  # rank 0's console and run.log, if it is rank 0
        self.log.file_only(report.traceback)
        try:
            # every rank holds the records; its own .part file, should rank 0 be writing too
            write_history(self.out / "history.nc", self.dataset(status), part=f".nc.rank{rank}.part")
            print(f"rank {rank}: history in {self.out / 'history.nc'}", file=sys.stderr, flush=True)
        except Exception as exc:  # noqa: BLE001 - aborting in any case
            print(f"rank {rank}: history not written: {type(exc).__name__}: {exc}", file=sys.stderr, flush=True)
        self.log.close()
        self.comm.Abort(outcome.code)
        # MPICH's MPI_Abort returns once the process manager has been told; nothing more
        # may run here (a second history, written by the code after the agreement point)
        os._exit(outcome.code)

    # set-up

    def set_up(self) -> Outcome | None:
        """Log, solver, checkpoint and step controller; the outcome of a run that cannot
        start (its history or checkpoint written as it requires), else None."""
        case, comm, out = self.case, self.comm, self.out
        if comm.rank == 0:
            out.mkdir(parents=True, exist_ok=True)
        comm.barrier()
        setup_console(comm)
        self.log = RunLog(comm, out / "run.log", append=self.resuming)
        self.wall0 = time.perf_counter()
        self.log(f"case {case.case} ({case.preset}) from {case.source or '<dict>'} on {comm.size} rank(s)")
        try:
            self.solver = solver = self.together(
                lambda: LCESolver(case, comm=comm, log=self.log, eigen_offset=eigenvector_offset(case, comm))
            )
        except _End as end:  # a run that cannot start is recorded too
            outcome = Outcome(end.outcome.status, end.outcome.code)
            if comm.rank == 0:
                write_history(out / "history.nc", history_dataset([], case, outcome.status))
            self.log.close()
            return outcome
        self.log(
            f"setup {solver.setup_time:.1f} s (forms compiled/loaded in {solver.compile_time:.1f} s), "
            f"{solver.dofs} dofs, {solver.viscous.nb} Maxwell branches"
        )
        try:
            self.saved = checkpoint.read(out, comm, case) if self.resuming else None
        except checkpoint.CheckpointError as exc:  # leave the checkpoint and the history as they are
            self.log(f"cannot resume: {exc}")
            self.log.close()
            return Outcome(f"cannot resume: {exc}", EXIT_BAD_INPUT)
        num = case.numerics
        self.dt_nom = dt_nom = case.duration / case.loading["steps"]
        # without error control the nominal steps are the longest (the published scripts' steps)
        growth = num["step_growth_limit"] if num["step_tolerance"] > 0 else 1.0
        self.control = StepController(
            case.duration, dt_nom, num["max_cuts"], num["grow_after"], num["step_tolerance"], dt_nom * growth
        )
        self.variables, self.profiles = solver.setup.history_variables(), solver.setup.history_profiles()
        self.last_checkpoint = time.perf_counter()
        return None

    def start(self):
        """The field writers, the stability monitor, and the resumed or initial state."""
        if self.write_fields:
            self.open_fields()
        self.start_monitor()
        if self.saved:
            self.resume()
        else:
            self.records.append(_history_row(self.solver, 0, 0, 0.0, self.wall0, self.stability))

    def open_fields(self):
        saved = self.saved
        # the critical eigenvector is written with the fields once it is known (zero before)
        self.mode = {} if self.case.numerics["stability"] == "off" else mode_functions(self.solver)
        # a resumed run writes its fields as a series of their own, after the first one's
        name = f"fields-from-step{saved['loop']['step']}" if saved else "fields"
        output = self.case.output
        self.fields = FieldWriter(self.solver, self.out, output["field_format"], extra=self.mode, name=name)
        if not saved:
            self.fields.write(0.0)
        elif saved["snapshots"] is not None and self.fields.snapshots is not None:
            self.fields.snapshots = saved["snapshots"]  # figure panels keep the steps before the kill

    def start_monitor(self):
        num = self.case.numerics
        if num["stability"] == "off":
            return
        self.stability = StabilityMonitor(self.solver, num, self.dt_nom, self.log)
        self.variables.update(self.stability.history_variables())
        self.profiles.update(self.stability.history_profiles())

    def resume(self):
        """Continue from the checkpoint read in `set_up`."""
        solver, saved = self.solver, self.saved
        solver.restore_state(saved["solver"])
        solver.setup.restore_checkpoint(saved["setup"])
        self.steps = self.checkpoint_step = saved["loop"]["step"]
        self.control.restore_checkpoint(saved["controller"])
        self.wall0 = time.perf_counter() - saved["loop"]["elapsed"]
        self.records = saved["records"]
        if self.stability:
            self.stability.restore_checkpoint(saved["stability"])
            if self.fields and self.stability.critical is not None:
                fill_mode_functions(solver, self.stability.critical.vector, self.mode)
        self.log(f"resumed from the checkpoint of step {self.steps} (t = {solver.t:.6g} s)")

    # the load steps

    def loop(self) -> Outcome:
        while not self.control.finished(self.solver.t):
            outcome = self.together(self.step)
            if outcome is not None:
                self.log(f"run ended: {outcome.status}")
                return outcome
            self.together(self.save, boundary=True)
        return COMPLETED

    def step(self) -> Outcome | None:
        """One load step: converge it, assess its stability, record it, check whether
        the run ends there; the outcome that ends it, or None."""
        solver, control, stability = self.solver, self.control, self.stability
        self.settled = False
        dt = control.proposal(solver.t)
        if stability:
            stability.before_step()
        taken = self.converge(dt)
        if taken is None:
            self.settled = True  # the failed attempts were rolled back
            return diverged(solver, stability, self.dt_nom)
        its, cuts, dt = taken
        self.steps += 1
        control.accepted(solver.t, dt, its, cuts, solver.prediction_error)
        if stability:
            had_critical = stability.critical is not None
            stability.after_step()
            control.limit_growth(stability.fastest_growth, self.case.numerics["growth_step_fraction"])
            if self.fields and stability.critical is not None and not had_critical:
                fill_mode_functions(solver, stability.critical.vector, self.mode)
        self.settled = True
        self.record(its, cuts, dt)
        return self.check()

    def converge(self, dt: float) -> tuple[int, int, float] | None:
        """Take a step of `dt`, halved while Newton fails and shortened while the error
        estimate exceeds the tolerance; (Newton iterations, halvings, dt) of the
        accepted step, or None once the step controller has no shorter step to offer."""
        solver, control = self.solver, self.control
        cuts = 0
        before = solver.save_state() if control.error_control else None
        while True:
            its = solver.try_step(dt)
            if its is None:
                cuts += 1
                try:
                    dt_next = control.failed(solver.t, dt)
                except StepFloor:
                    return None
                self.log(f"  step {self.steps + 1}: {solver.last_failure}; halving dt to {dt_next:.3e} s")
                dt = dt_next
                continue
            shorter = control.too_inaccurate(solver.t - dt, dt, solver.prediction_error)
            if shorter is None:
                return its, cuts, dt
            self.log(
                f"  step {self.steps + 1}: error estimate {solver.prediction_error:.2e} > "
                f"numerics.step_tolerance; redoing it with dt = {shorter:.3e} s"
            )
            solver.restore_state(before)
            dt = shorter

    def record(self, its: int, cuts: int, dt: float):
        """The step's history row and its progress line."""
        solver = self.solver
        self.records.append(_history_row(solver, its, cuts, dt, self.wall0, self.stability))
        elapsed = time.perf_counter() - self.wall0
        frac = solver.t / self.case.duration
        eta = (elapsed - solver.setup_time) * (1.0 - frac) / max(frac, 1e-12)
        pr = self.records[-1]
        self.log(
            f"step {self.steps:4d}  t = {solver.t:9.4g} s  {_load_label(solver, solver.load.value):>16s}  "
            f"Newton {its:2d}  λ1 = {pr['lambda1']:.4f}  θ = {pr['theta']:7.2f}°  ETA {eta:6.1f} s"
        )

    def check(self) -> Outcome | None:
        """The end the step has reached, if any."""
        # a located instability came first in load: it names the end even if a cell
        # also localised or collapsed in this step; a collapse is a localisation
        # carried further, so with both rules on the localisation names the step
        solver, num = self.solver, self.case.numerics
        if self.stability:
            outcome = _stop_at(solver, self.stability)
            if outcome is not None:
                return outcome
        if num["stop_at"] == "visible":
            outcome = _visible(solver, self.case, self.records[-1]["midline_deflection"])
            if outcome is not None:
                return outcome
        outcome = _localised(solver, num["localisation_ratio"], self.records[-1]["min_localisation_ratio"])
        if outcome is not None:
            return outcome
        return _collapsed(solver, num["collapse_jacobian"])

    def save(self):
        """The fields, the checkpoint and the history where they are due."""
        output = self.case.output
        if self.fields and (self.steps % output["field_every"] == 0):
            self.fields.write(self.solver.t)
        due = (output["checkpoint_every"] and self.steps % output["checkpoint_every"] == 0) or (
            output["checkpoint_seconds"] and time.perf_counter() - self.last_checkpoint > output["checkpoint_seconds"]
        )
        if self.comm.bcast(bool(due), root=0):  # rank 0's clock decides for all
            self.save_checkpoint()
            self.last_checkpoint = time.perf_counter()
        # last, as it is rank 0's alone: should it fail (a full disk), the agreement point
        # that follows is the next place the other ranks wait
        if self.steps % self.flush_every == 0:
            self.flush("running")

    def dataset(self, status: str):
        meta = _meta(self.solver, self.wall0) if self.solver else {}
        if self.stability:
            meta.update(self.stability.attributes())
        return history_dataset(
            self.records, self.case, status, extra_meta=meta, variables=self.variables, profiles=self.profiles
        )

    def flush(self, status: str):
        if self.comm.rank == 0:
            write_history(self.out / "history.nc", self.dataset(status))

    def save_checkpoint(self):
        solver = self.solver
        payload = {
            "solver": solver.save_state(),
            "setup": solver.setup.checkpoint_state(),
            "loop": {"step": self.steps, "elapsed": time.perf_counter() - self.wall0},
            "controller": self.control.checkpoint_state(),
            "records": self.records,
            "stability": self.stability.checkpoint_state() if self.stability else None,
            "snapshots": self.fields.snapshots if self.fields else None,
        }
        checkpoint.write(self.out, self.comm, payload, self.steps, solver.t, self.case)
        self.checkpoint_step = self.steps

    # the end

    def write_end(self, status: str):
        if self.fields:
            if self.settled:  # not the iterate of a step cut short
                self.fields.write(self.solver.t)
            self.fields.close()
            self.fields.write_snapshots(self.out / "snapshots.nc")
        self.flush(status)

    def finish(self, outcome: Outcome) -> Outcome:
        """Final fields and history with the run's status; the checkpoint removed unless
        resumable. The outcome, failed if the history could not be written."""
        try:
            self.together(self.write_end, outcome.status)
        except _End as end:
            self.log(f"the history of the run's end not written: {end.outcome.status}")
            outcome = Outcome(outcome.status, EXIT_FAILED, resumable=True)
        if not outcome.resumable:
            checkpoint.remove(self.out, self.comm)
        else:
            step = checkpoint.step_of(self.out) if self.comm.rank == 0 else None
            if step is not None:
                self.log(f"checkpoint of step {step} kept in {self.out / checkpoint.NAME}: --resume continues from it")
        self.comm.barrier()  # every rank's caller finds the history written
        self.log(
            f"{outcome.status}; {self.steps} steps in {time.perf_counter() - self.wall0:.1f} s wall; "
            f"history in {self.out / 'history.nc'}"
        )
        self.log.close()
        return outcome


def _load_label(solver, value):
    if solver.setup.electric:
        return f"φ = {value * solver.scales.potential:.1f} V"
    return f"λ = {value:.4f}"


RECENT_STEPS = 2  # nominal steps before a divergence within which a named instability explains it


def diverged(solver, stability=None, dt_nom=0.0) -> Outcome:
    """Newton failed at the smallest step. When the stability analysis named an
    instability within the last `RECENT_STEPS` nominal steps, the status says so:
    that is most likely why no nearby equilibrium was found."""
    now = solver.setup.load_value(solver.t)
    text = f"diverged at {_load_label(solver, now)} (t = {solver.t:.4g} s): {solver.last_failure}"
    reach = RECENT_STEPS * abs(solver.setup.load_value(solver.t + dt_nom) - now)
    recent = [e for e in (stability.events if stability else []) if abs(now - e.load) <= reach]
    if recent:
        text += f"; {_event_text(solver, recent[-1])} named by the stability analysis just before"
    return Outcome(text, EXIT_DIVERGED)


def _stop_at(solver, stability) -> Outcome | None:
    """End the run at the instability `numerics.stop_at` names, once located."""
    e = stability.stop_event
    if e is None:
        return None
    return Outcome(
        f"unstable at {_load_label(solver, e.load)} (numerics.stop_at = {stability.stop_at}): "
        f"{_event_text(solver, e, load=False)}; step ended at {_load_label(solver, solver.setup.load_value(solver.t))}"
    )


# stop_at = visible ends a run at this multiple of δ: a seed that delays the buckle is compared
# (lce_core.analysis.aggregate, superposition) with its perfect run's path past δ
VISIBLE_STOP = 2.0


def _visible(solver, case, deflection) -> Outcome | None:
    """End the run once a buckling mode is well visible: its mid-line amplitude (the projection
    of `deflection` [m] on the clamped-clamped shapes plus a geometric seed's, as in the
    observed_visible_kV threshold) has reached VISIBLE_STOP δ Ly, δ =
    output.visibility_amplitude (numerics.stop_at = visible)."""
    seeded = seeds_vector({"imperfection": case.imperfection}) * case.Ly
    amps = np.abs(shape_amplitudes(solver.setup.midline_x(), np.asarray(deflection)[None, :], seeded)[0]) / case.Ly
    k = int(np.argmax(amps))
    delta = case.output["visibility_amplitude"]
    if amps[k] < VISIBLE_STOP * delta:
        return None
    return Outcome(
        f"visible at {_load_label(solver, solver.setup.load_value(solver.t))} (numerics.stop_at = visible): "
        f"mode {k + 1}, mid-line amplitude {amps[k]:.3g} Ly ≥ {VISIBLE_STOP:g} δ = {VISIBLE_STOP * delta:g} Ly"
    )


def _event_text(solver, e, load=True):
    """`buckling mode 1 [at φ = … V], eigenvalue …, largest amplitude near (x, y) = (…) mm`."""
    mode = f" mode {e.mode}" if e.mode else ""
    at = f" at {_load_label(solver, e.load)}" if load else ""
    x, y = np.asarray(e.location, dtype=float) * solver.scales.length * 1e3
    return f"{e.instability}{mode}{at}, eigenvalue {e.eigenvalue:.3e}, largest amplitude near (x, y) = ({x:.4f}, {y:.4f}) mm"


def _localised(solver, rho_min, rho_recorded) -> Outcome | None:
    """End the run once the deformation inside a cell has localised to the mesh scale.

    Such a pattern can set in at a load that does not move with the mesh and
    then sharpen on the cell size, where no finite-element solution follows it
    (the three-field buckling bilayer: det F at one point of the compressed top
    surface near a clamp falls from 0.92 to 0.50 between 4665 and 4785 V, J̃
    0.994 there, on 100×10 and 150×15 alike, while the tangent stays positive
    definite, as a crease nucleates without a linear precursor). Its load is
    the end of what the run can tell.
    """
    if rho_min <= 0.0 or rho_recorded >= rho_min:  # the step's record holds ρ: the place only when needed
        return None
    rho, where, boundary = solver.localisation()
    if rho < rho_min:
        x, y = np.asarray(where) * solver.scales.length * 1e3
        cell = "a boundary cell" if boundary else "an interior cell"
        return Outcome(
            f"unstable at {_load_label(solver, solver.setup.load_value(solver.t))} "
            f"(numerics.localisation_ratio = {rho_min:g}): localisation, det F = {rho:.4g} × its cell's mean "
            f"in {cell} near (x, y) = ({x:.4f}, {y:.4f}) mm"
        )
    return None


def _collapsed(solver, j_min) -> Outcome | None:
    """End the run once a cell has lost most of its volume (see LCESolver.min_jacobian)."""
    if j_min <= 0.0:
        return None
    J, where, Jt = solver.observe.min_jacobian(volume_ratio=True)
    if J < j_min:
        x, y = np.asarray(where) * solver.scales.length * 1e3
        # three-field: J̃ there tells a cell that lost its volume from a mode of det F inside it
        there = "" if np.isnan(Jt) else f", J̃ = {Jt:.3f} there"
        return Outcome(
            f"collapsed at {_load_label(solver, solver.setup.load_value(solver.t))} "
            f"(t = {solver.t:.4g} s): J = {J:.3f} < numerics.collapse_jacobian = {j_min:g} "
            f"near (x, y) = ({x:.4f}, {y:.4f}) mm{there}",
            EXIT_COLLAPSED,
        )
    return None


def _history_row(solver, its, cuts, dt, wall0, stability=None):
    sc = solver.scales
    rec = {
        "time": solver.t,
        "newton_iterations": its,
        "newton_residual": solver.last_residual,
        "step_cuts": cuts,
        "dt": dt,
        "prediction_error": solver.prediction_error,
        "wall_time": time.perf_counter() - wall0,
        "fv_det_drift": solver.viscous.max_det_drift(),
        "min_jacobian": solver.min_jacobian()[0],
        "min_localisation_ratio": solver.localisation()[0],
    }
    lv = solver.setup.load_value(solver.t)
    if solver.setup.electric:
        rec["phi"] = lv * sc.potential
        rec["phi_normalized"] = lv
    if solver.state.three_field:
        rec["min_volume_ratio"] = solver.min_volume_ratio()
    rec.update(solver.probes())
    rec.update(solver.integrals())
    rec.update(solver.setup.extra_history(solver))
    if stability:
        rec.update(stability.record())
    return rec


def _meta(solver, wall0):
    return {
        "setup_time_s": solver.setup_time,
        "compile_time_s": solver.compile_time,
        "wall_time_s": time.perf_counter() - wall0,
        "mpi_ranks": solver.comm.size,
        "dofs": solver.dofs,
        "scale_length_m": solver.scales.length,
        "scale_stress_Pa": solver.scales.stress,
        "scale_potential_V": solver.scales.potential,
    }
