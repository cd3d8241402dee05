"""Weather members as uncertainty: every rocket flies one whole profile out of a set (issue 12).

A run's wind need not be one profile turned and scaled: it can be drawn from how the weather
varies. A *member* is one profile of wind and air:

- a time step of a NetCDF weather file inside a window (``--wind-window START/END``; every
  step of the file without one), or the file at one instant when the window is a single
  instant (``START/START``) of a file between steps;
- an ensemble member (``number``) of such a file: each time of the window with each number;
- one of several wind files (``--wind-members A B ...``): CSV profiles (flown in the site's
  air), Wyoming soundings or single-instant weather files (flown with their own air).

:func:`load` reads the set once into :class:`~dispersion.wind.WindMember` objects; the
environment tabulates each on its member grid (:meth:`~dispersion.flight.Environment.member_tables`)
and the engine looks each rocket's row up by its member index, so a rocket costs an index, not a
copy of a profile.

:func:`draw` gives the rockets of one chunk their members: a stratified draw, each member
flown equally often over the run (within one rocket) in an order shuffled by a generator
spawned from the chunk's SeedSequence child, so that it depends on the seed and the chunk size
only, never on the number of workers; the other uncertainties' draws are not disturbed (the
same seed gives them the same values with or without members). Equal counts are a stratified
sample of the uniform distribution over members (each rocket's member is uniform; the counts
carry no sampling noise): McKay, Beckman & Conover, *Technometrics* 21 (1979), the Latin
hypercube's stratification for a discrete variable.

:func:`manifest_block` is the record: labels, sources, each member's wind on the report's
heights, and their envelope.
"""

from __future__ import annotations

import math
from pathlib import Path

import numpy as np

from dispersion import atmosphere, weather
from dispersion import wind as wind_mod
from dispersion.errors import ConfigError
from dispersion.wind import WindMember

__all__ = ["resolve", "load", "nominal", "draw", "manifest_block", "envelope",
           "member_kind_words"]

def _weather_members(path, site, window):
    """Members of one weather file: the time steps in the window (or all) x its numbers."""
    path = Path(path)
    times = weather.file_times(path)
    numbers = weather.file_members(path)
    if window is None:
        if len(times) <= 1 and len(numbers) <= 1:
            raise ConfigError(f"{path}: the file holds a single instant and no ensemble; "
                              f"weather members need several time steps or ensemble members")
        chosen = times or [None]
    elif window[0] == window[1]:
        chosen = [window[0]]  # one instant (between steps if need be): its ensemble
    else:
        lo, hi = (weather.parse_time(w) for w in window)
        chosen = [t for t in times if lo <= weather.parse_time(t) <= hi]
        if not chosen:
            span = f"{times[0]} to {times[-1]}" if times else "one instant"
            raise ConfigError(f"{path}: no time step of the file lies in the window "
                              f"{window[0]}/{window[1]} (the file runs {span})")
    requests = [(t, n) for t in chosen for n in numbers]
    profiles = weather.read_profiles(path, site.latitude_deg, site.longitude_deg,
                                     site.elevation_m, requests)
    several = len(numbers) > 1
    out = []
    for p in profiles:
        label = f"{p.time} #{p.number}" if several else p.time
        out.append(WindMember(label, atmosphere.Atmosphere.from_sounding(p, site.elevation_m),
                              p.wind_profile(), {"file": str(path), **p.record()}))
    return out, ("time" if not several else "number" if len(chosen) == 1 else "time_number")


def _file_members(paths, site, site_atmosphere, wind_time):
    """Members from several wind files, one each."""
    paths = [Path(p) for p in paths]
    names = [p.name for p in paths]
    labels = names if len(set(names)) == len(names) else [str(p) for p in paths]
    if len(set(labels)) != len(labels):
        dup = next(x for x in labels if labels.count(x) > 1)
        raise ConfigError(f"{dup}: --wind-members names this file twice")
    out = []
    for path, label in zip(paths, labels):
        wind, air = weather.wind_from_file(path, site.elevation_m, latitude_deg=site.latitude_deg,
                                   longitude_deg=site.longitude_deg, time=wind_time)
        atmos = (atmosphere.Atmosphere.from_sounding(air, site.elevation_m) if air is not None
                 else site_atmosphere)
        out.append(WindMember(label, atmos, wind, {"file": str(path)}))
    return out


