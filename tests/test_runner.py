"""Monte Carlo runs (dispersion.runner through ``dispersion run``): reproducibility across workers
and backends, kill and resume, the manifest, Parquet columns and metadata (SPEC 3.1, 3.4).

Runs are small (tens of rockets, chunks of 30-50) and live under tmp_path. ``-m "not dask"``
deselects the Dask test (it starts a LocalCluster: a few seconds).
"""

import datetime as dt
import json
import multiprocessing
import os
import re
import shutil
import signal
import subprocess
import sys
import time
from pathlib import Path

import numpy as np
import pandas as pd
import pyarrow.dataset as ds
import pyarrow.parquet as pq
import pytest

from dispersion import __version__, cli, config, rundir, runner

from conftest_post import frame, manifest, parts

ROOT = Path(__file__).resolve().parents[1]

# SPEC 3.4 sample columns (copied here: /work/shared is not there in CI).
SCENARIOS = ("main", "drogue", "ballistic")
OUTPUT_COLUMNS = [
    "rail_exit_time_s", "rail_exit_speed_mps", "burnout_time_s", "burnout_altitude_m",
    "max_speed_mps", "max_mach", "max_accel_mps2", "max_q_pa", "apogee_time_s",
    "apogee_altitude_m", "apogee_east_m", "apogee_north_m",
    "rail_exit_stability_cal", "min_stability_cal", "max_angle_of_attack_deg",
    "burnout_roll_rate_rad_s", "max_roll_rate_rad_s",  # issue 19
    "main_deploy_time_s", "main_deploy_east_m", "main_deploy_north_m",
] + [f"landing_{s}_{q}" for s in SCENARIOS
     for q in ("time_s", "east_m", "north_m", "lat_deg", "lon_deg", "speed_mps")]
# the perturbed inputs of configs/thesis-rocket.toml and sites/aksaray.toml, by uncertainty name
THESIS_AKSARAY_INPUTS = [
    "thrust_scale", "burn_time_scale", "cd_scale", "dry_mass_kg", "drogue_cds_m2",
    "main_cds_m2", "drogue_delay_s", "main_deploy_altitude_m", "thrust_misalignment_deg",
    "thrust_misalignment_azimuth_deg",  # implicit: the file gives no direction
    "rail_elevation_deg", "rail_azimuth_deg", "wind_speed_scale", "wind_from_offset_deg",
]
STATUSES = {"ok", "no_liftoff", "nonfinite", "max_time", "invalid_input", "not_flown"}


def run_cli(out, *args):
    """``dispersion run`` in-process; returns the run directory."""
    code = cli.main(["run", *map(str, args), "--out", str(out), "--no-report"])
    assert code == 0
    run_id = args[list(args).index("--run-id") + 1]
    return Path(out) / run_id


BASE = ("-n", 100, "--chunk-size", 40, "--seed", 7)  # three chunks: 40, 40 and 20 rockets


@pytest.fixture(scope="module")
def runs(tmp_path_factory):
    return tmp_path_factory.mktemp("runs")


@pytest.fixture(scope="module")
def base(runs):
    return run_cli(runs, *BASE, "--jobs", 1, "--run-id", "base")


def test_chunks_and_sample_ids(base):
    names = [p.name for p in parts(base)]
    assert names == ["part-00000.parquet", "part-00001.parquet", "part-00002.parquet"]
    assert [pq.ParquetFile(p).metadata.num_rows for p in parts(base)] == [40, 40, 20]
    df = frame(base)
    assert df["sample_id"].tolist() == list(range(100))
    m = manifest(base)
    assert m["complete"] is True
    assert [c["status"] for c in m["chunks"]] == ["done"] * 3
    assert sum(sum(c["status_counts"].values()) for c in m["chunks"]) == 100


def test_two_workers_give_identical_content_and_another_seed_does_not(runs, base):
    par = run_cli(runs, *BASE, "--jobs", 2, "--run-id", "par")
    pd.testing.assert_frame_equal(frame(base), frame(par), check_exact=True)
    other = frame(run_cli(runs, "-n", 40, "--chunk-size", 40, "--seed", 8, "--run-id", "seed8"))
    first = frame(base).iloc[:40]
    for name in THESIS_AKSARAY_INPUTS + ["apogee_altitude_m", "landing_main_east_m"]:
        assert not np.any(first[name].to_numpy() == other[name].to_numpy()), name


