"""The dam-break benchmark script runs end to end at a tiny size and writes
one JSON record per (size, mass) configuration."""
import json
import math
import os
import re
import subprocess
import sys

import pytest

from conftest import clean_env

ROOT = os.path.dirname(os.path.dirname(os.path.abspath(__file__)))
SCRIPT = os.path.join(ROOT, "benchmarks", "bench_dam_break.py")


def says_where_it_comes_from(doc, script):
    """A benchmark's JSON record names its date, command, machine and commit."""
    import re
    assert re.fullmatch(r"\d{4}-\d\d-\d\d", doc["date"]) and "cores" in doc["machine"]
    assert doc["command"].startswith(f"python {script} ")
    assert doc["commit"] is None or re.fullmatch(r"[0-9a-f]{40}", doc["commit"])


def test_bench_dam_break_tiny(tmp_path):
    out = tmp_path / "bench.json"
    proc = subprocess.run(
        [sys.executable, SCRIPT, "--sizes", "6", "--steps-lumped", "3",
         "--steps-consistent", "2", "--masses", "lumped,consistent,consistent:wendland2",
         "--json", str(out)],
        capture_output=True, text=True, timeout=120, cwd=ROOT)
    assert proc.returncode == 0, proc.stdout + proc.stderr
    assert "warm-up" in proc.stdout
    doc = json.loads(out.read_text())
    says_where_it_comes_from(doc, "benchmarks/bench_dam_break.py")
    recs = doc["results"]
    assert sorted((r["nx"], r["mass"]) for r in recs) == [
        (6, "consistent"), (6, "consistent:wendland2"), (6, "lumped")]
    for r in recs:
        assert r["status"] == "ok", r
        assert r["particles"] == r["n_fluid"] + r["n_wall"] > 0
        assert r["steps"] == (3 if r["mass"] == "lumped" else 2)
        assert r["command"].count("-gsph_kernel wendland2") == r["mass"].endswith("wendland2")
        assert r["particle_steps_per_second"] > 0
        assert r["peak_rss_mb"] > 0
        # the phase profile from -log_view: the mass solve only where there is one
        assert r["phases"]["gsph.neighbors"] > 0 and r["phases"]["gsph.shape"] > 0
        assert (r["phases"].get("gsph.mass.solve", 0.0) > 0) == r["mass"].startswith("consistent")
    assert "time per step by phase" in proc.stdout and "mass.solve" in proc.stdout
    # a ratio only where the lumped run of the same kernel exists
    assert [q["kernel"] for q in doc["consistent_over_lumped_cost_per_step"]] == ["cubic"]


def test_bench_elliptical_drop_tiny_slope(tmp_path):
    """``--case elliptical_drop``: sizes are the particles across the
    diameter, the particle count is the case's own, the slope over two sizes
    is printed against all particles (no walls, so no fluid-only line)."""
    sys.path.insert(0, os.path.join(ROOT, "benchmarks"))
    try:
        from bench_dam_break import expected_particles
    finally:
        sys.path.pop(0)
    out = tmp_path / "bench.json"
    proc = subprocess.run(
        [sys.executable, SCRIPT, "--case", "elliptical_drop", "--sizes", "16,24",
         "--steps-lumped", "3", "--masses", "lumped", "--json", str(out)],
        capture_output=True, text=True, timeout=120, cwd=ROOT)
    assert proc.returncode == 0, proc.stdout + proc.stderr
    doc = json.loads(out.read_text())
    assert doc["benchmark"] == "elliptical_drop"
    recs = doc["results"]
    assert [r["nx"] for r in recs] == [16, 24]
    for r in recs:
        assert r["status"] == "ok" and r["case"] == "elliptical_drop", r
        assert r["n_wall"] == 0 and r["particles"] == expected_particles(r["nx"], "elliptical_drop")
        assert r["config"].startswith("elliptical_drop-") and "-gsph_elliptical_drop_dx" in r["command"]
    assert "log-log slope" in proc.stdout and "vs fluid particles" not in proc.stdout
    # a figure, not a timing assertion: 3 steps at these sizes are noise
    # (-0.43 under load on 2026-12-15)
    assert math.isfinite(doc["lumped_loglog_slope"])


