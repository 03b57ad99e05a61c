"""``gsph``: run one case.

    gsph -gsph_case dam_break -gsph_mass consistent -gsph_output_dir out/db
    gsph -help

Options come from the PETSc options database only (see ``gsph -help``).
    gsph -gsph_restart out/db/particles_0042.h5     # continue a run

Exit status: 0 success, 2 bad input (one line naming the option, nothing
written), 3 the run diverged or a solver failed (the state that failed is
written to ``failed_<step>.h5``; earlier outputs are kept), or an internal
error (one line naming the rank and the exception), 128 + signal number
after SIGINT/SIGTERM (``checkpoint.h5`` written first).  Under mpiexec a
failure ends every rank (:mod:`solvers.ending`): cleanly when all ranks
fail alike, by ``MPI_Abort`` when one fails alone.
"""
from __future__ import annotations

import os
import sys


def main(argv: list[str] | None = None) -> int:
    argv = sys.argv if argv is None else argv
    import petsc4py
    petsc4py.init(argv)
    from petsc4py import PETSc

    import cases
    from gsph import options
    from solvers import ending

    cases.declare_all()
    db = PETSc.Options()
    if db.hasName("help") or db.hasName("h"):
        options.print_help()
        return 0
    ending.start()
    unknown: list[str] = []
    try:
        code = _run(argv, db, unknown)
        return code if code == 0 else ending.finish(code)
    except Exception as exc:      # noqa: BLE001 - a bug: one line, every rank ends
        return ending.internal_error(exc, db)
    finally:        # misspelled options, at the end of every run (-options_left style)
        for msg in unknown:
            print(f"gsph: warning: {msg}", file=_stderr())


def _run(argv, db, unknown: list[str]) -> int:
    from petsc4py import PETSc

    import cases

    from gsph import config, options, output, petsc_checks, restart
    from gsph.checks import NonFiniteState
    from gsph.mass import MassSolveError
    from gsph.pressure import PressureSolveError
    from gsph.simulation import RunInterrupted, Simulation, SimulationDiverged
    from solvers import limits
    from solvers.ending import report

    try:
        rdata = None
        if db.hasName("gsph_case") and db.getString("gsph_case").endswith(".py"):
            # a case file by its absolute path: a restart from elsewhere finds it
            db.setValue("gsph_case", os.path.abspath(db.getString("gsph_case")))
        rpath = options.get("gsph_restart")
        if rpath:
            rdata = restart.load(rpath)
            if db.hasName("gsph_case") and db.getString("gsph_case") not in (
                    rdata.case, rdata.options.get("gsph_case")):     # a case file's path
                raise options.OptionError(
                    f"-gsph_restart {rpath!r}: belongs to case {rdata.case!r}, "
                    f"not to -gsph_case {db.getString('gsph_case')!r}")
            restart.restore_options(rdata, db)
        used = restart.run_options(db)
        opts = options.read([k for k in options.table()
                             if not any(k.startswith(f"gsph_{c}_") for c in cases.CASES)])
        options.check_given(db)         # other cases' options too
        petsc_checks.check_types(db)    # before any KSP, PC or TS is built
        module, case = _case(db, opts)
        config.check_scales(case, opts)
        limits.check_cfl(opts, db)
        warning = limits.cfl_warning(opts, db)
        if warning is not None:
            print(f"gsph: warning: {warning}", file=_stderr())
        note = limits.mass_note(opts)
        if note is not None:
            print(f"gsph: note: {note}", file=_stderr())
        if opts["output_every"] > 0:        # given (the default -1: the case's)
            case.output_every = opts["output_every"]
            case.output_times = None
        if rdata is not None:
            restart.check_against(rdata, case, len(case.fluid_position))
        _check_end(db, case, rdata)
        out_dir = opts["output_dir"] or (rdata.directory if rdata is not None
                                         else os.path.join("out", case.name))
        created = not os.path.exists(out_dir)
        PETSc.COMM_WORLD.barrier()        # every rank looked before any creates
        prepare_dir(out_dir)
    except (options.OptionError, ValueError) as exc:
        report(f"gsph: error: {exc}")
        return 2
    rank = PETSc.COMM_WORLD.getRank()
    unknown.extend(options.unknown_options())
    for msg in unknown:
        print(f"gsph: warning: {msg}", file=_stderr())
    try:
        sim = Simulation(case, opts, output_dir=out_dir, restart_from=rdata,
                         options_used=used)
    except (MassSolveError, PressureSolveError, PETSc.Error, NonFiniteState) as exc:
        bad = isinstance(exc, PETSc.Error) and petsc_checks.is_bad_input(exc)
        text = petsc_checks.describe(exc) if isinstance(exc, PETSc.Error) else str(exc)
        if not bad:
            report(f"gsph: set-up failed: {text}")
            return 3
        report(f"gsph: error: a solver option: {text}")
        _remove_if_empty(out_dir, created, rank)
        return 2
    except (options.OptionError, ValueError) as exc:     # inconsistent set-up
        report(f"gsph: error: {exc}")
        _remove_if_empty(out_dir, created, rank)
        return 2
    if rank == 0:
        start = (f"restart from {rdata.path} (step {rdata.step}, t = {rdata.time:.6g} s)"
                 if rdata is not None else "")
        print(f"gsph: case {case.name}: {sim.n_fluid_global} fluid + {sim.n_wall} wall "
              f"particles, dx = {case.dx:.4g} m, h = {sim.cfg.h:.4g} m, mass "
              f"{opts['mass']}, shape {opts['shape']}, quadrature "
              f"{opts['quadrature']}, to t = {case.end_time:g} s"
              + (f"; {start}" if start else ""), flush=True)
    try:
        summary = sim.run()
    except RunInterrupted as exc:
        report(f"gsph: {exc} at step {exc.step}, t = {exc.time:.6g} s; checkpoint "
               f"{exc.path}; continue with: gsph -gsph_restart {exc.path}")
        return 128 + exc.signum
    except (SimulationDiverged, MassSolveError, PressureSolveError, PETSc.Error,
            NonFiniteState, OSError) as exc:
        return _stopped(exc, sim, out_dir)
    summary["output_dir"] = os.path.abspath(out_dir)
    summary["command"] = " ".join(["gsph"] + argv[1:])
    if rdata is not None:
        summary["restarted_from"] = os.path.abspath(rdata.path)
    if rank == 0:
        output.write_json(os.path.join(out_dir, "summary.json"), summary)
    if opts["png"]:
        sim.frames.write_png(os.path.join(out_dir, "last_frame.png"), summary["final_time"])
    if rank == 0:
        print(f"gsph: {summary['steps']} steps to t = {summary['final_time']:.6g} s "
              f"in {summary['wall_seconds']:.1f} s "
              f"({summary['particle_steps_per_second']:.3g} particle-steps/s)")
        print(f"gsph: results in {os.path.abspath(out_dir)} (particles.xdmf, "
              f"particles_*.h5, summary.json, last_frame.png)")
    sim.destroy()
    return 0


