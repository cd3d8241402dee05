"""Gridded weather on pressure levels (reanalysis, forecasts) as a profile over the pad.

A NetCDF file with the wind components, temperature and geopotential (or geopotential height)
on pressure levels over time, latitude and longitude becomes, for one site and one UTC instant,
a vertical profile: geometric height, pressure, temperature and wind at each pressure level.
That profile feeds the engine as a sounding does: its wind is a
:class:`dispersion.wind.WindProfile` and its levels build
:meth:`dispersion.atmosphere.Atmosphere.from_sounding`.

- :func:`read_profile` gives the :class:`Profile` at one instant (and ensemble member);
  :func:`read_profiles` gives several from one opening of the file, for a list of
  ``(time, number)`` requests (time steps in a window, ensemble members).
- :func:`file_times` and :func:`file_members` list what a file holds.
- :data:`VARIABLE_NAMES` maps each quantity to the names the common sources give it.

Layouts read (the Copernicus Climate Data Store delivers both for ERA5):

- the older NetCDF3 one: dimensions ``time, level, latitude, longitude``, values packed as
  short integers with ``scale_factor`` and ``add_offset`` (unpacked by the library on reading),
  levels in hPa ascending;
- the current NetCDF4/HDF5 one: ``valid_time, pressure_level, latitude, longitude``, float
  values, levels descending, a ``number`` (ensemble member) coordinate, scalar or a dimension,
  and ``expver`` (ERA5 or the preliminary ERA5T) per time; an ``expver`` *dimension* (older
  CDS files mixing ERA5 and ERA5T) is merged by taking, at each point, the one that is present;
- NOAA GFS as served by THREDDS (``u-component_of_wind_isobaric``, ``Temperature_isobaric``,
  ``Geopotential_height_isobaric`` on ``isobaric`` in Pa, ``time1``, ``lat``, ``lon``) and by
  NOMADS' GrADS server (``ugrdprs``, ``tmpprs``, ``hgtprs`` on ``lev``), the names of
  :data:`VARIABLE_NAMES`; the dimensions of each field are recognised by name or by their CF
  attributes (``standard_name``, ``axis``, time units ``... since ...``).

Latitudes may run either way; longitudes may be 0-360 or -180-180 (the site's is brought to the
file's convention). The library is netCDF4-python (Unidata), the optional extra
``pip install 'dispersion[weather]'``: it reads NetCDF3 and NetCDF4/HDF5 with the same calls and
applies the CF packing and missing-value rules itself.
"""

from __future__ import annotations

import datetime as _dt
import re
from dataclasses import dataclass, field
from pathlib import Path

import numpy as np

from dispersion.atmosphere import G0_MPS2
from dispersion.errors import ConfigError
from dispersion.wind import WindProfile, load_profile_csv, load_wyoming, speed_from

__all__ = [
    "VARIABLE_NAMES",
    "WGS84_A_M",
    "WGS84_F",
    "INSTALL_HINT",
    "Profile",
    "is_weather_file",
    "parse_time",
    "WINDOW_HELP",
    "parse_window",
    "wind_from_file",
    "format_time",
    "geocentric_radius",
    "geometric_from_geopotential_height",
    "interpolation_weights",
    "read_profile",
    "read_profiles",
    "file_times",
    "file_members",
]

#: WGS84 semi-major axis [m] and flattening [-] (NIMA TR8350.2, 3rd ed., 2000, table 3.1).
WGS84_A_M = 6378137.0
WGS84_F = 1.0 / 298.257223563

INSTALL_HINT = "pip install 'dispersion[weather]'"

#: Variable and dimension names by quantity, in the order they are tried. ``z`` is geopotential
#: [m^2/s^2] (ERA5), ``gh`` geopotential height [m] (GFS); a ``z`` whose units are metres is
#: taken as a height. ERA5 (CDS, both layouts); GFS from THREDDS (``*_isobaric``, ``time1``...)
#: and from NOMADS GrADS/OPeNDAP (``*prs``, ``lev``); cfgrib's names (``gh``, ``isobaricInhPa``).
VARIABLE_NAMES = {
    "u": ("u", "u-component_of_wind_isobaric", "ugrdprs", "UGRD_P0_L100_GLL0"),
    "v": ("v", "v-component_of_wind_isobaric", "vgrdprs", "VGRD_P0_L100_GLL0"),
    "t": ("t", "Temperature_isobaric", "tmpprs", "TMP_P0_L100_GLL0"),
    "z": ("z",),
    "gh": ("gh", "Geopotential_height_isobaric", "hgtprs", "HGT_P0_L100_GLL0"),
    "time": ("valid_time", "time", "time1", "time2", "time3", "reftime"),
    "level": ("pressure_level", "level", "isobaric", "isobaric1", "isobaric2", "isobaric3",
              "isobaricInhPa", "lev", "plev"),
    "latitude": ("latitude", "lat", "lat_0"),
    "longitude": ("longitude", "lon", "lon_0"),
    "number": ("number", "ens", "ensemble", "realization", "member"),
    "expver": ("expver",),
}

