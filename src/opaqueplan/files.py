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
import stat
import tempfile
from collections.abc import Callable, Iterator
from contextlib import contextmanager
from contextvars import ContextVar
from dataclasses import dataclass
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


#: The files read so far by the command in progress (resolved), set by :func:`tracking_inputs`.
_inputs_read: ContextVar[set[Path] | None] = ContextVar("opaqueplan_inputs_read", default=None)


@contextmanager
def tracking_inputs() -> Iterator[set[Path]]:
    """Within it, every file :func:`read_bytes` reads is an input that :func:`check_output` refuses.

    A scenario names more files than the command line does (a map, a ``.scen``
    file, a ROS map's YAML and image): none of them may be written over.

    >>> import tempfile, pathlib
    >>> p = pathlib.Path(tempfile.mkdtemp()) / "m.map"
    >>> _ = p.write_text("type octile")
    >>> with tracking_inputs():
    ...     _ = read_bytes(p, "map")
    ...     try:
    ...         check_output(p, "--json", force=True)
    ...     except Exception as e:
    ...         print(str(e).endswith("m.map' is an input file; choose another output"))
    True
    """
    token = _inputs_read.set(set())
    try:
        yield _inputs_read.get()  # type: ignore[misc]
    finally:
        _inputs_read.reset(token)


def check_output(path: Path | None, option: str, force: bool, inputs: tuple[Path, ...] = ()) -> None:
    """Refuse an output path before any work is done, with a one-line error naming ``option``.

    Refused: an input file (one of ``inputs``, or read under :func:`tracking_inputs`), a folder,
    a missing or unwritable folder, and
    anything but a regular file where one exists (a FIFO, a device); an
    existing regular file only without ``force``.
    """
    from .errors import ScenarioError

    if path is None:
        return
    name = shorten(str(path))
    read = _inputs_read.get() or set()
    if path.exists() and (path.resolve() in read or any(p.exists() and path.resolve() == p.resolve() for p in inputs)):
        raise ScenarioError(f"{option}: {name} is an input file; choose another output")
    if path.is_dir():
        raise ScenarioError(f"{option}: {name} is a folder; give a file name")
    if path.exists() or path.is_symlink():
        try:
            mode = path.stat().st_mode
        except OSError as exc:
            raise ScenarioError(f"{option}: cannot use {name}: {exc.strerror or exc}") from None
        if not stat.S_ISREG(mode):
            kind = "a FIFO" if stat.S_ISFIFO(mode) else "a device" if _is_device_mode(mode) else "not a regular file"
            raise ScenarioError(f"{option}: {name} is {kind}; only regular files are written (and replaced)")
        if not force:
            raise ScenarioError(f"{option}: {name} exists (use --force to replace it)")
    folder = path.parent
    if not folder.is_dir():
        raise ScenarioError(f"{option}: folder {shorten(str(folder))} does not exist")
    if not os.access(folder, os.W_OK | os.X_OK):
        raise ScenarioError(f"{option}: folder {shorten(str(folder))} is not writable")


def check_distinct(outputs: dict[str, Path | None]) -> None:
    """Refuse two output options naming one file (the second would silently replace the first)."""
    from .errors import ScenarioError

    seen: dict[Path, str] = {}
    for option, path in outputs.items():
        if path is None:
            continue
        key = path.resolve()
        if key in seen:
            raise ScenarioError(f"{option}: {shorten(str(path))} is also the {seen[key]} file; give each its own")
        seen[key] = option


#: Input files larger than this are refused (bytes); ``OPAQUEPLAN_MAX_FILE_SIZE`` raises it.
DEFAULT_MAX_FILE_SIZE = 256 * 2**20


def max_file_size() -> int:
    """The input-file size limit in bytes: ``OPAQUEPLAN_MAX_FILE_SIZE`` (bytes, or with K, M, G) or 256 MiB."""
    from .errors import ScenarioError

    text = os.environ.get("OPAQUEPLAN_MAX_FILE_SIZE", "").strip()
    if not text:
        return DEFAULT_MAX_FILE_SIZE
    scale = {"K": 2**10, "M": 2**20, "G": 2**30}.get(text[-1:].upper(), 1)
    digits = text[:-1] if scale > 1 else text
    if not digits.isdigit() or len(digits) > 15 or int(digits) < 1:
        raise ScenarioError(f"OPAQUEPLAN_MAX_FILE_SIZE: must be a positive size such as 512M, got {shorten(text)}")
    return int(digits) * scale


def _size_text(n: float) -> str:
    for unit in ("bytes", "KiB", "MiB", "GiB"):
        if n < 1024 or unit == "GiB":
            return f"{n:.0f} {unit}" if unit == "bytes" else f"{n:.1f} {unit}"
        n /= 1024
    return f"{n:.1f} GiB"  # pragma: no cover


