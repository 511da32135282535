"""fxsmc verify against hostile use (#18 items 4, 7, 9): two runs into one --out, a damaged
journal, --resume on another sweep's folder, someone else's files, --chunk 0, a read-only
parent, an immutable set, a search box of one point. Every refusal comes before the sweep."""

from __future__ import annotations

import signal
import subprocess
import sys
import textwrap
import time
from pathlib import Path

import pytest
from typer.testing import CliRunner

from fxsmc import FCFSMC, TwoLinkArm, paper_reference, simulate
from fxsmc._io import OutputError
from fxsmc.cli import app
from fxsmc.verify import VerifyError, verify
from fxsmc.verify.sweep import journal_path
from _fs import immutable
from test_verify import SCENARIO

FAST = SCENARIO  # the small sweep of test_verify.py
#: long enough (about 10 s on one thread) for a second run to meet the first
SLOW = FAST.replace("dt = 5e-4", "dt = 1e-5").replace("starts = 48", "starts = 160")


class Stop(Exception):
    pass


def stop_after(chunks):
    def progress(done, total, runs, seconds):
        if done >= chunks:
            raise Stop
    return progress


@pytest.fixture
def write(tmp_path):
    def make(body=FAST, name="sc.toml"):
        path = tmp_path / name
        path.write_text(textwrap.dedent(body))
        return path
    return make


def never(*args):
    raise AssertionError("the sweep started")


def test_two_runs_into_one_out_the_second_is_refused_and_resume_recovers(write, tmp_path):
    path, out = write(SLOW), tmp_path / "out"
    verify(path, tmp_path / "ref")
    first = subprocess.Popen([str(Path(sys.executable).parent / "fxsmc"), "verify", str(path), "--out", str(out),
                              "--threads", "1"], stdout=subprocess.DEVNULL, stderr=subprocess.DEVNULL)
    try:
        deadline = time.monotonic() + 240
        while not journal_path(out).exists() or journal_path(out).read_text().count("\n") < 12:
            assert first.poll() is None and time.monotonic() < deadline
            time.sleep(0.02)
        with pytest.raises(OutputError, match=r"--out .*out: another fxsmc verify \(pid \d+\) is running"):
            verify(path, out, progress=never)
        with pytest.raises(OutputError, match="another fxsmc verify"):
            verify(path, out, resume=True, progress=never)
        first.send_signal(signal.SIGKILL)  # the kernel releases its lock
        first.wait(timeout=30)
    finally:
        if first.poll() is None:
            first.kill()
            first.wait()
    assert not out.exists()
    s = verify(path, out, resume=True)
    assert s["run"]["resumed_chunks"] >= 1
    assert (out / "runs.csv").read_bytes() == (tmp_path / "ref" / "runs.csv").read_bytes()


def test_a_damaged_journal_row_is_refused_at_the_start_naming_its_line(write, tmp_path):
    path, out = write(), tmp_path / "out"
    with pytest.raises(Stop):
        verify(path, out, progress=stop_after(3))
    lines = journal_path(out).read_text().split("\n")
    cells = lines[4].split(",")
    cells[3] = "garbage"
    lines[4] = ",".join(cells)
    journal_path(out).write_text("\n".join(lines))
    with pytest.raises(VerifyError, match=r"line 5 is damaged \(column \w+ = 'garbage' is not a number\)"):
        verify(path, out, resume=True, progress=never)
    lines[4] = lines[3]  # a run recorded twice
    journal_path(out).write_text("\n".join(lines))
    with pytest.raises(VerifyError, match="line 5 is damaged .*recorded twice"):
        verify(path, out, resume=True, progress=never)


