"""Wind: horizontal wind profiles by altitude, wind files, soundings and turbulence.

Directions follow the meteorological convention at the edges: ``from_deg`` is where the wind
blows FROM, degrees clockwise from true north, so a wind from 270 deg blows towards the east and
has a positive east component. Inside, a profile is its east and north components [m/s] at
increasing altitudes above ground level; between nodes the components (not speed and direction)
are interpolated linearly, which never swings the wind through a long way round.

- :class:`WindProfile`, with builders :func:`constant`, :func:`power_law`,
  :func:`load_profile_csv`, and :meth:`Sounding.wind_profile`.
- :func:`load_wyoming` reads a University of Wyoming ``TEXT:LIST`` sounding into a
  :class:`Sounding` (temperature and pressure for :class:`dispersion.atmosphere.Atmosphere`,
  wind for a profile).
- :func:`draw_turbulence` draws altitude-correlated random perturbations, one row per rocket.
"""

from __future__ import annotations

import csv
import datetime as dt
import math
import re
from dataclasses import dataclass, field
from pathlib import Path

import numpy as np

from dispersion.atmosphere import Atmosphere, geometric_from_geopotential
from dispersion.errors import ConfigError

__all__ = [
    "KNOT_MPS",
    "WindProfile",
    "components_from",
    "speed_from",
    "perturb",
    "constant",
    "power_law",
    "load_profile_csv",
    "Sounding",
    "load_wyoming",
    "draw_turbulence",
    "WindMember",
]

KNOT_MPS = 0.514444  # 1 international knot = 1852 m / 3600 s [m/s]


def _readonly(values) -> np.ndarray:
    out = np.array(values, dtype=float)
    out.setflags(write=False)
    return out


def components_from(speed_mps, from_deg):
    """East and north wind components from speed and meteorological direction.

    Parameters
    ----------
    speed_mps : array_like, shape (N,) or scalar
        Wind speed, >= 0. [m/s]
    from_deg : array_like, shape (N,) or scalar
        Direction the wind blows FROM, clockwise from true north. [deg]

    Returns
    -------
    east_mps, north_mps : ndarray, shape (N,)
        Velocity of the air towards east and north: east = -speed sin(from),
        north = -speed cos(from). [m/s]

    Notes
    -----
    WMO meteorological convention: a wind from 270 deg (westerly) has a positive east
    component; a wind from 0 deg (northerly) a negative north component.
    """
    speed = np.asarray(speed_mps, dtype=float)
    from_rad = np.radians(np.asarray(from_deg, dtype=float))
    return -speed * np.sin(from_rad), -speed * np.cos(from_rad)


def speed_from(east_mps, north_mps):
    """Speed and meteorological direction from east and north components.

    Parameters
    ----------
    east_mps, north_mps : array_like, shape (N,) or scalar
        Velocity of the air towards east and north. [m/s]

    Returns
    -------
    speed_mps : ndarray, shape (N,)
        [m/s]
    from_deg : ndarray, shape (N,)
        Direction the wind blows FROM, clockwise from north, in [0, 360); 0 for calm. [deg]

    Notes
    -----
    The inverse of :func:`components_from`.
    """
    east = np.asarray(east_mps, dtype=float)
    north = np.asarray(north_mps, dtype=float)
    speed = np.hypot(east, north)
    from_deg = np.mod(np.degrees(np.arctan2(-east, -north)), 360.0)
    # mod can round a tiny negative angle up to exactly 360.0; calm (atan2 of signed zeros) is 0
    from_deg = np.where((from_deg >= 360.0) | (speed == 0.0), 0.0, from_deg)
    return speed, from_deg[()]


