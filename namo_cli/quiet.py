"""Keep C-level output (pybullet's banner, the engine's prints) out of the user's terminal.

pybullet prints ``pybullet build time: ...`` when it is imported, and its C code (GUI
connect, URDF warnings) writes to the process's file descriptors 1 and 2 directly, past
Python's ``sys.stdout``/``sys.stderr``. Only redirecting the descriptors themselves
silences such output: :func:`quiet_c_output` points fd 1 and 2 at temporary files for the
duration of a block, restores them, and replays what was captured when ``verbose``.

Safe when fd 1/2 are files, pipes or closed, under pytest's capture (which itself
redirects the descriptors: the block nests inside it) and when nested (an inner block
captures into the outer one's files, and its replay lands there).
"""

from __future__ import annotations

import contextlib
import ctypes
import importlib
import os
import sys
import tempfile
import threading
from collections.abc import Iterator
from dataclasses import dataclass
from types import ModuleType
from typing import BinaryIO

#: Descriptors are process-wide: two threads redirecting them at once would restore each
#: other's copies in the wrong order, so redirection is serialised (re-entrant for nesting).
_FD_LOCK = threading.RLock()


@dataclass
class CapturedOutput:
    """What a :func:`quiet_c_output` block wrote; filled when the block ends.

    Attributes:
        stdout: Bytes written to fd 1 (C and Python writes alike).
        stderr: Bytes written to fd 2.
    """

    stdout: bytes = b""
    stderr: bytes = b""

    @property
    def text(self) -> str:
        """Both streams decoded (stdout first), for a log or an error message."""
        return (self.stdout + self.stderr).decode("utf-8", errors="replace")


def _flush_c_stdio() -> None:
    """Flush the C library's stdio buffers (``fflush(NULL)``).

    When fd 1 is not a terminal, C ``printf`` output sits in a buffer; without this it
    would leave it only at exit, after the descriptors are restored, and escape.
    """
    try:
        libc = ctypes.CDLL(None)
        libc.fflush(None)
    except (OSError, AttributeError, TypeError):
        # No C runtime reachable this way (e.g. Windows' CDLL(None)): Python's own
        # flush below is all that can be done.
        pass


def _flush_python_streams() -> None:
    for stream in (sys.stdout, sys.stderr, sys.__stdout__, sys.__stderr__):
        if stream is None:
            continue
        with contextlib.suppress(OSError, ValueError, AttributeError):
            stream.flush()


def _redirect(fd: int) -> tuple[int, BinaryIO] | None:
    """Point ``fd`` at a new temporary file; return the saved copy and the file.

    ``None`` when ``fd`` is not open (a daemon, or a caller that closed it): then there
    is nothing to protect.
    """
    try:
        saved = os.dup(fd)
    except OSError:
        return None
    # Closed by _restore, once the block is over: it must outlive this call.
    sink = tempfile.TemporaryFile()  # noqa: SIM115
    try:
        os.dup2(sink.fileno(), fd)
    except OSError:
        sink.close()
        os.close(saved)
        return None
    return saved, sink


def _restore(fd: int, redirected: tuple[int, BinaryIO] | None) -> bytes:
    """Put ``fd`` back and return what was written to it meanwhile."""
    if redirected is None:
        return b""
    saved, sink = redirected
    try:
        os.dup2(saved, fd)
    finally:
        os.close(saved)
    with sink:
        sink.seek(0)
        return sink.read()


def _write_all(fd: int, data: bytes) -> None:
    view = memoryview(data)
    while view:
        try:
            n = os.write(fd, view)
        except OSError:
            return  # the destination went away (closed pipe): nothing left to show it on
        view = view[n:]


@contextlib.contextmanager
def quiet_c_output(verbose: bool = False) -> Iterator[CapturedOutput]:
    """Capture everything written to file descriptors 1 and 2 inside the block.

    Args:
        verbose: Replay the captured bytes on the restored descriptors when the block
            ends (``--verbose``), instead of dropping them.

    Yields:
        A :class:`CapturedOutput`, filled when the block ends (also on an exception).
    """
    captured = CapturedOutput()
    with _FD_LOCK:
        _flush_python_streams()
        _flush_c_stdio()
        out = _redirect(1)
        err = _redirect(2)
        try:
            yield captured
        finally:
            _flush_python_streams()
            _flush_c_stdio()
            captured.stderr = _restore(2, err)
            captured.stdout = _restore(1, out)
            if verbose:
                _write_all(1, captured.stdout)
                _write_all(2, captured.stderr)


def import_pybullet_quietly(verbose: bool = False) -> ModuleType:
    """Import :mod:`pybullet` without its banner reaching the terminal.

    Idempotent: once pybullet is imported (quietly or not) this returns the module and
    prints nothing, so the first caller's ``verbose`` decides.

    Args:
        verbose: Show the banner (and anything else printed at import).

    Returns:
        The ``pybullet`` module.
    """
    module = sys.modules.get("pybullet")
    if module is not None:
        return module
    with quiet_c_output(verbose):
        return importlib.import_module("pybullet")
