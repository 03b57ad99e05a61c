"""Mass treatments (55)-(59).

- ``consistent``: ``m_ij = sum_k rho_k N_i(x_k) N_j(x_k) W_k`` (42)/(45),
  i.e. ``M = N^T diag(rho W) N`` with N the (quadrature points x nodes) shape
  matrix; assembled as a sparse PETSc AIJ Mat (CSR built in numba) and
  ``M a = F`` solved per velocity component by a KSP with prefix ``mass_``
  (default CG + Jacobi, rtol 1e-12, the previous acceleration as the
  initial guess).  A KSP that does not converge raises
  :class:`MassSolveError` with its converged reason.
- ``lumped``: row sum (56) ``M_i = sum_j m_ij = sum_k rho_k N_i(x_k) W_k``
  (computed in the force loop), so that ``sum_i M_i = M`` (57) for shape
  functions that form a partition of unity.
- ``physical`` (58): ``M_i`` = the particle masses.
"""
from __future__ import annotations

import numba
import numpy as np
from petsc4py import PETSc

MASS_TYPES = ("consistent", "lumped", "physical")


class MassSolveError(RuntimeError):
    """The consistent-mass KSP did not converge."""


@numba.njit(cache=True)
def _transpose(indptr, indices, n_cols):
    nnz = indices.shape[0]
    tptr = np.zeros(n_cols + 1, dtype=np.int64)
    for p in range(nnz):
        tptr[indices[p] + 1] += 1
    for c in range(n_cols):
        tptr[c + 1] += tptr[c]
    fill = tptr[:-1].copy()
    trow = np.empty(nnz, dtype=np.int64)
    tpos = np.empty(nnz, dtype=np.int64)
    nq = indptr.shape[0] - 1
    for k in range(nq):
        for p in range(indptr[k], indptr[k + 1]):
            c = indices[p]
            trow[fill[c]] = k
            tpos[fill[c]] = p
            fill[c] += 1
    return tptr, trow, tpos


@numba.njit(cache=True, fastmath=True)
def consistent_mass_csr(indptr, indices, N, coef, n):
    """CSR of ``M = N^T diag(coef) N`` (42), ``coef_k = rho_k W_k``.

    Row i collects every j sharing a quadrature point with i.  Two passes
    (pattern count, then fill) with a dense marker; O(sum_k n_k^2)."""
    mptr, mind, mval = mass_rows(indptr, indices, N, coef, n, n)
    # PETSc AIJ wants sorted columns: M is symmetric, so its transpose built
    # by scanning the rows in order is M itself with sorted rows (O(nnz))
    fill = mptr[:-1].astype(np.int64)
    tind = np.empty_like(mind)
    tval = np.empty_like(mval)
    for i in range(n):
        for p in range(mptr[i], mptr[i + 1]):
            j = mind[p]
            q = fill[j]
            tind[q] = i
            tval[q] = mval[p]
            fill[j] += 1
    return mptr, tind, tval


@numba.njit(cache=True)
def global_rows(mptr, mind, mval, columns):
    """The rows of :func:`mass_rows` with columns mapped through
    ``columns`` (local -> PETSc global) and sorted within each row."""
    gind = np.empty(mind.shape[0], dtype=np.int32)
    gval = np.empty_like(mval)
    for i in range(mptr.shape[0] - 1):
        a, b = mptr[i], mptr[i + 1]
        cols = columns[mind[a:b]]
        order = np.argsort(cols)
        for p in range(b - a):
            gind[a + p] = cols[order[p]]
            gval[a + p] = mval[a + order[p]]
    return gind, gval


@numba.njit(cache=True, fastmath=True)
def mass_rows(indptr, indices, N, coef, n, n_rows):
    """Rows 0..n_rows-1 of ``M = N^T diag(coef) N`` (42) over ``n``
    nodes, columns unsorted."""
    tptr, trow, tpos = _transpose(indptr, indices, n)
    marker = np.full(n, -1, dtype=np.int64)
    mptr = np.zeros(n_rows + 1, dtype=np.int32)
    for i in range(n_rows):
        cnt = 0
        for t in range(tptr[i], tptr[i + 1]):
            k = trow[t]
            for p in range(indptr[k], indptr[k + 1]):
                j = indices[p]
                if marker[j] != i:
                    marker[j] = i
                    cnt += 1
        mptr[i + 1] = mptr[i] + cnt
    mind = np.empty(mptr[n_rows], dtype=np.int32)
    mval = np.zeros(mptr[n_rows])
    slot = np.full(n, -1, dtype=np.int64)
    for i in range(n_rows):
        pos = mptr[i]
        start = pos
        for t in range(tptr[i], tptr[i + 1]):
            k = trow[t]
            cik = coef[k] * N[tpos[t]]
            for p in range(indptr[k], indptr[k + 1]):
                j = indices[p]
                s = slot[j]
                if s < start:
                    s = pos
                    slot[j] = s
                    mind[s] = j
                    pos += 1
                mval[s] += cik * N[p]
    return mptr, mind, mval


