"""The output folder of a long run (verify, tune), checked before the run and owned during it.

``preflight`` finds what would make the final write fail (someone else's files, a parent where
nothing can be created, an existing set that cannot be replaced) before hours of compute, not
after. ``owned`` holds a lock beside the folder for the whole run, so a second run into the same
``--out`` is refused at once (naming it) instead of sharing the hidden journal or study file.
The output set itself is still written by :func:`fxsmc._io.output_set`.
"""

from __future__ import annotations

import contextlib
import errno
import fcntl
import os
import tempfile
from collections.abc import Iterator
from pathlib import Path

from .._io import OutputError, check_output_folder


def preflight(out: Path, keep_others: bool = False) -> Path:
    """The absolute ``out`` after :func:`check_output_folder` and a real write test: a folder is
    created (and removed) where the output set's temporary folder will go, and an existing set
    must be replaceable. Raises :class:`OutputError` naming ``--out``."""
    out = check_output_folder(out, keep_others)
    parent = out.parent
    while not parent.exists():
        parent = parent.parent
    try:
        probe = tempfile.mkdtemp(prefix=f".{out.name}.probe-", dir=parent)
        os.rmdir(probe)
    except OSError as exc:
        raise OutputError(f"--out {out}: cannot create a folder in {parent} ({exc.strerror}); "
                          "choose a writable --out") from None
    if out.is_dir():
        # access(2) is false for an immutable folder even for root: the final swap would fail there
        if not os.access(out, os.W_OK):
            raise OutputError(f"--out {out}: the existing output set cannot be replaced (the folder is read-only or "
                              "immutable); choose another --out or make it writable")
    return out


@contextlib.contextmanager
def owned(out: Path, command: str) -> Iterator[Path]:
    """Hold ``.<out>.<command>-lock`` beside ``out`` for the block; refuse if another process
    holds it. The kernel drops the lock when its holder dies (kill -9 included), so a killed run
    never blocks the next one."""
    out.parent.mkdir(parents=True, exist_ok=True)
    path = out.parent / f".{out.name}.{command}-lock"
    with open(path, "a+") as fh:
        try:
            fcntl.flock(fh, fcntl.LOCK_EX | fcntl.LOCK_NB)
        except OSError as exc:
            if exc.errno not in (errno.EAGAIN, errno.EACCES):
                raise
            fh.seek(0)
            holder = fh.read().strip() or "another process"
            raise OutputError(f"--out {out}: another fxsmc {command} ({holder}) is running into this folder; wait for "
                              f"it to finish or choose another --out (the lock is {path})") from None
        fh.seek(0)
        fh.truncate()
        fh.write(f"pid {os.getpid()}\n")
        fh.flush()
        try:
            yield path
        finally:
            fcntl.flock(fh, fcntl.LOCK_UN)


__all__ = ["preflight", "owned"]
