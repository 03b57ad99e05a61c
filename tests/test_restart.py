"""Checkpoint/restart: a run of N steps equals, bit for bit, a run of N/2
steps restarted for N/2 more; a run killed while writing leaves readable,
restartable outputs; SIGTERM and SIGINT write a checkpoint of the step they
finish, a second signal stops at once; -gsph_checkpoint_every."""
import glob
import json
import os
import re
import signal
import subprocess
import time

import h5py
import numpy as np
import pytest

from conftest import GSPH, ROOT, clean_env, run_gsph, warm_kernels
from gsph.output import OUTPUT_FIELDS

QUIET = ("-gsph_monitor_every", "-1", "-gsph_png", "0")


def last_frame(d):
    return sorted(glob.glob(os.path.join(d, "particles_*.h5")))[-1]


def read(path):
    with h5py.File(path, "r") as f:
        return {k: f[k][...] for k in OUTPUT_FIELDS}, dict(f.attrs)


@pytest.mark.parametrize("case_args", [
    # predictor-corrector history (rates), lumped mass, the drop (whose own
    # default is the leapfrog)
    ("-gsph_case", "elliptical_drop", "-gsph_elliptical_drop_dx", "0.1", "-gsph_scheme", "pc",
     "-gsph_elliptical_drop_output_every", "0.00005"),
    # leapfrog, consistent mass (KSP warm start from the stored guess)
    ("-gsph_case", "elliptical_drop", "-gsph_elliptical_drop_dx", "0.1",
     "-gsph_mass", "consistent", "-gsph_kernel", "wendland2", "-gsph_scheme", "leapfrog"),
    # walls, restart between two output times, the case's own records
    ("-gsph_case", "dam_break", "-gsph_dam_break_nx", "6",
     "-gsph_dam_break_output_every", "0.005"),
    # quadrature points that move by (48): their positions are restart state
    # (on the predictor-corrector, as the quadratures' measurements)
    ("-gsph_case", "elliptical_drop", "-gsph_elliptical_drop_dx", "0.1", "-gsph_scheme", "pc",
     "-gsph_quadrature", "attached", "-gsph_quadrature_attached_motion", "interpolated"),
    ("-gsph_case", "elliptical_drop", "-gsph_elliptical_drop_dx", "0.1", "-gsph_scheme", "pc",
     "-gsph_quadrature", "stress_points"),
    # periodic images, wrapped positions, mirror nodes of no-slip walls
    ("-gsph_case", "poiseuille", "-gsph_poiseuille_ny", "10",
     "-gsph_poiseuille_output_every", "0.004"),
    # ghost nodes behind a 3D mesh's facets, their groups rebuilt on restart
    ("-gsph_case", "examples/cylinder_tank.py", "-gsph_output_every", "0.002"),
], ids=["drop-pc-lumped", "drop-leapfrog-consistent", "dam_break-pc",
        "drop-attached-interpolated", "drop-stress-points", "poiseuille", "cylinder_tank"])
def test_restart_is_bit_identical(tmp_path, case_args):
    full, half = tmp_path / "full", tmp_path / "half"
    warm_kernels(tmp_path / "warm", *case_args)
    run_gsph(*case_args, *QUIET, "-ts_max_steps", "40", "-gsph_output_dir", full)
    run_gsph(*case_args, *QUIET, "-ts_max_steps", "23", "-gsph_output_dir", half)
    first = last_frame(half)
    before = open(first, "rb").read()
    # the stored options continue the run; -ts_max_steps counts the whole run
    run_gsph("-gsph_restart", first, "-ts_max_steps", "40")
    assert open(first, "rb").read() == before        # the restart file is kept
    a, ta = read(last_frame(full))
    b, tb = read(last_frame(half))
    assert ta["step"] == tb["step"] == 40 and ta["time"] == tb["time"]
    for k in OUTPUT_FIELDS:
        assert np.array_equal(a[k], b[k]), k
    with open(half / "summary.json") as f:
        s = json.load(f)
    assert s["steps"] == 40 and s["steps_this_run"] == 17
    assert s["restarted_from"] == os.path.abspath(first)
    if (full / "front.csv").exists():
        assert (full / "front.csv").read_text() == (half / "front.csv").read_text()
    # the XDMF series of the restarted directory lists every frame once
    frames = [os.path.basename(p) for p in sorted(glob.glob(str(half / "particles_*.h5")))]
    xdmf = (half / "particles.xdmf").read_text()
    assert all(xdmf.count(f"{p}:/position") == 1 for p in frames)


