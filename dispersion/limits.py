"""Launch-commit wind limits: P(outside) over a grid of surface wind direction and speed (issue 11).

``dispersion limits`` sweeps the surface wind over directions (where it blows FROM, clockwise
from north [deg]) and speeds [m/s]. Each cell flies a Monte Carlo of ``n`` rockets in a wind
shaped as the site's wind model (:func:`cell_wind`) and counts, per scenario, the rockets that
land outside the range boundary or have no ok landing (as ``dispersion check`` counts them,
``runner.chunk_outside``). A cell is GO when every scenario's 95 % upper bound on P(outside) is
at most ``max_outside``; the limit of a direction is the largest speed that is GO *and every
smaller speed of the grid is GO too* (monotonicity in speed is not assumed: a direction with a
NO-GO cell below a GO one is limited below the NO-GO cell).

Common random numbers (Law & Kelton, *Simulation Modeling and Analysis*, 5th ed., sec. 11.2):
every cell flies the same rockets, chunk k drawn from the k-th child of the one root
``SeedSequence`` (``runner.draw_chunk``, the same draws as ``dispersion run`` with that seed
and chunk size), so that the differences between cells are the wind's alone. At speed 0 every
direction flies the very same flights.

Bounds: with a fixed ``n``, the one-sided 95 % Clopper-Pearson bound (``bound =
"clopper-pearson"``). With ``until_decided`` a cell flies chunk after chunk until
:func:`dispersion.sequential.decide` settles it, or ``n`` is reached, and ``upper_95`` is the
anytime-valid confidence-sequence bound at alpha / (number of scenarios) (``bound =
"anytime-valid"``), valid under that optional stopping. A NO-GO that is the number of rockets
rather than the wind says so in the ``notes`` (as ``run`` and ``check`` do): cells with no
rocket outside, with the ``n`` that zero outside needs (:func:`zero_outside_needs`), and with
``until_decided`` the cells not settled at ``n``. Bounds are printed to 3 significant figures
(:func:`bound_text`), a limit at the grid's top speed as not reached (:func:`limit_text`).

Margins: ``margin_99_m`` is the signed distance from the scenario's 99 % containment ellipse
(``stats.ellipse_block``, the same ellipse as ``summary.json``) to the boundary
(``boundary.ellipse_margin_m``; negative when it crosses it).

Resources: cells are flown one after another (or one per worker with ``jobs``), each chunk by
chunk; only one cell's landing points (n x 2 per scenario) are held at a time, so memory does not
grow with the number of cells. Each finished cell is written to ``RUN_DIR/cells/cell-DDD-SS.json``
atomically; ``resume`` skips those, and flies the rest of the run's own table: its grid, N, seed,
chunk size, sampler, threshold and bound come from its manifest, and a flag given with another
value is refused by name. Results do not depend on ``jobs``.
"""

from __future__ import annotations

import base64
import dataclasses
import datetime as _dt
import hashlib
import io
import json
import math
import shlex
import sys
from pathlib import Path

import joblib
import numpy as np
import pyarrow as pa
import pyarrow.parquet as pq
from tqdm import tqdm

from dispersion import __version__, config, flight, rundir, runner, sequential, stats, windinfo
from dispersion import boundary as range_boundary
from dispersion import report as report_mod
from dispersion import wind as wind_mod
from dispersion.errors import ConfigError

DEFAULT_DIRECTIONS = "0:330:30"  # [deg]
DEFAULT_SPEEDS = "0:12:2"  # [m/s]
MAX_CELLS = 10000
REFERENCE_HEIGHT_M = 10.0  # surface wind of a profile or file: its wind at 10 m AGL (WMO)
CELL_KEYS = ("direction_deg", "speed_mps", "scenario", "n", "outside_count", "probability",
             "upper_95", "go", "margin_99_m", "center_east_m", "center_north_m")
UNITS = {"direction_deg": "deg", "speed_mps": "m/s", "scenario": "1", "n": "1",
         "outside_count": "1", "probability": "1", "upper_95": "1", "go": "1",
         "margin_99_m": "m", "center_east_m": "m", "center_north_m": "m"}


# ---------------------------------------------------------------------------------------------
# the grid


def parse_grid(text: str, flag: str, *, directions: bool) -> list[float]:
    """A grid flag: ``start:stop:step`` (stop included) or a comma list, e.g. ``0:330:30``.

    Directions must lie in [0, 360) [deg], speeds be >= 0 [m/s]; values are sorted and unique.
    ConfigError naming the flag otherwise.
    """
    text = str(text).strip()
    try:
        parts = [float(p) for p in text.split(":")] if ":" in text else None
        values = None if parts else [float(p) for p in text.split(",") if p.strip()]
    except ValueError:
        raise ConfigError(f"{flag}: {text!r} is not start:stop:step or a comma list of "
                          f"numbers") from None
    if parts is not None:
        if len(parts) != 3:
            raise ConfigError(f"{flag}: {text!r} is not start:stop:step")
        start, stop, step = parts
        if not (math.isfinite(start) and math.isfinite(stop) and step > 0 and stop >= start):
            raise ConfigError(f"{flag}: {text!r}: need start <= stop and step > 0")
        count = int(math.floor((stop - start) / step + 1e-9)) + 1
        if count > MAX_CELLS:
            raise ConfigError(f"{flag}: {text!r} gives {count} values, at most {MAX_CELLS}")
        values = [round(start + i * step, 9) for i in range(count)]
    if not values:
        raise ConfigError(f"{flag}: {text!r} gives no value")
    for v in values:
        if not math.isfinite(v):
            raise ConfigError(f"{flag}: {v!r} is not a finite number")
        if directions and not 0.0 <= v < 360.0:
            raise ConfigError(f"{flag}: direction {v:g} deg is outside [0, 360)")
        if not directions and v < 0.0:
            raise ConfigError(f"{flag}: speed {v:g} m/s is negative")
    return sorted(set(values))