_FIELDS = ("u", "v", "t", "height")  # height: z or gh
_LEVEL_PA = {"pa": 1.0, "hpa": 100.0, "mbar": 100.0, "millibars": 100.0, "millibar": 100.0,
             "mb": 100.0, "kpa": 1000.0}


def _readonly(values) -> np.ndarray:
    out = np.array(values, dtype=float)
    out.setflags(write=False)
    return out


# ---------------------------------------------------------------------------------------------
# time


def parse_time(text, what="--wind-time") -> _dt.datetime:
    """A UTC instant from ISO 8601 text: ``2023-10-13T12:00Z``, ``2023-10-13 12:00:00+00:00``.

    Without an offset the time is taken as UTC; another offset is converted to UTC. ``what``
    names the flag or key in the error. Returns an aware datetime in UTC.
    """
    if isinstance(text, _dt.datetime):
        t = text
    else:
        s = str(text).strip()
        s2 = re.sub(r"[zZ]$", "+00:00", s.replace(" ", "T", 1))
        if re.fullmatch(r"\d{4}-\d{2}-\d{2}T\d{2}", s2[:13]) and len(s2) == 13:
            s2 += ":00"  # 2023-10-13T12 -> 2023-10-13T12:00
        m = re.match(r"^(.*T\d{2}:\d{2}(?::\d{2})?)(\.\d+)?([+-]\d{2}:\d{2})?$", s2)
        try:
            if m is None:
                raise ValueError
            t = _dt.datetime.fromisoformat(m.group(1) + (m.group(3) or ""))
            if m.group(2):
                t += _dt.timedelta(seconds=float(m.group(2)))
        except ValueError:
            raise ConfigError(f"{what}: {str(text)!r} is not a UTC time; expected ISO 8601 such "
                              f"as 2023-10-13T12:00Z") from None
    if t.tzinfo is None:
        t = t.replace(tzinfo=_dt.timezone.utc)
    return t.astimezone(_dt.timezone.utc)


def format_time(t: _dt.datetime) -> str:
    """``YYYY-MM-DDTHH:MM:SSZ`` (whole seconds)."""
    return t.astimezone(_dt.timezone.utc).strftime("%Y-%m-%dT%H:%M:%SZ")


_EPOCH = _dt.datetime(1970, 1, 1, tzinfo=_dt.timezone.utc)


def _posix(t: _dt.datetime) -> float:
    return (t - _EPOCH).total_seconds()


# ---------------------------------------------------------------------------------------------
# geometry


def geocentric_radius(latitude_deg):
    """Distance from the centre of the WGS84 ellipsoid to its surface at a geodetic latitude.

    Parameters
    ----------
    latitude_deg : array_like, shape (N,) or scalar
        Geodetic latitude. [deg]

    Returns
    -------
    ndarray, shape (N,)
        R = sqrt(((a^2 cos phi)^2 + (b^2 sin phi)^2) / ((a cos phi)^2 + (b sin phi)^2)),
        b = a (1 - f). [m]

    Notes
    -----
    The radius of the ellipse x^2/a^2 + z^2/b^2 = 1 at the point of geodetic latitude phi
    (e.g. Torge and Mueller, *Geodesy*, 4th ed., 2012, section 4.1); a, f of WGS84
    (:data:`WGS84_A_M`, :data:`WGS84_F`). RocketPy's ``Environment.calculate_earth_radius``
    is the same formula. 6378137 m at the equator, 6356752 m at the poles.
    """
    phi = np.radians(np.asarray(latitude_deg, dtype=float))
    a, b = WGS84_A_M, WGS84_A_M * (1.0 - WGS84_F)
    c, s = np.cos(phi), np.sin(phi)
    return np.sqrt(((a * a * c) ** 2 + (b * b * s) ** 2) / ((a * c) ** 2 + (b * s) ** 2))[()]


