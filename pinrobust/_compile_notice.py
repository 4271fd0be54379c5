"""One line on stderr when numba compiles pinrobust's kernels (the first import after an install).

numba caches compiled kernels (``cache=True``) next to the sources (``pinrobust/__pycache__``)
or under ``NUMBA_CACHE_DIR``; a cache hit loads them in milliseconds, a miss compiles them, which
takes tens of seconds with no output. Rather than guessing from the cache files (their location
depends on the environment, and a stale index is a miss too), this listens to numba's own
``numba:compile`` event, which numba raises only when it compiles, never for a cache hit. The first
such event for a function of pinrobust prints :data:`MESSAGE` once per process; nothing is printed
when every kernel comes from the cache.

Imported first by ``pinrobust/__init__.py``, before any kernel module.
"""

from __future__ import annotations

import sys

from numba.core import event

__all__ = ["MESSAGE", "CompileNotice"]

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
