"""The validation set of ``gsph-validate`` (solvers/validate.py): one
:class:`Entry` per case -- its options at each level, the runs at three
resolutions for the convergence table, the probes it carries, and how its
measures and their references are read from a run's output.

A case not in ``cases.CASES`` is skipped with one line; adding a case to the
set is adding an entry to :data:`SET`.  Errors are fractions ("%" measures)
or lengths in the case's own unit, always >= 0.
"""
from __future__ import annotations

import json
import os
from dataclasses import dataclass, field
from typing import Any, Callable

import numpy as np

LEVELS = ("quick", "full", "cases")   # cases: solvers/validate_cases.py
DATA = os.path.join(os.path.dirname(os.path.dirname(os.path.abspath(__file__))),
                    "cases", "data")
KOSHIZUKA_OKA = os.path.join(DATA, "koshizuka_oka_1996_front.csv")
G = 9.81

#: ``get(name)``: an option's value as the run sees it (its last value on the
#: run's command line, else the declared default)
Getter = Callable[[str], Any]


@dataclass(frozen=True)
class Measure:
    key: str
    what: str                   # the measure, in words
    reference: str
    unit: str = "%"             # "%": a fraction shown in per cent; else a unit
    peer: str = ""              # a peer's error on the same set-up, with its source
    peer_level: str = "full"    # the level whose run is that set-up


@dataclass(frozen=True)
class Convergence:
    resolutions: tuple[float, ...]      # -gsph_resolution of the three runs
    options: tuple[str, ...] = ()       # added to the level's (e.g. an earlier end)


@dataclass(frozen=True)
class Entry:
    case: str
    measures: tuple[Measure, ...]
    #: (run directory, its summary.json) -> {measure key: error}
    read: Callable[[str, dict], dict[str, float]]
    options: dict[str, tuple[str, ...]]             # level -> options of the run
    convergence: dict[str, Convergence] = field(default_factory=dict)
    #: get -> the probe points of the level's run (x, y) [m]
    probes: Callable[[Getter], list[tuple[float, float]]] | None = None
    #: (run directory, summary, the points) -> the exact probe pressures [Pa]
    probe_exact: Callable[[str, dict, list], list[float | None]] | None = None
    figure: str = ""            # the report's figure of this case: front, centerlines


def read_summary(directory: str) -> dict:
    with open(os.path.join(directory, "summary.json")) as f:
        return json.load(f)


def read_csv(path: str) -> np.ndarray:
    """A CSV with a header line as a structured array (one row or many)."""
    return np.atleast_1d(np.genfromtxt(path, delimiter=",", names=True))


def _wall_gap(get: Getter, dx: float) -> float:
    """The cases' gap from a wall to the first particle centres
    (gsph.case.wall_gap)."""
    return max(0.5 * dx, get("gsph_wall_r0") * get("gsph_hdx") * dx)


# ------------------------------------------------------------- dam break
def koshizuka_oka() -> np.ndarray:
    """The surge front of Koshizuka & Oka (1996), rows (T, Z) with
    T = t sqrt(2 g/a), Z = x/a (cases/data: its source in its comments)."""
    with open(KOSHIZUKA_OKA) as f:
        rows = [line for line in f if line.strip() and line[0] not in "#T"]
    return np.array([[float(v) for v in r.split(",")] for r in rows])


def front_curve(directory: str, summary: dict) -> tuple[np.ndarray, np.ndarray]:
    """The run's front (front.csv) as (T, Z) in the experiment's units."""
    a = summary["a"]
    f = read_csv(os.path.join(directory, "front.csv"))
    return f["t"] * np.sqrt(2.0 * G / a), f["x_front"] / a


def read_dam_break(directory: str, summary: dict) -> dict[str, float]:
    """The front against the data at the data's times within the run."""
    T, Z = front_curve(directory, summary)
    ref = koshizuka_oka()
    ref = ref[ref[:, 0] <= T.max()]
    dev = np.interp(ref[:, 0], T, Z) - ref[:, 1]
    return {"front_max": float(np.abs(dev).max()),
            "front_rms": float(np.sqrt(np.mean((dev / ref[:, 1]) ** 2)))}


