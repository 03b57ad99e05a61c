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
gradients (:func:`operator_csr`, the pattern of the consistent mass (42)
with ``grad N`` in place of ``N``) and solved by :class:`PressureSolver`
(KSP prefix ``pressure_``, default CG + GAMG).
"""
from __future__ import annotations

import numba
import numpy as np
from petsc4py import PETSc

from .mass import global_rows, reason_name
from .shape_functions import by_node, csr_rows, pair_pattern


class PressureSolveError(RuntimeError):
    """The pressure KSP did not converge."""


def point_rows(sf) -> np.ndarray:
    """The quadrature point of each stored pair of ``sf`` (CSR rows), kept
    on ``sf`` for its other callers."""
    rows = getattr(sf, "_point_rows", None)
    if rows is None or len(rows) != len(sf.indices):
        rows = sf._point_rows = csr_rows(sf.indptr)
    return rows


@numba.njit(cache=True)
def sorted_order(ptr, cols):
    """Sorted columns and the order of the entries that sorts each row of
    a square CSR whose pattern is symmetric: two transpositions, O(nnz)."""
    n = ptr.shape[0] - 1
    # each column's rows, with the entries they come from; then the same
    # again, which lists each row's columns in order
    tptr, tcol, tsrc = by_node(ptr, cols, n)
    _, out, tq = by_node(tptr, tcol, n)
    order = tsrc[tq]
    out = out.astype(np.int32)
    return out, order


@numba.njit(cache=True, fastmath=True)
def operator_rows(indptr, indices, N, dNx, dNy, Nd, coef, c_r, n, n_rows):
    """Rows 0..n_rows-1 of the parts of the pressure operator, in one pass
    over the pairs of quadrature points (columns unsorted; the pattern of
    :func:`gsph.mass.mass_rows`): ``K = sum_k coef_k grad N_i . grad N_j``,
    ``C^x, C^y = sum_k coef_k N_i dN_j/dx, dN_j/dy`` and ``R = sum_k c_r,k
    Nd_i Nd_j`` (``Nd = N - I``)."""
    mptr, tptr, trow, tpos = pair_pattern(indptr, indices, n, n_rows)
    nnz = mptr[n_rows]
    mind = np.empty(nnz, dtype=np.int32)
    K = np.zeros(nnz)
    Cx = np.zeros(nnz)
    Cy = np.zeros(nnz)
    R = np.zeros(nnz)
    slot = np.full(n, -1, dtype=np.int64)
    for i in range(n_rows):
        pos = mptr[i]
        for t in range(tptr[i], tptr[i + 1]):
            k = trow[t]
            q = tpos[t]
            gx = coef[k] * dNx[q]
            gy = coef[k] * dNy[q]
            ni = coef[k] * N[q]
            ri = c_r[k] * Nd[q]
            for p in range(indptr[k], indptr[k + 1]):
                j = indices[p]
                s = slot[j]
                if s < mptr[i]:
                    s = pos
                    slot[j] = s
                    mind[s] = j
                    pos += 1
                K[s] += gx * dNx[p] + gy * dNy[p]
                Cx[s] += ni * dNx[p]
                Cy[s] += ni * dNy[p]
                R[s] += ri * Nd[p]
    return mptr, mind, K, Cx, Cy, R


def operator_csr(sf, coef, n: int, n_rows: int, xi=None, penalty: float = 0.0):
    """CSR (columns unsorted) of rows ``0..n_rows-1`` of the pressure
    operator over ``n`` nodes, and of its symmetric part on the same
    pattern: ``(ptr, cols, A, S)``.  ``S = K + beta R`` (``penalty`` beta,
    :func:`value_weights`); with ``xi`` the Petrov-Galerkin ``A = S +
    diag(xi) N^T W rho^-1 G`` (the test functions with the corrected
    gradients ``grad N_i + xi_i N_i``, :mod:`gsph.free_surface`: ``D~ =
    D + diag(xi) N^T W``), else ``A = S``."""
    coef = np.ascontiguousarray(coef, dtype=float)
    Nd, c_r = value_weights(sf, coef)
    ptr, cols, K, Cx, Cy, R = operator_rows(sf.indptr, sf.indices, sf.N, sf.dNx, sf.dNy,
                                            Nd, coef, c_r, n, n_rows)
    sym = K + penalty * R if penalty > 0.0 else K
    if xi is None:
        return ptr, cols, sym, sym
    rows = csr_rows(ptr)
    return ptr, cols, sym + xi[rows, 0] * Cx + xi[rows, 1] * Cy, sym


def value_weights(sf, coef):
    """``R = (I - N)^T diag(c) (I - N)``, ``c_k = coef_k sum_j |grad N_j(x_k)|^2``
    (of the scale of K's diagonal), as ``N - I`` along the CSR (the points
    are the nodes: nodal quadrature) and ``c``.  R penalises parameters
    that differ from the values they interpolate: the MLS functions map
    the parameters' rough modes to almost no field (N and K have
    eigenvalues 1e-3 of the smooth modes' on a lattice), which the solve
    would leave undetermined; R is zero on linear fields, which linear MLS
    reproduces with parameters equal to values, so the hydrostatic
    pressure stays exact."""
    rows = point_rows(sf)
    Nd = sf.N - (sf.indices == rows)
    g2 = np.bincount(rows, weights=sf.dNx ** 2 + sf.dNy ** 2, minlength=sf.n_points)
    return Nd, np.asarray(coef, dtype=float) * g2


def dirichlet_scale(ptr, ind, val, n_rows: int, rows=None) -> float:
    """The diagonal of the Dirichlet rows: the mean of the operator's
    diagonal (of the scale of its other rows, for the preconditioner)."""
    rows = csr_rows(ptr) if rows is None else rows
    d = val[rows == ind]
    return float(np.abs(d).mean()) if len(d) else 1.0


def with_dirichlet(ptr, ind, val, fixed: np.ndarray, n_rows: int, scale: float,
                   rows=None):
    """The rows of the ``fixed`` nodes (a mask over the columns) set to
    ``scale`` on the diagonal and zero elsewhere, and their columns zeroed
    in the other rows (the known values move to the right-hand side,
    :func:`dirichlet_rhs`): a symmetric operator stays symmetric."""
    rows = csr_rows(ptr) if rows is None else rows
    out = np.array(val)
    out[fixed[:n_rows][rows] | fixed[ind]] = 0.0
    out[fixed[:n_rows][rows] & (rows == ind)] = scale
    return out


def dirichlet_rhs(ptr, ind, val, b, fixed, p_fixed, n_rows: int, scale: float):
    """The right-hand side with the Dirichlet values ``p_fixed`` (over the
    columns, read where ``fixed``): ``b_i -= A_ij p_j`` for the free rows,
    ``b_i = scale p_i`` for the fixed ones (``val``: the operator before
    :func:`with_dirichlet`)."""
    rows = csr_rows(ptr)
    pf = np.where(fixed, p_fixed, 0.0)
    known = fixed[ind] & ~fixed[:n_rows][rows]
    out = np.array(b, dtype=float)
    out -= np.bincount(rows[known], weights=val[known] * pf[ind[known]], minlength=n_rows)
    fr = fixed[:n_rows]
    out[fr] = scale * pf[:n_rows][fr]
    return out


def weak_divergence(sf, W, u, n: int) -> np.ndarray:
    """``(D u)_i = sum_k W_k grad N_i(x_k) . u_k`` over ``n`` nodes, ``u``
    given at the quadrature points."""
    rows = point_rows(sf)
    flux = W[rows] * (sf.dNx * u[rows, 0] + sf.dNy * u[rows, 1])
    return np.bincount(sf.indices, weights=flux, minlength=n)[:n]


def corrected_divergence(sf, W, u, n: int, xi) -> np.ndarray:
    """``(D~ u)_i = (D u)_i + xi_i . sum_k W_k N_i(x_k) u_k``: the weak
    divergence with the corrected test gradients (:func:`corrected_csr`)."""
    rows = point_rows(sf)
    wn = W[rows] * sf.N
    m = [np.bincount(sf.indices, weights=wn * u[rows, c], minlength=n)[:n] for c in (0, 1)]
    return weak_divergence(sf, W, u, n) + xi[:n, 0] * m[0] + xi[:n, 1] * m[1]


def gradient(sf, p) -> np.ndarray:
    """``(G p)_k = sum_j grad N_j(x_k) p_j`` at the quadrature points."""
    rows = point_rows(sf)
    pj = p[sf.indices]
    nq = sf.n_points
    return np.column_stack([np.bincount(rows, weights=sf.dNx * pj, minlength=nq),
                            np.bincount(rows, weights=sf.dNy * pj, minlength=nq)])


class PressureSolver:
    """Assembles the pressure operator with its Dirichlet rows and solves
    ``A p = b`` with KSP (prefix ``pressure_``; rtol 1e-10, the previous
    pressure as the initial guess): the symmetric K with CG + GAMG, the
    corrected (Petrov-Galerkin) operator with GMRES + GAMG.  Collective on
    ``comm``."""

    def __init__(self, comm=PETSc.COMM_SELF, rtol: float = 1e-10, symmetric: bool = True,
                 symmetric_pc: bool = True):
        self.comm = comm
        self.symmetric = symmetric
        self.symmetric_pc = symmetric_pc
        self.rtol = rtol
        self.ksp = self._new_ksp()
        self.mat = self.pmat = None
        self._size = None
        self.iterations: list[int] = []
        self.residuals: list[float] = []

    def _new_ksp(self):
        ksp = PETSc.KSP().create(comm=self.comm)
        ksp.setOptionsPrefix("pressure_")
        ksp.setType(PETSc.KSP.Type.CG if self.symmetric else PETSc.KSP.Type.GMRES)
        ksp.getPC().setType(PETSc.PC.Type.GAMG)
        ksp.setTolerances(rtol=self.rtol, atol=1e-300, divtol=1e300, max_it=5000)
        ksp.setInitialGuessNonzero(True)
        ksp.setFromOptions()
        return ksp

    def assemble(self, sf, coef, fixed, n: int, rows: int | None = None,
                 columns=None, n_global: int | None = None, xi=None,
                 penalty: float = 0.0):
        """The operator A of :func:`operator_csr` over ``n`` nodes
        with the ``fixed`` rows Dirichlet; on several ranks the first
        ``rows`` nodes are this rank's (complete rows), ``columns`` their
        global numbers.  Returns the CSR before the Dirichlet rows and the
        Dirichlet diagonal (for :func:`dirichlet_rhs`)."""
        if self.mat is not None:
            self.mat.destroy()
        local = n if columns is None else rows
        changed = self._size is not None and self._size != local
        if self.comm.tompi4py().allreduce(changed, op=_lor()):   # on every rank
            self.ksp.destroy()      # new local sizes (migration): a new KSP
            self.ksp = self._new_ksp()
        self._size = local
        fixed = np.asarray(fixed, dtype=bool)
        ptr, ind, val, sym = operator_csr(sf, coef, n, local, xi, penalty)
        rows = csr_rows(ptr)
        scale = dirichlet_scale(ptr, ind, val, local, rows)
        kd = with_dirichlet(ptr, ind, val, fixed, local, scale, rows)
        if columns is None:        # one rank: the pattern is symmetric
            gind, order = sorted_order(ptr, ind)
            sort = lambda a: a[order]      # noqa: E731
        else:
            cols = np.ascontiguousarray(columns, np.int64)
            sort = lambda a: global_rows(ptr, ind, a, cols)[1]     # noqa: E731
            gind = global_rows(ptr, ind, kd, cols)[0]
        gval = sort(kd)
        self._csr = (ptr, gind, gval)
        if columns is None:       # the Mat uses the arrays in place: kept alive
            self.mat = PETSc.Mat().createAIJWithArrays(size=(n, n), csr=self._csr,
                                                       comm=self.comm)
        else:
            self.mat = PETSc.Mat().createAIJ(size=((local, n_global), (local, n_global)),
                                             csr=self._csr, comm=self.comm)
        self.mat.assemble()
        pmat = self.mat
        if xi is None:
            self.mat.setOption(PETSc.Mat.Option.SPD, True)
        elif self.symmetric_pc:     # the preconditioner built on K + beta R
            self._pcsr = (ptr, gind, sort(with_dirichlet(ptr, ind, sym, fixed, local, scale,
                                                         rows)))
            size = n if columns is None else n_global
            pmat = (PETSc.Mat().createAIJWithArrays(size=(n, n), csr=self._pcsr,
                                                    comm=self.comm) if columns is None else
                    PETSc.Mat().createAIJ(size=((local, size), (local, size)),
                                          csr=self._pcsr, comm=self.comm))
            pmat.assemble()
            pmat.setOption(PETSc.Mat.Option.SPD, True)
        if not self.comm.tompi4py().allreduce(bool(fixed[:local].any()), op=_lor()):
            # a closed domain: K's null space is the constants, and D's
            # right-hand sides are consistent with it (sum_i grad N_i = 0)
            ns = PETSc.NullSpace().create(constant=True, comm=self.comm)
            self.mat.setNullSpace(ns)
            ns.destroy()
        self.ksp.setOperators(self.mat, pmat)
        if self.pmat is not None:
            self.pmat.destroy()
        self.pmat = pmat if pmat is not self.mat else None
        return ptr, ind, val, scale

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
            bnorm = bv.norm()
            rv = bv.duplicate()                  # the true residual b - A p
            self.mat.mult(xv, rv)
            rv.aypx(-1.0, bv)
            rnorm = rv.norm()
            rv.destroy()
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
        for m in (self.mat, self.pmat):
            if m is not None:
                m.destroy()
        self.ksp.destroy()


def _lor():
    from mpi4py import MPI
    return MPI.LOR
