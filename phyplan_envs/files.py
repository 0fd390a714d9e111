"""How phyplan writes files, and where it keeps its caches.

Every file the package, its agents and its benchmarks write (results, trained models, calibration
tables, reports) goes through :func:`atomic_write` or :func:`atomic_path`: the content is written to
a temporary file next to the target and then renamed onto it, so a reader (or a rerun after a crash
or a kill) finds either the old file or the whole new one, never half of one.

Caches (trained models, skill-lab datasets) live under :func:`cache_dir`.
"""
from __future__ import annotations

import contextlib
import os
import secrets
from collections.abc import Iterator
from pathlib import Path

#: The variable that moves every phyplan cache.
CACHE_DIR_VARIABLE = "PHYPLAN_CACHE_DIR"


def cache_dir() -> Path:
    """The root of phyplan's caches: ``$PHYPLAN_CACHE_DIR`` if set, else ``~/.cache/phyplan``.

    Read at every call, so a variable set after import (a test, a CLI flag) is honoured.
    """
    setting = os.environ.get(CACHE_DIR_VARIABLE, "").strip()
    return Path(setting).expanduser() if setting else Path.home() / ".cache" / "phyplan"


@contextlib.contextmanager
def atomic_path(path: str | os.PathLike) -> Iterator[Path]:
    """A temporary path to write ``path``'s new content to, for writers that want a file name
    (``torch.save``, an SB3 model's ``save``).

    When the block ends normally the temporary file is flushed to disk and renamed onto ``path``;
    when it raises (or is interrupted) the temporary file is deleted and ``path`` is untouched.
    Missing parent folders are created.
    """
    path = Path(path)
    path.parent.mkdir(parents=True, exist_ok=True)
    # Hidden, in the same folder (a rename is atomic only within one file system), and created here
    # with open(): unlike tempfile.mkstemp's 0600, the final file gets the user's usual permissions.
    temporary = path.with_name(f".{path.name}.{secrets.token_hex(4)}.tmp")
    with open(temporary, "xb"):
        pass
    try:
        yield temporary
        with open(temporary, "rb") as written:
            os.fsync(written.fileno())  # the content is on disk before the name points at it
        os.replace(temporary, path)
    finally:
        temporary.unlink(missing_ok=True)  # already gone after a successful replace


def atomic_write(path: str | os.PathLike, data: str | bytes) -> None:
    """Write ``data`` (text as UTF-8, or bytes) to ``path`` so that the file is either the old one or
    the whole new one."""
    if not isinstance(data, (str, bytes)):
        raise TypeError(f"atomic_write writes str or bytes, got {type(data).__name__}")
    with atomic_path(path) as temporary:
        if isinstance(data, bytes):
            temporary.write_bytes(data)
        else:
            temporary.write_text(data, encoding="utf-8")