def test_resume_on_a_finished_set_of_another_scenario_is_refused(write, tmp_path):
    out = tmp_path / "out"
    verify(write(), out)
    before = (out / "runs.csv").read_bytes()
    other = write(FAST.replace("seed = 3", "seed = 4"), "other.toml")
    with pytest.raises(VerifyError, match="holds a finished sweep of another scenario"):
        verify(other, out, resume=True, progress=never)
    assert (out / "runs.csv").read_bytes() == before
    again = verify(write(), out, resume=True, progress=never)  # the same sweep: nothing left to run
    assert again["resumed_finished"] and again["starts"] == 48
    assert (out / "runs.csv").read_bytes() == before


def test_someone_elses_folder_and_chunk_zero_are_refused_before_the_sweep(write, tmp_path):
    out = tmp_path / "theirs"
    out.mkdir()
    (out / "notes.txt").write_text("mine")
    with pytest.raises(OutputError, match=r"--out .*theirs is a folder of files that fxsmc did not write"):
        verify(write(), out, progress=never)
    assert (out / "notes.txt").read_text() == "mine" and not journal_path(out).exists()
    res = CliRunner().invoke(app, ["verify", str(write()), "--out", str(tmp_path / "new"), "--chunk", "0"])
    assert res.exit_code == 2 and "--chunk must be >= 1" in res.output, res.output
    assert not (tmp_path / "new").exists()


def test_read_only_parent_and_immutable_set_name_out_before_the_sweep(write, tmp_path):
    parent = tmp_path / "locked"
    parent.mkdir()
    with immutable(parent):
        with pytest.raises(OutputError, match=r"--out .*locked/out: cannot (write|create a folder) in .*locked"):
            verify(write(), parent / "out", progress=never)
        res = CliRunner().invoke(app, ["verify", str(write()), "--out", str(parent / "out")])
        assert res.exit_code == 2 and "--out" in res.output, res.output
    out = tmp_path / "done"
    verify(write(), out)
    with immutable(out):
        with pytest.raises(OutputError, match=r"--out .*done(: the existing output set| exists and) cannot be replaced"):
            verify(write(), out, progress=never)


def test_search_on_a_box_of_one_point_evaluates_that_point(write, tmp_path):
    box = FAST.replace("[[-2.0, 2.0], [0.5, 2.5]]", "[[1.0, 1.0], [1.5, 1.5]]").replace(
        "[[-1.0, 1.0], [-2.0, 0.0]]", "[[0.0, 0.0], [0.0, 0.0]]").replace("starts = 48", "starts = 4").replace("t_final = 0.6", "t_final = 1.5")
    s = verify(write(box), tmp_path / "out", search=True)
    found = s["search"]
    assert found["evaluations"] == 1 and found["generations"] == 0 and "single point" in found["method"]
    assert found["q0"] == [1.0, 1.5] and found["dq0"] == [0.0, 0.0]
    r = simulate(TwoLinkArm.paper_true(), FCFSMC(), paper_reference(), q0=[1.0, 1.5], t_final=1.5, dt=5e-4,
                 integrator="rk4", settling_threshold=1e-2)
    assert found["settled"] and found["settling_time"] == pytest.approx(max(r.metrics.settling_time), abs=5e-4)


def test_a_full_disk_at_the_end_names_out_and_keeps_the_sweep_for_resume(write, tmp_path, monkeypatch):
    import errno

    import fxsmc.verify.command as command

    path, out = write(), tmp_path / "out"
    verify(path, tmp_path / "ref")
    real = command.write_outputs

    def full(folder, rows, summ):
        raise OSError(errno.ENOSPC, "No space left on device")

    monkeypatch.setattr(command, "write_outputs", full)
    with pytest.raises(ValueError, match=r"--out .*out: .*No space left on device.*the sweep is kept in .*--resume"):
        verify(path, out)
    assert not out.exists() and journal_path(out).exists()
    monkeypatch.setattr(command, "write_outputs", real)
    s = verify(path, out, resume=True, progress=None)
    assert s["run"]["resumed_chunks"] == s["run"]["chunks"] == 5
    assert (out / "runs.csv").read_bytes() == (tmp_path / "ref" / "runs.csv").read_bytes()
