"""The wind a run flies, for the record: where it came from, the profile as flown, and whether
the wind data can describe this flight (SPEC 3.3, 3.4, 3.5; issue 9 items 1 and 2).

:func:`describe` returns the manifest's ``wind`` block::

    {"description": str, "source": "site" | "file",
     "kind": "constant" | "power_law" | "profile" | "sounding" | "reanalysis",
     "path": str | None, "sha256": str | None,
     "station": {"id", "number", "name", "latitude_deg", "longitude_deg", "elevation_m",
                 "time"} | None,
     "weather": {"time", "number", "latitude_deg", "longitude_deg",
                 "grid_points": [{"latitude_deg", "longitude_deg", "weight"}, ...],
                 "time_steps": [{"time", "weight"}, ...], "expver", "variables"} | None,
     "header": str | None, "top_agl_m": float | None, "bottom_agl_m": float | None,
     "profile": {"height_agl_m", "speed_mps", "from_deg", "temperature_k" | None,
                 "pressure_pa" | None, "node"},
     "warnings": [str, ...]}

The profile is read from the environment's own table (:class:`dispersion.flight.Environment`,
the 1 m grid the engine interpolates linearly), so it is the nominal wind the rockets flew: no
per-rocket speed scale or direction offset, no turbulence. Its heights are where that wind
changes (:func:`profile_heights`), so that the components interpolated linearly between them
are the flown wind: ``node`` says why each height is there.

What the engine assumes outside the wind data (:meth:`dispersion.wind.WindProfile.east_north`):
the wind is held at the top level's value above the top and at the bottom level's value below
the bottom (``numpy.interp``); a sounding's or weather file's air follows the 1976 standard
atmosphere shifted to pass through its top level above it
(:meth:`dispersion.atmosphere.Atmosphere.from_sounding`).
The warnings say so in words, naming the file.
"""

from __future__ import annotations

import hashlib
import math
import sys
from pathlib import Path

import numpy as np

from dispersion import geo, members
from dispersion import weather as weather_mod
from dispersion import wind as wind_mod

__all__ = [
    "MAX_STATION_DISTANCE_KM",
    "description",
    "profile_heights",
    "unit_warnings",
    "describe",
    "coverage_warning",
    "print_warnings",
    "warn",
]

#: A sounding's station further than this from the pad draws a warning [km]. Horizontal wind
#: structure at the scales a rocket's drift feels (sea and lake breezes, mountain-valley and
#: slope flows, fronts, convective outflows) is meso-beta scale, 20-200 km (Orlanski, "A
#: rational subdivision of scales for atmospheric processes", Bull. Amer. Meteor. Soc. 56,
#: 1975, pp. 527-530): a station 100 km away, mid-way through that range, may well sit in a
#: different local flow from the pad's. A judgement threshold, not a published limit; a nearer
#: station can still differ over complex terrain.
MAX_STATION_DISTANCE_KM = 100.0

#: The profile table reaches this multiple of the apogee [-] ...
APOGEE_MARGIN = 1.25
#: ... or the top of the wind data when that is at most this much higher again [-]
TOP_STRETCH = 2.0
#: at most this many height steps, at a 1-2-2.5-5 step [m]
MAX_STEPS = 60
_STEPS_M = (1.0, 2.0, 2.5, 5.0)
#: without a known apogee: heights up to the data's top, or this for analytic winds [m]
DEFAULT_TOP_M = 3000.0
MAX_TOP_M = 30000.0
#: a power law's heights below the first even step: its curve is steepest at the ground [m]
GROUND_HEIGHTS_M = (1.0, 2.0, 5.0, 10.0, 20.0, 50.0, 100.0, 200.0, 500.0)
#: at most this many of the wind data's own levels are recorded (evenly thinned beyond) [-]
MAX_DATA_LEVELS = 200
#: why a recorded height is there (``profile["node"]``)
NODES = ("step", "ground", "reference", "data")