def pressure_noise(directory: str, summary: dict, h_dx: float = 1.3) -> float:
    """Over the fluid particles with a full neighbourhood (>= 19 within 2h),
    the RMS of p_i minus the mean p over its neighbours, in rho0 g H0, mean
    over the frames of the run's last third (from 0.2 s of the default
    0.3 s: the surge formed): the noise of the raw pressure field about its
    local mean (nan without such frames)."""
    t_from = 2.0 / 3.0 * summary["final_time"]
    import h5py
    from scipy.spatial import cKDTree
    rho_g_H = 1000.0 * G * summary["height"]
    vals = []
    for path in _frames(directory):
        with h5py.File(path) as f:
            if f.attrs["time"] < t_from:
                continue
            fl = f["kind"][()].ravel() == 0
            x, p = f["position"][()][fl], f["pressure"][()].ravel()[fl]
        i, j = cKDTree(x).query_pairs(2.0 * h_dx * summary["dx"], output_type="ndarray").T
        n = len(p)
        count = 1 + np.bincount(i, minlength=n) + np.bincount(j, minlength=n)   # self too
        total = (p + np.bincount(i, weights=p[j], minlength=n)
                 + np.bincount(j, weights=p[i], minlength=n))
        dev = p - total / count
        vals.append(np.sqrt(np.mean(dev[count >= 19] ** 2)) / rho_g_H)
    return float(np.mean(vals)) if vals else float("nan")


def read_dam_break_2d(directory: str, summary: dict) -> dict[str, float]:
    return {**read_dam_break(directory, summary),
            "pressure_noise": pressure_noise(directory, summary)}


def dam_break_probes(get: Getter) -> list[tuple[float, float]]:
    """On the right wall, a quarter spacing inside the fluid's outer column
    of particles: one row above the bottom row (where the surge hits) and at
    0.35 a."""
    P = "gsph_dam_break_"
    a = get(P + "a")
    L = get(P + "tank_length") if get(P + "tank_length") > 0 else 8.0 * a
    dx = a / round(get(P + "nx") * get("gsph_resolution"))
    gap = _wall_gap(get, dx)
    x = L - gap - 0.25 * dx
    return [(x, gap + dx), (x, 0.35 * a)]


# ------------------------------------------------------------- the tank
def read_hydrostatic(directory: str, summary: dict) -> dict[str, float]:
    return {"bottom_pressure": summary["error"],
            "pressure_rms": raw_pressure_rms(directory, summary),
            "max_speed": summary["max_speed"] / summary["sqrt_gH"]}


def _frames(directory: str) -> list[str]:
    import glob
    return sorted(glob.glob(os.path.join(directory, "particles_*.h5")))


def water_bottom(directory: str, summary: dict) -> float:
    """The bottom of the water: the first frame's lowest particles less
    half a spacing."""
    import h5py
    with h5py.File(_frames(directory)[0]) as f:
        y = f["position"][()][f["kind"][()].ravel() == 0, 1]
    return float(y.min()) - 0.5 * summary["dx"]


def raw_pressure_rms(directory: str, summary: dict) -> float:
    """RMS of the particle pressures of the last frame against
    rho0 g (H - y) over the fluid, in rho0 g H, y from the bottom of the
    water: the raw field, not the fitted line of ``bottom_pressure``."""
    import h5py
    H, rho_g = summary["depth"], summary["bottom_pressure_exact"] / summary["depth"]
    y0 = water_bottom(directory, summary)
    with h5py.File(_frames(directory)[-1]) as f:
        fl = f["kind"][()].ravel() == 0
        y, p = f["position"][()][fl, 1], f["pressure"][()].ravel()[fl]
    return float(np.sqrt(np.mean((p - rho_g * (H - (y - y0))) ** 2)) / (rho_g * H))


def hydrostatic_probes(get: Getter) -> list[tuple[float, float]]:
    """Mid-width, a quarter of the depth above the bottom of the water."""
    P = "gsph_hydrostatic_"
    H = get(P + "depth")
    dx = H / round(get(P + "ny") * get("gsph_resolution"))
    return [(0.5 * get(P + "width"), _wall_gap(get, dx) - 0.5 * dx + 0.25 * H)]


def hydrostatic_exact(directory: str, summary: dict, points: list) -> list[float | None]:
    """rho0 g (H - y) at the probes, y above the bottom of the water."""
    H, rho_g = summary["depth"], summary["bottom_pressure_exact"] / summary["depth"]
    y0 = water_bottom(directory, summary)
    return [rho_g * (H - (y - y0)) for _, y in points]


# ------------------------------------------------------------- the others
def read_drop(directory: str, summary: dict) -> dict[str, float]:
    return {"semi_major_axis": summary["error"]}


def read_poiseuille(directory: str, summary: dict) -> dict[str, float]:
    return {"profile": summary["error"],
            "u_max": abs(summary["u_max"] / summary["u_max_exact"] - 1.0)}


def read_taylor_green(directory: str, summary: dict) -> dict[str, float]:
    return {"max_speed": summary["error"], "l2": summary["l2_velocity_error"],
            "decay_rate": abs(summary["decay_rate"] / summary["decay_rate_exact"] - 1.0)}


def read_standing_wave(directory: str, summary: dict) -> dict[str, float]:
    return {"period": abs(summary["period"] / summary["period_exact"] - 1.0)}


