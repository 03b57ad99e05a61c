"""The pressure Poisson equation of the projection scheme, on the Galerkin
MLS shape functions.

The pressure is approximated as every field is, ``p(x) = sum_j N_j(x) p_j``.
With the quadrature points ``x_k`` and weights ``W_k`` of the run (nodal
quadrature: the particles, ``W_k = M_k/rho_k``), the discrete gradient at
the points is ``(G p)_k = sum_j grad N_j(x_k) p_j`` and the discrete
(weak) divergence of point velocities is
``(D u)_i = sum_k W_k grad N_i(x_k) . u_k`` (``D = G^T W``, the weak form
``int grad N_i . u dOmega`` whose natural boundary term carries ``u . n``
at the walls).  The stiffness matrix::

    K_ij = sum_k (W_k / rho_k) grad N_i(x_k) . grad N_j(x_k),   K = D rho^-1 G,

is symmetric and positive semi-definite (``v^T K v = sum_k W_k |G v|_k^2
/ rho_k``), with the constants in its null space (``sum_j grad N_j = 0``,
(16)); rows of free-surface particles become Dirichlet rows ``p_i = p_s``
and make it definite.  It is assembled as a PETSc AIJ Mat from the stored
gradients (:func:`poisson_csr`, the CSR routine of the consistent mass
(42) with ``grad N`` in place of ``N``) and solved by :class:`PressureSolver`
(KSP prefix ``pressure_``, default CG + GAMG).
"""
from __future__ import annotations

import numpy as np
from petsc4py import PETSc

from .mass import consistent_mass_csr, global_rows, mass_rows, reason_name


class PressureSolveError(RuntimeError):
    """The pressure KSP did not converge."""


def point_rows(sf) -> np.ndarray:
    """The quadrature point of each stored pair of ``sf`` (CSR rows)."""
    return np.repeat(np.arange(sf.n_points), np.diff(sf.indptr))


def poisson_csr(sf, coef, n: int, n_rows: int | None = None):
    """CSR ``(ptr, ind, val)`` of ``K = G^T diag(coef) G`` over ``n`` nodes,
    ``coef_k = W_k / rho_k``: rows ``0..n_rows-1`` with unsorted columns
    when ``n_rows`` is given (several ranks), else all rows, sorted.  The
    x and y parts share the pattern of :func:`gsph.mass.mass_rows`, so
    their values add entry by entry."""
    coef = np.ascontiguousarray(coef, dtype=float)
    if n_rows is None:
        ptr, ind, kx = consistent_mass_csr(sf.indptr, sf.indices, sf.dNx, coef, n)
        _, _, ky = consistent_mass_csr(sf.indptr, sf.indices, sf.dNy, coef, n)
    else:
        ptr, ind, kx = mass_rows(sf.indptr, sf.indices, sf.dNx, coef, n, n_rows)
        _, _, ky = mass_rows(sf.indptr, sf.indices, sf.dNy, coef, n, n_rows)
    return ptr, ind, kx + ky


def with_dirichlet(ptr, ind, val, fixed: np.ndarray, n_rows: int):
    """The rows and columns of the ``fixed`` nodes (a mask over the
    columns) zeroed, a row's diagonal kept: ``p_i`` is then its right-hand
    side over ``K_ii``, and the rest of K stays symmetric (the known
    values move to the right-hand side, :func:`dirichlet_rhs`)."""
    rows = np.repeat(np.arange(n_rows), np.diff(ptr))
    out = np.array(val)
    off = (fixed[:n_rows][rows] | fixed[ind]) & (rows != ind)
    out[off] = 0.0
    return out


def dirichlet_rhs(ptr, ind, val, b, fixed, p_fixed, n_rows: int):
    """The right-hand side with the Dirichlet values ``p_fixed`` (over the
    columns, read where ``fixed``): ``b_i -= K_ij p_j`` for the free rows,
    ``b_i = K_ii p_i`` for the fixed ones (``val``: K before
    :func:`with_dirichlet`)."""
    rows = np.repeat(np.arange(n_rows), np.diff(ptr))
    pf = np.where(fixed, p_fixed, 0.0)
    known = fixed[ind] & ~fixed[:n_rows][rows]
    out = np.array(b, dtype=float)
    out -= np.bincount(rows[known], weights=val[known] * pf[ind[known]], minlength=n_rows)
    diag = rows == ind
    fr = fixed[:n_rows]
    kii = np.zeros(n_rows)
    kii[rows[diag]] = val[diag]
    out[fr] = kii[fr] * pf[:n_rows][fr]
    return out


def weak_divergence(sf, W, u, n: int) -> np.ndarray:
    """``(D u)_i = sum_k W_k grad N_i(x_k) . u_k`` over ``n`` nodes, ``u``
    given at the quadrature points."""
    rows = point_rows(sf)
    flux = W[rows] * (sf.dNx * u[rows, 0] + sf.dNy * u[rows, 1])
    return np.bincount(sf.indices, weights=flux, minlength=n)[:n]


