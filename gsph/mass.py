"""Mass treatments (55)-(59).

- ``consistent``: ``m_ij = sum_k rho_k N_i(x_k) N_j(x_k) W_k`` (42)/(45),
  i.e. ``M = N^T D N``, ``D = diag(rho W)``, with N the (quadrature points x
  nodes) shape matrix.  By default ``M a = F`` takes a few iterations
  preconditioned by the row sums (:mod:`gsph.mass_iterated`), bounded on
  the rough modes a converged solve amplifies.  The converged solves, here,
  run a KSP per velocity component with prefix ``mass_`` (rtol 1e-12, the
  previous acceleration as the initial guess) in one of two ways:

  - ``factored`` (nodal quadrature, where N is square): ``N^T y = F`` then
    ``N a = D^-1 y``, two solves with the shape matrix itself (PETSc AIJ,
    ``KSPSolveTranspose`` for the first; default GMRES + ILU(0), block
    Jacobi + ILU(0) on several ranks).  M is never formed: no O(sum_k n_k^2)
    assembly, and each solve sees cond(N) ~ cond(M)^(1/2).  (The cubic
    spline's near-singular nodal M on a 10k dam-break cloud jittered by
    0.1 dx: CG + ICC not converged in 3000 iterations, the factored
    GMRES + ILU in 56 per solve; on the exact lattice N is singular and
    GMRES breaks down.)
  - ``assembled`` (every quadrature): M as a sparse AIJ Mat (CSR built in
    numba), default CG + ICC(0) (block Jacobi + ICC(0) on several ranks).

  A KSP that does not converge raises :class:`MassSolveError` with its
  converged reason.
- ``lumped``: row sum (56) ``M_i = sum_j m_ij = sum_k rho_k N_i(x_k) W_k``
  (computed in the force loop), so that ``sum_i M_i = M`` (57) for shape
  functions that form a partition of unity.
- ``physical`` (58): ``M_i`` = the particle masses.
"""
from __future__ import annotations

import numba
import numpy as np
from petsc4py import PETSc

from .shape_functions import pair_pattern

MASS_TYPES = ("consistent", "lumped", "physical")
MASS_SOLVERS = ("auto", "factored", "assembled")    # the converged solves


class MassSolveError(RuntimeError):
    """The consistent-mass KSP did not converge."""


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
    """The CSR rows ``(mptr, mind, mval)`` with columns mapped through
    ``columns`` (local -> PETSc global) and sorted within each row
    (insertion sort: the rows are short)."""
    gind = np.empty(mind.shape[0], dtype=np.int32)
    gval = np.empty_like(mval)
    for i in range(mptr.shape[0] - 1):
        a, b = mptr[i], mptr[i + 1]
        for p in range(a, b):
            c = columns[mind[p]]
            v = mval[p]
            q = p
            while q > a and gind[q - 1] > c:
                gind[q] = gind[q - 1]
                gval[q] = gval[q - 1]
                q -= 1
            gind[q] = c
            gval[q] = v
    return gind, gval


@numba.njit(cache=True, fastmath=True)
def mass_rows(indptr, indices, N, coef, n, n_rows):
    """Rows 0..n_rows-1 of ``M = N^T diag(coef) N`` (42) over ``n``
    nodes, columns unsorted."""
    mptr, tptr, trow, tpos = pair_pattern(indptr, indices, n, n_rows)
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


def shape_matrix(indptr, indices, N, rows, columns=None, n_global=None,
                 comm=PETSc.COMM_SELF, n_columns=None) -> tuple[PETSc.Mat, tuple]:
    """The rows ``0..rows-1`` of the shape matrix ``N_kj = N_j(x_k)`` as a
    PETSc AIJ Mat: serial (``columns`` None) over ``n_columns`` nodes
    (default ``rows``: square); on several ranks this rank's rows with the
    nodes' columns mapped through ``columns`` (local -> PETSc global) of
    ``n_global`` (square).  Returns the Mat and its CSR arrays, which a
    serial Mat uses in place: keep them alive as long as the Mat."""
    ip = np.ascontiguousarray(indptr[:rows + 1], dtype=np.int32)
    n_columns = rows if n_columns is None else n_columns
    if columns is None:
        columns = np.arange(n_columns, dtype=np.int64)
    # rows sorted by column, as AIJ wants them
    ind, val = global_rows(ip, indices[:ip[-1]], N[:ip[-1]],
                           np.ascontiguousarray(columns, dtype=np.int64))
    if comm.getSize() == 1:
        A = PETSc.Mat().createAIJWithArrays(size=(rows, n_columns), csr=(ip, ind, val),
                                            comm=comm)
    else:
        A = PETSc.Mat().createAIJ(size=((rows, n_global), (rows, n_global)),
                                  csr=(ip, ind, val), comm=comm)
    A.assemble()
    return A, (ip, ind, val)


