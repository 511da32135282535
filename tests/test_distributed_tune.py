"""fxsmc tune with many processes on one study: `--workers N` and `--join STUDY --storage URL`,
on a real PostgreSQL server (initdb into a temporary folder, started on a free 127.0.0.1 port
and stopped by the tests) and on Optuna's journal file; a worker killed with SIGKILL in the
middle of a trial; resume without repeated trials; one tune per --out."""

from __future__ import annotations

import datetime
import getpass
import glob
import json
import os
import shutil
import signal
import socket
import subprocess
import sys
import tempfile
import time
from pathlib import Path

import pytest

from fxsmc._io import OutputError
from fxsmc.tune import TuneError, tune
from fxsmc.tune.workers import join
from _fs import immutable
from test_tune import scenario, write  # the shortened Section 5 stand-in

optuna = pytest.importorskip("optuna")
FXSMC = str(Path(sys.executable).parent / "fxsmc")
STUDY = "fxsmc-tune-fcfsmc"
LIMIT = 300  # bound on every wait, seconds
FRESH = 0.15  # a trial takes 0.5-1 s quiet, more under load: younger than this, a kill lands inside it
COMPLETE, FAIL, RUNNING = (optuna.trial.TrialState.COMPLETE, optuna.trial.TrialState.FAIL,
                           optuna.trial.TrialState.RUNNING)


def free_port() -> int:
    with socket.socket() as s:
        s.bind(("127.0.0.1", 0))
        return s.getsockname()[1]


@pytest.fixture(scope="module")
def postgres():
    """A PostgreSQL server of its own: initdb into a temporary folder, `postgres` on a free
    localhost port (as the postgres user when the tests run as root: root cannot run it),
    stopped at the end. Yields a function making a fresh database and returning its URL."""
    psycopg2 = pytest.importorskip("psycopg2")
    bins = sorted(glob.glob("/usr/lib/postgresql/*/bin/initdb"))
    if not bins:
        pytest.skip("PostgreSQL is not installed (Debian: apt-get install postgresql)")
    bindir = Path(bins[-1]).parent
    root = Path(tempfile.mkdtemp(prefix="fxsmc-pg-"))
    as_user = ["runuser", "-u", "postgres", "--"] if os.geteuid() == 0 else []
    if as_user:
        shutil.chown(root, "postgres")
    user = "postgres" if as_user else getpass.getuser()
    data, port = root / "data", free_port()
    subprocess.run([*as_user, str(bindir / "initdb"), "-D", str(data), "-A", "trust", "-U", user, "--no-sync"],
                   check=True, capture_output=True, timeout=120)
    server = subprocess.Popen([*as_user, str(bindir / "postgres"), "-D", str(data), "-p", str(port), "-k", str(root),
                               "-c", "listen_addresses=127.0.0.1", "-c", "fsync=off"],
                              stdout=subprocess.DEVNULL, stderr=subprocess.DEVNULL, start_new_session=True)
    try:
        deadline = time.monotonic() + 60
        while True:
            try:
                psycopg2.connect(host="127.0.0.1", port=port, user=user, dbname="postgres").close()
                break
            except psycopg2.OperationalError:
                assert server.poll() is None and time.monotonic() < deadline, "postgres did not start"
                time.sleep(0.2)
        made = []

        def database() -> str:
            name = f"fxsmc{len(made)}"
            conn = psycopg2.connect(host="127.0.0.1", port=port, user=user, dbname="postgres")
            conn.autocommit = True
            conn.cursor().execute(f"CREATE DATABASE {name}")
            conn.close()
            made.append(name)
            return f"postgresql+psycopg2://{user}@127.0.0.1:{port}/{name}"

        yield database
    finally:
        os.killpg(server.pid, signal.SIGINT)  # fast shutdown
        try:
            server.wait(timeout=30)
        except subprocess.TimeoutExpired:
            os.killpg(server.pid, signal.SIGKILL)
            server.wait()
        shutil.rmtree(root, ignore_errors=True)