def gradient(sf, p) -> np.ndarray:
    """``(G p)_k = sum_j grad N_j(x_k) p_j`` at the quadrature points."""
    rows = point_rows(sf)
    pj = p[sf.indices]
    nq = sf.n_points
    return np.column_stack([np.bincount(rows, weights=sf.dNx * pj, minlength=nq),
                            np.bincount(rows, weights=sf.dNy * pj, minlength=nq)])


class PressureSolver:
    """Assembles K with its Dirichlet rows and solves ``K p = b`` with KSP
    (prefix ``pressure_``; default CG + GAMG, rtol 1e-10, the previous
    pressure as the initial guess).  Collective on ``comm``."""

    def __init__(self, comm=PETSc.COMM_SELF, rtol: float = 1e-10):
        self.comm = comm
        self.ksp = PETSc.KSP().create(comm=comm)
        self.ksp.setOptionsPrefix("pressure_")
        self.ksp.setType(PETSc.KSP.Type.CG)
        self.ksp.getPC().setType(PETSc.PC.Type.GAMG)
        self.ksp.setTolerances(rtol=rtol, atol=1e-300, divtol=1e300, max_it=5000)
        self.ksp.setInitialGuessNonzero(True)
        self.ksp.setFromOptions()
        self.mat = None
        self._size = None
        self.iterations: list[int] = []
        self.residuals: list[float] = []

    def assemble(self, sf, coef, fixed, n: int, rows: int | None = None,
                 columns=None, n_global: int | None = None):
        """K over ``n`` nodes with the ``fixed`` rows Dirichlet; on several
        ranks the first ``rows`` nodes are this rank's (complete rows),
        ``columns`` their global numbers.  Returns the CSR before the
        Dirichlet rows (for :func:`dirichlet_rhs`)."""
        if self.mat is not None:
            self.mat.destroy()
        local = n if columns is None else rows
        if self._size is not None and self._size != local:
            self.ksp.reset()
            self.ksp.setFromOptions()
        self._size = local
        fixed = np.asarray(fixed, dtype=bool)
        if columns is None:
            ptr, ind, val = poisson_csr(sf, coef, n)
            self._csr = (ptr, ind, with_dirichlet(ptr, ind, val, fixed, n))
            self.mat = PETSc.Mat().createAIJWithArrays(size=(n, n), csr=self._csr,
                                                       comm=self.comm)
        else:
            ptr, ind, val = poisson_csr(sf, coef, n, rows)
            kd = with_dirichlet(ptr, ind, val, fixed, rows)
            gind, gval = global_rows(ptr, ind, kd, np.ascontiguousarray(columns, np.int64))
            self.mat = PETSc.Mat().createAIJ(size=((rows, n_global), (rows, n_global)),
                                             csr=(ptr, gind, gval), comm=self.comm)
        self.mat.assemble()
        self.mat.setOption(PETSc.Mat.Option.SPD, True)
        if not self.comm.tompi4py().allreduce(bool(fixed.any()), op=_lor()):
            # a closed domain: K's null space is the constants, and D's
            # right-hand sides are consistent with it (sum_i grad N_i = 0)
            ns = PETSc.NullSpace().create(constant=True, comm=self.comm)
            self.mat.setNullSpace(ns)
            ns.destroy()
        self.ksp.setOperators(self.mat)
        return ptr, ind, val

    def solve(self, b: np.ndarray, guess: np.ndarray) -> np.ndarray:
        """``K p = b`` from ``guess``; raises :class:`PressureSolveError`
        with the converged reason if KSP fails."""
        n = len(b)
        bv = PETSc.Vec().createWithArray(np.array(b, dtype=float), comm=self.comm)
        xv = PETSc.Vec().createWithArray(np.array(guess, dtype=float), comm=self.comm)
        try:
            self.ksp.solve(bv, xv)
            reason = self.ksp.getConvergedReason()
            its = self.ksp.getIterationNumber()
            rnorm = self.ksp.getResidualNorm()
            bnorm = bv.norm()
            if reason < 0:
                raise PressureSolveError(
                    f"pressure KSP did not converge: reason {reason_name(reason)} after "
                    f"{its} iterations (residual {rnorm:.3e}, |b| {bnorm:.3e}); tune "
                    f"-pressure_ksp_* / -pressure_pc_*")
            self.iterations.append(its)
            self.residuals.append(rnorm / bnorm if bnorm > 0 else 0.0)
            return np.array(xv.getArray()[:n])
        finally:
            bv.destroy()
            xv.destroy()

    def destroy(self) -> None:
        if self.mat is not None:
            self.mat.destroy()
        self.ksp.destroy()


def _lor():
    from mpi4py import MPI
    return MPI.LOR