def test_a_chunk_is_its_draw_from_the_kth_child_seed(base):
    """What a worker writes for chunk k is draw_chunk(entropy, k): the seed and k fix it."""
    inputs = runner.load_inputs()
    params, turbulence = runner.draw_chunk(inputs, 7, 1, 40, "random")
    again, _ = runner.draw_chunk(inputs, 7, 1, 40, "random")
    other, _ = runner.draw_chunk(inputs, 7, 2, 40, "random")
    written = frame(base).iloc[40:80]
    assert turbulence is not None  # Aksaray has [wind.turbulence]
    for name in THESIS_AKSARAY_INPUTS:
        np.testing.assert_array_equal(written[name].to_numpy(), params[name])
        np.testing.assert_array_equal(again[name], params[name])
        assert not np.any(other[name] == params[name]), name


@pytest.mark.slow
@pytest.mark.dask
def test_dask_backend_gives_identical_content_and_shuts_its_cluster_down(runs, base):
    before = {p.pid for p in multiprocessing.active_children()}
    dk = run_cli(runs, *BASE, "--jobs", 2, "--backend", "dask", "--run-id", "dask")
    pd.testing.assert_frame_equal(frame(base), frame(dk), check_exact=True)
    # the LocalCluster the runner started is closed with its workers, not left running
    deadline = time.monotonic() + 10
    while time.monotonic() < deadline:
        left = [p.name for p in multiprocessing.active_children() if p.pid not in before]
        if not left:
            break
        time.sleep(0.1)
    assert not left


def test_parquet_columns_types_and_metadata(base):
    table = pq.ParquetDataset(base / "samples").read()
    landing_status = [f"landing_{s}_status" for s in SCENARIOS]
    expected = (["sample_id", "status"] + landing_status + THESIS_AKSARAY_INPUTS
                + OUTPUT_COLUMNS)
    assert sorted(table.column_names) == sorted(expected)
    assert len(table.column_names) == len(expected)
    schema = table.schema
    assert str(schema.field("sample_id").type) == "int64"
    for name in ["status"] + landing_status:
        assert str(schema.field(name).type) in ("string", "large_string"), name
        assert set(table.column(name).to_pylist()) <= STATUSES, name
    for name in THESIS_AKSARAY_INPUTS + OUTPUT_COLUMNS:
        assert str(schema.field(name).type) == "double", name
    for part in parts(base):
        meta = pq.read_schema(part).metadata
        assert meta[b"dispersion.run_id"] == b"base"
        assert meta[b"dispersion.version"] == __version__.encode()
        units = json.loads(meta[b"dispersion.units"])
        assert set(units) == set(expected)
        for name, unit in units.items():
            suffix = "rad/s" if name.endswith("_rad_s") else name.rsplit("_", 1)[-1]
            if suffix in ("m", "s", "kg", "deg", "mps", "mps2", "pa", "m2", "cal", "rad/s"):
                assert unit == suffix, (name, unit)
            else:  # sample_id, status, the scales, max_mach
                assert unit == "1", (name, unit)


def test_manifest_is_enough_to_reproduce_the_run(runs):
    fresh = run_cli(runs, "-n", 60, "--chunk-size", 30, "--sampler", "lhs", "--run-id", "fresh")
    m = manifest(fresh)
    assert m["run_id"] == "fresh"
    assert m["version"] == __version__
    assert isinstance(m["seed_entropy"], int) and m["seed_entropy"] > 0
    assert (m["sampler"], m["samples"], m["chunk_size"]) == ("lhs", 60, 30)
    assert m["rocket"]["sha256"] == config.digest(config.load_rocket(config.default_rocket_path()))
    assert m["site"]["sha256"] == config.digest(config.load_site(config.default_site_path()))
    assert m["rocket"]["config"]["name"] and m["site"]["config"]["name"]
    assert dt.datetime.fromisoformat(m["created"]).tzinfo is not None
    assert m["complete"] is True and m["wall_time_s"] > 0
    assert [c["status"] for c in m["chunks"]] == ["done", "done"]
    again = run_cli(runs, "-n", m["samples"], "--chunk-size", m["chunk_size"], "--sampler",
                    m["sampler"], "--seed", m["seed_entropy"], "--run-id", "replay")
    pd.testing.assert_frame_equal(frame(fresh), frame(again), check_exact=True)


