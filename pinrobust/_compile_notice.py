"""One line on stderr when numba compiles pinrobust's kernels (the first import after an install).

numba caches compiled kernels (``cache=True``) next to the sources (``pinrobust/__pycache__``)
or under ``NUMBA_CACHE_DIR``; a cache hit loads them in milliseconds, a miss compiles them, which
takes tens of seconds with no output. Rather than guessing from the cache files (their location
depends on the environment, and a stale index is a miss too), this listens to numba's own
``numba:compile`` event, which numba raises only when it compiles, never for a cache hit. The first
such event for a function of pinrobust prints :data:`MESSAGE` once per process; nothing is printed
when every kernel comes from the cache.

It also guards against a stale cache (:func:`purge_stale_caches`): numba keys a cached function
by its *own* source file, so editing a callee in another file (``_linalg.py`` called from
``_kernel.py``) would keep loading the old compiled code — after a ``git pull`` in an editable
checkout, or an upgrade that leaves ``_kernel.py`` unchanged. At import, a digest of every
pinrobust module with compiled functions (and numba's version) is compared with the one stored
next to the caches; when it differs, those modules' cache files are deleted, so they recompile.
This covers caches next to the sources (the default); with ``NUMBA_CACHE_DIR`` set, numba's own
rule applies and a stale cache is the user's to clear.

Imported first by ``pinrobust/__init__.py``, before any kernel module.
"""

from __future__ import annotations

import hashlib
import os
import sys
from pathlib import Path

import numba
from numba.core import event

__all__ = ["MESSAGE", "CompileNotice", "COMPILED_MODULES", "purge_stale_caches"]

#: The package's modules with ``cache=True`` compiled functions (relative to ``pinrobust/``).
#: tests/test_cli.py checks this list against the sources.
COMPILED_MODULES = (
    "_kernel.py", "_kernel_terms.py", "_linalg.py", "references.py", "error_functions/_kinematics.py",
    "simulation/_integrate.py", "uncertainty/psi_bounds.py",
)
#: Name of the digest file kept in ``pinrobust/__pycache__``.
STAMP = "pinrobust-kernels.sha256"

#: The line printed on stderr.
MESSAGE = "pinrobust: compiling kernels (once, ~20 s)…"


class CompileNotice(event.Listener):
    """Prints :data:`MESSAGE` on stderr at the first compilation of a pinrobust function (once)."""

    def __init__(self) -> None:
        self.shown = False

    def on_start(self, ev: event.Event) -> None:
        if self.shown:
            return
        dispatcher = (ev.data or {}).get("dispatcher")
        module = getattr(getattr(dispatcher, "py_func", None), "__module__", "") or ""
        if module == "pinrobust" or module.startswith("pinrobust."):
            self.shown = True
            print(MESSAGE, file=sys.stderr, flush=True)

    def on_end(self, ev: event.Event) -> None:
        pass


_notice = CompileNotice()
event.register("numba:compile", _notice)


def purge_stale_caches(root: Path, modules=COMPILED_MODULES) -> int:
    """Delete numba's cache files of ``modules`` under ``root`` if their sources changed as a set.

    Args:
        root: The package folder (``pinrobust/``).
        modules: Paths, relative to ``root``, of the modules with compiled functions.

    Returns:
        How many cache files were deleted (0 when the stored digest matches, or nothing is cached).
    """
    digest = hashlib.sha256(numba.__version__.encode())
    for rel in sorted(modules):
        digest.update(rel.encode() + b"\0" + (root / rel).read_bytes())
    stamp = root / "__pycache__" / STAMP
    try:
        if stamp.read_text() == digest.hexdigest():
            return 0
    except OSError:
        pass
    removed = 0
    for rel in modules:
        src = root / rel
        for f in (src.parent / "__pycache__").glob(f"{src.stem}.*-*.py*.nb[ic]"):
            try:
                f.unlink()
                removed += 1
            except OSError:  # another process removed it, or a read-only install: numba copes
                pass
    try:
        stamp.parent.mkdir(exist_ok=True)
        tmp = stamp.with_name(f"{STAMP}.{os.getpid()}")
        tmp.write_text(digest.hexdigest())
        os.replace(tmp, stamp)
    except OSError:  # read-only install: nothing cached there either
        pass
    return removed


if not os.environ.get("NUMBA_CACHE_DIR"):
    purge_stale_caches(Path(__file__).resolve().parent)
