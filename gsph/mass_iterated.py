"""The consistent mass (42) by a polynomial in ``M_L^-1 M``: the default
``-gsph_mass_solver polynomial`` and the ``iterated`` Richardson solve.

``M = N^T D N`` (42)/(45) is a smoothing operator: on the clouds gsph runs,
the spectrum of ``M_L^-1 M`` (M_L the row sums (56)) spans [4e-8, 1] with
the cubic spline and [1.7e-3, 1] with Wendland C2 (nodal quadrature,
h = 1.3 dx, a lattice jittered by 0.1 dx; docs/equations.md).  A converged
solve (:mod:`gsph.mass`) multiplies the rough part of a force by up to
1/lambda_min, and the runs diverge.

Both solves here apply a fixed polynomial ``p`` of ``A = M_L^-1 M`` to the
lumped solution, ``a = p(A) M_L^-1 F``, bounded on (0, 1] whatever the
kernel.  The default (:class:`PolynomialMass`) is ``p(l) = 1 + l - l^2``:
consistent to second order on smooth modes, 1 (the lumped response) on the
roughest, at most 5/4, at the lumped time step.

The iterated solve (:class:`IteratedMass`) is ``k`` Richardson iterations
preconditioned by the row-sum masses, from the lumped solution:

    a_1 = M_L^-1 F,   a_{i+1} = a_i + M_L^-1 (F - M a_i),

i.e. ``a_k = p_k(M_L^-1 M) M_L^-1 F`` with ``p_k(l) = (1 - (1 - l)^k)/l``.
Smooth modes (l near 1) get the consistent answer to ``(1 - l)^k``; rough
ones (l near 0) are amplified by ``p_k <= k`` at most, whatever the kernel.
The iteration is linear in F and starts from the lumped solution each time,
not from the last acceleration: a warm start would go on converging over the
steps and bring the 1/lambda_min amplification back.  ``k = 1`` is the
lumped mass.

Because ``p_k(S) <= k`` in the M_L-norm (S = M_L^-1/2 M M_L^-1/2, whose
eigenvalues lie in (0, 1], as a test checks), the highest frequency of the
linear system is at most ``sqrt(k)`` times the lumped one.  A time step
scaled by ``1/sqrt(k)`` does not hold the dam break's wall foot at k = 2;
:func:`dt_factor` therefore scales it by ``1/k``, what the dam break needs
at k = 2 (gsph.stepping; the runs are in docs/benchmarks.md, "Why the
kernels are written as they are").

M is never formed: each iteration applies ``N`` and ``N^T`` (PETSc AIJ
MatMult / MatMultTranspose of the shape matrix, the quadrature points'
rows) with D = diag(rho W) between; on several ranks the same Mats are
distributed and PETSc moves the ghost values.  The KSP (prefix ``mass_``)
is a Richardson with a shell PC and a fixed iteration count
(``-gsph_mass_iterations``); ``-mass_ksp_type`` may replace it (e.g.
``chebyshev``), at the user's risk.
"""
from __future__ import annotations

import numpy as np
from petsc4py import PETSc

from .mass import ConsistentMass, shape_matrix


def dt_factor(iterations: int) -> float:
    """The time step's factor for ``iterations`` lumped-preconditioned
    iterations: 1/k (module doc: the bound 1/sqrt(k) is not enough on the
    dam break)."""
    return 1.0 / max(1, iterations)


class _Operator:
    """``M x = N^T (D (N x))`` (42), applied with the shape matrix ``N``
    (set by :meth:`IteratedMass.assemble`)."""

    def __init__(self):
        self.N = self.d = self.t = None

    def set(self, N: PETSc.Mat, d: np.ndarray):
        if self.N is not None:
            self.N.destroy()
        if self.t is None or self.t.getSizes() != N.getSizes()[0]:
            if self.t is not None:
                self.t.destroy()
            self.t = N.createVecLeft()
        self.N, self.d = N, d

    def mult(self, mat, x, y):
        self.N.mult(x, self.t)
        self.t.getArray()[:] *= self.d
        self.N.multTranspose(self.t, y)

    def release(self):          # (not destroy: petsc4py calls that on the Mat's)
        for obj in (self.N, self.t):
            if obj is not None:
                obj.destroy()
        self.N = self.t = None


