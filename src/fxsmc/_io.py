"""Output files and output sets, written whole or not at all.

A file is written into a temporary file beside its target, then renamed over it. A set of files
(one command's outputs) is written into a temporary folder beside the output folder and moved
into place whole, under a lock, by :func:`output_set`: a kill leaves the old set, a concurrent
run into the same folder waits its turn, so no folder ever holds a mix of two runs.

A temporary folder's name carries its owner (host, process id and the process's start time):
the next writer into the same folder removes the ones a killed process left (kill -9 during
the write phase), and only those whose owner is gone. Every failure of the output folder (no
permission, a full disk, an immutable old set) is an :class:`OutputError` naming ``--out``.
"""

from __future__ import annotations

import ctypes
import errno
import fcntl
import json
import math
import os
import shutil
import signal
import socket
import tempfile
import threading
from collections.abc import Callable, Iterator
from contextlib import contextmanager
from pathlib import Path

import numpy as np

from ._validation import ParameterError

#: the file that marks a folder as an fxsmc output set (so that a replace never deletes a
#: folder of someone else's files)
MARKER = ".fxsmc-output"


class OutputError(ParameterError):
    """The output folder cannot be used; the message says why and names ``--out``."""


#: the output folders this process has replaced with a new set, in order (the CLI's interrupt
#: message says whether the new set is in place)
PLACED: list[Path] = []
#: errors of the storage, not of fxsmc: reported as OutputError naming --out
_STORAGE_ERRNOS = {errno.ENOSPC, errno.EDQUOT, errno.EROFS, errno.EFBIG, errno.EACCES, errno.EPERM, errno.EIO,
                   errno.ENAMETOOLONG, errno.EMLINK}


def atomic_write(path: str | os.PathLike, write: Callable[[object], None], mode: str = "w") -> Path:
    """Call ``write(file)`` on a temporary file and move it to ``path`` only if it succeeds."""
    path = Path(path)
    path.parent.mkdir(parents=True, exist_ok=True)
    fd, tmp = tempfile.mkstemp(dir=path.parent, prefix=f".{path.name}.", suffix=".tmp")
    try:
        with os.fdopen(fd, mode) as fh:
            write(fh)
        os.chmod(tmp, 0o666 & ~_umask())  # mkstemp creates 0600; give the file ordinary permissions
        os.replace(tmp, path)
    except BaseException:
        if os.path.exists(tmp):
            os.unlink(tmp)
        raise
    return path


def json_ready(value):
    """``value`` with every non-finite float as None and NumPy scalars and arrays as Python
    values: JSON has no NaN or inf."""
    if isinstance(value, dict):
        return {k: json_ready(v) for k, v in value.items()}
    if isinstance(value, (list, tuple, np.ndarray)):
        return [json_ready(v) for v in value]
    if isinstance(value, np.generic):
        value = value.item()
    if isinstance(value, float) and not math.isfinite(value):
        return None
    return value


def write_json(path, data) -> Path:
    data = json_ready(data)
    return atomic_write(path, lambda fh: json.dump(data, fh, indent=2, allow_nan=False))


def write_text(path, text: str) -> Path:
    return atomic_write(path, lambda fh: fh.write(text))


def save_figure(fig, path) -> Path:
    """Save a Matplotlib figure atomically (the format follows the target's suffix)."""
    path = Path(path)
    return atomic_write(path, lambda fh: fig.savefig(fh, format=path.suffix.lstrip(".") or "png", dpi=110), mode="wb")


def check_output_folder(out: str | os.PathLike, keep_others: bool = False) -> Path:
    """The absolute output folder, after checking that a set can be written there: not an
    existing file, not under a file, in a writable folder, and, if it exists and holds files,
    an earlier fxsmc output set (unless ``keep_others``: then its other files are kept, so any
    folder will do). Raises :class:`OutputError`."""
    try:
        return _check_output_folder(Path(os.path.abspath(out)), keep_others)
    except OutputError:
        raise
    except (OSError, ValueError) as exc:  # a name too long, a NUL byte, a permission on the way
        raise OutputError(f"--out {out!s}: not a usable folder ({getattr(exc, 'strerror', None) or exc})") from None


