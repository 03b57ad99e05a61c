"""Limits of a run, checked by the ``gsph`` driver before anything is
allocated or written: the memory a case needs against the memory free on
the node, and the CFL constant against the stability limit of the time
scheme.  Each check raises :class:`gsph.options.OptionError` (exit status 2,
one line naming the option, the value and what is valid)."""
from __future__ import annotations

import math

from gsph.options import OptionError

KIB, MIB = 1024, 1024 ** 2

# Peak RSS (/usr/bin/time -v) of a dam break at -gsph_dam_break_nx 130
# (33800 fluid + 6241 wall particles, 50 steps, kernels compiled), less that
# of the same at nx 6 (200-209 MiB), per fluid and wall particle:
#   lumped, nodal quadrature: 812 B (1002 B at nx 260, 147681 particles),
#     leapfrog 1251 B, with -gsph_wall_nodes noslip 970 B (nodes counted);
#   consistent (factored; -gsph_kernel wendland2, the MLS cubic does not
#     converge there): 1748 B, leapfrog 1952 B (2189 B at nx 260);
#   lumped with stress_points 2579 B, background 3533 B, attached 3788 B,
#     nodal_stress 3812 B.
# The figures below are about twice those: estimates, not a budget.
BASE_BYTES = 300 * MIB          # a run of a few particles; 275 MiB while numba compiles
BYTES_PER_PARTICLE = 2 * KIB    # lumped or physical mass, nodal quadrature
CONSISTENT_FACTOR = 2           # the shape matrix and the mass solve
QUADRATURE_FACTOR = 4           # quadrature points besides the particles
# 3D (benchmarks/bench_dam_break_3d.py, 2026-12-24): 2078 B per fluid and
# wall particle at 1M fluid particles (73 neighbours a particle against 21):
# the 3D figure is twice the 2D one.
DIM3_FACTOR = 2
# Under mpiexec every rank builds the whole case set-up and rank 0 gathers
# the outputs: at -n 2 (nx 260) a rank peaked at 762 B per particle of the
# whole run against 1002 B on one rank, so about half stays per rank.
SHARED = 0.55

# The CFL constant C of dt = C h/(c0 + max|v|), measured at increasing C on
# the elliptical drop to its end (t = 7.6 ms; inviscid, the acoustic limit
# binds) and the dam break with Shepard functions (nx 20, to its end at
# 0.3 s; with linear MLS it stops at t = 0.055 s whatever C: the front toe):
#   pc: the dam break runs at 0.3 and stops at step 2282 at 0.35, 1435 at
#     0.4; the drop (the economy a^k ~ a^(k-1/2) amplifies its undamped
#     acoustic modes) runs at 0.175, stops at step 1772 at 0.2, 699 at 0.25,
#     6 at 5; the MLS dam break's first 1000 steps run at 0.15 only;
#   leapfrog: the dam break runs at 1.5 (beyond, the force limit sets dt);
#     the drop runs at 0.8 and stops at step 389 at 0.9, 13 at 2;
#   -ts_type rk (3bs) and rk -ts_rk_type 4 run the dam break at 1.5 and
#     the drop at 0.75 and 1 (stop at 1 and 1.5); ssp the drop at 0.5, rk
#     2b at 0.25; euler stops at 0.125 already (the default: not refused).
# Refused: a third above the largest C that ran stably (what suits a case
# can be lower: the default is 0.125).
# projection: C h/max|v|, the particles' displacement per step over h
CFL_LIMITS = {"pc": 0.4, "leapfrog": 2.0, "projection": 1.0}
CFL_GENERIC = 2.0               # any other -ts_type
# Warned at the start, not refused: above the largest C that ran stably on
# every case measured (pc: the MLS dam break's 0.15, the drop's 0.175;
# leapfrog: the drop's 0.8).
CFL_SAFE = {"pc": 0.15, "leapfrog": 0.8, "projection": 0.25}


def _size(b: float) -> str:
    for unit in ("B", "KiB", "MiB", "GiB", "TiB", "PiB"):
        if b < 1024 or unit == "PiB":
            return f"{b:.3g} {unit}"
        b /= 1024


def mem_available() -> int | None:
    """MemAvailable of /proc/meminfo in bytes (None where unreadable)."""
    try:
        with open("/proc/meminfo") as f:
            for line in f:
                if line.startswith("MemAvailable:"):
                    return int(line.split()[1]) * KIB
    except (OSError, ValueError, IndexError):
        pass
    return None


def bytes_per_particle(opts: dict, dim: int = 2) -> int:
    """The estimate's figure per particle for the run's mass, quadrature
    and dimension."""
    b = BYTES_PER_PARTICLE * (DIM3_FACTOR if dim == 3 else 1)
    if opts["mass"] == "consistent":
        b *= CONSISTENT_FACTOR
    if opts["quadrature"] != "nodal":
        b *= QUADRATURE_FACTOR
    return b


