"""The conservation figures of summary.json as values, where they mean
something: momentum of a periodic cloud and of the symmetric drop (exact
up to round-off), energy of the inviscid drop (conserved by the
equations), of the viscous Taylor-Green vortex (its kinetic energy decays as
exp(-16 pi^2 t/Re)) and of the tank at rest, and the row-sum mass identity
(57).  Short runs of the driver in-process; the bounds are ~3x the values
measured on 2026-12-15 (round-off figures: 1e-15)."""
import json
import math

import pytest

from conftest import run_driver_in_process

QUIET = ("-gsph_monitor_every", "-1", "-gsph_png", "0")
METHOD = ("-gsph_shape", "shepard", "-gsph_kernel", "cubic", "-gsph_scheme", "pc")


def run(tmp_path, capfd, *args):
    code, err = run_driver_in_process([*map(str, args), *METHOD, *QUIET,
                                       "-gsph_output_dir", str(tmp_path)], capfd)
    assert code == 0, err
    return json.loads((tmp_path / "summary.json").read_text())


def test_taylor_green_momentum_and_energy(tmp_path, capfd):
    """Periodic, no walls, no gravity: the momentum stays at round-off of
    sum m |v| (measured 2.3e-17), the energy falls by the vortex's viscous
    decay (measured -0.0652 against exp(-16 pi^2 t/Re) - 1 = -0.0759: 86 %
    of it; the internal energy is 0.1 % of the total)."""
    s = run(tmp_path, capfd, "-gsph_case", "taylor_green", "-gsph_taylor_green_nx", "16",
            "-ts_max_time", "0.05")
    assert s["final_time"] == pytest.approx(0.05)
    assert abs(s["momentum_drift"]) < 1e-15
    assert abs(s["mass_drift"]) < 1e-15                    # (57), measured 1.1e-16
    assert (s["Re"], s["L"], s["U"]) == (100.0, 1.0, 1.0)
    decay = math.expm1(-16.0 * math.pi ** 2 * 0.05 / s["Re"])
    assert 0.7 < s["energy_drift"] / decay < 1.3              # measured 0.858


def test_inviscid_drop_energy_and_momentum(tmp_path, capfd):
    """The elliptical drop (mu = 0, no gravity) for 200 steps: the energy
    (kinetic into Tait internal) is conserved to -0.42 % (measured
    -4.16e-3), the momentum of the symmetric drop stays at round-off
    (measured 9.6e-16 of sum m |v|)."""
    s = run(tmp_path, capfd, "-gsph_case", "elliptical_drop", "-gsph_elliptical_drop_dx",
            "0.1", "-ts_max_steps", "200")
    assert s["steps"] == 200 and s["mu"] == 0.0
    assert -1.3e-2 < s["energy_drift"] < 0.0
    assert s["energy_initial"]["internal"] == 0.0 < s["energy_final"]["internal"]
    assert abs(s["momentum_drift"]) < 3e-15
    assert abs(s["mass_drift"]) < 1e-15                    # (57), measured 1.4e-16


def test_tank_at_rest_keeps_its_energy(tmp_path, capfd):
    """Hydrostatic tank with free-slip boundary nodes to t = 0.05 s: the
    energy (potential and internal) changes by -1.7e-5 (measured), the
    fluid's row sums and the boundary nodes' share still add up to the
    fluid mass (57) (measured 1.2e-16)."""
    s = run(tmp_path, capfd, "-gsph_case", "hydrostatic", "-gsph_hydrostatic_ny", "10",
            "-gsph_wall_nodes", "freeslip", "-ts_max_time", "0.05")
    assert s["n_fixed"] > 0 and s["final_time"] == pytest.approx(0.05)
    assert abs(s["energy_drift"]) < 5e-5
    assert abs(s["mass_drift"]) < 1e-15
