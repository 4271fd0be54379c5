"""Results folders (checked before a study runs, fresh by default, written atomically, strict JSON)
and progress bars of long runs."""

from __future__ import annotations

import os
import sys
import tempfile
import time
from pathlib import Path
from typing import Callable, Optional, TextIO

import numpy as np

from ..exceptions import InvalidParameterError

__all__ = ["prepare_out", "fresh_out", "write_atomic", "strict_row", "Progress", "ProgressArg", "progress_callback",
           "format_duration"]


def fresh_out(study: str, parent: Path | str = ".") -> Path:
    """A results folder that does not exist yet: ``<parent>/pinrobust-<study>-<YYYYmmdd-HHMMSS>``.

    The default of ``pinrobust bench`` / ``compare`` and of the ``bench/*.py`` scripts, so that a run
    never writes into the package or the checkout's ``bench/results`` unless asked (``--out
    bench/results``). A suffix ``-2``, ``-3``, ... is added if a folder of that name exists (two runs
    in the same second). Nothing is created here (:func:`prepare_out` does).

    Args:
        study: What the folder holds (``"bench"``, ``"compare"``, ...).
        parent: Where it goes (default: the current directory).
    """
    base = Path(parent) / f"pinrobust-{study}-{time.strftime('%Y%m%d-%H%M%S')}"
    out, k = base, 1
    while out.exists():
        k += 1
        out = base.with_name(f"{base.name}-{k}")
    return out


def prepare_out(path: str | Path) -> Path:
    """Create the output folder and check it is writable, before any work is done.

    Raises:
        InvalidParameterError: the path is a file, or the folder cannot be created or written.
    """
    path = str(path)
    out = Path(path)
    if out.exists() and not out.is_dir():
        raise InvalidParameterError(f"--out {path!r} is a file; expected a folder (it is created if missing)")
    try:
        out.mkdir(parents=True, exist_ok=True)
        with tempfile.NamedTemporaryFile(dir=out, prefix=".pinrobust-write-check-"):
            pass
    except OSError as err:
        raise InvalidParameterError(f"--out {path!r} cannot be written ({err.strerror or err}); expected a writable folder") from err
    return out


def write_atomic(path, text: str) -> None:
    """Write ``text`` to ``path`` through a temporary file in the same folder: a reader never sees half a file."""
    path = Path(path)
    fd, tmp = tempfile.mkstemp(dir=path.parent, prefix=f".{path.name}.")
    umask = os.umask(0)
    os.umask(umask)
    try:
        with os.fdopen(fd, "w") as f:
            f.write(text)
        os.chmod(tmp, 0o666 & ~umask)  # mkstemp makes 0600; the file gets the mode a plain write would give
        os.replace(tmp, path)
    except BaseException:
        if os.path.exists(tmp):
            os.unlink(tmp)
        raise


def strict_row(row: dict) -> dict:
    """A row for strict JSON: non-finite floats become ``None``."""
    return {k: (None if isinstance(v, float) and not np.isfinite(v) else v) for k, v in row.items()}


def format_duration(seconds: float) -> str:
    """``"42.0 s"``, ``"3 min 05 s"`` or ``"1 h 02 min"`` for a duration in [s]."""
    if seconds < 60:
        return f"{seconds:.1f} s"
    minutes, sec = divmod(int(round(seconds)), 60)
    if minutes < 60:
        return f"{minutes} min {sec:02d} s"
    hours, minutes = divmod(minutes, 60)
    return f"{hours} h {minutes:02d} min"


class Progress:
    """A progress bar (n/N, rate, elapsed and ETA, by tqdm) on a terminal; silent when not a terminal.

    Call it as ``progress(done, total)`` (what :func:`pinrobust.simulate`, :func:`run_comparison`
    and :func:`run_campaign` call). The bar goes to ``stream`` (default ``sys.stderr``) only if that
    is a terminal and the work lasts longer than ``delay``; piped or redirected output gets no
    control characters at all. :meth:`write` prints a line without breaking the bar.

    Args:
        label: Text in front of the bar.
        unit: What is counted (``"step"``, ``"run"``, ``"plant"``).
        delay: Seconds before the bar appears (short work shows none) [s].
        leave: Keep the finished bar on the terminal (it shows the count and the total time).
        stream: Where the bar goes (default: ``sys.stderr`` at the time of the call).
    """

    def __init__(self, label: str, unit: str = "step", delay: float = 1.0, leave: bool = False,
                 stream: Optional[TextIO] = None):
        self.label, self.unit, self.delay, self.leave = label, unit, delay, leave
        self.stream = sys.stderr if stream is None else stream
        self.bar = None
        self.t0 = time.perf_counter()
        self.done = self.total = 0

    @property
    def shown(self) -> bool:
        """True while a bar is on the terminal."""
        return self.bar is not None

    @property
    def elapsed(self) -> float:
        """Seconds since the progress was created [s]."""
        return time.perf_counter() - self.t0

    def _terminal(self) -> bool:
        isatty = getattr(self.stream, "isatty", None)
        try:
            return bool(isatty and isatty())
        except (ValueError, OSError):  # a closed stream
            return False

    def __call__(self, done: int, total: int) -> None:
        self.done, self.total = int(done), int(total)
        if self.bar is None:
            if self.elapsed < self.delay or not self._terminal():
                return
            from tqdm import tqdm

            self.bar = tqdm(total=total, desc=self.label, unit=self.unit, leave=self.leave, file=self.stream,
                            dynamic_ncols=True)
        self.bar.total = total
        self.bar.update(done - self.bar.n)
        if done >= total:
            self.close()

    def write(self, message: str, file: Optional[TextIO] = None) -> None:
        """Print ``message`` (to ``file``, default ``sys.stdout``) above the bar, or plainly when none is shown."""
        file = sys.stdout if file is None else file
        if self.bar is not None:
            from tqdm import tqdm

            tqdm.write(message, file=file)
        else:
            print(message, file=file, flush=True)

    def close(self) -> None:
        """Remove the bar (or leave it, with ``leave=True``); later calls start no new one."""
        if self.bar is not None:
            self.bar.close()
            self.bar = None
        self.delay = float("inf")

    def __enter__(self) -> "Progress":
        return self

    def __exit__(self, *exc) -> None:
        self.close()


#: What long runs accept as ``progress``: ``True`` (a :class:`Progress` bar on a terminal), ``False`` or
#: ``None`` (none), or a callable ``progress(done, total)``.
ProgressArg = Optional[bool | Callable[[int, int], None]]


def progress_callback(progress: ProgressArg, label: str, unit: str) -> Optional[Callable[[int, int], None]]:
    """The callable a long run reports to, from its ``progress`` argument (see :data:`ProgressArg`).

    Raises:
        InvalidParameterError: ``progress`` is neither a bool, ``None`` nor callable.
    """
    if progress is True:
        return Progress(label, unit=unit, leave=True)
    if progress is None or progress is False:
        return None
    if callable(progress):
        return progress
    raise InvalidParameterError(
        f"progress must be True (a bar on a terminal), False/None (none) or a callable progress(done, total); "
        f"got {type(progress).__name__}")
