"""Monte Carlo runs: chunks, joblib or Dask workers, Parquet parts, manifest, resume (SPEC 3.1, 3.4).

A run of N rockets is cut into chunks of ``chunk_size``. Chunk k draws its rockets from the k-th
child of the run's root ``numpy.random.SeedSequence`` and is flown and written by one worker,
which writes ``samples/.part-NNNNN.parquet.<attempt>.tmp`` and renames it to
``samples/part-NNNNN.parquet`` when complete. Each attempt at a chunk leaves a marker first, so
that the run can report the chunks a Dask scheduler flew again after losing a worker. Only a few
numbers travel back to the parent, which records each finished chunk in ``manifest.json``
(rewritten atomically). A run killed at any point leaves only complete part
files, and ``--resume`` with the same run id flies just the missing chunks: the content of a chunk
depends on the seed, the sampler and the chunk size alone, so the resumed run is identical to an
uninterrupted one. Each part's SHA-256 and row count go into its manifest entry when it is
written; ``--resume`` flies again any part that is missing or no longer matches them, and
``stats``, ``report`` and ``check`` refuse a run whose parts do not match
(:func:`dispersion.rundir.verify_parts`).

Before the first chunk, ``inputs/`` receives a byte copy of every file the run read (rocket and site
TOML, motor, drag tables, wind profile or sounding, ``--wind`` file), so that the run can be re-read
after its inputs change (SPEC 3.1).

Everything that can be wrong with the inputs is checked before the run directory is created.
"""

from __future__ import annotations

import concurrent.futures
import contextlib
import dataclasses
import datetime as _dt
import functools
import hashlib
import json
import logging
import os
import sys
import time
import uuid
import warnings
from dataclasses import dataclass
from pathlib import Path

import joblib
import numpy as np
import pyarrow as pa
import pyarrow.parquet as pq
from tqdm import tqdm

from dispersion import (
    __version__,
    config,
    flight,
    members,
    rundir,
    sampling,
    sequential,
    stats,
    weather,
    windinfo,
)
from dispersion import boundary as range_boundary
from dispersion import wind as wind_mod
from dispersion.errors import ConfigError
from dispersion.rundir import ATTEMPT, INPUTS, PART, check_run_id, to_arrow, to_numpy

DEFAULT_N = 5000
#: ``--until-decided`` defaults: at most this many rockets, judged after every chunk of this size
UNTIL_DECIDED_N = 20_000
UNTIL_DECIDED_CHUNK = 1000
DEFAULT_CHUNK = 8192  # = flight.MAX_BATCH: one batch per chunk, the per-step overhead over the most rockets


class RunInterrupted(KeyboardInterrupt):
    """Ctrl-C during a run: the finished chunks are on disk and the run can be resumed."""

    def __init__(self, run_dir: Path):
        super().__init__(str(run_dir))
        self.run_dir = Path(run_dir)


class RunFailed(Exception):
    """An unexpected failure (disk full included) after the run directory was created.

    The finished chunks are on disk; ``resumable`` says whether the manifest was written, so that
    ``--resume`` can finish the run. The original exception is ``__cause__``.
    """

    def __init__(self, run_dir: Path, exc: BaseException):
        super().__init__(f"{run_dir}: {exc}")
        self.run_dir = Path(run_dir)
        self.resumable = (self.run_dir / "manifest.json").is_file()


@dataclass(frozen=True)
class Inputs:
    """Everything a run flies, loaded and checked: configs, vehicle, environment."""

    rocket: config.RocketConfig
    site: config.SiteConfig
    vehicle: flight.Vehicle
    env: flight.Environment
    wind_file: Path | None
    wind_time: str | None = None  # --wind-time, ISO UTC: the instant flown from a weather file
    # weather members (dispersion.members): what differs between them ("time", "number",
    # "time_number", "file"; None without members), the member files (or the weather file) and
    # the window
    members_kind: str | None = None
    member_files: tuple = ()
    wind_window: tuple | None = None
    nominal_member: str | None = None  # the label of the member the nominal flight flies

    @property
    def distributions(self):
        return self.rocket.uncertainty + self.site.uncertainty

    def digests(self) -> dict:
        d = {"rocket": config.digest(self.rocket), "site": config.digest(self.site)}
        if self.wind_file is not None:
            d["wind"] = hashlib.sha256(self.wind_file.read_bytes()).hexdigest()
        if self.members_kind is not None:
            h = hashlib.sha256(repr((self.members_kind, self.wind_window)).encode())
            for path in self.member_files:
                h.update(Path(path).read_bytes())
            d["members"] = h.hexdigest()
        return d


def load_inputs(rocket_path=None, site_path=None, wind_file=None, wind_time=None,
                wind_members=None, wind_window=None) -> Inputs:
    """Load rocket, site and optional wind file (``wind_time``: the UTC instant flown from a
    NetCDF weather file, ISO 8601); ConfigError on anything wrong.

    ``wind_members`` (None: off; empty: the weather file's members; else wind files) and
    ``wind_window`` (``START/END``) draw weather members (:func:`dispersion.members.resolve`);
    the environment then carries them and ``wind_time`` picks the nominal one."""
    rocket = config.load_rocket(rocket_path or config.default_rocket_path())
    site = config.load_site(site_path or config.default_site_path())
    vehicle = flight.Vehicle.from_config(rocket)
    wind_path = Path(wind_file).resolve() if wind_file is not None else None
    if wind_time is not None:
        wind_time = weather.format_time(weather.parse_time(wind_time))
    request = members.resolve(site, wind_path, wind_members, wind_window)
    kind, files, window, loaded = None, (), None, None
    if request is not None:
        if wind_time is None and request["weather_file"] is not None and wind_path is None:
            wind_time = site.wind.time  # the site's instant: the nominal member
        _, site_air = flight.site_atmosphere(site)
        found, kind = members.load(site, site_air, weather_file=request["weather_file"],
                                       files=request["files"], window=request["window"],
                                       wind_time=wind_time)
        loaded = (found, members.nominal(request, found, site, wind_time))
        files = tuple(request["files"] or [request["weather_file"]])
        window = request["window"]
        if request["files"] is not None:
            wind_path = None
    env = flight.Environment.from_config(site, wind_path, wind_time, members=loaded)
    if env.turbulence_std_mps > 0:
        env = dataclasses.replace(env, turbulence_top_m=turbulence_top(vehicle, env))
    return Inputs(rocket, site, vehicle, env, wind_path, wind_time, kind, files, window,
                  loaded[1].label if loaded is not None else None)


