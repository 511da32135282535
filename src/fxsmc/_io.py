"""Output files are written whole or not at all: into a temporary file beside the target,
then renamed over it; a set of files goes through a temporary folder the same way."""

from __future__ import annotations

import contextlib
import json
import os
import shutil
import tempfile
from collections.abc import Callable, Iterator
from pathlib import Path


def atomic_write(path: str | os.PathLike, write: Callable[[object], None], mode: str = "w") -> Path:
    """Call ``write(file)`` on a temporary file and move it to ``path`` only if it succeeds."""
    path = Path(path)
    path.parent.mkdir(parents=True, exist_ok=True)
    fd, tmp = tempfile.mkstemp(dir=path.parent, prefix=f".{path.name}.", suffix=".tmp")
    try:
        with os.fdopen(fd, mode) as fh:
            write(fh)
        umask = os.umask(0)
        os.umask(umask)
        os.chmod(tmp, 0o666 & ~umask)  # mkstemp creates 0600; give the file ordinary permissions
        os.replace(tmp, path)
    except BaseException:
        if os.path.exists(tmp):
            os.unlink(tmp)
        raise
    return path


def write_json(path, data) -> Path:
    return atomic_write(path, lambda fh: json.dump(data, fh, indent=2, allow_nan=False))


def write_text(path, text: str) -> Path:
    return atomic_write(path, lambda fh: fh.write(text))


def save_figure(fig, path) -> Path:
    """Save a Matplotlib figure atomically (the format follows the target's suffix)."""
    path = Path(path)
    return atomic_write(path, lambda fh: fig.savefig(fh, format=path.suffix.lstrip(".") or "png", dpi=110), mode="wb")


@contextlib.contextmanager
def output_set(out: str | os.PathLike) -> Iterator[Path]:
    """Write a set of files whole or not at all: yield a temporary folder beside ``out``, and on
    success move it into place (renamed to ``out`` if that does not exist yet, else each file
    moved into the existing folder, replacing files of the same name). On an exception nothing
    is moved and the temporary folder is removed.

    Raises ``NotADirectoryError`` (before yielding) if ``out`` exists and is not a folder.
    """
    out = Path(out)
    if out.exists() and not out.is_dir():
        raise NotADirectoryError(f"output folder {out} exists and is not a folder")
    out.parent.mkdir(parents=True, exist_ok=True)
    tmp = Path(tempfile.mkdtemp(dir=out.parent, prefix=f".{out.name}.", suffix=".tmp"))
    try:
        yield tmp
        umask = os.umask(0)
        os.umask(umask)
        os.chmod(tmp, 0o777 & ~umask)  # mkdtemp creates 0700; give the folder ordinary permissions
        if not out.exists():
            os.replace(tmp, out)
            return
        for item in sorted(tmp.iterdir()):
            os.replace(item, out / item.name)
    finally:
        if tmp.exists():
            shutil.rmtree(tmp)