def _case(db, opts):
    """The case's module and set-up, the memory checked before the set-up
    allocates anything (after it for a case file that does not count its
    particles); the CFL limit after it, since a case may choose the scheme
    (options.paper_case_defaults)."""
    from petsc4py import PETSc

    import cases
    import numpy as np

    from gsph.case import CaseSetup, GeometryError
    from gsph.options import OptionError
    from solvers import limits

    module = cases.load(opts["case"])
    label = _size_options(db, module, opts)
    if module.particle_count is not None:
        limits.check_memory(module.particle_count(opts), opts, label, PETSc.COMM_WORLD,
                            getattr(module, "DIMENSION", 2))
    with np.errstate(all="ignore"):    # a meaningless c0: refused by the caller
        try:
            case = module.setup(opts)
        except GeometryError as exc:
            if not opts["case"].endswith(".py"):
                raise
            raise OptionError(f"-gsph_case {opts['case']!r}: {exc}") from None
        except (OptionError, ValueError):
            raise
        except Exception as exc:     # noqa: BLE001 - a case file's own error, one line
            if not opts["case"].endswith(".py"):
                raise
            raise OptionError(f"-gsph_case {opts['case']!r}: setup(opts) failed: "
                              f"{type(exc).__name__}: {' '.join(str(exc).split())}") from None
    if not isinstance(case, CaseSetup):
        raise OptionError(f"-gsph_case {opts['case']!r}: setup(opts) returned "
                          f"{type(case).__name__}, not a CaseSetup")
    if opts["viscosity"] >= 0:
        # the user's viscosity over any case's own: the built-in cases whose
        # references depend on it read it themselves, a case file need not
        case.mu = opts["viscosity"]
    if module.particle_count is None:
        limits.check_memory(len(case.fluid_position) + len(case.wall_position)
                            + len(case.fixed_position), opts, label, PETSc.COMM_WORLD,
                            case.dim)
    return module, case


