"""Every how-to page (``docs/howto-*.md``) runs, at a tiny size: its blocks
in order, in a fresh directory that has the repository's ``examples/``.

- a ``sh`` block's lines are commands: ``gsph ...`` (and ``gsph-study``,
  ``gsph-validate``) and ``mpiexec -n N gsph ...`` run the installed
  drivers with the page's tiny options appended
  (its comment ``<!-- tiny: OPTIONS -->``); ``cp``, ``mkdir`` and ``ls``
  run as written; ``make``, ``sbatch``, ``paraview`` and ``export`` lines
  are the reader's (installing, a batch system, a viewer) and are skipped;
  a command that fails fails the test; ``bash`` blocks are shown, not run
  (a batch script);
- a ``python`` block runs in that directory, the blocks of a page sharing
  one namespace, so a page's own checks (its ``assert`` lines) are the
  test's.
"""
import glob
import os
import re
import shlex
import subprocess

import pytest

from conftest import GSPH, ROOT, clean_env

PAGES = sorted(glob.glob(os.path.join(ROOT, "docs", "howto-*.md")))
BLOCK = re.compile(r"^```(sh|python)\n(.*?)^```", re.M | re.S)
SKIP = ("make", "sbatch", "paraview", "export", "#SBATCH", "module")
RUN = ("cp", "mkdir", "ls")
DRIVERS = ("gsph", "gsph-study", "gsph-validate")


def blocks(page):
    text = open(page, encoding="utf-8").read()
    tiny = re.search(r"<!-- tiny: (.*?) -->", text)
    return BLOCK.findall(text), shlex.split(tiny.group(1)) if tiny else []


def command(line, tiny):
    """The argv of one ``sh`` line (None: skipped)."""
    words = shlex.split(line)
    if not words or words[0].startswith("#") or words[0] in SKIP:
        return None
    if words[0] in DRIVERS:
        return [os.path.join(os.path.dirname(GSPH), words[0]), *words[1:], *tiny]
    if words[0] == "mpiexec" and "gsph" in words:
        k = words.index("gsph")
        return [*words[:k], GSPH, *words[k + 1:], *tiny]
    assert words[0] in RUN, f"a how-to runs gsph, mpiexec and {RUN}, not {line!r}"
    return words


def test_there_are_howtos():
    assert len(PAGES) >= 4


@pytest.mark.parametrize("page", PAGES, ids=os.path.basename)
def test_howto_runs(page, tmp_path):
    os.symlink(os.path.join(ROOT, "examples"), tmp_path / "examples")
    found, tiny = blocks(page)
    assert any(kind == "sh" for kind, _ in found), "a how-to shows how to run it"
    namespace = {"__name__": "howto"}
    env = clean_env(NUMBA_NUM_THREADS="1", OMPI_MCA_mpi_yield_when_idle="1")
    cwd = os.getcwd()
    for kind, code in found:
        if kind == "sh":
            for line in code.replace("\\\n", " ").splitlines():
                argv = command(line, tiny)
                if argv is None:
                    continue
                proc = subprocess.run(argv, cwd=tmp_path, env=env, capture_output=True,
                                      text=True, timeout=300)
                assert proc.returncode == 0, f"{line}\n{proc.stdout}\n{proc.stderr}"
        else:
            os.chdir(tmp_path)
            try:
                exec(compile(code, f"{os.path.basename(page)}", "exec"), namespace)
            finally:
                os.chdir(cwd)
