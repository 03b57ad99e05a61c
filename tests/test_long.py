"""The long lane (``make test-long``, ``pytest --long``): every case run as a
new user runs it, ``gsph -gsph_case NAME`` with its defaults, to its own
end, and its physical figures checked at their measured precision.

A case that does not reach its end yet, or misses its target, is a strict
xfail that expects exactly the documented failure (:class:`KnownFailure`:
exit status 3 with the documented cause inside a time window, as
``conftest.stopped_as_documented`` decides, or the documented figure out of
its target); any other failure (a traceback, a
refusal, another cause, another time) fails the test, and a fix turns the
xfail into an XPASS, which fails too: update the docs and the mark then.
How long the lane takes is in docs/measurements.md.
"""
import json
import math
import os

import h5py
import numpy as np
import pytest

from conftest import ROOT, DocumentedFailure, run_gsph, stopped_as_documented
from solvers import validate_set

pytestmark = pytest.mark.long

G = 9.81


class KnownFailure(DocumentedFailure):
    """A case's documented failure: the run stopped as documented, or a
    figure is off its target as documented (docs/known-problems.md)."""


def run_case(name, out, stop=None, extra=()):
    """``gsph -gsph_case name`` (plus ``extra`` options) into ``out``; its
    summary.  ``stop``: (cause, t_min, t_max) of the documented divergence,
    raised as :class:`KnownFailure` when the run stops exactly so."""
    proc = run_gsph("-gsph_case", name, "-gsph_output_dir", out, *extra, check=False,
                    timeout=3600)
    if stop is not None:
        try:
            stopped_as_documented(proc, stop[0], stop[1:])
        except DocumentedFailure as exc:
            raise KnownFailure(f"{name}: {exc}") from None
    assert proc.returncode == 0, proc.stderr[-2000:]
    return json.loads((out / "summary.json").read_text())


def default(name):
    """The declared default of an option (the case's parameter)."""
    import cases
    from gsph import options
    cases.declare_all()
    return options.table()[name].default


def ends(s, case_end):
    assert math.isclose(s["final_time"], case_end, rel_tol=1e-9), s["final_time"]
    assert abs(s["mass_drift"]) < 1e-9, s["mass_drift"]    # (57): 1e-16..1e-13 measured


def last_frame(out):
    frames = sorted(out.glob("particles_*.h5"))
    with h5py.File(frames[-1]) as f:
        return {k: f[k][()] for k in ("position", "pressure", "kind", "density", "velocity")}


def front_error(out, a):
    """max |Z - Z_exp| of the surge front against Koshizuka & Oka (1996)
    (Z = x/a against T = t sqrt(2g/a)), over the data within the run."""
    ref_path = ROOT + "/cases/data/koshizuka_oka_1996_front.csv"
    rows = [l for l in open(ref_path) if l[0] not in "#T"]
    ref = np.array([[float(x) for x in l.split(",")] for l in rows])
    f = np.genfromtxt(out / "front.csv", delimiter=",", names=True)
    T, Z = f["t"] * np.sqrt(2 * G / a), f["x_front"] / a
    m = ref[:, 0] <= T.max()
    return float(np.max(np.abs(np.interp(ref[m, 0], T, Z) - ref[m, 1])))


def test_dam_break(tmp_path):
    s = run_case("dam_break", tmp_path)
    ends(s, 0.3)
    assert s["wall_crossings"] == 0
    assert s["shape"] == "mls" and s["mls_fallback_fraction"] < 0.02   # 0-0.7 %
    assert s["scheme"] == "leapfrog"
    # the front leads the experiment (docs/measurements.md: neither a gate
    # nor the floor's shear explains it): by at most 0.532 a with the
    # defaults (measured 2026-12-24; Shepard functions 0.51 a)
    assert front_error(tmp_path, s["a"]) < 0.55
    # a clean pressure field: 0.092 rho0 g H0 measured (1.6 with Shepard
    # functions, 2.1-4.0 with linear MLS before the density diffusion)
    assert validate_set.pressure_noise(str(tmp_path), s) < 0.12


