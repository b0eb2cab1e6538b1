"""Writing output files safely: a temporary name beside the target, then a rename.

A failure (or Ctrl-C) leaves the user's existing file as it was and no
half-written file behind.

Examples
--------
>>> import tempfile, pathlib
>>> p = pathlib.Path(tempfile.mkdtemp()) / "plan.json"
>>> write_text_atomic(p, "{}")
>>> p.read_text()
'{}'
"""

from __future__ import annotations

import os
import tempfile
from collections.abc import Callable
from pathlib import Path


def _umask() -> int:
    mask = os.umask(0)
    os.umask(mask)
    return mask


def write_atomic(path: Path, write: Callable[[Path], object]) -> None:
    """Call ``write`` on a temporary name beside ``path``, then rename it to ``path``."""
    fd, tmp = tempfile.mkstemp(dir=path.parent, prefix=f".{path.name}.", suffix=path.suffix)
    os.close(fd)
    try:
        write(Path(tmp))
        os.chmod(tmp, 0o666 & ~_umask())  # mkstemp makes the file private; an output file is the user's
        os.replace(tmp, path)
    except BaseException:
        Path(tmp).unlink(missing_ok=True)
        raise


def write_text_atomic(path: Path, text: str) -> None:
    """Write ``text`` (UTF-8) to ``path`` atomically."""
    write_atomic(path, lambda tmp: tmp.write_text(text, encoding="utf-8"))


def read_bytes(path: Path, key: str, what: str = "file") -> bytes:
    """The bytes of an input file; a missing or unreadable one is a one-line error naming ``key``."""
    from .errors import ScenarioError

    try:
        return path.read_bytes()
    except FileNotFoundError:
        raise ScenarioError(f"{key}: {what} not found: {str(path)!r}") from None
    except OSError as exc:
        label = "" if what == "file" else f"{what} "
        raise ScenarioError(f"{key}: cannot read {label}{str(path)!r}: {exc.strerror or exc}") from None
