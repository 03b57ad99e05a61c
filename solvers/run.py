"""``gsph``: run one case.

    gsph -gsph_case dam_break -gsph_mass consistent -gsph_output_dir out/db
    gsph -help

Options come from the PETSc options database only (see ``gsph -help``).
Exit status: 0 success, 2 bad input, 3 the run diverged or a solver failed
(the state that failed is written to ``failed_<step>.h5``; earlier outputs
are kept).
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
    from gsph import options, output
    from gsph.mass import MassSolveError
    from gsph.simulation import Simulation, SimulationDiverged

    cases.declare_all()
    db = PETSc.Options()
    if PETSc.COMM_WORLD.getSize() > 1:
        if PETSc.COMM_WORLD.getRank() == 0:
            print("gsph: error: this version runs on one MPI rank; start it "
                  "without mpiexec (or with -n 1)", file=sys.stderr)
        return 2
    if db.hasName("help") or db.hasName("h"):
        options.print_help()
        return 0
    try:
        opts = options.read([k for k in options.table()
                             if not any(k.startswith(f"gsph_{c}_") for c in cases.CASES)])
        case = cases.load(opts["case"]).setup(opts)
        if opts["output_every"] > 0:
            case.output_every = opts["output_every"]
        out_dir = opts["output_dir"] or os.path.join("out", case.name)
        _prepare_dir(out_dir)
    except (options.OptionError, ValueError) as exc:
        print(f"gsph: error: {exc}", file=sys.stderr)
        return 2
    rank = PETSc.COMM_WORLD.getRank()
    unknown = options.unknown_options()
    for msg in unknown:
        print(f"gsph: warning: {msg}", file=sys.stderr)
    try:
        sim = Simulation(case, opts, output_dir=out_dir)
    except MassSolveError as exc:
        print(f"gsph: set-up failed: {exc}", file=sys.stderr)
        return 3
    if rank == 0:
        print(f"gsph: case {case.name}: {sim.n_fluid} fluid + {sim.n_wall} wall "
              f"particles, dx = {case.dx:.4g} m, h = {sim.h:.4g} m, mass "
              f"{opts['mass']}, shape {opts['shape']}, quadrature "
              f"{opts['quadrature']}, to t = {case.end_time:g} s", flush=True)
    try:
        summary = sim.run()
    except (SimulationDiverged, MassSolveError) as exc:
        step = getattr(exc, "step", sim.step_count)
        path = os.path.join(out_dir, f"failed_{step:06d}.h5")
        try:
            fields = sim.sync_swarm()
            ts = sim.ts
            output.write_particles(path, fields, {
                "time": ts.getTime() if ts else 0.0, "step": step,
                "dt": ts.getTimeStep() if ts else 0.0,
                "case": case.name, "dim": 2, "failed": str(exc)})
        except Exception as wexc:  # noqa: BLE001 - report and keep going
            path = f"(could not write the failed state: {wexc})"
        print(f"gsph: run stopped: {exc}\ngsph: failed state: {path}; earlier "
              f"outputs in {out_dir} are intact", file=sys.stderr)
        return 3
    summary["output_dir"] = os.path.abspath(out_dir)
    summary["command"] = " ".join(["gsph"] + argv[1:])
    output.write_json(os.path.join(out_dir, "summary.json"), summary)
    if opts["png"]:
        output.write_png(os.path.join(out_dir, "last_frame.png"),
                         sim.current_fields, summary["final_time"], case.name)
    if rank == 0:
        print(f"gsph: {summary['steps']} steps to t = {summary['final_time']:.6g} s "
              f"in {summary['wall_seconds']:.1f} s "
              f"({summary['particle_steps_per_second']:.3g} particle-steps/s)")
        print(f"gsph: results in {os.path.abspath(out_dir)} (particles.xdmf, "
              f"particles_*.h5, summary.json, last_frame.png)")
    for msg in unknown:      # repeated at the end, where it is seen
        print(f"gsph: warning: {msg}", file=sys.stderr)
    sim.destroy()
    return 0


def _prepare_dir(path: str) -> None:
    from gsph.options import OptionError
    try:
        os.makedirs(path, exist_ok=True)
    except OSError as exc:
        raise OptionError(f"-gsph_output_dir {path!r}: cannot create: {exc.strerror}") from None
    if not os.access(path, os.W_OK):
        raise OptionError(f"-gsph_output_dir {path!r}: not writable")


if __name__ == "__main__":
    sys.exit(main())
