"""Operations (issue 9, items 1, 5, 6, 7; SPEC 3.1): what a nightly job needs to trust a run.

Input copies in ``inputs/``; which rocket and site are flown; disk full, SIGTERM, Ctrl-C under
Dask, a closed stdout and unexpected errors end in one line and a resumable run; part files are
hashed when written, and ``stats``, ``report``, ``check`` and ``--resume`` verify them.

Runs are tiny (tens of rockets of the embedded default, chunks of 20) and in-process through
``cli.main`` except where a signal or a closed pipe needs a real process.
"""

import hashlib
import json
import os
import re
import shutil
import signal
import socket
import subprocess
import sys
import time
from pathlib import Path

import pandas as pd
import pyarrow.parquet as pq
import pytest

from dispersion import cli, config, rundir, runner, stats

from conftest_post import frame, manifest, parts

ROOT = Path(__file__).resolve().parents[1]
DATA = Path(__file__).resolve().parent / "data"
ARGS = ["-n", "60", "--chunk-size", "20", "--seed", "11"]  # three chunks of 20 rockets


def error_lines(err):
    """stderr without the start-of-run lines naming the rocket, the site and the wind."""
    assert "Traceback" not in err, err
    return [ln for ln in err.strip().splitlines()
            if not re.match(r"dispersion: (rocket|site|wind): ", ln)]


@pytest.fixture(scope="module")
def ref(tmp_path_factory):
    """An uninterrupted run of ARGS: the reference every repaired run must equal."""
    out = tmp_path_factory.mktemp("ref")
    assert cli.main(["run", *ARGS, "--run-id", "ref", "--out", str(out), "--no-report"]) == 0
    return out / "ref"


@pytest.fixture
def copy_of(ref, tmp_path):
    """A fresh copy of the reference run, same run id, under tmp_path/copy/."""
    def make():
        dest = tmp_path / "copy" / "ref"
        shutil.copytree(ref, dest)
        return dest
    return make


def resume(run_dir, *extra):
    return cli.main(["run", "--resume", "--run-id", run_dir.name, "--out", str(run_dir.parent),
                     "--no-report", *extra])


# --------------------------------------------------------------------------------------------
# item 1: the run keeps a copy of every input file it read


def test_every_input_file_is_copied_and_the_copy_outlives_the_original(tmp_path, capsys):
    site = (ROOT / "sites" / "aksaray.toml").read_text()
    profile = (DATA / "wind" / "hisar-september.csv").resolve()
    site = re.sub(r'(?ms)^\[wind\]\n.*?(?=^\[wind\.turbulence\])',
                  f'[wind]\nmodel = "profile"\nprofile = "{profile.as_posix()}"\n\n', site)
    assert 'model = "profile"' in site
    (tmp_path / "site.toml").write_text(site)
    forecast = tmp_path / "forecast.csv"
    shutil.copyfile(profile, forecast)
    rocket = ROOT / "configs" / "calisto.toml"  # motor and two drag tables
    out = tmp_path / "runs"
    assert cli.main(["run", str(rocket), str(tmp_path / "site.toml"), "-n", "4",
                     "--chunk-size", "2", "--seed", "1", "--wind", str(forecast),
                     "--run-id", "in", "--out", str(out), "--no-report"]) == 0
    run = out / "in"
    entries = manifest(run)["inputs"]
    rocket_cfg = config.load_rocket(rocket)
    expected = {
        "rocket": rocket.resolve(), "site": (tmp_path / "site.toml").resolve(),
        "motor": rocket_cfg.motor.file, "drag_power_off": rocket_cfg.drag.power_off,
        "drag_power_on": rocket_cfg.drag.power_on, "wind_profile": profile,
        "wind_file": forecast.resolve(),
    }
    assert {e["role"]: Path(e["path"]) for e in entries} == expected
    for e in entries:
        copy = run / e["copy"]
        assert e["copy"] == f"inputs/{e['role']}-{Path(e['path']).name}"
        assert copy.read_bytes() == Path(e["path"]).read_bytes()
        assert e["sha256"] == hashlib.sha256(copy.read_bytes()).hexdigest()
    assert len({e["copy"] for e in entries}) == len(entries)
    assert sorted(p.name for p in (run / "inputs").iterdir()) == \
        sorted(Path(e["copy"]).name for e in entries)  # no temporary file left

    # the nightly forecast is overwritten the next day: last night's run still has it
    before = forecast.read_bytes()
    forecast.write_text("altitude_m,speed_mps,from_deg\n0,20,90\n5000,30,90\n")
    copy = run / "inputs" / "wind_file-forecast.csv"
    assert copy.read_bytes() == before != forecast.read_bytes()