class _Lumped:
    """The preconditioner ``M_L^-1`` (the row sums (56))."""

    def __init__(self):
        self.inv = None

    def apply(self, pc, x, y):
        y.getArray()[:] = x.getArray() * self.inv


class IteratedMass:
    """Solves (42) ``M a = F`` by ``iterations`` lumped-preconditioned
    Richardson iterations (module doc).  Collective on ``comm``; the same
    calls as :class:`gsph.mass.ConsistentMass`."""

    solver = "iterated"
    #: the ``mass_`` KSP's type, and why another ``-mass_pc_type`` is refused
    ksp_type = PETSc.KSP.Type.RICHARDSON
    pc_role = "is preconditioned by the row sums (56)"

    def __init__(self, comm=PETSc.COMM_SELF, iterations: int = 2):
        self.k = int(iterations)
        self.dt_factor = dt_factor(self.k)
        self._start(comm, _Lumped())

    def _start(self, comm, pc_context) -> None:
        """The ``mass_`` KSP of :attr:`ksp_type` with the shell PC
        ``pc_context``, from the options database, and the empty state."""
        self.comm = comm
        self.ksp = PETSc.KSP().create(comm=comm)
        self.ksp.setOptionsPrefix("mass_")
        self.ksp.setType(self.ksp_type)
        self._configure(self.ksp)
        self.ksp.setInitialGuessNonzero(False)   # from the lumped solution
        self._pc = pc_context
        pc = self.ksp.getPC()
        pc.setType(PETSc.PC.Type.PYTHON)
        pc.setPythonContext(self._pc)
        self.ksp.setFromOptions()
        if pc.getType() != PETSc.PC.Type.PYTHON:
            raise ValueError(f"-mass_pc_type {pc.getType()}: the {self.solver} consistent "
                             f"mass {self.pc_role} and never forms M; for another PC use "
                             f"-gsph_mass_solver factored or assembled")
        self._op = _Operator()
        self.mat = None             # the shell Mat M, one per local size
        self._size = None
        self.iterations: list[int] = []

    def _configure(self, ksp) -> None:
        """Exactly k Richardson iterations, no norms."""
        ksp.setNormType(PETSc.KSP.NormType.NONE)
        ksp.setConvergenceTest(lambda ksp, its, rnorm: 0)  # run all k
        ksp.setTolerances(max_it=self.k)

    def assemble(self, indptr, indices, N, coef, n, rows=None, columns=None,
                 n_global=None, lumped=None):
        """The shape matrix of the quadrature points over the ``n`` nodes
        (serial: every point; several ranks: nodal quadrature, this rank's
        ``rows`` points, ``columns`` the nodes' PETSc global rows of
        ``n_global``), D = ``coef`` and the preconditioner's row sums
        ``lumped`` (this rank's nodes)."""
        local = n if columns is None else rows
        nq = indptr.shape[0] - 1 if columns is None else rows
        Nmat, self._csr = shape_matrix(indptr, indices, N, nq, columns, n_global,
                                       self.comm, n_columns=local)
        self._op.set(Nmat, np.array(coef[:nq], dtype=float))
        if self._size != local:     # first call, migration, inflow, outflow
            if self.mat is not None:
                self.mat.destroy()
                self.ksp.reset()
                self.ksp.setFromOptions()
            cols = Nmat.getSizes()[1]                   # (local, global)
            self.mat = PETSc.Mat().createPython((cols, cols), self._op, comm=self.comm)
            self.mat.setUp()
            self.ksp.setOperators(self.mat)
            self._size = local
        self._pc.inv = 1.0 / np.asarray(lumped, dtype=float)
        return self.mat

    def solve(self, F: np.ndarray, a: np.ndarray) -> np.ndarray:
        """``a_k`` (module doc) for each column of ``F``; ``a`` is unused
        (the iteration starts from the lumped solution)."""
        n, m = F.shape
        b, x = self.mat.createVecs()
        out = np.empty_like(F)
        for c in range(m):
            b.getArray()[:] = F[:, c]
            self.ksp.solve(b, x)
            out[:, c] = x.getArray()
        self.iterations.append(self.ksp.getIterationNumber())
        b.destroy()
        x.destroy()
        return out

    def destroy(self):
        if self.mat is not None:
            self.mat.destroy()
            self.mat = None
        self._op.release()
        self.ksp.destroy()