def geometric_from_geopotential_height(height_m, latitude_deg):
    """Geometric altitude above mean sea level from geopotential height.

    Parameters
    ----------
    height_m : array_like, shape (N,) or scalar
        Geopotential height H = Phi / g0 (ERA5's ``z`` divided by g0 = 9.80665 m/s^2, or GFS's
        ``Geopotential_height_isobaric`` as it is). [m]
    latitude_deg : float
        Latitude of the site, for the Earth's radius. [deg]

    Returns
    -------
    ndarray, shape (N,)
        z = R H / (R - H), R = :func:`geocentric_radius` at the latitude. [m]

    Notes
    -----
    The inverse of H = R z / (R + z), the definition of geopotential altitude in *U.S. Standard
    Atmosphere, 1976* (NOAA-S/T 76-1562, eq. 18) with its r0 = 6356766 m replaced by the WGS84
    radius at the site (RocketPy's ``geopotential_height_to_geometric_height`` does the same).
    It takes gravity at the surface as g0 and falling as 1/r^2; the latitude's own surface
    gravity (9.780 to 9.832 m/s^2 against g0 = 9.80665) would scale H by g0/g(phi), at most
    0.3 % (about 2 m at 1 km, 0.5 m at 39 deg N), which ECMWF and RocketPy also leave out.
    """
    h = np.asarray(height_m, dtype=float)
    r = geocentric_radius(latitude_deg)
    return (r * h / (r - h))[()]


def interpolation_weights(coords, x, what):
    """Indices and weights of linear interpolation at x in a 1-D coordinate (any order).

    Parameters
    ----------
    coords : array_like, shape (M,)
        Strictly monotonic coordinate values (ascending or descending).
    x : float
        Where to interpolate, inside [min, max] (ends included).
    what : str
        For the error message.

    Returns
    -------
    index : ndarray of int, shape (1,) or (2,)
        Positions in ``coords`` used (ascending), only those with a non-zero weight.
    weight : ndarray, shape (1,) or (2,)
        Their weights, summing to 1: f(x) = sum(weight * f[index]).

    Raises
    ------
    ValueError
        x outside the coordinate's range (message ``what``), or a coordinate not strictly
        monotonic.
    """
    c = np.asarray(coords, dtype=float)
    if c.size > 1:
        d = np.diff(c)
        if not (np.all(d > 0) or np.all(d < 0)):
            raise ValueError(f"{what} values are not strictly monotonic")
    lo, hi = float(np.min(c)), float(np.max(c))
    if not (lo <= x <= hi):
        raise ValueError(what)
    hit = np.flatnonzero(c == x)
    if hit.size:
        return hit[:1].astype(int), np.ones(1)
    order = np.argsort(c)
    cs = c[order]
    k = int(np.searchsorted(cs, x)) - 1  # cs[k] < x < cs[k+1]
    w1 = (x - cs[k]) / (cs[k + 1] - cs[k])
    pair = np.array([order[k], order[k + 1]])
    w = np.array([1.0 - w1, w1])
    s = np.argsort(pair)
    return pair[s].astype(int), w[s]


# ---------------------------------------------------------------------------------------------
# the profile


@dataclass(frozen=True, eq=False)
class Profile:
    """One vertical profile of a weather file at a site and instant (and ensemble member).

    Levels are in increasing height (decreasing pressure); levels below the pad are kept, so
    that the wind and air at the pad interpolate between levels, as for a sounding.

    Attributes
    ----------
    source : str
        The file.
    time : str
        The instant, ISO 8601 UTC (``2023-10-13T12:00:00Z``).
    number : int or None
        Ensemble member (``number``), or None when the file has no such coordinate.
    latitude_deg, longitude_deg : float
        The site, interpolated to (longitude in the file's convention). [deg]
    ground_elevation_m : float
        The pad's elevation above mean sea level. [m]
    pressure_pa, height_msl_m, temperature_k, east_mps, north_mps : ndarray, shape (K,)
        Pressure [Pa], geometric altitude above mean sea level [m], temperature [K], wind
        towards east and north [m/s] at the K pressure levels, K >= 2.
    geopotential_height_m : ndarray, shape (K,)
        Geopotential height of the levels (before the geometric conversion). [m]
    grid_points : tuple of dict
        The grid points used and their bilinear weights: ``latitude_deg``, ``longitude_deg``,
        ``weight`` (4 points, fewer when the site is on a grid line).
    time_steps : tuple of dict
        The file's time steps used and their weights: ``time``, ``weight`` (2, or 1 on a step).
    expver : str or None
        ERA5's experiment version at those steps (``0001`` ERA5, ``0005`` ERA5T), joined by
        ``/`` when they differ.
    variables : dict
        Role (u, v, t, z or gh) -> variable name read.
    """

    source: str
    time: str
    number: int | None
    latitude_deg: float
    longitude_deg: float
    ground_elevation_m: float
    pressure_pa: np.ndarray
    height_msl_m: np.ndarray
    temperature_k: np.ndarray
    east_mps: np.ndarray
    north_mps: np.ndarray
    geopotential_height_m: np.ndarray
    grid_points: tuple = ()
    time_steps: tuple = ()
    expver: str | None = None
    variables: dict = field(default_factory=dict)

    @property
    def title(self) -> str:
        return f"{Path(self.source).name} at {self.time}"

    @property
    def height_agl_m(self) -> np.ndarray:
        """Geometric height of the levels above the pad. [m]"""
        return self.height_msl_m - self.ground_elevation_m

    def speed_direction(self):
        """Speed [m/s] and from-direction [deg, clockwise from north] at the levels."""
        return speed_from(self.east_mps, self.north_mps)

    def wind_profile(self) -> WindProfile:
        """The wind at the levels' heights above the pad (levels below it kept)."""
        return WindProfile(self.height_agl_m, self.east_mps, self.north_mps, source=self.source)

    def record(self) -> dict:
        """JSON-ready facts for the run's manifest: time, member, site, grid points and time
        steps with their weights, expver, variables read."""
        return {"time": self.time, "number": self.number,
                "latitude_deg": self.latitude_deg, "longitude_deg": self.longitude_deg,
                "grid_points": [dict(p) for p in self.grid_points],
                "time_steps": [dict(s) for s in self.time_steps],
                "expver": self.expver, "variables": dict(self.variables)}


