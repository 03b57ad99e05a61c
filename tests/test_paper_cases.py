"""The paper's examples: several fluids (each particle's own reference density,
Tait law and viscosity; the two-fluid dam break), moving walls (the gate),
inflow and outflow (the mould filling: a swarm that grows and shrinks)."""
import json

import h5py
import numpy as np
import pytest

from conftest import make_sim, run_gsph, run_mpi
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
        fid = sim.table.fluid_id
        assert set(np.unique(fid)) == {0, 1} and (len(sim.table.materials) > 1)
        p = fluid.tait_pressure(rho, sim.table.rho0_p, sim.table.kappa_p, sim.cfg.gamma)
        y0 = x[:, 1].min()
        bottom = x[:, 1] < y0 + 1e-9
        pl, ph = p[bottom & (fid == 0)].mean(), p[bottom & (fid == 1)].mean()
        assert abs(ph / pl - 2.0) < 1e-9
        assert np.all(np.abs(rho / sim.table.rho0_p - 1.0) < 0.03)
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
    """A few hundred steps at low resolution: the row-sum masses carry each
    fluid's mass, no
    particle inside a wall, each fluid's densities within 3 % of its
    reference, frames as HDF5 + PNG with the fluid id, centre-of-mass
    heights reported."""
    run_gsph("-gsph_case", "two_fluid_dam_break", "-gsph_resolution", "0.4", "-gsph_shape",
             "shepard", "-gsph_scheme", "leapfrog", "-ts_max_time", "0.07",
             "-gsph_output_dir", tmp_path, *QUIET)
    with open(tmp_path / "summary.json") as f:
        s = json.load(f)
    assert s["com_time"][-1] == 0.07 and len(s["com_height_light"]) == 2
    # (57): the lumped row sums carry the physical mass (measured 1.6e-16)
    assert abs(s["mass_drift"]) < 1e-15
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
    a wall; densities within 3 % of the reference, the row-sum masses carry
    the mass (57)."""
    run_gsph("-gsph_case", "gate", "-gsph_resolution", "0.5", "-gsph_shape", "shepard",
             "-gsph_scheme", "leapfrog", "-ts_max_time", "0.06", "-gsph_gate_output_every",
             "0.03", "-gsph_output_dir", tmp_path, *QUIET)
    with open(tmp_path / "summary.json") as f:
        s = json.load(f)
    assert s["wall_crossings"] == 0
    assert abs(s["mass_drift"]) < 1e-15        # (57), measured 0 (round-off allowed)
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
    """Low resolution, through the impact: the row-sum masses carry the
    mass (57), no particle in a
    wall, densities within 3 % of the reference, the drop below the
    initial pool surface (it hit the water)."""
    run_gsph("-gsph_case", "drop_impact", "-gsph_resolution", "0.4", "-gsph_shape",
             "shepard", "-gsph_scheme", "leapfrog", "-ts_max_time", "0.01",
             "-gsph_output_dir", tmp_path, *QUIET)
    with open(tmp_path / "summary.json") as f:
        s = json.load(f)
    assert abs(s["mass_drift"]) < 1e-15        # (57), measured 1.7e-16
    assert s["crater_bottom"] < s["pool_surface_initial"]
    with h5py.File(tmp_path / "particles_0002.h5", "r") as f:
        assert abs(f.attrs["time"] - 0.01) < 1e-12
        fl = f["kind"][...] == 0
        x, rho = f["position"][...][fl], f["density"][...][fl]
        assert (x[:, 0] > 0).all() and (x[:, 0] < s["width"]).all() and (x[:, 1] > 0).all()
        assert np.all(np.abs(rho / 1000.0 - 1.0) < 0.03)


MOULD = ("-gsph_case", "mould_filling", "-gsph_resolution", "0.25", "-gsph_shape", "shepard",
         "-gsph_scheme", "leapfrog", "-gsph_cfl", "0.25")


def _mould_walls(x, s, dx):
    """Fluid inside the core, or outside the mould and its two channels."""
    r = np.hypot(x[:, 0], x[:, 1])
    inlet = ((np.abs(x[:, 0]) < 0.5 * s["inlet_width"]) & (x[:, 1] < 0)
             & (x[:, 1] > s["inlet_y"] - dx))
    vent = (np.abs(x[:, 0]) < 0.5 * s["vent_width"]) & (x[:, 1] > 0)
    return (r < s["core_radius"]) | ((r > s["radius"]) & ~inlet & ~vent)


def test_mould_filling_inflow_invariants(tmp_path):
    """Low resolution, until the jet has hit the core: particles entered at
    the inlet (the swarm grew), the total physical mass is the initial plus
    the injected minus the removed, no fluid particle inside the core or
    outside the mould, densities within 3 % of the reference, the jet
    reached the core when (distance)/(18 m/s) says, frames as HDF5 + PNG."""
    run_gsph(*MOULD, "-ts_max_time", "0.004", "-gsph_output_dir", tmp_path, *QUIET)
    with open(tmp_path / "summary.json") as f:
        s = json.load(f)
    assert s["n_injected"] > 0 and s["resizes"] > 0
    assert s["n_fluid"] == s["n_fluid_initial"] + s["n_injected"] - s["n_removed"]
    expected = s["total_mass_initial"] + s["mass_injected"] - s["mass_removed"]
    assert abs(s["total_mass_final"] - expected) <= 1e-12 * expected
    # (57) across the resizes: the row sums carry the grown swarm's mass
    # (measured 9.1e-16)
    assert abs(s["mass_drift"]) < 3e-15
    assert abs(s["mass_injected"] / s["n_injected"] - 1000.0 * s["dx"] ** 2) < 1e-12
    assert s["wall_crossings"] == 0
    lo, hi = s["density_ratio"]
    assert 0.97 < lo and hi < 1.03, (lo, hi)
    assert 0 < s["core_contact_time"] < 0.004
    assert abs(s["core_contact_time"] - s["t_hit"]) < 0.1 * s["t_hit"]
    frames = sorted(tmp_path.glob("particles_*.h5"))
    with h5py.File(frames[-1], "r") as f:
        assert abs(f.attrs["time"] - 0.004) < 1e-12
        kind, ids = f["kind"][...], f["id"][...]
        fl = kind == 0
        x, rho, m = f["position"][...][fl], f["density"][...][fl], f["mass"][...][fl]
        assert fl.sum() == s["n_fluid"] and len(np.unique(ids)) == len(ids)
        assert abs(m.sum() - expected) <= 1e-12 * expected
        assert not _mould_walls(x, s, s["dx"]).any()
        assert np.all(np.abs(rho / 1000.0 - 1.0) < 0.03)
        assert x[:, 1].max() > -s["core_radius"] - 2 * s["dx"]    # up to the core
    with h5py.File(frames[0], "r") as f:
        assert (f["kind"][...] == 0).sum() == s["n_fluid_initial"]
    assert (tmp_path / "particles_0000.png").stat().st_size > 1000


def test_resize_keeps_the_survivors_bit_for_bit():
    """Particles entering and leaving (gsph.relayout.Relayout.resize): the survivors'
    state, integrator history (predictor-corrector rates, last acceleration
    and motion velocity, KSP guess), masses and ids are unchanged bit for
    bit and in order; the new ones follow with fresh ids, v = U, rho0 and
    the history of a particle moving at U; the swarm matches; the run goes
    on and the particle check (count, id sums, mass) holds."""
    from petsc4py import PETSc
    db = PETSc.Options()
    sim = make_sim("mould_filling", gsph_resolution=0.25, gsph_shape="shepard",
                   gsph_scheme="pc", gsph_monitor_every=-1)    # pc: rates to keep
    try:
        db.setValue("ts_max_steps", "20")
        sim.run()
        n = sim.n_fluid
        x, v, rho = (np.array(a) for a in sim.unpack(sim.Y))
        rates = sim.stepper.ctx.rates.getArray().copy()
        acc, mv, guess = (np.array(a) for a in (sim.last.acceleration,
                                                 sim.last.move_velocity, sim.table.ksp_guess))
        ids, mass = sim.table.ids.copy(), sim.mass.copy()
        remove = np.zeros(n, dtype=bool)
        remove[::3] = True
        keep = ~remove
        U = np.array([0.0, 18.0])
        add = {"position": np.array([[0.0, -0.079], [0.001, -0.079]]),
               "velocity": np.tile(U, (2, 1)), "density": np.full(2, 1000.0),
               "mass": np.full(2, 1000.0 * sim.case.dx ** 2), "fluid": np.zeros(2, int)}
        walls_before = {k: sim.particles.get(k)[n:] for k in ("position", "id", "kind")}
        next_id = sim.ledger.next_id
        sim.ts.setMaxSteps(40)     # the run goes on, on the same TS
        sim.relayout.resize(add, remove)
        m = int(keep.sum())
        assert sim.n_fluid == m + 2 and sim.ledger.n_removed == n - m and sim.ledger.n_injected == 2
        x2, v2, rho2 = sim.unpack(sim.Y)
        r2 = sim.stepper.ctx.rates.getArray()
        n2 = sim.n_fluid

        def split(a):
            return a[:2 * n2].reshape(n2, 2), a[2 * n2:4 * n2].reshape(n2, 2), a[4 * n2:]

        old = (rates[:2 * n].reshape(n, 2), rates[2 * n:4 * n].reshape(n, 2), rates[4 * n:])
        for new, was in zip(split(r2), old):
            assert np.array_equal(new[:m], was[keep])
        assert np.array_equal(split(r2)[0][m:], np.tile(U, (2, 1)))
        assert not split(r2)[1][m:].any() and not split(r2)[2][m:].any()
        for new, was in ((x2, x), (v2, v), (rho2, rho), (sim.last.acceleration, acc),
                         (sim.last.move_velocity, mv), (sim.table.ksp_guess, guess),
                         (sim.mass, mass), (sim.table.ids, ids)):
            assert np.array_equal(np.asarray(new)[:m], was[keep])
        assert np.array_equal(x2[m:], add["position"]) and np.array_equal(v2[m:], add["velocity"])
        assert np.array_equal(sim.table.ids[m:], [next_id, next_id + 1])
        assert sim.ledger.next_id == next_id + 2
        sw = {k: sim.particles.get(k) for k in ("position", "id", "kind", "mass")}
        assert np.array_equal(sw["position"][:n2], x2) and np.array_equal(sw["id"][:n2],
                                                                          sim.table.ids)
        assert (sw["kind"][:n2] == 0).all() and np.array_equal(sw["mass"][:n2], sim.mass)
        for k, a in walls_before.items():
            assert np.array_equal(sim.particles.get(k)[n2:], a)
        sim.check_particles()
        sim.run()                        # goes on to step 40 with the new set
        assert sim.step_count == 40
        sim.check_particles()
    finally:
        db.delValue("ts_max_steps")
        sim.destroy()


def test_mould_filling_restart_across_inflow_is_bit_identical(tmp_path):
    """A run of 420 steps equals a run of 250 steps restarted for 170 more,
    rows of particles entering before and after the restart (every ~174
    steps here): the grown swarm, the inlet's schedule and the counters
    come from the file."""
    full, half = tmp_path / "full", tmp_path / "half"
    common = (*MOULD, *QUIET, "-gsph_png", "0")
    run_gsph(*common, "-ts_max_steps", "420", "-gsph_output_dir", full)
    run_gsph(*common, "-ts_max_steps", "250", "-gsph_output_dir", half)
    first = sorted(half.glob("particles_*.h5"))[-1]
    run_gsph("-gsph_restart", first, "-ts_max_steps", "420")
    a = sorted(full.glob("particles_*.h5"))[-1]
    b = sorted(half.glob("particles_*.h5"))[-1]
    with h5py.File(a, "r") as fa, h5py.File(b, "r") as fb:
        assert fa.attrs["step"] == fb.attrs["step"] == 420
        for k in ("id", "position", "nodal_velocity", "velocity", "density", "mass", "kind"):
            assert np.array_equal(fa[k][...], fb[k][...]), k
    sa, sb = (json.load(open(d / "summary.json")) for d in (full, half))
    for k in ("n_fluid", "n_injected", "n_removed", "mass_injected", "total_mass_final"):
        assert sa[k] == sb[k], k
    assert sa["resizes"] == 2 and sb["resizes"] == 1


def test_mould_filling_refusals(tmp_path):
    """Inflow/outflow runs on one rank with nodal quadrature only; other
    set-ups are refused with one clear line and nothing written."""
    proc = run_gsph("-gsph_case", "mould_filling", "-gsph_quadrature", "attached",
                    "-gsph_output_dir", tmp_path / "q", *QUIET, check=False)
    assert proc.returncode == 2
    assert "a case with inflow or outflow (case mould_filling) needs nodal" in proc.stderr
    assert not (tmp_path / "q").exists()
    proc = run_mpi(2, "-gsph_case", "mould_filling", "-gsph_output_dir", tmp_path / "m",
                   *QUIET, check=False)
    assert proc.returncode == 2
    assert "case mould_filling has inflow or outflow" in proc.stderr
    assert not (tmp_path / "m").exists()


@pytest.mark.parametrize("case", ["two_fluid_dam_break", "gate", "drop_impact", "mould_filling"])
def test_paper_cases_default_to_mls_and_leapfrog(case):
    """`gsph -gsph_case NAME` runs the paper's cases with the paper's linear
    MLS and the leapfrog of its implementation listing; an option given by
    the user wins."""
    sim = make_sim(case, gsph_resolution=0.25)
    assert (sim.opts["shape"], sim.opts["scheme"]) == ("mls", "leapfrog")
    assert sim.opts["cfl"] == (0.25 if case == "mould_filling" else 0.125)
    sim.destroy()
    sim = make_sim(case, gsph_resolution=0.25, gsph_shape="shepard", gsph_scheme="pc")
    assert (sim.opts["shape"], sim.opts["scheme"]) == ("shepard", "pc")
    sim.destroy()
