"""Results folders: checked before a study runs, written atomically, strict JSON."""

from __future__ import annotations

import os
import tempfile
from pathlib import Path

import numpy as np

from ..exceptions import InvalidParameterError

__all__ = ["prepare_out", "write_atomic", "strict_row"]


def prepare_out(path: str) -> Path:
    """Create the output folder and check it is writable, before any work is done.

    Raises:
        InvalidParameterError: the path is a file, or the folder cannot be created or written.
    """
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