class ConsistentMass:
    """Solves (42) M a = F with KSP (prefix ``mass_``), ``solver`` =
    ``factored`` (two solves with the shape matrix; nodal quadrature) or
    ``assembled`` (M as a PETSc AIJ Mat).  Collective on ``comm``."""

    def __init__(self, comm=PETSc.COMM_SELF, solver: str = "assembled"):
        if solver not in MASS_SOLVERS[1:]:
            raise ValueError(f"mass solver {solver!r}: valid choices: "
                             f"{', '.join(MASS_SOLVERS[1:])}")
        self.comm = comm
        self.solver = solver
        self.ksp = PETSc.KSP().create(comm=comm)
        self.ksp.setOptionsPrefix("mass_")
        if solver == "factored":
            # N is not symmetric; the PC is PETSc's default for AIJ: ILU(0),
            # on several ranks block Jacobi with ILU(0) blocks (both have a
            # transpose for KSPSolveTranspose)
            self.ksp.setType(PETSc.KSP.Type.GMRES)
        else:
            self.ksp.setType(PETSc.KSP.Type.CG)
            if comm.getSize() == 1:
                self.ksp.getPC().setType(PETSc.PC.Type.ICC)
            else:
                self.ksp.getPC().setType(PETSc.PC.Type.BJACOBI)
                db = PETSc.Options()
                if not db.hasName("mass_sub_pc_type"):
                    db.setValue("mass_sub_pc_type", "icc")
        self.ksp.setTolerances(rtol=1e-12, atol=1e-300, divtol=1e300, max_it=10000)
        self.ksp.setInitialGuessNonzero(True)
        self.ksp.setFromOptions()
        pc = self.ksp.getPC().getType()
        if solver == "factored" and pc in (PETSc.PC.Type.ICC, PETSc.PC.Type.CHOLESKY):
            raise ValueError(f"-mass_pc_type {pc}: the factored mass solve works with "
                             f"the shape matrix N, which is not symmetric; use a PC for "
                             f"general matrices (ilu, lu, jacobi...) or "
                             f"-gsph_mass_solver assembled")
        if self.ksp.getType() == PETSc.KSP.Type.PREONLY:   # direct solve
            self.ksp.setInitialGuessNonzero(False)
        self.mat = None
        self._size = None
        self.iterations: list[int] = []

    def assemble(self, indptr, indices, N, coef, n, rows=None, columns=None,
                 n_global=None, lumped=None) -> PETSc.Mat:
        """The operator from the quadrature points' shape functions over
        ``n`` nodes: M (assembled) or N (factored, whose points must be the
        nodes).  On several ranks: the ``rows`` first nodes are this rank's
        (complete rows, the halo's quadrature points included), ``columns``
        maps the ``n`` nodes to PETSc global rows, ``n_global`` the global
        size."""
        if self.mat is not None:
            self.mat.destroy()
        local = n if columns is None else rows
        if self._size is not None and self._size != local:
            self.ksp.reset()        # new local size (migration, inflow, outflow)
            self.ksp.setFromOptions()
        self._size = local
        if self.solver == "factored":
            if indptr.shape[0] - 1 < local:
                raise ValueError(f"factored mass solve: {indptr.shape[0] - 1} "
                                 f"quadrature points for {local} nodes (needs "
                                 f"nodal quadrature)")
            self.mat, self._csr = shape_matrix(indptr, indices, N, local, columns,
                                               n_global, self.comm)
            self._d = np.array(coef[:local], dtype=float)
        elif columns is None:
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
        """Solve M a_c = F_c for each column c; ``a`` holds the initial guess.
        Raises MassSolveError if KSP diverges."""
        n, m = F.shape
        b = PETSc.Vec().createWithArray(np.empty(n), comm=self.comm)
        x = PETSc.Vec().createWithArray(np.empty(n), comm=self.comm)
        y = b.duplicate() if self.solver == "factored" else None
        out = np.empty_like(F)
        its = 0
        for c in range(m):
            x.getArray()[:] = a[:, c]
            if y is not None:
                # N^T y = F with the guess y = D N a, then N a = D^-1 y
                self.mat.mult(x, y)
                y.getArray()[:] *= self._d
                b.getArray()[:] = F[:, c]
                its += self._run(self.ksp.solveTranspose, b, y, c)
                b.getArray()[:] = y.getArray() / self._d
            else:
                b.getArray()[:] = F[:, c]
            its += self._run(self.ksp.solve, b, x, c)
            out[:, c] = x.getArray()
        self.iterations.append(its / m)
        for vec in (b, x, y):
            if vec is not None:
                vec.destroy()
        return out

    def _run(self, solve, b, x, c) -> int:
        solve(b, x)
        reason = self.ksp.getConvergedReason()
        if reason < 0:
            other = "assembled" if self.solver == "factored" else "factored"
            raise MassSolveError(
                f"mass KSP did not converge: reason {reason_name(reason)} "
                f"after {self.ksp.getIterationNumber()} iterations (component {c}, "
                f"{self.solver} solver); tune -mass_ksp_* / -mass_pc_* or try "
                f"-gsph_mass_solver {other}")
        return self.ksp.getIterationNumber()

    def destroy(self):
        if self.mat is not None:
            self.mat.destroy()
        self.ksp.destroy()


def reason_name(reason: int) -> str:
    for k, v in PETSc.KSP.ConvergedReason.__dict__.items():
        if not k.startswith("_") and v == reason:
            return f"{k} ({reason})"
    return str(reason)