def _check_output_folder(out: Path, keep_others: bool) -> Path:
    if out.exists() and not out.is_dir():
        raise OutputError(f"--out {out} is an existing file, not a folder: give a folder")
    if out.parent == out:
        raise OutputError(f"--out {out} is a root folder: give a folder inside it")
    parent = out.parent
    while not parent.exists():
        parent = parent.parent
    if not parent.is_dir():
        raise OutputError(f"--out {out} is under {parent}, which is a file, not a folder")
    if not os.access(parent, os.W_OK | os.X_OK):
        raise OutputError(f"--out {out}: cannot write in {parent} (no write permission)")
    if not keep_others and out.is_dir() and any(out.iterdir()) and not (out / MARKER).is_file():
        raise OutputError(f"--out {out} is a folder of files that fxsmc did not write (no {MARKER} marker): "
                          "give a new or empty folder, or remove it first")
    if out.is_dir() and not os.access(out, os.W_OK | os.X_OK):  # also false for an immutable folder (chattr +i)
        raise OutputError(f"--out {out} exists and cannot be replaced (no write permission, or immutable): "
                          "give another folder, or make it writable")
    return out


@contextmanager
def output_set(out: str | os.PathLike, keep_others: bool = False) -> Iterator[Path]:
    """Write a set of output files into the yielded temporary folder; when the block ends
    without an exception, the set replaces ``out`` whole, under a lock file beside it.

    ``keep_others=True`` carries over the files of the earlier set that the new one does not
    write (``fxsmc reproduce table3`` adds to a folder holding the other experiments); by
    default the new set replaces the old entirely. If the block raises (or the process is
    killed), ``out`` is left as it was. A storage failure on the way (a full disk, a lost
    permission) is an :class:`OutputError` naming ``--out``.
    """
    out = check_output_folder(out, keep_others)
    try:
        out.parent.mkdir(parents=True, exist_ok=True)
        remove_stale(out)
        tmp = Path(tempfile.mkdtemp(prefix=_owned_prefix(out, "tmp"), dir=out.parent))
    except OSError as exc:
        raise _output_error(out, exc) from None
    try:
        try:
            yield tmp
        except OSError as exc:
            if exc.errno in _STORAGE_ERRNOS:
                raise _output_error(out, exc) from None
            raise
        try:
            (tmp / MARKER).write_text("an fxsmc output set: replaced whole by the next run into this folder\n")
            os.chmod(tmp, 0o777 & ~_umask())  # mkdtemp creates 0700
            with _locked(out.parent / f".{out.name}.lock"):
                check_output_folder(out, keep_others)  # it may have changed during the run
                if keep_others and out.is_dir():
                    _carry_over(out, tmp)
                with _no_interrupt():  # the swap and its record are one step for Ctrl-C
                    _swap_into_place(tmp, out)
                    PLACED.append(out)
        except OSError as exc:
            raise _output_error(out, exc) from None
    finally:
        shutil.rmtree(tmp, ignore_errors=True)  # the new set if it failed, the old one after a swap


def _output_error(out: Path, exc: OSError) -> OutputError:
    reason = exc.strerror or str(exc)
    hint = " (free some space)" if exc.errno in (errno.ENOSPC, errno.EDQUOT) else ""
    return OutputError(f"--out {out}: cannot write the output set beside it in {out.parent}: {reason}{hint}; "
                       f"{out} was left as it was")


@contextmanager
def _no_interrupt() -> Iterator[None]:
    """SIGINT held back (on the main thread) for the duration of the block, then delivered."""
    if threading.current_thread() is not threading.main_thread() or not hasattr(signal, "pthread_sigmask"):
        yield
        return
    old = signal.pthread_sigmask(signal.SIG_BLOCK, {signal.SIGINT})
    try:
        yield
    finally:
        signal.pthread_sigmask(signal.SIG_SETMASK, old)


# --- temporary sets named by their owner, removed once the owner is gone ---------------------

_SEP = "~"