#: A wind flown faster than this anywhere in the lowest :data:`GROUND_LAYER_M` draws a warning
#: [m/s]: it is beyond hurricane force at 10 m (Beaufort 12, the top of the scale, begins at
#: 64 kn, 32.7 m/s, mean wind at 10 m) and, even at 100 m, a violent storm at 10 m (28.6 m/s
#: down a 1/7 power law), over four times the 20 mph (8.9 m/s) above which the NAR and NFPA
#: 1127 safety codes forbid a launch. Nobody plans a flight in it, so such a speed near the
#: ground says the file's speeds are not m/s: knots are 1.94 times the m/s figure, mph 2.24,
#: km/h 3.6. A coarse check: a calm day's wind in knots stays below it.
MAX_GROUND_WIND_MPS = 40.0
GROUND_LAYER_M = 100.0
#: A CSV profile whose top lies above this many times the nominal apogee ... [-]
CSV_TOP_RATIO = 4.0
#: ... and above this height draws a warning that its heights may be feet [m]. A CSV profile
#: is typed for the flight it describes (the shipped climatological one, hisar-september.csv,
#: reaches 3.3 times a 3 km apogee); heights in feet read as metres stretch it 3.28 times
#: (0.3048 m to the foot), so one typed in feet to 1.25 times the apogee reads 4.1 times it. A
#: profile of the boundary layer alone (a few hundred metres to 1-2 km deep) is a normal thing
#: to give a small rocket, hence the floor. Soundings and weather files are not checked: their
#: heights come from the file's geopotential and rightly reach 20-30 km over a 3 km flight.
CSV_TOP_MIN_M = 1000.0
FEET_PER_M = 1.0 / 0.3048


def description(site, wind_file=None, wind_time=None) -> str:
    """One line saying what wind a site (or a ``--wind`` file) gives, turbulence included;
    ``wind_time`` (ISO UTC) is the instant flown from a weather file."""
    w = site.wind
    if wind_file is not None and weather_mod.is_weather_file(wind_file):
        text = f"weather file {Path(wind_file).name}" + (f" at {wind_time}" if wind_time else "")
    elif wind_file is not None:
        text = f"from file {Path(wind_file).name}"
    elif w.model == "reanalysis":
        when = wind_time or w.time
        text = f"weather file {w.file.name}" + (f" at {when}" if when else "")
    elif w.model == "constant":
        text = f"constant {w.speed_mps:g} m/s from {w.from_deg:g} deg"
    elif w.model == "power_law":
        text = (f"power law {w.speed_mps:g} m/s at {w.reference_height_m:g} m from "
                f"{w.from_deg:g} deg, exponent {w.exponent:g}")
    elif w.model == "profile":
        text = f"profile {w.profile.name}"
    else:
        text = f"sounding {site.atmosphere.sounding.name}"
    if w.turbulence is not None:
        text += (f"; turbulence {w.turbulence.std_mps:g} m/s, correlation "
                 f"{w.turbulence.correlation_length_m:g} m")
    return text


def _latlon(lat, lon):
    return f"{abs(lat):.2f} {'N' if lat >= 0 else 'S'}, {abs(lon):.2f} {'E' if lon >= 0 else 'W'}"


def _finite(x):
    return x is not None and math.isfinite(float(x))


def _sample_heights(apogee_agl_m, top_agl_m) -> np.ndarray:
    """Uniform heights from the pad: to 1.25 x apogee, stretched to the data's top when that is
    near; at most :data:`MAX_STEPS` steps of a round size."""
    if _finite(apogee_agl_m) and apogee_agl_m > 0:
        want = APOGEE_MARGIN * float(apogee_agl_m)
        if top_agl_m is not None and want < top_agl_m <= TOP_STRETCH * want:
            want = float(top_agl_m)
    elif top_agl_m is not None and top_agl_m > 0:
        want = float(top_agl_m)
    else:
        want = DEFAULT_TOP_M
    want = min(max(want, 10.0), MAX_TOP_M)
    decade = 10.0 ** math.floor(math.log10(want / MAX_STEPS))
    step = next(m * decade * k for k in (1, 10) for m in _STEPS_M
                if want / (m * decade * k) <= MAX_STEPS)
    return np.arange(int(math.ceil(want / step - 1e-9)) + 1) * step


