"""The same solver on several ranks (gsph/parallel.py): after N steps every
particle, matched by global id, has the position, velocity parameters,
interpolated velocity and density of the one-rank run within 1e-10
relative, for lumped and consistent mass, through ~50 migrations and a
rebalance (counted), with boundary nodes and with periodic sides; a threshold near 1 rebalances more; the output file
is the serial one; restarts work across rank counts (a 1-rank file on 2
ranks too); what is not distributed yet is refused with a clear message."""
import glob
import json
import os

import h5py
import numpy as np
import pytest

from conftest import run_gsph, run_mpi
from gsph.output import OUTPUT_FIELDS

QUIET = ("-gsph_monitor_every", "-1", "-gsph_png", "0")
COMPARED = ("position", "nodal_velocity", "velocity", "density")


def frames(d):
    return sorted(glob.glob(os.path.join(d, "particles_*.h5")))


def read(path):
    with h5py.File(path, "r") as f:
        return ({k: f[k][...] for k in f.keys() if isinstance(f[k], h5py.Dataset)},
                dict(f.attrs))


def assert_same_particles(a, b, rtol=1e-10):
    fa, aa = read(a)
    fb, ab = read(b)
    # dt comes from max norms of fields equal to round-off, so the times may
    # differ in their last bit (measured: 1 ulp with the stabilisers on)
    assert aa["step"] == ab["step"]
    assert abs(aa["time"] - ab["time"]) <= 1e-13 * abs(aa["time"])
    np.testing.assert_array_equal(fa["id"], fb["id"])
    np.testing.assert_array_equal(fa["kind"], fb["kind"])
    for k in COMPARED:
        scale = np.abs(fa[k]).max()
        err = np.abs(fa[k] - fb[k]).max() / scale
        assert err <= rtol, f"{k}: relative difference {err:.3e} > {rtol:g}"