class ConsistentMass:
    """Assembles (42) into a PETSc AIJ Mat and solves M a = F with KSP
    (prefix ``mass_``).  Collective on ``comm``."""

    def __init__(self, comm=PETSc.COMM_SELF):
        self.comm = comm
        self.ksp = PETSc.KSP().create(comm=comm)
        self.ksp.setOptionsPrefix("mass_")
        self.ksp.setType(PETSc.KSP.Type.CG)
        self.ksp.getPC().setType(PETSc.PC.Type.JACOBI)
        self.ksp.setTolerances(rtol=1e-12, atol=1e-300, divtol=1e300, max_it=10000)
        self.ksp.setInitialGuessNonzero(True)
        self.ksp.setFromOptions()
        if self.ksp.getType() == PETSc.KSP.Type.PREONLY:   # direct solve
            self.ksp.setInitialGuessNonzero(False)
        self.mat = None
        self._size = None
        self.iterations: list[int] = []

    def assemble(self, indptr, indices, N, coef, n, rows=None, columns=None,
                 n_global=None) -> PETSc.Mat:
        """M from the quadrature points' shape functions over ``n`` nodes.
        On several ranks: the ``rows`` first nodes are this rank's (complete
        rows, the ghost quadrature points included), ``columns`` maps the
        ``n`` nodes to PETSc global rows, ``n_global`` the global size."""
        if self.mat is not None:
            self.mat.destroy()
        local = n if columns is None else rows
        if self._size is not None and self._size != local:
            self.ksp.reset()        # new local size (migration, inflow, outflow)
            self.ksp.setFromOptions()
        self._size = local
        if columns is None:
            mptr, mind, mval = consistent_mass_csr(indptr, indices, N, coef, n)
            # the Mat uses the CSR arrays in place (no copy): keep them alive
            self._csr = (mptr, mind, mval)
            self.mat = PETSc.Mat().createAIJWithArrays(size=(n, n), csr=self._csr,
                                                       comm=self.comm)
        else:
            mptr, mind, mval = mass_rows(indptr, indices, N, coef, n, rows)
            gind, gval = global_rows(mptr, mind, mval,
                                     np.ascontiguousarray(columns, dtype=np.int64))
            self.mat = PETSc.Mat().createAIJ(size=((rows, n_global), (rows, n_global)),
                                             csr=(mptr, gind, gval), comm=self.comm)
        self.mat.assemble()
        self.ksp.setOperators(self.mat)
        return self.mat

    def solve(self, F: np.ndarray, a: np.ndarray) -> np.ndarray:
        """Solve M a_c = F_c for each column c; ``a`` holds the initial guess
        and is overwritten.  Raises MassSolveError if KSP diverges."""
        n, m = F.shape
        b = PETSc.Vec().createWithArray(np.empty(n), comm=self.comm)
        x = PETSc.Vec().createWithArray(np.empty(n), comm=self.comm)
        out = np.empty_like(F)
        its = 0
        for c in range(m):
            b.getArray()[:] = F[:, c]
            x.getArray()[:] = a[:, c]
            self.ksp.solve(b, x)
            reason = self.ksp.getConvergedReason()
            if reason < 0:
                raise MassSolveError(
                    f"mass KSP did not converge: reason {reason_name(reason)} "
                    f"after {self.ksp.getIterationNumber()} iterations "
                    f"(component {c}); tune -mass_ksp_* / -mass_pc_* (with nodal "
                    f"quadrature the cubic spline makes M near-singular: try "
                    f"-gsph_kernel wendland2 -mass_pc_type icc -gsph_cfl 0.05)")
            its += self.ksp.getIterationNumber()
            out[:, c] = x.getArray()
        self.iterations.append(its / m)
        b.destroy()
        x.destroy()
        return out

    def destroy(self):
        if self.mat is not None:
            self.mat.destroy()
        self.ksp.destroy()


def reason_name(reason: int) -> str:
    for k, v in PETSc.KSP.ConvergedReason.__dict__.items():
        if not k.startswith("_") and v == reason:
            return f"{k} ({reason})"
    return str(reason)