def storage_of(url: str):
    if url.endswith(".journal"):
        from optuna.storages.journal import JournalFileBackend

        return optuna.storages.JournalStorage(JournalFileBackend(url))
    return url


def trials_of(url: str):
    return optuna.load_study(study_name=STUDY, storage=storage_of(url)).get_trials()


def no_repeats(trials) -> bool:
    keys = [tuple(sorted(t.params.items())) for t in trials if t.state == COMPLETE]
    return len(keys) == len(set(keys))


def run(*args, timeout=LIMIT) -> subprocess.CompletedProcess:
    res = subprocess.run([FXSMC, "tune", *map(str, args)], capture_output=True, text=True, timeout=timeout)
    res.said = " ".join((res.stdout + res.stderr).split())
    return res


def test_workers_and_a_joining_process_share_one_postgres_study(postgres, tmp_path):
    url = postgres()
    path, out = write(tmp_path / "sc.toml", scenario(trials=8)), tmp_path / "out"
    report = tune(path, out, storage=url, workers=2)
    trials = trials_of(url)
    done = [t for t in trials if t.state == COMPLETE]
    assert report["trials"] == len(done) >= 8 and report["storage"] == url
    assert report["processes"]["workers"] == 2 and not report["processes"]["lost_workers"]
    assert len({t.user_attrs["worker"] for t in done}) == 2  # both processes ran trials
    res = run(path, "--join", STUDY, "--storage", url, "--trials", 3)  # another process, as from another machine
    assert res.returncode == 0, res.said
    assert f"joined {STUDY}" in res.said
    res = run(path, "--out", out, "--storage", url, "--resume", "--trials", 0)  # the outputs from the whole study
    assert res.returncode == 0, res.said
    after = json.loads((out / "tune.json").read_text())
    done = [t for t in trials_of(url) if t.state == COMPLETE]
    assert after["trials"] == len(done) >= len(trials) + 3
    assert no_repeats(done) and not [t for t in trials_of(url) if t.state == RUNNING]


def kill_mid_trial(proc, url, after: int) -> str:
    """SIGKILL the worker of a RUNNING trial once ``after`` trials are complete; the worker's
    name (``host:pid``). Only a trial that started less than FRESH seconds ago is a target: one
    that has run most of its second may complete between the read and the kill (seen under load),
    and the kill would then land between two trials."""
    deadline = time.monotonic() + LIMIT
    while time.monotonic() < deadline:
        assert proc.poll() is None, proc.communicate()
        try:
            trials = trials_of(url)
        except Exception:  # the study or its file is not there yet
            trials = []
        if sum(t.state == COMPLETE for t in trials) >= after:
            now = datetime.datetime.now()
            for t in trials:
                worker = t.user_attrs.get("worker")
                # mid-trial: its gains drawn (a kill between the trial's creation and its first
                # suggestion leaves no parameters to retry with), and well before its end
                if (t.state == RUNNING and t.params and worker and int(worker.split(":")[1]) != proc.pid
                        and t.datetime_start is not None and (now - t.datetime_start).total_seconds() < FRESH):
                    os.kill(int(worker.split(":")[1]), signal.SIGKILL)
                    return worker
        time.sleep(0.02)
    raise AssertionError("no running trial to kill")


