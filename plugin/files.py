"""Writing the user's files: one atomic writer for every file the package makes (meshes,
sessions, pictures, batch tables, reference images).

A file is written into a uniquely named temporary file in its folder, flushed to disk, given
the permissions an ordinary ``open()`` gives (0666 less the umask), and renamed over the
path only once complete, so whatever was at the path survives every failure (a full disk, a
file size limit, a signal, the process killed) and no temporary file is left behind. A
failure is one :class:`~sketchdeform.errors.SketchDeformError` naming the user's path (never
the temporary one) and the fix.
"""
from __future__ import annotations

import contextlib
import os
import tempfile
from pathlib import Path

from .errors import SketchDeformError, os_error_hint


def umask() -> int:
    """The process's umask (read without changing it for longer than the call)."""
    mask = os.umask(0o022)
    os.umask(mask)
    return mask


def atomic_write(path, write, check=None, error=SketchDeformError, leftovers=()) -> Path:
    """Write ``path`` through ``write(tmp)`` (``tmp``: the temporary file's path, a str),
    atomically.

    Parameters
    ----------
    path : path-like
        The file to write; its folder must exist.
    write : callable
        ``write(tmp)`` writes the whole file at ``tmp``.
    check : callable, optional
        ``check(tmp, path)`` raises when the written file is incomplete (a writer that does
        not report a full disk).
    error : type
        The :class:`SketchDeformError` subclass raised for a failed write.
    leftovers : tuple of str
        Suffixes of files a writer makes beside ``tmp`` (``tmp + suffix``), removed on failure.
    """
    path = Path(path)
    folder = path.parent if str(path.parent) else Path(".")
    if not folder.is_dir():
        raise error(f"{path}: the folder {str(folder)!r} does not exist; create it first or "
                    f"write somewhere else")
    tmp = None
    try:
        try:
            with held_interrupts():       # none may land between the file and its name
                fd, tmp = tempfile.mkstemp(prefix=f".{path.stem}.", suffix=path.suffix,
                                           dir=folder)
            os.close(fd)
            write(tmp)
            if check is not None:
                check(tmp, path)
            os.chmod(tmp, 0o666 & ~umask())
            with open(tmp, "rb") as f:
                os.fsync(f.fileno())
            os.replace(tmp, path)
        except SketchDeformError as e:     # the user's file is named, not the temporary one
            raise type(e)(str(e).replace(tmp or str(path), str(path))) from None
        except OSError as e:               # a writer's own error (pillow's, json's, ours)
            raise error(f"{path}: cannot write it ({e.strerror or e}); "
                        f"{os_error_hint(e.errno)}") from None
    except BaseException:
        if tmp is not None:
            Path(tmp).unlink(missing_ok=True)
            for suffix in leftovers:
                Path(tmp + suffix).unlink(missing_ok=True)
        raise
    return path


#: Depth of the sections in which an interrupt waits, and the interrupts that wait.
_holding = [0]
_waiting: list = []


@contextlib.contextmanager
def held_interrupts():
    """A section no interrupt may land in: one raised by :func:`interrupt` meanwhile (the
    CLI's handlers of Ctrl-C, SIGTERM and SIGHUP) is raised when it ends. A temporary file is
    made in one, so that it has its name in the caller's variable before any interrupt: the
    caller's cleanup sees it. (Masking the signals would not do: the process's other
    threads, BLAS's, may take them.)"""
    _holding[0] += 1
    try:
        yield
    finally:
        _holding[0] -= 1
        if _holding[0] == 0 and _waiting:
            e = _waiting[0]
            _waiting.clear()
            raise e


def interrupt(exc: BaseException):
    """For a signal handler: raise ``exc`` now, or when the held section it lands in ends."""
    if _holding[0]:
        _waiting.append(exc)
        return
    raise exc


def write_text(path, text: str, error=SketchDeformError) -> Path:
    """``text`` (UTF-8) written to ``path`` atomically (:func:`atomic_write`)."""
    def put(tmp):
        with open(tmp, "w", encoding="utf-8", newline="\n") as f:
            f.write(text)
    return atomic_write(path, put, error=error)


def write_bytes(path, data: bytes, error=SketchDeformError) -> Path:
    """``data`` written to ``path`` atomically (:func:`atomic_write`)."""
    def put(tmp):
        with open(tmp, "wb") as f:
            f.write(data)
    return atomic_write(path, put, error=error)
