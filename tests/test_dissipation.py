"""The Riemann pair dissipation (gsph/dissipation.py): the pair term of
Zhang, Hu & Adams (2017) against a sum written out here, and the identities
that make it a dissipation: momentum kept, power <= 0, nothing on a rigid
motion, in 2D and 3D, and across a periodic side."""
from types import SimpleNamespace

import numpy as np
import pytest

from conftest import make_sim
from gsph import dissipation
from gsph.kernels import CUBIC, WENDLAND2
from gsph.neighbors import neighbor_lists
from gsph.ops import for_dim

H, C0, ETA = 0.013, 7.0, 3.0


def cloud(dim, seed=3, n_side=7):
    """A jittered lattice of spacing h/1.3, densities about 1000, random
    velocities, and its pairs within 2h."""
    rng = np.random.default_rng(seed)
    dx = H / 1.3
    axes = np.meshgrid(*[np.arange(n_side) * dx] * dim, indexing="ij")
    x = np.stack([a.ravel() for a in axes], 1)
    x += 0.2 * dx * rng.uniform(-1, 1, x.shape)
    v = rng.normal(0.0, 2.0, x.shape)
    rho = 1000.0 * (1.0 + 0.01 * rng.normal(size=len(x)))
    vol = dx ** dim * (1.0 + 0.05 * rng.uniform(-1, 1, len(x)))
    ip, ind = neighbor_lists(x, x, 2.0 * H)
    return x, v, rho, vol, SimpleNamespace(indptr=ip, indices=ind)   # the pairs alone


def written_out(x, v, rho, vol, sf, kid, eta=ETA, period=0.0):
    """sum_j -2 m_i m_j beta (U_L - U_R)/(rho_i + rho_j) grad_i W_ij, pair by
    pair; ``period`` > 0: x periodic with it, pairs by the nearest image."""
    dim = x.shape[1]
    kernel_values = for_dim(dim).kernel_values
    f = np.zeros_like(x)
    for i in range(len(x)):
        for j in sf.indices[sf.indptr[i]:sf.indptr[i + 1]]:
            d = x[i] - x[j]
            if period > 0.0:
                d[0] -= period * np.round(d[0] / period)
            r = np.linalg.norm(d)
            if j == i:
                continue
            e = -d / r                                  # from i towards j
            du = v[i] @ e - v[j] @ e                    # U_L - U_R
            beta = min(eta * max(du, 0.0), C0)
            grad = np.array([g[0] for g in kernel_values(kid, *(np.array([c]) for c in d),
                                                            H)[1:]])
            f[i] -= 2 * vol[i] * rho[i] * vol[j] * rho[j] * beta * du / (rho[i] + rho[j]) * grad
    return f


def pair_forces(x, v, rho, vol, sf, kid=WENDLAND2, eta=ETA):
    return dissipation.forces(sf, x, v, vol, rho, len(x), len(x), H, kid, eta, C0,
                              (0.0,) * x.shape[1])


@pytest.mark.parametrize("dim", [2, 3])
@pytest.mark.parametrize("kid", [CUBIC, WENDLAND2])
def test_the_pair_term_is_the_riemann_solvers_dissipation(dim, kid):
    """The compiled sum equals the pair term written out; both branches of
    the limiter occur (doubling eta does not double the sum: the fastest
    pairs stay at beta = c0)."""
    x, v, rho, vol, sf = cloud(dim, n_side=5 if dim == 3 else 7)
    f = pair_forces(x, v, rho, vol, sf, kid)
    ref = written_out(x, v, rho, vol, sf, kid)
    assert np.abs(f - ref).max() < 1e-12 * np.abs(ref).max()
    assert np.abs(f).max() > 0
    assert np.abs(pair_forces(x, v, rho, vol, sf, kid, eta=2 * ETA) - 2 * f).max() > 1e-3 * (
        np.abs(f).max())


@pytest.mark.parametrize("dim", [2, 3])
def test_the_pair_term_keeps_momentum_and_dissipates(dim):
    """F_ji = -F_ij: the forces add up to zero to round-off; their power is
    <= 0 (each pair's part is); a separating field feels nothing."""
    x, v, rho, vol, sf = cloud(dim)
    f = pair_forces(x, v, rho, vol, sf)
    scale = np.abs(f).max()
    assert np.abs(f.sum(0)).max() < 1e-12 * scale * len(x)
    assert (f * v).sum() < 0
    # uniform expansion v = x: every pair separates
    assert np.abs(pair_forces(x, x - x.mean(0), rho, vol, sf)).max() == 0.0
    # compression v = -x: every pair approaches at |x_ij|, the power is < 0
    fc = pair_forces(x, -(x - x.mean(0)), rho, vol, sf)
    assert (fc * -(x - x.mean(0))).sum() < 0


