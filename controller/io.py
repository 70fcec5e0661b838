"""Writing result files safely: a temporary file in the target directory, then an atomic rename.

A failure (disk full, interrupt, a bug) never leaves a half-written output behind, and an
existing file is replaced only by a complete new one.  New files get the usual permissions
(0666 less the umask), not the private 0600 of a temporary file.  Every result file of vcnc
(tables, JSON, figures, reports, NC programs, the trace) is written through this module.
"""

from __future__ import annotations

import os
import tempfile
from collections.abc import Callable, Mapping
from pathlib import Path
from typing import IO, Any


def _umask() -> int:
    mask = os.umask(0)
    os.umask(mask)
    return mask


def atomic_write(target: str | os.PathLike, write: Callable[[IO[Any]], Any], binary: bool = False, *,
                 parents: bool = False) -> Path:
    """Call ``write(file)`` on a temporary file next to ``target``, then rename it over ``target``.

    Parameters
    ----------
    target : path-like
        The file to write.
    write : callable(file)
        Writes the content into the open temporary file (text: UTF-8, ``\\n`` line ends).
    binary : bool
        Open the temporary file in binary mode (figures, NC programs).
    parents : bool
        Create the missing folders of ``target`` first; otherwise the folder must exist.

    Returns
    -------
    Path
        ``target``.

    Raises
    ------
    OSError
        The directory is not writable or the write failed (the target is untouched).
    """
    target = Path(target)
    if parents:
        target.parent.mkdir(parents=True, exist_ok=True)
    fd, tmp = tempfile.mkstemp(dir=target.parent if str(target.parent) else ".", prefix=f".{target.name}.",
                               suffix=".tmp")
    try:
        with (os.fdopen(fd, "wb") if binary else os.fdopen(fd, "w", newline="\n", encoding="utf-8")) as f:
            write(f)
            f.flush()
            os.fsync(f.fileno())
        # an existing file keeps its mode; a new one gets what a plain open() would give
        os.chmod(tmp, target.stat().st_mode & 0o7777 if target.exists() else 0o666 & ~_umask())
        os.replace(tmp, target)
    except BaseException:
        try:
            os.unlink(tmp)
        except OSError:
            pass
        raise
    return target


def atomic_write_text(target: str | os.PathLike, text: str, *, parents: bool = False) -> Path:
    """Write ``text`` to ``target`` atomically (UTF-8); ``parents`` as in :func:`atomic_write`."""
    return atomic_write(target, lambda f: f.write(text), parents=parents)


def atomic_write_bytes(target: str | os.PathLike, data: bytes, *, parents: bool = False) -> Path:
    """Write ``data`` to ``target`` atomically; ``parents`` as in :func:`atomic_write`.

    NC programs are written this way, as Latin-1 bytes with their line ends unchanged, so a
    program read as Latin-1 and written back is the same file byte for byte.
    """
    return atomic_write(target, lambda f: f.write(data), binary=True, parents=parents)


def check_writable_folder(folder: str | os.PathLike) -> Path:
    """Make sure files can be written in ``folder`` (created later if missing), before any work.

    The folder, or where it would be created, is tried for real: the missing folders are made,
    a temporary file is created and removed in the deepest one, and the folders made for the
    probe are removed again, so nothing is left behind whatever the outcome.

    Returns
    -------
    Path
        ``folder``.

    Raises
    ------
    OSError
        The folder cannot be created or written (read-only, no permission, a file in the way).
    """
    folder = Path(folder)
    missing = []  # the folders the probe creates, deepest last
    probe = folder
    while not probe.exists() and probe != probe.parent:
        missing.append(probe)
        probe = probe.parent
    if probe.exists() and not probe.is_dir():
        raise NotADirectoryError(20, "Not a directory", str(probe))
    made: list[Path] = []
    try:
        for part in reversed(missing):
            part.mkdir()
            made.append(part)
        fd, tmp = tempfile.mkstemp(dir=folder if str(folder) else ".", prefix=".vcnc-probe.", suffix=".tmp")
        os.close(fd)
        os.unlink(tmp)
    finally:
        for part in reversed(made):
            try:
                part.rmdir()
            except OSError:
                pass
    return folder


def write_figure(target: str | os.PathLike, figure: Any, *, dpi: int,
                 metadata: Mapping[str, Any] | None = None, parents: bool = False) -> Path:
    """Save a matplotlib ``Figure`` to ``target`` atomically.

    The format comes from the file suffix (``.png``, ``.pdf``, ``.svg``, ...; PNG without one);
    ``dpi`` is the raster resolution (dots per inch); ``metadata`` goes to ``savefig`` (e.g.
    ``{"Software": None}`` drops the PNG tag that names matplotlib's web site).
    """
    fmt = Path(target).suffix.lstrip(".").lower() or "png"
    return atomic_write(target, lambda f: figure.savefig(f, format=fmt, dpi=dpi, metadata=metadata),
                        binary=True, parents=parents)
