"""The pressure operator of the projection on a square block of particles
(docs/projection.md): the spectrum of K with and without the value penalty
R, and what one projection does to a uniform translation of a free block
with the plain and the corrected test functions.

    python benchmarks/pressure_operator.py

Linear MLS (RKPM weights), cubic spline, h = 1.3 dx, nodal quadrature, a
20 x 20 block of dx = 0.05, on the lattice and jittered by 0.15 dx.
"""
from __future__ import annotations

import sys
from types import SimpleNamespace as NS

import numpy as np
import petsc4py

petsc4py.init(sys.argv)

from gsph import free_surface as FS          # noqa: E402
from gsph import pressure as P               # noqa: E402
from gsph.approximation import Approximation  # noqa: E402
from gsph.case import lattice                # noqa: E402
from gsph.kernels import BOX_SUPPORT, KERNELS, SUPPORT  # noqa: E402
from gsph.projection import project          # noqa: E402

DX = 0.05
KID = KERNELS["cubic"]
CFG = NS(dim=2, cutoff=SUPPORT * 1.3 * DX, box=BOX_SUPPORT[KID], h=1.3 * DX, kernel_id=KID)
FREE = NS(mirror_planes=[], mirror_corners=[])


def block(jitter: float):
    approx = Approximation(CFG, {"shape": "mls", "weight": "rkpm", "mls_cond_max": 20.0,
                                 "mls_grad_max": 2.0}, None)
    x = lattice(0.0, 1.0, 0.0, 1.0, DX)
    x = x + jitter * DX * np.random.default_rng(1).uniform(-1, 1, x.shape)
    vol = np.full(len(x), DX * DX)
    return approx, x, vol, approx.shape_at(x, x, vol)


def dense(ptr, ind, val, n):
    out = np.zeros((n, n))
    out[np.repeat(np.arange(n), np.diff(ptr)), ind] = val
    return out


def main() -> None:
    print("smallest nonzero eigenvalues of K + beta R (no Dirichlet rows), against "
          "pi^2 dx^2 = %.4f of the first Neumann mode" % (np.pi ** 2 * DX ** 2))
    for jitter in (0.0, 0.15):
        approx, x, vol, sf = block(jitter)
        n = len(x)
        for beta in (0.0, 1.0):
            ptr, ind, val, _ = P.operator_csr(sf, vol, n, n, None, beta)
            ev = np.linalg.eigvalsh(dense(ptr, ind, val, n))
            print(f"  jitter {jitter:4.2f} dx, beta {beta:3.1f}: {ev[1]:.3e} {ev[2]:.3e} "
                  f"{ev[3]:.3e}  largest {ev[-1]:.3f}  condition {ev[-1] / ev[1]:.3g}")
    print("CG + GAMG iterations to rtol 1e-8 for a hydrostatic column (top row "
          "Dirichlet), the symmetric K + beta R")
    for jitter in (0.0, 0.15):
        approx, x, vol, sf = block(jitter)
        n = len(x)
        top = x[:, 1] > x[:, 1].max() - 0.5 * DX
        g = np.tile([0.0, -9.81], (n, 1))
        for beta in (0.0, 1.0):
            s = P.PressureSolver(rtol=1e-8)
            r = project(sf, vol, np.full(n, 1000.0), 1e-3 * g, 1e-3, top, np.zeros(n), s,
                        penalty=beta)
            print(f"  jitter {jitter:4.2f} dx, beta {beta:3.1f}: {r.iterations} iterations")
            s.destroy()
    print("a free block translating at (1, 0.3) m/s, one projection (direct solve): "
          "largest change of a particle's velocity")
    for jitter in (0.0, 0.15):
        approx, x, vol, sf = block(jitter)
        n = len(x)
        b = FS.boundary(approx, FREE, CFG, x, vol, sf, DX, 0.75)
        u = np.tile([1.0, 0.3], (n, 1))
        for name, xi in (("plain", None), ("corrected", b.xi)):
            s = P.PressureSolver(symmetric=xi is None, rtol=1e-12, symmetric_pc=False)
            s.ksp.setType("gmres")
            s.ksp.getPC().setType("lu")
            r = project(sf, vol, np.full(n, 1000.0), u, 1e-3, b.surface, np.zeros(n), s,
                        xi=xi, penalty=1.0)
            print(f"  jitter {jitter:4.2f} dx, {name:9s}: {np.abs(r.velocity - u).max():.3e} m/s")
            s.destroy()


if __name__ == "__main__":
    main()