def _stamp(paths):
    return {p.name: (p.stat().st_ino, p.stat().st_mtime_ns) for p in paths}


@pytest.mark.parametrize("files, flags, message", [
    ([], {"--seed": 8}, "seed"),
    ([], {"-n": 120}, "number of rockets"),
    ([], {"--chunk-size": 50}, "chunk size"),
    ([], {"--sampler": "sobol"}, "sampler"),
    (["configs/calisto.toml"], {}, "rocket config"),
    (["configs/thesis-rocket.toml", "sites/spaceport-america.toml"], {}, "site config"),
], ids=["seed", "n", "chunk-size", "sampler", "rocket", "site"])
def test_resume_refuses_a_different_seed_or_config(base, capsys, files, flags, message):
    flags = {**dict(zip(BASE[::2], BASE[1::2])), **flags}
    args = [str(ROOT / f) for f in files] + [str(x) for kv in flags.items() for x in kv]
    before_manifest = (base / "manifest.json").read_bytes()
    before_parts = _stamp(parts(base))
    capsys.readouterr()
    code = cli.main(["run", *args, "--out", str(base.parent), "--run-id", "base", "--resume",
                     "--no-report"])
    err = capsys.readouterr().err
    assert code == 2
    assert len(err.strip().splitlines()) == 1 and "Traceback" not in err
    assert "cannot resume" in err and message in err and "manifest.json" in err
    assert (base / "manifest.json").read_bytes() == before_manifest
    assert _stamp(parts(base)) == before_parts


@pytest.mark.slow
def test_sigkill_midway_leaves_readable_parts_and_resume_completes_the_run(tmp_path):
    out = tmp_path / "runs"
    args = ["-n", "600", "--chunk-size", "50", "--jobs", "1", "--no-report", "--out", str(out)]
    cmd = [sys.executable, "-m", "dispersion", "run", *args]
    # the uninterrupted reference flies alongside the run to be killed
    ref = subprocess.Popen(cmd + ["--seed", "21", "--run-id", "ref"],
                           stdout=subprocess.DEVNULL, stderr=subprocess.PIPE)
    victim = subprocess.Popen(cmd + ["--seed", "21", "--run-id", "killed"],
                              stdout=subprocess.DEVNULL, stderr=subprocess.DEVNULL)
    killed = out / "killed"
    try:
        deadline = time.monotonic() + 120
        while len(parts(killed)) < 2:
            assert victim.poll() is None, "the run ended before it could be killed"
            assert time.monotonic() < deadline, "no part files after 120 s"
            time.sleep(0.01)
        victim.send_signal(signal.SIGKILL)
        victim.wait(timeout=30)
    finally:
        if victim.poll() is None:
            victim.kill()
    assert victim.returncode == -signal.SIGKILL
    had = parts(killed)
    assert 2 <= len(had) < 12, "killed midway"

    # what a killed run leaves: complete parts only, as far as pyarrow and pandas can see
    samples = killed / "samples"
    visible = [p for p in samples.iterdir() if not p.name.startswith((".", "_"))]
    assert sorted(visible) == had
    assert all(re.fullmatch(r"part-\d{5}\.parquet", p.name) for p in visible)
    assert sorted(Path(f).name for f in ds.dataset(samples, format="parquet").files) == \
        [p.name for p in had]
    partial = pd.read_parquet(samples)
    assert len(partial) == 50 * len(had)
    for p in had:
        assert pq.ParquetFile(p).metadata.num_rows == 50
    m = manifest(killed)  # atomic rewrites: still valid JSON
    assert m["complete"] is False

    stamps = _stamp(had)
    code = cli.main(["run", *args, "--run-id", "killed", "--resume"])  # seed from the manifest
    assert code == 0
    assert ref.wait(timeout=180) == 0, ref.stderr.read().decode()
    ref.stderr.close()
    assert len(parts(killed)) == 12
    assert not list(samples.glob(".*")) and not list(samples.glob("_*"))
    assert _stamp(had) == stamps, "a part the killed run had finished was written again"
    pd.testing.assert_frame_equal(frame(killed), frame(out / "ref"), check_exact=True)
    m = manifest(killed)
    assert m["complete"] is True and all(c["status"] == "done" for c in m["chunks"])
    assert m["seed_entropy"] == 21


