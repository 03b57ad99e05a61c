"""gsph.kernel_cache: numba's cache keyed by the whole package's sources, so
that a kernel calling into an edited module is compiled afresh."""
import os

import numba.core.config as numba_config

import gsph
from gsph import kernel_cache


def test_numba_caches_in_the_directory_of_these_sources():
    here = os.path.dirname(gsph.__file__)
    assert numba_config.CACHE_DIR == os.path.join(kernel_cache.cache_root(),
                                                  kernel_cache.source_key(here))


def test_a_change_in_any_module_is_a_new_key(tmp_path):
    pkg = tmp_path / "pkg"
    pkg.mkdir()
    (pkg / "a.py").write_text("def f():\n    return 1\n")
    (pkg / "b.py").write_text("x = 2\n")
    (pkg / "notes.txt").write_text("not a source")
    k0 = kernel_cache.source_key(str(pkg))
    (pkg / "notes.txt").write_text("changed")
    assert kernel_cache.source_key(str(pkg)) == k0
    (pkg / "b.py").write_text("x = 3\n")           # the module a kernel calls into
    k1 = kernel_cache.source_key(str(pkg))
    assert k1 != k0
    (pkg / "b.py").write_text("x = 2\n")
    assert kernel_cache.source_key(str(pkg)) == k0


def test_the_cache_goes_under_numba_cache_dir_and_old_versions_are_pruned(
        tmp_path, monkeypatch):
    monkeypatch.setenv("NUMBA_CACHE_DIR", str(tmp_path / "cache"))
    root = tmp_path / "cache" / "gsph-kernels"
    root.mkdir(parents=True)
    for i in range(12):                       # older versions, oldest first
        d = root / f"old{i:02d}"
        d.mkdir()
        os.utime(d, (1000.0 + i, 1000.0 + i))
    pkg = tmp_path / "pkg"
    pkg.mkdir()
    (pkg / "a.py").write_text("y = 1\n")
    saved = numba_config.CACHE_DIR
    try:
        path = kernel_cache.use_source_keyed_cache(str(pkg))
        assert numba_config.CACHE_DIR == path
    finally:
        numba_config.CACHE_DIR = saved
    assert path == str(root / kernel_cache.source_key(str(pkg)))
    kept = set(os.listdir(root))
    assert len(kept) == kernel_cache.KEEP
    # this version and the seven newest old ones
    assert kept == {os.path.basename(path)} | {f"old{i:02d}" for i in range(5, 12)}


#: runs, each with a restart, that go through every path into the kernels a
#: bit-for-bit comparison relies on: the TS's stages, the state's own views,
#: the observers' read-only views (quadrature set-up), walls of each model
_VARIANT_RUNS = [
    ("-gsph_case", "elliptical_drop", "-gsph_elliptical_drop_dx", "0.1",
     "-gsph_mass", "consistent", "-gsph_kernel", "wendland2", "-gsph_scheme", "leapfrog"),
    ("-gsph_case", "elliptical_drop", "-gsph_elliptical_drop_dx", "0.1", "-gsph_scheme", "pc",
     "-gsph_quadrature", "attached", "-gsph_quadrature_attached_motion", "interpolated"),
    ("-gsph_case", "dam_break", "-gsph_dam_break_nx", "6"),
    ("-gsph_case", "dam_break", "-gsph_dam_break_nx", "6", "-gsph_wall_model", "facets"),
    ("-gsph_case", "dam_break_3d", "-gsph_resolution", "0.25", "-gsph_wall_model", "planes"),
]

_VARIANTS_SCRIPT = """
import glob, json, sys
sys.path.insert(0, "tests")
from conftest import run_gsph
from numba.core.registry import CPUDispatcher
quiet = ("-gsph_monitor_every", "-1", "-gsph_png", "0")
for i, args in enumerate(json.loads(sys.argv[1])):
    out = f"{sys.argv[2]}/run{i}"
    run_gsph(*args, *quiet, "-ts_max_steps", "6", "-gsph_output_dir", out)
    run_gsph("-gsph_restart", sorted(glob.glob(out + "/particles_*.h5"))[-1], *quiet,
             "-ts_max_steps", "10")
found = []
for name, mod in sorted(sys.modules.items()):
    if not name.startswith("gsph") or mod is None:
        continue
    for k, f in vars(mod).items():
        if isinstance(f, CPUDispatcher) and f.__module__ == name:
            flags = {tuple(getattr(t, "mutable", None) for t in sig) for sig in f.signatures}
            shapes = {tuple(str(t).replace("readonly ", "") for t in sig)
                      for sig in f.signatures}
            if len(flags) > len(shapes):
                found.append(f"{name}.{k}: {[str(s) for s in f.signatures]}")
print(json.dumps(found))
"""


def test_each_kernel_is_compiled_for_one_writeable_flag(tmp_path):
    """Numba compiles a kernel once per writeable flag of its array
    arguments, and the two variants may round differently (one compiled in
    this process, the other loaded from the cache another process wrote).
    A run that called both, from the TS's stages and from a read-only view
    of the state, would not restart to the bit. Runs of each wall model and
    path, in a process of their own: no kernel has a read-only and a
    writeable variant of the same types."""
    import json
    import subprocess
    import sys

    from conftest import ROOT, clean_env
    proc = subprocess.run([sys.executable, "-c", _VARIANTS_SCRIPT, json.dumps(_VARIANT_RUNS),
                           str(tmp_path)], capture_output=True, text=True, cwd=ROOT,
                          env=clean_env(), timeout=600)
    assert proc.returncode == 0, proc.stderr[-3000:]
    assert json.loads(proc.stdout.strip().splitlines()[-1]) == []