def is_default(path, default) -> bool:
    """Whether a config file is the embedded default (``run`` and ``fly`` without that file)."""
    return Path(path).resolve() == Path(default).resolve()


def is_demonstration(path, digest, default, load) -> bool:
    """Whether a config (its file ``path`` and its :func:`config.digest`, which hashes the
    resolved config and its files' contents, not their paths) flies the embedded
    demonstration inputs: the embedded default itself, or any copy of it (``sites/aksaray.toml``
    is one). ``load`` reads the default (``config.load_rocket`` or ``config.load_site``)."""
    return is_default(path, default) or digest == config.digest(load(default))


def describe_inputs(inputs: Inputs) -> list[str]:
    """Which rocket, site and wind file are flown, with their paths (issue 9, item 7).

    One line each, e.g. ``rocket: Thesis rocket, /.../thesis-rocket.toml (built-in default)``;
    ``run`` prints them to stderr before it flies, so that no default is used silently.
    """
    lines = []
    for what, cfg, default in (("rocket", inputs.rocket, config.default_rocket_path()),
                               ("site", inputs.site, config.default_site_path())):
        note = " (built-in default)" if is_default(cfg.path, default) else ""
        lines.append(f"{what}: {cfg.name}, {cfg.path}{note}")
    if inputs.wind_file is not None:
        lines.append(f"wind: {inputs.wind_file} (--wind, replaces the site's wind)")
    if inputs.members_kind is not None:
        count = len(inputs.env.members)
        window = (f" in {inputs.wind_window[0]}/{inputs.wind_window[1]}" if inputs.wind_window
                  else "")
        lines.append(f"weather members: {count} {members.member_kind_words(inputs.members_kind, count)}"
                     f"{window}, one per rocket (nominal flight: {inputs.nominal_member})")
    return lines


def input_files(inputs: Inputs) -> list[tuple[str, Path]]:
    """Every file the run reads, by role: (role, absolute path) pairs (SPEC 3.1).

    Roles: rocket, site, motor, drag_power_off, drag_power_on, wind_profile, sounding,
    weather_file (a site's reanalysis file), wind_file.
    """
    r, s = inputs.rocket, inputs.site
    files = (("rocket", r.path), ("site", s.path), ("motor", r.motor.file),
             ("drag_power_off", r.drag.power_off), ("drag_power_on", r.drag.power_on),
             ("wind_profile", s.wind.profile), ("sounding", s.atmosphere.sounding),
             ("weather_file", s.wind.file), ("wind_file", inputs.wind_file))
    out = [(role, Path(path).resolve()) for role, path in files if path is not None]
    if inputs.members_kind == "file":  # several wind files, one member each
        out += [(f"wind_member_{i}", Path(p).resolve()) for i, p in enumerate(inputs.member_files)]
    return out


def copy_inputs(run_dir: Path, inputs: Inputs) -> list[dict]:
    """Copy every input file into ``RUN_DIR/inputs/`` byte for byte; return the manifest entries.

    A copy is named ``<role>-<file name>`` (roles are unique, so names cannot collide) and written
    atomically. A copy already there, from the first session of a resumed run, is kept as it is:
    resume has checked that the inputs' contents match the manifest's digests.
    Entries: ``{"role", "path" (original, absolute), "copy" (relative to the run), "sha256"}``.
    """
    entries = []
    for role, path in input_files(inputs):
        copy = f"{INPUTS}/{role}-{path.name}"
        dest = Path(run_dir) / copy
        if dest.is_file():
            data = dest.read_bytes()
        else:
            data = path.read_bytes()
            rundir.atomic_write_bytes(dest, data)
        entries.append({"role": role, "path": str(path), "copy": copy,
                        "sha256": hashlib.sha256(data).hexdigest()})
    return entries


@functools.lru_cache(maxsize=1)
def code_digest() -> str:
    """SHA-256 of the package's own Python sources: which engine flew a chunk.

    A resumed run must be flown by the same code as its first chunks, or the run would mix two
    engines' results under one manifest; the version number alone moves too rarely for that.
    Every ``*.py`` under the package counts, subpackages included, each by its path relative to
    the package root (so a copy of the package elsewhere has the same digest) and in sorted
    order (so the digest does not depend on the file system's listing order). Each file's
    length goes in before its bytes, so two different trees never hash the same byte stream.
    """
    root = Path(__file__).resolve().parent
    sources = sorted((p.relative_to(root).as_posix(), p)
                     for p in root.rglob("*.py") if p.is_file())
    h = hashlib.sha256()
    for rel, path in sources:
        data = path.read_bytes()
        h.update(rel.encode() + b"\0" + str(len(data)).encode() + b"\0" + data)
    return h.hexdigest()


def turbulence_top(vehicle: flight.Vehicle, env: flight.Environment) -> float:
    """Height to which per-rocket turbulence is drawn [m]: a bound on any rocket's apogee.

    The vacuum apogee of a vertical flight with the whole impulse spent on the dry mass, with
    20 % margin on the impulse: v = 1.2 I / m_dry, h = v t_burn + v^2 / (2 g). It comes from the
    configs alone by plain arithmetic, never from a simulated flight, so that the turbulence
    draws (whose number depends on it) cannot change with the last bits of a trajectory.
    Above it a rocket keeps its last perturbation. At most ``env.turbulence_top_m``.
    """
    v = 1.2 * vehicle.motor.total_impulse_ns / vehicle.dry_mass_kg
    bound = v * 1.2 * vehicle.motor.burn_time_s + v * v / (2.0 * 9.80665)
    return min(max(bound, 2000.0), env.turbulence_top_m)


def default_run_id(inputs: Inputs) -> str:
    """UTC time to the microsecond plus a short hash of the configs, e.g.
    ``20261212T191500.482913Z-3f9a1c2e``: two runs started in the same second (two cron lines,
    two `aim --run`) get different ids, and the ids sort by start time."""
    stamp = _dt.datetime.now(_dt.timezone.utc).strftime("%Y%m%dT%H%M%S.%fZ")
    d = inputs.digests()
    short = hashlib.sha256("".join(d[k] for k in sorted(d)).encode()).hexdigest()[:8]
    return f"{stamp}-{short}"


# ---------------------------------------------------------------------------------------------
# one chunk


def chunk_rng(entropy: int, k: int) -> np.random.Generator:
    """The generator of chunk k: the k-th child of the root SeedSequence(entropy)."""
    return np.random.default_rng(chunk_seed(entropy, k))


