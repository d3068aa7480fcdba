"""Checks of user arguments that Python sees before the core does: integers (any size, never
an OverflowError), numbers, configurations. Each failure is a typed error naming the field and
the value.

The rule (docs/decisions.md, "Typed results across the boundary; Python coerces, the core
judges"): an argument the core takes is only
*coerced* here (``as_int`` to the range of the core's integer type, ``as_number`` to a float);
its value is judged by the core's ``validate``, which names the field. The value checks here
(``as_float``'s "> 0", ``lo`` above the type's) are for what Python itself uses."""

from __future__ import annotations

import contextlib
import contextvars
import math
import os
import re
from typing import Any, Iterator, List, Optional, Type

import numpy as np
import numpy.typing as npt

from .errors import ConfigError, MorseplanError, QueryError, field_error

#: The largest value of the core's 64-bit unsigned integers (seeds, counts).
U64_MAX = 2**64 - 1


def as_int(name: str, v: object, lo: int = 0, hi: int = U64_MAX, cls: Type[MorseplanError] = ConfigError) -> int:
    """An integer in [lo, hi] (bools and floats refused: 2.5 samples is a mistake)."""
    if isinstance(v, bool) or not isinstance(v, (int, np.integer)):
        raise field_error(cls, name, v, "must be an integer")
    x = int(v)
    if (lo, hi) == (0, U64_MAX) and not 0 <= x <= hi:
        # The range of the core's type, not a rule of the value: the core states that.
        raise field_error(cls, name, v, "must be a non-negative integer that fits in 64 bits")
    if x < lo:
        raise field_error(cls, name, v, f"must be an integer >= {lo}")
    if x > hi:
        raise field_error(cls, name, v, f"must be an integer <= {hi}")
    return x


def as_opt_int(name: str, v: object, lo: int = 0, hi: int = U64_MAX, cls: Type[MorseplanError] = ConfigError) -> Optional[int]:
    return None if v is None else as_int(name, v, lo, hi, cls)


def as_float(name: str, v: object, *, positive: bool = True, cls: Type[MorseplanError] = ConfigError) -> float:
    """A finite float (> 0 when `positive`)."""
    if _not_a_number(v):
        raise field_error(cls, name, v, "must be a number")
    try:
        f = float(v)  # type: ignore[arg-type]
    except (TypeError, ValueError, OverflowError):
        raise field_error(cls, name, v, "must be a number") from None
    if not math.isfinite(f) or (positive and f <= 0):
        raise field_error(cls, name, v, "must be a finite number > 0" if positive else "must be a finite number")
    return f


@contextlib.contextmanager
def as_given(**values: object) -> Iterator[None]:
    """Errors the core raises inside this block about one of `values` (by field name) carry
    the value as the user gave it, not as the core wrote it in its message."""
    try:
        yield
    except MorseplanError as e:
        field = e.field or ""
        m = re.fullmatch(r"(\w+)\[(\d+)\]", field)
        if field in values:
            e.value = values[field]
        elif m and m.group(1) in values:
            # An entry of a sequence the user gave (acceleration[1], start[0]).
            with contextlib.suppress(TypeError, IndexError, KeyError):
                e.value = values[m.group(1)][int(m.group(2))]  # type: ignore[index]
        raise


def _not_a_number(v: object) -> bool:
    """Values `float()` would read as numbers but a user does not mean as one: booleans
    (numpy's too), strings, bytes."""
    return isinstance(v, (bool, np.bool_, str, bytes))


def as_number(name: str, v: object, cls: Type[MorseplanError] = ConfigError) -> float:
    """`v` as the float the core takes (booleans, strings and non-numbers refused); its value
    is the core's to judge."""
    if _not_a_number(v):
        raise field_error(cls, name, v, "must be a number")
    try:
        return float(v)  # type: ignore[arg-type]
    except (TypeError, ValueError, OverflowError):
        raise field_error(cls, name, v, "must be a number") from None


def as_opt_number(name: str, v: object, cls: Type[MorseplanError] = ConfigError) -> Optional[float]:
    return None if v is None else as_number(name, v, cls)


