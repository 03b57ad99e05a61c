"""The projection scheme's checks against the weakly compressible default,
side by side, from the output directories of two runs (docs/projection.md).

    python benchmarks/projection_checks.py tank DIR
    python benchmarks/projection_checks.py dam WC_DIR PROJECTION_DIR

``tank``: the raw particle pressures of the last frame against
``rho0 g (y_s - y)``, ``y_s`` the water surface (the top row plus dx/2),
as RMS and largest deviation over ``rho0 g H``, and the largest particle
speed over ``sqrt(g H)``.  ``dam``: the front (``front.csv``) of the
second run against the first at every output time, the pressure noise of
both at every output (the RMS over the particles of ``p_i`` minus the
kernel-weighted mean of its neighbours within 2h, over ``rho0 g H0``),
and the time-stepping loop's wall seconds of both (``summary.json``).
"""
from __future__ import annotations

import glob
import json
import os
import sys

import h5py
import numpy as np
from scipy.spatial import cKDTree


def frames(d: str) -> list[str]:
    return sorted(glob.glob(os.path.join(d, "particles_*.h5")))


def fluid(path: str):
    with h5py.File(path) as f:
        kind = np.asarray(f["kind"]).ravel()
        fl = kind == 0
        return (np.asarray(f["position"])[fl], np.asarray(f["pressure"]).ravel()[fl],
                np.asarray(f["velocity"])[fl] if "velocity" in f else
                np.asarray(f["nodal_velocity"])[fl], float(f.attrs.get("time", np.nan)))


def tank(d: str) -> dict:
    s = json.load(open(os.path.join(d, "summary.json")))
    x, p, v, t = fluid(frames(d)[-1])
    rho0, g, H, dx = 1000.0, 9.81, s["depth"], s["dx"]
    x0, _, _, _ = fluid(frames(d)[0])
    ys = x0[:, 1].max() + 0.5 * dx
    ref = rho0 * g * (ys - x[:, 1])
    dev = (p - ref) / (rho0 * g * H)
    return {"time": t, "pressure_rms": float(np.sqrt((dev ** 2).mean())),
            "pressure_max": float(np.abs(dev).max()),
            "max_speed": float(np.sqrt((v ** 2).sum(1)).max() / np.sqrt(g * H)),
            "wall_seconds": s["wall_seconds"], "steps": s["steps"]}


def noise(x, p, h: float) -> float:
    """RMS of p_i minus the cubic-spline-weighted mean of its neighbours."""
    tree = cKDTree(x)
    pairs = tree.query_pairs(2.0 * h, output_type="ndarray")
    i, j = np.concatenate([pairs[:, 0], pairs[:, 1]]), np.concatenate([pairs[:, 1], pairs[:, 0]])
    q = np.sqrt(((x[i] - x[j]) ** 2).sum(1)) / h
    w = np.where(q < 1, 1 - 1.5 * q ** 2 + 0.75 * q ** 3, 0.25 * (2 - q) ** 3)
    sw = np.bincount(i, weights=w, minlength=len(x))
    mean = np.bincount(i, weights=w * p[j], minlength=len(x)) / np.where(sw > 0, sw, 1)
    return float(np.sqrt(((p - mean)[sw > 0] ** 2).mean()))


def dam(wc: str, pj: str) -> dict:
    out = {}
    fronts = {k: np.loadtxt(os.path.join(d, "front.csv"), delimiter=",", skiprows=1)
              for k, d in (("wc", wc), ("pj", pj))}
    s = {k: json.load(open(os.path.join(d, "summary.json"))) for k, d in (("wc", wc), ("pj", pj))}
    H0, h = s["wc"]["height"], s["wc"]["h"]
    rows = []
    for path in frames(wc):
        name = os.path.basename(path)
        if not os.path.exists(os.path.join(pj, name)):
            continue
        xw, pw, _, t = fluid(path)
        xp, pp, _, _ = fluid(os.path.join(pj, name))
        fw = np.interp(t, fronts["wc"][:, 0], fronts["wc"][:, 1])
        fp = np.interp(t, fronts["pj"][:, 0], fronts["pj"][:, 1])
        rows.append((t, fw, fp, (fp - fw) / fw, noise(xw, pw, h) / (1000.0 * 9.81 * H0),
                     noise(xp, pp, h) / (1000.0 * 9.81 * H0)))
    out["outputs"] = rows
    out["front_error_max"] = max(abs(r[3]) for r in rows)
    out["noise_max"] = {"wc": max(r[4] for r in rows), "pj": max(r[5] for r in rows)}
    out["wall_seconds"] = {k: s[k]["wall_seconds"] for k in s}
    out["steps"] = {k: s[k]["steps"] for k in s}
    return out


if __name__ == "__main__":
    what = sys.argv[1]
    result = tank(sys.argv[2]) if what == "tank" else dam(sys.argv[2], sys.argv[3])
    print(json.dumps(result, indent=1))
