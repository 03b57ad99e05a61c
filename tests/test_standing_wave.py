"""The standing wave's set-up and output (cases/standing_wave.py): the
linear theory it starts from, the fit that measures its period, its options
and its files.  The run to its end is in the long lane (test_long.py)."""
import json
import math

import numpy as np
import pytest

from conftest import case_options, run_driver_in_process
from cases import standing_wave as sw

QUIET = ("-gsph_monitor_every", "-1", "-gsph_png", "0")
G = 9.81


def test_initial_velocity_is_the_linear_standing_wave():
    """The velocity at eta = 0 is divergence-free (central differences,
    relative to A omega k), has no normal component at the bottom, no
    horizontal one at the outer antinodes, and moves the surface at the
    antinode at A omega: eta_t = phi_z with eta = A cos(k x') sin(omega t)."""
    lam, H, A = 1.0, 0.5, 0.008
    k = 2 * np.pi / lam
    om = sw.omega_exact(k, H)
    assert om == pytest.approx(math.sqrt(G * k * math.tanh(k * H)), rel=1e-15)
    rng = np.random.default_rng(1)
    x = np.column_stack([rng.uniform(0, lam, 50), rng.uniform(0.05, H, 50)])
    e = 1e-6

    def v(p):
        return sw.initial_velocity(p, 0.5 * lam, H, k, H, A, om)

    div = ((v(x + [e, 0])[:, 0] - v(x - [e, 0])[:, 0])
           + (v(x + [0, e])[:, 1] - v(x - [0, e])[:, 1])) / (2 * e)
    assert np.abs(div).max() < 1e-6 * A * om * k
    assert np.abs(v(np.column_stack([x[:, 0], np.zeros(50)]))[:, 1]).max() < 1e-18
    walls = np.column_stack([np.repeat([0.0, lam], 25), x[:, 1]])
    assert np.abs(v(walls)[:, 0]).max() < 1e-17
    assert v(np.array([[0.5 * lam, H]]))[0, 1] == pytest.approx(A * om, rel=1e-14)


def test_fit_recovers_a_damped_sine():
    """The period and damping of a known damped sinusoid with an offset and
    noise of 2 % of its amplitude, over five periods; the upward zero
    crossings of a sinusoid."""
    t = np.linspace(0.0, 4.0, 4001)
    om, gamma = 7.9, 0.05
    eta = (1e-4 + 7e-3 * np.exp(-gamma * t) * np.sin(om * t + 0.1)
           + 1.4e-4 * np.random.default_rng(2).standard_normal(len(t)))
    a, g, o, phi, c = sw.fit_damped_sine(t, eta, 7.8, 7.5e-3)
    assert o == pytest.approx(om, rel=1e-3) and g == pytest.approx(gamma, abs=3e-3)
    assert a == pytest.approx(7e-3, rel=1e-2) and c == pytest.approx(1e-4, abs=2e-5)
    up = sw.upward_crossings(t, np.sin(om * t + 0.1))       # 2 pi k - 0.1
    assert up == pytest.approx((2 * np.pi * np.arange(1, 6) - 0.1) / om, abs=1e-6)


