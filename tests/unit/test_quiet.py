"""C-level output capture: pybullet's banner and raw fd writes stay out of the terminal."""

from __future__ import annotations

import os
import subprocess
import sys
import textwrap

import pytest

from namo_cli.quiet import import_pybullet_quietly, quiet_c_output


def _run(code: str) -> subprocess.CompletedProcess[bytes]:
    return subprocess.run(
        [sys.executable, "-c", textwrap.dedent(code)],
        capture_output=True,
        timeout=60,
        check=True,
    )


def test_plain_import_prints_the_banner() -> None:
    # The premise of the module: without it, the banner reaches a captured stream.
    proc = _run("import pybullet")
    assert b"pybullet build time" in proc.stdout + proc.stderr


def test_quiet_import_prints_nothing() -> None:
    proc = _run(
        """
        from namo_cli.quiet import import_pybullet_quietly
        pb = import_pybullet_quietly()
        assert hasattr(pb, "connect")
        """
    )
    assert proc.stdout == b""
    assert proc.stderr == b""


def test_verbose_import_replays_the_banner() -> None:
    proc = _run(
        """
        from namo_cli.quiet import import_pybullet_quietly
        import_pybullet_quietly(verbose=True)
        """
    )
    assert b"pybullet build time" in proc.stdout + proc.stderr


def test_c_stdio_buffer_is_captured_not_leaked_at_exit() -> None:
    # printf into a pipe is block-buffered: it must be flushed into the capture, not
    # left to escape when the process exits.
    proc = _run(
        """
        import ctypes
        from namo_cli.quiet import quiet_c_output
        libc = ctypes.CDLL(None)
        with quiet_c_output() as cap:
            libc.printf(b"from C\\n")
        print("after", cap.stdout)
        """
    )
    assert proc.stdout.count(b"from C") == 1
    assert b"after b'from C\\n'" in proc.stdout
    assert proc.stderr == b""


def test_order_is_kept_around_the_block() -> None:
    proc = _run(
        """
        import os
        from namo_cli.quiet import quiet_c_output
        print("before", end="|")
        with quiet_c_output(verbose=True):
            os.write(1, b"inside|")
            print("python", end="|")
        with quiet_c_output() as cap:
            print("dropped", end="|")
        print("after", cap.stdout)
        """
    )
    assert proc.stdout == b"before|inside|python|after b'dropped|'\n"


def test_raw_fd_writes_are_captured(capfd: pytest.CaptureFixture[str]) -> None:
    with quiet_c_output() as cap:
        os.write(1, b"raw out\n")
        os.write(2, b"raw err\n")
    assert cap.stdout == b"raw out\n"
    assert cap.stderr == b"raw err\n"
    seen = capfd.readouterr()
    assert seen.out == ""
    assert seen.err == ""


def test_verbose_replays_on_the_right_descriptor(capfd: pytest.CaptureFixture[str]) -> None:
    with quiet_c_output(verbose=True):
        os.write(1, b"to out\n")
        os.write(2, b"to err\n")
    seen = capfd.readouterr()
    assert seen.out == "to out\n"
    assert seen.err == "to err\n"


def test_nested_blocks(capfd: pytest.CaptureFixture[str]) -> None:
    with quiet_c_output() as outer:
        os.write(1, b"a")
        with quiet_c_output(verbose=True) as inner:
            os.write(1, b"b")
        with quiet_c_output() as dropped:
            os.write(1, b"c")
        os.write(1, b"d")
    assert inner.stdout == b"b"
    assert dropped.stdout == b"c"
    # The verbose inner block replays into the outer capture; the quiet one does not.
    assert outer.stdout == b"abd"
    assert capfd.readouterr().out == ""


def test_descriptors_restored_after_an_exception(capfd: pytest.CaptureFixture[str]) -> None:
    with pytest.raises(RuntimeError), quiet_c_output() as cap:
        os.write(1, b"lost\n")
        raise RuntimeError("boom")
    assert cap.stdout == b"lost\n"
    os.write(1, b"visible\n")
    assert capfd.readouterr().out == "visible\n"


def test_closed_descriptor_is_tolerated() -> None:
    proc = _run(
        """
        import os, sys
        from namo_cli.quiet import quiet_c_output
        os.close(2)
        with quiet_c_output() as cap:
            os.write(1, b"x")
        assert cap.stdout == b"x" and cap.stderr == b""
        os.write(1, b"ok")
        """
    )
    assert proc.stdout == b"ok"


def test_import_is_idempotent() -> None:
    first = import_pybullet_quietly()
    assert import_pybullet_quietly(verbose=True) is first