def test_dam_break_behind_a_gate(tmp_path):
    """The column held by a gate lifted at sqrt(g H/2) = 0.749 m/s, the
    slowest lift the instantaneous-release criterion admits
    (docs/measurements.md, "The front behind a gate and on a no-slip floor"):
    the lead at the data's last times shrinks, the jet under the gate puts
    the front ahead early, and the RMS grows (measured 2026-12-24: largest
    |Z - Z_exp| 0.319 a, RMS 11.8 %; released at once 0.480 a, 9.91 %)."""
    s = run_case("dam_break", tmp_path, extra=("-gsph_dam_break_gate_speed", "0.749"))
    ends(s, 0.3)
    assert s["wall_crossings"] == 0
    assert abs(s["gate_lift"] - 0.749 * 0.3) < 1e-12
    e = validate_set.read_dam_break(str(tmp_path), s)
    assert e["front_max"] < 0.36
    assert 0.10 < e["front_rms"] < 0.135


def test_elliptical_drop(tmp_path):
    s = run_case("elliptical_drop", tmp_path)
    ends(s, 0.0076)
    assert s["error"] < 1e-3            # 1.6e-4 measured, the leapfrog at CFL 0.5
    assert abs(s["energy_drift"]) < 4.7e-3   # 1.13e-3 measured


def test_taylor_green(tmp_path):
    s = run_case("taylor_green", tmp_path)
    ends(s, 1.0)
    assert s["error"] < 0.055              # 1.8e-2 measured (2026-12-15)
    assert s["l2_velocity_error"] < 0.04   # 1.3e-2
    assert abs(s["decay_rate"] / s["decay_rate_exact"] - 1) < 0.07    # 2.3 %


def raw_pressure_rms(out, summary):
    """RMS of the particle pressures against rho0 g (H - y) over the fluid,
    in units of rho0 g H, at the last frame: the raw field, not a fitted
    line (the validation set's measure: y from the first frame's bottom row
    less dx/2; until 2026-12-24 this file had its own copy, which took half
    a spacing from the last frame's rows, about 5e-8 m once they were no
    longer level, and so measured against a line dx/2 too high: 1.75 % for
    a field 0.43 % off)."""
    return validate_set.raw_pressure_rms(str(out), summary)


def test_hydrostatic(tmp_path):
    """The tank at rest to 1 s with its free-slip ghost nodes (2026-12-24):
    raw pressures 0.39 % RMS of rho0 g H off hydrostatic, max speed 0.031 %
    of sqrt(gH), bottom pressure +0.73 % (over the fixed rows of nodes
    before: 0.43 %, 1.18 % and +0.70 %)."""
    s = run_case("hydrostatic", tmp_path)
    ends(s, 1.0)
    rms = raw_pressure_rms(tmp_path, s)
    assert rms < 0.006, rms
    assert s["max_speed"] < 0.001 * s["sqrt_gH"], s["max_speed"] / s["sqrt_gH"]
    assert abs(s["bottom_pressure"] / s["bottom_pressure_exact"] - 1.0) < 0.01


@pytest.mark.xfail(strict=True, raises=KnownFailure,
                   reason="docs/known-problems.md 13: a wall aslant the lattice is not at rest")
def test_sloped_tank_example(tmp_path):
    """examples/sloped_tank.py with its defaults runs to 1 s, but misses
    the at-rest targets (raw pressures 1 % RMS of rho0 g H off
    rho0 g (H - y), max speed 0.1 % of sqrt(gH)): measured 5.5 % and 11 %,
    the disturbance from the sloped wall (docs/cases.md)."""
    s = run_case(os.path.join(ROOT, "examples", "sloped_tank.py"), tmp_path)
    ends(s, 1.0)
    with h5py.File(tmp_path / "particles_0010.h5") as f:
        fl = f["kind"][:] == 0
        y, p = f["position"][:][fl, 1], f["pressure"][:][fl]
    rms = float(np.sqrt(np.mean((p - 1000.0 * G * (s["surface"] - y)) ** 2))
                / (1000.0 * G * s["depth"]))
    assert rms == pytest.approx(s["error"], rel=1e-9)
    speed = s["max_speed_over_sqrt_gH"]
    if rms > 0.01 or speed > 0.001:
        assert rms < 0.1 and speed < 0.2, (rms, speed)      # as measured, not worse
        raise KnownFailure(f"raw pressures {rms:.2%} RMS, max speed {speed:.2%} of sqrt(gH)")


