"""Run one case: the load-step loop, progress, history, checkpoints and fields.

Step sizes come from `lce_core.stepping.StepController`. A run that cannot
continue ends cleanly: the history so far is written with status
`diverged at φ = ...` (or `collapsed`, `failed`) and the exit code says so.
A run asked to stop at an instability (`numerics.stop_at`) ends with status
`unstable at φ = ...` naming it, exit code 0.
"""

from __future__ import annotations

import sys
import time
import traceback
from pathlib import Path

import numpy as np
from mpi4py import MPI

from lce_core.run import checkpoint
from lce_core.run.fields import FieldWriter
from lce_core.run.history import Logger, history_dataset, write_history
from lce_core.solve.solver import LCESolver
from lce_core.solve.stepping import StepController, StepFloor
from lce_core.stability.analysis import StabilityMonitor, fill_mode_functions, mode_functions

EXIT_OK, EXIT_FAILED, EXIT_BAD_INPUT, EXIT_DIVERGED, EXIT_COLLAPSED = 0, 1, 2, 3, 4


def _load_label(solver, value):
    if solver.setup.electric:
        return f"φ = {value * solver.scales.potential:.1f} V"
    return f"λ = {value:.4f}"


def run_case(
    case, out_dir: str | Path, comm=MPI.COMM_WORLD, write_fields=None, flush_every=20, resume=False
) -> tuple[int, str]:
    """Run `case`, writing DIR/history.nc, DIR/run.log and the fields; returns (exit code, status).

    With `resume`, a run that finds DIR/checkpoint continues from it (see
    `lce_core.checkpoint`); without one it starts from the beginning.
    """
    out = Path(out_dir)
    if comm.rank == 0:
        out.mkdir(parents=True, exist_ok=True)
    comm.barrier()
    log = Logger(comm, out / "run.log", append=resume)
    wall0 = time.perf_counter()
    log(f"case {case.case} ({case.preset}) from {case.source or '<dict>'} on {comm.size} rank(s)")
    try:
        solver = LCESolver(case, comm=comm, log=log)
    except Exception as exc:  # noqa: BLE001 - a run that cannot start is recorded too
        status = f"failed: {type(exc).__name__}: {exc}"
        log(f"run ended before the first step: {status}")
        if comm.rank == 0:
            write_history(out / "history.nc", history_dataset([], case, status))
        log.close()
        return EXIT_FAILED, status
    log(
        f"setup {solver.setup_time:.1f} s (forms compiled/loaded in {solver.compile_time:.1f} s), "
        f"{solver.dofs} dofs, {solver.viscous.nb} Maxwell branches"
    )
    try:
        saved = checkpoint.read(out, comm, case) if resume else None
    except checkpoint.CheckpointError as exc:  # leave the checkpoint and the history as they are
        log(f"cannot resume: {exc}")
        log.close()
        return EXIT_BAD_INPUT, f"cannot resume: {exc}"
    num = case.numerics
    fields = None
    if case.output["fields"] if write_fields is None else write_fields:
        # the critical eigenvector is written with the fields once it is known (zero before)
        mode = {} if num["stability"] == "off" else mode_functions(solver)
        # a resumed run writes its fields as a series of their own, after the first one's
        name = f"fields-from-step{saved['loop']['step']}" if saved else "fields"
        fields = FieldWriter(solver, out, case.output["field_format"], extra=mode, name=name)
        if not saved:
            fields.write(0.0)
        elif saved["snapshots"] is not None and fields.snapshots is not None:
            fields.snapshots = saved["snapshots"]  # figure panels keep the steps before the kill
    T = case.duration
    dt_nom = T / case.loading["steps"]
    # without error control the nominal steps are the longest (the published scripts' steps)
    growth = num["step_growth_limit"] if num["step_tolerance"] > 0 else 1.0
    control = StepController(T, dt_nom, num["max_cuts"], num["grow_after"], num["step_tolerance"], dt_nom * growth)
    records = []
    stability = None
    status, code = "completed", EXIT_OK
    step = 0

    variables, profiles = solver.setup.history_variables(), solver.setup.history_profiles()

    def flush(st):
        meta = _meta(solver, wall0)
        if stability:
            meta.update(stability.attributes())
        if comm.rank == 0:
            ds = history_dataset(records, case, st, extra_meta=meta, variables=variables, profiles=profiles)
            write_history(out / "history.nc", ds)

    def save_checkpoint():
        payload = {
            "solver": solver.save_state(),
            "setup": solver.setup.checkpoint_state(),
            "loop": {"step": step, "elapsed": time.perf_counter() - wall0},
            "controller": control.checkpoint_state(),
            "records": records,
            "stability": stability.checkpoint_state() if stability else None,
            "snapshots": fields.snapshots if fields else None,
        }
        checkpoint.write(out, comm, payload, step, solver.t, case)

    out_ = case.output
    last_checkpoint = time.perf_counter()
    ended = True
    try:
        if num["stability"] != "off":
            stability = StabilityMonitor(solver, num, dt_nom, log)
            variables.update(stability.history_variables())
            profiles.update(stability.history_profiles())
        if saved:
            solver.restore_state(saved["solver"])
            solver.setup.restore_checkpoint(saved["setup"])
            step = saved["loop"]["step"]
            control.restore_checkpoint(saved["controller"])
            wall0 = time.perf_counter() - saved["loop"]["elapsed"]
            records = saved["records"]
            if stability:
                stability.restore_checkpoint(saved["stability"])
                if fields and stability.critical is not None:
                    fill_mode_functions(solver, stability.critical.vector, mode)
            log(f"resumed from the checkpoint of step {step} (t = {solver.t:.6g} s)")
        else:
            records.append(_record(solver, 0, 0, 0.0, wall0, stability))
        while not control.finished(solver.t):
            dt_try = control.proposal(solver.t)
            cuts = 0
            if stability:
                stability.before_step()
            before = solver.save_state() if control.error_control else None
            while True:
                its = solver.try_step(dt_try)
                if its is None:
                    cuts += 1
                    try:
                        dt_next = control.failed(solver.t, dt_try)
                    except StepFloor:
                        raise _Diverged(solver, stability, dt_nom) from None
                    log(f"  step {step + 1}: {solver.last_failure}; halving dt to {dt_next:.3e} s")
                    dt_try = dt_next
                    continue
                shorter = control.too_inaccurate(solver.t - dt_try, dt_try, solver.prediction_error)
                if shorter is None:
                    break
                log(
                    f"  step {step + 1}: error estimate {solver.prediction_error:.2e} > "
                    f"numerics.step_tolerance; redoing it with dt = {shorter:.3e} s"
                )
                solver.restore_state(before)
                dt_try = shorter
            step += 1
            control.accepted(solver.t, dt_try, its, cuts, solver.prediction_error)
            if stability:
                had_critical = stability.critical is not None
                stability.after_step()
                if fields and stability.critical is not None and not had_critical:
                    fill_mode_functions(solver, stability.critical.vector, mode)
            records.append(_record(solver, its, cuts, dt_try, wall0, stability))
            elapsed = time.perf_counter() - wall0
            frac = solver.t / T
            eta = (elapsed - solver.setup_time) * (1.0 - frac) / max(frac, 1e-12)
            pr = records[-1]
            log(
                f"step {step:4d}  t = {solver.t:9.4g} s  {_load_label(solver, solver.load.value):>16s}  "
                f"Newton {its:2d}  λ1 = {pr['lambda1']:.4f}  θ = {pr['theta']:7.2f}°  ETA {eta:6.1f} s"
            )
            # a located instability came first in load: it names the end even if a cell
            # also localised or collapsed in this step; a collapse is a localisation
            # carried further, so with both rules on the localisation names the step
            if stability:
                _check_stop(solver, stability)
            _check_localisation(solver, num["localisation_ratio"], records[-1]["min_localisation_ratio"])
            _check_collapse(solver, num["collapse_jacobian"])
            if fields and (step % case.output["field_every"] == 0):
                fields.write(solver.t)
            if step % flush_every == 0:
                flush("running")
            due = (out_["checkpoint_every"] and step % out_["checkpoint_every"] == 0) or (
                out_["checkpoint_seconds"] and time.perf_counter() - last_checkpoint > out_["checkpoint_seconds"]
            )
            if comm.bcast(bool(due), root=0):  # rank 0's clock decides for all
                save_checkpoint()
                last_checkpoint = time.perf_counter()
    except _Diverged as exc:
        status, code = str(exc), EXIT_DIVERGED
        log(f"run ended: {status}")
    except _Collapsed as exc:
        status, code = str(exc), EXIT_COLLAPSED
        log(f"run ended: {status}")
    except _Unstable as exc:
        status = str(exc)
        log(f"run ended: {status}")
    except Exception as exc:  # noqa: BLE001 - any failure is recorded, history kept
        status, code = f"failed: {type(exc).__name__}: {exc}", EXIT_FAILED
        ended = False  # e.g. out of memory: the checkpoint lets it resume once fixed
        log(f"run ended: {status}")
        log.file_only(traceback.format_exc())  # the cause, for run.log
        if comm.size > 1:
            # An error on one rank would leave the others waiting in a collective;
            # the history flushed so far stays on disk.
            print(f"rank {comm.rank}: {status}", file=sys.stderr, flush=True)
            comm.Abort(EXIT_FAILED)
    finally:
        if fields:
            fields.write(solver.t)
            fields.close()
            fields.write_snapshots(out / "snapshots.nc")
        flush(status)
        if ended:
            checkpoint.remove(out, comm)  # the run has ended: nothing to resume
        log(f"{status}; {step} steps in {time.perf_counter() - wall0:.1f} s wall; history in {out / 'history.nc'}")
        log.close()
    return code, status


