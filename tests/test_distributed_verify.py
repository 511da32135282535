"""fxsmc verify on a real Dask cluster: `dask scheduler` and `dask worker` processes on
127.0.0.1, started and killed by the tests, with `fxsmc verify` run as a command.

Faults: a worker killed with SIGKILL mid-sweep (Dask reschedules its chunks; runs.csv is
byte-identical to an uninterrupted run), the scheduler killed (a clear error naming it, the
journal kept, --resume against a new scheduler gives the same bytes), and a worker running
another fxsmc (a copy of the package with one changed line, put first on the worker's
PYTHONPATH: its source stamp differs) refused with both stamps named.
"""

from __future__ import annotations

import os
import shutil
import signal
import socket
import subprocess
import sys
import textwrap
import time
from pathlib import Path

import pytest

import fxsmc
from fxsmc._jit import PACKAGE_STAMP, source_stamp
from fxsmc.verify import verify
from fxsmc.verify.sweep import journal_path

pytest.importorskip("distributed")

BIN = Path(sys.executable).parent
DASK, FXSMC = str(BIN / "dask"), str(BIN / "fxsmc")
#: bound on every wait of these tests (a start, a sweep), seconds
LIMIT = 240
SCENARIO = """
[controller]
type = "fcfsmc"
[simulation]
t_final = 0.5
dt = 1e-5
integrator = "rk4"
settling_threshold = 1e-2
[verify]
starts = 192
seed = 5
q0 = [[-2.0, 2.0], [0.5, 2.5]]
dq0 = [[-1.0, 1.0], [-2.0, 0.0]]
chunk = 8
"""
CHUNKS = 24


def free_port() -> int:
    with socket.socket() as s:
        s.bind(("127.0.0.1", 0))
        return s.getsockname()[1]


class Cluster:
    """A scheduler and workers as separate processes on 127.0.0.1; every process is killed in
    :meth:`stop`."""

    def __init__(self, log: Path):
        self.log, self.port = log, free_port()
        self.address = f"tcp://127.0.0.1:{self.port}"
        self.scheduler = None
        self.workers: list[subprocess.Popen] = []

    def _spawn(self, args, env=None):
        fh = open(self.log, "a")
        return subprocess.Popen(args, stdout=fh, stderr=subprocess.STDOUT, env=env, start_new_session=True)

    def start(self, workers: int = 2):
        self.scheduler = self._spawn([DASK, "scheduler", "--host", "127.0.0.1", "--port", str(self.port),
                                      "--no-dashboard"])
        for _ in range(workers):
            self.add_worker()
        self.wait_for(workers)
        return self

    def add_worker(self, pythonpath: str | None = None):
        env = dict(os.environ)
        if pythonpath:
            env["PYTHONPATH"] = pythonpath + os.pathsep + env.get("PYTHONPATH", "")
        self.workers.append(self._spawn([DASK, "worker", self.address, "--nthreads", "1", "--no-nanny",
                                         "--no-dashboard", "--host", "127.0.0.1", "--death-timeout", "20"], env))

    def wait_for(self, n: int):
        from distributed import Client

        deadline = time.monotonic() + LIMIT
        while True:
            try:
                with Client(self.address, timeout=5) as client:
                    client.wait_for_workers(n, timeout=max(1.0, deadline - time.monotonic()))
                    return
            except OSError:
                if time.monotonic() > deadline:
                    raise
                time.sleep(0.2)

    def stop(self):
        for p in [*self.workers, self.scheduler]:
            if p is not None and p.poll() is None:
                p.kill()
        for p in [*self.workers, self.scheduler]:
            if p is not None:
                p.wait(timeout=30)


@pytest.fixture
def cluster(tmp_path):
    made = []

    def make(workers: int = 2):
        c = Cluster(tmp_path / f"cluster{len(made)}.log")
        made.append(c)
        return c.start(workers)

    yield make
    for c in made:
        c.stop()


@pytest.fixture
def scenario(tmp_path):
    path = tmp_path / "sc.toml"
    path.write_text(textwrap.dedent(SCENARIO))
    return path


@pytest.fixture
def reference(scenario, tmp_path):
    """runs.csv of an uninterrupted sweep (the local backend: the rows do not depend on it)."""
    verify(scenario, tmp_path / "reference")
    return (tmp_path / "reference" / "runs.csv").read_bytes()