def load(site, site_atmosphere, *, weather_file=None, files=None, window=None,
         wind_time=None):
    """The members of a run and what differs between them.

    Parameters
    ----------
    site : SiteConfig
    site_atmosphere : Atmosphere
        The site's own air, flown with CSV members (which carry wind only).
    weather_file : path, optional
        A NetCDF weather file whose time steps in ``window`` (and ensemble members) are the
        members.
    files : sequence of path, optional
        Several wind files, one member each (instead of ``weather_file``).
    window : (start, end) ISO text, optional
        With ``weather_file``: the time steps flown; a single instant (start == end) flies the
        file's ensemble at it.
    wind_time : str, optional
        A weather file among ``files`` is read at this instant.

    Returns
    -------
    (tuple of WindMember, kind) with kind ``"time"``, ``"number"`` (one instant's ensemble),
    ``"time_number"`` (time steps x ensemble members) or ``"file"``.
    """
    if (weather_file is None) == (files is None):
        raise ValueError("give either a weather file or member files")
    if files is not None:
        if window is not None:
            raise ConfigError("--wind-window: only used with the members of one weather file "
                              "(--wind FILE.nc --wind-members)")
        if len(files) < 2:
            raise ConfigError(f"--wind-members: give at least two wind files, got "
                              f"{len(files)}")
        return tuple(_file_members(files, site, site_atmosphere, wind_time)), "file"
    members, kind = _weather_members(weather_file, site, window)
    return tuple(members), kind


def resolve(site, wind_file=None, wind_members=None, wind_window=None):
    """What members a run asks for, from the flags and the site file; None for none.

    ``wind_members``: None (the flag absent), an empty sequence (``--wind-members`` alone: the
    members of the weather file, ``--wind FILE.nc`` or the site's reanalysis ``file``) or
    files. ``wind_window``: ``START/END`` text or None. The flags replace the site's keys.
    Returns {"weather_file": Path | None, "files": [Path] | None, "window": (start, end) |
    None}; ConfigError naming the flag or key when they do not fit together.
    """
    w = site.wind
    window = weather.parse_window(wind_window) if wind_window is not None else None
    if wind_members is None and wind_window is not None and not w.members:
        raise ConfigError("--wind-window: only used with --wind-members (the time steps of a "
                          "weather file flown as members)")
    if wind_members:  # several files
        if wind_file is not None:
            raise ConfigError("--wind-members FILE ...: the members replace --wind; give one "
                              "or the other")
        return {"weather_file": None, "files": [Path(p).resolve() for p in wind_members],
                "window": window}
    if wind_members is not None or (wind_file is None and (w.members or w.model == "members")):
        if wind_file is not None:
            if not weather.is_weather_file(wind_file):
                raise ConfigError(f"{wind_file}: --wind-members without files draws the time "
                                  f"steps of a NetCDF weather file; this is not one (give the "
                                  f"wind files as --wind-members A B ...)")
            return {"weather_file": Path(wind_file), "files": None, "window": window}
        if w.model == "members":
            return {"weather_file": None, "files": list(w.files), "window": window}
        if w.model == "reanalysis":
            return {"weather_file": w.file, "files": None,
                    "window": window if window is not None else w.window}
        raise ConfigError(f"--wind-members: name the weather file with --wind FILE.nc (or "
                          f"[wind] model = \"reanalysis\" in {site.path}), or give wind files "
                          f"as --wind-members A B ...")
    return None


def nominal(request, members, site, wind_time=None):
    """The member the nominal flight flies: the weather file at ``wind_time`` (its first
    ensemble number) when a time is given for a weather file's members, else the first."""
    if request["weather_file"] is None or wind_time is None:
        return members[0]
    path = request["weather_file"]
    number = weather.file_members(path)[0]
    p = weather.read_profile(path, site.latitude_deg, site.longitude_deg, site.elevation_m,
                             wind_time, number)
    for m in members:
        if m.record.get("time") == p.time and m.record.get("number") == p.number:
            return m
    label = p.time if number is None else f"{p.time} #{number}"
    return WindMember(label, atmosphere.Atmosphere.from_sounding(p, site.elevation_m),
                      p.wind_profile(), {"file": str(path), **p.record()})


