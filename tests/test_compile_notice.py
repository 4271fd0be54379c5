"""The numba cache guard of pinrobust._compile_notice: caches of compiled modules are purged when any of
their sources changes (numba itself only looks at each function's own file).

(The one-line compile notice is tested end to end in tests/test_cli.py.)"""

from __future__ import annotations

import os
import re
from pathlib import Path

import pytest

import pinrobust
from pinrobust import _compile_notice as cn

ROOT = Path(pinrobust.__file__).resolve().parent


def test_the_list_of_compiled_modules_is_every_module_with_cached_kernels():
    cached = re.compile(r"jit\(.*cache=True")
    found = {str(p.relative_to(ROOT)) for p in ROOT.rglob("*.py") if cached.search(p.read_text())}
    assert found == set(cn.COMPILED_MODULES), (
        f"add {sorted(found - set(cn.COMPILED_MODULES))} / remove {sorted(set(cn.COMPILED_MODULES) - found)} "
        "in pinrobust._compile_notice.COMPILED_MODULES"
    )


def _cache_files(root: Path, names) -> list[Path]:
    files = []
    for name in names:
        f = root / "__pycache__" / name
        f.write_bytes(b"x")
        files.append(f)
    return files


def test_a_changed_callee_purges_the_callers_cache_and_an_unchanged_set_keeps_it(tmp_path):
    root = tmp_path / "pkg"
    (root / "__pycache__").mkdir(parents=True)
    (root / "caller.py").write_text("x = 1\n")
    (root / "callee.py").write_text("y = 1\n")
    modules = ("caller.py", "callee.py")
    cached = _cache_files(root, ["caller.step-10.py311.nbi", "caller.step-10.py311.1.nbc", "callee.f-3.py311.nbi"])
    other = _cache_files(root, ["unrelated.g-1.py311.nbi", "caller_more.h-2.py311.nbi"])
    assert cn.purge_stale_caches(root, modules) == 3  # no stamp yet: whatever is there may be stale
    assert not any(f.exists() for f in cached) and all(f.exists() for f in other)
    stamp = (root / "__pycache__" / cn.STAMP).read_text()

    cached = _cache_files(root, ["caller.step-10.py311.nbi", "callee.f-3.py311.nbi"])
    assert cn.purge_stale_caches(root, modules) == 0  # same sources: the compiled code is kept
    assert all(f.exists() for f in cached)

    (root / "callee.py").write_text("y = 2\n")  # only the callee changes
    assert cn.purge_stale_caches(root, modules) == 2
    assert not any(f.exists() for f in cached) and all(f.exists() for f in other)
    assert (root / "__pycache__" / cn.STAMP).read_text() != stamp


def test_importing_the_package_leaves_a_stamp_next_to_its_caches():
    pycache = ROOT / "__pycache__"
    if os.environ.get("NUMBA_CACHE_DIR") or not os.access(pycache, os.W_OK):
        pytest.skip("the guard acts only on caches next to the sources (no NUMBA_CACHE_DIR, writable __pycache__)")
    assert (pycache / cn.STAMP).is_file()
    assert cn.purge_stale_caches(ROOT) == 0  # the digest the import stored is the sources' digest
