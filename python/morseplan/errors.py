"""Exceptions raised by morseplan.

Every error from bad input is a subclass of :class:`MorseplanError` (and of ``ValueError``),
and carries the offending ``field`` and ``value`` so that callers can react programmatically.
"""

from __future__ import annotations

from typing import Any, Optional


class MorseplanError(Exception):
    """Base class of morseplan's errors."""

    def __init__(self, message: str, field: Optional[str] = None, value: Any = None) -> None:
        super().__init__(message)
        self.field = field
        self.value = value


class SceneError(MorseplanError, ValueError):
    """A scene (environment file, mesh, obstacle) is missing, malformed or degenerate."""


class RobotError(MorseplanError, ValueError):
    """A robot description (PMPL .robot, URDF, link geometry, joints) is invalid."""


class QueryError(MorseplanError, ValueError):
    """A start, goal or configuration is malformed, out of bounds or in collision."""


class ConfigError(MorseplanError, ValueError):
    """A parameter (samples, radius, k, planner name, ...) is out of its valid range."""


class ObstacleError(MorseplanError, ValueError):
    """A moving obstacle or its trajectory is invalid."""


class OutputError(MorseplanError, OSError):
    """An output file could not be written (folder missing or read-only, disk full, the path is
    a directory or an existing read-only file, or it is an input of the same run)."""


class RoadmapFileError(ConfigError):
    """A saved roadmap file cannot be used: missing, truncated, corrupted, not a roadmap file,
    or of an unsupported format version. (A well-formed roadmap built for another scene, robot
    or configuration space raises SceneError, RobotError or ConfigError.)"""


class InternalError(MorseplanError):
    """A bug inside morseplan's core (a Rust panic caught before it reached Python)."""


def printable(text: object) -> str:
    """`text` safe to show on a terminal: every character that is not printable (control
    characters such as ESC or a newline, bidirectional overrides, ...) written as its Python
    escape (``\\x1b``, ``\\n``, ``\\u202e``), so that a name or path from the user can neither
    send terminal escape sequences nor forge a second line. Used by every error message
    (field_error) and by everything the command line prints from user input."""
    s = str(text)
    if s.isprintable():
        return s
    return "".join(c if c.isprintable() else repr(c)[1:-1] for c in s)


def field_error(cls: "type[MorseplanError]", field: str, value: Any, reason: str) -> MorseplanError:
    """Build an error whose message names the field and the value (user text in the field
    and the reason escaped by :func:`printable`; the value is shown by its repr)."""
    return cls(printable(f"{field} = {value!r}: {reason}"), field, value)
