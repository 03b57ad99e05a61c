"""The TS python type running the predictor-corrector (108)-(110) with the
a^k ~ a^(k-1/2) economy: one RHS evaluation per step, second order; and
the layout of the state it steps (gsph.state)."""
import numpy as np
import pytest
from petsc4py import PETSc

from gsph.integrator import create_ts


def solve_oscillator(dt, t_end=1.0, ts_type=None):
    """y'' = -y as a first-order system; returns the error at t_end and the
    number of RHS evaluations."""
    calls = [0]

    def rhs(ts, t, Y, F):
        y = Y.getArray(readonly=True)
        F.getArray()[:] = [y[1], -y[0]]
        calls[0] += 1

    Y = PETSc.Vec().createSeq(2)
    Y.getArray()[:] = [1.0, 0.0]
    db = PETSc.Options()
    if ts_type:
        db.setValue("ts_type", ts_type)
    try:
        ts, ctx = create_ts(PETSc.COMM_SELF, rhs, Y, t_end, dt, lambda ts: None,
                            lambda ts: None)
    finally:
        if ts_type:
            db.delValue("ts_type")
    ts.solve(Y)
    y = Y.getArray()
    err = np.hypot(y[0] - np.cos(t_end), y[1] + np.sin(t_end))
    steps = ts.getStepNumber()
    assert abs(ts.getTime() - t_end) < 1e-12
    ts.destroy()
    return err, calls[0], steps


def test_predictor_corrector_second_order_one_evaluation_per_step():
    e1, c1, s1 = solve_oscillator(0.01)
    e2, c2, s2 = solve_oscillator(0.005)
    assert 3.5 < e1 / e2 < 4.5             # second order
    assert c1 == s1 + 1 and c2 == s2 + 1    # one evaluation per step (+ F^0)


def test_other_ts_types_run():
    e, c, s = solve_oscillator(0.01, ts_type="rk")   # default rk scheme
    assert e < 1e-6
    e, c, s = solve_oscillator(0.01, ts_type="euler")
    assert e < 1e-1 and c == s


def tait_energy(rho, rho0, kappa, gamma):
    """Internal energy per unit mass of the Tait fluid (64), e = int p/rho^2."""
    return kappa * ((rho ** (gamma - 1) - rho0 ** (gamma - 1)) / (rho0 ** gamma * (gamma - 1))
                    + 1.0 / rho - 1.0 / rho0)


def test_leapfrog_keeps_acoustic_energy_bounded():
    """A drop at rest with random velocity parameters: the kick-drift-kick
    scheme keeps kinetic + internal energy within 3 % over 400 steps at
    CFL 0.25, with one evaluation per step."""
    from conftest import make_sim
    sim = make_sim("elliptical_drop", gsph_elliptical_drop_dx=0.1,
                   gsph_scheme="leapfrog", gsph_cfl=0.25, gsph_monitor_every=-1,
                   # the integrator alone: the stabilisers dissipate acoustic energy
                   gsph_delta=0.0, gsph_shift=0.0)
    n = sim.n_fluid
    y = sim.Y.getArray()
    y[2 * n:4 * n] = np.random.default_rng(0).normal(size=2 * n)

    def energy():
        x, v, rho = sim.unpack(sim.Y)
        ev = sim.evaluate(x, v, rho)
        kin = 0.5 * (ev.lumped_mass * (v ** 2).sum(1)).sum()
        return kin + (sim.mass * tait_energy(rho, sim.cfg.rho0, sim.cfg.kappa, sim.cfg.gamma)).sum()

    e0 = energy()
    sim.case.end_time = 1.0
    ts = sim.setup_ts()
    ts.setMaxSteps(400)
    sim.output_dir = None
    sim.run()
    e1 = energy()
    assert sim.step_count == 400
    assert sim.stepper.ctx.evaluations == 401
    assert abs(e1 - e0) < 0.03 * e0
    sim.destroy()