def perturb(east_mps, north_mps, speed_scale, from_offset_deg):
    """Scale a wind's speed and turn its direction, per rocket.

    Parameters
    ----------
    east_mps, north_mps : array_like, shape (N,) or scalar
        Wind components. [m/s]
    speed_scale : array_like, shape (N,) or scalar
        Factor on the speed, >= 0. [-]
    from_offset_deg : array_like, shape (N,) or scalar
        Added to the from-direction (clockwise seen from above). [deg]

    Returns
    -------
    east_mps, north_mps : ndarray, shape (N,)
        The same as ``components_from(speed * speed_scale, from_deg + from_offset_deg)``
        for the wind's own speed and direction. [m/s]

    Notes
    -----
    A clockwise turn of the from-direction by delta turns the velocity vector clockwise by
    delta: east' = s (e cos delta + n sin delta), north' = s (n cos delta - e sin delta).
    """
    delta = np.radians(np.asarray(from_offset_deg, dtype=float))
    return turn(np.asarray(east_mps, dtype=float), np.asarray(north_mps, dtype=float),
                np.asarray(speed_scale, dtype=float), np.cos(delta), np.sin(delta))


def turn(east_mps, north_mps, speed_scale, cos_offset, sin_offset):
    """:func:`perturb` with the offset's cosine and sine given, for the integrator's hot loop
    (which computes them once per rocket). All arrays broadcast; units as in :func:`perturb`."""
    return (speed_scale * (east_mps * cos_offset + north_mps * sin_offset),
            speed_scale * (north_mps * cos_offset - east_mps * sin_offset))


@dataclass(frozen=True, eq=False)
class WindProfile:
    """Horizontal wind as a function of altitude above ground level.

    Attributes
    ----------
    altitude_agl_m : ndarray, shape (K,)
        Node altitudes above ground level, strictly increasing, K >= 1. [m]
    east_mps, north_mps : ndarray, shape (K,)
        Velocity of the air towards east and north at the nodes. [m/s]
    source : str
        What the profile came from, for reports and error messages.
    header : str or None
        A CSV file's comment lines and column header, as written (lines joined by newlines),
        for the run's record of where the wind came from; None for other profiles.
    """

    altitude_agl_m: np.ndarray
    east_mps: np.ndarray
    north_mps: np.ndarray
    source: str = "profile"
    header: str | None = None

    def __post_init__(self):
        z, e, n = (_readonly(np.atleast_1d(a)) for a in
                   (self.altitude_agl_m, self.east_mps, self.north_mps))
        if z.ndim != 1 or z.size == 0 or z.shape != e.shape or z.shape != n.shape:
            raise ConfigError(f"{self.source}: a wind profile needs equal-length 1-D altitude, east "
                              f"and north arrays with at least one node, got shapes "
                              f"{z.shape}, {e.shape}, {n.shape}")
        if not (np.all(np.isfinite(z)) and np.all(np.isfinite(e)) and np.all(np.isfinite(n))):
            raise ConfigError(f"{self.source}: wind profile values must be finite")
        if np.any(np.diff(z) <= 0.0):
            raise ConfigError(f"{self.source}: wind profile altitudes must be strictly increasing")
        object.__setattr__(self, "altitude_agl_m", z)
        object.__setattr__(self, "east_mps", e)
        object.__setattr__(self, "north_mps", n)

    def east_north(self, altitude_agl_m):
        """Wind components at altitudes above ground level.

        Parameters
        ----------
        altitude_agl_m : array_like, shape (N,) or scalar
            Altitude above ground level. [m]

        Returns
        -------
        east_mps, north_mps : ndarray, shape (N,)
            Velocity of the air towards east and north. [m/s]

        Notes
        -----
        Linear interpolation of the components between nodes, held constant beyond the first
        and last node.
        """
        z = np.asarray(altitude_agl_m, dtype=float)
        return (np.interp(z, self.altitude_agl_m, self.east_mps),
                np.interp(z, self.altitude_agl_m, self.north_mps))

    def speed_direction(self, altitude_agl_m):
        """Speed [m/s] and from-direction [deg] at altitudes AGL [m]; see :func:`speed_from`."""
        return speed_from(*self.east_north(altitude_agl_m))