def draw(seed_sequence: np.random.SeedSequence, first_id: int, n: int, count: int) -> np.ndarray:
    """Member indices of the n rockets first_id, first_id + 1, ... of a chunk.

    Rocket j of the run gets member ``j mod count`` before shuffling, so over the whole run
    every member is flown equally often (within one); the chunk's indices are then shuffled by
    a generator of a child of ``seed_sequence`` (the chunk's SeedSequence child), leaving the
    chunk's own generator, and so every other draw, as it is. Shape (n,), dtype intp.
    """
    rng = np.random.default_rng(seed_sequence.spawn(1)[0])
    return rng.permutation((first_id + np.arange(n, dtype=np.intp)) % count).astype(np.intp)


def envelope(heights_m, east, north) -> dict:
    """The members' wind at each height: speed quantiles (min, 10 %, median, 90 %, max), the
    from-direction of their mean vector, and the circular standard deviation of their
    directions where the speed exceeds 1 m/s (Mardia & Jupp, *Directional Statistics*, 2000,
    sec. 2.3.4: sqrt(-2 ln R), R the mean resultant length of the unit vectors).

    ``east``, ``north``: (members, heights) [m/s]. Returns JSON-ready lists; None where the
    spread is undefined (fewer than two members above 1 m/s).
    """
    east, north = np.asarray(east, float), np.asarray(north, float)
    speed = np.hypot(east, north)
    q = np.quantile(speed, [0.0, 0.1, 0.5, 0.9, 1.0], axis=0)
    _, mean_from = wind_mod.speed_from(east.mean(axis=0), north.mean(axis=0))
    spread = []
    for k in range(speed.shape[1]):
        ok = speed[:, k] > 1.0
        if np.count_nonzero(ok) < 2:
            spread.append(None)
            continue
        ue, un = east[ok, k] / speed[ok, k], north[ok, k] / speed[ok, k]
        r = min(math.hypot(ue.mean(), un.mean()), 1.0)
        spread.append(float(math.degrees(math.sqrt(-2.0 * math.log(r)))) if r > 0 else 180.0)
    return {"height_agl_m": [float(h) for h in heights_m],
            "speed_min_mps": q[0].tolist(), "speed_p10_mps": q[1].tolist(),
            "speed_median_mps": q[2].tolist(), "speed_p90_mps": q[3].tolist(),
            "speed_max_mps": q[4].tolist(),
            "mean_from_deg": np.atleast_1d(mean_from).tolist(), "direction_spread_deg": spread}


def manifest_block(env, kind, heights_m, *, window=None, nominal=None) -> dict:
    """``manifest["wind"]["members"]``: kind, count, labels, the nominal member, window,
    sources, each member's wind (and air, for weather members) on ``heights_m`` as the engine
    interpolates it (its member table), their :func:`envelope`, and each member's record."""
    tables = env.member_tables()
    grid = env.member_grid()
    h = np.asarray(heights_m, float)
    east = np.stack([np.interp(h, grid, t[4]) for t in tables])
    north = np.stack([np.interp(h, grid, t[5]) for t in tables])
    speed, from_deg = wind_mod.speed_from(east, north)
    temperature = None
    if kind != "file" or any(m.atmosphere.level_altitude_m.size for m in env.members):
        temperature = [np.atleast_1d(m.atmosphere.state(env.elevation_m + h)[0]).tolist()
                       for m in env.members]
    labels = [m.label for m in env.members]
    sources = list(dict.fromkeys(m.record.get("file", "") for m in env.members))
    return {"kind": kind, "count": len(labels), "labels": labels,
            "nominal": nominal if nominal is not None else labels[0],
            "window": list(window) if window is not None else None, "sources": sources,
            "grid_step_m": env.member_step_m,
            "profiles": {"height_agl_m": h.tolist(), "speed_mps": np.atleast_2d(speed).tolist(),
                         "from_deg": np.atleast_2d(from_deg).tolist(),
                         "temperature_k": temperature},
            "envelope": envelope(h, east, north),
            "records": [m.record for m in env.members]}


_MEMBER_KINDS = {"time": ("time step", "time steps"),
                 "number": ("ensemble member", "ensemble members"),
                 "time_number": ("time step of one ensemble member",
                                 "time steps x ensemble members"),
                 "file": ("wind file", "wind files")}


def member_kind_words(kind, count=2):
    """What a run's weather members are, in words (``"time steps"``, ``"ensemble member"``, ...);
    ``kind`` as in ``manifest["wind"]["members"]["kind"]``, singular when count is 1."""
    one, many = _MEMBER_KINDS.get(kind, ("weather member", "weather members"))
    return one if count == 1 else many

