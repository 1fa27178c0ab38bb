"""Small I/O helpers shared by the readers and writers: atomic file creation, CSV rows with their
line numbers."""

from __future__ import annotations

import contextlib
import csv
import os
import tempfile
from pathlib import Path

from .errors import InputError


@contextlib.contextmanager
def atomic_path(path, suffix: str | None = None):
    """Yield a temporary path beside ``path``; rename it onto ``path`` only on success.

    A crash or an exception inside the block leaves no partial file at ``path``.
    """
    path = Path(path)
    path.parent.mkdir(parents=True, exist_ok=True)
    fd, tmp = tempfile.mkstemp(prefix=f".{path.name}.", suffix=suffix or ".tmp", dir=path.parent)
    os.close(fd)
    try:
        yield Path(tmp)
        # mkstemp creates 0600 files; give the result the permissions an ordinary open() would
        umask = os.umask(0)
        os.umask(umask)
        os.chmod(tmp, 0o666 & ~umask)
        os.replace(tmp, path)
    except BaseException:
        with contextlib.suppress(FileNotFoundError):
            os.unlink(tmp)
        raise


def read_csv_rows(path, required, what: str):
    """The header and data rows of a small CSV table, for readers whose errors name the line.

    Blank lines and ``#`` comment lines are skipped; returns ``(header, rows)``: the header's
    column names and ``(line number in the file, cells)`` per data row, names and cells stripped.
    InputError (``what`` names the kind of file) if the file is missing or unreadable, has no
    header, or the header lacks one of ``required``.
    """
    path = Path(path)
    try:
        with open(path, newline="") as handle:
            lines = [(number, line) for number, line in enumerate(handle, start=1)
                     if line.strip() and not line.lstrip().startswith("#")]
    except FileNotFoundError:
        raise InputError(f"{path}: {what} not found") from None
    except (OSError, UnicodeDecodeError) as error:
        raise InputError(f"{path}: not a readable {what}: {error}") from None
    if not lines:
        raise InputError(f"{path}: empty {what} (expected a header {','.join(required)},...)")
    try:
        parsed = list(csv.reader([line for _, line in lines]))
    except csv.Error as error:
        raise InputError(f"{path}: not a readable CSV {what}: {error}") from None
    header = [name.strip() for name in parsed[0]]
    missing = [name for name in required if name not in header]
    if missing:
        raise InputError(f"{path}, line {lines[0][0]}: missing column(s) {', '.join(missing)} "
                         f"(expected {', '.join(required)})")
    rows = [(number, [cell.strip() for cell in row]) for (number, _), row in zip(lines[1:], parsed[1:])]
    return header, rows
