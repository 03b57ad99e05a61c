"""Reading PETSc ``-log_view`` output, shared by the benchmark scripts
(run as scripts from this directory, so ``from logview import ...``)."""
from __future__ import annotations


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
