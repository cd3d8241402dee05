"""A lost Dask worker loses nothing (issue 10, item 4; SPEC 3.1).

A real cluster on 127.0.0.1: ``dask scheduler`` and two ``dask worker`` processes (each a nanny
and its worker process, one thread), started from this venv's Python as the README says to start
them. ``dispersion run --backend dask --scheduler ...`` flies 12 chunks on it; while a chunk is in
flight on one worker, that worker is killed with its nanny (SIGKILL to its process group, as when
its machine goes down: with the nanny alive the worker would only restart). The scheduler flies
the lost chunks again on the other worker; the run must complete, report those chunks, leave no
marker or temporary file behind, and hold exactly the rockets (and the very bytes, part by part)
of a local ``--jobs 1`` run with the same seed.

Every process is started in a session of its own, waited for with a deadline, and killed by
process group in ``finally``; the test takes about 20-30 s on two cores.
"""

import json
import os
import re
import signal
import subprocess
import sys
import time
from pathlib import Path

import pandas as pd
import pytest

pytest.importorskip("distributed")

from dispersion import rundir  # noqa: E402

from conftest_post import frame, manifest  # noqa: E402

pytestmark = pytest.mark.dask

ROOT = Path(__file__).resolve().parents[1]
ARGS = ["-n", "120", "--chunk-size", "10", "--seed", "21", "--run-id", "lost", "--no-report"]
CHUNKS = 12
DEADLINE_S = 90  # the whole test, on a loaded machine; it takes about a third of that


def _spawn(args, log, cwd):
    """A process in a session (and process group) of its own, output to a log file."""
    with open(log, "w") as fh:
        return subprocess.Popen(args, cwd=cwd, stdout=fh, stderr=subprocess.STDOUT,
                                stdin=subprocess.DEVNULL, start_new_session=True)


def _kill_group(proc):
    try:
        os.killpg(proc.pid, signal.SIGKILL)
    except ProcessLookupError:
        pass
    try:
        proc.wait(timeout=10)
    except subprocess.TimeoutExpired:
        pass


def _group_alive(pgid):
    try:
        os.killpg(pgid, 0)
    except ProcessLookupError:
        return False
    except PermissionError:  # a zombie member: counts as gone
        return False
    return True


def _wait(what, cond, deadline, procs=()):
    while not cond():
        for p in procs:
            assert p.poll() is None, f"{p.args[:4]} ended (exit {p.returncode}) before {what}"
        assert time.monotonic() < deadline, f"timed out waiting for {what}"
        time.sleep(0.02)


def _markers(samples):
    """(chunk index, pid, mtime) of each attempt marker in ``samples``."""
    out = []
    for m in samples.glob(".attempt-*"):
        k, pid, _ = m.name[len(".attempt-"):].split("-", 2)
        try:
            out.append((int(k), int(pid), m.stat().st_mtime))
        except FileNotFoundError:  # removed by the run as we looked
            pass
    return out