def read_bytes(path: Path, key: str, what: str = "file") -> bytes:
    """The bytes of an input file, read once and bounded.

    A missing or unreadable file, a folder, a FIFO or device (which may never
    end), or a file over :func:`max_file_size` is a one-line
    :class:`~opaqueplan.errors.ScenarioError` naming ``key`` and the file.
    """
    from .errors import ScenarioError

    limit = max_file_size()
    name = shorten(str(path))
    label = "" if what == "file" else f"{what} "
    try:
        # O_NONBLOCK: opening a FIFO must not wait for a writer; a regular file ignores it.
        fd = os.open(path, os.O_RDONLY | getattr(os, "O_NONBLOCK", 0))
    except FileNotFoundError:
        raise ScenarioError(f"{key}: {what} not found: {name}") from None
    except IsADirectoryError:
        raise ScenarioError(f"{key}: {name} is a folder, not a {what}") from None
    except (OSError, ValueError) as exc:
        raise ScenarioError(f"{key}: cannot read {label}{name}: {getattr(exc, 'strerror', None) or exc}") from None
    try:
        st = os.fstat(fd)
        if stat.S_ISDIR(st.st_mode):
            raise ScenarioError(f"{key}: {name} is a folder, not a {what}")
        if not stat.S_ISREG(st.st_mode):
            kind = "a FIFO" if stat.S_ISFIFO(st.st_mode) else "a device" if _is_device(st) else "not a regular file"
            raise ScenarioError(f"{key}: {name} is {kind}, not a regular {what}; input files must be regular files")
        if st.st_size > limit:
            raise ScenarioError(
                f"{key}: {name} is {_size_text(st.st_size)}, over the {_size_text(limit)} input limit "
                "(raise OPAQUEPLAN_MAX_FILE_SIZE to read it)"
            )
        if (read := _inputs_read.get()) is not None:
            read.add(Path(path).resolve())
        os.set_blocking(fd, True)
        with os.fdopen(fd, "rb", closefd=False) as f:
            data = f.read(limit + 1)  # a file that grows while read stays bounded too
    except OSError as exc:
        raise ScenarioError(f"{key}: cannot read {label}{name}: {exc.strerror or exc}") from None
    finally:
        os.close(fd)
    if len(data) > limit:
        raise ScenarioError(
            f"{key}: {name} grew past the {_size_text(limit)} input limit while read "
            "(raise OPAQUEPLAN_MAX_FILE_SIZE to read it)"
        )
    return data


def read_text(path: Path, key: str, what: str = "file") -> str:
    """An input file as UTF-8 text, bounded as :func:`read_bytes`; other bytes are a one-line error."""
    from .errors import ScenarioError

    data = read_bytes(path, key, what)
    try:
        return data.decode("utf-8")
    except UnicodeDecodeError as exc:
        raise ScenarioError(f"{key}: {shorten(str(path))} is not UTF-8 text (byte {exc.start + 1})") from None


def _is_device(st: os.stat_result) -> bool:
    return _is_device_mode(st.st_mode)


def _is_device_mode(mode: int) -> bool:
    return stat.S_ISCHR(mode) or stat.S_ISBLK(mode)


#: Values quoted in error messages are cut to this many characters.
QUOTE_LIMIT = 80


def shorten(value: object, limit: int = QUOTE_LIMIT) -> str:
    """``repr(value)`` cut to about ``limit`` characters, so an error stays one short line.

    Huge nested values (an expanded YAML alias bomb) are never fully rendered.

    >>> shorten("x" * 200, 20)
    "'xxxxxxxxxxxxxxxxx...' (200 characters)"
    >>> shorten([1, 2])
    '[1, 2]'
    """
    if isinstance(value, str):
        if len(value) <= limit:
            return repr(value)
        return f"{value[: max(limit - 3, 1)]!r}"[:-1] + "...' " + f"({len(value)} characters)"
    if isinstance(value, int) and not isinstance(value, bool) and value.bit_length() > 3.3 * limit:
        return f"an integer of about {int(value.bit_length() * 0.30103) + 1} digits"  # repr may refuse it
    nested = isinstance(value, (list, tuple, dict, set, frozenset))
    text = _bounded_repr(value, limit + 1) if nested else repr(value)
    return text if len(text) <= limit else text[: limit - 3] + "..."


def _bounded_repr(value: object, budget: int) -> str:
    """repr of nested lists and dicts, stopping once ``budget`` characters are produced (iterative)."""
    out: list[str] = []
    size = 0
    stack: list[object] = [value]
    while stack and size < budget:
        item = stack.pop()
        if isinstance(item, _Text):
            piece = item.text
        elif isinstance(item, dict):
            parts: list[object] = [_Text("{")]
            for i, (k, v) in enumerate(item.items()):
                parts += [_Text(", ")] if i else []
                parts += [k, _Text(": "), v]
                if i > budget:
                    break
            parts.append(_Text("}"))
            stack.extend(reversed(parts))
            continue
        elif isinstance(item, (list, tuple, set, frozenset)):
            if isinstance(item, (set, frozenset)) and not item:
                stack.append(_Text(f"{type(item).__name__}()"))
                continue
            opening, closing = {list: "[]", tuple: "()"}.get(type(item), "{}")
            closing = ",)" if isinstance(item, tuple) and len(item) == 1 else closing
            parts = [_Text(opening)]
            for i, v in enumerate(item):
                parts += [_Text(", ")] if i else []
                parts.append(v)
                if i > budget:
                    break
            parts.append(_Text(closing))
            stack.extend(reversed(parts))
            continue
        else:
            piece = shorten(item, budget)
        out.append(piece)
        size += len(piece)
    return "".join(out)


@dataclass(frozen=True)
class _Text:
    text: str