@pytest.mark.xfail(strict=True, raises=KnownFailure,
                   reason="docs/known-problems.md 14: a mesh tank aslant the lattice is "
                          "not at rest")
def test_cylinder_tank_example(tmp_path):
    """examples/cylinder_tank.py (the tank from the STL file beside it) with
    its defaults (ghost nodes across the mesh's facets) runs to 1 s, but its
    walls aslant the lattice miss the at-rest targets: measured 33 % RMS
    raw pressures, max speed 23 %."""
    s = run_case(os.path.join(ROOT, "examples", "cylinder_tank.py"), tmp_path)
    ends(s, 1.0)
    rms, speed = s["error"], s["max_speed_over_sqrt_gH"]
    if rms > 0.01 or speed > 0.001:
        assert rms < 0.5 and speed < 0.35, (rms, speed)     # as measured, not worse
        raise KnownFailure(f"raw pressures {rms:.2%} RMS, max speed {speed:.2%} of sqrt(gH)")



def test_obstacle_3d_example(tmp_path):
    """examples/obstacle_3d.py (SPHERIC Test 2's geometry, the box from the
    STL beside it) with its defaults runs to 1 s with every particle in the
    tank, and the water pushes the box towards -x once it reaches it (from
    the 0.6 s frame on, -137 to -390 N at the frames; docs/cases.md)."""
    s = run_case(os.path.join(ROOT, "examples", "obstacle_3d.py"), tmp_path)
    ends(s, 1.0)
    x = last_frame(tmp_path)
    fl = x["kind"].ravel() == 0
    pos = x["position"][fl]
    assert np.all((pos > 0.0) & (pos < [3.22, 1.0, 1.0]))
    head = (tmp_path / "forces.csv").read_text().splitlines()[0].split(",")
    F = np.loadtxt(tmp_path / "forces.csv", delimiter=",", skiprows=1)
    box = F[:, head.index("Fx_other")]
    late = F[:, 0] >= 0.7
    assert np.all(box[F[:, 0] < 0.4] == 0.0)             # before the water arrives
    assert np.all(box[late] < -50.0) and np.all(box[late] > -2000.0), box[late]

def test_poiseuille(tmp_path):
    s = run_case("poiseuille", tmp_path)
    ends(s, 1.0)
    # 1.91e-3 and 1.4e-3 measured (2026-12-24; 5.86e-3 and 4.2e-3 before the
    # mirror region's body force was made the one its fields balance)
    assert s["error"] < 0.004, s["error"]
    assert abs(s["u_max"] / s["u_max_exact"] - 1.0) < 0.004


def test_poiseuille_3d(tmp_path):
    """The 3D channel (periodic in x and z) with its defaults to its end:
    the 2D channel's accuracy (error 1.93e-3 and u_max 0.16 % low measured,
    against 1.91e-3 and 0.14 % in 2D)."""
    s = run_case("poiseuille_3d", tmp_path)
    ends(s, 1.0)
    assert s["error"] < 0.003, s["error"]
    assert abs(s["u_max"] / s["u_max_exact"] - 1.0) < 0.004
    assert s["w_max"] < 1e-3 * s["u_max"]


def test_gate(tmp_path):
    s = run_case("gate", tmp_path)
    ends(s, 0.2)
    assert s["wall_crossings"] == 0
    assert math.isclose(s["gate_lift"], 0.7 * 0.2, rel_tol=1e-12)    # 0.7 m/s for 0.2 s
    # the water has run out under the gate: front at 0.246 m (2026-12-15),
    # past the gate and inside the tank
    assert s["gate_x"] < s["x_front_final"] < s["tank_length"]