def nominal_values(inputs: Inputs) -> dict[str, float]:
    return flight.nominal_parameters(inputs.vehicle, inputs.env)


def chunk_seed(entropy: int, k: int) -> np.random.SeedSequence:
    """The k-th child of the root SeedSequence(entropy): chunk k's seed."""
    return np.random.SeedSequence(entropy, spawn_key=(k,))


def chunk_members(inputs: Inputs, entropy: int, k: int, first_id: int, n: int):
    """Each rocket's weather member index in chunk k, or None without members
    (:func:`dispersion.members.draw`, from a child of chunk k's seed)."""
    if not inputs.env.members:
        return None
    return members.draw(chunk_seed(entropy, k), first_id, n, len(inputs.env.members))


def draw_chunk(inputs: Inputs, entropy: int, k: int, n: int, sampler: str):
    """Per-rocket parameters and turbulence of chunk k (n rockets)."""
    rng = chunk_rng(entropy, k)
    params = sampling.draw(inputs.distributions, nominal_values(inputs), n, rng, sampler)
    turbulence = None
    env = inputs.env
    if env.turbulence_std_mps > 0:
        turbulence = wind_mod.draw_turbulence(rng, n, env.turbulence_grid(), env.turbulence_std_mps,
                                     env.turbulence_length_m)
    return params, turbulence


def fly_chunks_together(inputs: Inputs, entropy: int, chunks, sampler: str, env=None,
                        with_members=True):
    """Draw several chunks and fly them as one engine batch (fewer, fuller batches: the
    engine's per-step overhead is shared by more rockets); each rocket flies as it would in
    its own chunk, so the outputs are the same (``tests/test_flight.py``, a batch flies exactly
    as each rocket alone).

    Parameters
    ----------
    chunks : list of (k, rows, first_id)
        Chunk index, its rockets and the first rocket's ``sample_id``.
    env : flight.Environment, optional
        Instead of ``inputs.env`` (a ``limits`` cell's wind).
    with_members : bool
        Draw and fly the rockets' weather members (when the inputs have some); False flies
        ``env``'s own profile (a ``limits`` cell's uniform wind).

    Returns
    -------
    list of (params, result, member)
        Per chunk in the order given: its drawn inputs, its ``FlightResult`` and its rockets'
        weather members (None without).
    """
    env = inputs.env if env is None else env
    draws = [draw_chunk(inputs, entropy, k, rows, sampler) for k, rows, _ in chunks]
    mems = [chunk_members(inputs, entropy, k, first, rows) if with_members else None
            for k, rows, first in chunks]
    params = {name: (np.concatenate([np.asarray(d[0][name]) for d in draws])
                     if np.ndim(draws[0][0][name]) else draws[0][0][name])
              for name in draws[0][0]}
    turbulence = (None if draws[0][1] is None else
                  tuple(np.concatenate([d[1][i] for d in draws]) for i in range(2)))
    member = None if mems[0] is None else np.concatenate(mems)
    total = sum(rows for _, rows, _ in chunks)
    result = flight.fly(inputs.vehicle, env, params, turbulence, n=total, member=member)
    out, lo = [], 0
    for (_, rows, _), (p, _), mem in zip(chunks, draws, mems):
        out.append((p, result.rows(lo, lo + rows), mem))
        lo += rows
    return out


def column_units(inputs: Inputs) -> dict[str, str]:
    units = {"sample_id": "1", "status": "1"}
    scenarios = flight.SCENARIOS + tuple(b.name for b in inputs.vehicle.bodies)
    units.update({f"landing_{s}_status": "1" for s in scenarios})
    known = {**config.ROCKET_UNCERTAIN, **config.SITE_UNCERTAIN}
    units.update({d.name: known.get(d.name) or config.BODY_UNCERTAIN[d.name.rsplit(".", 1)[1]]
                  for d in inputs.distributions})
    if inputs.env.members:
        units["wind_member"] = "1"
    units.update({name: flight.output_unit(name)
                  for name in flight.output_columns(inputs.vehicle)})
    return units


def chunk_table(inputs: Inputs, run_id: str, first_id: int, params, result,
                member=None) -> pa.Table:
    """The Parquet table of one chunk: ids, status, inputs by name (and ``wind_member``, the
    label of each rocket's weather member), outputs (SPEC 3.4)."""
    n = result.status.size
    cols = {"sample_id": to_arrow(np.arange(first_id, first_id + n, dtype=np.int64)),
            "status": to_arrow(result.status, flight.STATUS_NAMES)}
    for s in result.landing_status:  # each descent's own status (SPEC 3.4), bodies' too
        cols[f"landing_{s}_status"] = to_arrow(result.landing_status[s], flight.STATUS_NAMES)
    for d in inputs.distributions:
        cols[d.name] = to_arrow(np.asarray(params[d.name], dtype=np.float64))
    if member is not None:
        cols["wind_member"] = to_arrow(member, [m.label for m in inputs.env.members])
    for name in flight.output_columns(inputs.vehicle):
        cols[name] = to_arrow(np.asarray(result.columns[name], dtype=np.float64))
    meta = {"dispersion.run_id": run_id, "dispersion.version": __version__,
            "dispersion.code_sha256": code_digest(),
            "dispersion.units": json.dumps(column_units(inputs))}
    return pa.table(cols).replace_schema_metadata(meta)


def run_chunks(inputs: Inputs, run_dir: str, run_id: str, entropy: int, chunks,
               sampler: str) -> list[dict]:
    """Draw chunks [(k, n, first_id), ...], fly them as one engine batch
    (:func:`fly_chunks_together`) and write each one's part; return per chunk a few figures
    for the manifest (worker side).

    Each call is one attempt: it drops an attempt marker per chunk first (:func:`attempts`),
    and writes through temporary files of its own, so that two attempts of one chunk (a Dask
    task re-run after its worker was lost, while the first still finishes) never share a
    half-written file; both write the same bytes, and ``os.replace`` is atomic, so the part is
    whole either way. A chunk's part is the same whichever chunks it flew beside.
    """
    t0 = time.perf_counter()
    samples = Path(run_dir) / "samples"
    attempt = f"{os.getpid()}-{uuid.uuid4().hex}"
    for k, _, _ in chunks:
        (samples / f"{ATTEMPT}{k:05d}-{attempt}").touch()
    flown = fly_chunks_together(inputs, entropy, chunks, sampler)
    infos = []
    for (k, n, first_id), (params, result, member) in zip(chunks, flown):
        table = chunk_table(inputs, run_id, first_id, params, result, member)
        # Serialised in memory (a part is a few MB) so that the hash is of exactly the bytes
        # written.
        buf = pa.BufferOutputStream()
        pq.write_table(table, buf, compression="zstd")
        data = buf.getvalue()
        final = samples / PART.format(k)
        tmp = samples / f".{final.name}.{attempt}.tmp"
        try:
            rundir.write_part(tmp, data)
            os.replace(tmp, final)
        except BaseException:
            tmp.unlink(missing_ok=True)  # disk full or interrupted: no half-written part is left
            raise
        counts = {name: int(c) for name, c in
                  zip(*np.unique(result.status_names().astype(str), return_counts=True))}
        infos.append({"index": k, "rows": n, "file": final.name,
                      "sha256": hashlib.sha256(data).hexdigest(), "status_counts": counts,
                      "rocket_steps": int(result.steps)})
    total = max(sum(n for _, n, _ in chunks), 1)
    seconds = time.perf_counter() - t0
    for info in infos:  # a batch's time, shared by its chunks in proportion to their rockets
        info["seconds"] = seconds * info["rows"] / total
    return infos


