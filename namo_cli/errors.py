"""Errors that the CLI turns into one clear line and exit code 2.

Library code raises :class:`NamoInputError` (or a subclass) for anything the user can fix:
a malformed parameter file, an unknown scene, a missing artifact. The CLI catches it,
prints ``namo: error: <message>`` on stderr and exits with :data:`EXIT_BAD_INPUT`.
Anything else is a bug and keeps its traceback.
"""

from __future__ import annotations

EXIT_BAD_INPUT = 2


class NamoInputError(Exception):
    """Bad input the user can fix; reported as one line, exit code 2.

    The message is kept to one line whatever it quotes: a line break inside a user's key
    or file name is shown escaped.
    """

    def __init__(self, *args: object) -> None:
        if args and isinstance(args[0], str):
            args = (args[0].replace("\r", "\\r").replace("\n", "\\n"), *args[1:])
        super().__init__(*args)


class ParamsError(NamoInputError):
    """A parameter file or override is malformed, unknown, mistyped or out of range."""


class SceneError(NamoInputError):
    """A scene file is malformed, unknown or geometrically invalid."""


class MissingArtifactError(NamoInputError):
    """An input artifact is missing or unreadable; the message names the stage that makes it."""

    def __init__(self, path: str, stage: str, reason: str = "missing") -> None:
        super().__init__(f"{path} is {reason}: run `namo {stage}` to make it")
        self.path = path
        self.stage = stage


class NotBuiltYetError(NamoInputError):
    """A stage that a later milestone builds."""