def test_two_fluid_dam_break(tmp_path):
    s = run_case("two_fluid_dam_break", tmp_path)
    ends(s, 0.95)
    assert s["com_time"] == [0.0, 0.07, 0.13, 0.27, 0.35, 0.67, 0.95]
    assert abs(s["mass_heavy"] / s["mass_light"] - 2.0) < 1e-9
    # the heavy fluid runs under the light one: centre-of-mass heights from
    # 0.255 m both to 0.132 m and 0.319 m at 0.95 s (2026-12-15)
    heavy, light = s["com_height_heavy"], s["com_height_light"]
    assert heavy[-1] < heavy[0] - 0.09 and light[-1] > light[0] + 0.05
    # densities, each fluid against its own rho0: [0.995, 1.008] and
    # [0.997, 1.008] measured over the frames (2026-12-15; [0.938, 1.053]
    # and [0.965, 1.037] before the density diffusion)
    for name in ("light", "heavy"):
        lo, hi = s[f"density_ratio_{name}"]
        assert 0.975 < lo and hi < 1.025, (name, lo, hi)
    fr = last_frame(tmp_path)
    assert np.isfinite(fr["position"]).all()


def frame_density_range(out):
    """(min, max) of rho/rho0 over the fluid at every output frame but the first."""
    lo, hi = np.inf, -np.inf
    for path in sorted(out.glob("particles_*.h5"))[1:]:
        with h5py.File(path) as f:
            fl = f["kind"][()].ravel() == 0
            r = f["density"][()].ravel()[fl] / 1000.0
        lo, hi = min(lo, r.min()), max(hi, r.max())
    return lo, hi


def test_drop_impact(tmp_path):
    s = run_case("drop_impact", tmp_path)
    ends(s, 0.05)
    # the drop opens a crater below the pool's surface (bottom 0.0300 m under
    # the surface at 0.0504 m, 2026-12-24 with ghost nodes; 0.0295 m over
    # the fixed rows, 0.0313 m with Shepard functions, 2026-12-15)
    assert s["crater_bottom"] < s["pool_surface_initial"] - 0.01
    lo, hi = frame_density_range(tmp_path)
    assert 0.995 < lo and hi < 1.005, (lo, hi)   # [0.9991, 1.0016] measured (ghosts)


def test_mould_filling(tmp_path):
    s = run_case("mould_filling", tmp_path)
    assert s["final_time"] > 0.018             # the last of the paper's frames (18.1 ms)
    assert abs(s["mass_drift"]) < 1e-9
    # inflow and outflow: 13,860 entered and 894 left (2026-12-15);
    # the count and the mass identity hold exactly
    assert s["n_fluid"] == s["n_fluid_initial"] + s["n_injected"] - s["n_removed"]
    expected = s["total_mass_initial"] + s["mass_injected"] - s["mass_removed"]
    assert abs(s["total_mass_final"] - expected) <= 1e-12 * expected
    assert s["n_injected"] > 13000 and s["n_removed"] > 0
    assert s["wall_crossings"] == 0
    # the jet reaches the core when the kinematics say it does (2.498 ms
    # against the computed t_hit 2.507 ms)
    assert abs(s["core_contact_time"] - s["t_hit"]) < 0.02 * s["t_hit"]
    # rho/rho0 over every step, spray included: 0.935-1.046 (2026-12-15;
    # 0.897-1.106 with Shepard functions and no stabilisers)
    lo, hi = s["density_ratio"]
    assert 0.9 < lo and hi < 1.09, (lo, hi)


CONSISTENT = ("-gsph_mass", "consistent")