def test_resume_keeps_the_copies_it_has(copy_of, ref, capsys):
    run = copy_of()
    copies = sorted((run / "inputs").iterdir())
    assert [p.name for p in copies] == ["motor-AeroTech_M1845NT.eng",
                                        "rocket-thesis-rocket.toml", "site-aksaray.toml"]
    stamps = {p.name: (p.stat().st_ino, p.stat().st_mtime_ns) for p in copies}
    (run / "samples" / "part-00002.parquet").unlink()
    assert resume(run) == 0
    assert {p.name: (p.stat().st_ino, p.stat().st_mtime_ns)
            for p in (run / "inputs").iterdir()} == stamps
    assert manifest(run)["inputs"] == manifest(ref)["inputs"]


# --------------------------------------------------------------------------------------------
# item 7: which rocket and site are flown, and whether they are the built-in defaults


def test_run_names_the_rocket_and_site_and_says_when_they_are_the_defaults(tmp_path, capsys,
                                                                            ref):
    err = capsys.readouterr().err  # (the ref fixture's run printed before this test)
    m = manifest(ref)
    assert m["rocket"]["default"] is True and m["site"]["default"] is True
    rocket = ROOT / "configs" / "thesis-rocket.toml"
    assert cli.main(["run", str(rocket), "-n", "2", "--chunk-size", "2", "--seed", "1",
                     "--run-id", "given", "--out", str(tmp_path), "--no-report"]) == 0
    err = capsys.readouterr().err
    assert f"dispersion: rocket: ITU 120 mm test rocket, {rocket.resolve()}\n" in err
    site = config.default_site_path().resolve()
    assert f"dispersion: site: Hisar Range, Aksaray, {site} (built-in default)\n" in err
    assert err.count("(built-in default)") == 1
    m = manifest(tmp_path / "given")
    assert m["rocket"]["default"] is False and m["site"]["default"] is True
    assert runner.describe_inputs(runner.load_inputs()) == [
        f"rocket: ITU 120 mm test rocket, {config.default_rocket_path().resolve()} "
        f"(built-in default)",
        f"site: Hisar Range, Aksaray, {site} (built-in default)"]


# --------------------------------------------------------------------------------------------
# item 5: disk full, SIGTERM, Ctrl-C under Dask, a closed stdout, unexpected errors