def test_compare_pysph_script_runs_gsph_side_tiny(tmp_path):
    """The comparison script at toy size, gsph side only (no network), serial
    and on every core: its table, the four time-to-solution lines saying n/a
    without PySPH, the phase breakdown, and the errors in the records."""
    script = os.path.join(ROOT, "benchmarks", "compare_pysph.py")
    out = tmp_path / "cmp.json"
    # without the two cold-cache runs that time the compilation (20 s of 27)
    proc = subprocess.run([sys.executable, script, "--tiny", "--no-pysph", "--no-jit-timing",
                           "--json", str(out)],
                          capture_output=True, text=True, timeout=300, cwd=ROOT,
                          env=clean_env())
    assert proc.returncode == 0, proc.stdout + proc.stderr
    assert "| gsph | dam_break | 1 |" in proc.stdout and "| gsph | elliptical_drop |" in proc.stdout
    head = "time-to-solution speed-up (PySPH wall s / gsph wall s), "
    lines = [l for l in proc.stdout.splitlines() if l.startswith(head)]
    assert [l[len(head):].split(":")[0] for l in lines] == [
        "dam_break", "elliptical_drop", "dam_break all cores", "elliptical_drop all cores"]
    assert all(": n/a (PySPH not run; gsph " in l for l in lines), lines
    # the phases by time: at this toy size their order is noise
    assert re.search(r"dam_break serial time per step by phase \(-log_view\): .*nodal \d",
                     proc.stdout), proc.stdout
    says_where_it_comes_from(json.loads(out.read_text()), "benchmarks/compare_pysph.py")
    recs = json.loads(out.read_text())["results"]
    assert [(r["case"], r["serial"]) for r in recs] == [
        ("dam_break", True), ("elliptical_drop", True),
        ("dam_break", False), ("elliptical_drop", False)]
    for r in recs:
        assert r["status"] == "ok" and r["steps"] > 0 and r["process_seconds"] > r["loop_seconds"]
        assert r["final_time"] == pytest.approx(r["target_time"])
    # the toy run ends before the data's second point (T = 0.381): only
    # T = 0 is compared, where gsph's front is at a - 0.09 dx (first
    # particle centres at 0.91 dx from the wall), dx = a / 6
    for r in recs[::2]:
        assert r["front_error"] == pytest.approx(0.09 / 6, rel=1e-6)
    for r in recs[1::2]:
        assert r["semi_major_axis_error"] < 0.01


def test_compare_pysph_3d_script_runs_gsph_side_tiny(tmp_path):
    """The 3D comparison at toy size, gsph side only: both gsph
    configurations in the table, their speed-up lines n/a without PySPH, the
    fluid count PySPH's matched spacing would give equal to gsph's."""
    script = os.path.join(ROOT, "benchmarks", "compare_pysph_3d.py")
    out = tmp_path / "cmp3d.json"
    proc = subprocess.run([sys.executable, script, "--tiny", "--no-pysph", "--json", str(out)],
                          capture_output=True, text=True, timeout=120, cwd=ROOT,
                          env=clean_env())
    assert proc.returncode == 0, proc.stdout + proc.stderr
    assert "| gsph | dam_break_3d | 72 |" in proc.stdout
    assert "| gsph | dam_break_3d fast | 72 |" in proc.stdout
    head = "time-to-solution speed-up (PySPH wall s / gsph wall s), "
    lines = [l for l in proc.stdout.splitlines() if l.startswith(head)]
    assert [l[len(head):].split(":")[0] for l in lines] == ["dam_break_3d", "dam_break_3d fast"]
    assert all(": n/a (PySPH not run; gsph " in l for l in lines), lines
    assert "72 fluid particles against gsph's 72" in proc.stdout
    assert "no obstacle" in proc.stdout
    recs = json.loads(out.read_text())["results"]
    assert [r["case"] for r in recs] == ["dam_break_3d", "dam_break_3d fast"]
    for r in recs:
        # the case's walls are planes: no wall particles
        assert r["status"] == "ok" and r["n_fluid"] == 72 and r["particles"] == r["n_fluid"]
        assert r["final_time"] == pytest.approx(r["target_time"])


def test_front_error_against_koshizuka_oka():
    """The front error of the comparison: zero on the data itself, the
    relative offset for a front 10 % ahead, only the data within the run."""
    sys.path.insert(0, os.path.join(ROOT, "benchmarks"))
    try:
        from compare_pysph import G, front_error, reference_front
    finally:
        sys.path.pop(0)
    ref = reference_front()
    assert ref.shape == (9, 2) and ref[0, 1] == 1.0
    a = 0.146                      # the experiment's column, T = t sqrt(2 g / a)
    t = ref[:, 0] / math.sqrt(2 * G / a)
    assert front_error(t, ref[:, 1] * a, a) < 1e-12
    assert front_error(t, 1.1 * ref[:, 1] * a, a) == pytest.approx(0.1)
    # a run to T = 1.153 is compared at the first four points only (past
    # its end the interpolation would hold Z = 1.505 against 1.892 ...)
    assert front_error(t[:4], ref[:4, 1] * a, a) < 1e-12