def _popen(*args):
    env = clean_env()
    return subprocess.Popen([GSPH, *map(str, args)], cwd=ROOT, env=env,
                            stdout=subprocess.PIPE, stderr=subprocess.PIPE, text=True)


def test_sigkill_while_writing_keeps_previous_output(tmp_path):
    """SIGKILL the moment a temporary output file appears (the run is in the
    middle of writing): every particles_*.h5 is complete and the last one
    restarts the run to its end."""
    out = tmp_path / "db"
    proc = _popen("-gsph_case", "dam_break", "-gsph_dam_break_nx", "20", "-gsph_shape",
                  "shepard", "-gsph_dam_break_output_every", "0.0005",
                  "-gsph_output_dir", out, *QUIET)
    caught = None
    t0 = time.monotonic()
    while proc.poll() is None and time.monotonic() - t0 < 300:
        if out.is_dir():
            tmp = [f for f in os.listdir(out) if f.endswith(".tmp")
                   and f.startswith(".particles_")]
            if tmp and len(os.listdir(out)) > 8:
                proc.send_signal(signal.SIGKILL)
                caught = tmp[0]
                break
        time.sleep(0.0002)
    proc.wait()
    assert caught is not None, "the run ended before a write could be interrupted"
    assert proc.returncode == -signal.SIGKILL
    frames = sorted(glob.glob(str(out / "particles_*.h5")))
    assert len(frames) >= 2
    for p in frames:                       # all complete, all readable
        data, attrs = read(p)
        assert np.isfinite(data["position"]).all() and "time" in attrs
    t_last = read(frames[-1])[1]["time"]
    proc = run_gsph("-gsph_restart", frames[-1], "-ts_max_time", t_last + 0.005, *QUIET)
    with open(out / "summary.json") as f:
        s = json.load(f)
    assert abs(s["final_time"] - (t_last + 0.005)) < 1e-12 and s["wall_crossings"] == 0


def test_sigterm_writes_checkpoint_and_restart_finishes(tmp_path):
    out = tmp_path / "db"
    proc = _popen("-gsph_case", "dam_break", "-gsph_dam_break_nx", "12", "-gsph_shape",
                  "shepard", "-gsph_output_dir", out, *QUIET)
    t0 = time.monotonic()
    while not (out / "particles_0001.h5").exists() and time.monotonic() - t0 < 300:
        assert proc.poll() is None, proc.communicate()
        time.sleep(0.01)
    proc.send_signal(signal.SIGTERM)
    _, err = proc.communicate(timeout=120)
    assert proc.returncode == 128 + signal.SIGTERM, err
    assert "interrupted by SIGTERM" in err and "Traceback" not in err
    ck = out / "checkpoint.h5"
    data, attrs = read(ck)
    assert 0 < attrs["time"] < 0.3
    run_gsph("-gsph_restart", ck, *QUIET)
    with open(out / "summary.json") as f:
        s = json.load(f)
    assert abs(s["final_time"] - 0.3) < 1e-12 and s["steps"] > attrs["step"]


SIGNALLED = ("-gsph_case", "dam_break", "-gsph_dam_break_nx", "12", "-gsph_shape",
             "shepard", "-gsph_scheme", "pc", "-gsph_kernel", "cubic") + QUIET


def _signalled_run(out, *signals):
    """The dam break to its end, sent ``signals`` back to back once its
    first output time is written; (exit status, stderr)."""
    proc = _popen(*SIGNALLED, "-gsph_output_dir", out)
    t0 = time.monotonic()
    while not (out / "particles_0001.h5").exists() and time.monotonic() - t0 < 300:
        assert proc.poll() is None, proc.communicate()
        time.sleep(0.01)
    for s in signals:
        proc.send_signal(s)
    _, err = proc.communicate(timeout=120)
    return proc.returncode, err