def as_bool(name: str, v: object, cls: Type[MorseplanError] = ConfigError) -> bool:
    if isinstance(v, (bool, np.bool_)):
        return bool(v)
    raise field_error(cls, name, v, "must be True or False")


def _has_bool(q: object) -> bool:
    """Does a (nested) list or tuple hold a bool? (numpy reads [True, 2] as integers.)"""
    if isinstance(q, (bool, np.bool_)):
        return True
    return isinstance(q, (list, tuple)) and any(_has_bool(x) for x in q)


def as_real_array(name: str, q: object, cls: Type[MorseplanError] = QueryError, what: str = "a sequence of numbers") -> np.ndarray:
    """`q` as a float64 array, accepting real numbers only: integers and floats (numpy's kinds
    'i', 'u', 'f'); strings, bytes, booleans, complex numbers, None and objects are refused
    with `cls` naming the field (numpy would read "1.5" or True as numbers)."""
    if q is None or isinstance(q, (str, bytes)):
        raise field_error(cls, name, q, f"must be {what}")
    try:
        raw = np.asarray(q)
    except (TypeError, ValueError, OverflowError):
        raise field_error(cls, name, q, f"must be {what}") from None
    if raw.dtype.kind not in "iuf" or _has_bool(q):
        kinds = {"b": "booleans", "c": "complex numbers", "U": "strings", "S": "bytes", "O": "objects", "V": "records", "M": "dates", "m": "time spans"}
        got = "booleans" if _has_bool(q) else kinds.get(raw.dtype.kind, raw.dtype.name)
        raise field_error(cls, name, q, f"must be {what} (real numbers: integers or floats), not {got}")
    try:
        return raw.astype(np.float64)
    except (TypeError, ValueError, OverflowError):
        raise field_error(cls, name, q, f"must be {what}") from None


def as_vector(name: str, q: npt.ArrayLike, n: Optional[int] = None, cls: Type[MorseplanError] = QueryError) -> List[float]:
    """A flat list of floats (of length n when given); real numbers only (as_real_array)."""
    arr = as_real_array(name, q, cls).reshape(-1)
    if n is not None and arr.shape[0] != n:
        raise field_error(cls, name, arr.tolist(), f"has {arr.shape[0]} values but {n} are needed")
    return [float(x) for x in arr]


def require_instance(name: str, v: object, kind: type, what: str, cls: Type[MorseplanError]) -> None:
    """A typed error naming `name` unless `v` is a `kind` (`what` says which, for the message)."""
    if not isinstance(v, kind):
        raise field_error(cls, name, v if v is None else type(v).__name__, f"must be {what}")


def as_path(name: str, v: object, cls: Type[MorseplanError] = ConfigError) -> str:
    """A file path given as a str or an os.PathLike of str (5, None, bytes refused)."""
    import os

    if isinstance(v, os.PathLike):
        v = os.fspath(v)
    if not isinstance(v, str):
        raise field_error(cls, name, v, "must be a file path (a str or os.PathLike)")
    if not v:
        raise field_error(cls, name, v, "must be a file path, not an empty string")
    return v


#: Limits of what Python checks before the core or a loop starts (README, "Limits and Ctrl-C";
#: the core's own are ``_core.LIMIT_DEFAULTS``). ``max_links``: links of one robot (the core's
#: self-collision bounds cost about N^3.4: 512 links take about 9 s and 0.6 GB to build, 1,000
#: links over a minute and several GB). ``max_moving_obstacles``: bodies of one
#: ``MovingObstacles.random`` draw. ``max_control_steps``: control periods of one closed-loop
#: execution (max_time / control_period). ``max_input_file_bytes``: any text or mesh file a
#: loader reads (scene files, URDF, SRDF, meshes, PMPL files, traces); roadmap files may be as
#: large as the memory limit of a build (``LIMIT_DEFAULTS["max_memory_bytes"]``).
INPUT_LIMITS = {
    "max_links": 512,
    "max_moving_obstacles": 10_000,
    "max_control_steps": 10**7,
    "max_input_file_bytes": 256 * 2**20,
}