@pytest.mark.slow
def test_a_worker_killed_mid_run_loses_no_chunk(tmp_path):
    deadline = time.monotonic() + DEADLINE_S
    py = sys.executable
    sched_file = tmp_path / "scheduler.json"
    procs = []
    try:
        scheduler = _spawn([py, "-m", "distributed.cli.dask_scheduler", "--host", "127.0.0.1",
                            "--port", "0", "--no-dashboard", "--scheduler-file", str(sched_file),
                            # its HTTP routes, served even without a dashboard: not on 8787,
                            # which another test (or engineer) may hold
                            "--dashboard-address", "127.0.0.1:0"],
                           tmp_path / "scheduler.log", tmp_path)
        procs.append(scheduler)
        _wait("the scheduler file", sched_file.is_file, deadline, [scheduler])
        _wait("the scheduler address", lambda: sched_file.stat().st_size > 0, deadline)
        address = json.loads(sched_file.read_text())["address"]
        assert address.startswith("tcp://127.0.0.1:")
        workers = []
        for i in range(2):
            # working directory elsewhere: the run must hand workers absolute paths
            (tmp_path / f"w{i}").mkdir()
            workers.append(_spawn([py, "-m", "distributed.cli.dask_worker", address,
                                   "--nworkers", "1", "--nthreads", "1", "--nanny",
                                   "--no-dashboard", "--memory-limit", "0",
                                   "--death-timeout", "30", "--name", f"w{i}",
                                   "--local-directory", str(tmp_path / f"w{i}")],
                                  tmp_path / f"worker{i}.log", tmp_path / f"w{i}"))
            procs.append(workers[-1])
        registered = re.compile(r"Registered to:")
        _wait("two workers", lambda: all(registered.search((tmp_path / f"worker{i}.log")
                                                           .read_text()) for i in range(2)),
              deadline, procs)

        out = tmp_path / "dask"
        run = _spawn([py, "-m", "dispersion", "run", *ARGS, "--out", str(out),
                      "--backend", "dask", "--scheduler", address],
                     tmp_path / "run.log", ROOT)
        procs.append(run)
        samples = out / "lost" / "samples"
        _wait("a first part", lambda: any(samples.glob("part-*.parquet")), deadline, procs)

        # a chunk in flight on a worker, started less than half a chunk's flight time ago
        def flight_time():
            try:
                return min(c["seconds"] for c in manifest(out / "lost")["chunks"]
                           if c["status"] == "done")
            except (ValueError, OSError):  # none recorded yet
                return None

        _wait("a first chunk recorded", lambda: flight_time() is not None, deadline, procs)
        young = flight_time() / 2

        def in_flight():
            now = time.time()
            for k, pid, mtime in _markers(samples):
                if now - mtime < young and not (samples / f"part-{k:05d}.parquet").exists():
                    try:
                        pgid = os.getpgid(pid)
                    except ProcessLookupError:
                        continue
                    for w in workers:
                        if w.pid == pgid:
                            return w, pid
            return None

        _wait("a chunk in flight", lambda: in_flight() is not None, deadline, procs)
        victim, victim_pid = in_flight() or (None, None)
        assert victim is not None
        done_before = {p.name for p in samples.glob("part-*.parquet")}
        os.killpg(victim.pid, signal.SIGKILL)  # the nanny and its worker: the worker is lost
        victim.wait(timeout=10)
        _wait("the worker's death", lambda: not _group_alive(victim.pid), deadline)
        # the chunks the dead worker had started and not finished when it was killed: they must
        # be flown again (by now the other worker may have done so: a nanny's reaping is slow)
        lost = {k for k, pid, _ in _markers(samples)
                if pid == victim_pid and f"part-{k:05d}.parquet" not in done_before}
        assert lost, "the victim finished its chunk just before it was killed: rerun the test"

        # the reference, on the core the dead worker left free
        ref_out = tmp_path / "local"
        ref = _spawn([py, "-m", "dispersion", "run", *ARGS, "--out", str(ref_out),
                      "--jobs", "1"], tmp_path / "ref.log", ROOT)
        procs.append(ref)

        run.wait(timeout=max(1.0, deadline - time.monotonic()))
        log = (tmp_path / "run.log").read_text()
        resumed = run.returncode != 0
        if resumed:  # the run may stop instead; then --resume must complete it identically
            assert run.returncode == 1, log
            again = subprocess.run([py, "-m", "dispersion", "run", "--resume", "--run-id", "lost",
                                    "--out", str(out), "--backend", "dask", "--scheduler",
                                    address, "--no-report"], cwd=ROOT, capture_output=True,
                                   text=True, timeout=max(1.0, deadline - time.monotonic()))
            assert again.returncode == 0, again.stderr
        ref.wait(timeout=max(1.0, deadline - time.monotonic()))
        assert ref.returncode == 0, (tmp_path / "ref.log").read_text()

        run_dir, ref_dir = out / "lost", ref_out / "lost"
        m, mref = manifest(run_dir), manifest(ref_dir)
        assert m["complete"] is True
        assert m["code_sha256"] == mref["code_sha256"], "the sources changed during the test"
        # the same rockets, and the same bytes part by part (same run id, so same metadata)
        pd.testing.assert_frame_equal(frame(ref_dir), frame(run_dir), check_exact=True)
        assert len(m["chunks"]) == CHUNKS
        assert [c["sha256"] for c in m["chunks"]] == [c["sha256"] for c in mref["chunks"]]
        assert rundir.verify_parts(run_dir) == []
        # no attempt marker and no temporary file of the killed attempt is left
        assert sorted(p.name for p in samples.iterdir()) == \
            [f"part-{k:05d}.parquet" for k in range(CHUNKS)]

        assert [c["attempts"] for c in mref["chunks"]] == [1] * CHUNKS
        assert mref["sessions"][-1]["retried_chunks"] == []
        if not resumed:
            retried = m["sessions"][-1]["retried_chunks"]
            assert lost <= set(retried), (lost, retried)
            assert retried == sorted(c["index"] for c in m["chunks"] if c["attempts"] > 1)
            assert all(c["attempts"] >= 1 for c in m["chunks"])
            many = len(retried) > 1
            note = (f"dispersion: note: chunk{'s' if many else ''} "
                    f"{', '.join(map(str, retried))} {'were' if many else 'was'} flown again "
                    f"after a worker was lost")
            assert note in log.splitlines(), log
            assert "Traceback" not in log, log
    finally:
        for p in reversed(procs):
            _kill_group(p)
    # nothing this test started is left running, nanny children included (a killed child of a
    # killed nanny is reaped by init, a moment later)
    end = time.monotonic() + 15
    while (leftover := [p.args[:4] for p in procs if _group_alive(p.pid)]) \
            and time.monotonic() < end:
        time.sleep(0.05)
    assert not leftover