# ---------------------------------------------------------------------------------------------
# reading


_NETCDF3_MAGIC = (b"CDF\x01", b"CDF\x02", b"CDF\x05")
_HDF5_MAGIC = b"\x89HDF\r\n\x1a\n"


def is_weather_file(path) -> bool:
    """Whether a path is a NetCDF file: suffix ``.nc``/``.nc4``/``.netcdf``/``.cdf``, or its first
    bytes are the NetCDF3 or HDF5 signature (so a renamed file is not read as a sounding)."""
    path = Path(path)
    if path.suffix.lower() in (".nc", ".nc4", ".netcdf", ".cdf"):
        return True
    try:
        with open(path, "rb") as fh:
            head = fh.read(8)
    except OSError:
        return False
    return head[:4] in _NETCDF3_MAGIC or head == _HDF5_MAGIC


def _netcdf4(path):
    try:
        import netCDF4  # delayed: the optional weather extra, needed only for .nc files
    except ImportError:
        raise ConfigError(f"{path}: a NetCDF weather file needs the optional netCDF4 library, "
                          f"not installed here: {INSTALL_HINT}") from None
    return netCDF4


def _open(path):
    path = Path(path)
    nc = _netcdf4(path)
    if not path.is_file():
        raise ConfigError(f"{path}: no such weather file")
    try:
        ds = nc.Dataset(str(path), "r")
    except (OSError, RuntimeError, ValueError) as exc:
        raise ConfigError(f"{path}: not a readable NetCDF file ({exc}); expected NetCDF3 or "
                          f"NetCDF4 with u, v, t and z on pressure levels") from None
    ds.set_auto_maskandscale(True)
    if ds.file_format in ("NETCDF3_CLASSIC", "NETCDF3_64BIT_OFFSET"):
        _check_complete(ds, path)
    return nc, ds


def _check_complete(ds, path):
    """A NetCDF3 file cut short reads without error in the NetCDF library (the missing values
    come back as zeros, i.e. as the packing's add_offset): scipy's reader maps every
    variable's data at the offset its header gives, and fails when the file ends first."""
    from scipy.io import netcdf_file  # delayed: only NetCDF3 files need it

    try:
        f = netcdf_file(str(path), "r", mmap=True)
    except (ValueError, TypeError, OSError) as exc:
        ds.close()
        raise ConfigError(f"{path}: truncated or damaged NetCDF3 file: its header describes "
                          f"more data than its {path.stat().st_size:,} bytes hold ({exc})") from None
    f.close()


def _attr(var, name, default=""):
    try:
        return str(getattr(var, name))
    except AttributeError:
        return default


def _find(ds, role):
    for name in VARIABLE_NAMES[role]:
        if name in ds.variables:
            return name
    return None


def _listing(ds) -> str:
    return ", ".join(f"{k}{tuple(v.dimensions) if v.dimensions else '()'}"
                     for k, v in ds.variables.items())


def _role_of_dim(ds, dim):
    """time | level | latitude | longitude | number | expver | None, by name then CF attrs."""
    for role in ("time", "level", "latitude", "longitude", "number", "expver"):
        if dim in VARIABLE_NAMES[role]:
            return role
    var = ds.variables.get(dim)
    if var is None:
        return None
    std, axis, units = (_attr(var, "standard_name").lower(), _attr(var, "axis").upper(),
                        _attr(var, "units").lower())
    if std == "time" or axis == "T" or " since " in units:
        return "time"
    if std in ("air_pressure", "pressure") or (axis == "Z" and units in _LEVEL_PA):
        return "level"
    if std == "latitude" or units in ("degrees_north", "degree_north", "degree_n"):
        return "latitude"
    if std == "longitude" or units in ("degrees_east", "degree_east", "degree_e"):
        return "longitude"
    if std == "realization":
        return "number"
    return None