def _check_speed_direction(speed_mps, from_deg, what):
    speed, direction = float(speed_mps), float(from_deg)
    if not math.isfinite(speed) or speed < 0.0:
        raise ConfigError(f"{what}: `speed_mps` must be a finite number >= 0, got {speed!r}")
    if not math.isfinite(direction):
        raise ConfigError(f"{what}: `from_deg` must be a finite number, got {direction!r}")
    return speed, direction


def constant(speed_mps, from_deg):
    """The same wind at every altitude.

    Parameters
    ----------
    speed_mps : float
        Wind speed, >= 0. [m/s]
    from_deg : float
        Direction the wind blows FROM, clockwise from true north. [deg]

    Returns
    -------
    WindProfile
        One node at the ground, held constant above it.
    """
    speed, direction = _check_speed_direction(speed_mps, from_deg, "constant wind")
    east, north = components_from(speed, direction)
    return WindProfile(np.array([0.0]), np.array([east]), np.array([north]),
                       source=f"constant {speed:g} m/s from {direction:g} deg")


def power_law(speed_mps, reference_height_m, exponent, from_deg, top_m=30000.0, nodes=800):
    """Wind speed growing as a power of height, in one direction.

    Parameters
    ----------
    speed_mps : float
        Wind speed at the reference height, >= 0. [m/s]
    reference_height_m : float
        Reference height above ground, > 0 (anemometers: usually 10 m). [m]
    exponent : float
        Power-law exponent alpha, >= 0 (about 1/7 over open terrain). [-]
    from_deg : float
        Direction the wind blows FROM, clockwise from true north. [deg]
    top_m : float, optional
        Height above which the speed is held at its value there. [m]
    nodes : int, optional
        Number of tabulation nodes above the ground. [-]

    Returns
    -------
    WindProfile
        speed(h) = speed_mps (h / reference_height_m)^exponent for 0 < h <= top_m, 0 at the
        ground, tabulated exactly at the reference height and at geometrically spaced nodes from
        1 cm to ``top_m`` (node ratio about 1.9 % for the defaults, so linear interpolation is
        within about 2e-5 relative of the law between nodes).

    Notes
    -----
    The wind-profile power law (e.g. pvlib ``atmosphere.windspeed_powerlaw``; Hellmann). It has
    no physical basis far above the boundary layer; ``top_m`` caps its growth.
    """
    speed, direction = _check_speed_direction(speed_mps, from_deg, "power-law wind")
    h_ref, alpha, top = float(reference_height_m), float(exponent), float(top_m)
    if not (math.isfinite(h_ref) and h_ref > 0.0):
        raise ConfigError(f"power-law wind: `reference_height_m` must be positive, got {h_ref!r}")
    if not (math.isfinite(alpha) and alpha >= 0.0):
        raise ConfigError(f"power-law wind: `exponent` must be a finite number >= 0, got {alpha!r}")
    if not (math.isfinite(top) and top > 0.01):
        raise ConfigError(f"power-law wind: `top_m` must be above 0.01 m, got {top!r}")
    heights = np.union1d(np.geomspace(0.01, top, int(nodes)), [h_ref] if h_ref < top else [])
    z = np.concatenate(([0.0], heights))
    speeds = np.concatenate(([0.0], speed * (heights / h_ref) ** alpha))
    east, north = components_from(speeds, direction)
    return WindProfile(z, east, north, source=(f"power law {speed:g} m/s at {h_ref:g} m, "
                                               f"exponent {alpha:g}, from {direction:g} deg"))


_CSV_COLUMNS = ("altitude_m", "speed_mps", "from_deg")


