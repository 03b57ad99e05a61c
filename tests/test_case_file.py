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
           "cylinder_tank.py": ("-ts_max_time", "0.1")}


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
