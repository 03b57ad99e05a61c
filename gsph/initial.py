"""The initial velocity parameters (99): ``sum_j N_j(x_i) v_j = v^0_i``.

MLS functions do not interpolate, so the nodal parameters that reproduce a
given initial velocity field at the particles solve a system with the
shape matrix N (a KSP with prefix ``init_``, default GMRES + Jacobi, rtol
1e-12).  Boundary nodes' prescribed parameters go to the right-hand side.
"""
from __future__ import annotations

import numpy as np
from petsc4py import PETSc

from .interpolation import interpolate
from .mass import MassSolveError, reason_name, shape_matrix


def initial_velocity_parameters(vhat0, nodes, evaluator, layout, init_solve: bool,
                                zero_guess: bool = False):
    """Solve (99) for this rank's rows; ``nodes``: the particles (and
    halo) at the initial state; the guess is v^0 itself unless
    ``zero_guess``.  Returns the parameters and the iteration counts."""
    vhat0 = np.asarray(vhat0, dtype=float)
    if not layout.allreduce(int(np.any(vhat0)), "max"):
        return np.zeros_like(vhat0), []
    if not init_solve:
        return vhat0.copy(), []
    n = nodes.n_own
    # (99) needs the values N only: no gradients (16 B a pair less at the
    # run's peak memory, which this set-up solve can be)
    b = evaluator.boundary
    if b.n:     # prescribed parameters of the boundary nodes to the RHS
        # (mirror nodes: the mirror of v^0 itself stands in for the mirror
        # of the unknown parameters; on several ranks with the halo's v^0,
        # which the mirror points and the owned rows' functions see); first,
        # as ghost nodes are made here from the particles
        v_all = layout.with_halo(vhat0)
        b.update_mirror(evaluator.approx, nodes.x, nodes.mass / nodes.rho, nodes.rho,
                        nodes.rho0, nodes.kappa, v_all)
    sf = evaluator.particle_shape(nodes.x, nodes, gradients=False)
    if b.n:
        vf = interpolate(sf.indptr, sf.indices, sf.N,
                                b.with_fixed(np.zeros_like(v_all), b.v))
        vhat0 = vhat0 - vf[:n]
        sf = sf.fluid_columns(nodes.n)
    comm = layout.solver_comm
    A, _csr = shape_matrix(sf.indptr, sf.indices, sf.N, n, nodes.columns, nodes.n_global,
                           comm)
    del sf          # the Mat has its own sorted copy
    ksp = PETSc.KSP().create(comm=comm)
    ksp.setOptionsPrefix("init_")
    ksp.setType(PETSc.KSP.Type.GMRES)
    ksp.getPC().setType(PETSc.PC.Type.JACOBI)
    ksp.setTolerances(rtol=1e-12, atol=1e-300, max_it=10000)
    ksp.setInitialGuessNonzero(True)
    ksp.setOperators(A)
    ksp.setFromOptions()
    rhs, s = A.createVecs()
    out = np.empty_like(vhat0)
    iterations = []
    try:
        for c in range(vhat0.shape[1]):
            rhs.getArray()[:] = vhat0[:, c]
            s.getArray()[:] = 0.0 if zero_guess else vhat0[:, c]
            ksp.solve(rhs, s)
            r = ksp.getConvergedReason()
            if r < 0:
                raise MassSolveError(f"initial velocity solve (99) did not "
                                     f"converge: {reason_name(r)}; tune -init_ksp_* "
                                     f"or use -gsph_init_solve 0")
            iterations.append(ksp.getIterationNumber())
            out[:, c] = s.getArray()
    finally:
        for o in (A, ksp, rhs, s):
            o.destroy()
    return out, iterations