def load_profile_csv(path):
    """Read a wind profile table: CSV with columns ``altitude_m,speed_mps,from_deg``.

    Parameters
    ----------
    path : str or Path
        CSV file. The header names the columns (any order; other columns are ignored);
        ``altitude_m`` is above ground level [m], strictly increasing; ``speed_mps`` >= 0
        [m/s]; ``from_deg`` the meteorological from-direction, in [0, 360] (never wrapped: 400
        is refused, not flown as 40) [deg]. Blank lines and lines starting with ``#`` are
        skipped; a UTF-8 BOM is fine.

    Returns
    -------
    WindProfile
        With ``header``: the comment lines before the first data row and the column header line.

    Raises
    ------
    ConfigError
        One line naming the file and line, what was found and what was expected.
    """
    path = Path(path)
    try:
        text = path.read_text(encoding="utf-8-sig")
    except (OSError, UnicodeDecodeError) as exc:
        raise ConfigError(f"{path}: cannot read wind profile: {exc}") from None
    rows = [(n, line) for n, line in enumerate(text.splitlines(), start=1)
            if line.strip() and not line.lstrip().startswith("#")]
    if not rows:
        raise ConfigError(f"{path}: line 1: empty file; expected a header `altitude_m,speed_mps,from_deg`")
    header_line, header = rows[0][0], next(csv.reader([rows[0][1]]))
    first_data = rows[1][0] if len(rows) > 1 else math.inf
    described = "\n".join(line.rstrip() for n, line in enumerate(text.splitlines(), start=1)
                          if n < first_data and line.strip())
    names = [h.strip().lower() for h in header]
    missing = [c for c in _CSV_COLUMNS if c not in names]
    if missing:
        raise ConfigError(f"{path}: line {header_line}: header {header!r} lacks column(s) "
                          f"{', '.join(missing)}; expected `altitude_m,speed_mps,from_deg`")
    index = {c: names.index(c) for c in _CSV_COLUMNS}
    table = []
    for n, line in rows[1:]:
        cells = next(csv.reader([line]))
        values = []
        for c in _CSV_COLUMNS:
            cell = cells[index[c]].strip() if index[c] < len(cells) else ""
            try:
                value = float(cell)
            except ValueError:
                value = math.nan
            if not math.isfinite(value):
                raise ConfigError(f"{path}: line {n}: column {c} is {cell!r}; expected a finite number")
            values.append(value)
        altitude, speed, direction = values
        if speed < 0.0:
            raise ConfigError(f"{path}: line {n}: speed_mps is {speed!r}; expected >= 0")
        if not 0.0 <= direction <= 360.0:
            raise ConfigError(f"{path}: line {n}: column from_deg is {direction!r}; expected a "
                              f"direction in [0, 360] deg, clockwise from true north")
        if table and altitude <= table[-1][1]:
            raise ConfigError(f"{path}: line {n}: altitude_m {altitude!r} is not above "
                              f"{table[-1][1]!r} on line {table[-1][0]}; expected strictly increasing altitudes")
        table.append((n, altitude, speed, direction % 360.0))
    if not table:
        raise ConfigError(f"{path}: line {header_line}: header but no data rows; expected at least one row")
    _, z, speed, direction = (np.array(col) for col in zip(*table))
    east, north = components_from(speed, direction)
    return WindProfile(z, east, north, source=str(path), header=described)


