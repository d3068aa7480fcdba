"""Writing output files: atomically, and never over something a user would not expect to lose.

Rules (docs/result-format.md, "Writing files"):

* the file is written to a temporary file in the destination's folder and renamed into place,
  so a reader never sees half a file and a failed write leaves the old file as it was;
* an output that is a symbolic link is written *through*: the link stays, its target is
  replaced (the rules below then apply to the target);
* an existing output that is read-only (no write permission bit), a directory or anything but a
  regular file (a FIFO, a device such as /dev/null or /dev/stdout, a socket) is refused: the
  rename would replace it;
* a replaced file keeps its permission bits; a new file gets those a plain ``open`` would give;
* an output that is the file standard output or standard error goes to (``--json
  /dev/stdout`` with stdout redirected to a file, ``/proc/self/fd/1``, ``/dev/fd/2``, or that
  file's own path) is refused: the rename would replace the file holding the report;
* every failure (missing or read-only folder, disk full, ...) is an :class:`OutputError` naming
  the path, never a bare OSError.
"""

from __future__ import annotations

import os
import stat
import tempfile
from typing import Callable, Dict, Iterable, Optional

from ._validate import as_path
from .errors import ConfigError, OutputError, field_error


def _target(path: str) -> str:
    """Where the bytes go: the link's target for a symbolic link, else the path itself."""
    return os.path.realpath(path) if os.path.islink(path) else os.path.abspath(path)


def _special_kind(mode: int) -> Optional[str]:
    """What a file that is neither a regular file nor a directory is (None for those two)."""
    if stat.S_ISFIFO(mode):
        return "a FIFO or pipe"
    if stat.S_ISCHR(mode):
        return "a character device (a terminal, /dev/null, /dev/stdout ...)"
    if stat.S_ISBLK(mode):
        return "a block device"
    if stat.S_ISSOCK(mode):
        return "a socket"
    if stat.S_ISREG(mode) or stat.S_ISDIR(mode):
        return None
    return "not a regular file"


def _std_streams() -> Dict[str, os.stat_result]:
    """The files behind standard output and standard error (fd 1 and 2, and sys.stdout's and
    sys.stderr's own descriptors when they differ), by name; closed ones are left out."""
    import sys

    out: Dict[str, os.stat_result] = {}
    for name, fd, stream in (("standard output", 1, sys.stdout), ("standard error", 2, sys.stderr)):
        fds = {fd}
        try:
            fds.add(stream.fileno())
        except (AttributeError, OSError, ValueError):  # None, closed, or a capture without fd
            pass
        for f in sorted(fds):
            try:
                out[f"{name} (fd {f})" if f != fd else name] = os.fstat(f)
            except OSError:
                pass
    return out


def std_stream_of(path: str) -> Optional[str]:
    """ "standard output" or "standard error" when `path` (through links, /dev/stdout,
    /proc/self/fd/N and /dev/fd/N included) is the file that stream writes to, else None."""
    try:
        st = os.stat(path)
    except OSError:
        return None
    for name, s in _std_streams().items():
        if (st.st_dev, st.st_ino) == (s.st_dev, s.st_ino):
            return name
    return None


def _check_destination(path: str, target: str) -> Optional[int]:
    """The mode to keep when the target exists; OutputError when it must not be replaced."""
    try:
        st: Optional[os.stat_result] = os.stat(path)  # through symbolic links (/dev/stdout too)
    except FileNotFoundError:
        st = None
    except OSError as e:
        raise field_error(OutputError, "output", path, f"cannot be inspected: {e.strerror or e}") from None
    if st is not None:
        stream = std_stream_of(path)
        if stream is not None:
            raise field_error(OutputError, "output", path, f"is the file {stream} goes to: writing it would replace what is printed there; give another path")
        if stat.S_ISDIR(st.st_mode):
            raise field_error(OutputError, "output", path, "is a directory")
        kind = _special_kind(st.st_mode)
        if kind is not None:
            raise field_error(
                OutputError, "output", path, f"is {kind}, not a regular file: outputs are written atomically (a new file renamed into place), which would replace it; give a regular file's path"
            )
    folder = os.path.dirname(target)
    if not os.path.isdir(folder):
        raise field_error(OutputError, "output", path, f"folder {folder!r} does not exist")
    if st is None:
        return None
    if not st.st_mode & 0o222:
        raise field_error(OutputError, "output", path, "is read-only: morseplan does not replace it (remove it or give another path)")
    return stat.S_IMODE(st.st_mode)


def atomic_write(path: "str | os.PathLike[str]", write: Callable[[str], None], suffix: str = "") -> None:
    """Call ``write(tmp)`` to produce the file at a temporary path, then rename it over `path`
    (see the module's rules)."""
    path = as_path("output", path)
    target = _target(path)
    mode = _check_destination(path, target)
    try:
        fd, tmp = tempfile.mkstemp(prefix=".tmp-", suffix=suffix, dir=os.path.dirname(target))
    except OSError as e:
        raise field_error(OutputError, "output", path, f"cannot write in its folder: {e.strerror or e}") from None
    os.close(fd)
    try:
        write(tmp)
        if mode is None:
            umask = os.umask(0)
            os.umask(umask)
            mode = 0o666 & ~umask
        os.chmod(tmp, mode)
        os.replace(tmp, target)
    except OSError as e:
        raise field_error(OutputError, "output", path, f"could not be written: {e.strerror or e}") from None
    finally:
        if os.path.exists(tmp):
            os.unlink(tmp)


def _same(a: str, b: str) -> bool:
    if os.path.exists(a) and os.path.exists(b):
        try:
            return os.path.samefile(a, b)
        except OSError:
            pass
    return _target(a) == _target(b)


def check_output_path(flag: str, path: str) -> str:
    """For writers that write atomically themselves (the core's roadmap files): the path to
    hand them (a symbolic link's target), or OutputError when it must not be written."""
    target = _target(path)
    try:
        _check_destination(path, target)
    except OutputError as e:
        raise field_error(OutputError, flag, path, str(e).split(": ", 1)[-1]) from None
    return target


def check_writable(flag: str, path: str) -> None:
    """Before a long run: OutputError now when `path` could not be written at the end (no such
    folder, a directory, a read-only file)."""
    try:
        _check_destination(path, _target(path))
    except OutputError as e:
        raise field_error(OutputError, flag, path, str(e).split(": ", 1)[-1]) from None


def check_distinct(outputs: Dict[str, Optional[str]], inputs: Iterable[Optional[str]]) -> None:
    """Refuse (ConfigError: a usage error) two outputs of one run that name the same file, or
    an output that is one of the run's inputs: either would silently lose something."""
    given = [(flag, p) for flag, p in outputs.items() if p]
    for flag, p in given:
        stream = std_stream_of(p)
        if stream is not None:
            raise field_error(ConfigError, flag, p, f"is the file {stream} goes to: writing it would replace what is printed there; give another path")
    for i, (fa, pa) in enumerate(given):
        for fb, pb in given[i + 1 :]:
            if _same(pa, pb):
                raise field_error(ConfigError, f"{fa}/{fb}", pa, "two outputs of one run name the same file: give each its own path")
        for inp in inputs:
            if inp and _same(pa, inp):
                raise field_error(ConfigError, fa, pa, "is an input of this run: morseplan never writes over its inputs")
