"""One source for both dimensions: the generated 2D and 3D kernel modules
are their templates' output, the template language writes what it says,
both dimensions have the same operations, and what 3D gains by it (the
three-pass path, XSPH) computes what the 2D code does."""
import glob

import h5py
import numpy as np
import pytest

from conftest import run_gsph
from gsph import codegen
from gsph.kernels import KERNELS
from gsph.ops import OPS


def test_the_generated_modules_are_their_templates_output():
    assert codegen.stale() == []


def test_the_template_language_writes_each_component():
    t = ("def f(${each('d{x}')}):  # ${D}D\n"
         "    s${c} = d${x} * 2.0  #: for c\n"
         "    t${a}${b} = s${a} * s${b}  #: for a <= b\n"
         "    #: if D == 3\n"
         "    z = dz\n"
         "    #: end\n"
         "    return ${plus('s{c}')}, ${upper('t{a}{b}')}, ${sym(1, 0)}\n")
    two = codegen.render(t, 2, "t").split("\n", 2)[2]
    assert two == ("def f(dx, dy):  # 2D\n"
                   "    s0 = dx * 2.0\n    s1 = dy * 2.0\n"
                   "    t00 = s0 * s0\n    t01 = s0 * s1\n    t11 = s1 * s1\n"
                   "    return s0 + s1, t00, t01, t11, 01\n")
    three = codegen.render(t, 3, "t").split("\n", 2)[2]
    assert "    z = dz\n" in three and "s0 + s1 + s2" in three
    assert three.count("    t") == 6


def test_an_unclosed_block_is_an_error():
    with pytest.raises(ValueError, match="#: end"):
        codegen.render("#: for c\nx = 1\n", 2, "t")


def test_both_dimensions_have_the_same_operations():
    assert sorted(vars(OPS[2])) == sorted(vars(OPS[3]))
    assert OPS[2].dim == 2 and OPS[3].dim == 3


@pytest.mark.parametrize("dim", [2, 3])
def test_xsph_is_equation_84_in_each_dimension(dim):
    """``v_i + eps sum_j 2 M_j/(rho_i + rho_j) (v_j - v_i) W_ij`` against a
    numpy sum over all pairs of a random cloud."""
    from gsph.neighbors import neighbor_lists
    rng = np.random.default_rng(dim)
    n, h, eps, kid = 60, 0.12, 0.4, KERNELS["cubic"]
    x = rng.random((n, dim))
    v = rng.standard_normal((n, dim))
    rho = 1000.0 + rng.random(n)
    m = 0.5 + rng.random(n)
    ip, ind = neighbor_lists(x, x, 2 * h, False)
    got = OPS[dim].xsph_velocity(ip, ind, x, v, rho, m, h, kid, eps)
    d = x[:, None, :] - x[None, :, :]
    w = OPS[dim].kernel_values(kid, *d.reshape(-1, dim).T.copy(), h)[0].reshape(n, n)
    c = 2.0 * m[None, :] / (rho[:, None] + rho[None, :]) * w
    want = v + eps * (c[:, :, None] * (v[None, :, :] - v[:, None, :])).sum(1)
    np.testing.assert_allclose(got, want, rtol=0, atol=1e-12 * np.abs(want).max())


def test_the_3d_three_pass_path_equals_the_fused_pass(tmp_path):
    """``-gsph_fused 0`` in 3D (shape functions, forces, rates apart) gives
    the fused pass's state after 20 steps of the tank to round-off."""
    last = {}
    for fused in ("1", "0"):
        out = tmp_path / fused
        run_gsph("-gsph_case", "hydrostatic_3d", "-ts_max_steps", "20", "-gsph_fused", fused,
                 "-gsph_png", "0", "-gsph_monitor_every", "-1", "-gsph_output_dir", out)
        last[fused] = sorted(glob.glob(str(out / "particles_*.h5")))[-1]
    with h5py.File(last["1"], "r") as a, h5py.File(last["0"], "r") as b:
        assert a.attrs["step"] == b.attrs["step"] == 20
        for k in ("position", "velocity", "density"):
            u, w = a[k][...], b[k][...]
            assert np.abs(u - w).max() <= 1e-10 * np.abs(u).max(), k
