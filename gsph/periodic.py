"""Periodic boundaries by image points.

A periodic direction ``d`` has the box ``[lo_d, lo_d + L_d)``.  Positions are
wrapped into the box, and every pair loop sees, next to the nodes, *images*
of the nodes within ``reach`` of a periodic side, shifted by ``+-L_d``
(corners get both shifts).  Shape functions are computed against nodes +
images and the image columns are then mapped back to their nodes
(:meth:`Periodic.remap`), so N_j(x) and grad N_j(x) are those of the periodic
cloud and every later sum (forces, mass matrix, continuity) is unchanged.
The same mechanism serves the halo particles of a parallel decomposition.

A node and its own image are never both within the support of one point as
long as ``L_d > 2 reach``, which :class:`Periodic` checks.
"""
from __future__ import annotations

import numpy as np


class Periodic:
    """Periodic directions of a domain: ``box[d] = (lo, hi)`` or None, one
    entry per dimension."""

    def __init__(self, box, reach: float):
        self.lo = np.zeros(len(box))
        self.L = np.zeros(len(box))
        for d, b in enumerate(box):
            if b is None:
                continue
            lo, hi = float(b[0]), float(b[1])
            if not hi - lo > 2.0 * reach:
                raise ValueError(
                    f"periodic length {hi - lo:.4g} along {'xyz'[d]} must exceed twice "
                    f"the kernel support ({2.0 * reach:.4g}): use a longer domain or a "
                    f"finer resolution")
            self.lo[d], self.L[d] = lo, hi - lo
        self.reach = float(reach)

    @property
    def active(self) -> bool:
        return bool(np.any(self.L > 0))

    def wrap(self, x: np.ndarray) -> np.ndarray:
        """Positions mapped into the periodic box (copy)."""
        x = np.array(x, dtype=float)
        for d in range(len(self.L)):
            if self.L[d] > 0:
                x[:, d] = self.lo[d] + np.mod(x[:, d] - self.lo[d], self.L[d])
        return x

    def images(self, x: np.ndarray, reach: float | None = None
               ) -> tuple[np.ndarray, np.ndarray]:
        """Image points of the (wrapped) positions ``x`` within ``reach`` of a
        periodic side, and the index of the node each one copies."""
        r = self.reach if reach is None else reach
        pts = [np.asarray(x, dtype=float)]
        src = [np.arange(len(x))]
        img_x: list[np.ndarray] = []
        img_s: list[np.ndarray] = []
        for d in range(len(self.L)):
            if self.L[d] <= 0:
                continue
            # images of the nodes and of the images made so far (corners)
            cur_x = np.concatenate(pts + img_x)
            cur_s = np.concatenate(src + img_s)
            lo, hi = self.lo[d], self.lo[d] + self.L[d]
            near_lo = cur_x[:, d] < lo + r
            near_hi = cur_x[:, d] >= hi - r
            for mask, shift in ((near_lo, self.L[d]), (near_hi, -self.L[d])):
                xi = cur_x[mask].copy()
                xi[:, d] += shift
                img_x.append(xi)
                img_s.append(cur_s[mask])
        if not img_x:
            return np.zeros((0, len(self.L))), np.zeros(0, dtype=np.int64)
        return np.concatenate(img_x), np.concatenate(img_s).astype(np.int64)

    def extend(self, x: np.ndarray, reach: float | None = None
               ) -> tuple[np.ndarray, np.ndarray]:
        """Nodes followed by their images, and the node index of each."""
        xi, si = self.images(x, reach)
        return (np.concatenate([np.asarray(x, dtype=float), xi]),
                np.concatenate([np.arange(len(x)), si]).astype(np.int64))

    @staticmethod
    def remap(indices: np.ndarray, src: np.ndarray) -> np.ndarray:
        """CSR column indices of nodes + images mapped back to the nodes."""
        return src[indices].astype(indices.dtype)