def profile_heights(apogee_agl_m, top_agl_m=None, levels=(), reference_m=None):
    """Heights AGL at which the wind flown is recorded, and why each is there.

    Parameters
    ----------
    apogee_agl_m : float or None
        The nominal apogee above the pad: the heights reach 1.25 times it (or the data's top
        when that is near). [m]
    top_agl_m : float or None
        The wind data's highest level above the pad (None for an analytic wind). [m]
    levels : array_like, shape (K,)
        The wind data's own levels above the pad: those from the pad to the top of the heights
        are recorded (at most :data:`MAX_DATA_LEVELS`, evenly thinned beyond). [m]
    reference_m : float or None
        A power law's reference height: recorded, with :data:`GROUND_HEIGHTS_M` below the
        first even step, where the law curves most. [m]

    Returns
    -------
    heights : ndarray, shape (H,)
        Strictly increasing, from 0 (the pad): even steps of a round size (at most
        :data:`MAX_STEPS`) plus the heights above. [m]
    nodes : list of str, shape (H,)
        ``"data"`` (a level of the wind data), ``"reference"``, ``"ground"`` or ``"step"``.

    Notes
    -----
    Between a wind file's levels the engine interpolates the components linearly, so a line
    through the recorded heights is the wind flown (to its 1 m table). Between the power law's
    recorded heights the chord departs from the curve by less than 0.06 m/s for 4 m/s at 10 m,
    exponent 0.14 (most between 20 and 50 m; tests/test_windinfo.py).
    """
    steps = _sample_heights(apogee_agl_m, top_agl_m)
    top = float(steps[-1])
    nodes = dict.fromkeys(steps.tolist(), "step")
    if reference_m is not None:
        for h in GROUND_HEIGHTS_M:
            if h < steps[1]:
                nodes.setdefault(h, "ground")
        if 0.0 < reference_m <= top:
            nodes[float(reference_m)] = "reference"
    lv = np.asarray(levels, dtype=float)
    lv = lv[(lv >= 0.0) & (lv <= top)]
    if lv.size > MAX_DATA_LEVELS:
        lv = lv[np.unique(np.round(np.linspace(0, lv.size - 1, MAX_DATA_LEVELS)).astype(int))]
    for h in lv.tolist():
        nodes[float(h)] = "data"
    heights = np.array(sorted(nodes))
    return heights, [nodes[h] for h in heights.tolist()]


def _profile(env, heights):
    """The nominal wind (and, for a sounding's air, T and p) at heights AGL, from the
    environment's table as the engine interpolates it."""
    grid = env.grid()
    east = np.interp(heights, grid, env.table[4])
    north = np.interp(heights, grid, env.table[5])
    speed, from_deg = wind_mod.speed_from(east, north)
    temperature = pressure = None
    if env.atmosphere.level_altitude_m.size:  # measured air: worth showing with the wind
        t, p, _ = env.atmosphere.state(env.elevation_m + heights)
        temperature, pressure = np.atleast_1d(t).tolist(), np.atleast_1d(p).tolist()
    return {"height_agl_m": heights.tolist(), "speed_mps": np.atleast_1d(speed).tolist(),
            "from_deg": np.atleast_1d(from_deg).tolist(),
            "temperature_k": temperature, "pressure_pa": pressure}


def _station(sounding) -> dict:
    return {"id": sounding.station_id, "number": sounding.station,
            "name": sounding.station_name, "latitude_deg": sounding.latitude_deg,
            "longitude_deg": sounding.longitude_deg, "elevation_m": sounding.station_elevation_m,
            "time": sounding.observation_time}


def _what(block) -> str:
    return {"sounding": "sounding", "reanalysis": "weather profile"}.get(
        block["kind"], "wind profile")


def coverage_warning(wind_block: dict, apogee_agl_m) -> str | None:
    """A warning when the wind data do not reach the apogee, or lie wholly below the pad.

    Parameters
    ----------
    wind_block : dict
        The manifest's ``wind`` block (:func:`describe`).
    apogee_agl_m : float or None
        The highest apogee to check against, above the pad (after a run: the largest apogee
        flown). [m]

    Returns
    -------
    str or None
        One line naming the file, the data's top, and what the engine assumes above it (the
        top level's wind held; for a sounding also the shifted standard atmosphere); None for
        analytic winds and for data that reach the apogee.
    """
    top = wind_block.get("top_agl_m")
    if top is None:
        return None
    name, what = wind_block.get("path") or wind_block.get("description"), _what(wind_block)
    held = ""
    prof = wind_block.get("profile") or {}
    above = [i for i, h in enumerate(prof.get("height_agl_m") or []) if h >= top]
    if above:
        i = above[0]
        held = f", {prof['speed_mps'][i]:.1f} m/s from {prof['from_deg'][i]:.0f} deg"
    air = ("; the air above its highest temperature level follows the 1976 standard atmosphere "
           "shifted to match that level"
           if wind_block.get("kind") in ("sounding", "reanalysis") else "")
    if top < 0.0:
        return (f"{name}: the {what}'s wind data lie wholly below the pad (its highest wind "
                f"level is {-top:.0f} m below it): the whole flight is flown in that level's "
                f"wind{held}, held constant{air}")
    if not _finite(apogee_agl_m) or top >= float(apogee_agl_m):
        return None
    return (f"{name}: the {what} reaches {top:.0f} m above the pad, below the apogee of "
            f"{float(apogee_agl_m):.0f} m: above {top:.0f} m the wind is held at its top "
            f"level's value{held}{air}")


