"""``gsph-validate`` at its quick level: exit status, a row of finite
numbers per available case in validation.md (the same as validation.csv's),
each error under its measured bound, real PNG plots, the options passed to
the runs, a rerun reusing them; bad input; the observed order of
convergence on exact power laws."""
import csv
import json
import math
import os
import re
import subprocess
import sys

import numpy as np
import pytest

from conftest import ROOT, clean_env

SCRIPT = os.path.join(os.path.dirname(sys.executable), "gsph-validate")
# an installed tree has the console script; a checkout run with PYTHONPATH may not
COMMAND = [SCRIPT] if os.path.exists(SCRIPT) else [sys.executable, "-m", "solvers.validate"]
PNG = b"\x89PNG\r\n\x1a\n"

# (case, measure key) -> bound on the quick level's error, about three times
# the value measured 2026-12-24 (in brackets): every measure has one
BOUNDS = {("dam_break", "front_max"): 0.4,           # 0.130 a
          ("dam_break", "front_rms"): 0.15,          # 5.0 %
          ("dam_break", "pressure_noise"): 0.08,     # 0.052 rho0 g H0
          ("elliptical_drop", "semi_major_axis"): 1.1e-3,   # 0.037 %
          ("hydrostatic", "bottom_pressure"): 0.018,  # 0.59 %
          ("hydrostatic", "pressure_rms"): 0.015,    # 0.49 %
          ("hydrostatic", "max_speed"): 0.002,       # 0.060 %
          ("poiseuille", "profile"): 0.021,          # 0.70 %
          ("poiseuille", "u_max"): 0.065,            # 2.2 %
          ("taylor_green", "max_speed"): 0.0075,     # 0.25 %
          ("taylor_green", "l2"): 0.042,             # 1.41 %
          ("taylor_green", "decay_rate"): 0.52,      # 17.5 % (20 x 20, 0.2 s)
          ("standing_wave", "period"): 0.32,         # 10.5 % (resolution 0.25, 2 periods)
          ("cavity", "centerlines"): 0.51}           # 0.171 U (20 x 20, t = 1 s: not steady yet)


def run_validate(*args, timeout=600):
    return subprocess.run([*COMMAND, *map(str, args)], capture_output=True, text=True,
                          timeout=timeout, env=clean_env(), cwd=ROOT)


def test_quick_level(tmp_path):
    """One run of the quick level (one test, so that pytest -n runs it once)
    and every check of its report."""
    proc = run_validate("-gsph_validate_level", "quick", "-gsph_output_dir", tmp_path,
                        "-gsph_monitor_every", "-1")
    assert proc.returncode == 0, proc.stdout + proc.stderr
    with open(tmp_path / "validation.csv", newline="") as f:
        rows = list(csv.DictReader(f))
    md = (tmp_path / "validation.md").read_text()
    check_rows(md, rows)
    check_convergence(md, rows)
    check_plots(tmp_path, md)
    check_options(tmp_path, rows)
    check_record(tmp_path, rows)
    # the same command with -gsph_validate_reuse runs nothing and writes the same table
    again = run_validate("-gsph_validate_level", "quick", "-gsph_output_dir", tmp_path,
                         "-gsph_monitor_every", "-1", "-gsph_validate_reuse", "1")
    assert again.returncode == 0, again.stdout + again.stderr
    n = len({(r["case"], r["resolution"]) for r in rows})
    assert f"{n} runs reused, 0 to run" in again.stdout, again.stdout
    assert results_table((tmp_path / "validation.md").read_text()) == results_table(md)


def check_record(out, rows):
    """record.json: the case runs' figures, the same numbers as the CSV's,
    with the commit, the machine, the command and the date."""
    import json
    rec = json.loads((out / "record.json").read_text())
    assert rec["format"] == "gsph-record-1" and rec["level"] == "quick"
    assert re.fullmatch(r"\d{4}-\d\d-\d\d", rec["date"])
    assert rec["command"].startswith("gsph-validate -gsph_validate_level quick")
    assert rec["commit"] is None or re.fullmatch(r"[0-9a-f]{40}", rec["commit"])
    assert "cores" in rec["machine"] and rec["seconds"] > 0
    csv_case = {(r["case"], r["measure"]): float(r["error"]) for r in rows
                if r["run"] == "case" and r["error"]}
    got = {(e["case"], e["measure"]): e["value"] for e in rec["figures"]}
    assert got == csv_case


def available():
    import cases
    from solvers.validate_set import SET
    return [e for e in SET if e.case in cases.CASES], [e for e in SET
                                                       if e.case not in cases.CASES]


def results_table(md):
    """The rows of the first table: (case, measure, reference, gsph, peer)."""
    block = md.split("\n\n| case | measure |", 1)[1].split("\n\n", 1)[0]
    rows = [re.split(r"(?<!\\)\|", line)[1:-1] for line in block.splitlines()[2:]]
    return [[c.strip() for c in r] for r in rows]


