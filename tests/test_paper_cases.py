"""The paper's examples: several fluids (each particle's own reference density,
Tait law and viscosity; the two-fluid dam break), moving walls (the gate)."""
import json

import h5py
import numpy as np

from conftest import make_sim, run_gsph
from gsph import fluid

QUIET = ("-gsph_monitor_every", "-1")


def test_each_particle_uses_its_own_material():
    """At t = 0 both columns are hydrostatic in their own fluid: the heavy
    column's pressures are twice the light one's at the same height, every
    density is within 3 % of its own reference, and the interior of each
    column is in equilibrium like a one-fluid tank (the pressure jump is at
    the vertical interface only)."""
    sim = make_sim("two_fluid_dam_break", gsph_resolution=0.4, gsph_shape="shepard")
    try:
        x, v, rho = sim.unpack(sim.Y)
        fid = sim.fluid_id
        assert set(np.unique(fid)) == {0, 1} and sim.multi
        p = fluid.tait_pressure(rho, sim.rho0_p, sim.kappa_p, sim.gamma)
        y0 = x[:, 1].min()
        bottom = x[:, 1] < y0 + 1e-9
        pl, ph = p[bottom & (fid == 0)].mean(), p[bottom & (fid == 1)].mean()
        assert abs(ph / pl - 2.0) < 1e-9
        assert np.all(np.abs(rho / sim.rho0_p - 1.0) < 0.03)
        ev = sim.evaluate(np.array(x), np.array(v), np.array(rho))
        a = np.sqrt((ev.acceleration ** 2).sum(1))
        dx = sim.case.dx
        xi = 0.5 * (x[fid == 0, 0].max() + x[fid == 1, 0].min())      # interface
        interior = ((np.abs(x[:, 0] - xi) > 3 * dx) & (x[:, 1] > y0 + 3 * dx)
                    & (x[:, 1] < x[:, 1].max() - 3 * dx) & (x[:, 0] > x[:, 0].min() + 3 * dx)
                    & (x[:, 0] < x[:, 0].max() - 3 * dx))
        assert interior.sum() > 20 and a[interior].max() < 0.5 * 9.81
        near = np.abs(x[:, 0] - xi) < dx
        assert a[near].max() > 2 * a[interior].max()       # the released interface moves
    finally:
        sim.destroy()


def test_two_fluid_dam_break_invariants(tmp_path):
    """A few hundred steps at low resolution: each fluid's mass constant, no
    particle inside a wall, each fluid's densities within 3 % of its
    reference, frames as HDF5 + PNG with the fluid id, centre-of-mass
    heights reported."""
    run_gsph("-gsph_case", "two_fluid_dam_break", "-gsph_resolution", "0.4", "-gsph_shape",
             "shepard", "-gsph_scheme", "leapfrog", "-ts_max_time", "0.07",
             "-gsph_output_dir", tmp_path, *QUIET)
    with open(tmp_path / "summary.json") as f:
        s = json.load(f)
    assert s["com_time"][-1] == 0.07 and len(s["com_height_light"]) == 2
    assert s["total_mass_final"] == s["total_mass_initial"]
    assert abs(s["mass_heavy"] / s["mass_light"] - 2.0) < 1e-9
    for name in ("light", "heavy"):
        lo, hi = s[f"density_ratio_{name}"]
        assert 0.97 < lo and hi < 1.03, (name, lo, hi)
    with h5py.File(tmp_path / "particles_0001.h5", "r") as f:
        assert f.attrs["time"] == 0.07
        kind, x, fid = f["kind"][...], f["position"][...], f["fluid"][...].ravel()
        fl = kind == 0
        assert set(np.unique(fid[fl])) == {0, 1}
        L = s["tank_length"]
        assert (x[fl, 0] > 0).all() and (x[fl, 0] < L).all() and (x[fl, 1] > 0).all()
    assert (tmp_path / "particles_0001.png").stat().st_size > 1000


def test_several_fluids_need_nodal_quadrature(tmp_path):
    proc = run_gsph("-gsph_case", "two_fluid_dam_break", "-gsph_quadrature", "attached",
                    "-gsph_output_dir", tmp_path / "x", *QUIET, check=False)
    assert proc.returncode == 2
    assert "a case with several fluids needs nodal quadrature" in proc.stderr
    assert not (tmp_path / "x").exists()          # nothing created


def test_gate_rises_and_the_water_runs_out_under_it(tmp_path):
    """Moving walls: the gate's boundary particles are written where they
    are (lifted 0.7 t), the water passes under the gate and nothing crosses
    a wall; densities within 3 % of the reference, mass constant."""
    run_gsph("-gsph_case", "gate", "-gsph_resolution", "0.5", "-gsph_shape", "shepard",
             "-gsph_scheme", "leapfrog", "-ts_max_time", "0.06", "-gsph_gate_output_every",
             "0.03", "-gsph_output_dir", tmp_path, *QUIET)
    with open(tmp_path / "summary.json") as f:
        s = json.load(f)
    assert s["wall_crossings"] == 0 and s["total_mass_final"] == s["total_mass_initial"]
    assert abs(s["gate_lift"] - 0.7 * 0.06) < 1e-12
    with h5py.File(tmp_path / "particles_0000.h5", "r") as f0, \
            h5py.File(tmp_path / "particles_0002.h5", "r") as f2:
        k = f0["kind"][...]
        w0, w2 = f0["position"][...][k == 1], f2["position"][...][k == 1]
        moved = np.abs(w2 - w0).max(1) > 0
        assert moved.any() and not moved.all()           # the gate, not the tank
        assert np.allclose(w2[moved] - w0[moved], [0.0, 0.7 * 0.06])
        fl = f2["kind"][...] == 0
        x, rho = f2["position"][...][fl], f2["density"][...][fl]
        assert x[:, 0].max() > s["gate_x"] + 0.005             # water under the gate
        assert np.all(np.abs(rho / 1000.0 - 1.0) < 0.03)


def test_drop_impact_invariants(tmp_path):
    """Low resolution, through the impact: mass constant, no particle in a
    wall, densities within 3 % of the reference, the drop below the
    initial pool surface (it hit the water)."""
    run_gsph("-gsph_case", "drop_impact", "-gsph_resolution", "0.4", "-gsph_shape",
             "shepard", "-gsph_scheme", "leapfrog", "-ts_max_time", "0.01",
             "-gsph_output_dir", tmp_path, *QUIET)
    with open(tmp_path / "summary.json") as f:
        s = json.load(f)
    assert s["total_mass_final"] == s["total_mass_initial"]
    assert s["crater_bottom"] < s["pool_surface_initial"]
    with h5py.File(tmp_path / "particles_0002.h5", "r") as f:
        assert abs(f.attrs["time"] - 0.01) < 1e-12
        fl = f["kind"][...] == 0
        x, rho = f["position"][...][fl], f["density"][...][fl]
        assert (x[:, 0] > 0).all() and (x[:, 0] < s["width"]).all() and (x[:, 1] > 0).all()
        assert np.all(np.abs(rho / 1000.0 - 1.0) < 0.03)