def _no_uncertainty_pair(tmp_path):
    """configs/thesis-rocket.toml and sites/aksaray.toml without any [uncertainty] or turbulence."""
    rocket = (ROOT / "configs" / "thesis-rocket.toml").read_text()
    motor = (ROOT / "dispersion" / "data" / "motors" / "AeroTech_M1845NT.eng").resolve()
    rocket = re.sub(r'(?m)^file = ".*"', f'file = "{motor.as_posix()}"', rocket)
    site = (ROOT / "sites" / "aksaray.toml").read_text()

    def drop(text, table):
        return re.sub(rf"(?ms)^\[{re.escape(table)}\][^\n]*\n.*?(?=^\[|\Z)", "", text)

    rocket = drop(rocket, "uncertainty")
    site = drop(drop(site, "uncertainty"), "wind.turbulence")
    assert "[uncertainty]" not in rocket + site and "turbulence" not in site
    assert "[range]" in site and "[recovery.main]" in rocket
    (tmp_path / "rocket.toml").write_text(rocket)
    (tmp_path / "site.toml").write_text(site)
    return tmp_path / "rocket.toml", tmp_path / "site.toml"


def test_no_uncertainty_gives_identical_rows_and_zero_size_ellipses(tmp_path):
    rocket, site = _no_uncertainty_pair(tmp_path)
    run = run_cli(tmp_path / "runs", rocket, site, "-n", 60, "--chunk-size", 30, "--seed", 1,
                  "--run-id", "still")
    df = frame(run)
    landing_status = [f"landing_{s}_status" for s in SCENARIOS]
    assert list(df.columns) == ["sample_id", "status"] + landing_status + OUTPUT_COLUMNS
    for name in ["status"] + landing_status:
        assert (df[name] == "ok").all(), name
    for name in OUTPUT_COLUMNS:
        assert df[name].nunique(dropna=False) == 1, name
    nominal = manifest(run)["nominal"]
    assert df["apogee_altitude_m"].iloc[0] == nominal["apogee_altitude_m"]
    s = json.loads((run / "summary.json").read_text())
    assert s["samples"] == 60 and s["status_counts"] == {"ok": 60}
    assert s["apogee_altitude_m"]["std"] == 0.0
    for scen in SCENARIOS:
        blk = s["landing"][scen]
        assert len(blk["ellipses"]) == 4
        for e in blk["ellipses"] + [blk["three_sigma"]]:
            assert e["semi_major_m"] == 0.0 and e["semi_minor_m"] == 0.0, (scen, e)
        # the centre is a streamed mean of 60 equal values: equal to within rounding
        assert blk["ellipses"][0]["center_east_m"] == \
            pytest.approx(df[f"landing_{scen}_east_m"].iloc[0], rel=1e-12)
        assert blk["outside_range"]["count"] == 0


def test_workers_get_an_absolute_run_directory(tmp_path, monkeypatch):
    """A worker of a remote Dask cluster has its own working directory: a relative --out must
    reach it resolved, or parts land (or fail to land) under the worker's directory."""
    seen = []
    real = runner.run_chunks

    def spy(inputs, run_dir, *args):
        seen.append(run_dir)
        return real(inputs, run_dir, *args)

    monkeypatch.setattr(runner, "run_chunks", spy)
    monkeypatch.chdir(tmp_path)
    assert cli.main(["run", "-n", "1", "--chunk-size", "1", "--seed", "1", "--out", "rel",
                     "--run-id", "x", "--no-report"]) == 0
    assert seen == [str((tmp_path / "rel" / "x").resolve())]
    assert len(parts(tmp_path / "rel" / "x")) == 1


@pytest.mark.slow
def test_resume_takes_files_size_chunks_and_sampler_from_the_manifest(tmp_path, root):
    rocket, site = root / "configs" / "calisto.toml", root / "sites" / "spaceport-america.toml"
    args = (rocket, site, "-n", 30, "--chunk-size", 10, "--sampler", "lhs", "--seed", 5)
    whole = run_cli(tmp_path, *args, "--run-id", "whole")
    cut = run_cli(tmp_path, *args, "--run-id", "cut")
    (cut / "samples" / "part-00001.parquet").unlink()
    # nothing but --resume and the run id: the rest comes from the manifest
    assert cli.main(["run", "--resume", "--run-id", "cut", "--out", str(tmp_path),
                     "--no-report"]) == 0
    pd.testing.assert_frame_equal(frame(whole), frame(cut), check_exact=True)


