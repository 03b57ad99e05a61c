"""``-gsph_case path/to/my_case.py``: a case file of the user's, outside the
repository, runs, restarts and is refused clearly where it cannot serve;
the examples/ files run to their ends (or, for the long lane's, a first
part) from a copy elsewhere."""
import json
import os
import shutil

import pytest

from conftest import ROOT, run_gsph

QUIET = ("-gsph_monitor_every", "-1", "-gsph_png", "0")
EXAMPLES = os.path.join(ROOT, "examples")


#: examples whose end is for the long lane (tests/test_long.py): here to a
#: first part of their run
SHORTER = {"sloped_tank.py": ("-ts_max_time", "0.1"),
           "cylinder_tank.py": ("-ts_max_time", "0.03"),
           "obstacle_3d.py": ("-ts_max_time", "0.25", "-gsph_resolution", "0.5")}


@pytest.mark.parametrize("name", sorted(n for n in os.listdir(EXAMPLES) if n.endswith(".py")))
def test_example_runs_to_its_end_from_a_copy(tmp_path, name):
    # with the files beside it (cylinder_tank.stl)
    path = shutil.copytree(EXAMPLES, tmp_path / "mine") / name
    run_gsph("-gsph_case", path, "-gsph_output_dir", tmp_path / "out", *QUIET,
             *SHORTER.get(name, ()))
    s = json.loads((tmp_path / "out" / "summary.json").read_text())
    assert s["steps"] > 100 and (tmp_path / "out" / "forces.csv").exists()


def test_case_file_restarts(tmp_path):
    """A frame of a case-file run restarts with the file's path taken from
    the frame's stored options, or given again, to the same end."""
    path = shutil.copy(os.path.join(EXAMPLES, "dam_break.py"), tmp_path / "mine.py")
    out = tmp_path / "out"
    run_gsph("-gsph_case", path, "-ts_max_time", "0.04", "-gsph_output_dir", out, *QUIET)
    run_gsph("-gsph_restart", out / "particles_0001.h5", "-ts_max_time", "0.06", *QUIET)
    run_gsph("-gsph_restart", out / "particles_0002.h5", "-gsph_case", path,
             "-ts_max_time", "0.08", *QUIET)
    s = json.loads((out / "summary.json").read_text())
    assert s["case"] == "my_dam_break" and s["final_time"] == pytest.approx(0.08)


@pytest.mark.parametrize("case", [os.path.join(EXAMPLES, "dam_break.py"), "jet_impact"])
def test_the_viscosity_option_reaches_every_case(tmp_path, case):
    """-gsph_viscosity is the run's mu for a case file and for a built-in
    case that does not read it itself."""
    run_gsph("-gsph_case", case, "-gsph_viscosity", "0.25", "-ts_max_steps", "1",
             "-gsph_output_dir", tmp_path, *QUIET)
    assert json.loads((tmp_path / "summary.json").read_text())["mu"] == 0.25


@pytest.mark.parametrize("text, words", [
    (None, "no such file"),
    ("x = 1\n", "defines no setup(opts)"),
    ("import a_module_nobody_has\n", "importing it failed: ModuleNotFoundError"),
    ("def setup(opts):\n    return 42\n", "setup(opts) returned int, not a CaseSetup"),
])
def test_bad_case_file_is_refused(tmp_path, text, words):
    path = tmp_path / "bad.py"
    if text is not None:
        path.write_text(text)
    proc = run_gsph("-gsph_case", path, "-gsph_output_dir", tmp_path / "out", *QUIET,
                    check=False)
    assert proc.returncode == 2 and words in proc.stderr, proc.stderr
    assert "Traceback" not in proc.stderr and len(proc.stderr.strip().splitlines()) == 1
    assert str(path) in proc.stderr and not (tmp_path / "out").exists()


def test_unknown_case_names_the_file_form(tmp_path):
    proc = run_gsph("-gsph_case", "no_such_case", *QUIET, check=False)
    assert proc.returncode == 2 and "or a file name ending in .py" in proc.stderr


