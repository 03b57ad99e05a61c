"""Boundary (wall) particles: rows of points spaced a fraction (paper: one
third) of the fluid spacing, each with a unit normal pointing into the fluid
(method.md section 7).  They are not part of the fluid calculation."""
from __future__ import annotations

import numpy as np


def wall_polyline(points, spacing: float, normals_side: float = 1.0):
    """Wall particles along a polyline ``points`` (k x 2).

    Normals are the segment normals rotated +90 degrees from the segment
    direction times ``normals_side`` (so a polyline walked with the fluid on
    its left has ``normals_side=1``); interior vertices get the normalised
    mean of the two adjacent normals.  Returns (positions, normals)."""
    pts = np.asarray(points, dtype=float)
    xs, ns = [], []
    seg_normals = []
    for a, b in zip(pts[:-1], pts[1:]):
        d = b - a
        L = np.linalg.norm(d)
        t = d / L
        nrm = normals_side * np.array([-t[1], t[0]])
        seg_normals.append(nrm)
        m = max(1, int(round(L / spacing)))
        s = np.arange(m) / m             # excludes the segment end
        xs.append(a + s[:, None] * d)
        ns.append(np.repeat(nrm[None, :], m, axis=0))
    for i in range(1, len(seg_normals)):   # vertices between segments
        nv = seg_normals[i - 1] + seg_normals[i]
        nv /= np.linalg.norm(nv)
        ns[i][0] = nv
    # last vertex
    xs.append(pts[-1][None, :])
    ns.append(seg_normals[-1][None, :])
    return np.concatenate(xs), np.concatenate(ns)


def tank(length: float, height: float, spacing: float):
    """Open-top rectangular tank: left wall x=0, bottom y=0, right wall
    x=length, each up to ``height``; normals point inwards."""
    return wall_polyline([(0.0, height), (0.0, 0.0), (length, 0.0),
                          (length, height)], spacing, normals_side=1.0)