@pytest.mark.parametrize("dim", [2, 3])
def test_the_state_layout_is_x_then_v_then_rho(dim):
    """gsph.state: a real PETSc Vec of n particles holds x (n*dim), v
    (n*dim), rho (n) in that order; split gives writable views of it, join
    and rows_of invert and select."""
    from gsph import state
    n = 5
    x = np.arange(n * dim, dtype=float).reshape(n, dim)
    v = -x - 1.0
    rho = 1000.0 + np.arange(n)
    Y = PETSc.Vec().createSeq(state.width(dim) * n, comm=PETSc.COMM_SELF)
    try:
        Y.getArray()[:] = state.join(x, v, rho)
        a = Y.getArray()
        np.testing.assert_array_equal(a[:n * dim], x.ravel())
        np.testing.assert_array_equal(a[n * dim:2 * n * dim], v.ravel())
        np.testing.assert_array_equal(a[2 * n * dim:], rho)
        xs, vs, rs = state.split(a, dim)
        assert state.count(a, dim) == n and xs.shape == vs.shape == (n, dim)
        vs[:] = 0.0                      # views: the Vec itself changes
        assert not Y.getArray()[n * dim:2 * n * dim].any()
        rows = np.array([3, 1])
        np.testing.assert_array_equal(state.rows_of(a, dim, rows),
                                      state.join(x[rows], np.zeros((2, dim)), rho[rows]))
    finally:
        Y.destroy()


@pytest.mark.parametrize("case, size", [("elliptical_drop", {"gsph_elliptical_drop_dx": 0.1}),
                                        ("drop_3d", {"gsph_resolution": 0.5})])
def test_the_ts_is_told_the_state_fields(case, size):
    """The run's TS has a DM whose field decomposition names x, v, rho and
    gives each one's IS: the sub-vectors are the particles' positions,
    velocity parameters and densities."""
    from conftest import make_sim
    sim = make_sim(case, gsph_monitor_every=-1, **size)
    try:
        ts = sim.setup_ts()
        names, iss, _ = ts.getDM().createFieldDecomposition()
        assert names == ["x", "v", "rho"]
        x, v, rho = sim.unpack(sim.Y)
        for is_, field in zip(iss, (x, v, rho)):
            sub = sim.Y.getSubVector(is_)
            np.testing.assert_array_equal(sub.getArray(), np.ravel(field))
            sim.Y.restoreSubVector(is_, sub)
    finally:
        sim.destroy()


def test_the_state_fields_on_two_ranks():
    """gsph.state.field_dm under mpiexec -n 2: each rank's ISs hold the
    global indices of its own block, x then v then rho."""
    import subprocess
    import sys
    from conftest import ROOT, clean_env
    code = (
        "import numpy as np\n"
        "from petsc4py import PETSc\n"
        "from gsph import state\n"
        "r = PETSc.COMM_WORLD.getRank(); n = 3 + r; dim = 2\n"
        "Y = PETSc.Vec().createMPI((state.width(dim) * n, PETSc.DECIDE))\n"
        "s = Y.getOwnershipRange()[0]\n"
        "names, iss, _ = state.field_dm(Y, dim).createFieldDecomposition()\n"
        "got = [i.getIndices().tolist() for i in iss]\n"
        "want = [list(range(s, s + dim * n)), list(range(s + dim * n, s + 2 * dim * n)),\n"
        "        list(range(s + 2 * dim * n, s + 2 * dim * n + n))]\n"
        "assert names == ['x', 'v', 'rho'] and got == want, (r, got, want)\n"
        "print('ok', r)\n")
    p = subprocess.run(["mpiexec", "-n", "2", sys.executable, "-c", code], cwd=ROOT,
                       env=clean_env(PYTHONPATH=ROOT), capture_output=True, text=True,
                       timeout=120)
    assert p.returncode == 0, p.stdout + p.stderr
    assert p.stdout.count("ok") == 2, p.stdout      # both ranks (lines may interleave)