CONFIGS = {
    # walls, ~50 migrations and a rebalance over 2000 steps
    "dam_break_lumped": ("-gsph_case", "dam_break", "-gsph_dam_break_nx", "20",
                         "-gsph_shape", "shepard", "-gsph_scheme", "pc", "-gsph_kernel",
                         "cubic", "-gsph_mpi_imbalance", "1.1", "-ts_max_time", "0.06"),
    # the Riemann pair dissipation: pairs across the cut from both sides,
    # each rank its own rows' share
    "dam_break_riemann": ("-gsph_case", "dam_break", "-gsph_dam_break_nx", "20",
                          "-gsph_riemann", "3", "-ts_max_time", "0.03"),
    # the default consistent mass: polynomial, the shape matrix distributed
    "dam_break_consistent": ("-gsph_case", "dam_break", "-gsph_dam_break_nx", "20",
                             "-gsph_mass", "consistent", "-ts_max_steps", "200"),
    "dam_break_consistent_iterated": ("-gsph_case", "dam_break", "-gsph_dam_break_nx", "20",
                                      "-gsph_mass", "consistent", "-gsph_mass_solver",
                                      "iterated", "-ts_max_steps", "200"),
    # the converged solves: factored N (block Jacobi + ILU(0))
    "dam_break_consistent_factored": ("-gsph_case", "dam_break", "-gsph_dam_break_nx", "20",
                                      "-gsph_mass", "consistent", "-gsph_kernel", "wendland2",
                                      "-gsph_mass_solver", "factored",
                                      "-gsph_scheme", "leapfrog", "-gsph_cfl", "0.05",
                                      "-mass_ksp_rtol", "1e-13", "-ts_max_steps", "40"),
    # the assembled M (block Jacobi + ICC) instead of the factored solve
    "dam_break_consistent_assembled": ("-gsph_case", "dam_break", "-gsph_dam_break_nx", "20",
                                       "-gsph_mass", "consistent", "-gsph_kernel", "wendland2",
                                       "-gsph_mass_solver", "assembled",
                                       "-gsph_scheme", "leapfrog", "-gsph_cfl", "0.05",
                                       "-mass_ksp_rtol", "1e-13", "-ts_max_steps", "40"),
    # the tank's walls as facets: each rank's particles against every facet
    "dam_break_facets": ("-gsph_case", "dam_break", "-gsph_dam_break_nx", "20",
                         "-gsph_wall_model", "facets", "-ts_max_time", "0.03"),
    # the leapfrog (the paper cases' default) with the stabilisers across
    # migrations: the drift's shift terms follow the new owned rows
    "gate_leapfrog": ("-gsph_case", "gate", "-ts_max_time", "0.03"),
    # linear MLS, the initial solve (99) in parallel
    "drop_lumped": ("-gsph_case", "elliptical_drop", "-ts_max_steps", "40"),
    "drop_consistent": ("-gsph_case", "elliptical_drop", "-gsph_elliptical_drop_dx", "0.05",
                        "-gsph_mass", "consistent", "-ts_max_steps", "40"),
    # free-slip ghost nodes (the tank's default): each rank's from its own
    # particles and its halo
    "hydrostatic_lumped": ("-gsph_case", "hydrostatic", "-ts_max_time", "0.02"),
    # fixed rows of nodes: their mirror points evaluated on one rank each
    # and shared (measured 2026-12-15: 6.7e-13, consistent 9.0e-13)
    "hydrostatic_rows": ("-gsph_case", "hydrostatic", "-gsph_wall_nodes_layout", "rows",
                         "-ts_max_time", "0.02"),
    "hydrostatic_consistent": ("-gsph_case", "hydrostatic", "-gsph_mass", "consistent",
                               "-ts_max_time", "0.01"),
    # ghost nodes behind walls at any angle (a case file of the geometry
    # API): each rank's ghosts weighed by the facets they stand behind
    "sloped_tank": ("-gsph_case", "examples/sloped_tank.py", "-ts_max_time", "0.02"),
    # the same behind a 3D mesh's facets (gsph.facets3d)
    "cylinder_tank": ("-gsph_case", "examples/cylinder_tank.py", "-ts_max_time", "0.005"),
    # the drop's (99) with boundary nodes and v^0 != 0, through the impact
    "drop_impact_lumped": ("-gsph_case", "drop_impact", "-gsph_resolution", "0.5",
                           "-ts_max_time", "0.002"),
    "drop_impact_consistent": ("-gsph_case", "drop_impact", "-gsph_resolution", "0.5",
                               "-gsph_mass", "consistent", "-ts_max_time", "0.001"),
    # no-slip nodes with a moving lid, particles changing ranks under the
    # leapfrog: its drift after a migration sees the new node set
    "cavity_leapfrog": ("-gsph_case", "cavity", "-gsph_cavity_nx", "16",
                        "-gsph_scheme", "leapfrog", "-ts_max_time", "0.5"),
    # the fixed rows' moving-lid path: row nodes with a wall velocity
    "cavity_leapfrog_rows": ("-gsph_case", "cavity", "-gsph_cavity_nx", "16",
                             "-gsph_scheme", "leapfrog", "-gsph_wall_nodes_layout", "rows",
                             "-ts_max_time", "0.25"),
    "cavity_leapfrog_consistent": ("-gsph_case", "cavity", "-gsph_cavity_nx", "16",
                                   "-gsph_scheme", "leapfrog", "-gsph_mass", "consistent",
                                   "-ts_max_time", "0.25"),
    # periodic in x (the slabs' direction): halo particles across the periodic
    # sides, the first and last slab neighbours; free-slip ghost nodes under
    # the bottom, reflected from particles on either side of the cut
    "standing_wave": ("-gsph_case", "standing_wave", "-ts_max_time", "0.05"),
    "standing_wave_consistent": ("-gsph_case", "standing_wave", "-gsph_mass", "consistent",
                                 "-ts_max_time", "0.015"),
    # periodic in x and y, particles crossing the cuts and the periodic sides.
    # Without the shift: on the initial lattice it amplifies round-off
    # itself (measured 2026-12-15, one rank against one rank with U changed
    # by 1e-15: 2.3e-9 relative in v at 0.2 s; two ranks: 1.3e-9)
    "taylor_green": ("-gsph_case", "taylor_green", "-gsph_taylor_green_nx", "20",
                     "-gsph_shift", "0", "-ts_max_time", "0.2"),
}


