"""The iterated consistent mass (gsph.mass_iterated): k Richardson iterations
on (42) M a = F preconditioned by the row sums (56), from the lumped
solution, against the recursion written out with an independent dense M;
its bound on rough modes; its accuracy on smooth ones; the time-step factor;
and the run-level behaviour of the default -gsph_mass consistent."""
import json

import numpy as np
import pytest

from conftest import run_gsph
from gsph.mass_iterated import IteratedMass, PolynomialMass, dt_factor
from test_mass import dense_mass
from test_mass import drop as disordered_drop  # noqa: F401  (a fixture)


@pytest.fixture(scope="module")
def drop(disordered_drop):
    """test_mass's disordered drop, with its independent dense M (42)."""
    sim, x, rho, ev = disordered_drop
    return sim, x, ev, dense_mass(sim, x, rho)


def iterated(ev, sim, F, k):
    sf = ev.shape_particles
    im = PolynomialMass() if k == "polynomial" else IteratedMass(iterations=k)
    im.assemble(sf.indptr, sf.indices, sf.N, sim.mass, sim.n_fluid, lumped=ev.lumped_mass)
    a = im.solve(F, np.zeros_like(F))
    its = im.iterations[-1]
    im.destroy()
    return a, its


@pytest.mark.parametrize("k", [1, 2, 3, 5])
def test_iterations_follow_the_recursion(drop, k):
    """a_1 = F / M_L, a_{i+1} = a_i + (F - M a_i) / M_L, with M the
    independent dense (42) (measured 2026-12-15: 4e-16 of max |a|)."""
    sim, x, ev, M = drop
    F = np.random.default_rng(1).normal(size=(sim.n_fluid, 2))
    ML = ev.lumped_mass[:, None]
    ref = F / ML
    for _ in range(k - 1):
        ref = ref + (F - M @ ref) / ML
    a, its = iterated(ev, sim, F, k)
    assert its == k
    np.testing.assert_allclose(a, ref, rtol=0, atol=1e-13 * np.abs(ref).max())


def symmetric_spectrum(M, ML):
    s = 1.0 / np.sqrt(ML)
    return np.linalg.eigvalsh(s[:, None] * M * s[None, :])


def test_spectrum_lies_in_unit_interval(drop):
    """The bound p_k <= k needs the eigenvalues of M_L^-1 M in (0, 1]
    (measured 2026-12-15 on this disordered drop, linear MLS, cubic
    spline: [3.4e-6, 1 + 2e-15])."""
    sim, x, ev, M = drop
    lam = symmetric_spectrum(M, ev.lumped_mass)
    assert lam.min() > 0 and lam.max() <= 1 + 1e-12


@pytest.mark.parametrize("k", [2, 4])
def test_rough_modes_amplified_at_most_k(drop, k):
    """The worst force, the eigenvector of the smallest eigenvalue of
    M_L^-1 M: a converged solve multiplies it by 1/lambda_min, the
    iteration by p_k(lambda_min) <= k, in the M_L norm."""
    sim, x, ev, M = drop
    ML = ev.lumped_mass
    s = 1.0 / np.sqrt(ML)
    lam, vec = np.linalg.eigh(s[:, None] * M * s[None, :])
    F = np.column_stack([vec[:, 0] / s, vec[:, 1] / s])        # M_L^(1/2) e
    lumped = F / ML[:, None]
    a, _ = iterated(ev, sim, F, k)
    norm = lambda u: np.sqrt((ML[:, None] * u * u).sum(0))
    gain = norm(a) / norm(lumped)
    expect = (1 - (1 - lam[:2]) ** k) / lam[:2]
    np.testing.assert_allclose(gain, expect, rtol=1e-8)
    assert np.all(gain <= k) and 1 / lam[0] > 10 * k


def test_smooth_acceleration_approaches_the_consistent_one(drop):
    """F = M a_true for a smooth a_true: the lumped solution is off by the
    row-sum error; the first iteration removes most of it, the next ones
    crawl on the rough part (measured 2026-12-15, RMS relative errors
    1.0e-2, 3.4e-3, 2.9e-3, 2.1e-3 for k = 1, 2, 3, 10)."""
    sim, x, ev, M = drop
    a_true = np.column_stack([np.sin(x[:, 0]), np.cos(0.7 * x[:, 1])])
    F = M @ a_true
    err = [np.sqrt(((iterated(ev, sim, F, k)[0] - a_true) ** 2).mean() / (a_true ** 2).mean())
           for k in (1, 2, 3, 10)]
    assert err[1] < 0.4 * err[0] and err[3] < err[2] < err[1]


def test_polynomial_solve_is_its_formula(drop):
    """a = (1 + A - A^2) F / M_L with A = M_L^-1 M, M the independent dense
    (42)."""
    sim, x, ev, M = drop
    F = np.random.default_rng(2).normal(size=(sim.n_fluid, 2))
    ML = ev.lumped_mass[:, None]
    y = F / ML
    z = (M @ y) / ML
    ref = y + z - (M @ z) / ML
    a, _ = iterated(ev, sim, F, "polynomial")
    np.testing.assert_allclose(a, ref, rtol=0, atol=1e-13 * np.abs(ref).max())