def test_dam_break_consistent(tmp_path):
    """-gsph_mass consistent alone (the polynomial solve at the lumped time
    step): to 0.3 s, front within 0.526 a of the experiment and pressure
    noise 0.093 rho0 g H0 (lumped 0.532 a and 0.092)."""
    s = run_case("dam_break", tmp_path, extra=CONSISTENT)
    ends(s, 0.3)
    assert s["mass_solver"] == "polynomial" and s["wall_crossings"] == 0
    assert front_error(tmp_path, s["a"]) < 0.56
    assert validate_set.pressure_noise(str(tmp_path), s) < 0.12


def test_elliptical_drop_consistent(tmp_path):
    """Below 0.1 % with either mass (measured on the drop's leapfrog at CFL
    0.5: 2.4e-4 with the polynomial solve, 1.6e-4 lumped)."""
    s = run_case("elliptical_drop", tmp_path, extra=CONSISTENT)
    ends(s, 0.0076)
    assert s["error"] < 1e-3


def test_hydrostatic_consistent(tmp_path):
    """Raw pressures 0.40 % RMS of rho0 g H at 1 s, max speed 0.014 % of
    sqrt(gH), bottom pressure +0.63 % (measured with the polynomial solve;
    lumped 0.39 %, 0.031 %, +0.73 %)."""
    s = run_case("hydrostatic", tmp_path, extra=CONSISTENT)
    ends(s, 1.0)
    assert raw_pressure_rms(tmp_path, s) < 0.006
    assert s["max_speed"] < 0.001 * s["sqrt_gH"]
    assert abs(s["bottom_pressure"] / s["bottom_pressure_exact"] - 1.0) < 0.01


def test_gate_consistent(tmp_path):
    """Front at 0.2515 m at 0.2 s (measured; lumped 0.250 m)."""
    s = run_case("gate", tmp_path, extra=CONSISTENT)
    ends(s, 0.2)
    assert s["wall_crossings"] == 0
    assert s["gate_x"] < s["x_front_final"] < s["tank_length"]


def test_two_fluid_dam_break_consistent(tmp_path):
    """Heavy under light: centre-of-mass heights 0.133 m and 0.316 m at
    0.95 s (measured with the polynomial solve)."""
    s = run_case("two_fluid_dam_break", tmp_path, extra=CONSISTENT)
    ends(s, 0.95)
    heavy, light = s["com_height_heavy"], s["com_height_light"]
    assert heavy[-1] < heavy[0] - 0.09 and light[-1] > light[0] + 0.05
    for name in ("light", "heavy"):
        lo, hi = s[f"density_ratio_{name}"]
        assert 0.975 < lo and hi < 1.025, (name, lo, hi)


def assert_clean_wave(s):
    """The standing wave's record is one linear wave: the fitted period and
    the zero crossings within 1 % of omega^2 = g k tanh(kH), the amplitude
    within 5 % of the expected, the damping under 0.02 per period."""
    ends(s, 5 * s["period_exact"])
    T = s["period_exact"]
    assert abs(s["period"] / T - 1) < 0.01, s["period"] / T - 1
    assert abs(s["period_crossings"] / T - 1) < 0.01, s["period_crossings"] / T - 1
    assert abs(s["amplitude_fit"] / s["amplitude_expected"] - 1) < 0.05
    assert abs(s["damping_rate"]) < 0.02, s["damping_rate"]


def test_standing_wave(tmp_path):
    """2026-12-24, lumped mass, ghost nodes: period +0.75 %, zero crossings
    +0.65 %, amplitude 1.01 of the expected, damping 0.004 per period.
    Over the fixed rows of nodes the bottom rows went unstable within two
    periods (-1.6 %, the crossings +10.8 %, amplitude 0.27)."""
    assert_clean_wave(run_case("standing_wave", tmp_path))


def test_standing_wave_consistent(tmp_path):
    """The polynomial solve: period -0.051 %, zero crossings -0.49 %,
    amplitude 0.999 of the expected, damping 0.006 per period (26,280 steps;
    the iterated solve: -0.087 % in 52,560)."""
    assert_clean_wave(run_case("standing_wave", tmp_path, extra=CONSISTENT))