@pytest.mark.parametrize("name", list(CONFIGS))
def test_two_ranks_equal_one_rank(tmp_path, name):
    args = CONFIGS[name] + QUIET + ("-gsph_debug",)
    run_gsph(*args, "-gsph_output_dir", tmp_path / "serial")
    run_mpi(2, *args, "-gsph_output_dir", tmp_path / "mpi")
    a, b = frames(tmp_path / "serial"), frames(tmp_path / "mpi")
    assert len(a) == len(b)
    assert_same_particles(a[-1], b[-1])
    s = json.loads((tmp_path / "mpi" / "summary.json").read_text())
    s1 = json.loads((tmp_path / "serial" / "summary.json").read_text())
    assert s["ranks"] == 2 and s["n_fluid"] == s1["n_fluid"]
    assert s["total_mass_final"] == pytest.approx(s1["total_mass_final"], rel=1e-13)
    if "consistent" in name:
        solver = name.split("consistent")[1].lstrip("_") or "polynomial"
        assert s["mass_solver"] == s1["mass_solver"] == solver
    if name == "taylor_green":
        assert s["migrations"] > 0, s["migrations"]
    if name == "gate_leapfrog" or name.startswith("cavity"):
        assert s["scheme"] == "leapfrog" and s["migrations"] > 0, s["migrations"]
    if name.startswith(("hydrostatic", "drop_impact", "cavity", "standing_wave", "sloped",
                        "cylinder")):
        assert s["n_fixed"] == s1["n_fixed"] > 0
        rows = name.endswith("_rows")
        assert s["wall_nodes_layout"] == s1["wall_nodes_layout"] == ("rows" if rows
                                                                     else "ghosts")
        assert s["mass_drift"] == pytest.approx(s1["mass_drift"], abs=1e-13)
    if name == "dam_break_lumped":      # particles did change ranks
        # docs/mpi.md: the bisection's first cut lies across the column (its
        # longest extent), which the falling water crosses: 92 migrations
        # and 3 bisections, the initial one and two rebalances
        assert 70 <= s["migrations"] <= 115, s["migrations"]
        assert 2 <= s["rebalances"] <= 4, s["rebalances"]
        assert s["x_front_final"] == pytest.approx(s1["x_front_final"], rel=1e-12)


@pytest.mark.parametrize("ranks", [3, 4])
def test_more_ranks_equal_one_rank(tmp_path, ranks):
    """3 and 4 ranks (oversubscribed on a 2-core machine): parts cut along
    both axes, halo particles from several neighbours, particles crossing."""
    args = ("-gsph_case", "dam_break", "-gsph_dam_break_nx", "20", "-gsph_shape",
            "shepard", "-ts_max_time", "0.03") + QUIET
    run_gsph(*args, "-gsph_output_dir", tmp_path / "serial")
    run_mpi(ranks, *args, "-gsph_output_dir", tmp_path / "mpi")
    assert_same_particles(frames(tmp_path / "serial")[-1], frames(tmp_path / "mpi")[-1])
    s = json.loads((tmp_path / "mpi" / "summary.json").read_text())
    assert s["ranks"] == ranks and s["migrations"] > 0


def test_parallel_file_is_the_serial_layout(tmp_path):
    args = ("-gsph_case", "dam_break", "-gsph_dam_break_nx", "8", "-ts_max_steps", "5") + QUIET
    run_gsph(*args, "-gsph_output_dir", tmp_path / "serial")
    run_mpi(2, *args, "-gsph_output_dir", tmp_path / "mpi")
    a, b = frames(tmp_path / "serial"), frames(tmp_path / "mpi")
    assert [os.path.basename(p) for p in a] == [os.path.basename(p) for p in b]
    with h5py.File(a[-1]) as fa, h5py.File(b[-1]) as fb:
        for k in OUTPUT_FIELDS:
            assert fa[k].shape == fb[k].shape and fa[k].dtype == fb[k].dtype, k
        assert np.all(np.diff(fb["id"][...]) == 1)         # ordered by global id
        assert sorted(fa["restart"].keys()) == sorted(fb["restart"].keys())
        assert set(fa.attrs) == set(fb.attrs)
    assert (tmp_path / "mpi" / "particles.xdmf").exists()