# ---------------------------------------------------------------------------------------------
# the manifest


def _nominal_summary(inputs: Inputs) -> dict:
    res = flight.fly(inputs.vehicle, inputs.env, n=1)
    c = res.columns
    keys = ("apogee_altitude_m", "apogee_time_s", "max_mach", "max_speed_mps", "max_accel_mps2",
            "max_q_pa", "rail_exit_speed_mps", "rail_exit_time_s", "burnout_time_s",
            "landing_main_east_m", "landing_main_north_m", "rail_exit_stability_cal",
            "min_stability_cal", "max_angle_of_attack_deg", "burnout_roll_rate_rad_s",
            "max_roll_rate_rad_s")
    out = {k: (float(c[k][0]) if np.isfinite(c[k][0]) else None) for k in keys}
    out["status"] = str(res.status_names()[0])
    return out


def new_manifest(inputs: Inputs, run_id: str, entropy: int, sampler: str, n: int,
                 chunk_size: int) -> dict:
    digests = inputs.digests()
    site_cfg = config.to_dict(inputs.site)
    site_cfg["wind_config"] = site_cfg.pop("wind")
    nominal = _nominal_summary(inputs)
    wind = windinfo.describe(inputs, nominal["apogee_altitude_m"])  # warns at the nominal apogee
    site_cfg["wind"] = wind["description"]
    n_chunks = -(-n // chunk_size)
    return {
        "run_id": run_id,
        "created": _dt.datetime.now(_dt.timezone.utc).isoformat(timespec="seconds"),
        "version": __version__,
        "code_sha256": code_digest(),
        "seed_entropy": entropy,
        "sampler": sampler,
        "samples": n,
        "chunk_size": chunk_size,
        "uncertainty": [d.name for d in inputs.distributions],
        "scenarios": list(inputs.vehicle.landing_scenarios),
        "rocket": {"path": str(inputs.rocket.path), "sha256": digests["rocket"],
                   "default": is_default(inputs.rocket.path, config.default_rocket_path()),
                   "demonstration": is_demonstration(inputs.rocket.path, digests["rocket"],
                                                     config.default_rocket_path(),
                                                     config.load_rocket),
                   "config": config.to_dict(inputs.rocket)},
        "site": {"path": str(inputs.site.path), "sha256": digests["site"],
                 "default": is_default(inputs.site.path, config.default_site_path()),
                 "demonstration": is_demonstration(inputs.site.path, digests["site"],
                                                   config.default_site_path(), config.load_site),
                 "config": site_cfg},
        "wind_file": ({"path": str(inputs.wind_file), "sha256": digests["wind"],
                       "time": inputs.wind_time} if inputs.wind_file else None),
        "wind_time": inputs.wind_time,
        "wind_members": ({"kind": inputs.members_kind, "count": len(inputs.env.members),
                          "files": [str(p) for p in inputs.member_files],
                          "window": list(inputs.wind_window) if inputs.wind_window else None,
                          "nominal": inputs.nominal_member, "sha256": digests["members"]}
                         if inputs.members_kind is not None else None),
        "nominal": nominal,
        "wind": wind,
        "warnings": list(wind["warnings"]),
        "chunks": [{"index": k, "status": "pending", "file": PART.format(k),
                    "rows": min(chunk_size, n - k * chunk_size)} for k in range(n_chunks)],
        "wall_time_s": 0.0,
        "complete": False,
    }


def _check_resume(manifest: dict, inputs: Inputs, path: Path, entropy, sampler, n, chunk_size):
    """Refuse to resume a run with anything different from what it was started with."""
    digests = inputs.digests()
    checks = [("rocket config", manifest["rocket"]["sha256"], digests["rocket"]),
              ("site config", manifest["site"]["sha256"], digests["site"]),
              ("wind file", (manifest.get("wind_file") or {}).get("sha256"), digests.get("wind")),
              ("--wind-time", manifest.get("wind_time"), inputs.wind_time),
              ("weather members (--wind-members, --wind-window)",
               (manifest.get("wind_members") or {}).get("sha256"), digests.get("members")),
              ("sampler", manifest["sampler"], sampler),
              ("dispersion code (version, sources)",
               (manifest.get("version"), manifest.get("code_sha256")),
               (__version__, code_digest())),
              ("number of rockets (-n)", manifest["samples"], n),
              ("chunk size", manifest["chunk_size"], chunk_size)]
    if entropy is not None:
        checks.append(("seed", manifest["seed_entropy"], entropy))
    for what, before, now in checks:
        if before != now:
            raise ConfigError(f"{path}: cannot resume: the {what} differs from the run's "
                              f"manifest ({before!r} there, {now!r} now)")


# ---------------------------------------------------------------------------------------------
# the run


def parallel(jobs: int, backend: str, scheduler: str | None, shared=()):
    """The joblib configuration for the run's workers, and what to close after (or None).

    Under Dask, the arguments in ``shared`` (the same object in every call) are sent once to
    every worker. Left to itself, joblib would scatter each to one worker only, and a worker lost
    with the only copy would fail every chunk still to fly: the scheduler cannot recompute
    scattered data (distributed.scheduler, ``remove_worker``: "lost scattered data").
    """
    if backend == "dask":
        from dask.distributed import Client, LocalCluster  # delayed: the optional dask extra

        # A new Client becomes the default, which joblib's dask backend then uses.
        # (the client must exist before the joblib configuration that looks it up)
        if scheduler:
            client = Client(scheduler)
            return joblib.parallel_config(backend="dask", scatter=list(shared)), client
        # Client.close() leaves a cluster it was handed running: close ours too, or every run
        # leaves a scheduler and `jobs` worker processes behind in the calling process.
        # Its workers ignore SIGINT: a Ctrl-C reaches the whole process group, and this process
        # stops them (each would otherwise print a KeyboardInterrupt traceback).
        # No dashboard; but the scheduler serves its HTTP routes (health, metrics) anyway, on
        # distributed's default port 8787 when given none, and warns in four lines when another
        # cluster or notebook holds it: a free port on the loopback, chosen by the system.
        cluster = LocalCluster(n_workers=jobs, threads_per_worker=1, processes=True,
                               dashboard_address=None, preload=[_WORKER_IGNORES_SIGINT],
                               scheduler_kwargs={"dashboard_address": "127.0.0.1:0"})
        closer = _ClientAndCluster(Client(cluster), cluster)
        return joblib.parallel_config(backend="dask", scatter=list(shared)), closer
    return joblib.parallel_config(backend="loky", n_jobs=jobs), None


def probe_scheduler(address: str) -> None:
    """Fail early (exit 2, nothing written) when the Dask scheduler cannot be reached."""
    from dask.distributed import Client  # delayed: the optional dask extra

    try:
        Client(address, timeout="10s").close()
    except (OSError, TimeoutError, ValueError) as exc:
        raise ConfigError(f"--scheduler: cannot reach the Dask scheduler at {address!r} "
                          f"({type(exc).__name__}: {exc})") from None


# A Dask preload given as source text (distributed.preloading): run in each worker process of
# our LocalCluster, in its main thread, when the worker starts.
_WORKER_IGNORES_SIGINT = "import signal\nsignal.signal(signal.SIGINT, signal.SIG_IGN)\n"


class _ClientAndCluster:
    def __init__(self, client, cluster):
        self.client, self.cluster = client, cluster

    def close(self):
        try:
            self.client.close()
        finally:
            self.cluster.close()


def _silence_logs() -> None:
    """Silence distributed's, tornado's and asyncio's loggers in this process, for good.

    Used once a run is stopping: each task still running is cancelled on the way down, and
    distributed logs it (in the workers and here, some of it from callbacks that fire after
    the client is closed); the user asked for the stop, or a one-line error says why.
    """
    roots = ("distributed", "tornado", "asyncio")
    for name in [*roots, *logging.root.manager.loggerDict]:
        if name.split(".")[0] in roots:
            logging.getLogger(name).setLevel(logging.CRITICAL + 1)


def _close_quietly(closer) -> None:
    """Close the Dask client (and our LocalCluster, whose workers are silenced first) after an
    interruption or failure, without a line of output: the run's own exception is reported."""
    _silence_logs()
    try:
        if isinstance(closer, _ClientAndCluster):  # never touch the logs of someone's cluster
            closer.client.run(_silence_logs)
        closer.close()
    except BaseException:  # noqa: BLE001 - a second Ctrl-C or a dead worker: we stop anyway
        pass


def run(rocket_path=None, site_path=None, n: int | None = None, seed: int | None = None,
        jobs: int = 1, chunk_size: int | None = None, out_dir="results",
        run_id: str | None = None, resume: bool = False, sampler: str | None = None,
        wind_file=None, backend: str = "loky", scheduler: str | None = None,
        progress: bool | None = None, wind_time: str | None = None,
        until_decided: bool = False, max_outside: float = 1e-3, wind_members=None,
        wind_window: str | None = None) -> Path:
    """Fly a Monte Carlo run and write ``out_dir/<run_id>/`` (SPEC 3.4). Returns the run dir.

    ``n``, ``chunk_size``, ``sampler`` default to 5000, 8192 and ``random``; when resuming, what
    is not given (the rocket and site files included) is taken from the run's manifest, and what
    is given must match it. Raises ConfigError (nothing written) for bad inputs. Once the run
    directory exists, KeyboardInterrupt (Ctrl-C, and SIGTERM through the CLI's handler) becomes
    RunInterrupted and any other exception (disk full included) RunFailed, both naming the run
    directory; either leaves only complete parts, and ``--resume`` finishes the run.
    The run ends with ``summary.json``; the report is the caller's (:mod:`dispersion.report`).
    ``wind_members`` and ``wind_window``: weather members (see :func:`load_inputs`).
    """
    if resume and run_id is None:
        raise ConfigError("--resume: needs the --run-id of the run to resume")
    if run_id is not None:
        check_run_id(run_id)
    out_dir = Path(out_dir)
    manifest = None
    if resume:
        manifest_path = out_dir / run_id / "manifest.json"
        if not manifest_path.is_file():
            if manifest_path.parent.is_dir():
                raise ConfigError(f"{manifest_path}: cannot resume: the run directory has no "
                                  f"manifest; remove {manifest_path.parent} or choose another "
                                  f"--run-id")
            raise ConfigError(f"{manifest_path}: cannot resume: no such run")
        try:
            manifest = json.loads(manifest_path.read_text())
            recorded = (manifest["samples"], manifest["chunk_size"], manifest["sampler"],
                        manifest["rocket"]["path"], manifest["site"]["path"],
                        (manifest.get("wind_file") or {}).get("path"),
                        manifest.get("wind_time"), manifest.get("wind_members"))
        except (OSError, ValueError, KeyError, TypeError) as exc:
            raise ConfigError(f"{manifest_path}: cannot resume: unreadable manifest ({exc!r})") \
                from None
        n = recorded[0] if n is None else n
        chunk_size = recorded[1] if chunk_size is None else chunk_size
        sampler = recorded[2] if sampler is None else sampler
        rocket_path = rocket_path or recorded[3]
        site_path = site_path or recorded[4]
        wind_file = wind_file or recorded[5]
        wind_time = wind_time or recorded[6]
        wind_members, wind_window = _recorded_members(recorded[7], wind_members, wind_window)
    n, chunk_size, sampler = run_sizes(n, chunk_size, sampler, jobs, until_decided)
    if backend not in ("loky", "dask"):
        raise ConfigError(f"--backend: {backend!r} is not one of loky, dask")
    if seed is not None and seed < 0:
        raise ConfigError(f"--seed: must be a non-negative integer, got {seed}")
    if scheduler is not None and backend != "dask":
        raise ConfigError("--scheduler: only used with --backend dask")
    if scheduler is not None:
        probe_scheduler(scheduler)
    inputs = load_inputs(rocket_path, site_path, wind_file, wind_time, wind_members,
                         wind_window)
    out_dir = Path(out_dir)
    if out_dir.exists() and not out_dir.is_dir():
        raise ConfigError(f"{out_dir}: --out is not a directory")
    if run_id is None:
        base = run_id = default_run_id(inputs)
        for k in range(2, 1000):  # two runs of the same configs in the same microsecond
            if not (out_dir / run_id).exists():
                break
            run_id = f"{base}-{k}"
    run_dir = out_dir / run_id
    manifest_path = run_dir / "manifest.json"

    if resume:
        _check_resume(manifest, inputs, manifest_path, seed, sampler, n, chunk_size)
        entropy = manifest["seed_entropy"]
    else:
        if run_dir.exists():
            raise ConfigError(f"{run_dir}: a run with this id exists; use --resume to finish it "
                              f"or choose another --run-id")
        entropy = seed if seed is not None else int(np.random.SeedSequence().entropy)
        manifest = new_manifest(inputs, run_id, entropy, sampler, n, chunk_size)
        if until_decided:
            manifest["until_decided"] = stopping_rule(inputs, n, max_outside)
        try:
            (run_dir / "samples").mkdir(parents=True)
        except FileExistsError:
            raise ConfigError(f"{run_dir}: a run with this id was just created by another "
                              f"process; choose another --run-id") from None
        except OSError as exc:
            raise ConfigError(f"{out_dir}: --out cannot hold a run ({exc.strerror})") from None
        with _kept_on_failure(run_dir):
            rundir.write_json(manifest_path, manifest)

    for line in describe_inputs(inputs):
        print(f"dispersion: {line}", file=sys.stderr)
    for text in manifest.get("warnings", []):  # resumed runs say them again
        print(f"dispersion: warning: {text}", file=sys.stderr)
    with rundir.run_lock(run_dir), _kept_on_failure(run_dir):
        samples = run_dir / "samples"
        for stale in samples.glob(".part-*.tmp"):
            stale.unlink()  # left by a killed worker
        manifest["inputs"] = copy_inputs(run_dir, inputs)
        todo = _chunks_to_fly(manifest, samples)
        if todo:
            manifest["complete"] = False
        rundir.write_json(manifest_path, manifest)

        t0 = time.perf_counter()
        wall_before = manifest.get("wall_time_s", 0.0)
        if progress is None:
            progress = sys.stderr.isatty()
        if jobs > len(todo) > 0:
            print(f"dispersion: note: --jobs {jobs} but {len(todo)} chunk(s) to fly; a smaller "
                  f"--chunk-size spreads the run over more workers", file=sys.stderr)
        bar = tqdm(total=n, initial=n - sum(c["rows"] for c in todo), unit="rocket",
                   disable=not progress, desc=run_id, leave=False)
        retried = []
        try:
            if manifest.get("until_decided"):
                retried = _fly_until_decided(inputs, run_dir, run_id, entropy, sampler,
                                             chunk_size, todo, jobs, backend, scheduler,
                                             manifest, manifest_path, bar, t0, wall_before)
            elif todo:
                retried = _fly_chunks(inputs, run_dir, run_id, entropy, sampler, chunk_size,
                                      todo, jobs, backend, scheduler, manifest, manifest_path,
                                      bar, t0, wall_before)
        finally:
            bar.close()
        manifest["wall_time_s"] = wall_before + time.perf_counter() - t0
        manifest.setdefault("sessions", []).append(
            {"rockets": sum(c["rows"] for c in todo  # flown now and kept (until decided)
                            if c["status"] == "done" and c in manifest["chunks"]),
             "flight_wall_time_s": round(time.perf_counter() - t0, 3),
             "retried_chunks": retried})
        manifest["complete"] = True
        rundir.write_json(manifest_path, manifest)
        stats.write_summary(run_dir)
        return run_dir


def _recorded_members(recorded, wind_members, wind_window):
    """The weather-member flags of a resumed run: those given, else the manifest's."""
    if not recorded or wind_members is not None:
        return wind_members, wind_window
    files = recorded["files"] if recorded["kind"] == "file" else []
    window = recorded.get("window")
    return files, wind_window or ("/".join(window) if window else None)


@contextlib.contextmanager
def _kept_on_failure(run_dir: Path):
    """Turn an interruption or failure inside the run directory into one that names it.

    ConfigError (bad input, the run's lock held by another process) passes as it is.
    """
    try:
        yield
    except RunInterrupted:
        raise
    except KeyboardInterrupt:
        raise RunInterrupted(run_dir) from None
    except ConfigError:
        raise
    except Exception as exc:
        raise RunFailed(run_dir, exc) from exc


def _chunks_to_fly(manifest: dict, samples: Path) -> list[dict]:
    """Mark each chunk done or pending from its part file; return the pending ones.

    A part that is missing, or whose bytes or rows no longer match its manifest entry, is deleted
    and flown again (with a note on stderr when the manifest had it done). A complete part that
    was never recorded (its run was killed between the rename and the manifest write) gets its
    hash recorded now.
    """
    todo = []
    for chunk in manifest["chunks"]:
        path = samples / chunk["file"]
        problem = rundir.part_problem(path, chunk["rows"], chunk.get("sha256"), decode=True)
        if problem is None:
            chunk["status"] = "done"
            if chunk.get("sha256") is None:
                chunk["sha256"] = rundir.file_sha256(path)
            continue
        if chunk.get("status") == "done":
            print(f"dispersion: note: {path}: {problem}; flying chunk {chunk['index']} again",
                  file=sys.stderr)
        path.unlink(missing_ok=True)
        chunk.pop("sha256", None)
        chunk["status"] = "pending"
        todo.append(chunk)
    return todo


def default_chunk(n):
    """The default rockets per chunk for N rockets: N itself up to :data:`DEFAULT_CHUNK` (one
    engine batch); beyond, N cut into an even number of equal chunks of at most that size, so
    two (or four...) workers get the same work (10,000 rockets: 2 x 5,000, not 8,192 + 1,808).
    It depends on N alone, never on --jobs or the backend, so a run's content does not."""
    if n <= DEFAULT_CHUNK:
        return max(int(n), 1)
    count = -(-n // DEFAULT_CHUNK)
    count += count % 2
    return -(-n // count)


def run_sizes(n, chunk_size, sampler, jobs, until_decided=False, what="rockets"):
    """-n, --chunk-size and --sampler with their defaults, checked (with --jobs); ConfigError
    naming the flag. ``until_decided``: room to settle (GO at 1e-3 needs 6,100 rockets),
    judged every 1,000."""
    if until_decided:
        n = UNTIL_DECIDED_N if n is None else n
        chunk_size = UNTIL_DECIDED_CHUNK if chunk_size is None else chunk_size
    n = DEFAULT_N if n is None else n
    chunk_size = default_chunk(n) if chunk_size is None else chunk_size
    sampler = sampler or "random"
    if n < 1:
        raise ConfigError(f"-n: the number of {what} must be at least 1, got {n}")
    if chunk_size < 1:
        raise ConfigError(f"--chunk-size: must be at least 1, got {chunk_size}")
    if jobs < 1:
        raise ConfigError(f"--jobs: must be at least 1, got {jobs}")
    if sampler not in sampling.SAMPLERS:
        raise ConfigError(f"--sampler: {sampler!r} is not one of {', '.join(sampling.SAMPLERS)}")
    return n, chunk_size, sampler


def stopping_rule(inputs: Inputs, n: int, max_outside: float) -> dict:
    """``manifest["until_decided"]`` of a new ``run --until-decided`` (issue 11)."""
    if not inputs.site.boundary_deg:
        raise ConfigError(f"{inputs.site.path}: --until-decided needs a range boundary "
                          f"([range] boundary_deg) to decide go / no-go against")
    if not 0.0 < max_outside < 1.0:
        raise ConfigError(f"--max-outside: must be in (0, 1) with --until-decided, got "
                          f"{max_outside!r}")
    return {"max_outside": max_outside, "alpha": sequential.ALPHA, "max_rockets": n,
            "method": sequential.METHOD, "decision": None, "rockets": 0, "stopped": None}


def landings_outside(poly, east, north, status) -> tuple[int, int]:
    """Of one scenario's landings (east, north [m], status names): how many count as outside
    the boundary ``poly`` in the verdict (landed outside it, or no ok landing, as
    ``stats.verdict`` counts them), and how many are a body its rocket never released, which
    the body's bound leaves out (they landed with the rocket, counted in its scenarios:
    ``stats.bounds.unassessed``)."""
    inside = (status == "ok") & range_boundary.contains(poly, east, north)
    kept = int((status == "not_released").sum())
    return int(np.size(status) - inside.sum()) - kept, kept


def chunk_outside(inputs: Inputs, poly, samples: Path, chunk: dict) -> tuple[dict, dict]:
    """Per scenario, the chunk's rockets that count as outside in the verdict, and those that
    never released that body (:func:`landings_outside`; ``poly`` from
    :func:`boundary.polygon`). Cached in the chunk."""
    if "outside" not in chunk or "kept" not in chunk:
        cols = [f"landing_{s}_{q}" for s in inputs.vehicle.landing_scenarios
                for q in ("east_m", "north_m", "status")]
        # not pq.read_table: pyarrow.dataset imports pandas
        table = pq.ParquetFile(samples / chunk["file"]).read(columns=cols)
        counts, kept = {}, {}
        for s in inputs.vehicle.landing_scenarios:
            counts[s], kept[s] = landings_outside(
                poly, to_numpy(table[f"landing_{s}_east_m"], np.float64),
                to_numpy(table[f"landing_{s}_north_m"], np.float64),
                to_numpy(table[f"landing_{s}_status"], object))
        chunk["outside"], chunk["kept"] = counts, kept
    return chunk["outside"], chunk["kept"]


def _prefix_decision(inputs: Inputs, samples: Path, manifest: dict):
    """The first prefix of chunks (0..j, in index order, all done) whose counts settle the
    verdict: (j, "go" | "no-go"), or (None, None). In index order, so where a run stops does
    not depend on which worker finished first (--jobs, backend)."""
    rule = manifest["until_decided"]
    poly = range_boundary.polygon(stats.boundary_enu(config.to_dict(inputs.site)))
    k = {s: 0 for s in inputs.vehicle.landing_scenarios}
    n = dict.fromkeys(k, 0)  # per scenario: a body's rockets that never released it left out
    for chunk in sorted(manifest["chunks"], key=lambda c: c["index"]):
        if chunk["status"] != "done":
            break
        outside, kept = chunk_outside(inputs, poly, samples, chunk)
        for s in k:
            k[s] += outside[s]
            n[s] += chunk["rows"] - kept[s]
        decision = sequential.decide(list(k.values()), list(n.values()), rule["max_outside"],
                                     rule["alpha"])
        if decision is not None:
            return chunk["index"], decision
    return None, None


def decision_groups(chunks, chunk_size):
    """The chunk records of an ``--until-decided`` run cut into engine batches by index: the
    first chunk alone, then 2, 4, 8 ... consecutive ones, at most ``flight.MAX_BATCH`` rockets
    (8 chunks of 1000). Fixed by the indices alone, so a chunk always flies beside the same
    ones: a batch's vector kernels round the last bit of a rocket's outputs differently with the
    batch's make-up (about 1e-12 m on a landing), never its status or count."""
    ordered = sorted(chunks, key=lambda c: c["index"])
    fit = max(1, flight.MAX_BATCH // max(chunk_size, 1))
    groups, size = [], 1
    while ordered:
        groups.append(ordered[:size])
        ordered = ordered[size:]
        size = min(2 * size, fit)
    return groups


def _fly_until_decided(inputs, run_dir, run_id, entropy, sampler, chunk_size, todo, jobs,
                       backend, scheduler, manifest, manifest_path, bar, t0, wall_before):
    """``run --until-decided``: fly the pending chunks in waves of ``jobs`` tasks, in index
    order, until a prefix of done chunks settles go / no-go (sequential.decide) or none is left.
    A task flies one of :func:`decision_groups` (1, then 2, 4, ... judging chunks) as one
    engine batch, so a run settled early flies little past it and a long one flies full
    batches. The groups are fixed by the chunks' indices, and a resumed group is flown whole
    again, so the run's content is the same for any --jobs, backend and interruption. The
    chunks after the deciding one are dropped (their parts deleted). Returns the retried
    chunks."""
    samples = Path(run_dir) / "samples"
    rule = manifest["until_decided"]
    todo_index = {c["index"] for c in todo}
    pending = [g for g in decision_groups(manifest["chunks"], chunk_size)
               if any(c["index"] in todo_index for c in g)]
    retried = []
    while True:
        last, decision = _prefix_decision(inputs, samples, manifest)
        if decision is not None or not pending:
            break
        wave, pending = pending[:max(1, jobs)], pending[max(1, jobs):]
        retried += _fly_chunks(inputs, run_dir, run_id, entropy, sampler, chunk_size,
                               [c for g in wave for c in g], jobs, backend, scheduler, manifest,
                               manifest_path, bar, t0, wall_before, groups=wave)
    if decision is not None:
        dropped = [c for c in manifest["chunks"] if c["index"] > last]
        for chunk in dropped:
            (samples / chunk["file"]).unlink(missing_ok=True)
        manifest["chunks"] = [c for c in manifest["chunks"] if c["index"] <= last]
        manifest["samples"] = sum(c["rows"] for c in manifest["chunks"])
        rule["stopped"] = (f"settled {decision.upper()} after {manifest['samples']:,} rockets "
                           f"at {100 * (1 - rule['alpha']):g} % confidence (anytime-valid); "
                           f"{rule['max_rockets']:,} at most")
    else:
        rule["stopped"] = (f"not settled after all {manifest['samples']:,} rockets (-n): "
                           f"P(outside) is not shown below {rule['max_outside']:g}, NO-GO; "
                           f"a larger -n may settle it")
    rule.update(decision=decision, rockets=manifest["samples"])
    print(f"dispersion: note: --until-decided: {rule['stopped']}", file=sys.stderr)
    return retried


def _fly_chunks(inputs, run_dir, run_id, entropy, sampler, chunk_size, todo, jobs, backend,
                scheduler, manifest, manifest_path, bar, t0, wall_before, groups=None):
    """Fly the chunks of ``todo``, recording each in the manifest as it lands; return the indices
    of the chunks that were started more than once (:func:`_note_retries`).

    ``groups`` (lists of ``todo``'s chunk records) are flown one engine batch each
    (:func:`run_chunks`); by default every chunk is its own. A chunk of a group may be done
    already: it is flown again with the group, to the same bytes."""
    samples = Path(run_dir) / "samples"
    rundir.clear_attempts(samples)  # markers of a session that was killed count for nothing
    by_index = {c["index"]: c for c in manifest["chunks"]}
    groups = [[c] for c in todo] if groups is None else groups
    # absolute: a worker of a remote Dask cluster (--scheduler) has a working directory of its own
    where = str(Path(run_dir).resolve())

    def calls(pending):
        return (joblib.delayed(run_chunks)(
            inputs, where, run_id, entropy,
            [(c["index"], c["rows"], c["index"] * chunk_size) for c in group], sampler)
            for group in pending)

    def record(infos):
        for info in infos:
            chunk = by_index[info["index"]]
            if chunk.get("status") != "done":
                bar.update(info["rows"])
            chunk.update(status="done", sha256=info["sha256"],
                         status_counts=info["status_counts"],
                         rocket_steps=info["rocket_steps"], seconds=round(info["seconds"], 3))
        manifest["wall_time_s"] = wall_before + time.perf_counter() - t0
        rundir.write_json(manifest_path, manifest)

    try:
        if backend == "loky" and (jobs == 1 or len(groups) == 1):
            # in-process: no worker start-up, and the same code path as a worker (one task
            # keeps one worker busy whatever --jobs says)
            for call in calls(groups):
                func, args, kwargs = call
                record(func(*args, **kwargs))
        else:
            _fly_in_workers(calls, groups, record, inputs, jobs, backend, scheduler)
    except BaseException:
        for marker in samples.glob(f"{ATTEMPT}*"):  # the next session starts its own count
            marker.unlink(missing_ok=True)
        raise
    return _note_retries(samples, [c for group in groups for c in group])


def _fly_in_workers(calls, groups, record, inputs, jobs, backend, scheduler):
    """Fly the chunk groups with joblib (loky or Dask), calling ``record`` as each lands."""
    pending = list(groups)
    for round_ in range(1, LOST_RESULT_ROUNDS + 1):
        context, client = parallel(jobs, backend, scheduler, shared=[inputs])
        try:
            with context, warnings.catch_warnings():
                # joblib says so when a stop cancels the chunks in flight; they are flown on resume
                warnings.filterwarnings("ignore", message=r"\d+ tasks which were still being "
                                        r"processed by the workers have been cancelled")
                for infos in joblib.Parallel(n_jobs=jobs,
                                             return_as="generator_unordered")(calls(pending)):
                    record(infos)
        except BaseException as exc:
            if client is not None:
                _close_quietly(client)
            pending = [g for g in pending if any(c["status"] != "done" for c in g)]
            n_left = sum(c["status"] != "done" for g in pending for c in g)
            if not (_lost_result(exc, backend) and pending and round_ < LOST_RESULT_ROUNDS):
                raise
            print(f"dispersion: note: a chunk's result was lost with its Dask worker "
                  f"({type(exc).__name__}); flying the {n_left} chunk(s) not yet recorded "
                  f"again", file=sys.stderr)
            continue
        if client is not None:
            client.close()
        break


# How many times the parent submits the chunks not yet recorded, when Dask loses a result.
LOST_RESULT_ROUNDS = 3


def _lost_result(exc: BaseException, backend: str) -> bool:
    """Whether a failure of the Dask backend is a result lost with a worker, not a chunk's error.

    The scheduler flies again a task whose worker is lost, but a result lost between the task's
    end and the client's gather (the worker died in between) can end as a cancelled future
    ("already forgotten"), which joblib raises and which stops the whole Parallel call. The
    chunks are whole on disk or not at all, so the parent can simply submit the ones it has not
    recorded yet. KilledWorker (a chunk that took down several workers) is a real error.
    """
    return backend == "dask" and isinstance(exc, concurrent.futures.CancelledError)


def _note_retries(samples: Path, chunks: list[dict]) -> list[int]:
    """Record in each flown chunk's entry how many ``attempts`` it took, say on stderr which
    were flown more than once, and remove the markers; return those chunks' indices.

    A chunk's content depends on the seed, the sampler and the chunk size alone, so a chunk flown
    again is the same chunk: this is a report, not a repair.
    """
    counts = rundir.attempts(samples)
    for chunk in chunks:
        chunk["attempts"] = max(1, counts.get(chunk["index"], 0))
    retried = sorted(c["index"] for c in chunks if c["attempts"] > 1)
    if retried:
        which = ", ".join(map(str, retried))
        print(f"dispersion: note: chunk{'s' if len(retried) > 1 else ''} {which} "
              f"{'were' if len(retried) > 1 else 'was'} flown again after a worker was lost",
              file=sys.stderr)
    rundir.clear_attempts(samples)
    return retried