def _copy_of_base(base, tmp_path):
    """A copy of the module's base run (same run id) under tmp_path, to change and resume."""
    return Path(shutil.copytree(base, tmp_path / base.name))


def test_resume_refuses_a_run_started_by_other_code(base, tmp_path):
    run = _copy_of_base(base, tmp_path)
    m = manifest(run)
    assert m["code_sha256"] == runner.code_digest()
    m["code_sha256"] = "0" * 64
    (run / "manifest.json").write_text(json.dumps(m))
    (run / "samples" / "part-00001.parquet").unlink()
    code = cli.main(["run", "--resume", "--run-id", "base", "--out", str(tmp_path),
                     "--no-report"])
    assert code == 2
    assert not (run / "samples" / "part-00001.parquet").exists()


# The package as this test process imported it: an editable install points at the checkout.
PACKAGE = Path(runner.__file__).resolve().parent
# Run in a fresh interpreter whose PYTHONPATH holds a copy of the package: which `dispersion`
# it imported, and that copy's code digest.
WHICH = ("import dispersion; from dispersion import runner; "
         "print(dispersion.__file__); print(runner.code_digest())")


def _copy_package(dest):
    """A byte-identical copy of the package at ``dest/dispersion`` (no byte-code caches)."""
    shutil.copytree(PACKAGE, dest / "dispersion", ignore=shutil.ignore_patterns("__pycache__"))
    return dest / "dispersion"


def _env_with(copy):
    """The environment of a subprocess that must import ``copy`` instead of the checkout.

    A PYTHONPATH entry is searched before the editable install's finder (which setuptools
    appends to the end of ``sys.meta_path``). The subprocess must also run in a directory with
    no ``dispersion`` in it, because ``-m`` and ``-c`` put the working directory first on
    ``sys.path``; the callers use the copy's grandparent, and check ``dispersion.__file__``.
    """
    return {**os.environ, "PYTHONPATH": str(copy.parent), "PYTHONDONTWRITEBYTECODE": "1"}


def _digest_of(copy):
    done = subprocess.run([sys.executable, "-c", WHICH], env=_env_with(copy),
                          cwd=copy.parent.parent, capture_output=True, text=True, timeout=120)
    assert done.returncode == 0, done.stderr
    file, digest = done.stdout.split()
    assert Path(file).resolve() == (copy / "__init__.py").resolve(), "imported the wrong package"
    return digest


def _flip_one_byte(path, marker):
    """Change the case of the first letter of ``marker`` in ``path``: same name, same length,
    same behaviour (the byte is in a docstring or comment), one byte different."""
    data = bytearray(path.read_bytes())
    i = data.index(marker)
    data[i] ^= 0x20
    path.write_bytes(bytes(data))
    return i


def test_code_digest_follows_the_bytes_of_every_source_file(tmp_path):
    """A digest of the file names alone, or of the top-level files alone, would pass the
    resume check after a real code change; this one sees one byte anywhere under the package."""
    original = runner.code_digest()
    copy = _copy_package(tmp_path / "copy")
    assert _digest_of(copy) == original  # a copy elsewhere is the same code
    _flip_one_byte(copy / "geo.py", b"WGS84 geodetic")
    flipped = _digest_of(copy)
    assert flipped != original
    # a module in a subpackage (as in dispersion/flight/) counts as well
    sub = copy / "sub"
    sub.mkdir()
    (sub / "__init__.py").write_text("")
    (sub / "x.py").write_text('"""A dummy module of a subpackage."""\n\nSTEP_S = 0.01\n')
    with_sub = _digest_of(copy)
    assert with_sub != flipped
    _flip_one_byte(sub / "x.py", b"dummy")
    assert _digest_of(copy) not in (with_sub, flipped, original)