def _unpack(inputs, env, wind_file, wind_time):
    if isinstance(inputs, tuple):
        return (tuple(inputs) + (None,))[:4]
    if hasattr(inputs, "env"):
        return inputs.site, inputs.env, inputs.wind_file, getattr(inputs, "wind_time", None)
    return inputs, env, wind_file, wind_time


def describe(inputs, apogee_agl_m=None, *, env=None, wind_file=None, wind_time=None) -> dict:
    """The manifest's ``wind`` block: source, station or header, the profile flown, warnings.

    Parameters
    ----------
    inputs : dispersion.runner.Inputs, or tuple (site, env, wind_file[, wind_time]), or SiteConfig
        What the run flies; with a SiteConfig, give ``env`` (and ``wind_file``, ``wind_time``)
        too.
    apogee_agl_m : float or None
        The nominal apogee above the pad: the profile table reaches 1.25 times it, and the
        coverage warning checks it (None: no check). [m]

    Returns
    -------
    dict
        See the module docstring. ``top_agl_m`` / ``bottom_agl_m`` are the highest and lowest
        wind levels above the pad [m] (a sounding's bottom is usually below it: the station
        is lower than the pad); None for constant and power-law winds.

    Notes
    -----
    Warnings: a sounding station more than :data:`MAX_STATION_DISTANCE_KM` from the pad (with
    the great-circle distance); wind data whose lowest level is above the pad (held below it),
    or that stop below the apogee or below the pad (:func:`coverage_warning`); a CSV profile
    whose first height equals the site's elevation (its heights are AGL; MSL given?); numbers
    that look like other units (:func:`unit_warnings`: a storm near the ground, a CSV profile
    far taller than the flight), for the nominal wind and each member file. Missing station
    facts give no warning and no error. A sounding file is read again here for its
    station facts (the environment keeps only its levels), and a weather file
    (:mod:`dispersion.weather`) for its grid points, time steps and variables: ``weather`` is
    :meth:`dispersion.weather.Profile.record`.
    """
    site, env, wind_file, wind_time = _unpack(inputs, env, wind_file, wind_time)
    w = site.wind
    members_kind = getattr(inputs, "members_kind", None)
    number = None
    if members_kind == "file":  # the nominal flight flies the first member file
        wind_file = inputs.member_files[0]
    elif members_kind is not None and wind_time is None:  # the first time step (and number)
        wind_time, number = env.members[0].record["time"], env.members[0].record["number"]
    elif members_kind is not None:
        number = env.members[0].record["number"]
    if wind_file is not None:
        source, path = "file", Path(wind_file)
        kind = ("profile" if path.suffix.lower() == ".csv" else
                "reanalysis" if weather_mod.is_weather_file(path) else "sounding")
    else:
        source, kind = "site", w.model
        path = {"profile": w.profile, "sounding": site.atmosphere.sounding,
                "reanalysis": w.file}.get(kind)
        if kind == "reanalysis" and wind_time is None:
            wind_time = w.time
    sha = hashlib.sha256(path.read_bytes()).hexdigest() if path is not None else None
    station = header = top = bottom = weather = None
    levels, reference = (), None
    if kind in ("profile", "sounding", "reanalysis"):
        levels = env.wind.altitude_agl_m
        top, bottom = float(levels[-1]), float(levels[0])
    elif kind == "power_law":
        reference = float(w.reference_height_m)
    heights, nodes = profile_heights(apogee_agl_m, top, levels, reference)
    if kind == "profile":
        header = env.wind.header
    elif kind == "sounding":
        station = _station(wind_mod.load_wyoming(path))
    elif kind == "reanalysis":
        weather = weather_mod.read_profile(path, site.latitude_deg, site.longitude_deg,
                                           site.elevation_m, wind_time, number).record()
        wind_time = weather["time"]  # the file's one step when no time was given
    block = {"description": description(site, wind_file, wind_time), "source": source,
             "kind": kind, "path": str(path) if path is not None else None, "sha256": sha,
             "station": station, "weather": weather, "header": header, "top_agl_m": top,
             "bottom_agl_m": bottom,
             "profile": _profile(env, heights), "warnings": []}
    block["profile"]["node"] = nodes
    if members_kind is not None:
        block["members"] = members.manifest_block(
            env, members_kind, block["profile"]["height_agl_m"], window=inputs.wind_window,
            nominal=inputs.nominal_member)
        sources = ", ".join(Path(x).name for x in block["members"]["sources"])
        count = len(env.members)
        block["description"] = (f"{count} weather member{'s' if count > 1 else ''} ("
                                f"{members.member_kind_words(members_kind, count)}) of {sources}, one "
                                f"per rocket; nominal: {inputs.nominal_member}")

    warnings = block["warnings"]
    lat, lon = (station or {}).get("latitude_deg"), (station or {}).get("longitude_deg")
    if _finite(lat) and _finite(lon):
        d = float(geo.great_circle_km(site.latitude_deg, site.longitude_deg, lat, lon))
        if d > MAX_STATION_DISTANCE_KM:
            who = " ".join(str(x) for x in (station["number"], station["id"], station["name"])
                           if x) or "station"
            warnings.append(
                f"{path}: the sounding's station {who} ({_latlon(lat, lon)}) is {d:,.0f} km "
                f"from the site {site.name} ({_latlon(site.latitude_deg, site.longitude_deg)}), "
                f"more than {MAX_STATION_DISTANCE_KM:g} km: its wind may not be the pad's; "
                f"is this the right sounding?")
    msl_heights = (kind == "profile" and site.elevation_m != 0.0
                   and abs(bottom - site.elevation_m) <= 0.5)
    if msl_heights:
        warnings.append(
            f"{path}: the first height, {bottom:g} m, equals the site's elevation "
            f"({site.elevation_m:g} m): heights in a wind profile are above the pad (AGL), so "
            f"this wind is flown {site.elevation_m:g} m higher than written; did you give MSL "
            f"heights? Subtract the elevation")
    elif bottom is not None and bottom > 0.0:
        speed, from_deg = env.wind.speed_direction(bottom)
        warnings.append(
            f"{path}: the {_what(block)}'s lowest wind level is {bottom:.0f} m above the pad: "
            f"below it the wind is held at that level's value, {float(speed):.1f} m/s from "
            f"{float(from_deg):.0f} deg")
    top_warning = coverage_warning(block, apogee_agl_m)
    if top_warning is not None:
        warnings.append(top_warning)
    if kind == "power_law" or kind == "constant":
        where = f"{site.path}: [wind]"
    else:
        where = str(path)
    winds = [(where, env.wind, kind == "profile")]
    if members_kind == "file":  # the nominal flies the first file: check the others too
        winds += [(m.record["file"], m.wind, str(m.record["file"]).lower().endswith(".csv"))
                  for m in env.members[1:]]
    for name, profile, typed in winds:
        warnings.extend(unit_warnings(name, profile, apogee_agl_m if typed else None))
    if members_kind is not None:
        short = _members_below(env.members, apogee_agl_m)
        if short:
            warnings.append(
                f"the wind data of {len(short)} of the {len(env.members)} weather members stop "
                f"below the apogee of {float(apogee_agl_m):.0f} m (above their top the wind is "
                f"held at its top value): {', '.join(short)}")
    if weather is not None:
        block["description"] += _grid_text(weather)
    return block


