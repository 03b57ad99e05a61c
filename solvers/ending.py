"""How a run ends when something fails: on every rank, never on one alone.

Under mpiexec a rank that stops while the others go on leaves them waiting
in their next collective for ever.  A failing rank therefore holds its
message (:func:`report`) and calls :func:`together`: a non-blocking barrier
on a communicator of its own (so that it never meets another collective)
that every rank reaching a failure joins.  When all of them join within
:data:`GRACE` seconds, they failed alike (bad input, a collective
divergence check): rank 0 prints the held message, every rank returns its
exit status, the collective clean-up (the failed state's file) can run.
Otherwise the failure is this rank's alone: it prints its message with its
rank and ends every rank by ``MPI_Abort`` with the exit status (Open MPI
then prints its own abort banner).  On one rank nothing waits.
"""
from __future__ import annotations

import os
import sys
import time
import traceback

#: seconds a failing rank waits for the others to fail too
GRACE = 3.0

_state = {"comm": None, "agreed": False, "held": []}


def start() -> None:
    """Before anything else of the run, on every rank (collective)."""
    from petsc4py import PETSc
    world = PETSc.COMM_WORLD
    _state.update(agreed=False, held=[])
    if world.getSize() > 1 and _state["comm"] is None:
        _state["comm"] = world.tompi4py().Dup()


def report(line: str) -> None:
    """A failure's message, printed by :func:`finish` (once it is known
    whether every rank failed or this one alone)."""
    _state["held"].append(line.rstrip("\n"))


def together(code: int) -> None:
    """Return when every rank has reached a failure; else end every rank
    with ``code`` (module doc).  Later calls return at once."""
    comm = _state["comm"]
    if comm is None or _state["agreed"]:
        return
    req = comm.Ibarrier()
    t0 = time.monotonic()
    while not req.Test():
        if time.monotonic() - t0 > GRACE:
            _alone(comm, code)
        time.sleep(0.005)
    _state["agreed"] = True


def _alone(comm, code: int) -> None:
    rank, size = comm.Get_rank(), comm.Get_size()
    lines = [ln[len("gsph: "):] if ln.startswith("gsph: ") else ln
             for ln in _state["held"]] or [f"failed (exit status {code})"]
    for ln in lines:
        named = ln if ln.startswith("rank ") else f"rank {rank} of {size}: {ln}"
        print(f"gsph: {named}", file=sys.stderr)
    print(f"gsph: rank {rank} of {size}: the other ranks went on; ending every "
          f"rank (MPI_Abort, exit status {code})", file=sys.stderr, flush=True)
    sys.stdout.flush()
    from petsc4py import PETSc
    PETSc.COMM_WORLD.tompi4py().Abort(code)     # the world's: Open MPI's report of it is sound


def finish(code: int) -> int:
    """The end of a failed run on this rank: agree (:func:`together`),
    then the held messages on rank 0; returns ``code``."""
    from petsc4py import PETSc
    together(code)
    if PETSc.COMM_WORLD.getRank() == 0:
        for ln in _state["held"]:
            print(ln, file=sys.stderr)
        sys.stderr.flush()
    _state["held"] = []
    return code


def internal_error(exc: BaseException, db) -> int:
    """An exception nothing else caught, on this rank: one line naming the
    rank, the exception and where it was raised (the traceback too with
    -gsph_traceback), exit status 3, on every rank (:func:`finish`)."""
    from petsc4py import PETSc

    from gsph import options
    comm = PETSc.COMM_WORLD
    rank, size = comm.getRank(), comm.getSize()
    frames = traceback.extract_tb(exc.__traceback__)
    where = (f" (at {os.path.basename(frames[-1].filename)}:{frames[-1].lineno})"
             if frames else "")
    cause = " ".join(str(exc).split()) or "no message"
    try:
        full = options.get("gsph_traceback", db)
    except options.OptionError:
        full = False
    if full:
        traceback.print_exception(exc, file=sys.stderr)
    report(f"gsph: rank {rank} of {size}: internal error: {type(exc).__name__}: "
           f"{cause}{where}")
    return finish(3)