def _key(x: float) -> str:
    """A grid value as text: ``30``, ``22.5`` (JSON keys, table headings)."""
    return f"{x:g}"


def cell_name(direction_deg: float, speed_mps: float) -> str:
    """``cell-DDD-SS`` (``030-04``; a fractional value keeps its decimals, ``022.5-02.5``)."""
    def pad(x, w):
        return f"{int(x):0{w}d}" if float(x).is_integer() else f"{x:0{w + 2}g}"
    return f"cell-{pad(direction_deg, 3)}-{pad(speed_mps, 2)}"


def cell_wind(inputs: runner.Inputs, direction_deg: float, speed_mps: float):
    """The wind profile of one cell: the site's wind model with its surface wind set.

    - ``constant``: a constant wind of ``speed_mps`` from ``direction_deg``;
    - ``power_law``: the site's law (reference height, exponent) with ``speed_mps`` at the
      reference height, from ``direction_deg``;
    - a profile, sounding, weather file or ``--wind`` file: the flown profile turned so that its
      wind at 10 m AGL blows from ``direction_deg`` and scaled so that its speed there is
      ``speed_mps`` (``wind.perturb``: every level turned by the same angle and scaled by the
      same factor, keeping the shape and the veer of the profile).

    Returns
    -------
    wind.WindProfile
    """
    w = inputs.site.wind
    if inputs.wind_file is None and w.model == "constant":
        return wind_mod.constant(speed_mps, direction_deg)
    if inputs.wind_file is None and w.model == "power_law":
        return wind_mod.power_law(speed_mps, w.reference_height_m, w.exponent, direction_deg)
    base = inputs.env.wind
    e0, n0 = base.east_north(REFERENCE_HEIGHT_M)
    ref_speed, ref_from = wind_mod.speed_from(e0, n0)
    ref_speed, ref_from = float(ref_speed), float(ref_from)
    if not ref_speed > 1e-6:
        raise ConfigError(f"{base.source}: the wind profile is calm at {REFERENCE_HEIGHT_M:g} m "
                          f"AGL, so it cannot be turned and scaled to a surface wind for "
                          f"`dispersion limits`")
    east, north = wind_mod.perturb(base.east_mps, base.north_mps, speed_mps / ref_speed,
                                   direction_deg - ref_from)
    return wind_mod.WindProfile(base.altitude_agl_m, east, north,
                                source=f"{base.source}, turned and scaled to {speed_mps:g} m/s "
                                       f"from {direction_deg:g} deg at {REFERENCE_HEIGHT_M:g} m")


def wind_shape(inputs: runner.Inputs) -> str:
    """One line: how the cells' winds are shaped."""
    w = inputs.site.wind
    if inputs.wind_file is None and w.model == "constant":
        return "constant wind at every height"
    if inputs.wind_file is None and w.model == "power_law":
        return (f"power law, exponent {w.exponent:g}, speed given at "
                f"{w.reference_height_m:g} m AGL")
    return (f"{inputs.env.wind.source}: turned and scaled so that its wind at "
            f"{REFERENCE_HEIGHT_M:g} m AGL is the cell's")


# ---------------------------------------------------------------------------------------------
# one cell


@dataclasses.dataclass(frozen=True)
class Plan:
    """What every cell flies: the same for all cells (and checked on resume)."""

    entropy: int
    n: int
    chunk_size: int
    sampler: str
    max_outside: float
    until_decided: bool
    alpha: float = sequential.ALPHA