@pytest.mark.parametrize("tank", ["periodic", "closed"])
def test_set_up_follows_its_options(tank):
    """Wavelength, depth, amplitude, particles per wavelength and periods
    set the lattice, the velocity and the end; the water fills one
    wavelength between its integration boundaries; the surface starts flat
    at rest height with the hydrostatic density (65)."""
    opts = {"gsph_standing_wave_tank": tank, "gsph_standing_wave_wavelength": 0.5,
            "gsph_standing_wave_depth": 0.2, "gsph_standing_wave_amplitude": 0.003,
            "gsph_standing_wave_nx": 20, "gsph_standing_wave_periods": 2}
    with case_options("standing_wave", **opts) as (s, o):
        dx = s.dx
        assert dx == pytest.approx(0.5 / 20) and o["init_solve"] is False
        x, v = np.asarray(s.fluid_position), np.asarray(s.fluid_velocity)
        assert len(x) == 20 * 8
        assert np.ptp(x[:, 0]) + dx == pytest.approx(0.5)
        assert np.ptp(x[:, 1]) + dx == pytest.approx(0.2)
        k = 2 * np.pi / 0.5
        om = math.sqrt(G * k * math.tanh(k * 0.2))
        assert s.end_time == pytest.approx(2 * 2 * np.pi / om, rel=1e-14)
        assert s.output_every == pytest.approx(0.25 * 2 * np.pi / om, rel=1e-14)
        top = x[:, 1] == x[:, 1].max()
        # w of the top row (dx/2 deep), whose nearest columns are dx/2 from x_c
        assert np.abs(v[top, 1]).max() == pytest.approx(
            0.003 * om * math.sinh(k * (0.2 - 0.5 * dx)) / math.sinh(k * 0.2)
            * math.cos(0.5 * k * dx), rel=1e-12)
        p = s.rho0 * G * (x[:, 1].max() + 0.5 * dx - x[:, 1])
        assert np.asarray(s.fluid_density) == pytest.approx(
            s.rho0 * (1 + p / (s.rho0 * s.c0 ** 2 / 7)) ** (1 / 7), rel=1e-12)
        if tank == "periodic":
            assert s.periodic[0] == pytest.approx((0.0, 0.5)) and s.wall_nodes == "freeslip"
            assert np.asarray(s.fixed_position)[:, 1].max() < x[:, 1].min() - 0.5 * dx
        else:
            w = np.asarray(s.wall_position)
            inset = x[:, 0].min() - 0.5 * dx
            assert w[:, 0].max() == pytest.approx(0.5 + 2 * inset)


def test_amplitude_must_stay_below_a_tenth_of_the_depth():
    from gsph.options import OptionError
    with pytest.raises(OptionError, match="amplitude 0.06: must be below a tenth"):
        with case_options("standing_wave", gsph_standing_wave_amplitude=0.06):
            pass


def test_short_run_writes_elevation_and_summary(tmp_path, capfd):
    """One period at 16 particles per wavelength: elevation.csv holds t,eta
    from eta(0) = 0 at every step, summary.json the set depth, wavelength and
    amplitude, period_exact from omega^2 = g k tanh(k H), and a fitted period
    within 10 % of it at this resolution (+4.4 % measured on 2026-12-15)."""
    code, err = run_driver_in_process(
        ["-gsph_case", "standing_wave", "-gsph_standing_wave_nx", "16",
         "-gsph_standing_wave_depth", "0.25", "-gsph_standing_wave_amplitude", "0.01",
         "-gsph_standing_wave_periods", "1", "-gsph_output_dir", str(tmp_path), *QUIET],
        capfd)
    assert code == 0, err
    s = json.loads((tmp_path / "summary.json").read_text())
    k = 2 * np.pi
    T = 2 * np.pi / math.sqrt(G * k * math.tanh(k * 0.25))
    assert (s["depth"], s["wavelength"], s["amplitude"]) == (0.25, 1.0, 0.01)
    assert s["period_exact"] == pytest.approx(T, rel=1e-14)
    assert s["final_time"] == pytest.approx(T, rel=1e-12)
    for key in ("period", "damping_rate", "period_early", "amplitude_fit", "error"):
        assert math.isfinite(s[key]), key
    assert abs(s["period"] / T - 1) < 0.1
    lines = (tmp_path / "elevation.csv").read_text().splitlines()
    assert lines[0] == "t,eta" and lines[1] == "0,0"
    assert len(lines) == s["steps"] + 2
    eta = np.array([float(line.split(",")[1]) for line in lines[1:]])
    assert 0.3 * s["amplitude"] < eta.max() < 1.5 * s["amplitude"]
