"""Reading PETSc ``-log_view`` output, shared by the benchmark scripts
(run as scripts from this directory, so ``from logview import ...``)."""
from __future__ import annotations

#: gsph's PETSc log events, one per phase of an evaluation (the stresses are
#: computed inside the force kernel, so ``gsph.forces`` holds both; with nodal
#: quadrature ``gsph.nodal`` is shape functions, stresses, forces and rates in
#: one pass, and ``-gsph_fused 0`` times them apart)
PHASES = ("gsph.neighbors", "gsph.shape", "gsph.nodal", "gsph.forces", "gsph.walls",
          "gsph.rates",
          "gsph.mass.assemble", "gsph.mass.solve", "gsph.integrate", "gsph.output")


def event_seconds(text: str, names) -> dict[str, float]:
    """Seconds per event of ``names`` from the -log_view event table (its
    columns: name, count max, count ratio, time max, ...; the maximum over
    ranks under MPI)."""
    out = {}
    for line in text.splitlines():
        parts = line.split()
        if parts and parts[0] in names and len(parts) > 3:
            try:
                out[parts[0]] = float(parts[3])
            except ValueError:
                pass
    return out