def test_obstacle_3d_on_two_ranks_equals_one(tmp_path):
    """examples/obstacle_3d.py (SPHERIC Test 2's box from the STL file beside
    it) at half its resolution, 30 steps on one rank and on two: the same
    particles, and the tank's walls and the box (``other``) named in
    forces.csv; its walls the meshes' facets by default, and the wall
    particles with -gsph_wall_model particles."""
    import h5py
    import numpy as np
    from conftest import run_mpi
    path = os.path.join(EXAMPLES, "obstacle_3d.py")
    args = ["-gsph_case", path, "-gsph_resolution", "0.5", "-ts_max_steps", "30", *QUIET]
    out = {n: tmp_path / f"r{n}" for n in (1, 2)}
    run_gsph(*args, "-gsph_output_dir", out[1])
    run_mpi(2, *args, "-gsph_output_dir", out[2])

    def frame(d):
        name = sorted(p for p in os.listdir(d) if p.startswith("particles_"))[-1]
        with h5py.File(d / name) as f:
            fl = f["kind"][()].ravel() == 0
            order = np.argsort(f["id"][()].ravel()[fl])
            return f["position"][()][fl][order], f["density"][()].ravel()[fl][order]

    (x1, r1), (x2, r2) = frame(out[1]), frame(out[2])
    s = json.loads((out[2] / "summary.json").read_text())
    assert s["ranks"] == 2 and s["wall_model"] == "facets" and s["n_wall"] == 0
    assert np.abs(x1 - x2).max() < 1e-10 and np.abs(r1 - r2).max() < 1e-8
    head = ["t"] + [f"F{a}_{w}" for w in ("xmin", "xmax", "ymin", "ymax", "zmin", "other")
                    for a in "xyz"]
    assert (out[1] / "forces.csv").read_text().splitlines()[0].split(",") == head
    run_gsph(*args, "-gsph_wall_model", "particles", "-gsph_output_dir", tmp_path / "p")
    s = json.loads((tmp_path / "p" / "summary.json").read_text())
    assert s["wall_model"] == "particles" and s["n_wall"] > 0
    assert (tmp_path / "p" / "forces.csv").read_text().splitlines()[0].split(",") == head


@pytest.mark.parametrize("change, words", [
    ({"column": ((1.9, 0.0, 0.0), (3.5, 1.0, 0.55))}, "must be a box (lo, hi) inside the tank"),
    ({"obstacles": ["OUTSIDE"]}, "must stand inside the tank"),
    ({"wall_model": "planes"}, "-gsph_wall_model planes: the obstacles are not planes"),
])
def test_obstacle_3d_refusals(tmp_path, change, words):
    """A column or an obstacle outside the tank, or the walls as the tank's
    planes: exit 2, one line."""
    import trimesh
    src = open(os.path.join(EXAMPLES, "obstacle_3d.py")).read()
    outside = trimesh.creation.box(extents=(0.2, 0.2, 0.2))
    outside.apply_translation((3.3, 0.5, 0.1))
    outside.export(tmp_path / "outside.stl")
    shutil.copy(os.path.join(EXAMPLES, "obstacle_box.stl"), tmp_path)
    extra = []
    for key, value in change.items():
        if key == "wall_model":
            extra = ["-gsph_wall_model", value]
        elif value == ["OUTSIDE"]:
            src = src.replace('obstacles=[os.path.join(HERE, "obstacle_box.stl")]',
                              f'obstacles=[{str(tmp_path / "outside.stl")!r}]')
        else:
            src = src.replace("column=((1.992, 0.0, 0.0), (3.22, 1.0, 0.55))",
                              f"column={value!r}")
    path = tmp_path / "case.py"
    path.write_text(src)
    proc = run_gsph("-gsph_case", path, "-gsph_output_dir", tmp_path / "out", *QUIET, *extra,
                    check=False)
    assert proc.returncode == 2 and words in proc.stderr, proc.stderr
    assert len(proc.stderr.strip().splitlines()) == 1