class _Diverged(Exception):
    """Newton failed at the smallest step. When the stability analysis named an
    instability within the last two nominal steps, the status says so: that is
    most likely why no nearby equilibrium was found."""

    RECENT_STEPS = 2

    def __init__(self, solver, stability=None, dt_nom=0.0):
        now = solver.setup.load_value(solver.t)
        text = f"diverged at {_load_label(solver, now)} (t = {solver.t:.4g} s): {solver.last_failure}"
        reach = self.RECENT_STEPS * abs(solver.setup.load_value(solver.t + dt_nom) - now)
        recent = [e for e in (stability.events if stability else []) if abs(now - e.load) <= reach]
        if recent:
            text += f"; {_event_text(solver, recent[-1])} named by the stability analysis just before"
        super().__init__(text)


class _Collapsed(Exception):
    pass


class _Unstable(Exception):
    pass


def _check_stop(solver, stability):
    """End the run at the instability `numerics.stop_at` names, once located."""
    e = stability.stop_event
    if e is None:
        return
    raise _Unstable(
        f"unstable at {_load_label(solver, e.load)} (numerics.stop_at = {stability.stop_at}): "
        f"{_event_text(solver, e, load=False)}; step ended at {_load_label(solver, solver.setup.load_value(solver.t))}"
    )


