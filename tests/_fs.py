"""File-system faults for the tests of output folders."""

import contextlib
import subprocess
from pathlib import Path

import pytest


@contextlib.contextmanager
def immutable(path: Path):
    """chattr +i (root cannot write there either); skipped where the file system refuses it."""
    if subprocess.run(["chattr", "+i", str(path)], capture_output=True).returncode != 0:
        pytest.skip("chattr +i is not available here")
    try:
        yield
    finally:
        subprocess.run(["chattr", "-i", str(path)], check=True)