@pytest.mark.parametrize("dim", [2, 3])
def test_a_rigid_motion_feels_no_dissipation(dim):
    """(v_i - v_j) . (x_i - x_j) = 0 for a translation plus a rotation."""
    x, _, rho, vol, sf = cloud(dim)
    rng = np.random.default_rng(5)
    W = rng.normal(size=(dim, dim))
    W = W - W.T                                         # a rotation rate
    v = rng.normal(size=dim) + (x - x.mean(0)) @ W.T
    f = pair_forces(x, v, rho, vol, sf)
    ref = pair_forces(x, rng.normal(0.0, np.abs(v).max(), x.shape), rho, vol, sf)
    assert np.abs(f).max() < 1e-10 * np.abs(ref).max()


def test_the_stage_adds_the_pair_term_to_the_forces():
    """-gsph_riemann eta adds exactly the pair term to (67), and a = F/M_L
    takes it: one evaluation of a jittered dam-break column at a random
    velocity, with and without."""
    out = []
    for eta in (0.0, ETA):
        sim = make_sim("dam_break", gsph_dam_break_nx=8, gsph_delta=0, gsph_shift=0,
                       gsph_riemann=eta)
        try:
            x, v, rho = (np.array(a) for a in sim.unpack(sim.Y))
            rng = np.random.default_rng(7)
            x += 0.2 * sim.cfg.h / 1.3 * rng.uniform(-1, 1, x.shape)
            v = rng.normal(0.0, 0.5, v.shape)
            ev = sim.evaluate(x, v, rho, 0.0)
            sf = ev.shape_particles
            out.append((np.array(ev.force), np.array(ev.acceleration),
                        np.array(ev.lumped_mass), x, v, rho, np.array(sim.mass), sf,
                        sim.cfg))
        finally:
            sim.destroy()
    (f0, a0, _, *_), (f1, a1, lumped, x, v, rho, mass, sf, cfg) = out
    n = len(x)
    ref = dissipation.forces(sf, x, v, mass / rho, rho, n, n, cfg.h, cfg.kernel_id, ETA,
                             cfg.c0, (0.0, 0.0))
    assert np.abs(ref).max() > 1e-3 * np.abs(f0).max()
    assert np.abs((f1 - f0) - ref).max() < 1e-9 * np.abs(f0).max()
    assert np.abs((a1 - a0) - ref / lumped[:, None]).max() < 1e-9 * np.abs(a0).max()


def test_pairs_across_a_periodic_side_take_the_nearest_image():
    """A jittered lattice filling a periodic box in x: pairs found across
    the side by the nearest image give the forces of the same pairs
    written out with the image positions; they still add up to zero."""
    rng = np.random.default_rng(11)
    dx = H / 1.3
    n = 8
    L = n * dx
    axes = np.meshgrid(np.arange(n) * dx, np.arange(5) * dx, indexing="ij")
    x = np.stack([a.ravel() for a in axes], 1) + 0.2 * dx * rng.uniform(-1, 1, (5 * n, 2))
    x[:, 0] %= L
    v = rng.normal(0.0, 2.0, x.shape)
    rho = 1000.0 * (1.0 + 0.01 * rng.normal(size=len(x)))
    vol = np.full(len(x), dx * dx)
    d = x[:, None, :] - x[None, :, :]
    d[..., 0] -= L * np.round(d[..., 0] / L)
    near = (d ** 2).sum(2) < (2.0 * H) ** 2
    ip = np.concatenate([[0], np.cumsum(near.sum(1))])
    ind = np.nonzero(near)[1].astype(np.int64)
    sf = SimpleNamespace(indptr=ip, indices=ind)
    f = dissipation.forces(sf, x, v, vol, rho, len(x), len(x), H, WENDLAND2, ETA, C0,
                           (L, 0.0))
    crossing = np.abs(x[ind, 0] - x[np.repeat(np.arange(len(x)), np.diff(ip)), 0]) > 2 * H
    assert crossing.any()
    ref = written_out(x, v, rho, vol, sf, WENDLAND2, period=L)
    assert np.abs(f - ref).max() < 1e-12 * np.abs(ref).max()
    assert np.abs(f.sum(0)).max() < 1e-12 * np.abs(f).max() * len(x)
