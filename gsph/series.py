"""A time series in a CSV file: one row ``t, values...`` per sample.

Samples come every step (``every`` 0) or at the multiples of ``every``
simulated seconds, which the stepper lands on as on output times.  A
restarted run keeps the file's rows up to the restart time, drops the
later ones (written after the file it restarts from) and appends; a file
with another header is refused (:class:`gsph.options.OptionError`, naming
``option``).  Rank 0 writes.
"""
from __future__ import annotations

import math
import os

from .options import OptionError


def parse_rows(raw: str, option: str, width: int, what: str) -> list[list[float]]:
    """``"a,b;c,d"`` -> rows of ``width`` finite numbers; an
    :class:`OptionError` naming ``-option`` otherwise (empty: no rows)."""
    rows = []
    for item in (s.strip() for s in raw.split(";")):
        if not item:
            continue
        try:
            vals = [float(c) for c in item.split(",")]
        except ValueError:
            vals = []
        if len(vals) != width:
            raise OptionError(f"-{option} {raw!r}: expected {what} separated by ';', "
                              f"got {item!r}")
        if not all(math.isfinite(c) for c in vals):
            raise OptionError(f"-{option} {raw!r}: the point {item!r} is not finite")
        rows.append(vals)
    return rows


class Series:
    """One CSV series of a run (``path`` None: sampled, not written)."""

    def __init__(self, path, columns, every: float, restarted: bool, rank: int,
                 option: str):
        self.path, self.every, self.rank = path, every, rank
        self.header = ",".join(columns)
        self.index = 0                  # the next sample time is index * every
        self.restarted = restarted
        if path is not None and restarted and os.path.exists(path):
            with open(path) as f:
                first = f.readline().strip()
            if first != self.header:
                raise OptionError(f"-{option}: {os.path.basename(path)} of the output "
                                  f"directory holds other columns ({first!r}); give the "
                                  f"same ones or another -gsph_output_dir")

    @property
    def next_sample(self) -> float:
        """The next sample time the stepper lands on (inf: every step)."""
        return self.index * self.every if self.every > 0 else math.inf

    def due(self, t: float) -> bool:
        return self.every == 0 or t >= self.next_sample - 1e-9 * self.every

    def advance(self, t: float) -> None:
        if self.every > 0:
            while self.index * self.every <= t + 1e-9 * self.every:
                self.index += 1

    def start(self, t0: float, agree=None) -> bool:
        """The file before the first step (a fresh one, or the restarted
        run's rows up to ``t0``); returns whether it holds a row at ``t0``,
        as rank 0 read it where ``agree`` hands rank 0's word to every rank
        (the answer decides a collective sample)."""
        tol = 1e-12 * max(1.0, abs(t0))
        kept: list[str] = []
        if self.path is not None and self.restarted and os.path.exists(self.path):
            with open(self.path) as f:
                kept = [ln for ln in f.readlines()[1:]
                        if ln.strip() and float(ln.split(",", 1)[0]) <= t0 + tol]
        if self.path is not None and self.rank == 0:
            tmp = self.path + ".tmp"
            with open(tmp, "w") as f:
                f.write(self.header + "\n")
                f.writelines(kept)
            os.replace(tmp, self.path)
        has = bool(kept) and abs(float(kept[-1].split(",", 1)[0]) - t0) <= tol
        if agree is not None:
            has = agree(("1" if has else "0") if self.rank == 0 else None) == "1"
        return has

    def append(self, t: float, values) -> None:
        if self.path is not None and self.rank == 0:
            with open(self.path, "a") as f:
                f.write(",".join(f"{v:.15g}" for v in [t, *values]) + "\n")
