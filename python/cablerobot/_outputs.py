"""Output files written the one way the C++ core writes them (model/text_file.hpp): the path
checked before any long work starts, the content written to a temporary file in the same
directory and renamed onto the path, so that a failure (a full disk, Ctrl-C) never leaves a
truncated file. Every failure is an :class:`cablerobot.OutputError` (an ``OSError``) whose
message names the function and the path: "<function> fails: cannot write '<path>' (<why>)"."""

from __future__ import annotations

import contextlib
import io
import math
import os
import secrets
from typing import IO, Any, Callable, Iterator, Tuple, Union

import numpy as np

from cablerobot import _core

__all__ = [
    "OutputError",
    "check_output_path",
    "check_output_directory",
    "atomic_output",
    "atomic_text",
    "create_temporary",
    "write_file",
    "jsonable",
]

OutputError = _core.OutputError

PathLike = Union[str, "os.PathLike[str]"]


def check_output_path(path: PathLike, function: str) -> None:
    """Raises OutputError unless `path` can be written as a regular file (its directory
    exists; it is absent or a regular file, never a directory or a device)."""
    _core._check_output_path(os.fspath(path), function)


def create_temporary(directory: PathLike, prefix: str, suffix: str = "") -> Tuple[int, str]:
    """A new, empty file in `directory` (a descriptor open for writing and its path), named
    ``<prefix><random><suffix>`` and created with mode 0666 less the umask, as ``open()``
    creates any file (``tempfile.mkstemp`` makes 0600 whatever the umask). The one way the
    package creates the temporary file of an atomic write; OSError if it cannot."""
    error: OSError = FileExistsError("no free temporary name")
    for _ in range(100):
        name = os.path.join(os.fspath(directory), f"{prefix}{secrets.token_hex(6)}{suffix}")
        try:
            return os.open(name, os.O_WRONLY | os.O_CREAT | os.O_EXCL | os.O_CLOEXEC, 0o666), name
        except FileExistsError as exists:
            error = exists
    raise error


@contextlib.contextmanager
def atomic_output(path: PathLike, function: str) -> Iterator[IO[bytes]]:
    """A binary file that becomes `path` when the block ends without an exception (created
    with the umask's mode, see :func:`create_temporary`)."""
    target = os.fspath(path)
    check_output_path(target, function)
    directory = os.path.dirname(target) or "."
    try:
        fd, temporary = create_temporary(directory, os.path.basename(target) + ".tmp-")
    except OSError as error:
        raise OutputError(
            f"{function} fails: cannot write '{target}' ({error.strerror or error})"
        ) from None
    try:
        with os.fdopen(fd, "wb") as handle:
            yield handle
            handle.flush()
            os.fsync(handle.fileno())
        os.replace(temporary, target)
    except OSError as error:
        with contextlib.suppress(OSError):
            os.unlink(temporary)
        raise OutputError(
            f"{function} fails: cannot write '{target}' ({error.strerror or error})"
        ) from None
    except BaseException:
        with contextlib.suppress(OSError):
            os.unlink(temporary)
        raise


def write_file(path: PathLike, data: Union[str, bytes], function: str) -> None:
    """`data` (text as UTF-8) written atomically to `path` (:func:`atomic_output`)."""
    with atomic_output(path, function) as handle:
        handle.write(data.encode("utf-8") if isinstance(data, str) else data)


def check_output_directory(path: PathLike, function: str) -> None:
    """Raises OutputError unless `path` is a directory or can be created as one (its parent
    is a directory): a regular file there (FileExistsError) or under it (NotADirectoryError)
    is found before any work starts."""
    target = os.fspath(path)
    if os.path.isdir(target):
        if not os.access(target, os.W_OK | os.X_OK):
            raise OutputError(f"{function} fails: cannot write '{target}' (permission denied)")
        return
    if os.path.lexists(target):
        raise OutputError(
            f"{function} fails: cannot write '{target}' (it exists and is not a directory)"
        )
    parent = os.path.dirname(os.path.abspath(target))
    while not os.path.lexists(parent):
        parent = os.path.dirname(parent)
    if not os.path.isdir(parent):
        raise OutputError(
            f"{function} fails: cannot write '{target}' ('{parent}' is not a directory)"
        )


@contextlib.contextmanager
def atomic_text(path: PathLike, function: str) -> Iterator[IO[str]]:
    """The text (UTF-8, "\\n" line ends) counterpart of :func:`atomic_output`."""
    with atomic_output(path, function) as raw:
        text = io.TextIOWrapper(raw, encoding="utf-8", newline="\n")
        yield text
        text.flush()
        text.detach()


def _same(value: Any) -> Any:
    return value


def jsonable(
    value: Any,
    convert: Callable[[Any], Any] = _same,
    other: Callable[[Any], Any] = _same,
) -> Any:
    """`value` as JSON holds it, the one conversion of the package's JSON outputs: bound value
    classes by their fields, bound enums by their name, mappings and sequences entry by entry,
    arrays as lists, numpy scalars as Python numbers, non-finite floats as None (JSON has no
    inf). `convert` maps every value first (e.g. a result to its dict); `other` maps what is
    none of these and not a str, int or None (default: kept as it is)."""
    value = convert(value)
    if hasattr(value, "_fields") and hasattr(value, "_asdict") and not isinstance(value, tuple):
        return jsonable(value._asdict(), convert, other)
    if hasattr(type(value), "__members__") and hasattr(value, "name"):
        return str(value.name)
    if isinstance(value, dict):
        return {str(k): jsonable(v, convert, other) for k, v in value.items()}
    if isinstance(value, (list, tuple)):
        return [jsonable(v, convert, other) for v in value]
    if isinstance(value, np.ndarray):
        return jsonable(value.tolist(), convert, other)
    if isinstance(value, (bool, np.bool_)):
        return bool(value)
    if isinstance(value, np.integer):
        return int(value)
    if isinstance(value, (float, np.floating)):
        number = float(value)
        return number if math.isfinite(number) else None
    if isinstance(value, (str, int, type(None))):
        return value
    return other(value)