def read_cavity(directory: str, summary: dict) -> dict[str, float]:
    """The largest of the summary's centre-line deviations (lid-speed units)."""
    devs = [v for k, v in summary.items() if "deviation" in k
            and isinstance(v, (int, float)) and not isinstance(v, bool)]
    if not devs:
        raise KeyError("no centre-line deviation in summary.json")
    return {"centerlines": float(max(devs))}


BENCH = "`benchmarks/compare_pysph.py`, [benchmarks](benchmarks.md)"

SET: tuple[Entry, ...] = (
    Entry("dam_break",
          (Measure("front_max", "surge front Z = x/a at the data's T = t sqrt(2g/a), "
                   "largest \\|Z - Z_exp\\|", "Koshizuka & Oka (1996), experiment "
                   "(digitised, +-0.03)", unit="a"),
           Measure("front_rms", "surge front, RMS of (Z - Z_exp)/Z_exp at the same T",
                   "Koshizuka & Oka (1996)"),
           Measure("pressure_noise", "raw particle pressures over the last third, RMS about "
                   "their neighbours' mean / (rho0 g H0)", "a smooth field", unit="ρ0gH0")),
          read_dam_break_2d,
          # quick: the default lattice for the first 0.08 s
          # full: the defaults, to 0.3 s; the surge reaches the right wall at
          # 0.29 s, and the run stops at 0.316 s if run on (docs/validation.md)
          {"quick": ("-gsph_dam_break_end_time", "0.08"), "full": ()},
          # nx 20, 30, 40 to the end of the front data, T = 3.1 (t = 0.167 s)
          {"full": Convergence((1.0, 1.5, 2.0), ("-gsph_dam_break_end_time", "0.17"))},
          probes=dam_break_probes, figure="front"),
    Entry("elliptical_drop",
          (Measure("semi_major_axis", "semi-major axis at the end, relative error",
                   "Monaghan (1994) ODE (RK4)",
                   peer=f"PySPH 1.0b2: 1.03 % (5,025 particles; {BENCH})"),),
          read_drop,
          {"quick": ("-gsph_elliptical_drop_dx", "0.1"), "full": ()}),
    Entry("hydrostatic",
          (Measure("bottom_pressure", "bottom pressure of the fitted line p(y), "
                   "relative error", "rho0 g H"),
           Measure("pressure_rms", "particle pressures at the end, RMS error / "
                   "(rho0 g H)", "rho0 g (H - y)"),
           Measure("max_speed", "max speed at the end / sqrt(g H)", "rest")),
          read_hydrostatic,
          {"quick": ("-gsph_hydrostatic_ny", "10", "-gsph_hydrostatic_end_time", "0.2"),
           "full": ()},
          {"full": Convergence((0.5, 1.0, 2.0))},
          probes=hydrostatic_probes, probe_exact=hydrostatic_exact),
    Entry("poiseuille",
          (Measure("profile", "u over the particles at the end, L2 error / steady u_max",
                   "Morris et al. (1997) start-up series"),
           Measure("u_max", "u_max at the end, relative error", "the series")),
          read_poiseuille,
          {"quick": ("-gsph_poiseuille_ny", "10", "-gsph_poiseuille_end_time", "0.2"),
           "full": ()},
          {"quick": Convergence((0.5, 1.0, 2.0)), "full": Convergence((0.5, 1.0, 2.0))}),
    Entry("taylor_green",
          (Measure("max_speed", "max speed at the end, relative error",
                   "U exp(-8 pi^2 t/Re)"),
           Measure("l2", "velocity field at the end, L2 error / amplitude",
                   "the exact field"),
           Measure("decay_rate", "decay rate of the max speed, relative error",
                   "-8 pi^2 nu/L^2")),
          read_taylor_green,
          {"quick": ("-gsph_taylor_green_nx", "20", "-gsph_taylor_green_end_time", "0.2"),
           "full": ()},
          {"full": Convergence((0.5, 1.0, 2.0))}),
    # the two entries below run once their cases are in cases.CASES; their
    # quick sizes were tried on the cases' work in progress (2026-12-15): the
    # standing wave's 72 particles for two periods in 11 s (period 10.5 %
    # off), the cavity's 20 x 20 to t = 1 s in 11 s
    # (largest centre-line deviation 0.19 U)
    Entry("standing_wave",
          (Measure("period", "period of the surface elevation, relative error",
                   "omega^2 = g k tanh(k H)"),),
          read_standing_wave,
          {"quick": ("-gsph_resolution", "0.25", "-ts_max_time", "1.6"), "full": ()}),
    Entry("cavity",
          (Measure("centerlines", "centre-line velocities, largest \\|u - u_Ghia\\| / U",
                   "Ghia, Ghia & Shin (1982), Re = 100", unit="U"),),
          read_cavity,
          {"quick": ("-gsph_resolution", "0.4", "-ts_max_time", "1"), "full": ()},
          figure="centerlines"),
)
