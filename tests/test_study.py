"""The ``gsph-study`` driver at tiny size: the table read back against each
run's summary.json, the Markdown table and plots, an unstable configuration,
a matrix of two axes (their product), the resolution axis and the plot of
the error against the cost, bad input, option pass-through and parallel
jobs."""
import csv
import itertools
import json
import os
import subprocess
import sys

import numpy as np
import pytest

from conftest import ROOT, clean_env
from solvers.study_matrix import Run
from solvers.study_report import resolution_warnings

STUDY = os.path.join(os.path.dirname(sys.executable), "gsph-study")
# the predictor-corrector, whose figures and divergence the tests know
DROP = ("-gsph_case", "elliptical_drop", "-gsph_elliptical_drop_dx", "0.2", "-gsph_scheme", "pc",
        "-ts_max_steps", "20", "-gsph_monitor_every", "-1")
PLOTS = ("study_error.png", "study_energy_drift.png", "study_wall_seconds.png",
         "study_ksp_iterations.png", "study_error_cost.png")
# matplotlib's first two colours, of the cost plot's first two series
BLUE, ORANGE = (0x1f, 0x77, 0xb4), (0xff, 0x7f, 0x0e)
FLOATS = ("error", "energy_drift", "momentum_drift", "mass_drift", "wall_seconds",
          "particle_steps_per_second", "mass_ksp_iterations_mean", "max_rss_mb")
INTS = ("steps", "n_fluid")


def run_study(*args, timeout=300):
    env = clean_env()
    return subprocess.run([STUDY, *map(str, args)], capture_output=True, text=True,
                          timeout=timeout, env=env, cwd=ROOT)


def read_rows(d):
    with open(os.path.join(d, "study.csv"), newline="") as f:
        return list(csv.DictReader(f))


@pytest.fixture(scope="module")
def mass_study(tmp_path_factory):
    d = tmp_path_factory.mktemp("mass")
    proc = run_study("-gsph_study", "mass", "-gsph_study_jobs", "2",
                     "-gsph_shape", "shepard", *DROP, "-gsph_output_dir", d)
    assert proc.returncode == 0, proc.stdout + proc.stderr
    return d, proc


@pytest.fixture(scope="module")
def unstable_study(tmp_path_factory):
    """-gsph_dt 1e-3 is ~30x the CFL step of the drop at dx 0.2: it leaves
    [0.5, 2] rho0 within a few steps."""
    d = tmp_path_factory.mktemp("unstable")
    proc = run_study("-gsph_study", "mass", "-gsph_study_mass", "lumped,physical",
                     "-gsph_study_jobs", "1", "-gsph_dt", "1e-3", *DROP,
                     "-gsph_output_dir", d)
    assert proc.returncode == 0, proc.stdout + proc.stderr
    return d, proc


@pytest.fixture(scope="module")
def resolution_study(tmp_path_factory):
    """Two masses at three resolutions of the drop (dx 0.2: 21, 80 and 316
    particles), 5 steps each."""
    d = tmp_path_factory.mktemp("resolution")
    proc = run_study("-gsph_study", "mass,resolution", "-gsph_study_mass",
                     "lumped,consistent", "-gsph_study_resolution", "1,0.5,2,1.0",
                     "-gsph_study_jobs", "2", *DROP, "-ts_max_steps", "5",
                     "-gsph_output_dir", d)
    assert proc.returncode == 0, proc.stdout + proc.stderr
    return d, proc


def pixels_near(path, rgb, tol=12):
    """The pixels of a PNG within ``tol`` (of 255) of the colour ``rgb``."""
    import matplotlib.image
    img = matplotlib.image.imread(path)[..., :3] * 255.0
    return int((np.abs(img - np.array(rgb)).max(axis=-1) <= tol).sum())