def test_restart_across_rank_counts(tmp_path):
    """2 ranks for N steps == 2 ranks N/2 + restart for N/2 (and 1 rank
    restarting the 2-rank file), to 1e-12."""
    args = ("-gsph_case", "dam_break", "-gsph_dam_break_nx", "10", "-gsph_shape",
            "shepard", "-gsph_dam_break_output_every", "0.01", "-ts_max_time", "0.04") + QUIET
    full = tmp_path / "full"
    run_mpi(2, *args, "-gsph_output_dir", full)
    mid = frames(full)[2]
    with h5py.File(mid) as f:
        assert f.attrs["time"] == pytest.approx(0.02)
    for n, d in ((2, "again2"), (1, "again1")):
        extra = ("-gsph_restart", mid, "-ts_max_time", "0.04", "-gsph_output_dir", tmp_path / d)
        (run_mpi(n, *extra) if n > 1 else run_gsph(*extra))
        assert_same_particles(frames(full)[-1], frames(tmp_path / d)[-1], rtol=1e-12)


def test_one_rank_file_restarts_on_two_ranks(tmp_path):
    """A file of a 1-rank run continued on 2 ranks equals the 1-rank run's
    own continuation (docs/mpi.md: the file is a restart file for any
    number of ranks; to 1e-12 as the restarts across rank counts there;
    measured 2026-12-15: 1.9e-14, the velocity parameters)."""
    args = ("-gsph_case", "dam_break", "-gsph_dam_break_nx", "10", "-gsph_shape",
            "shepard", "-gsph_scheme", "pc", "-gsph_kernel", "cubic",
            "-gsph_dam_break_output_every", "0.01", "-ts_max_time", "0.04") + QUIET
    full = tmp_path / "full"
    run_gsph(*args, "-gsph_output_dir", full)
    mid = frames(full)[2]
    with h5py.File(mid) as f:
        assert f.attrs["time"] == pytest.approx(0.02) and f.attrs["step"] > 0
    run_mpi(2, "-gsph_restart", mid, "-ts_max_time", "0.04", "-gsph_output_dir",
            tmp_path / "again")
    s = json.loads((tmp_path / "again" / "summary.json").read_text())
    assert s["ranks"] == 2 and s["restarted_from"] == os.path.abspath(mid)
    assert s["final_time"] == pytest.approx(0.04, abs=1e-12)
    assert_same_particles(frames(full)[-1], frames(tmp_path / "again")[-1], rtol=1e-12)


def test_imbalance_threshold_sets_the_rebalances(tmp_path):
    """-gsph_mpi_imbalance: a threshold just above 1 recomputes the cuts as
    soon as the counts differ (measured 2026-12-15 to t = 0.03 s: 3 cuts,
    the initial one and 2 rebalances; with the default 1.1 the same run
    has the initial cut only)."""
    run_mpi(2, "-gsph_case", "dam_break", "-gsph_dam_break_nx", "20", "-gsph_shape",
            "shepard", "-gsph_scheme", "pc", "-gsph_kernel", "cubic",
            "-gsph_mpi_imbalance", "1.001", "-ts_max_time", "0.03", *QUIET,
            "-gsph_output_dir", tmp_path)
    s = json.loads((tmp_path / "summary.json").read_text())
    assert 3 <= s["rebalances"] <= 6, s["rebalances"]


@pytest.mark.parametrize("args, why", [
    (("-gsph_case", "elliptical_drop", "-gsph_quadrature", "stress_points"), "quadrature"),
])
def test_what_is_not_distributed_is_refused(tmp_path, args, why):
    p = run_mpi(2, *args, "-gsph_output_dir", tmp_path / "o", check=False)
    assert p.returncode == 2
    lines = [ln for ln in p.stderr.splitlines() if ln.startswith("gsph: error")]
    assert len(lines) == 1 and why in lines[0] and "mpiexec -n 2" in lines[0], p.stderr
    assert not (tmp_path / "o").exists()