def _coord(ds, path, dim, what):
    var = ds.variables.get(dim)
    if var is None:
        raise ConfigError(f"{path}: dimension `{dim}` ({what}) has no coordinate variable; the "
                          f"file has: {_listing(ds)}")
    return var


def _values(var) -> np.ndarray:
    raw = var[...]
    return np.ma.filled(np.ma.asarray(raw).astype(float), np.nan)


def _times(nc, ds, path, dim):
    var = _coord(ds, path, dim, "time")
    units, calendar = _attr(var, "units"), _attr(var, "calendar", "standard")
    raw = _values(var).ravel()
    try:
        dates = nc.num2date(raw, units, calendar, only_use_cftime_datetimes=False,
                            only_use_python_datetimes=True)
    except (ValueError, TypeError) as exc:
        raise ConfigError(f"{path}: time `{dim}` has units {units!r}, calendar {calendar!r}: "
                          f"cannot read them as dates ({exc})") from None
    return np.array([_posix(d.replace(tzinfo=_dt.timezone.utc)) for d in np.atleast_1d(dates)])


def _level_pa(ds, path, dim):
    var = _coord(ds, path, dim, "pressure level")
    values = _values(var).ravel()
    units = _attr(var, "units").strip().lower()
    if units in _LEVEL_PA:
        factor = _LEVEL_PA[units]
    elif not units:
        factor = 1.0 if np.nanmax(values) > 2000.0 else 100.0  # no units: Pa if above 2000
    else:
        raise ConfigError(f"{path}: level `{dim}` has units {units!r}; expected Pa, hPa or "
                          f"millibars (pressure levels)")
    return values * factor


@dataclass
class _Field:
    role: str
    name: str
    var: object
    roles: list  # role of each dimension
    dims: tuple
    path: Path


def _fields(ds, path):
    found, missing = {}, []
    for role in ("u", "v", "t"):
        name = _find(ds, role)
        if name is None:
            missing.append(f"{role} (one of {', '.join(VARIABLE_NAMES[role])})")
        else:
            found[role] = name
    z, gh = _find(ds, "z"), _find(ds, "gh")
    if z is None and gh is None:
        missing.append("geopotential z or geopotential height (one of "
                       f"{', '.join(VARIABLE_NAMES['z'] + VARIABLE_NAMES['gh'])})")
    if missing:
        raise ConfigError(f"{path}: no {'; no '.join(missing)}: not a pressure-level weather "
                          f"file this reader knows; the file has: {_listing(ds)}")
    height_name = z if z is not None else gh
    height_role = "z" if z is not None else "gh"
    if height_role == "z":  # a `z` in metres is a height, not a geopotential
        units = _attr(ds.variables[z], "units").replace(" ", "").lower()
        if units in ("m", "gpm", "metres", "meters"):
            height_role = "gh"
    found["height"] = height_name
    out = {}
    for role, name in found.items():
        var = ds.variables[name]
        dims = tuple(var.dimensions)
        roles = [_role_of_dim(ds, d) for d in dims]
        for d, r in zip(dims, roles):
            if r is None and len(ds.dimensions[d]) != 1:
                raise ConfigError(f"{path}: variable `{name}` has dimension `{d}` (length "
                                  f"{len(ds.dimensions[d])}) that is not time, pressure level, "
                                  f"latitude, longitude, ensemble number or expver")
        for need in ("level", "latitude", "longitude"):
            if need not in roles:
                raise ConfigError(f"{path}: variable `{name}` has dimensions {dims}: no "
                                  f"{need} dimension; expected (time, level, latitude, longitude)")
        out[role] = _Field(height_role if role == "height" else role, name, var, roles, dims,
                           Path(path))
    return out


def _site_lon(lon_coords, lon):
    """The site's longitude in the file's convention (0-360 or -180-180)."""
    lo, hi = float(np.nanmin(lon_coords)), float(np.nanmax(lon_coords))
    if lon < lo and lon + 360.0 <= hi:
        return lon + 360.0
    if lon > hi and lon - 360.0 >= lo:
        return lon - 360.0
    return lon


def _members(ds, fld):
    """Ensemble member numbers along a field's `number` dimension, or the scalar `number`."""
    if "number" in fld.roles:
        dim = fld.dims[fld.roles.index("number")]
        var = ds.variables.get(dim)
        n = len(ds.dimensions[dim])
        return [int(x) for x in (_values(var).ravel() if var is not None else range(n))]
    name = _find(ds, "number")
    if name is not None and ds.variables[name].ndim == 0:
        return [int(_values(ds.variables[name]).ravel()[0])]
    return [None]