def test_bench_mpi_script_runs_tiny(tmp_path):
    """The strong-scaling script at toy size: one rank and two, its table,
    the JSON records with the ghost-exchange time of the 2-rank run."""
    script = os.path.join(ROOT, "benchmarks", "bench_mpi.py")
    out = tmp_path / "mpi.json"
    proc = subprocess.run([sys.executable, script, "--nx", "8", "--steps", "3", "--repeat", "1",
                           "--no-migration-run", "--json", str(out)],
                          capture_output=True, text=True, timeout=300, cwd=ROOT,
                          # without the MPI job's variables (conftest.clean_env)
                          env=clean_env())
    assert proc.returncode == 0, proc.stdout + proc.stderr
    assert "strong scaling, dam_break-" in proc.stdout
    says_where_it_comes_from(json.loads(out.read_text()), "benchmarks/bench_mpi.py")
    recs = json.loads(out.read_text())["scaling"]
    assert sorted(recs) == ["1", "2"]
    for r in recs.values():
        assert r["steps"] == 3 and r["pss"] > 0 and r["particles"] == 2 * 64 + 48 * 8 + 1
    assert recs["2"]["events"]["gsph.halo"] > 0


def test_bench_memory_tiny():
    """The bandwidth benchmark at toy size: a positive triad bandwidth, the
    step time from the difference of two runs, the byte floor of the
    fluid pairs (2 (4 + 8 + 8 dim) + 4 B a pair) and their ratio."""
    script = os.path.join(ROOT, "benchmarks", "bench_memory.py")
    proc = subprocess.run([sys.executable, script, "--mib", "8", "--repeat", "2", "--nx", "6",
                           "--steps", "10"], capture_output=True, text=True, timeout=120,
                          cwd=ROOT, env=clean_env())
    assert proc.returncode == 0, proc.stdout + proc.stderr
    bw = float(re.search(r"STREAM triad, 3 x 8 MiB, best of 2: ([\d.]+) GB/s", proc.stdout)[1])
    assert bw > 0
    m = re.search(r"floor: (\d+) fluid pairs x (\d+) B = ([\d.]+) MB a step", proc.stdout)
    assert m and int(m[2]) == 2 * (4 + 8 + 16) + 4
    assert float(m[3]) == pytest.approx(int(m[1]) * int(m[2]) / 1e6, abs=0.01)
    # (at this size the difference of two runs may be noise, of either sign)
    assert re.search(r"step time / floor time: -?[\d.]+", proc.stdout), proc.stdout


def test_bench_partition_tiny():
    """The offline partition benchmark on a tiny column (8 x 8 x 16): two
    parts are the halves across its height, each receiving the 5 layers of
    64 particles within 5.2 dx of its box (320 / 512); the ideal cube of
    512 particles needs (18.4^3 - 8^3) / 8^3."""
    script = os.path.join(ROOT, "benchmarks", "bench_partition.py")
    proc = subprocess.run([sys.executable, script, "--nx", "8", "--parts", "2", "8"],
                          capture_output=True, text=True, timeout=120, cwd=ROOT,
                          env=clean_env())
    assert proc.returncode == 0, proc.stdout + proc.stderr
    assert "| 2 | 512 | 1.000 | 0.625, 0.625 |" in proc.stdout, proc.stdout
    ideal = (18.4 ** 3 - 8 ** 3) / 8 ** 3
    assert f"| {ideal:.3f} |" in proc.stdout, proc.stdout
    assert "| 8 | 128 | 1.000 |" in proc.stdout, proc.stdout


def test_bench_projection_tiny(tmp_path):
    """The projection's scaling script at toy sizes: a row per size with
    its particle count (the column nx x 2nx), two steps each, the pressure
    solve's share and its KSP's iterations from the runs' own reports."""
    script = os.path.join(ROOT, "benchmarks", "bench_projection.py")
    out = tmp_path / "projection.json"
    proc = subprocess.run([sys.executable, script, "--nx", "8,12", "--steps", "2",
                           "--json", str(out)], capture_output=True, text=True, timeout=300,
                          cwd=ROOT, env=clean_env())
    assert proc.returncode == 0, proc.stdout + proc.stderr
    doc = json.loads(out.read_text())
    says_where_it_comes_from(doc, "benchmarks/bench_projection.py")
    recs = doc["results"]
    assert [r["particles"] for r in recs] == [128, 288]
    for r in recs:
        assert r["steps"] == 2 and r["iterations"] > 0
        assert 0 < r["events"]["gsph.pressure.solve"] < r["seconds"]