def _event_text(solver, e, load=True):
    """`buckling mode 1 [at φ = … V], eigenvalue …, largest amplitude near (x, y) = (…) mm`."""
    mode = f" mode {e.mode}" if e.mode else ""
    at = f" at {_load_label(solver, e.load)}" if load else ""
    x, y = np.asarray(e.location, dtype=float) * solver.scales.length * 1e3
    return f"{e.instability}{mode}{at}, eigenvalue {e.eigenvalue:.3e}, largest amplitude near (x, y) = ({x:.4f}, {y:.4f}) mm"


def _check_localisation(solver, rho_min, rho_recorded):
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
        return
    rho, where, boundary = solver.localisation()
    if rho < rho_min:
        x, y = np.asarray(where) * solver.scales.length * 1e3
        cell = "a boundary cell" if boundary else "an interior cell"
        raise _Unstable(
            f"unstable at {_load_label(solver, solver.setup.load_value(solver.t))} "
            f"(numerics.localisation_ratio = {rho_min:g}): localisation, det F = {rho:.4g} × its cell's mean "
            f"in {cell} near (x, y) = ({x:.4f}, {y:.4f}) mm"
        )


def _check_collapse(solver, j_min):
    """End the run once a cell has lost most of its volume (see LCESolver.min_jacobian)."""
    if j_min <= 0.0:
        return
    J, where, Jt = solver.observe.min_jacobian(volume_ratio=True)
    if J < j_min:
        x, y = np.asarray(where) * solver.scales.length * 1e3
        # three-field: J̃ there tells a cell that lost its volume from a mode of det F inside it
        there = "" if np.isnan(Jt) else f", J̃ = {Jt:.3f} there"
        raise _Collapsed(
            f"collapsed at {_load_label(solver, solver.setup.load_value(solver.t))} "
            f"(t = {solver.t:.4g} s): J = {J:.3f} < numerics.collapse_jacobian = {j_min:g} "
            f"near (x, y) = ({x:.4f}, {y:.4f}) mm{there}"
        )


def _record(solver, its, cuts, dt, wall0, stability=None):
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