def file_times(path) -> list[str]:
    """The time steps of a weather file (of its u variable), ISO 8601 UTC, in file order."""
    nc, ds = _open(path)
    try:
        fld = _fields(ds, path)["u"]
        if "time" not in fld.roles:
            return []
        t = _times(nc, ds, path, fld.dims[fld.roles.index("time")])
        return [format_time(_EPOCH + _dt.timedelta(seconds=float(s))) for s in t]
    finally:
        ds.close()


def file_members(path) -> list:
    """The ensemble member numbers of a weather file ([None] without a ``number``)."""
    _, ds = _open(path)
    try:
        return _members(ds, _fields(ds, path)["u"])
    finally:
        ds.close()


def _range_text(coords, fmt="{:g}"):
    return f"{fmt.format(float(np.nanmin(coords)))} to {fmt.format(float(np.nanmax(coords)))}"


def _slab(fld, indices):
    """Read a field at the given index lists per role, as an array in canonical order
    (number, time, expver, level, latitude, longitude), absent roles of length 1."""
    key, present = [], []
    for r in fld.roles:
        if r is None:
            key.append(0)
            continue
        idx = indices[r]
        key.append(slice(None) if idx is None else list(int(i) for i in idx))
        present.append(r)
    try:
        raw = fld.var[tuple(key)]
    except (RuntimeError, OSError, IndexError) as exc:
        raise ConfigError(f"{fld.path}: cannot read `{fld.name}` ({exc}); is the file "
                          f"damaged?") from None
    data = np.ma.filled(np.ma.asarray(raw).astype(float), np.nan)
    canon = ["number", "time", "expver", "level", "latitude", "longitude"]
    data = np.transpose(data, [present.index(r) for r in canon if r in present])
    shape = [data.shape[[r for r in canon if r in present].index(r)] if r in present else 1
             for r in canon]
    data = data.reshape(shape)
    if data.shape[2] > 1:  # expver dimension: at each point the experiment that has a value
        merged = data[:, :, 0]
        for k in range(1, data.shape[2]):
            merged = np.where(np.isnan(merged), data[:, :, k], merged)
        data = merged[:, :, None]
    return data[:, :, 0]  # (number, time, level, latitude, longitude)