@dataclass(frozen=True, eq=False)
class Sounding:
    """A radiosonde sounding: thermodynamic levels and wind levels.

    Attributes
    ----------
    source : str
        File it was read from.
    title : str or None
        Title line, e.g. ``"17130 LTAC Ankara Central Observations at 00Z 15 Sep 2026"``.
    station : str or None
        Station number (WMO index) if given.
    station_elevation_m : float or None
        Station elevation from the station-information block, if present. [m]
    pressure_pa, height_msl_m, temperature_k : ndarray, shape (K,)
        Levels with height and temperature: pressure [Pa], geometric altitude above mean sea
        level [m] (strictly increasing), temperature [K].
    wind_height_msl_m, wind_speed_mps, wind_from_deg : ndarray, shape (W,)
        Levels with height, speed and direction: geometric altitude MSL [m], speed [m/s],
        direction the wind blows FROM [deg].
    station_id : str or None
        Station identifier (ICAO-style, e.g. ``"LTAC"``), from the station block or the title.
    station_name : str or None
        Station name from the title line (``"Ankara Central"``).
    latitude_deg, longitude_deg : float or None
        Station position from the station block (north, east positive). [deg]
    observation_time : str or None
        Observation time, ISO 8601 UTC (``"2026-09-15T00:00:00Z"``), from the station block's
        ``Observation time`` (YYMMDD/HHMM) or else the title (``00Z 15 Sep 2026``).
    """

    source: str
    title: str | None
    station: str | None
    station_elevation_m: float | None
    pressure_pa: np.ndarray
    height_msl_m: np.ndarray
    temperature_k: np.ndarray
    wind_height_msl_m: np.ndarray
    wind_speed_mps: np.ndarray
    wind_from_deg: np.ndarray
    station_id: str | None = None
    station_name: str | None = None
    latitude_deg: float | None = None
    longitude_deg: float | None = None
    observation_time: str | None = None

    def wind_profile(self, ground_elevation_m):
        """The sounding's wind as a profile above a ground elevation.

        Parameters
        ----------
        ground_elevation_m : float
            Ground (pad) elevation above mean sea level. [m]

        Returns
        -------
        WindProfile
            Nodes at the wind levels' altitude minus the ground elevation; levels below the
            ground are kept so that the wind at the ground interpolates between them.
        """
        if self.wind_height_msl_m.size == 0:
            raise ConfigError(f"{self.source}: no level has both wind direction and speed; "
                              f"expected DRCT and SKNT values")
        east, north = components_from(self.wind_speed_mps, self.wind_from_deg)
        return WindProfile(self.wind_height_msl_m - float(ground_elevation_m), east, north,
                           source=self.source)


# Required and optional columns of a TEXT:LIST table, with the units line entry each must have.
_WYOMING_UNITS = {"PRES": "hPa", "HGHT": "m", "TEMP": "C", "DRCT": "deg", "SKNT": "knot",
                  "SPED": "m/s"}
_TAG = re.compile(r"<[^>]*>")
_DASHES = re.compile(r"^\s*-{10,}\s*$")


def _wyoming_columns(header):
    """Column name -> (start, end) character span, from a header line of right-aligned names.

    Each cell ends where its header name ends and starts after the previous name: the table is
    fixed width and right aligned, and blank cells are all spaces, so splitting on whitespace
    would shift every later value into the wrong column.
    """
    spans, start = {}, 0
    matches = list(re.finditer(r"\S+", header))
    for i, m in enumerate(matches):
        end = m.end() if i < len(matches) - 1 else None
        spans[m.group()] = (start, end)
        start = m.end()
    return spans