def test_sigint_checkpoints_the_step_it_finished(tmp_path):
    """SIGINT: exit status 128 + 2, the message names the step, and
    checkpoint.h5 holds that step's state, bit for bit the last frame of
    the same run stopped there by -ts_max_steps."""
    code, err = _signalled_run(tmp_path / "db", signal.SIGINT)
    assert code == 128 + signal.SIGINT, err
    assert "Traceback" not in err
    m = re.search(r"interrupted by SIGINT at step (\d+), t = (\S+) s; checkpoint (\S+);", err)
    assert m is not None, err
    step, t = int(m.group(1)), float(m.group(2))
    ck = tmp_path / "db" / "checkpoint.h5"
    assert m.group(3) == str(ck)
    got, attrs = read(ck)
    assert attrs["step"] == step and attrs["time"] == pytest.approx(t, rel=1e-5)
    run_gsph(*SIGNALLED, "-ts_max_steps", step, "-gsph_output_dir", tmp_path / "ref")
    want, ref = read(last_frame(tmp_path / "ref"))
    assert ref["step"] == step and ref["time"] == attrs["time"]
    for k in OUTPUT_FIELDS:
        assert np.array_equal(got[k], want[k]), k


@pytest.fixture(scope="module")
def second_signal(tmp_path_factory):
    """SIGINT and SIGTERM back to back: the first asks for the end of the
    step, the second (handled right after it) stops at once."""
    out = tmp_path_factory.mktemp("second") / "db"
    code, err = _signalled_run(out, signal.SIGINT, signal.SIGTERM)
    return out, code, err


def test_second_signal_stops_at_once(second_signal):
    """No checkpoint and no further frame: the step is not finished."""
    out, code, err = second_signal
    assert code != 0, err
    assert not (out / "checkpoint.h5").exists()
    # a write cut short leaves its hidden temporary (.front.csv.tmp, seen
    # under load), never a damaged file: the files themselves are replaced
    # by rename only
    names = sorted(n for n in os.listdir(out) if not n.startswith("."))
    assert names == ["forces.csv", "front.csv", "particles.xdmf", "particles_0000.h5",
                     "particles_0001.h5", "walls.vtk"]
    assert "interrupted by SIGINT" not in err


def test_second_signal_exits_with_a_documented_status(second_signal):
    """The second signal ends the process at once with 128 + n, one line
    and no traceback (it raised from the signal handler before: a
    traceback, then exit status 1 or a crash at exit)."""
    _, code, err = second_signal
    assert code in (128 + signal.SIGINT, 128 + signal.SIGTERM), (code, err[-2000:])
    assert "Traceback" not in err
    assert "stopped at once by a second signal" in err


def test_checkpoint_every_wall_clock_minutes(tmp_path):
    run_gsph("-gsph_case", "elliptical_drop", "-gsph_elliptical_drop_dx", "0.1",
             "-gsph_scheme", "pc",         # whose rates the checkpoint keeps
             "-ts_max_steps", "30", "-gsph_checkpoint_every", "1e-6",
             "-gsph_output_dir", tmp_path, *QUIET)
    _, attrs = read(tmp_path / "checkpoint.h5")
    assert attrs["step"] == 30
    with h5py.File(tmp_path / "checkpoint.h5", "r") as f:
        assert "rates" in f["restart"] and json.loads(f["restart"].attrs["options"])[
            "gsph_case"] == "elliptical_drop"


def test_restart_in_place_continues_the_frame_series(tmp_path):
    """Restarting from a frame into its own directory writes the later
    output times only (it used to write an extra frame one step in)."""
    args = ("-gsph_case", "dam_break", "-gsph_dam_break_nx", "6", "-gsph_shape", "shepard",
            "-gsph_dam_break_output_every", "0.01", "-ts_max_time", "0.03") + QUIET
    run_gsph(*args, "-gsph_output_dir", tmp_path)
    want = [read(p)[1]["time"] for p in sorted(glob.glob(str(tmp_path / "particles_*.h5")))]
    final = read(last_frame(tmp_path))[0]
    for p in sorted(glob.glob(str(tmp_path / "particles_*.h5")))[2:]:
        os.remove(p)
    run_gsph("-gsph_restart", tmp_path / "particles_0001.h5", "-ts_max_time", "0.03")
    got = [read(p)[1]["time"] for p in sorted(glob.glob(str(tmp_path / "particles_*.h5")))]
    assert got == pytest.approx(want) and len(got) == 4
    again = read(last_frame(tmp_path))[0]
    for k in OUTPUT_FIELDS:
        np.testing.assert_array_equal(final[k], again[k])