def read_profiles(path, latitude_deg, longitude_deg, ground_elevation_m, requests):
    """Profiles of one weather file at a site, for several (time, member) requests.

    Parameters
    ----------
    path : str or Path
        NetCDF3 or NetCDF4 file (see the module docstring for the layouts and names).
    latitude_deg, longitude_deg : float
        The site (north, east positive; longitude -180 to 360). [deg]
    ground_elevation_m : float
        Pad elevation above mean sea level, for heights above the pad. [m]
    requests : sequence of (time, number)
        ``time``: a UTC instant (ISO text or datetime; see :func:`parse_time`) within the
        file's time steps, or None when the file has a single time step; ``number``: an
        ensemble member of the file, or None when it has one (or none).

    Returns
    -------
    list of Profile
        One per request, in order; the file is opened once.

    Raises
    ------
    ConfigError
        Naming the file: netCDF4 not installed (with the install command); not a readable
        NetCDF file; no such variables (listing those it has); the site outside the grid; a
        time outside the file's steps (giving its range), or None for a file with several;
        an ensemble member not in the file, or None for a file with several; fewer than two
        pressure levels with all of u, v, t and height present.

    Notes
    -----
    Each field is interpolated bilinearly in latitude and longitude (as coordinates, the
    four surrounding grid points) and linearly in time between the two surrounding steps, on
    each pressure level; then geopotential z becomes geopotential height z / g0 (g0 =
    9.80665 m/s^2, ECMWF's and USSA 1976's standard gravity) and geometric height by
    :func:`geometric_from_geopotential_height`. Components, not speed and direction, are
    interpolated. Levels missing (NaN, masked) in any field are dropped. Fields on different
    level sets (GFS's ``isobaric`` and ``isobaric1``) are used on the levels they share.
    """
    path = Path(path)
    lat, lon0 = float(latitude_deg), float(longitude_deg)
    nc, ds = _open(path)
    try:
        fields = _fields(ds, path)
        u = fields["u"]
        lat_dim = u.dims[u.roles.index("latitude")]
        lon_dim = u.dims[u.roles.index("longitude")]
        lats = _values(_coord(ds, path, lat_dim, "latitude")).ravel()
        lons = _values(_coord(ds, path, lon_dim, "longitude")).ravel()
        lon = _site_lon(lons, lon0)
        try:
            iy, wy = interpolation_weights(lats, lat, "latitude")
            ix, wx = interpolation_weights(lons, lon, "longitude")
        except ValueError as exc:
            if "monotonic" in str(exc):
                raise ConfigError(f"{path}: {exc}") from None
            raise ConfigError(
                f"{path}: the site ({lat:.4f} N, {lon0:.4f} E) lies outside the file's grid "
                f"(latitude {_range_text(lats)}, longitude {_range_text(lons)} deg): choose "
                f"a file whose grid surrounds the pad") from None
        points = tuple({"latitude_deg": float(lats[i]), "longitude_deg": float(lons[j]),
                        "weight": float(a * b)} for i, a in zip(iy, wy) for j, b in zip(ix, wx))

        # time and member requests, against u's coordinates
        times = (_times(nc, ds, path, u.dims[u.roles.index("time")])
                 if "time" in u.roles else None)
        members = _members(ds, u)
        plan = []
        for when, number in requests:
            if times is None or times.size == 1:
                t_idx, t_w = np.array([0]), np.ones(1)
                step = times[0] if times is not None else None
                if when is not None and step is not None:
                    t = _posix(parse_time(when))
                    if t != step:
                        raise ConfigError(
                            f"{path}: the time {format_time(parse_time(when))} is outside the "
                            f"file, which holds the one time step "
                            f"{format_time(_EPOCH + _dt.timedelta(seconds=float(step)))}")
                label = (format_time(_EPOCH + _dt.timedelta(seconds=float(step)))
                         if step is not None else
                         (format_time(parse_time(when)) if when is not None else "unknown"))
            else:
                if when is None:
                    raise ConfigError(
                        f"{path}: the file holds {times.size} time steps ("
                        f"{_time_range(times)}): give the instant to fly with --wind-time "
                        f"(or `time` in the site's [wind] table)")
                t_dt = parse_time(when)
                try:
                    t_idx, t_w = interpolation_weights(times, _posix(t_dt), "time")
                except ValueError as exc:
                    if "monotonic" in str(exc):
                        raise ConfigError(f"{path}: {exc}") from None
                    raise ConfigError(f"{path}: the time {format_time(t_dt)} is outside the "
                                      f"file, which runs from {_time_range(times)}") from None
                label = format_time(t_dt)
            if number is None and len(members) > 1:
                raise ConfigError(f"{path}: the file holds {len(members)} ensemble members "
                                  f"(number {members[0]} to {members[-1]}): say which")
            if number is not None and number not in members:
                raise ConfigError(f"{path}: ensemble member {number} is not in the file "
                                  f"(numbers {', '.join(str(m) for m in members)})")
            m_pos = members.index(number) if number is not None else 0
            plan.append((label, members[m_pos], m_pos, t_idx, t_w))

        t_union = sorted({int(i) for _, _, _, idx, _ in plan for i in idx})
        m_union = sorted({p for _, _, p, _, _ in plan})
        slabs, levels = {}, {}
        for key, fld in fields.items():
            if "time" in fld.roles and fld.dims[fld.roles.index("time")] != u.dims[u.roles.index("time")]:
                # another time coordinate (GFS's time1 beside time): same instants required
                other = _times(nc, ds, path, fld.dims[fld.roles.index("time")])
                if times is None or other.shape != times.shape or np.any(other != times):
                    raise ConfigError(f"{path}: `{fld.name}` and `{u.name}` are on different "
                                      f"time steps; expected one time coordinate")
            indices = {"number": m_union if "number" in fld.roles else None,
                       "time": t_union if "time" in fld.roles else None,
                       "expver": None, "level": None, "latitude": iy, "longitude": ix}
            slabs[key] = _slab(fld, indices)
            levels[key] = _level_pa(ds, path, fld.dims[fld.roles.index("level")])
        common = levels["u"]
        for key in ("v", "t", "height"):
            common = np.intersect1d(common, levels[key])
        pick = {key: np.array([int(np.flatnonzero(levels[key] == p)[0]) for p in common])
                for key in slabs}
        expver = _expver(ds, u.dims[u.roles.index("time")] if times is not None else None)

        out = []
        for label, number, m_pos, t_idx, t_w in plan:
            row = m_union.index(m_pos)
            wt = np.zeros(len(t_union))
            for i, w in zip(t_idx, t_w):
                wt[t_union.index(int(i))] = w
            values = {}
            for key, data in slabs.items():
                d = data[row if data.shape[0] > 1 else 0][:, pick[key]]  # (time, level, y, x)
                if d.shape[0] == 1:
                    tw = np.ones(1)
                else:
                    tw = wt
                values[key] = np.einsum("tlyx,t,y,x->l", d, tw, wy, wx)
            p = common
            ok = np.isfinite(p) & np.all([np.isfinite(v) for v in values.values()], axis=0)
            if np.count_nonzero(ok) < 2:
                raise ConfigError(f"{path}: fewer than two pressure levels have u, v, t and "
                                  f"height at the site and time; expected a vertical profile")
            gph = values["height"][ok] / (G0_MPS2 if fields["height"].role == "z" else 1.0)
            z = geometric_from_geopotential_height(gph, lat)
            order = np.argsort(z)
            if np.any(np.diff(z[order]) <= 0) or np.any(np.diff(p[ok][order]) >= 0):
                raise ConfigError(f"{path}: the levels' heights do not increase as their "
                                  f"pressure falls at the site and time; is `{fields['height'].name}` "
                                  f"a geopotential (m^2/s^2) or a height (m)?")
            steps = tuple({"time": format_time(_EPOCH + _dt.timedelta(seconds=float(times[i]))),
                           "weight": float(w)} for i, w in zip(t_idx, t_w)) if times is not None else ()
            out.append(Profile(
                source=str(path), time=label, number=number, latitude_deg=lat,
                longitude_deg=lon, ground_elevation_m=float(ground_elevation_m),
                pressure_pa=_readonly(p[ok][order]), height_msl_m=_readonly(z[order]),
                temperature_k=_readonly(values["t"][ok][order]),
                east_mps=_readonly(values["u"][ok][order]),
                north_mps=_readonly(values["v"][ok][order]),
                geopotential_height_m=_readonly(gph[order]), grid_points=points,
                time_steps=steps, expver=_expver_at(expver, t_idx),
                variables={fields[k].role: fields[k].name for k in ("u", "v", "t", "height")}))
        return out
    finally:
        ds.close()


