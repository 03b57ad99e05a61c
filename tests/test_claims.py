"""Claims of the docs that had no test of their own: the explicit time-step
limits of section 8, the lost-or-duplicated-particle check, -help's line per
option, the refusal of a symmetric PC with the factored mass solve, and the
one-pass nodal evaluation against the three passes on every shape kind.
In-process and fast."""
import io
import math

import numpy as np
import pytest
from petsc4py import PETSc

import cases
from conftest import make_sim
from gsph import integrator, options
from gsph.checks import SimulationDiverged
from gsph.mass import ConsistentMass


def test_stable_dt_takes_the_smallest_limit():
    """dt = min(C h/(c0 + max|v|), C_v rho h^2/mu, C_f sqrt(h/max|a|))."""
    h, c0, rho = 0.01, 10.0, 1000.0
    acoustic = 0.125 * h / (c0 + 2.0)
    assert integrator.stable_dt(h, c0, 2.0, 0.0, 0.0, rho, 0.125, 0.125, 0.25) == acoustic
    viscous = 0.125 * rho * h * h / 1e3
    assert viscous < acoustic
    assert integrator.stable_dt(h, c0, 2.0, 0.0, 1e3, rho, 0.125, 0.125, 0.25) == viscous
    force = 0.25 * math.sqrt(h / 1e6)
    assert force < acoustic
    assert integrator.stable_dt(h, c0, 2.0, 1e6, 0.0, rho, 0.125, 0.125, 0.25) == force
    for bad in (math.inf, math.nan):       # a non-finite |a| sets no limit
        assert integrator.stable_dt(h, c0, 2.0, bad, 0.0, rho, 0.125, 0.125, 0.25) == acoustic


def test_max_norm_is_the_largest_row_norm_and_nan_propagates():
    a = np.array([[3.0, 4.0], [0.0, -6.0], [1.0, 1.0]])
    assert integrator.max_norm(a) == 6.0
    a[2, 0] = np.nan
    assert math.isnan(integrator.max_norm(a))


@pytest.mark.parametrize("spoil", ["duplicate", "lose", "mass"])
def test_check_particles_catches_a_lost_or_duplicated_particle(spoil):
    sim = make_sim("elliptical_drop", gsph_elliptical_drop_dx=0.2)
    try:
        sim.check_particles()                           # sound at the start
        t = sim.table
        if spoil == "duplicate":
            t.ids = t.ids.copy()
            t.ids[1] = t.ids[0]
        elif spoil == "lose":
            t.take(np.arange(len(t) - 1))
        else:
            t.mass = t.mass * (1.0 + 1e-9)
        with pytest.raises(SimulationDiverged, match="particles lost or duplicated"):
            sim.check_particles()
    finally:
        sim.destroy()


def test_help_gives_each_option_its_default_type_choices_and_help():
    cases.declare_all()
    buf = io.StringIO()
    options.print_help(buf)
    lines = buf.getvalue().splitlines()
    for name, o in options.table().items():
        default = o.default if o.type is not bool else str(o.default).lower()
        head = f"  -{name} <{default}> ({o.type.__name__})"
        k = next(i for i, l in enumerate(lines) if l.startswith(head + " ") or l == head)
        if o.choices:
            files = f"|FILE{o.files}" if o.files else ""
            assert lines[k].endswith(" choices: " + "|".join(o.choices) + files), lines[k]
        assert lines[k + 1].strip() == o.help.strip(), name


@pytest.mark.parametrize("pc", ["icc", "cholesky"])
def test_factored_mass_solve_refuses_a_symmetric_pc(pc):
    db = PETSc.Options()
    db.setValue("mass_pc_type", pc)
    try:
        with pytest.raises(ValueError, match=f"-mass_pc_type {pc}: the factored mass "
                                             f"solve works with the shape matrix N"):
            ConsistentMass(comm=PETSc.COMM_SELF, solver="factored")
    finally:
        db.delValue("mass_pc_type")


@pytest.mark.parametrize("kernel", ["cubic", "cubic_tensor", "wendland2"])
@pytest.mark.parametrize("shape, weight", [("sph", "rkpm"), ("shepard", "rkpm"),
                                           ("mls", "rkpm"), ("mls", "mls")])
def test_fused_pass_equals_the_three_passes_on_every_shape_kind(kernel, shape, weight):
    """The one-pass nodal evaluation and the three-pass path give the same
    forces, row-sum masses, rates and motion velocity to round-off, for every
    kernel, basis and MLS weighting (on a jittered drop with random v)."""
    sim = make_sim("elliptical_drop", gsph_elliptical_drop_dx=0.2, gsph_kernel=kernel,
                   gsph_shape=shape, gsph_weight=weight)
    try:
        x, v, rho = (np.array(a) for a in sim.unpack(sim.Y))
        rng = np.random.default_rng(7)
        x += 0.05 * sim.case.dx * rng.standard_normal(x.shape)
        v = rng.standard_normal(v.shape)
        rho *= 1.0 + 0.01 * rng.standard_normal(rho.shape)
        assert sim.evaluator.fused()
        a = sim.evaluate(x, v, rho, 0.0)
        got = [np.array(q) for q in (a.force, a.lumped_mass, a.acceleration,
                                     a.density_rate, a.interpolated_velocity)]
        sim.opts["fused"] = False
        assert not sim.evaluator.fused()
        b = sim.evaluate(x, v, rho, 0.0)
        want = (b.force, b.lumped_mass, b.acceleration, b.density_rate,
                b.interpolated_velocity)
        for g, w in zip(got, want):     # 7.4e-16 of the largest entry, worst case
            np.testing.assert_allclose(g, w, rtol=0, atol=1e-14 * np.abs(w).max())
    finally:
        sim.destroy()