def test_rows_match_each_runs_summary(mass_study):
    d, _ = mass_study
    rows = read_rows(d)
    assert [r["configuration"] for r in rows] == ["mass-consistent", "mass-lumped",
                                                  "mass-physical"]
    for r in rows:
        with open(os.path.join(d, r["configuration"], "summary.json")) as f:
            s = json.load(f)
        assert (r["status"], r["exit_status"], r["stable"]) == ("ok", "0", "True")
        assert r["mass"] == s["mass"] == r["configuration"].split("-")[1]
        assert r["shape"] == s["shape"] == "shepard"      # a fixed axis passed on
        assert (r["quadrature"], r["move"]) == (s["quadrature"], s["move"])
        assert r["resolution"] == "1" and "gsph_resolution" not in s["command"]
        assert r["error_measure"] == s["error_measure"]
        for k in FLOATS:
            assert float(r[k]) == s[k], k
        for k in INTS:
            assert int(r[k]) == s[k], k
        assert s["steps"] == 20
        # study options stay with the study; -gsph_png 0 by default
        assert "gsph_study" not in s["command"] and "-gsph_png 0" in s["command"]
        with open(os.path.join(d, r["configuration"], "stderr.txt")) as f:
            assert "unknown option" not in f.read()
    assert float(rows[0]["mass_ksp_iterations_mean"]) > 0      # consistent


def test_markdown_and_plots(mass_study):
    d, proc = mass_study
    with open(os.path.join(d, "study.md")) as f:
        md = f.read()
    for name in ("mass-consistent", "mass-lumped", "mass-physical"):
        assert f"| {name} | ok |" in md
        assert f"| {name} | ok |" in proc.stdout
    assert "study.csv" in proc.stdout and str(d) in proc.stdout
    for name in PLOTS:
        with open(os.path.join(d, name), "rb") as f:
            assert f.read(8) == b"\x89PNG\r\n\x1a\n"
        assert os.path.getsize(os.path.join(d, name)) > 1000
    assert not [n for n in os.listdir(d) if n.endswith(".tmp") or ".tmp." in n]


def test_resolution_axis_runs_each_size(resolution_study):
    """Each run got its -gsph_resolution (1 and 1.0 one value), and its
    summary.json shows it: the spacing is the base dx over the resolution
    and the fluid particle count grows as its square (the disc's area over
    dx^2, to a perimeter's worth)."""
    d, proc = resolution_study
    rows = read_rows(d)
    combos = list(itertools.product(["lumped", "consistent"], ["1", "0.5", "2"]))
    assert [(r["mass"], r["resolution"]) for r in rows] == combos
    assert [r["configuration"] for r in rows] == [f"mass-{m}_resolution-{v}"
                                                  for m, v in combos]
    counts = {}
    for r, (mass, res) in zip(rows, combos):
        s = json.loads((d / r["configuration"] / "summary.json").read_text())
        assert (r["status"], s["mass"], s["steps"]) == ("ok", mass, 5)
        assert s["command"].endswith(f"-gsph_resolution {res}")
        assert s["dx"] == pytest.approx(0.2 / float(res), rel=1e-12)
        assert int(r["n_fluid"]) == s["n_fluid"]
        counts[mass, float(res)] = s["n_fluid"]
    for mass in ("lumped", "consistent"):
        n = [counts[mass, res] for res in (0.5, 1.0, 2.0)]
        assert n == [21, 80, 316]
        for a, b in zip(n, n[1:]):
            assert 3.5 < b / a < 4.5
    assert "does not grow" not in proc.stdout + proc.stderr


def test_error_cost_plot(resolution_study):
    """study_error_cost.png is a real PNG, with both masses' series drawn
    in their colours; the error and wall time it plots are in the table."""
    d, proc = resolution_study
    path = os.path.join(d, "study_error_cost.png")
    with open(path, "rb") as f:
        assert f.read(8) == b"\x89PNG\r\n\x1a\n"
    assert os.path.getsize(path) > 20000
    assert pixels_near(path, BLUE) > 300 and pixels_near(path, ORANGE) > 300
    assert "study_error_cost.png" in proc.stdout
    for r in read_rows(d):
        assert float(r["error"]) > 0 and float(r["wall_seconds"]) > 0