def unit_warnings(name, profile, csv_apogee_agl_m=None) -> list[str]:
    """Warnings for a wind whose numbers look like other units than m and m/s.

    Parameters
    ----------
    name : str
        What to name in the warning: the file, or ``site.toml: [wind]``.
    profile : dispersion.wind.WindProfile
        The wind as flown (held beyond its ends).
    csv_apogee_agl_m : float or None
        For a CSV profile (heights typed by the user), the nominal apogee above the pad: its
        top is checked against it (None: not checked). [m]

    Returns
    -------
    list of str
        A speed over :data:`MAX_GROUND_WIND_MPS` in the lowest :data:`GROUND_LAYER_M` (knots,
        mph or km/h?), and a CSV profile whose top is above :data:`CSV_TOP_RATIO` times the
        apogee and above :data:`CSV_TOP_MIN_M` (feet?).
    """
    out = []
    z = np.arange(int(GROUND_LAYER_M) + 1, dtype=float)  # the engine's 1 m table there
    speed = np.hypot(*profile.east_north(z))
    i = int(np.argmax(speed))
    if speed[i] > MAX_GROUND_WIND_MPS:
        out.append(
            f"{name}: the wind flown reaches {speed[i]:.1f} m/s at {z[i]:.0f} m above the pad, more "
            f"than {MAX_GROUND_WIND_MPS:g} m/s in the lowest {GROUND_LAYER_M:g} m: beyond hurricane "
            f"force (Beaufort 12 begins at 32.7 m/s at 10 m), where no rocket is launched. Are the "
            f"speeds in knots (1 kn = {wind_mod.KNOT_MPS:.3f} m/s), mph (0.447 m/s) or km/h "
            f"(0.278 m/s)? They must be in m/s")
    top = float(profile.altitude_agl_m[-1])
    if (_finite(csv_apogee_agl_m) and csv_apogee_agl_m > 0
            and top > CSV_TOP_RATIO * csv_apogee_agl_m and top > CSV_TOP_MIN_M):
        apogee = float(csv_apogee_agl_m)
        out.append(
            f"{name}: the wind profile reaches {top:,.0f} m above the pad, {top / apogee:.1f} times "
            f"the apogee of {apogee:,.0f} m: a profile written for this flight seldom reaches so "
            f"high. Are its heights in feet? Read as metres, a profile in feet is {FEET_PER_M:.2f} "
            f"times too tall (the wind written for 1,000 ft, 305 m, is flown at 1,000 m). Heights "
            f"must be in metres above the pad")
    return out