def start_verify(scenario, out, address, *extra):
    return subprocess.Popen([FXSMC, "verify", str(scenario), "--out", str(out), "--backend", "dask", "--scheduler",
                             address, *extra], stdout=subprocess.PIPE, stderr=subprocess.STDOUT, text=True,
                            start_new_session=True)


def journal_rows(out) -> int:
    try:
        return max(0, journal_path(out).read_text().count("\n") - 2)  # stamp and header lines
    except FileNotFoundError:
        return 0


def wait_rows(proc, out, rows):
    deadline = time.monotonic() + LIMIT
    while journal_rows(out) < rows:
        assert proc.poll() is None, proc.stdout.read()
        assert time.monotonic() < deadline, "the sweep did not start"
        time.sleep(0.02)


def finish(proc) -> tuple[int, str]:
    try:
        text, _ = proc.communicate(timeout=LIMIT)
    except subprocess.TimeoutExpired:
        os.killpg(proc.pid, signal.SIGKILL)
        raise
    return proc.returncode, " ".join(text.split())


def test_a_worker_killed_mid_sweep_changes_no_byte(cluster, scenario, reference, tmp_path):
    c = cluster(2)
    out = tmp_path / "out"
    proc = start_verify(scenario, out, c.address)
    wait_rows(proc, out, 3 * 8)
    victim = c.workers[0]
    victim.send_signal(signal.SIGKILL)
    victim.wait(timeout=30)
    done_at_kill = journal_rows(out)
    code, text = finish(proc)
    assert code == 0, text
    assert done_at_kill < 192, "the worker died after the sweep: nothing was rescheduled"
    assert (out / "runs.csv").read_bytes() == reference  # every run once, same bits
    assert not journal_path(out).exists()


def test_a_killed_scheduler_is_named_and_resume_on_a_new_one_gives_the_same_bytes(cluster, scenario, reference,
                                                                                   tmp_path):
    first = cluster(2)
    out = tmp_path / "out"
    proc = start_verify(scenario, out, first.address)
    wait_rows(proc, out, 3 * 8)
    first.scheduler.send_signal(signal.SIGKILL)
    code, text = finish(proc)
    assert code == 2, text
    assert f"--scheduler {first.address}" in text and "lost" in text and "--resume" in text
    kept = journal_rows(out)
    assert kept >= 3 * 8 and not out.exists()
    first.stop()
    second = cluster(2)
    code, text = finish(start_verify(scenario, out, second.address, "--resume"))
    assert code == 0, text
    assert (out / "runs.csv").read_bytes() == reference


def other_fxsmc(tmp_path) -> tuple[Path, str]:
    """A copy of the package with one added comment line: (folder for PYTHONPATH, its stamp)."""
    copy = tmp_path / "other" / "fxsmc"
    shutil.copytree(Path(fxsmc.__file__).parent, copy, ignore=shutil.ignore_patterns("__pycache__"))
    with open(copy / "__init__.py", "a") as fh:
        fh.write("\n# another version\n")
    theirs = source_stamp(copy)
    assert theirs != PACKAGE_STAMP
    return copy, theirs


def test_a_worker_with_another_fxsmc_is_refused_naming_both_stamps(cluster, scenario, tmp_path):
    copy, theirs = other_fxsmc(tmp_path)
    c = cluster(1)
    c.add_worker(pythonpath=str(copy.parent))
    c.wait_for(2)
    out = tmp_path / "out"
    code, text = finish(start_verify(scenario, out, c.address))
    assert code == 2, text
    assert theirs[:16] in text and PACKAGE_STAMP[:16] in text and "another fxsmc" in text
    assert not out.exists() and journal_rows(out) == 0


def test_a_worker_with_another_fxsmc_joining_mid_sweep_is_refused_by_its_first_chunk(cluster, scenario, tmp_path):
    copy, theirs = other_fxsmc(tmp_path)
    scenario.write_text(scenario.read_text().replace("starts = 192", "starts = 1920"))  # long: it ends at the refusal
    c = cluster(1)
    out = tmp_path / "out"
    proc = start_verify(scenario, out, c.address)
    wait_rows(proc, out, 8)  # past the check before the sweep
    c.add_worker(pythonpath=str(copy.parent))
    code, text = finish(proc)
    assert code == 2, text
    assert theirs[:16] in text and PACKAGE_STAMP[:16] in text
    assert not out.exists() and 8 <= journal_rows(out) < 1920  # the rows of the right fxsmc kept for --resume