def test_disk_full_is_one_line_with_the_resume_command_and_the_run_resumes(tmp_path, capsys,
                                                                            monkeypatch, ref):
    real = rundir.write_part
    calls = []

    def full_disk(path, data):
        calls.append(path)
        if len(calls) == 2:  # the second chunk: half of it reaches the disk, then ENOSPC
            with open(path, "wb") as fh:
                fh.write(memoryview(data)[: len(data) // 2])
            raise OSError(28, os.strerror(28), str(path))
        real(path, data)

    monkeypatch.setattr(rundir, "write_part", full_disk)
    out = tmp_path / "runs"
    capsys.readouterr()
    assert cli.main(["run", *ARGS, "--run-id", "full", "--out", str(out), "--no-report"]) == 1
    lines = error_lines(capsys.readouterr().err)
    assert len(lines) == 1, lines
    line = lines[0]
    run = out / "full"
    assert line.startswith("dispersion: error: OSError: [Errno 28] No space left on device")
    assert str(run) in line
    assert f"`dispersion run --resume --run-id full --out {out}`" in line
    # the finished chunk stays, and nothing half-written is left
    assert [p.name for p in parts(run)] == ["part-00000.parquet"]
    assert sorted(p.name for p in (run / "samples").iterdir()) == ["part-00000.parquet"]
    assert [c["status"] for c in manifest(run)["chunks"]] == ["done", "pending", "pending"]

    monkeypatch.setattr(rundir, "write_part", real)
    assert resume(run) == 0
    pd.testing.assert_frame_equal(frame(run), frame(ref), check_exact=True)


def test_an_unexpected_error_is_one_line_and_debug_shows_the_traceback(tmp_path, capsys,
                                                                      monkeypatch):
    def broken(*args, **kwargs):
        raise RuntimeError("the integrator\nfell over")

    monkeypatch.setattr(runner, "draw_chunk", broken)
    assert cli.main(["run", *ARGS, "--run-id", "oops", "--out", str(tmp_path),
                     "--no-report"]) == 1
    lines = error_lines(capsys.readouterr().err)
    assert lines == [f"dispersion: error: RuntimeError: the integrator fell over; the run stopped "
                     f"and its finished chunks are kept in {tmp_path / 'oops'}: `dispersion run "
                     f"--resume --run-id oops --out {tmp_path}` completes the run"]
    monkeypatch.setattr(stats, "check", broken)
    assert cli.main(["check", str(tmp_path / "oops")]) == 1
    assert error_lines(capsys.readouterr().err) == [
        "dispersion: error: RuntimeError: the integrator fell over (unexpected; "
        "DISPERSION_DEBUG=1 shows the traceback)"]
    monkeypatch.setenv("DISPERSION_DEBUG", "1")
    with pytest.raises(RuntimeError, match="fell over"):
        cli.main(["check", str(tmp_path / "oops")])


def _start(args, **kwargs):
    return subprocess.Popen([sys.executable, "-m", "dispersion", *args], cwd=ROOT,
                            stdout=subprocess.PIPE, stderr=subprocess.PIPE, text=True, **kwargs)


def _wait_for_a_part(proc, run_dir, timeout=120):
    deadline = time.monotonic() + timeout
    while not parts(run_dir):
        assert proc.poll() is None, proc.communicate()
        assert time.monotonic() < deadline, "no part file in time"
        time.sleep(0.02)


@pytest.mark.slow
def test_sigterm_exits_143_with_the_resume_command_and_the_run_resumes(tmp_path):
    out = tmp_path / "runs"
    proc = _start(["run", "-n", "30", "--chunk-size", "5", "--seed", "4", "--run-id", "term",
                   "--out", str(out), "--no-report"])
    try:
        _wait_for_a_part(proc, out / "term")
        proc.send_signal(signal.SIGTERM)
        _, err = proc.communicate(timeout=60)
    finally:
        if proc.poll() is None:
            proc.kill()
    assert proc.returncode == 143, err
    assert error_lines(err) == [
        f"dispersion: terminated (SIGTERM); the finished chunks are kept in {out / 'term'}: "
        f"`dispersion run --resume --run-id term --out {out}` completes the run"]
    had = len(parts(out / "term"))
    assert 1 <= had < 6
    # resumed by a process of its own, as cron would (and with the code digest of the same sources)
    done = subprocess.run([sys.executable, "-m", "dispersion", "run", "--resume", "--run-id",
                           "term", "--out", str(out), "--no-report"], cwd=ROOT,
                          capture_output=True, text=True, timeout=300)
    assert done.returncode == 0, done.stderr
    assert len(parts(out / "term")) == 6 and manifest(out / "term")["complete"] is True


@pytest.fixture
def dask_default_port_taken():
    """Port 8787, distributed's default for a scheduler's HTTP server, held by someone else (a
    notebook's cluster, another run): a local cluster must not depend on it being free."""
    sock = socket.socket()
    try:
        sock.bind(("127.0.0.1", 8787))
        sock.listen()
    except OSError:  # already taken: the very case
        pass
    try:
        yield
    finally:
        sock.close()


@pytest.mark.dask
def test_a_local_dask_cluster_starts_without_a_word_when_port_8787_is_taken(
        dask_default_port_taken, recwarn, capfd):
    context, closer = runner.parallel(1, "dask", None)
    try:
        http = closer.cluster.scheduler.http_server
        assert http.port != 8787
        assert http.address == "127.0.0.1"  # the loopback only, as the scheduler itself
    finally:
        closer.close()
    assert [str(w.message) for w in recwarn] == []
    assert capfd.readouterr().err == ""


@pytest.mark.slow
@pytest.mark.dask
def test_ctrl_c_under_dask_prints_the_message_alone(tmp_path, dask_default_port_taken):
    out = tmp_path / "runs"
    # Ctrl-C on a terminal signals the whole process group: the workers get SIGINT too
    proc = _start(["run", "-n", "400", "--chunk-size", "20", "--jobs", "2", "--backend", "dask",
                   "--seed", "4", "--run-id", "dk", "--out", str(out), "--no-report"],
                  start_new_session=True,
                  preexec_fn=lambda: signal.signal(signal.SIGINT, signal.SIG_DFL))
    try:
        _wait_for_a_part(proc, out / "dk")
        os.killpg(proc.pid, signal.SIGINT)
        _, err = proc.communicate(timeout=90)
    finally:
        if proc.poll() is None:
            os.killpg(proc.pid, signal.SIGKILL)
    assert proc.returncode == 130, err
    assert len(err.strip().splitlines()) <= 3, err  # rocket, site, and the one message
    assert error_lines(err) == [
        f"dispersion: interrupted; the finished chunks are kept in {out / 'dk'}: "
        f"`dispersion run --resume --run-id dk --out {out}` completes the run"]


@pytest.mark.parametrize("command", [["stats", "{run}", "--json"], ["check", "{run}"],
                                     ["fly"]], ids=["stats --json", "check", "fly"])
def test_a_closed_stdout_is_exit_141_without_a_traceback(ref, command):
    read, write = os.pipe()
    os.close(read)  # `| head -1` that has already exited: every write fails with EPIPE
    try:
        done = subprocess.run([sys.executable, "-m", "dispersion",
                               *[a.format(run=ref) for a in command]], cwd=ROOT, stdout=write,
                              stderr=subprocess.PIPE, text=True, timeout=120)
    finally:
        os.close(write)
    assert done.returncode == 141, done.stderr
    # fly names its inputs on stderr (which is open); nothing else, no traceback
    assert [line for line in done.stderr.splitlines()
            if not line.startswith(("dispersion: rocket:", "dispersion: site:"))] == []


def test_stats_json_into_head_ends_quietly(ref):
    done = subprocess.run(["bash", "-c", f"set -o pipefail; {sys.executable} -m dispersion "
                           f"stats {ref} --json | head -1"], cwd=ROOT, capture_output=True,
                          text=True, timeout=120)
    assert done.stdout == "{\n"
    assert "Traceback" not in done.stderr and "BrokenPipe" not in done.stderr
    assert done.returncode in (0, 141)  # 0 when the output fitted in the pipe before head left


# --------------------------------------------------------------------------------------------
# item 5 (corrupted part) and item 6 (check verifies): hashes recorded, parts verified


def test_each_part_is_recorded_with_its_hash_and_rows(ref):
    chunks = manifest(ref)["chunks"]
    assert [c["rows"] for c in chunks] == [20, 20, 20]
    for c, path in zip(chunks, parts(ref)):
        assert c["file"] == path.name and c["status"] == "done"
        assert c["sha256"] == hashlib.sha256(path.read_bytes()).hexdigest()
        assert pq.ParquetFile(path).metadata.num_rows == c["rows"]
    assert rundir.verify_parts(ref) == []


def test_a_deleted_part_is_no_go_naming_it(copy_of, capsys):
    run = copy_of()
    assert cli.main(["check", str(run), "--max-outside", "0.5"]) == 0  # go while intact
    capsys.readouterr()
    (run / "samples" / "part-00001.parquet").unlink()
    assert cli.main(["check", str(run), "--max-outside", "0.5"]) == 3
    out = capsys.readouterr().out
    assert f"NO-GO the samples do not match the manifest: {run}/samples/part-00001.parquet: " \
           f"missing" in out
    assert f"`dispersion run --resume --run-id ref --out {run.parent}`" in out
    assert "GO:" not in out


@pytest.mark.parametrize("damage", ["overwrite", "truncate"])
def test_a_corrupted_part_is_refused_and_resume_flies_it_again(copy_of, ref, capsys, damage):
    run = copy_of()
    part = run / "samples" / "part-00001.parquet"
    data = bytearray(part.read_bytes())
    if damage == "overwrite":
        mid = len(data) // 2
        data[mid:mid + 64] = bytes(64)
    else:
        data = data[: len(data) // 3]
    part.write_bytes(bytes(data))
    capsys.readouterr()

    for command in ("stats", "report"):
        assert cli.main([command, str(run)]) == 2
        lines = error_lines(capsys.readouterr().err)
        assert len(lines) == 1 and lines[0].startswith(f"dispersion: error: {part}: ")
        assert f"`dispersion run --resume --run-id ref --out {run.parent}`" in lines[0]
    assert not (run / "report.html").exists()
    assert cli.main(["check", str(run), "--max-outside", "0.5"]) == 3
    out = capsys.readouterr().out
    assert f"{part}: its bytes changed since it was written" in out

    assert resume(run) == 0
    assert f"dispersion: note: {part}: its bytes changed" in capsys.readouterr().err
    pd.testing.assert_frame_equal(frame(run), frame(ref), check_exact=True)
    assert part.read_bytes() == (ref / "samples" / part.name).read_bytes()  # the same bytes
    assert cli.main(["check", str(run), "--max-outside", "0.5"]) == 0


def test_an_extra_part_or_wrong_rows_are_found_and_old_runs_without_hashes_pass(copy_of,
                                                                             capsys):
    run = copy_of()
    m = manifest(run)
    for c in m["chunks"]:  # a run written before hashes were recorded
        del c["sha256"]
    (run / "manifest.json").write_text(json.dumps(m))
    assert rundir.verify_parts(run) == []
    assert cli.main(["check", str(run), "--max-outside", "0.5"]) == 0
    capsys.readouterr()

    stray = run / "samples" / "part-00007.parquet"
    shutil.copyfile(run / "samples" / "part-00000.parquet", stray)
    assert rundir.verify_parts(run) == [(stray, "not a part of this run (no chunk of the "
                                               "manifest)")]
    assert cli.main(["stats", str(run)]) == 2
    assert f"move the stray part out of {run / 'samples'}" in capsys.readouterr().err
    stray.unlink()

    part = run / "samples" / "part-00002.parquet"
    pq.write_table(pq.read_table(part).slice(0, 5), part)
    assert rundir.verify_parts(run) == [(part, "5 rows, the manifest has 20")]
    assert cli.main(["check", str(run), "--max-outside", "0.5"]) == 3
    assert "5 rows, the manifest has 20" in capsys.readouterr().out


def test_stats_on_an_unreadable_part_without_a_hash_is_one_line(copy_of, capsys):
    """Without a recorded hash only the footer is checked up front; a body that does not decode
    is still reported as one line naming the file, not a pyarrow traceback."""
    run = copy_of()
    m = manifest(run)
    for c in m["chunks"]:
        del c["sha256"]
    (run / "manifest.json").write_text(json.dumps(m))
    part = run / "samples" / "part-00001.parquet"
    data = bytearray(part.read_bytes())
    footer = int.from_bytes(data[-8:-4], "little") + 8  # metadata, its length and "PAR1"
    pages = len(data) - footer
    data[4:pages] = bytes(pages - 4)  # the column chunks zeroed, the footer intact
    part.write_bytes(bytes(data))
    assert rundir.verify_parts(run) == []  # the footer still reads
    assert cli.main(["stats", str(run)]) == 2
    lines = error_lines(capsys.readouterr().err)
    assert len(lines) == 1 and lines[0].startswith(f"dispersion: error: {part}: unreadable Parquet")
    assert resume(run) == 0  # resume decodes parts it has no hash for, and flies this one again
    assert f"{part}: unreadable Parquet" in capsys.readouterr().err


# --------------------------------------------------------------------------------------------
# the wall time line says what it measures


def test_wall_time_line_separates_flying_from_the_rest():
    line = cli._wall_time_line(6.04, {"rockets": 5000, "flight_wall_time_s": 4.4},
                               resumed=False, report=True)
    assert line == ("wall time 6.0 s in all (4.4 s flying 5,000 rockets, 1,136 rockets/s; the rest "
                    "is start-up, loading the inputs, the nominal flight, the statistics and the "
                    "report)")
    line = cli._wall_time_line(1.0, {"rockets": 0, "flight_wall_time_s": 0.0}, resumed=True,
                               report=False)
    assert line == ("wall time 1.0 s in all (no rockets left to fly; start-up, loading the inputs "
                    "and the "
                    "statistics)")