def _members_below(members, apogee_agl_m, shown=5) -> list[str]:
    """``label (top m)`` of the members whose wind data stop below the apogee (at most
    ``shown``, then ``and N more``)."""
    if not _finite(apogee_agl_m):
        return []
    short = [f"{m.label} ({float(m.wind.altitude_agl_m[-1]):.0f} m)" for m in members
             if m.wind.altitude_agl_m[-1] < float(apogee_agl_m)]
    return short[:shown] + ([f"and {len(short) - shown} more"] if len(short) > shown else [])


def _grid_text(weather) -> str:
    """``, 39.3897 N 8.2890 W from the grid points 39.25-39.5 N, 8.25-8.5 W (bilinear)``."""
    pts = weather["grid_points"]
    la = sorted({p["latitude_deg"] for p in pts})
    lo = sorted({p["longitude_deg"] for p in pts})

    def span(values, pos, neg):
        if values[0] < 0 <= values[-1]:  # straddles the equator or the meridian
            return " to ".join(f"{abs(v):g} {pos if v >= 0 else neg}" for v in values)
        hemi = pos if values[0] >= 0 else neg
        text = "-".join(f"{abs(v):g}" for v in (values if values[0] >= 0 else values[::-1]))
        return f"{text} {hemi}"

    return (f", {_latlon_fine(weather['latitude_deg'], weather['longitude_deg'])} from the grid "
            f"points {span(la, 'N', 'S')}, {span(lo, 'E', 'W')} (bilinear)")


def _latlon_fine(lat, lon):
    lon = lon - 360.0 if lon > 180.0 else lon
    return f"{abs(lat):.4f} {'N' if lat >= 0 else 'S'} {abs(lon):.4f} {'E' if lon >= 0 else 'W'}"


def print_warnings(warnings, file=None) -> None:
    """Each warning on its own line, ``dispersion: warning: ...``, to stderr."""
    for text in warnings:
        print(f"dispersion: warning: {text}", file=file or sys.stderr)


def warn(inputs, apogee_agl_m, file=None) -> list[str]:
    """For ``fly``: the wind warnings of these inputs at this apogee [m AGL], printed to
    stderr (as ``run`` prints them) and returned."""
    warnings = describe(inputs, apogee_agl_m)["warnings"]
    print_warnings(warnings, file)
    return warnings