@pytest.mark.parametrize("kind", ["postgres", "journal"])
def test_a_worker_killed_mid_trial_is_failed_retried_and_counted_once(kind, postgres, tmp_path):
    slow = scenario(trials=10)
    slow["simulation"]["dt"] = 1e-5  # 0.5-1 s a trial on a quiet machine (0.1-0.2 s at 5e-5): a kill lands inside one
    path, out = write(tmp_path / "sc.toml", slow), tmp_path / "out"
    url = postgres() if kind == "postgres" else str(out / "study.journal")  # the journal: the default with --workers 2
    extra = ["--storage", url] if kind == "postgres" else []
    proc = subprocess.Popen([FXSMC, "tune", str(path), "--out", str(out), "--workers", "2", "--heartbeat", "1",
                             *extra], stdout=subprocess.PIPE, stderr=subprocess.STDOUT, text=True)
    try:
        worker = kill_mid_trial(proc, url, after=2)
        text, _ = proc.communicate(timeout=LIMIT)
    finally:
        if proc.poll() is None:
            proc.kill()
            proc.wait()
    assert proc.returncode == 0, text
    trials = trials_of(url)
    by_number = {t.number: t for t in trials}
    # the trial the kill interrupted: the killed worker's last one
    killed = max(t.number for t in trials if t.user_attrs.get("worker") == worker)
    assert by_number[killed].state == FAIL  # failed (heartbeat or, on the journal, by the starting process)
    retry = [t for t in trials if t.system_attrs.get("failed_trial") == killed]
    assert len(retry) == 1 and retry[0].state == COMPLETE and retry[0].params == by_number[killed].params
    assert [t.number for t in trials if t.state == FAIL] == [killed] and not [t for t in trials if t.state == RUNNING]
    report = json.loads((out / "tune.json").read_text())
    done = [t for t in trials if t.state == COMPLETE]
    assert report["trials"] == len(done) >= 10 and no_repeats(done)
    assert len(report["processes"]["lost_workers"]) == 1


def test_resume_never_repeats_a_trial(tmp_path):
    path, out = write(tmp_path / "sc.toml", scenario(trials=6)), tmp_path / "out"
    tune(path, out)
    tune(path, out, resume=True, trials=6)
    trials = trials_of(f"sqlite:///{out / 'study.db'}")
    assert len(trials) == 12 and no_repeats(trials)


def test_a_second_tune_into_one_out_is_refused_naming_it(tmp_path):
    slow = scenario(trials=200)
    path, out = write(tmp_path / "sc.toml", slow), tmp_path / "out"
    first = subprocess.Popen([FXSMC, "tune", str(path), "--out", str(out)], stdout=subprocess.DEVNULL,
                             stderr=subprocess.DEVNULL)
    try:
        deadline = time.monotonic() + LIMIT
        while not (out / "study.db").exists():
            assert first.poll() is None and time.monotonic() < deadline
            time.sleep(0.05)
        for resume in (False, True):
            with pytest.raises(OutputError, match=r"--out .*out: another fxsmc tune \(pid \d+\) is running"):
                tune(path, out, resume=resume, trials=1)
    finally:
        first.kill()
        first.wait()
    tune(path, out, resume=True, trials=2)  # the lock died with its holder; the study goes on


def test_join_refuses_a_missing_study_and_another_scenario(tmp_path):
    path = write(tmp_path / "sc.toml", scenario(trials=2))
    url = str(tmp_path / "s.journal")
    with pytest.raises(TuneError, match=f"--join {STUDY}: --storage .*s.journal: no such study file"):
        join(path, STUDY, url, trials=1)
    assert not Path(url).exists()  # not created by the refused join
    tune(path, tmp_path / "out", storage=url)
    with pytest.raises(TuneError, match="--join fxsmc-tune-nftsmc: this scenario's studies are fxsmc-tune-fcfsmc"):
        join(path, "fxsmc-tune-nftsmc", url, trials=1)
    with pytest.raises(TuneError, match="--join fxsmc-tune-nftsmc: no such study in --storage"):
        join(path, "fxsmc-tune-nftsmc", url, trials=1, controllers=["nftsmc"])
    other = write(tmp_path / "other.toml", scenario(trials=2, seed=9))
    with pytest.raises(TuneError, match="made from another scenario"):
        join(other, STUDY, url, trials=1)
    with pytest.raises(TuneError, match="neither a database URL .* nor a journal file"):
        join(path, STUDY, str(tmp_path / "study.txt"), trials=1)
    res = run(path, "--join", STUDY)
    assert res.returncode == 2 and "needs --storage" in res.said


def test_read_only_parent_names_out_before_any_trial(tmp_path):
    path = write(tmp_path / "sc.toml", scenario(trials=2))
    parent = tmp_path / "locked"
    parent.mkdir()
    with immutable(parent):
        res = run(path, "--out", parent / "out")
    assert res.returncode == 2 and f"--out {parent / 'out'}" in res.said, res.said