def _stopped(exc, sim, out_dir: str) -> int:
    """The end of a run that failed after its start: diverged, a solver that
    failed (the failed state written by every rank) or a write that failed
    (a full disk, a directory gone); exit status 3."""
    from petsc4py import PETSc

    from gsph import petsc_checks
    from solvers.ending import report, together

    if isinstance(exc, OSError):
        written = [os.path.join(out_dir, name) for _, name, _ in sim.frames.list]
        last = next((f for f in reversed(written) if os.path.exists(f)), None)
        report(f"gsph: run stopped at step {sim.step_count}, t = {sim.time:.6g} s: "
               f"cannot write {exc.filename or 'the output'}: {exc.strerror or exc}; "
               f"the files written before are intact"
               + (f"; continue with: gsph -gsph_restart {last}" if last else ""))
        return 3
    step = getattr(exc, "step", sim.step_count)
    t = sim.ts.getTime() if sim.ts is not None else 0.0
    if isinstance(exc, PETSc.Error):        # a KSP or TS failing in the run
        exc = petsc_checks.describe(exc)
    report(f"gsph: run stopped at step {step}, t = {t:.6g} s: {exc}")
    together(3)         # the failed state's file is written by every rank
    path = os.path.join(out_dir, f"failed_{step:06d}.h5")
    try:
        sim.frames.write_state(path, failed=str(exc))
    except Exception as wexc:  # noqa: BLE001 - report and keep going
        path = f"(could not write the failed state: {wexc})"
    report(f"gsph: failed state: {path}; earlier outputs in {out_dir} are intact")
    return 3


def _remove_if_empty(out_dir: str, created: bool, rank: int) -> None:
    """Bad input leaves nothing behind: the output directory this run
    created goes again while empty (after every rank is done with it)."""
    from petsc4py import PETSc

    from solvers.ending import together
    together(2)         # every rank failed, or this one ends them all
    PETSc.COMM_WORLD.barrier()
    if rank == 0 and created and not os.listdir(out_dir):
        os.rmdir(out_dir)


class _Null:
    def write(self, *_):
        pass

    def flush(self):
        pass


def _stderr():
    """stderr on rank 0; the other ranks' messages (the same) are dropped."""
    from petsc4py import PETSc
    return sys.stderr if PETSc.COMM_WORLD.getRank() == 0 else _Null()


def _check_end(db, case, rdata) -> None:
    """-ts_max_time / -ts_max_steps (or the case's end) must lie after the
    start (t = 0, or the restart file's time and step)."""
    from gsph.options import OptionError
    t0 = rdata.time if rdata is not None else 0.0
    s0 = rdata.step if rdata is not None else 0
    where = f"the restart time {t0:.6g} s" if rdata is not None else "the start"
    if db.hasName("ts_max_time"):
        raw, t_end = _number(db, "ts_max_time", float, "a float")
        if not t_end > t0:
            raise OptionError(f"-ts_max_time {raw!r}: the final time must be after "
                              f"{where}")
    elif not case.end_time > t0:
        raise OptionError(f"the case's final time {case.end_time:g} s is not after "
                          f"{where}; give a later -ts_max_time")
    if db.hasName("ts_max_steps"):
        raw, n = _number(db, "ts_max_steps", int, "an integer")
        if not n > s0:
            raise OptionError(f"-ts_max_steps {raw!r}: must be larger than "
                              + (f"the restart step {s0} (it counts the steps of "
                                 f"the whole run)" if rdata is not None else "0"))


def _size_options(db, module, opts) -> str:
    """The options given that set the particle count, as on the command
    line (or the case, where none is given)."""
    given = [n for n in (*module.SIZE, "gsph_resolution") if db.hasName(n)]
    return (" ".join(f"-{n} {db.getString(n)}" for n in given)
            or f"-gsph_case {opts['case']}")


def _number(db, name: str, conv, what: str):
    """The raw string of a PETSc option and its value, or a clear error."""
    from gsph.options import OptionError
    raw = db.getString(name, "")
    try:
        value = conv(raw)
    except ValueError:
        raise OptionError(f"-{name} {raw!r}: expected {what}") from None
    if value != value or value in (float("inf"), float("-inf")):
        raise OptionError(f"-{name} {raw!r}: must be a finite number")
    return raw, value


def prepare_dir(path: str) -> None:
    """An output directory, created (gsph and the drivers that run it);
    OptionError if it cannot be."""
    from gsph.options import OptionError
    try:
        os.makedirs(path, exist_ok=True)
    except OSError as exc:
        raise OptionError(f"-gsph_output_dir {path!r}: cannot create: {exc.strerror}") from None
    if not os.access(path, os.W_OK):
        raise OptionError(f"-gsph_output_dir {path!r}: not writable")


if __name__ == "__main__":
    sys.exit(main())