def check_rows(md, rows):
    """A row per measure of each available case, finite, under its bound, the
    same number in the Markdown as in the CSV; a line per missing case."""
    table = results_table(md)
    present, missing = available()
    assert [r[0].strip("`") for r in table] == [e.case for e in present
                                                for _ in e.measures]
    for entry in present:
        for m in entry.measures:
            row = next(r for r in rows if (r["case"], r["run"], r["measure"])
                       == (entry.case, "case", m.key))
            value = float(row["error"])
            assert math.isfinite(value) and value >= 0, (entry.case, m.key, value)
            # the Markdown shows the CSV's number
            cell = next(r for r in table if r[0] == f"`{entry.case}`" and r[1] == m.what)[3]
            shown = 100 * value if m.unit == "%" else value
            assert cell == (f"{shown:.3g} %" if m.unit == "%" else f"{shown:.3g} {m.unit}")
            assert value < BOUNDS[(entry.case, m.key)], (entry.case, m.key, value)
    for entry in missing:
        assert f"case {entry.case} not available." in md


def check_convergence(md, rows):
    """The quick level's Poiseuille runs at three resolutions: the profile
    error falls at close to second order (fit 1.92 measured)."""
    conv = sorted((r for r in rows if (r["case"], r["measure"], r["run"])
                   == ("poiseuille", "profile", "convergence")), key=lambda r: -float(r["dx"]))
    assert len(conv) == 3
    from solvers.validate_tables import orders
    pair, fit = orders([float(r["dx"]) for r in conv], [float(r["error"]) for r in conv])
    assert 1.5 < fit < 2.5 and all(p > 1.2 for p in pair), (pair, fit)
    conv_md = md.split("## Convergence", 1)[1]
    line = next(l for l in conv_md.splitlines() if l.startswith("| `poiseuille` | u over"))
    assert line.endswith(f"| {fit:.2f} |")


def check_plots(d, md):
    figures = re.findall(r"!\[[^\]]*\]\(([^)]+)\)", md)
    assert {"validation_front.png", "validation_probes.png",
            "validation_convergence.png"} <= set(figures)
    import matplotlib.image
    for name in figures:
        with open(d / name, "rb") as f:
            assert f.read(8) == PNG, name
        img = matplotlib.image.imread(d / name)
        assert img.ndim == 3 and min(img.shape[:2]) > 200, (name, img.shape)
        assert img[..., :3].std() > 0.05, name        # not a blank canvas


def check_options(d, rows):
    dirs = {os.path.join(d, r["case"]) for r in rows if r["run"] == "case"}
    for directory in dirs:
        with open(os.path.join(directory, "summary.json")) as f:
            s = json.load(f)
        assert "-gsph_monitor_every -1" in s["command"], s["command"]
        assert "-gsph_png 0" in s["command"] and "gsph_validate" not in s["command"]
    with open(os.path.join(d, "dam_break", "probes.csv")) as f:
        assert f.readline().strip() == "t,p_0,u_0,v_0,p_1,u_1,v_1"


@pytest.mark.parametrize("args, named", [
    (("-gsph_validate_level", "medium"), "-gsph_validate_level"),
    (("-gsph_validate_cases", "dam_break,nothing"), "-gsph_validate_cases"),
    (("-gsph_resolution", "2"), "-gsph_resolution"),
    (("-gsph_case", "poiseuille"), "-gsph_case"),
    (("-gsph_validate_jobs", "0"), "-gsph_validate_jobs"),
])
def test_bad_input(tmp_path, args, named):
    out = tmp_path / "v"
    proc = run_validate(*args, "-gsph_output_dir", out, timeout=120)
    assert proc.returncode == 2, proc.stdout + proc.stderr
    lines = proc.stderr.strip().splitlines()
    assert len(lines) == 1 and lines[0].startswith(f"gsph-validate: error: {named}"), lines
    assert not out.exists()


@pytest.mark.parametrize("h", [[0.1, 0.05, 0.025], [0.3, 0.2, 0.07]])
@pytest.mark.parametrize("p", [1.0, 2.0, 2.7])
def test_orders_exact_on_power_laws(h, p):
    from solvers.validate_tables import orders
    e = 3.7 * np.asarray(h) ** p
    pair, fit = orders(h, e)
    assert len(pair) == 2
    assert all(abs(q - p) < 1e-12 for q in pair) and abs(fit - p) < 1e-12, (pair, fit)


def test_orders_without_an_error():
    from solvers.validate_tables import orders
    pair, fit = orders([0.1, 0.05, 0.025], [1e-2, 0.0, 1e-4])
    assert all(math.isnan(q) for q in pair) and math.isnan(fit)