def load_wyoming(path):
    """Read a University of Wyoming radiosonde sounding (``TEXT:LIST``).

    Parameters
    ----------
    path : str or Path
        The page as saved from weather.uwyo.edu (HTML with the table inside ``<PRE>``) or its
        text. The table is located by its header line (``PRES HGHT TEMP ...``), followed by a
        units line and a dashed line; columns are found by header name and character position.

    Returns
    -------
    Sounding

    Raises
    ------
    ConfigError
        One line naming the file and line, what was found and what was expected.

    Notes
    -----
    Units: PRES hPa -> Pa; HGHT geopotential metres above mean sea level -> geometric with
    z = r0 H / (r0 - H), r0 = 6356766 m (USSA 1976; the difference is about 0.15 % of H, e.g.
    47 m at 30 km); TEMP deg C -> K; SKNT knots -> m/s (1 kn = 0.514444 m/s), or SPED m/s if the
    table has it instead; DRCT is the from-direction in degrees, in [0, 360].
    Rows without height, temperature or pressure are skipped; rows without direction or speed
    are skipped for the wind only. Only the first table in the file is read; of the station
    information block after it, the station identifier, number, latitude, longitude, elevation
    and observation time are kept (each None when absent or unreadable, never an error).
    """
    path = Path(path)
    try:
        raw = path.read_text(encoding="utf-8-sig", errors="replace")
    except OSError as exc:
        raise ConfigError(f"{path}: cannot read sounding: {exc}") from None
    lines = raw.splitlines()
    header_at = next((i for i, line in enumerate(lines)
                      if {"PRES", "HGHT", "TEMP"} <= set(_TAG.sub("", line).split())), None)
    if header_at is None:
        raise ConfigError(f"{path}: line {len(lines)}: reached the end without a TEXT:LIST header; "
                          f"expected a line with column names PRES HGHT TEMP ... DRCT SKNT")
    header = _TAG.sub("", lines[header_at])
    columns = _wyoming_columns(header)
    units_at = header_at + 1
    units_line = _TAG.sub("", lines[units_at]) if units_at < len(lines) else ""
    for name, want in _WYOMING_UNITS.items():
        if name not in columns:
            continue
        start, end = columns[name]
        got = units_line[start:end].strip()
        if got != want:
            raise ConfigError(f"{path}: line {units_at + 1}: unit of column {name} is {got!r}; "
                              f"expected {want!r}")
    speed_column = "SKNT" if "SKNT" in columns else ("SPED" if "SPED" in columns else None)
    speed_factor = KNOT_MPS if speed_column == "SKNT" else 1.0
    wanted = ["PRES", "HGHT", "TEMP"] + (["DRCT", speed_column] if speed_column and "DRCT" in columns else [])

    meta = _wyoming_metadata(lines, header_at)

    thermo, wind = [], []
    i = units_at + 1
    while i < len(lines) and _DASHES.match(_TAG.sub("", lines[i])):
        i += 1
    for n in range(i, len(lines)):
        line = lines[n]
        if "<" in line or not line.strip() or _DASHES.match(line) or line.lstrip().startswith("Station"):
            break
        cells = {}
        for name in wanted:
            start, end = columns[name]
            cell = line[start:end].strip()
            if not cell:
                cells[name] = None
                continue
            try:
                cells[name] = float(cell)
            except ValueError:
                raise ConfigError(f"{path}: line {n + 1}: column {name} is {cell!r}; expected a "
                                  f"number or a blank cell") from None
            if not math.isfinite(cells[name]):
                raise ConfigError(f"{path}: line {n + 1}: column {name} is {cell!r}; expected a finite number")
        if cells["HGHT"] is None or cells["TEMP"] is None or cells["PRES"] is None:
            continue
        z = float(geometric_from_geopotential(cells["HGHT"]))
        if thermo and (z <= thermo[-1][1] or cells["PRES"] >= thermo[-1][2]):
            raise ConfigError(f"{path}: line {n + 1}: HGHT {cells['HGHT']:g} m / PRES "
                              f"{cells['PRES']:g} hPa after line {thermo[-1][0]}; expected height "
                              f"increasing and pressure decreasing upwards")
        if cells["PRES"] <= 0.0 or cells["TEMP"] <= -273.15:
            raise ConfigError(f"{path}: line {n + 1}: PRES {cells['PRES']:g} hPa, TEMP "
                              f"{cells['TEMP']:g} C; expected positive pressure and temperature above 0 K")
        thermo.append((n + 1, z, cells["PRES"], cells["TEMP"]))
        direction, speed = cells.get("DRCT"), cells.get(speed_column)
        if direction is not None and speed is not None:
            if speed < 0.0:
                raise ConfigError(f"{path}: line {n + 1}: column {speed_column} is {speed:g}; expected >= 0")
            if not 0.0 <= direction <= 360.0:
                raise ConfigError(f"{path}: line {n + 1}: column DRCT is {direction:g}; expected a "
                                  f"direction in [0, 360] deg, clockwise from true north")
            wind.append((z, speed * speed_factor, direction % 360.0))
    if not thermo:
        raise ConfigError(f"{path}: line {i + 1}: no row with pressure, height and temperature; "
                          f"expected at least one data row under the header on line {header_at + 1}")
    _, z, p_hpa, t_c = (np.array(col) for col in zip(*thermo))
    wz, ws, wd = (np.array(col) for col in zip(*wind)) if wind else (np.array([]),) * 3
    return Sounding(
        source=str(path), title=meta["title"], station=meta["number"],
        station_elevation_m=meta["elevation_m"],
        pressure_pa=_readonly(p_hpa * 100.0), height_msl_m=_readonly(z),
        temperature_k=_readonly(t_c + 273.15), wind_height_msl_m=_readonly(wz),
        wind_speed_mps=_readonly(ws), wind_from_deg=_readonly(wd),
        station_id=meta["id"], station_name=meta["name"], latitude_deg=meta["latitude_deg"],
        longitude_deg=meta["longitude_deg"], observation_time=meta["time"],
    )