def test_error_cost_plot_leaves_out_diverged(unstable_study):
    """Every run diverged: no series drawn (no blue), the runs listed under
    the plot in red."""
    d, _ = unstable_study
    path = os.path.join(d, "study_error_cost.png")
    assert os.path.getsize(path) > 5000
    assert pixels_near(path, BLUE) == 0
    assert pixels_near(path, (0xd6, 0x27, 0x28), tol=60) > 100     # tab:red


def test_resolution_warning_when_the_size_does_not_change():
    """A case that ignored -gsph_resolution (the same n_fluid at 1 and 2)
    is named; one whose count grows is not."""
    def run(mass, res, n):
        values = {"mass": mass, "quadrature": "nodal", "shape": "mls",
                  "move": "interpolated", "resolution": res}
        return Run({"mass": mass, "resolution": res}, values, "",
                   row={"status": "ok", "n_fluid": n})
    runs = [run("lumped", "2", 80), run("lumped", "1", 80),
            run("consistent", "1", 80), run("consistent", "2", 316)]
    (line,) = resolution_warnings(runs)
    assert line.startswith("warning: lumped: ") and "1 and 2 (80 and 80)" in line
    assert resolution_warnings(runs[2:]) == []


def test_two_jobs_run_at_once(mass_study):
    a, b = read_rows(mass_study[0])[:2]
    assert float(a["start_time"]) < float(b["end_time"])
    assert float(b["start_time"]) < float(a["end_time"])


def test_unstable_configuration_recorded(unstable_study):
    d, proc = unstable_study
    rows = read_rows(d)
    assert len(rows) == 2
    for r in rows:
        assert (r["status"], r["exit_status"], r["stable"]) == ("unstable", "3", "False")
        step = int(r["stop_step"])
        assert 0 < step < 20
        assert os.path.exists(os.path.join(d, r["configuration"],
                                           f"failed_{step:06d}.h5"))
        assert 0 < float(r["stop_time"]) <= step * 1e-3 * (1 + 1e-9)
        assert r["cause"].startswith("density outside")
        assert r["error"] == "" and r["steps"] == ""
        assert f"unstable at step {step} (t = " in proc.stdout
    with open(os.path.join(d, "study.md")) as f:
        assert f"| mass-lumped | unstable at step {rows[0]['stop_step']} (t = " in f.read()
    for name in PLOTS:
        assert os.path.getsize(os.path.join(d, name)) > 1000
    # -gsph_study_jobs 1: one after the other
    assert float(rows[0]["end_time"]) <= float(rows[1]["start_time"])


def test_two_axes_run_their_product(tmp_path):
    """-gsph_study mass,move with 2 x 2 values: four runs, one per
    combination in the product's order, each run given its pair."""
    masses, moves = ["lumped", "physical"], ["interpolated", "xsph"]
    proc = run_study("-gsph_study", "mass,move", "-gsph_study_mass", ",".join(masses),
                     "-gsph_study_move", ",".join(moves), "-gsph_shape", "shepard", *DROP,
                     "-ts_max_steps", "5", "-gsph_output_dir", tmp_path)
    assert proc.returncode == 0, proc.stdout + proc.stderr
    rows = read_rows(tmp_path)
    combos = list(itertools.product(masses, moves))
    assert [(r["mass"], r["move"]) for r in rows] == combos
    assert [r["configuration"] for r in rows] == [f"mass-{a}_move-{b}" for a, b in combos]
    for r, (mass, move) in zip(rows, combos):
        s = json.loads((tmp_path / r["configuration"] / "summary.json").read_text())
        assert (r["status"], s["mass"], s["move"], s["steps"]) == ("ok", mass, move, 5)
        assert (r["shape"], r["quadrature"]) == ("shepard", "nodal")
    # the move reached the runs: XSPH moves the particles otherwise
    assert len({r["energy_drift"] for r in rows}) == 4


