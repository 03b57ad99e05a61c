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