def _start_time(pid: int) -> str:
    """The process's start time in clock ticks since boot (Linux), '' where unknown: with the
    pid it names one process, even after the pid is reused."""
    try:
        with open(f"/proc/{pid}/stat", "rb") as fh:
            fields = fh.read().rsplit(b")", 1)[1].split()
        return fields[19].decode()
    except (OSError, IndexError):
        return ""


def _host() -> str:
    return "".join(c if c.isalnum() or c in "-." else "_" for c in socket.gethostname())[:64] or "host"


def _owned_prefix(out: Path, kind: str) -> str:
    pid = os.getpid()
    return f".{out.name}.{kind}{_SEP}{_host()}{_SEP}{pid}{_SEP}{_start_time(pid)}{_SEP}"


def _owner_gone(name: str, out: Path) -> bool:
    """Whether the temporary set ``name`` beside ``out`` was left by a process of this host
    that no longer runs (a name without an owner, or of another host, is never removed)."""
    for kind in ("tmp", "old"):
        head = f".{out.name}.{kind}{_SEP}"
        if name.startswith(head):
            break
    else:
        return False
    parts = name[len(head):].split(_SEP)
    if len(parts) != 4 or parts[0] != _host() or not parts[1].isdigit():
        return False
    pid, started = int(parts[1]), parts[2]
    if pid == os.getpid():
        return False
    try:
        os.kill(pid, 0)
    except ProcessLookupError:
        return True
    except PermissionError:
        pass  # alive, another user's
    return bool(started) and _start_time(pid) not in ("", started)  # the pid now names another process


def remove_stale(out: Path) -> list[Path]:
    """Remove the temporary sets beside ``out`` whose owner process is gone; returns them."""
    removed = []
    for entry in out.parent.iterdir():
        if entry.name.startswith(f".{out.name}.") and entry.is_dir() and _owner_gone(entry.name, out):
            shutil.rmtree(entry, ignore_errors=True)
            removed.append(entry)
    return removed


@contextmanager
def _locked(path: Path) -> Iterator[None]:
    with open(path, "a") as fh:
        fcntl.flock(fh, fcntl.LOCK_EX)
        try:
            yield
        finally:
            fcntl.flock(fh, fcntl.LOCK_UN)


def _carry_over(old: Path, new: Path) -> None:
    for entry in old.iterdir():
        target = new / entry.name
        if target.exists() or entry.name == MARKER:
            continue
        if entry.is_dir():
            shutil.copytree(entry, target, copy_function=_link_or_copy)
        else:
            _link_or_copy(entry, target)


def _link_or_copy(src, dst) -> None:
    try:
        os.link(src, dst)  # a hard link: the old set's file is never modified, only replaced
    except OSError:
        shutil.copy2(src, dst)


def _swap_into_place(tmp: Path, out: Path) -> None:
    """Move ``tmp`` to ``out``; if ``out`` exists, exchange the two atomically (Linux
    renameat2), else by two renames, leaving the old set at ``tmp``."""
    if not out.exists():
        os.rename(tmp, out)
        return
    if _exchange(tmp, out):
        return
    aside = Path(tempfile.mkdtemp(prefix=_owned_prefix(out, "old"), dir=out.parent))
    os.rmdir(aside)
    os.rename(out, aside)
    os.rename(tmp, out)
    os.rename(aside, tmp)


def _exchange(a: Path, b: Path) -> bool:
    """Atomically exchange two paths with renameat2(RENAME_EXCHANGE); False where unsupported."""
    try:
        libc = ctypes.CDLL(None, use_errno=True)
        renameat2 = libc.renameat2
    except (OSError, AttributeError):
        return False
    at_fdcwd, rename_exchange = -100, 2
    if renameat2(at_fdcwd, os.fsencode(a), at_fdcwd, os.fsencode(b), rename_exchange) == 0:
        return True
    err = ctypes.get_errno()
    if err in (errno.EINVAL, errno.ENOSYS, errno.EOPNOTSUPP):
        return False
    raise OSError(err, os.strerror(err), str(b))


def _umask() -> int:
    umask = os.umask(0)
    os.umask(umask)
    return umask