def test_drop_impact_consistent(tmp_path):
    """Crater bottom at 0.0296 m, densities in [0.9994, 1.0009] at the
    frames (2026-12-24, ghost nodes; 50,139 steps; over the fixed rows
    0.0291 m and [0.9972, 1.0022])."""
    s = run_case("drop_impact", tmp_path, extra=CONSISTENT)
    ends(s, 0.05)
    assert s["crater_bottom"] < s["pool_surface_initial"] - 0.01
    lo, hi = frame_density_range(tmp_path)
    assert 0.995 < lo and hi < 1.005, (lo, hi)


def cavity_deviations(out):
    """max |u - u_Ghia| at x = 0.5 and max |v - v_Ghia| at y = 0.5 (units
    of the lid speed) from the run's centre-line files, over every point."""
    u = np.genfromtxt(out / "centerline_u.csv", delimiter=",", names=True)
    v = np.genfromtxt(out / "centerline_v.csv", delimiter=",", names=True)
    return (float(np.max(np.abs(u["u_gsph"] - u["u_ghia"]))),
            float(np.max(np.abs(v["v_gsph"] - v["v_ghia"]))))


def test_cavity(tmp_path):
    s = run_case("cavity", tmp_path)
    assert abs(s["mass_drift"]) < 1e-9 and s["wall_crossings"] == 0
    # steady at t = 12.0 s with ghost nodes (2026-12-24; 13.0 s over the
    # fixed rows, 2026-12-15), long before the cap of 40 s
    assert s["steady"] and s["final_time"] < default("gsph_cavity_end_time")
    du, dv = cavity_deviations(tmp_path)
    assert abs(du - s["u_max_deviation"]) < 1e-12 and abs(dv - s["v_max_deviation"]) < 1e-12
    # every one of Ghia et al.'s points within 3 % of the lid speed: 0.0194 U
    # and 0.0044 U measured with ghost nodes (2026-12-24; over the fixed rows
    # 0.0184 U and 0.0271 U, whose field was noisy: 0.009 to 0.045 U at the
    # outputs from 10 to 20 s of the same run continued, docs/cases.md)
    assert du < 0.03 and dv < 0.03, (du, dv)


def test_cavity_consistent(tmp_path):
    """Steady at 12.5 s, 0.0119 U and 0.0056 U (2026-12-24, ghost nodes;
    84,304 steps; over the fixed rows 0.035 U on u)."""
    s = run_case("cavity", tmp_path, extra=CONSISTENT)
    assert s["steady"] and s["wall_crossings"] == 0
    du, dv = cavity_deviations(tmp_path)
    assert du < 0.03 and dv < 0.03, (du, dv)


def test_dam_break_3d(tmp_path):
    """The quasi-2D 3D dam break with its defaults (its walls planes)
    against the 2D case at the same resolution: the front within 3 % over
    the whole run (0.9 % measured, +0.07 % at 0.3 s; over the wall
    particles 1.5 % and +0.003 %; 2026-12-24), and no wall particles."""
    s = run_case("dam_break_3d", tmp_path / "3d")
    ends(s, 0.3)
    assert s["dim"] == 3 and s["wall_crossings"] == 0
    assert s["wall_model"] == "planes" and s["n_wall"] == 0
    run_case("dam_break", tmp_path / "2d", extra=("-gsph_png", "0"))
    f3, f2 = (np.genfromtxt(tmp_path / d / "front.csv", delimiter=",", names=True)
              for d in ("3d", "2d"))
    t = np.linspace(0.05, 0.3, 26)
    dev = np.interp(t, f3["t"], f3["x_front"]) / np.interp(t, f2["t"], f2["x_front"]) - 1
    assert np.abs(dev).max() < 0.03, dev
    fr = last_frame(tmp_path / "3d")
    z = fr["position"][fr["kind"].ravel() == 0, 2]
    assert z.max() < s["height"], z.max()     # no spray: 0.028 m of 0.114 measured


def test_drop_3d(tmp_path):
    s = run_case("drop_3d", tmp_path)
    ends(s, 0.0076)
    # second-moment semi-axes: 0.18 %, 0.081 %, 0.033 % measured (2026-12-24,
    # 8217 particles)
    assert max(s["semi_axis_errors"]) < 0.003, s["semi_axis_errors"]