@pytest.mark.parametrize("args, words", [
    (("-gsph_study", "mass", "-gsph_study_mass", "diagonal"),
     ("-gsph_study_mass", "'diagonal'", "consistent, lumped, physical")),
    (("-gsph_study", "mass,speed"),
     ("-gsph_study", "'speed'", "mass, quadrature, shape, move, resolution")),
    (("-gsph_study", "quadrature", "-gsph_study_quadrature", "nodal,gauss"),
     ("-gsph_study_quadrature", "'gauss'",
      "nodal, background, attached, stress_points, nodal_stress")),
    (("-gsph_study", "mass", "-gsph_study_shape", "sph"), ("-gsph_study_shape",)),
    (("-gsph_study", "mass", "-gsph_mass", "lumped"), ("-gsph_mass", "-gsph_study_mass")),
    (("-gsph_study", "mass,resolution", "-gsph_study_resolution", "0.5,abc"),
     ("-gsph_study_resolution", "'0.5,abc'", "'abc' not a number > 0")),
    (("-gsph_study", "resolution", "-gsph_study_resolution", "0,1,-2,inf,nan,1_0"),
     ("-gsph_study_resolution", "'0', '-2', 'inf', 'nan', '1_0' not a number > 0")),
    (("-gsph_study", "resolution", "-gsph_study_resolution", ","),
     ("-gsph_study_resolution", "no value in the list")),
    (("-gsph_study", "mass", "-gsph_study_resolution", "1,2"),
     ("-gsph_study_resolution", "resolution is not an axis")),
    (("-gsph_study", "resolution", "-gsph_resolution", "2"),
     ("-gsph_resolution", "-gsph_study_resolution")),
    ((), ("-gsph_study",)),
])
def test_bad_input_exit_2_nothing_written(tmp_path, args, words):
    out = tmp_path / "study"
    proc = run_study(*args, *DROP, "-gsph_output_dir", out)
    assert proc.returncode == 2, proc.stdout + proc.stderr
    line = proc.stderr.strip().splitlines()[-1]
    assert line.startswith("gsph-study: error:")
    for w in words:
        assert w in line
    assert not out.exists()


def test_every_run_rejecting_its_options_is_bad_input(tmp_path):
    proc = run_study("-gsph_study", "mass", "-gsph_study_mass", "lumped", *DROP,
                     "-ts_max_steps", "abc", "-gsph_output_dir", tmp_path)
    assert proc.returncode == 2, proc.stdout + proc.stderr
    assert "-ts_max_steps 'abc'" in proc.stderr
    (row,) = read_rows(tmp_path)
    assert (row["status"], row["exit_status"]) == ("bad input", "2")


def test_help_lists_study_options():
    proc = run_study("-help")
    assert proc.returncode == 0
    for name in ("-gsph_study ", "-gsph_study_mass", "-gsph_study_quadrature",
                 "-gsph_study_shape", "-gsph_study_move", "-gsph_study_resolution",
                 "-gsph_study_jobs",
                 "passed to each gsph run"):
        assert name in proc.stdout


def test_each_row_reproducible_from_its_command(mass_study, tmp_path):
    """The CSV's command, run again into another directory, gives the same
    figures (the runs are deterministic)."""
    import shlex
    d, _ = mass_study
    row = read_rows(d)[1]
    argv = shlex.split(row["command"])
    assert argv[0] == "gsph"
    i = argv.index("-gsph_output_dir")
    argv[i + 1] = str(tmp_path / "again")
    gsph = os.path.join(os.path.dirname(sys.executable), "gsph")
    env = clean_env()
    subprocess.run([gsph, *argv[1:]], check=True, capture_output=True, env=env, cwd=ROOT)
    with open(tmp_path / "again" / "summary.json") as f:
        s = json.load(f)
    assert s["mass"] == row["mass"] and s["steps"] == int(row["steps"])
    assert s["error"] == float(row["error"]) and s["energy_drift"] == float(row["energy_drift"])