def _time_range(times):
    first = format_time(_EPOCH + _dt.timedelta(seconds=float(np.min(times))))
    last = format_time(_EPOCH + _dt.timedelta(seconds=float(np.max(times))))
    return f"{first} to {last}, {len(times)} steps"


def _expver(ds, time_dim):
    """expver per time step (a 1-D string or number variable on the time dimension), or None."""
    name = _find(ds, "expver")
    if name is None or time_dim is None or tuple(ds.variables[name].dimensions) != (time_dim,):
        return None
    try:
        raw = ds.variables[name][:]
        return [str(x) for x in np.asarray(raw).ravel()]
    except (ValueError, TypeError, OSError):
        return None


def _expver_at(expver, t_idx):
    if expver is None or len(expver) <= int(max(t_idx)):
        return None
    return "/".join(dict.fromkeys(expver[int(i)] for i in t_idx))


def read_profile(path, latitude_deg, longitude_deg, ground_elevation_m, time=None, number=None):
    """The :class:`Profile` at one site, instant and member; see :func:`read_profiles`."""
    return read_profiles(path, latitude_deg, longitude_deg, ground_elevation_m,
                         [(time, number)])[0]


WINDOW_HELP = "START/END in ISO 8601 UTC, e.g. 2023-10-13T08:00Z/2023-10-13T18:00Z"


def parse_window(text, what="--wind-window"):
    """(start, end) as ISO UTC text from ``START/END`` (or a pair); ConfigError if malformed
    or reversed."""
    if isinstance(text, (list, tuple)):
        parts = list(text)
    else:
        parts = str(text).split("/")
    if len(parts) != 2:
        raise ConfigError(f"{what}: {text!r} is not a window; expected {WINDOW_HELP}")
    start, end = (parse_time(p, what) for p in parts)
    if end < start:
        raise ConfigError(f"{what}: the window ends ({format_time(end)}) before it "
                          f"starts ({format_time(start)})")
    return format_time(start), format_time(end)


def wind_from_file(path, ground_elevation_m, *, latitude_deg=None, longitude_deg=None,
                   time=None):
    """A wind file: a CSV profile (``.csv``), a NetCDF weather file (``.nc``, or a NetCDF
    signature; :mod:`dispersion.weather`) or a Wyoming sounding.

    A weather file is read at the site (``latitude_deg``, ``longitude_deg`` [deg]) and the UTC
    instant ``time`` (ISO text; None for a file with one time step).

    Returns (WindProfile, Sounding, weather Profile or None): the sounding or the weather
    profile also replaces the atmosphere (both have levels of height, temperature, pressure).
    """
    path = Path(path)
    if not path.is_file():
        raise ConfigError(f"{path}: --wind names no such file")
    if path.suffix.lower() == ".csv":
        return load_profile_csv(path), None
    if is_weather_file(path):
        if latitude_deg is None or longitude_deg is None:
            raise ConfigError(f"{path}: a weather file needs the site's latitude and longitude")
        profile = read_profile(path, latitude_deg, longitude_deg, ground_elevation_m,
                                       time)
        return profile.wind_profile(), profile
    sounding = load_wyoming(path)
    return sounding.wind_profile(ground_elevation_m), sounding