def test_polynomial_gain_is_lumped_on_rough_modes_and_at_most_five_quarters(drop):
    """On every eigenvector of M_L^-1 M the gain over the lumped solution is
    p(l) = 1 + l - l^2: 1 on the roughest mode (where two Richardson
    iterations give 2 - l), never above 5/4, and the consistent 1/l to
    second order on the smooth ones."""
    sim, x, ev, M = drop
    ML = ev.lumped_mass
    s = 1.0 / np.sqrt(ML)
    lam, vec = np.linalg.eigh(s[:, None] * M * s[None, :])
    pick = [0, len(lam) // 2, len(lam) - 2, len(lam) - 1]
    F = np.column_stack([vec[:, i] / s for i in pick])
    a, _ = iterated(ev, sim, F, "polynomial")
    norm = lambda u: np.sqrt((ML[:, None] * u * u).sum(0))
    gain = norm(a) / norm(F / ML[:, None])
    lp = lam[pick]
    np.testing.assert_allclose(gain, 1 + lp - lp ** 2, rtol=1e-8)
    assert abs(gain[0] - 1) < 1e-4 and np.all(gain <= 1.25 + 1e-12)
    smooth = np.abs(gain[2:] * lp[2:] - 1)
    assert np.all(smooth <= 2.0 * (1 - lp[2:]) ** 2 + 1e-12)


def test_polynomial_smooth_acceleration_as_good_as_two_iterations(drop):
    """F = M a_true for a smooth a_true: the polynomial's error is within a
    factor 1.5 of two Richardson iterations' (its residual is (1 - l)^2 (1 + l)
    against (1 - l)^2) and below half the lumped one's (RMS relative errors
    4.1e-3, 3.4e-3 and 1.0e-2 on this drop)."""
    sim, x, ev, M = drop
    a_true = np.column_stack([np.sin(x[:, 0]), np.cos(0.7 * x[:, 1])])
    F = M @ a_true
    err = {k: np.sqrt(((iterated(ev, sim, F, k)[0] - a_true) ** 2).mean() / (a_true ** 2).mean())
           for k in (1, 2, "polynomial")}
    assert err["polynomial"] < 1.5 * err[2] and err["polynomial"] < err[1] / 2


def test_time_step_factor():
    """1/k: below the bound 1/sqrt(k) from p_k <= k, as the dam break
    needed (gsph.mass_iterated); k = 1 is the lumped mass."""
    assert dt_factor(1) == 1.0
    assert dt_factor(2) == 0.5 < 2 ** -0.5


DROP_W = ("-gsph_case", "elliptical_drop", "-gsph_elliptical_drop_dx", "0.1", "-gsph_kernel",
          "wendland2", "-gsph_scheme", "leapfrog", "-gsph_dt", "4e-6", "-gsph_monitor_every",
          "-1", "-gsph_png", "0")


def test_iterated_solve_is_closer_to_the_exact_drop_than_the_converged_one(tmp_path):
    """Where a converged solve runs (the drop with Wendland C2), at the same
    fixed time step: the semi-major-axis errors (measured 2026-12-15) are
    0.016 % iterated (k = 2), 0.23 % converged (factored), 0.030 % lumped.
    The iterated solve is not a cheap copy of the converged one: it moves
    the observable by 93 % of the converged run's own error, towards the
    exact solution (k = 4: +0.12 %, k = 16: +0.19 %: the rough modes the
    converged solve amplifies make the difference)."""
    err = {}
    for solver in ("iterated", "factored"):
        code = run_gsph(*DROP_W, "-gsph_mass", "consistent", "-gsph_mass_solver", solver,
                        "-gsph_output_dir", tmp_path / solver).returncode
        assert code == 0
        s = json.loads((tmp_path / solver / "summary.json").read_text())
        assert s["steps"] == 1900 and s["mass_solver"] == solver
        err[solver] = s["semi_major_axis_error"]
    assert err["iterated"] < 0.0005 < 0.0015 < err["factored"]


@pytest.mark.parametrize("solver, note", [("factored", True), ("polynomial", False),
                                          ("iterated", False)])
def test_converged_solve_with_the_cubic_spline_says_why_at_start(tmp_path, solver, note):
    """One line at start for a converged solve with the cubic spline (the
    measured spectrum), none for the bounded polynomial and iterated solves."""
    proc = run_gsph("-gsph_case", "elliptical_drop", "-gsph_elliptical_drop_dx", "0.2",
                    "-gsph_mass", "consistent", "-gsph_mass_solver", solver, "-ts_max_steps",
                    "1", "-gsph_png", "0", "-gsph_output_dir", tmp_path)
    lines = [l for l in proc.stderr.splitlines() if l.startswith("gsph: note:")]
    assert len(lines) == int(note)
    if note:
        assert "near-singular" in lines[0] and "4e-08" in lines[0] and "polynomial" in lines[0]