def _chunks(n: int, chunk_size: int):
    for k in range(-(-n // chunk_size)):
        yield k, min(chunk_size, n - k * chunk_size)


def _batches(n: int, chunk_size: int, until_decided: bool):
    """A cell's chunks as (k, rows, first_id) in engine batches: as many as fit one batch
    (``flight.MAX_BATCH`` rockets); with ``until_decided`` 1, 2, 4, ... chunks, so that a cell
    settled early flies little beyond its deciding chunk and a long one flies full batches."""
    chunks = [(k, rows, k * chunk_size) for k, rows in _chunks(n, chunk_size)]
    fit = max(1, flight.MAX_BATCH // max(chunk_size, 1))
    size = 1 if until_decided else fit
    while chunks:
        yield chunks[:size]
        chunks = chunks[size:]
        size = min(2 * size, fit)


def fly_cell(inputs: runner.Inputs, plan: Plan, direction_deg: float, speed_mps: float) -> dict:
    """Fly one cell and return its record (``cells/cell-DDD-SS.json``).

    Returns
    -------
    dict
        ``direction_deg``, ``speed_mps``, ``n`` (rockets flown), ``decision`` (with
        ``until_decided``: "go", "no-go" or None when not settled at ``n``), ``go`` (bool),
        ``scenarios``: per scenario ``n``, ``outside_count``, ``probability``, ``upper_95``,
        ``go``, ``margin_99_m`` (None without an ok landing), ``center_east_m``,
        ``center_north_m`` (mean ok landing [m]).
    """
    env = dataclasses.replace(inputs.env, wind=cell_wind(inputs, direction_deg, speed_mps))
    site_cfg = config.to_dict(inputs.site)
    poly = range_boundary.polygon(stats.boundary_enu(site_cfg))
    scenarios = list(inputs.vehicle.landing_scenarios)
    outside = dict.fromkeys(scenarios, 0)
    kept = dict.fromkeys(scenarios, 0)  # a body's rockets that never released it: left out
    points = {s: [] for s in scenarios}
    n = 0
    decision = None
    for batch in _batches(plan.n, plan.chunk_size, plan.until_decided):
        # judged chunk by chunk as before: the chunks of a batch after the deciding one are
        # flown but not counted, so the cell is the same whatever the batching
        flown = runner.fly_chunks_together(inputs, plan.entropy, batch, plan.sampler, env,
                                           with_members=False)
        for (_, rows, _), (_, res, _) in zip(batch, flown):
            ascent_ok = res.status_names() == "ok"
            for s in scenarios:
                east = np.asarray(res.columns[f"landing_{s}_east_m"], dtype=float)
                north = np.asarray(res.columns[f"landing_{s}_north_m"], dtype=float)
                status = res.status_names(s)
                out, never = runner.landings_outside(poly, east, north, status)
                outside[s] += out
                kept[s] += never
                keep = (status == "ok") & ascent_ok & np.isfinite(east) & np.isfinite(north)
                points[s].append(np.column_stack([east[keep], north[keep]]))
            n += rows
            if plan.until_decided:
                decision = sequential.decide([outside[s] for s in scenarios],
                                             [n - kept[s] for s in scenarios], plan.max_outside,
                                             plan.alpha)
                if decision is not None:
                    break
        if decision is not None:
            break
    blocks = {}
    for s in scenarios:
        xy = np.concatenate(points[s]) if points[s] else np.zeros((0, 2))
        k, n_s = outside[s], n - kept[s]
        upper, go = cell_bound(k, n_s, plan, len(scenarios))
        blocks[s] = {"n": n_s, "outside_count": k, "probability": k / max(n_s, 1),
                     "upper_95": upper, "go": bool(go), **_ellipse_margin(xy, poly, site_cfg)}
    go = all(b["go"] for b in blocks.values())
    return {"direction_deg": float(direction_deg), "speed_mps": float(speed_mps), "n": n,
            "decision": decision, "go": go, "scenarios": blocks}


def cell_bound(k: int, n: int, plan: Plan, n_scenarios: int) -> tuple[float, bool]:
    """One scenario's 95 % upper bound on P(outside) after ``k`` of ``n`` rockets counted
    outside, and whether it is GO: Clopper-Pearson's at most ``plan.max_outside`` with a fixed
    ``n``; with ``until_decided`` the anytime-valid bound at alpha / ``n_scenarios``, below it
    (as :func:`dispersion.sequential.decide` settles GO)."""
    if plan.until_decided:
        upper = float(sequential.confidence_sequence(k, n, plan.alpha / n_scenarios,
                                                     plan.max_outside)[1])
        return upper, upper < plan.max_outside
    upper = stats.clopper_pearson_upper(k, n)
    return upper, upper <= plan.max_outside


def zero_outside_needs(plan: Plan, n_scenarios: int) -> int:
    """The smallest ``n`` at which a cell with no rocket outside is GO (:func:`cell_bound`):
    with a fixed ``n`` the N of ``dispersion check``'s "too few rockets" hint (2995 at 1e-3),
    with ``until_decided`` the anytime-valid bound's (about 6,100 at 1e-3 for three scenarios).
    Both bounds fall as ``n`` grows with none outside: doubling, then bisection."""
    def go(n):
        return cell_bound(0, n, plan, n_scenarios)[1]

    hi = 1
    while not go(hi):
        hi *= 2
    lo = hi // 2  # not GO (or 0)
    while hi - lo > 1:
        mid = (lo + hi) // 2
        lo, hi = (lo, mid) if go(mid) else (mid, hi)
    return hi


def _ellipse_margin(xy: np.ndarray, poly, site_cfg: dict) -> dict:
    """Mean ok landing [m] and the 99 % containment ellipse's margin to the boundary [m] (None
    without an ok landing); the ellipse as ``stats.summarize`` builds it."""
    if xy.shape[0] == 0:
        return {"margin_99_m": None, "center_east_m": None, "center_north_m": None}
    blk = stats.cloud_ellipses(xy[:, 0], xy[:, 1], site_cfg)
    e99 = next(e for e in blk["ellipses"] if e["p"] == 0.99)
    margin = range_boundary.ellipse_margin_m(poly, e99["center_east_m"], e99["center_north_m"],
                                             e99["semi_major_m"], e99["semi_minor_m"],
                                             e99["orientation_deg"])
    return {"margin_99_m": float(margin), "center_east_m": blk["center_east_m"],
            "center_north_m": blk["center_north_m"]}


# ---------------------------------------------------------------------------------------------
# the table


def max_go_speeds(cells: list[dict], directions, speeds) -> dict[str, float | None]:
    """Per direction (key ``"30"``): the largest speed S of the grid such that S and every
    smaller speed of the grid are GO in every scenario; None when the smallest speed is NO-GO.

    ``cells`` are cell records (:func:`fly_cell`) with ``direction_deg``, ``speed_mps``, ``go``.
    Monotonicity in speed is not assumed: a NO-GO cell caps the limit below it even if a faster
    cell is GO again.
    """
    go = {(c["direction_deg"], c["speed_mps"]): c["go"] for c in cells}
    out = {}
    for d in directions:
        limit = None
        for s in sorted(speeds):
            if not go.get((d, s), False):
                break
            limit = s
        out[_key(d)] = limit
    return out


def _where(cells: list[dict], directions) -> str:
    """Where some cells are, by speed: ``0 m/s from every direction; 2 m/s from 0, 30 deg``."""
    by = {}
    for c in cells:
        by.setdefault(c["speed_mps"], []).append(c["direction_deg"])
    parts = []
    for s in sorted(by):
        ds = sorted(by[s])
        every = len(ds) == len(directions) > 1
        parts.append(f"{_key(s)} m/s from "
                     + ("every direction" if every else ", ".join(map(_key, ds)) + " deg"))
    return "; ".join(parts)


def notes(cells: list[dict], plan: Plan, directions, need: int) -> list[str]:
    """What a NO-GO that is the rockets' number, not the wind, must say (``run`` and ``check``
    say it too): NO-GO cells with no rocket outside, and ``need`` (:func:`zero_outside_needs`);
    with ``until_decided`` the cells not settled at ``plan.n``. Empty when there are none."""
    zero = [c for c in cells if not c["go"]
            and all(b["outside_count"] == 0 for b in c["scenarios"].values())]
    hint = f"too few rockets to show it: zero outside needs -n >= {need:,}"
    if not plan.until_decided:
        return [f"{len(zero)} NO-GO cell(s) with no rocket outside ({_where(zero, directions)}): "
                f"{hint}"] if zero else []
    unsettled = [c for c in cells if c.get("decision") is None and not c["go"]]
    if not unsettled:
        return []
    text = (f"{len(unsettled)} cell(s) not settled after -n {plan.n:,} rockets "
            f"({_where(unsettled, directions)}), so NO-GO")
    zero = [c for c in zero if c.get("decision") is None]
    if zero and len(zero) == len(unsettled):
        return [f"{text}, with no rocket outside: {hint} (the anytime-valid bound)"]
    text += "; a larger -n may settle them"
    if zero:
        text += (f"; {len(zero)} of them with no rocket outside ({_where(zero, directions)}): "
                 f"{hint} (the anytime-valid bound)")
    return [text]


def build_result(inputs, plan: Plan, run_id: str, directions, speeds, cells: list[dict]) -> dict:
    """``limits.json``: the grid, one entry per cell and scenario, the per-direction limits,
    ``zero_outside_needs_n`` and the ``notes`` (:func:`notes`)."""
    by = {(c["direction_deg"], c["speed_mps"]): c for c in cells}
    entries = []
    for d in directions:
        for s in speeds:
            c = by[(d, s)]
            for scen, b in c["scenarios"].items():
                entries.append({"direction_deg": d, "speed_mps": s, "scenario": scen,
                                **{k: b[k] for k in CELL_KEYS[3:]}})
    need = zero_outside_needs(plan, len(inputs.vehicle.landing_scenarios))
    return {
        "run_id": run_id, "kind": "limits", "version": __version__,
        "created": _dt.datetime.now(_dt.timezone.utc).isoformat(timespec="seconds"),
        "rocket": inputs.rocket.name, "site": inputs.site.name,
        "wind_shape": wind_shape(inputs),
        "seed_entropy": plan.entropy, "sampler": plan.sampler, "n": plan.n,
        "chunk_size": plan.chunk_size, "max_outside": plan.max_outside,
        "until_decided": plan.until_decided,
        "bound": "anytime-valid" if plan.until_decided else "clopper-pearson",
        "bound_method": (sequential.METHOD if plan.until_decided else
                         "one-sided 95 % Clopper-Pearson upper bound at fixed n"),
        "scenarios": list(inputs.vehicle.landing_scenarios),
        "directions_deg": list(directions), "speeds_mps": list(speeds),
        "cells": entries,
        "max_go_speed_mps": max_go_speeds(cells, directions, speeds),
        "max_go_speed_definition": "the largest speed of the grid that is GO in every scenario "
                                   "with every smaller speed of the grid GO too; null when the "
                                   "smallest speed is NO-GO; the grid's top speed means the "
                                   "limit was not reached: every speed flown is GO",
        "zero_outside_needs_n": need,
        "notes": notes(cells, plan, directions, need),
    }


def _column(values: list, dtype) -> pa.Array:
    """A column of the table from Python values, None as null."""
    valid = np.array([v is not None for v in values], dtype=bool)
    if dtype is str:
        names = list(dict.fromkeys(v for v in values if v is not None))
        codes = np.array([0 if v is None else names.index(v) for v in values], dtype=np.int32)
        return rundir.to_arrow(codes, names, valid=None if valid.all() else valid)
    data = np.array([0 if v is None else v for v in values], dtype=dtype)
    return rundir.to_arrow(data, valid=None if valid.all() else valid)


def _table(result: dict) -> pa.Table:
    cols = {k: [e[k] for e in result["cells"]] for k in CELL_KEYS}
    types = {"scenario": str, "n": np.int64, "outside_count": np.int64, "go": np.bool_}
    arrays = {k: _column(v, types.get(k, np.float64)) for k, v in cols.items()}
    arrays["bound"] = _column([result["bound"]] * len(result["cells"]), str)
    meta = {"dispersion.run_id": result["run_id"], "dispersion.version": __version__,
            "dispersion.units": json.dumps(UNITS)}
    return pa.table(arrays).replace_schema_metadata(meta)


def _worst(result: dict) -> dict:
    """Per (direction, speed): [GO in every scenario, the largest upper bound, the smallest 99 %
    ellipse margin [m] (None without one)]."""
    worst = {}
    for e in result["cells"]:
        w = worst.setdefault((e["direction_deg"], e["speed_mps"]), [True, 0.0, None])
        w[0] &= e["go"]
        w[1] = max(w[1], e["upper_95"])
        if e["margin_99_m"] is not None:
            w[2] = e["margin_99_m"] if w[2] is None else min(w[2], e["margin_99_m"])
    return worst


def bound_text(upper: float, threshold: float) -> str:
    """An upper bound as the table and the page print it: 3 significant figures (``9.98e-04``),
    or as many more as it takes not to print the threshold itself for a bound that is not it
    (``1.0004e-03`` against 1e-3), so that a bound never reads as the threshold."""
    for digits in range(2, 17):
        text = f"{upper:.{digits}e}"
        if upper == threshold or float(text) != threshold:
            break
    return text


def limit_text(limit: float | None, speeds) -> str:
    """A direction's limit [m/s] as printed: ``8``, ``none``, or ``12 (grid top: not reached)``
    when it is the grid's top speed (GO up to the fastest wind flown; the limit lies above)."""
    if limit is None:
        return "none"
    return _key(limit) + (" (grid top: not reached)" if limit == max(speeds) else "")


def format_table(result: dict) -> str:
    """The printed table: a row per direction, a column per speed, GO / NO and the worst
    scenario's upper bound (:func:`bound_text`), then the direction's limit
    (:func:`limit_text`), and the notes (:func:`notes`)."""
    worst = _worst(result)
    mo = result["max_outside"]
    head = (f"{'from [deg]':>10} | " + " | ".join(f"{_key(s) + ' m/s':>11}"
                                                  for s in result["speeds_mps"])
            + " | limit [m/s]")
    lines = [f"launch-commit wind limits: {result['rocket']} at {result['site']}, "
             f"P(outside) {result['bound']} 95 % upper bound <= {mo:g} in "
             f"every scenario ({', '.join(result['scenarios'])})", head, "-" * len(head)]
    for d in result["directions_deg"]:
        row = []
        for s in result["speeds_mps"]:
            go, up, _ = worst[(d, s)]
            row.append(f"{('GO ' if go else 'NO ') + bound_text(up, mo):>11}")
        limit = limit_text(result["max_go_speed_mps"][_key(d)], result["speeds_mps"])
        lines.append(f"{_key(d):>10} | " + " | ".join(row) + " | " + limit)
    lines.append("limit: the largest speed that is GO with every smaller speed GO too (grid top: "
                 "GO up to the fastest wind flown); the bound shown is the worst scenario's")
    lines += [f"note: {x}" for x in result.get("notes", [])]
    return "\n".join(lines)


# ---------------------------------------------------------------------------------------------
# the HTML page

#: The most a cell reaches on the map from its own wind, half the default grid's steps: the
#: default grid fills the disc, a coarser one leaves blank the winds that were not flown.
SECTOR_HALF_DEG = 15.0  # [deg]
RING_HALF_MPS = 1.0  # [m/s]


def _extent(values, circular: bool, cap: float):
    """Lower and upper edge of each grid value's cell on the map: half-way to its neighbours
    (round the circle for directions), at most ``cap`` from the value, speeds not below 0."""
    v = np.asarray(values, dtype=float)
    if circular:
        gaps = np.diff(np.concatenate([v, v[:1] + 360.0])) / 2
        below, above = np.roll(gaps, 1), gaps
    else:
        gaps = np.diff(v) / 2
        below, above = np.concatenate([[cap], gaps]), np.concatenate([gaps, [cap]])
    lo, hi = v - np.minimum(below, cap), v + np.minimum(above, cap)
    return (lo, hi) if circular else (np.maximum(lo, 0.0), hi)


def _touch(a: float, b: float) -> bool:
    """Whether two directions [deg] are the same edge on the circle."""
    return math.isclose((a - b + 180.0) % 360.0 - 180.0, 0.0, abs_tol=1e-9)


def polar_figure(result: dict):
    """The polar heat map (a matplotlib Figure): angle = direction the wind blows from (north
    up, clockwise), radius = speed, colour = worst scenario's upper bound on P(outside) (log
    scale, the threshold marked on the colour bar). Only the flown cells are drawn, each over
    the winds nearer its own than its neighbours' and at most :data:`SECTOR_HALF_DEG` and
    :data:`RING_HALF_MPS` from it; the rest stays blank. The GO region is outlined in black
    and NO-GO cells are marked with a cross."""
    plt = report_mod.pyplot()
    from matplotlib.colors import LogNorm  # delayed: with pyplot, only when a figure is drawn

    dirs, speeds, mo = result["directions_deg"], result["speeds_mps"], result["max_outside"]
    worst = _worst(result)
    dlo, dhi = _extent(dirs, True, SECTOR_HALF_DEG)
    slo, shi = _extent(speeds, False, RING_HALF_MPS)
    vmin = min(max(min(w[1] for w in worst.values()), 1e-6), mo / 10)  # the threshold on the bar
    norm = LogNorm(vmin=vmin, vmax=1.0)
    cmap = plt.get_cmap("viridis_r")
    fig = plt.figure(figsize=(7.0, 6.2))
    ax = fig.add_subplot(projection="polar")
    ax.set_theta_zero_location("N")
    ax.set_theta_direction(-1)

    def go(i, j):
        return worst[(dirs[i % len(dirs)], speeds[j])][0]

    for i, d in enumerate(dirs):
        th = np.radians(np.linspace(dlo[i], dhi[i], 16))
        for j, s in enumerate(speeds):
            ax.fill_between(th, slo[j], shi[j], color=cmap(norm(max(worst[(d, s)][1], vmin))),
                            linewidth=0)
            if not go(i, j):
                ax.plot([math.radians(d)], [(slo[j] + shi[j]) / 2], "x", color="red", ms=6)
                continue
            # the GO outline: every edge but one shared with a GO cell touching it
            if j == 0 or not (go(i, j - 1) and math.isclose(shi[j - 1], slo[j])):
                ax.plot(th, np.full(th.shape, slo[j]), "k-", lw=1.6)
            if j == len(speeds) - 1 or not (go(i, j + 1) and math.isclose(shi[j], slo[j + 1])):
                ax.plot(th, np.full(th.shape, shi[j]), "k-", lw=1.6)
            n = len(dirs)
            if not (go(i - 1, j) and _touch(dhi[(i - 1) % n], dlo[i])):
                ax.plot([math.radians(dlo[i])] * 2, [slo[j], shi[j]], "k-", lw=1.6)
            if not (go(i + 1, j) and _touch(dhi[i], dlo[(i + 1) % n])):
                ax.plot([math.radians(dhi[i])] * 2, [slo[j], shi[j]], "k-", lw=1.6)
    ax.set_ylim(0, shi[-1] * 1.04)  # room for the GO outline at the outer edge
    ax.set_title("worst-scenario 95 % upper bound on P(outside)\nangle: wind from [deg]; "
                 "radius: surface wind speed [m/s]\nblack outline: GO; x: NO-GO; blank: not "
                 "flown", fontsize=9)
    sm = plt.cm.ScalarMappable(norm=norm, cmap=cmap)
    bar = fig.colorbar(sm, ax=ax, pad=0.1, shrink=0.8,
                       label=f"P(outside) upper bound (red line: the threshold, {mo:g})")
    bar.ax.axhline(mo, color="red", lw=2)
    return fig


def render_html(result: dict) -> str:
    """``limits.html``: the polar heat map, the notes and a printable GO / NO-GO table
    (escaped)."""
    png = base64.b64encode(report_mod.png_bytes(polar_figure(result))).decode("ascii")
    worst = _worst(result)
    mo = result["max_outside"]
    heads = "".join(f"<th>{report_mod.escape(_key(s))} m/s</th>" for s in result["speeds_mps"])
    rows = []
    for d in result["directions_deg"]:
        tds = []
        for s in result["speeds_mps"]:
            go, up, m = worst[(d, s)]
            mtxt = "" if m is None else f"<br><small>{m:,.0f} m</small>"
            tds.append(f"<td class='{'go' if go else 'no'}'>{'GO' if go else 'NO-GO'}<br>"
                       f"<small>{bound_text(up, mo)}</small>{mtxt}</td>")
        limit = limit_text(result["max_go_speed_mps"][_key(d)], result["speeds_mps"])
        rows.append(f"<tr><th>{report_mod.escape(_key(d))}</th>{''.join(tds)}<td><b>"
                    f"{report_mod.escape(limit)}</b></td></tr>")
    notes_html = "".join(f"\n<p class='note'><b>Note:</b> {report_mod.escape(x)}.</p>"
                         for x in result.get("notes", []))
    n_text = (f"up to {result['n']:,} rockets per cell, stopping once settled"
              if result["until_decided"] else f"{result['n']:,} rockets per cell")
    return f"""<!DOCTYPE html>
<html lang="en"><head><meta charset="utf-8"><title>Wind limits: {report_mod.escape(result['rocket'])}</title>
<style>body{{font-family:sans-serif;max-width:60em;margin:1em auto}}
table{{border-collapse:collapse}}td,th{{border:1px solid #888;padding:2px 6px;text-align:center}}
td.go{{background:#d9f2d9}}td.no{{background:#f6d0d0}}p.note{{background:#fff3cd;padding:4px}}
@media print{{img{{max-width:100%}}body{{margin:0}}}}</style></head><body>
<h1>Launch-commit wind limits</h1>
<p>{report_mod.escape(result['rocket'])} at {report_mod.escape(result['site'])}. Run {report_mod.escape(result['run_id'])},
dispersion {report_mod.escape(result['version'])}, seed entropy {report_mod.escape(result['seed_entropy'])},
{report_mod.escape(n_text)}; the same rockets in every cell (common random numbers).</p>
<p>Wind: {report_mod.escape(result['wind_shape'])}; direction is where the surface wind blows from.
GO: every scenario's ({report_mod.escape(', '.join(result['scenarios']))}) 95 % upper bound on P(outside)
({report_mod.escape(result['bound'])}) is at most {report_mod.escape(f"{mo:g}")}; a rocket without an ok
landing counts as outside.</p>{notes_html}
<img src="data:image/png;base64,{png}" alt="polar heat map of the wind limits">
<h2>Table</h2>
<p>Rows: wind from [deg]; columns: surface wind speed. Each cell: GO / NO-GO, the worst
scenario's upper bound (3 significant figures), and the smallest 99 % ellipse margin to the
boundary over the scenarios (negative: the ellipse crosses it). Limit:
{report_mod.escape(result['max_go_speed_definition'])}.</p>
<table><tr><th>from [deg]</th>{heads}<th>limit [m/s]</th></tr>
{chr(10).join(rows)}
</table></body></html>
"""


# ---------------------------------------------------------------------------------------------
# the command


def _manifest(inputs, plan: Plan, run_id, directions, speeds) -> dict:
    return {"kind": "limits", "run_id": run_id, "version": __version__,
            "code_sha256": runner.code_digest(),
            "created": _dt.datetime.now(_dt.timezone.utc).isoformat(timespec="seconds"),
            "digests": inputs.digests(), "rocket_path": str(inputs.rocket.path),
            "site_path": str(inputs.site.path),
            "wind_file": str(inputs.wind_file) if inputs.wind_file else None,
            "wind_time": inputs.wind_time,
            "plan": dataclasses.asdict(plan), "directions_deg": directions,
            "speeds_mps": speeds}


def _cell_digest(manifest: dict) -> str:
    keep = {k: manifest[k] for k in ("code_sha256", "digests", "plan", "wind_time")}
    return hashlib.sha256(json.dumps(keep, sort_keys=True).encode()).hexdigest()


#: The flags a resumed run takes from its manifest and refuses to change, with where the
#: manifest keeps each (a top-level key, or a key of its ``plan``).
RESUMED = (("--directions", "directions_deg"), ("--speeds", "speeds_mps"), ("-n", "n"),
           ("--chunk-size", "chunk_size"), ("--sampler", "sampler"), ("--seed", "entropy"),
           ("--max-outside", "max_outside"), ("--until-decided", "until_decided"))


def _shown(value) -> str:
    """A flag's value as a message shows it: a grid as a comma list, on / off for a switch."""
    if isinstance(value, bool):
        return "on" if value else "off"
    if isinstance(value, list):
        return ",".join(_key(v) for v in value)
    return _key(value) if isinstance(value, float) else str(value)


def _read_manifest(mpath: Path) -> dict:
    """The manifest of a limits run to resume, with the values of :data:`RESUMED` under
    ``"flags"``; ConfigError naming the file when there is none or it is not one."""
    try:
        old = json.loads(mpath.read_text())
    except (OSError, ValueError) as exc:
        raise ConfigError(f"{mpath}: cannot resume: no readable limits manifest "
                          f"({type(exc).__name__})") from None
    if not isinstance(old, dict) or old.get("kind") != "limits":
        raise ConfigError(f"{mpath}: cannot resume: not a `dispersion limits` run")
    try:
        old["flags"] = {flag: old[key] if key in old else old["plan"][key]
                        for flag, key in RESUMED}
    except (KeyError, TypeError) as exc:
        raise ConfigError(f"{mpath}: cannot resume: unreadable manifest (no {exc})") from None
    missing = sorted({"rocket_path", "site_path", "wind_file", "wind_time"} - set(old))
    if missing:
        raise ConfigError(f"{mpath}: cannot resume: unreadable manifest (no {missing[0]})")
    return old


def _check_resume(old: dict, inputs, mpath: Path) -> None:
    """Refuse to resume with input files, code or --wind-time other than the run's."""
    now = inputs.digests()
    names = {"rocket": f"rocket file {inputs.rocket.path}",
             "site": f"site file {inputs.site.path}", "wind": "--wind file"}
    for key in sorted(set(old.get("digests") or {}) | set(now)):
        there, here = (old.get("digests") or {}).get(key), now.get(key)
        if there != here:
            raise ConfigError(f"{mpath}: cannot resume: the {names.get(key, key)} differs from "
                              f"the run's (sha256 {there or 'none'} there, {here or 'none'} now)")
    if old.get("code_sha256") != runner.code_digest():
        raise ConfigError(f"{mpath}: cannot resume: the dispersion code differs from the run's "
                          f"(version {old.get('version')} there, {__version__} now)")
    if old.get("wind_time") != inputs.wind_time:
        raise ConfigError(f"{mpath}: cannot resume: --wind-time differs from the run's "
                          f"({old.get('wind_time')} there, {inputs.wind_time} now)")


def limits(rocket_path=None, site_path=None, directions=None, speeds=None, n=None, seed=None,
           jobs=1, chunk_size=None, out_dir="results", run_id=None, resume=False, sampler=None,
           wind_file=None, wind_time=None, until_decided=None, max_outside=None, report=True,
           progress=None, backend="loky", scheduler=None) -> tuple[Path, dict]:
    """Fly the wind-limit grid and write ``out_dir/<run_id>/`` (``limits.json``,
    ``limits.parquet``, ``limits.html``, ``cells/``, ``inputs/``). Returns (run dir, result).

    ``directions``, ``speeds``, ``n``, ``seed``, ``chunk_size``, ``sampler``, ``max_outside``
    and ``until_decided`` left at None take their defaults (:data:`DEFAULT_DIRECTIONS`,
    :data:`DEFAULT_SPEEDS`, ``runner.run_sizes``'s, fresh entropy, 1e-3, off); when resuming
    they take the run's manifest's, as do the rocket, site and wind files, and one given must
    match the manifest's (ConfigError naming the flag otherwise: a resumed run finishes the
    table it started, never another). Every check is done before anything is written;
    ConfigError on bad input (no range boundary, bad grid flags, a resume that does not match
    its run).
    """
    if resume and run_id is None:
        raise ConfigError("--resume: needs the --run-id of the limits run to resume")
    if run_id is not None:
        runner.check_run_id(run_id)
    out_dir = Path(out_dir)
    given = {"--directions": None if directions is None else
             parse_grid(directions, "--directions", directions=True),
             "--speeds": None if speeds is None else
             parse_grid(speeds, "--speeds", directions=False),
             "-n": n, "--chunk-size": chunk_size, "--sampler": sampler, "--seed": seed,
             "--max-outside": None if max_outside is None else float(max_outside),
             "--until-decided": None if until_decided is None else bool(until_decided)}
    old = None
    if resume:
        mpath = out_dir / run_id / "manifest.json"
        old = _read_manifest(mpath)
        rocket_path = rocket_path or old["rocket_path"]
        site_path = site_path or old["site_path"]
        wind_file = wind_file or old["wind_file"]
        wind_time = wind_time or old["wind_time"]
        for flag, value in given.items():
            there = old["flags"][flag]
            if value is not None and value != there:
                raise ConfigError(f"{mpath}: cannot resume: {flag} differs from the run's "
                                  f"({_shown(there)} there, {_shown(value)} now); leave it "
                                  f"out to finish the run as it was started")
            given[flag] = there
    dirs = given["--directions"] or parse_grid(DEFAULT_DIRECTIONS, "--directions",
                                               directions=True)
    spds = given["--speeds"] or parse_grid(DEFAULT_SPEEDS, "--speeds", directions=False)
    seed = given["--seed"]
    max_outside = 1e-3 if given["--max-outside"] is None else given["--max-outside"]
    until_decided = bool(given["--until-decided"])
    if backend not in ("loky", "dask"):
        raise ConfigError(f"--backend: {backend!r} is not one of loky, dask")
    if scheduler is not None and backend != "dask":
        raise ConfigError("--scheduler: only used with --backend dask")
    if scheduler is not None:
        runner.probe_scheduler(scheduler)
    n, chunk_size, sampler = runner.run_sizes(given["-n"], given["--chunk-size"],
                                              given["--sampler"], jobs, until_decided,
                                              "rockets per cell")
    if seed is not None and seed < 0:
        raise ConfigError(f"--seed: must be a non-negative integer, got {seed}")
    if not 0.0 < max_outside < 1.0:
        raise ConfigError(f"--max-outside: must be in (0, 1), got {max_outside!r}")
    if len(dirs) * len(spds) > MAX_CELLS:
        raise ConfigError(f"--directions x --speeds: {len(dirs) * len(spds)} cells, at most "
                          f"{MAX_CELLS}")
    inputs = runner.load_inputs(rocket_path, site_path, wind_file, wind_time)
    if not inputs.site.boundary_deg:
        raise ConfigError(f"{inputs.site.path}: [range] `boundary_deg`: `dispersion limits` "
                          f"needs a range boundary to count landings outside")
    if old is not None:
        _check_resume(old, inputs, mpath)
    cell_wind(inputs, dirs[0], spds[-1])  # a wind that cannot be shaped fails before writing
    # what `run` warns of the wind data (a far station, data stopping below the apogee, ...)
    # holds for the cells' shape too
    nominal = flight.fly(inputs.vehicle, inputs.env, n=1).columns["apogee_altitude_m"][0]
    windinfo.warn(inputs, float(nominal) if np.isfinite(nominal) else None)
    if out_dir.exists() and not out_dir.is_dir():
        raise ConfigError(f"{out_dir}: --out is not a directory")
    entropy = seed if seed is not None else int(np.random.SeedSequence().entropy)
    plan = Plan(entropy, n, chunk_size, sampler, float(max_outside), until_decided)
    if run_id is None:
        base = run_id = "limits-" + runner.default_run_id(inputs)
        for k in range(2, 1000):
            if not (out_dir / run_id).exists():
                break
            run_id = f"{base}-{k}"
    run_dir = out_dir / run_id
    manifest = _manifest(inputs, plan, run_id, dirs, spds)
    if old is not None:
        manifest["created"] = old.get("created", manifest["created"])
    elif run_dir.exists():
        raise ConfigError(f"{run_dir}: a run with this id exists; use --resume to finish it or "
                          f"choose another --run-id")
    try:
        (run_dir / "cells").mkdir(parents=True, exist_ok=True)
    except OSError as exc:
        raise ConfigError(f"{out_dir}: --out cannot hold a run ({exc.strerror})") from None
    rundir.atomic_write_text(run_dir / "manifest.json", json.dumps(manifest, indent=1))
    runner.copy_inputs(run_dir, inputs)
    digest = _cell_digest(manifest)

    done, todo = {}, []
    for d in dirs:
        for s in spds:
            path = run_dir / "cells" / f"{cell_name(d, s)}.json"
            try:
                rec = json.loads(path.read_text())
                if rec.get("digest") == digest:
                    done[(d, s)] = rec
                    continue
            except (OSError, ValueError):
                pass
            todo.append((d, s))
    if resume:
        print(f"dispersion: note: resuming {run_dir}: {len(done)} cell(s) done, "
              f"{len(todo)} to fly", file=sys.stderr)

    def record(rec):
        rec["digest"] = digest
        path = run_dir / "cells" / f"{cell_name(rec['direction_deg'], rec['speed_mps'])}.json"
        rundir.atomic_write_text(path, json.dumps(rec, indent=1, allow_nan=False))
        done[(rec["direction_deg"], rec["speed_mps"])] = rec
        bar.update(1)

    if progress is None:
        progress = sys.stderr.isatty()
    bar = tqdm(total=len(dirs) * len(spds), initial=len(done), unit="cell",
               disable=not progress, desc=run_id, leave=False)
    try:
        if jobs == 1 and backend == "loky":
            for d, s in todo:
                record(fly_cell(inputs, plan, d, s))
        elif todo or backend == "dask":
            # loky processes, or a Dask cluster (local, or --scheduler's) as `run` uses
            context, client = runner.parallel(jobs, backend, scheduler, shared=[inputs])
            try:
                with context:
                    for rec in joblib.Parallel(n_jobs=jobs, return_as="generator_unordered")(
                            joblib.delayed(fly_cell)(inputs, plan, d, s) for d, s in todo):
                        record(rec)
            finally:
                if client is not None:
                    client.close()
    except KeyboardInterrupt:
        print(f"dispersion: interrupted; the finished cells are kept in {run_dir}: "
              f"`dispersion limits --resume --run-id {shlex.quote(run_id)} --out "
              f"{shlex.quote(str(out_dir.absolute()))}` completes the "
              f"table", file=sys.stderr)
        raise
    finally:
        bar.close()
    cells = [done[(d, s)] for d in dirs for s in spds]
    result = rundir.json_clean(build_result(inputs, plan, run_id, dirs, spds, cells))
    rundir.atomic_write_text(run_dir / "limits.json",
                            json.dumps(result, indent=1, allow_nan=False) + "\n")
    buf = io.BytesIO()
    pq.write_table(_table(result), buf, compression="zstd")
    rundir.atomic_write_bytes(run_dir / "limits.parquet", buf.getvalue())
    if report:
        rundir.atomic_write_text(run_dir / "limits.html", render_html(result))
    return run_dir, result