def memory_estimate(n: int, opts: dict, ranks: int = 1, dim: int = 2) -> float:
    """Bytes one of ``ranks`` ranks needs for a run of ``n`` particles."""
    share = SHARED + (1.0 - SHARED) / ranks
    return BASE_BYTES + float(n) * bytes_per_particle(opts, dim) * share


def check_memory(n: int, opts: dict, label: str, comm=None, dim: int = 2) -> None:
    """Refuse a run of ``n`` particles whose estimate exceeds MemAvailable:
    per rank times the ranks on each node, against that node's."""
    ranks, on_node, avail = 1, 1, mem_available()
    if comm is not None and comm.getSize() > 1:
        from mpi4py import MPI
        world = comm.tompi4py()
        ranks = world.Get_size()
        node = world.Split_type(MPI.COMM_TYPE_SHARED)
        on_node = node.Get_size()
        node.Free()
        # every rank learns the tightest node, so all of them refuse
        nodes = world.allgather((on_node, avail))
        known = [(k, a) for k, a in nodes if a is not None]
        if not known:
            return
        on_node, avail = min(known, key=lambda ka: ka[1] / ka[0])
    if avail is None:
        return
    per_rank = memory_estimate(n, opts, ranks, dim)
    need = per_rank * on_node
    if need <= avail:
        return
    fit = max(0.0, (avail / on_node - BASE_BYTES)
              / (bytes_per_particle(opts, dim) * (SHARED + (1.0 - SHARED) / ranks)))
    res = opts["resolution"] * (fit / n) ** (1.0 / dim)     # n ~ resolution^dim
    where = (f"{_size(per_rank)} per rank, {_size(need)} for the {on_node} ranks on "
             f"a node, more than its" if ranks > 1 else f"{_size(need)}, more than the")
    raise OptionError(
        f"{label}: {n} particles need an estimated {where} {_size(avail)} of memory "
        f"available (MemAvailable; {_size(BASE_BYTES)} + "
        f"{_size(bytes_per_particle(opts, dim))} per particle with -gsph_mass "
        f"{opts['mass']}, -gsph_quadrature {opts['quadrature']}); at most about "
        f"{fit:.3g} particles fit: -gsph_resolution {res:.3g} or less")


def check_cfl(opts: dict, db) -> None:
    """Refuse a CFL constant above the stability limit of the time scheme:
    the python TS's ``-gsph_scheme``, else a generic one for any
    ``-ts_type``."""
    ts_type = db.getString("ts_type", "python") if db.hasName("ts_type") else "python"
    if ts_type == "python":
        limit, scheme = CFL_LIMITS[opts["scheme"]], f"-gsph_scheme {opts['scheme']}"
    else:
        limit, scheme = CFL_GENERIC, f"-ts_type {ts_type}"
    if opts["cfl"] > limit:
        raise OptionError(f"-gsph_cfl {opts['cfl']:g}: above the stability limit "
                          f"{limit:g} of {scheme}; valid: 0 < C <= {limit:g}")


def cfl_warning(opts: dict, db) -> str | None:
    """A warning when the CFL constant lies above what ran stably on every
    measured case with the scheme (but below its refusal limit)."""
    if db.hasName("ts_type") and db.getString("ts_type", "python") != "python":
        return None
    safe = CFL_SAFE[opts["scheme"]]
    if opts["cfl"] <= safe:
        return None
    return (f"-gsph_cfl {opts['cfl']:g}: above {safe:g}, the largest value that ran "
            f"stably on every measured case with -gsph_scheme {opts['scheme']} "
            f"(docs/guide.md); the run may diverge")


# the smallest eigenvalue of M_L^-1 M, nodal quadrature, linear MLS,
# h = 1.3 dx, a 100 x 100 lattice jittered by 0.1 dx (docs/equations.md)
MASS_SPECTRUM_MIN = {"cubic": 4e-8, "wendland2": 1.7e-3}


def mass_note(opts: dict) -> str | None:
    """One line at start for a converged consistent-mass solve on a kernel
    whose nodal mass matrix is near-singular."""
    if (opts["mass"] != "consistent" or opts["mass_solver"] in ("iterated", "polynomial")
            or opts["quadrature"] != "nodal" or opts["kernel"] != "cubic"):
        return None
    lam = MASS_SPECTRUM_MIN["cubic"]
    return (f"-gsph_mass_solver {opts['mass_solver']} with -gsph_kernel cubic: the "
            f"nodal consistent mass is near-singular (the spectrum of M_L^-1 M reaches "
            f"{lam:g} on a jittered lattice, {MASS_SPECTRUM_MIN['wendland2']:g} with "
            f"wendland2), so a converged solve multiplies rough forces by up to "
            f"1/{lam:g}; the default -gsph_mass_solver polynomial is bounded")
