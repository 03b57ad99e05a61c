"""The TS python type running the predictor-corrector (108)-(110) with the
a^k ~ a^(k-1/2) economy: one RHS evaluation per step, second order."""
import numpy as np
from petsc4py import PETSc

from gsph.integrator import create_ts


def solve_oscillator(dt, t_end=1.0, ts_type=None):
    """y'' = -y as a first-order system; returns the error at t_end and the
    number of RHS evaluations."""
    calls = [0]

    def rhs(ts, t, Y, F):
        y = Y.getArray(readonly=True)
        F.getArray()[:] = [y[1], -y[0]]
        calls[0] += 1

    Y = PETSc.Vec().createSeq(2)
    Y.getArray()[:] = [1.0, 0.0]
    db = PETSc.Options()
    if ts_type:
        db.setValue("ts_type", ts_type)
    try:
        ts, ctx = create_ts(PETSc.COMM_SELF, rhs, Y, t_end, dt, lambda ts: None,
                            lambda ts: None)
    finally:
        if ts_type:
            db.delValue("ts_type")
    ts.solve(Y)
    y = Y.getArray()
    err = np.hypot(y[0] - np.cos(t_end), y[1] + np.sin(t_end))
    steps = ts.getStepNumber()
    assert abs(ts.getTime() - t_end) < 1e-12
    ts.destroy()
    return err, calls[0], steps


def test_predictor_corrector_second_order_one_evaluation_per_step():
    e1, c1, s1 = solve_oscillator(0.01)
    e2, c2, s2 = solve_oscillator(0.005)
    assert 3.5 < e1 / e2 < 4.5             # second order
    assert c1 == s1 + 1 and c2 == s2 + 1    # one evaluation per step (+ F^0)


def test_other_ts_types_run():
    e, c, s = solve_oscillator(0.01, ts_type="rk")   # default rk scheme
    assert e < 1e-6
    e, c, s = solve_oscillator(0.01, ts_type="euler")
    assert e < 1e-1 and c == s