@pytest.mark.slow
def test_resume_refuses_a_run_when_one_byte_of_the_code_changed(tmp_path):
    """A run started by this code and resumed by a copy differing in one byte of one file is
    refused (exit 2, one line, nothing written); resumed by an identical copy it completes."""
    run = run_cli(tmp_path / "runs", "-n", 8, "--chunk-size", 4, "--seed", 1, "--run-id", "r")
    # what a run killed in its second chunk leaves: one part file, that chunk pending
    (run / "samples" / "part-00001.parquet").unlink()
    m = manifest(run)
    m["chunks"][1]["status"] = "pending"
    m["complete"] = False
    (run / "manifest.json").write_text(json.dumps(m))
    before = (run / "manifest.json").read_bytes(), _stamp(parts(run))
    same = _copy_package(tmp_path / "same")
    changed = _copy_package(tmp_path / "changed")
    _flip_one_byte(changed / "geo.py", b"WGS84 geodetic")
    changed_digest = _digest_of(changed)
    assert changed_digest != m["code_sha256"] == runner.code_digest()

    def resume(copy):
        cmd = [sys.executable, "-m", "dispersion", "run", "--resume", "--run-id", "r",
               "--out", str(tmp_path / "runs"), "--no-report"]
        return subprocess.run(cmd, env=_env_with(copy), cwd=copy.parent.parent,
                              capture_output=True, text=True, timeout=120)

    done = resume(changed)
    assert done.returncode == 2, done.stderr
    lines = done.stderr.strip().splitlines()
    assert len(lines) == 1 and "Traceback" not in done.stderr
    assert "cannot resume" in lines[0] and "dispersion code" in lines[0]
    assert changed_digest in lines[0]  # the digest the refusing process computed: the copy's
    assert ((run / "manifest.json").read_bytes(), _stamp(parts(run))) == before
    # control: the refusal came from that byte, not from running a copy of the package
    done = resume(same)
    assert done.returncode == 0, done.stderr
    assert len(parts(run)) == 2 and manifest(run)["complete"] is True


def test_a_run_being_written_cannot_be_resumed_by_another_process(base, tmp_path, capsys):
    import fcntl

    run = _copy_of_base(base, tmp_path)
    (run / "samples" / "part-00001.parquet").unlink()
    with open(run / ".lock", "a") as fh:  # what a live `dispersion run` holds
        fcntl.flock(fh, fcntl.LOCK_EX | fcntl.LOCK_NB)
        code = cli.main(["run", "--resume", "--run-id", "base", "--out", str(tmp_path)])
    assert code == 2 and "another process is writing this run" in capsys.readouterr().err
    assert cli.main(["run", "--resume", "--run-id", "base", "--out", str(tmp_path),
                     "--no-report"]) == 0


def test_default_run_ids_do_not_collide(tmp_path):
    for _ in range(2):
        assert cli.main(["run", "-n", "5", "--chunk-size", "5", "--seed", "1", "--out",
                         str(tmp_path), "--no-report"]) == 0
    assert len([p for p in tmp_path.iterdir() if p.is_dir()]) == 2


def test_default_run_ids_started_in_the_same_second_differ_and_sort_by_time():
    inputs = runner.load_inputs()
    ids = [runner.default_run_id(inputs) for _ in range(3)]  # well within one second
    assert len(set(ids)) == 3 and sorted(ids) == ids
    for run_id in ids:
        assert re.fullmatch(r"\d{8}T\d{6}\.\d{6}Z-[0-9a-f]{8}", run_id), run_id
        assert rundir.check_run_id(run_id) == run_id


def test_the_default_chunk_cuts_a_large_run_into_an_even_number_of_equal_chunks():
    """Issue 22, item 2: 10,000 rockets make 2 x 5,000 (not 8,192 + 1,808); up to one batch the
    run is one chunk; the default depends on N only."""
    assert runner.default_chunk(1) == 1
    assert runner.default_chunk(5000) == 5000
    assert runner.default_chunk(runner.DEFAULT_CHUNK) == runner.DEFAULT_CHUNK
    assert runner.default_chunk(10_000) == 5000
    assert runner.default_chunk(100_000) == 7143  # 14 chunks
    for n in (8193, 10_000, 16_385, 30_001, 100_000, 1_000_000):
        c = runner.default_chunk(n)
        count = -(-n // c)
        assert c <= runner.DEFAULT_CHUNK and count % 2 == 0
        assert count * c - n < count  # equal to within one rocket per chunk
    assert runner.run_sizes(10_000, None, None, jobs=1)[1] == runner.run_sizes(
        10_000, None, None, jobs=4)[1] == 5000
