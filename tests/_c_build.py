"""What the C-export tests share: the compiler, the strict flags, and building and running an
exported example loop."""

from __future__ import annotations

import re
import shutil
import subprocess

import numpy as np
import pytest

from fxsmc.export import render

CC = shutil.which("gcc") or shutil.which("cc")
needs_cc = pytest.mark.skipif(CC is None, reason="no C compiler (gcc or cc) on PATH to build the exported C")
CFLAGS = ["-std=c99", "-O2", "-Wall", "-Wextra", "-Werror", "-pedantic"]
# with --precision float, any double arithmetic left in the law is an error
FLOAT_FLAGS = ["-Wdouble-promotion", "-Wfloat-conversion"]


def compile_c(sources, output, extra=()):
    res = subprocess.run([CC, *CFLAGS, *extra, *map(str, sources), "-o", str(output), "-lm"], capture_output=True, text=True)
    assert res.returncode == 0, res.stderr[:4000]
    return output


def run_example(scenario, folder, precision="double"):
    """Build and run the exported example_loop.c; its settling times and final q."""
    folder.mkdir()
    for name, text in render(scenario, precision).items():
        (folder / name).write_text(text)
    exe = compile_c([folder / "example_loop.c", folder / "fxsmc_law.c"], folder / "example_loop")
    out = subprocess.run([str(exe)], capture_output=True, text=True, check=True).stdout
    settle = [None if v == "never" else float(v.removesuffix(" s"))
              for v in re.findall(r"settling time, joint \d: (never|[\d.]+ s)", out)]
    return settle, np.array([float(v) for v in re.search(r"final q: (.*)", out).group(1).split()])