def _kind_of(mode: int) -> str:
    import stat

    for test, what in ((stat.S_ISFIFO, "a FIFO (named pipe)"), (stat.S_ISCHR, "a character device"), (stat.S_ISBLK, "a block device"), (stat.S_ISSOCK, "a socket")):
        if test(mode):
            return what
    return "not a regular file"


def input_file_reason(path: str, max_bytes: Optional[int] = None) -> Optional[str]:
    """Why `path` cannot be read as an input file, None when it can: missing, a directory, a
    special file (a FIFO, a device such as /dev/zero, a socket: refused from os.stat, before
    anything opens it, so a FIFO never blocks) or larger than `max_bytes` (default
    ``INPUT_LIMITS["max_input_file_bytes"]``). Symbolic links are followed."""
    import os
    import stat

    limit = INPUT_LIMITS["max_input_file_bytes"] if max_bytes is None else max_bytes
    try:
        st = os.stat(path)
    except FileNotFoundError:
        return "file not found"
    except NotADirectoryError:
        return "file not found (a part of the path is not a directory)"
    except OSError as e:
        return f"could not be read: {e.strerror or e}"
    if stat.S_ISDIR(st.st_mode):
        return "is a directory, not a file"
    if not stat.S_ISREG(st.st_mode):
        return f"is {_kind_of(st.st_mode)}, not a regular file (inputs must be regular files)"
    if st.st_size > limit:
        return f"is {st.st_size:,} bytes, above the input file limit of {limit:,} bytes"
    return None


def missing_file_reason(path: str) -> Optional[str]:
    """Why `path` cannot be read as an input file (None when it can): see input_file_reason."""
    return input_file_reason(path)


#: The files the loaders read while ``recording_inputs()`` is active (the command line keeps
#: its outputs off every file a run reads: a scene file's meshes, URDF and SRDF included).
_INPUTS: contextvars.ContextVar[Optional[List[str]]] = contextvars.ContextVar("morseplan_inputs", default=None)


@contextlib.contextmanager
def recording_inputs() -> Iterator[List[str]]:
    """The list of files read (``note_input``) inside the block."""
    seen: List[str] = []
    token = _INPUTS.set(seen)
    try:
        yield seen
    finally:
        _INPUTS.reset(token)


def note_input(path: str) -> None:
    """Say that a loader reads `path` (kept only inside ``recording_inputs``)."""
    seen = _INPUTS.get()
    if seen is not None:
        seen.append(os.fspath(path))


def check_input_file(name: str, path: str, cls: Type[MorseplanError], max_bytes: Optional[int] = None) -> None:
    """A typed error naming the field and path unless `path` is a regular file within the size
    limit (input_file_reason): every loader calls it before opening a user's file."""
    note_input(path)
    reason = input_file_reason(path, max_bytes)
    if reason is not None:
        raise field_error(cls, name, path, reason)


def check_memory(name: str, value: object, estimate: int, limit: int, what: str, cls: Type[MorseplanError] = ConfigError) -> None:
    """A typed error naming `name` when `estimate` bytes (what: how it is counted) exceed
    `limit` (``max_memory_bytes``)."""
    if estimate > limit:
        raise field_error(cls, name, value, f"needs about {estimate:,} bytes ({what}), above max_memory_bytes = {limit:,}")


def check_name(kind: str, name: Any, field: str, cls: Type[MorseplanError]) -> str:
    """The canonical name of a planner, repeat mode, base, joint type, ranking, validation rule
    or diversity rule, decided by the
    core's own parser (aliases included); a typed error naming `field` otherwise."""
    from . import _core

    if not isinstance(name, str):
        raise field_error(cls, field, name, f"must be a {kind} name (a string)")
    try:
        return _core.canonical_name(kind, name)
    except MorseplanError as e:
        raise field_error(cls, field, name, str(e).split(": ", 1)[-1]) from None