# "17130 LTAC Ankara Central Observations at 00Z 15 Sep 2026": number, identifier (optional),
# name, hour, day, month, year, as weather.uwyo.edu titles its TEXT:LIST pages.
_TITLE = re.compile(r"^(?P<number>\d{5})\s+(?:(?P<id>[A-Z][A-Z0-9]{2,3})\s+)?(?P<name>.*?)\s*"
                    r"Observations\s+at\s+(?P<hour>\d{2})Z\s+(?P<day>\d{1,2})\s+"
                    r"(?P<month>[A-Za-z]{3})\s+(?P<year>\d{4})")
_MONTHS = ("jan", "feb", "mar", "apr", "may", "jun", "jul", "aug", "sep", "oct", "nov", "dec")


def _float_or_none(text):
    try:
        value = float(text)
    except (TypeError, ValueError):
        return None
    return value if math.isfinite(value) else None


def _iso_utc(year, month, day, hour, minute=0):
    """``YYYY-MM-DDTHH:MM:SSZ``, or None for an impossible date."""
    try:
        t = dt.datetime(year, month, day, hour, minute, tzinfo=dt.timezone.utc)
    except ValueError:
        return None
    return t.strftime("%Y-%m-%dT%H:%M:%SZ")


def _observation_time(value):
    """Wyoming's ``YYMMDD/HHMM`` as ISO UTC; two-digit years 70-99 are 19xx (the archive
    starts in 1973), the rest 20xx. None if it does not parse."""
    m = re.fullmatch(r"(\d{2})(\d{2})(\d{2})/(\d{2})(\d{2})", value.strip())
    if not m:
        return None
    yy, month, day, hour, minute = (int(g) for g in m.groups())
    return _iso_utc(1900 + yy if yy >= 70 else 2000 + yy, month, day, hour, minute)


def _wyoming_metadata(lines, header_at):
    """Title and station facts of a Wyoming page: keys title, number, id, name, latitude_deg,
    longitude_deg, elevation_m, time; None where absent or unreadable."""
    title = None
    for line in reversed(lines[:header_at]):
        text = _TAG.sub("", line).strip()
        if text and not _DASHES.match(text) and "Radiosonde Data" not in text:
            title = text
            break
    block = {}
    for line in lines[header_at:]:
        key, sep, value = _TAG.sub("", line).partition(":")
        if sep:
            block.setdefault(key.strip().lower(), value.strip())
    meta = {"title": title, "number": block.get("station number") or None,
            "id": block.get("station identifier") or None, "name": None,
            "latitude_deg": _float_or_none(block.get("station latitude")),
            "longitude_deg": _float_or_none(block.get("station longitude")),
            "elevation_m": _float_or_none(block.get("station elevation")),
            "time": _observation_time(block["observation time"])
            if block.get("observation time") else None}
    m = _TITLE.match(title or "")
    if m:
        meta["number"] = meta["number"] or m["number"]
        name = m["name"].strip()
        ident = meta["id"] or m["id"]
        if m["id"] and m["id"] != ident:  # the title's "id" was the first word of the name
            name = f"{m['id']} {name}".strip()
        meta["id"], meta["name"] = ident, name or None
        if meta["time"] is None and m["month"].lower() in _MONTHS:
            meta["time"] = _iso_utc(int(m["year"]), _MONTHS.index(m["month"].lower()) + 1,
                                    int(m["day"]), int(m["hour"]))
    elif title:
        m = re.match(r"(\d{5})\b", title)
        meta["number"] = meta["number"] or (m.group(1) if m else None)
    return meta