class PolynomialPreconditioner:
    """The preconditioner ``p(A) M_L^-1`` with ``A = M_L^-1 M`` and
    ``p(l) = 1 + l - l^2`` (:class:`PolynomialMass`), by Horner: two
    products with ``M``."""

    def __init__(self):
        self.inv = self.mat = None
        self._z = self._w = None

    def set(self, mat: PETSc.Mat, inv: np.ndarray):
        if self._z is None or self._z.getSizes() != mat.getSizes()[0]:
            for v in (self._z, self._w):
                if v is not None:
                    v.destroy()
            self._z, self._w = mat.createVecRight(), mat.createVecRight()
        self.mat, self.inv = mat, inv

    def apply(self, pc, b, x):
        y = x.getArray()
        y[:] = b.getArray() * self.inv                  # y = M_L^-1 F
        self.mat.mult(x, self._z)
        z = self._z.getArray()
        z *= self.inv                                   # z = A y
        self.mat.mult(self._z, self._w)
        w = self._w.getArray()
        w *= self.inv                                   # w = A^2 y
        y += z - w

    def release(self):
        for v in (self._z, self._w):
            if v is not None:
                v.destroy()
        self._z = self._w = None


class PolynomialMass(IteratedMass):
    """Solves (42) ``M a = F`` approximately by ``a = p(A) M_L^-1 F`` with
    ``A = M_L^-1 M`` and ``p(l) = 1 + l - l^2``: a KSP ``preonly`` whose PC
    applies the polynomial (prefix ``mass_``, as the iterated solve).

    Its residual ``1 - l p(l) = (1 - l)^2 (1 + l)`` vanishes to second order
    at ``l = 1``, as two Richardson iterations' ``(1 - l)^2`` does: smooth
    modes get the consistent answer.  Unlike theirs (``p_2 = 2 - l``, twice
    the lumped gain on the roughest modes), ``p`` is 1 at ``l = 0`` and at
    most 5/4 (at ``l = 1/2``) on (0, 1]: rough forces get the lumped
    mass's response, and the highest frequency rises by at most
    ``sqrt(5/4)``, inside the CFL number's margin, so the time step is the
    lumped one (:data:`dt_factor` 1; the runs are in docs/measurements.md,
    "Consistent mass")."""

    solver = "polynomial"
    ksp_type = PETSc.KSP.Type.PREONLY
    pc_role = "is its own preconditioner"

    def __init__(self, comm=PETSc.COMM_SELF):
        self.k = 2                              # products with M a solve
        self.dt_factor = 1.0
        self._start(comm, PolynomialPreconditioner())

    def _configure(self, ksp) -> None:
        """Nothing: the PC is the whole solve."""

    def assemble(self, *args, **kwargs):
        mat = super().assemble(*args, **kwargs)
        self._pc.set(mat, self._pc.inv)
        return mat

    def destroy(self):
        self._pc.release()
        super().destroy()


def consistent_mass(comm, solver: str | None, iterations: int):
    """The consistent-mass solve ``solver`` (config.mass_solver; None: the
    diagonal masses, no solve)."""
    if solver is None:
        return None
    if solver == "iterated":
        return IteratedMass(comm=comm, iterations=iterations)
    if solver == "polynomial":
        return PolynomialMass(comm=comm)
    return ConsistentMass(comm=comm, solver=solver)
