"""The pressure equation's boundary (gsph.free_surface): free-surface
particles found with the walls filled by mirror ghosts, the corrected test
gradients' integration identity, and what the correction does to one
projection (gsph.projection) on a free block and in a tank: a uniform
translation unchanged where the plain K alters it, the hydrostatic column
exact.  Direct solves (PC lu) where the operator is not symmetric."""
from types import SimpleNamespace as NS

import numpy as np
import pytest

from gsph import free_surface as FS
from gsph import pressure as P
from gsph.approximation import Approximation
from gsph.case import lattice
from gsph.kernels import BOX_SUPPORT, KERNELS, SUPPORT
from gsph.projection import project

DX, RHO0, G, L = 0.05, 1000.0, 9.81, 1.0
KID = KERNELS["cubic"]
CFG = NS(dim=2, cutoff=SUPPORT * 1.3 * DX, box=BOX_SUPPORT[KID], h=1.3 * DX, kernel_id=KID)
TANK = NS(mirror_planes=[((0.0, 0.0), (1.0, 0.0), None), ((L, 0.0), (-1.0, 0.0), None),
                         ((0.0, 0.0), (0.0, 1.0), None)],
          mirror_corners=[(0, 2), (1, 2)])
FREE = NS(mirror_planes=[], mirror_corners=[])


def tank_block(jitter=0.0, seed=2, height=0.8):
    approx = Approximation(CFG, {"shape": "mls", "weight": "rkpm", "mls_cond_max": 20.0,
                                 "mls_grad_max": 2.0}, None)
    x = lattice(0.0, L, 0.0, height, DX)
    x = x + jitter * DX * np.random.default_rng(seed).uniform(-1, 1, x.shape)
    vol = np.full(len(x), DX * DX)
    return approx, x, vol, approx.shape_at(x, x, vol)


def lu_solver(symmetric=False):
    s = P.PressureSolver(symmetric=symmetric, rtol=1e-12, symmetric_pc=False)
    s.ksp.setType("gmres")
    s.ksp.getPC().setType("lu")
    return s


@pytest.mark.parametrize("jitter", [0.0, 0.15])
def test_surface_is_the_top_row_of_a_tank(jitter):
    """In a tank (three mirror planes) the free surface is the top row and
    nothing else; without the ghosts the rows along the walls would be
    taken for surface too (the kernel sum is truncated there as well)."""
    approx, x, vol, sf = tank_block(jitter)
    b = FS.boundary(approx, TANK, CFG, x, vol, sf, DX, 0.75)
    top = x[:, 1] > 0.8 - DX * 1.2
    assert np.array_equal(b.surface, top)
    assert (b.normal[top, 1] > 0.9).all()
    bare = FS.boundary(approx, FREE, CFG, x, vol, sf, DX, 0.75)
    assert bare.surface.sum() > 2 * top.sum()


def test_corrected_test_gradients_integrate_to_the_wall_flux():
    """sum_k W_k (grad N_i + xi_i N_i)(x_k) = T_i: zero for every row of a
    free block (no walls), however disordered, where the plain sum is the
    truncation of the support, up to 1/dx at the surface."""
    approx, x, vol, sf = tank_block(0.2, height=0.6)
    b = FS.boundary(approx, FREE, CFG, x, vol, sf, DX, 0.75)
    t, m = FS.truncation(sf, vol, len(x))
    corrected = t + b.xi * m[:, None]
    assert np.abs(t).max() > 0.2 * DX
    assert np.abs(corrected).max() < 1e-13 * np.abs(t).max()


@pytest.mark.parametrize("jitter", [0.0, 0.15])
def test_translation_passes_the_corrected_projection_unchanged(jitter):
    """A free block translating uniformly has no divergence: the corrected
    projection leaves it as it is, while the plain K (whose weak divergence
    counts the surface's truncation as a flux) changes it by more than 10 %."""
    approx, x, vol, sf = tank_block(jitter)
    n = len(x)
    b = FS.boundary(approx, FREE, CFG, x, vol, sf, DX, 0.75)
    u = np.tile([1.0, 0.3], (n, 1))
    rho = np.full(n, RHO0)
    s = lu_solver()
    r = project(sf, vol, rho, u, 1e-3, b.surface, np.zeros(n), s, xi=b.xi)
    assert np.abs(r.velocity - u).max() < 1e-10
    plain = lu_solver(symmetric=True)
    rp = project(sf, vol, rho, u, 1e-3, b.surface, np.zeros(n), plain)
    assert np.abs(rp.velocity - u).max() > 0.1
    s.destroy()
    plain.destroy()


@pytest.mark.parametrize("jitter", [0.0, 0.15])
def test_tank_at_rest_keeps_the_hydrostatic_pressure(jitter):
    """In the tank, gravity over one step projected with the corrected
    operator gives the exact p = rho0 g (y_s - y) (Dirichlet at the top
    row) and zero velocity: the trial gradients reproduce the linear field."""
    approx, x, vol, sf = tank_block(jitter)
    n = len(x)
    b = FS.boundary(approx, TANK, CFG, x, vol, sf, DX, 0.75)
    ys = x[b.surface, 1].mean()
    exact = RHO0 * G * (ys - x[:, 1])
    dt = 1e-3
    s = lu_solver()
    r = project(sf, vol, np.full(n, RHO0), dt * np.tile([0.0, -G], (n, 1)), dt,
                b.surface, exact, s, xi=b.xi)
    assert np.abs(r.pressure - exact).max() < 1e-9 * RHO0 * G
    assert np.abs(r.velocity).max() < 1e-9 * G * dt
    s.destroy()


@pytest.mark.parametrize("jitter", [0.0, 0.15])
def test_flow_along_the_floor_passes_unchanged(jitter):
    """A layer sliding uniformly along the floor (one mirror plane; its
    ends free surfaces) has no flux into the wall: the corrected projection
    leaves it unchanged, the wall flux taken along the plane's normal."""
    approx, x, vol, sf = tank_block(jitter, height=0.4)
    n = len(x)
    floor = NS(mirror_planes=TANK.mirror_planes[2:], mirror_corners=[])
    b = FS.boundary(approx, floor, CFG, x, vol, sf, DX, 0.75)
    u = np.tile([0.5, 0.0], (n, 1))
    s = lu_solver()
    r = project(sf, vol, np.full(n, RHO0), u, 1e-3, b.surface, np.zeros(n), s, xi=b.xi)
    assert np.abs(r.velocity - u).max() < 1e-10
    s.destroy()