def test_hydrostatic_3d(tmp_path):
    """The 3D tank at rest to 1 s with free-slip ghost nodes (2026-12-24):
    raw pressures 0.41 % RMS of rho0 g H, max speed 0.032 % of sqrt(gH)
    (the target 0.5 %; over the fixed rows of nodes 0.61 % and 2.1 %)."""
    s = run_case("hydrostatic_3d", tmp_path)
    ends(s, 1.0)
    assert s["dim"] == 3
    assert s["pressure_rms_relative"] < 0.008, s["pressure_rms_relative"]
    assert s["max_speed"] < 0.005 * s["sqrt_gH"], s["max_speed"] / s["sqrt_gH"]


def test_jet_impact(tmp_path):
    """The steady jet on a wall with its defaults to 0.4 s (2026-12-24,
    195 s): the stagnation sensor reads rho U^2/2 to -2.7 %, the wall
    clear of the outlets' last 2b takes rho U^2 b to -1.8 %."""
    s = run_case("jet_impact", tmp_path)
    ends(s, 0.4)
    assert s["n_injected"] > 0 and s["n_removed"] > 0
    assert abs(s["stagnation_pressure_error"]) < 0.05, s["stagnation_pressure_error"]
    assert abs(s["wall_force_central_error"]) < 0.02, s["wall_force_central_error"]


@pytest.mark.xfail(strict=True, raises=KnownFailure, reason="docs/known-problems.md: "
                   "the particles next to an outlet are in tension and pull on the wall")
def test_jet_impact_whole_wall(tmp_path):
    """The whole wall's force, outlets' ends included, against rho U^2 b
    within 2 % (measured -7.3 %)."""
    s = run_case("jet_impact", tmp_path)
    if abs(s["wall_force_error"]) >= 0.02:
        raise KnownFailure(f"whole wall {s['wall_force_error']:+.3f}")


def test_lobovsky(tmp_path):
    """The wall-impact dam break with its defaults (free-slip ghost nodes)
    to t sqrt(g/H) = 6 (2026-12-24, 125 s): the front reaches the far wall
    at t* 2.39 (the experiment's 2.4-2.5 within 5 %), every sensor reads
    and the far wall is pushed outwards at the end."""
    from solvers import wall_pressure
    s = run_case("lobovsky", tmp_path)
    ends(s, 6.0 * math.sqrt(0.3 / G))
    front = np.loadtxt(tmp_path / "front.csv", delimiter=",", skiprows=1)
    t_star = front[:, 0] * math.sqrt(G / 0.3)
    arrival = t_star[np.argmax(front[:, 1] >= 1.61 - 0.02)]
    assert 2.3 < arrival < 2.55, arrival
    t, p, _ = wall_pressure.read(tmp_path)
    assert p.shape[1] == 4 and len(t) > 8000
    f = wall_pressure.figures(t, p)
    assert all(m > 0.3 for m in f["mean"][1:]), f["mean"]      # 0.67, 0.88, 0.53
    assert s["wall_forces_final"]["xmax"][0] > 0


@pytest.mark.xfail(strict=True, raises=KnownFailure, reason="docs/known-problems.md: "
                   "impact pressure rings at the walls")
def test_lobovsky_impact_is_physical(tmp_path):
    """No sensor below -0.5 rho g H after the front arrives, and the
    highest reading after a moving average over dt* = 0.02 below 5 rho g H
    (measured at nx 60: -12.4 and 13.9; at nx 120: -12.0 and 5.5)."""
    from solvers import wall_pressure
    run_case("lobovsky", tmp_path)
    f = wall_pressure.figures(*wall_pressure.read(tmp_path)[:2])
    if min(f["low"]) < -0.5 or max(f["peak"]) >= 5.0:
        raise KnownFailure(f"lowest {min(f['low']):.2f}, peak {max(f['peak']):.2f}")