def draw_turbulence(rng, n_rockets, altitude_grid_m, std_mps, correlation_length_m):
    """Random altitude-correlated wind perturbations, one independent profile per rocket.

    Parameters
    ----------
    rng : numpy.random.Generator
        The only source of randomness; the same state gives the same draws.
    n_rockets : int
        Number of rockets N. [-]
    altitude_grid_m : array_like, shape (M,)
        Uniformly spaced, increasing altitudes at which to draw. [m]
    std_mps : float
        Stationary standard deviation of each component. [m/s]
    correlation_length_m : float
        Correlation length L, > 0. [m]

    Returns
    -------
    east_mps, north_mps : ndarray, shape (N, M)
        Zero-mean Gaussian perturbations, independent between rockets and components, with
        covariance std^2 exp(-|z_i - z_j| / L) along altitude. [m/s]

    Notes
    -----
    An exact discretisation of the Ornstein-Uhlenbeck process on a uniform grid, the AR(1)
    recursion x_k = phi x_(k-1) + std sqrt(1 - phi^2) e_k with phi = exp(-dz/L), run along
    axis 1, level by level over all rockets at once. Its initial state is phi x_(-1) with
    x_(-1) drawn from the stationary N(0, std^2), so the process is stationary from the first
    level. Draws: one ``rng.standard_normal((2, N, M + 1))``, east then north. Each level is
    ``gain * e_k + phi * x_(k-1)``, the operations ``scipy.signal.lfilter([gain], [1, -phi])``
    performs, so the values are its own bit for bit (tested); it is written out because
    importing ``scipy.signal`` cost every command 1.6 s of start-up, two thirds of it.
    """
    grid = np.asarray(altitude_grid_m, dtype=float)
    n = int(n_rockets)
    std, length = float(std_mps), float(correlation_length_m)
    if grid.ndim != 1 or n < 0:
        raise ConfigError(f"turbulence: expected a 1-D altitude grid and n_rockets >= 0, got "
                          f"grid shape {grid.shape}, n_rockets {n_rockets!r}")
    if not (math.isfinite(std) and std >= 0.0):
        raise ConfigError(f"turbulence: `std_mps` must be a finite number >= 0, got {std!r}")
    if not (math.isfinite(length) and length > 0.0):
        raise ConfigError(f"turbulence: `correlation_length_m` must be positive, got {length!r}")
    m = grid.size
    dz = np.diff(grid)
    if m > 1 and (np.any(dz <= 0.0) or not np.allclose(dz, dz[0], rtol=1e-9, atol=0.0)):
        raise ConfigError("turbulence: the altitude grid must be uniformly spaced and increasing")
    noise = rng.standard_normal((2, n, m + 1))
    if m == 0:
        return np.zeros((n, 0)), np.zeros((n, 0))
    phi = math.exp(-dz[0] / length) if m > 1 else 0.0
    gain = std * math.sqrt(1.0 - phi * phi)
    out = np.empty((2, n, m))
    state = phi * std * noise[:, :, 0]  # phi x_(-1), shape (2, N): lfilter's initial state
    for k in range(m):
        level = gain * noise[:, :, k + 1]
        level += state
        out[:, :, k] = level
        state = phi * level
    return out[0], out[1]


@dataclass(frozen=True, eq=False)
class WindMember:
    """One weather member: a whole profile of wind and air that some rockets fly.

    ``label`` names it in the Parquet column ``wind_member`` and the report (a time, ``time
    #number`` for an ensemble member, or a file name); ``record`` holds JSON-ready facts for the
    manifest (a weather file's :meth:`~dispersion.weather.Profile.record`, or the file read).
    """

    label: str
    atmosphere: Atmosphere
    wind: WindProfile
    record: dict = field(default_factory=dict)
