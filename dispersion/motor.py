"""Solid rocket motors: thrust-curve files in, thrust and propellant mass as functions of time out.

Three file formats are read, chosen by the file's suffix (case-insensitive):

``.eng``
    RASP engine file (format: http://www.thrustcurve.org/raspformat.shtml). ``;`` starts a
    comment, blank lines are ignored. Each motor is a 7-field header line
    ``name diameter_mm length_mm delays propellant_kg total_kg manufacturer`` followed by
    ``time_s thrust_n`` data lines; a file may hold several motors, and then the rocket file's
    ``name`` must say which. A file with no header at all (data lines only, as some tools
    export) is accepted only when ``propellant_mass_kg`` is given.
``.rse``
    RockSim engine XML: ``<engine code= dia= len= propWt= initWt= ...><data><eng-data t= f= m=/>``
    with diameters and lengths in mm and masses in g. The per-point mass column ``m`` is not
    used: propellant mass is recomputed from the impulse (below), which is how RockSim itself
    fills that column.
``.csv``
    A bare thrust curve: two comma-separated columns ``time_s,thrust_n``, with or without one
    header line. Such a file carries no masses, so ``propellant_mass_kg`` is required; its
    diameter and length are unknown (``None``).

In all three, a curve whose first time is after 0 gets an implicit (0 s, 0 N) start point, as the
RASP format prescribes. A curve should end at 0 N; if its last thrust is not zero it is accepted
as it is and no point is appended: thrust then drops to zero just after the last time point.
Times must strictly increase (two points at one time, a vertical step, are rejected: give the
step a small width) and thrust must be >= 0; a bad point is reported with its file line.

The thrust curve is linear between points. Propellant mass falls in proportion to the impulse
delivered, m(t) = m_p (1 - I(t) / I_total). Two per-rocket perturbations act on the curve:
``thrust_scale`` s multiplies thrust and total impulse; ``burn_time_scale`` b stretches time at
constant impulse, F(t) = s / b F0(t / b).
"""

from __future__ import annotations

import math
from dataclasses import dataclass, field
from pathlib import Path
from xml.parsers import expat

import numpy as np

from dispersion.arrays import clip
from dispersion.errors import ConfigError

ACCEPTED_FORMATS = ".eng (RASP), .rse (RockSim XML) or .csv (two columns time_s,thrust_n)"
_RASP_HEADER = "name diameter_mm length_mm delays propellant_kg total_kg manufacturer"
_NO_HEADER_HINT = (
    "so `propellant_mass_kg` must be given in the rocket file's [motor] table"
)
_MAX_SHOWN = 60  # characters of an offending line quoted in an error message


@dataclass(frozen=True, eq=False)
class Motor:
    """A solid motor: its thrust curve and masses, with pure vectorised thrust and mass laws.

    Attributes
    ----------
    name : str
        Motor designation (RASP header name, RockSim ``code``, or the file stem).
    diameter_m : float or None
        Motor case diameter. [m] ``None`` when the file does not give it (CSV).
    length_m : float or None
        Motor case length. [m] ``None`` when the file does not give it (CSV).
    propellant_mass_kg : float
        Propellant mass at ignition. [kg]
    total_mass_kg : float or None
        Loaded motor mass (case plus propellant) from the file, or ``None``. [kg]
        Informational: the rocket's ``dry_mass_kg`` already includes the case.
    time_s : ndarray, shape (K,)
        Thrust-curve time points, starting at 0, strictly increasing. [s]
    thrust_n : ndarray, shape (K,)
        Thrust at ``time_s``, non-negative. [N]
    source : Path
        The file the motor was read from.

    Notes
    -----
    Equality is identity (``eq=False``): the arrays make field-wise comparison ambiguous.
    The arrays are stored as read-only float64 copies. All methods are pure functions of time
    that broadcast ``t``, ``thrust_scale`` and ``burn_time_scale`` against each other, e.g. all
    of shape (N,) for N rockets; scales must be positive (not checked: they are called in the
    integrator's hot loop; the sampler validates them).
    """

    name: str
    diameter_m: float | None
    length_m: float | None
    propellant_mass_kg: float
    total_mass_kg: float | None
    time_s: np.ndarray
    thrust_n: np.ndarray
    source: Path
    # Precomputed in __post_init__ so the hot-loop methods do only searchsorted and arithmetic.
    _inner_knots: np.ndarray = field(init=False, repr=False)
    _cum_impulse: np.ndarray = field(init=False, repr=False)
    _slope: np.ndarray = field(init=False, repr=False)

    def __post_init__(self) -> None:
        src = Path(self.source)
        t = np.array(self.time_s, dtype=np.float64)
        f = np.array(self.thrust_n, dtype=np.float64)
        if t.ndim != 1 or t.shape != f.shape or t.size < 2:
            raise ConfigError(
                f"{src}: motor {self.name!r} needs time and thrust arrays of one equal length >= 2,"
                f" got shapes {t.shape} and {f.shape}"
            )
        if not (np.all(np.isfinite(t)) and np.all(np.isfinite(f))):
            raise ConfigError(f"{src}: motor {self.name!r} thrust curve has non-finite values")
        if t[0] != 0.0 or np.any(np.diff(t) <= 0.0):
            raise ConfigError(
                f"{src}: motor {self.name!r} times must start at 0 s and strictly increase"
            )
        if np.any(f < 0.0):
            raise ConfigError(f"{src}: motor {self.name!r} thrust must be >= 0 N")
        mp = self.propellant_mass_kg
        if not _positive(mp):
            raise ConfigError(
                f"{src}: motor {self.name!r} propellant mass must be a positive number of kg,"
                f" got {mp!r}"
            )
        mt = self.total_mass_kg
        if mt is not None and not (math.isfinite(mt) and mt >= mp):
            raise ConfigError(
                f"{src}: motor {self.name!r} total mass {mt!r} kg must be at least its"
                f" propellant mass {mp!r} kg"
            )
        for name, value in (("diameter_m", self.diameter_m), ("length_m", self.length_m)):
            if value is not None and not (math.isfinite(value) and value > 0.0):
                raise ConfigError(
                    f"{src}: motor {self.name!r} {name} must be positive, got {value!r}"
                )

        dt = np.diff(t)
        slope = np.diff(f) / dt
        cum = np.concatenate(([0.0], np.cumsum(0.5 * (f[:-1] + f[1:]) * dt)))
        if not cum[-1] > 0.0:
            raise ConfigError(f"{src}: motor {self.name!r} has zero total impulse")
        for arr in (t, f, slope, cum):
            arr.flags.writeable = False
        object.__setattr__(self, "source", src)
        object.__setattr__(self, "propellant_mass_kg", float(mp))
        object.__setattr__(self, "time_s", t)
        object.__setattr__(self, "thrust_n", f)
        # Interior knots t_1..t_{K-2}: searchsorted(side="right") on them gives the segment index
        # in [0, K-2] directly, with t = t_end falling in the last segment.
        object.__setattr__(self, "_inner_knots", t[1:-1])
        object.__setattr__(self, "_cum_impulse", cum)
        object.__setattr__(self, "_slope", slope)

    @property
    def burn_time_s(self) -> float:
        """Time of the last thrust-curve point (unperturbed). [s]"""
        return float(self.time_s[-1])

    @property
    def total_impulse_ns(self) -> float:
        """Total impulse of the unperturbed curve, the exact integral of the linear curve. [N s]"""
        return float(self._cum_impulse[-1])

    def thrust(self, t, thrust_scale=1.0, burn_time_scale=1.0):
        """Thrust at time ``t`` after ignition.

        F(t) = thrust_scale / burn_time_scale * F0(t / burn_time_scale), with F0 the file's curve
        interpolated linearly, zero before 0 and after burnout.

        Parameters
        ----------
        t : float or ndarray, shape (N,)
            Time since ignition. [s]
        thrust_scale : float or ndarray, shape (N,)
            Multiplies thrust and total impulse. [-]
        burn_time_scale : float or ndarray, shape (N,)
            Stretches the curve in time at constant impulse. [-]

        Returns
        -------
        float or ndarray, broadcast shape of the inputs
            Thrust. [N]
        """
        tau = np.divide(t, burn_time_scale)
        f0 = np.interp(tau, self.time_s, self.thrust_n, left=0.0, right=0.0)
        return f0 * np.divide(thrust_scale, burn_time_scale)

    def _unit_impulse(self, tau):
        """Exact impulse of the unperturbed curve from 0 to ``tau`` (clipped to the burn). [N s]"""
        tau = clip(tau, 0.0, self.time_s[-1])
        k = np.searchsorted(self._inner_knots, tau, side="right")
        dt = tau - self.time_s[k]
        # Within segment k thrust is F_k + slope_k dt, so its integral is a quadratic in dt.
        return self._cum_impulse[k] + dt * (self.thrust_n[k] + 0.5 * self._slope[k] * dt)

    def impulse(self, t, thrust_scale=1.0, burn_time_scale=1.0):
        """Impulse delivered from ignition up to time ``t``.

        Exact for the piecewise-linear curve (cumulative trapezoid to the segment's start plus
        the quadratic within it), so d impulse / dt equals :meth:`thrust` exactly. Scaling:
        I(t) = thrust_scale * I0(t / burn_time_scale); the total is independent of
        ``burn_time_scale``.

        Parameters
        ----------
        t : float or ndarray, shape (N,)
            Time since ignition. [s]
        thrust_scale, burn_time_scale : float or ndarray, shape (N,)
            As in :meth:`thrust`. [-]

        Returns
        -------
        float or ndarray, broadcast shape of the inputs
            Impulse. [N s] 0 before ignition, ``thrust_scale * total_impulse_ns`` after burnout.
        """
        return self._unit_impulse(np.divide(t, burn_time_scale)) * thrust_scale

    def propellant_mass(self, t, thrust_scale=1.0, burn_time_scale=1.0):
        """Propellant remaining at time ``t``: m_p (1 - impulse(t) / total impulse).

        The propellant load does not scale with ``thrust_scale`` (a hotter motor burns the same
        propellant faster and harder), so ``thrust_scale`` cancels out; it is accepted so that
        all three laws take the same arguments. ``burn_time_scale`` stretches the burn.

        Parameters
        ----------
        t : float or ndarray, shape (N,)
            Time since ignition. [s]
        thrust_scale, burn_time_scale : float or ndarray, shape (N,)
            As in :meth:`thrust`. [-]

        Returns
        -------
        float or ndarray, broadcast shape of the inputs
            Propellant mass. [kg] ``propellant_mass_kg`` at and before 0, exactly 0 after burnout.
        """
        shape = np.broadcast_shapes(np.shape(t), np.shape(thrust_scale), np.shape(burn_time_scale))
        frac = self._unit_impulse(np.divide(t, burn_time_scale)) / self._cum_impulse[-1]
        # Rounding can leave the fraction a few ulp above 1 at burnout; keep the mass >= 0.
        mass = self.propellant_mass_kg * np.maximum(1.0 - frac, 0.0)
        if np.shape(mass) != shape:  # only when thrust_scale alone carries the rocket axis
            mass = np.broadcast_to(mass, shape).copy()
        return mass


def load_motor(path, name=None, propellant_mass_kg=None) -> Motor:
    """Read a motor from a thrust-curve file.

    Parameters
    ----------
    path : str or PathLike
        A ``.eng`` (RASP), ``.rse`` (RockSim XML) or ``.csv`` (``time_s,thrust_n``, two columns,
        one optional header line) file. See the module docstring for the formats.
    name : str, optional
        Which motor to take from a file holding several (the RASP header name or the RockSim
        ``code``, compared exactly). Required when the file holds more than one: a range does
        not fly whichever motor happens to come first. For a headerless ``.eng`` or a ``.csv``
        file, which hold one unnamed curve, ``name`` names it (default: the file stem).
    propellant_mass_kg : float, optional
        Propellant mass [kg]; overrides the file's value. Required for a ``.eng`` file without
        header line and for ``.csv`` files.

    Returns
    -------
    Motor

    Raises
    ------
    ConfigError
        For any unreadable or malformed file, with a one-line message naming the file, the line
        where relevant, what was found and what was expected.
    """
    p = Path(path)
    if propellant_mass_kg is not None:
        mp = propellant_mass_kg
        if not _positive(mp):
            raise ConfigError(
                f"{p}: `propellant_mass_kg` must be a positive number of kg, got {mp!r}"
            )
        propellant_mass_kg = float(mp)
    return _reader(p)(p, name, propellant_mass_kg)


def motor_names(path) -> tuple[str, ...]:
    """The designations of the motors a thrust-curve file holds, in file order.

    The RASP header names of a ``.eng`` file, the ``code`` attributes of a ``.rse`` file; empty
    for a file holding one unnamed curve (a headerless ``.eng``, a ``.csv``). The file is read
    with the same parser as :func:`load_motor`, so a malformed file raises the same ConfigError.

    Parameters
    ----------
    path : str or PathLike
        A motor file, as for :func:`load_motor`.

    Returns
    -------
    tuple of str
    """
    p = Path(path)
    reader = _reader(p)
    if reader is _load_rasp:
        return tuple(m["name"] for m in _parse_rasp(p)[0])
    if reader is _load_rse:
        return tuple(e["attrs"]["code"] for e in _parse_rse(p))
    return ()


def _reader(p: Path):
    readers = {".eng": _load_rasp, ".rse": _load_rse, ".csv": _load_csv}
    reader = readers.get(p.suffix.lower())
    if reader is None:
        raise ConfigError(
            f"{p}: unsupported motor file type {p.suffix or '(no suffix)'!r};"
            f" expected {ACCEPTED_FORMATS}"
        )
    return reader


def _pick(path: Path, names: list, name: str | None, what: str) -> int:
    """Index of the motor called ``name`` among ``names``; with no name, the only one."""
    listed = ", ".join(map(repr, names))
    if name is None:
        if len(names) > 1:
            raise ConfigError(
                f"{path}: the file holds {len(names)} motors ({listed}) and no `name` picks"
                f" one; give `name` in the rocket file's [motor] table"
            )
        return 0
    if name not in names:
        raise ConfigError(f"{path}: no {what} {name!r}; the file holds {listed}")
    if names.count(name) > 1:
        raise ConfigError(f"{path}: {names.count(name)} motors are called {name!r}; which one "
                          f"is flown is ambiguous: keep one of them in the file")
    return names.index(name)


# --------------------------------------------------------------------------------------------
# File reading


def _read_bytes(path: Path) -> bytes:
    try:
        return path.read_bytes()
    except FileNotFoundError:
        raise ConfigError(f"{path}: motor file not found") from None
    except IsADirectoryError:
        raise ConfigError(f"{path}: is a directory, expected a motor file") from None
    except OSError as exc:
        raise ConfigError(f"{path}: cannot read motor file: {exc.strerror or exc}") from None


def _read_text(path: Path) -> str:
    """UTF-8 text (a BOM is fine), any line endings."""
    data = _read_bytes(path)
    try:
        return data.decode("utf-8-sig")
    except UnicodeDecodeError as exc:
        line = data[: exc.start].count(b"\n") + 1
        raise ConfigError(
            f"{path}: line {line}: byte 0x{data[exc.start]:02x} is not UTF-8 text;"
            f" expected a UTF-8 (or ASCII) motor file"
        ) from None


def _positive(value) -> bool:
    """True for a finite positive real number (bools and strings are not numbers here)."""
    if isinstance(value, (bool, str, bytes)):
        return False
    try:
        value = float(value)
    except (TypeError, ValueError):
        return False
    return math.isfinite(value) and value > 0.0


def _show(text: str) -> str:
    text = text.strip()
    return repr(text if len(text) <= _MAX_SHOWN else text[:_MAX_SHOWN] + "...")


def _number(token: str) -> float | None:
    """A finite float, or None."""
    try:
        value = float(token)
    except ValueError:
        return None
    return value if math.isfinite(value) else None


class _Curve:
    """Thrust points of one motor as read, with the file line of each point for errors."""

    def __init__(self, path: Path, label: str):
        self.path = path
        self.label = label  # e.g. "motor 'M1845'" for error messages
        self.times: list[float] = []
        self.thrusts: list[float] = []

    def add(self, t: float, f: float, where: str) -> None:
        if t < 0.0:
            raise ConfigError(f"{self.path}: {where}: time {t!r} s is negative; expected >= 0")
        if f < 0.0:
            raise ConfigError(
                f"{self.path}: {where}: thrust {f!r} N is negative; expected >= 0"
            )
        if self.times and t <= self.times[-1]:
            raise ConfigError(
                f"{self.path}: {where}: time {t!r} s is not after the previous point's"
                f" {self.times[-1]!r} s; expected strictly increasing times"
            )
        self.times.append(t)
        self.thrusts.append(f)

    def arrays(self, where: str) -> tuple[np.ndarray, np.ndarray]:
        if not self.times:
            raise ConfigError(
                f"{self.path}: {where}: {self.label} has no thrust data points;"
                f" expected 'time_s thrust_n' lines"
            )
        t, f = self.times, self.thrusts
        if t[0] > 0.0:  # implicit ignition point of the RASP format
            t, f = [0.0] + t, [0.0] + f
        if len(t) < 2:
            raise ConfigError(
                f"{self.path}: {where}: {self.label} has a single point at t = 0;"
                f" expected a thrust curve of at least two points"
            )
        if not any(f):
            raise ConfigError(
                f"{self.path}: {where}: {self.label} has zero thrust everywhere;"
                f" expected a positive total impulse"
            )
        return np.array(t), np.array(f)


def _parse_rasp(path: Path):
    """(motors, headerless curve or None, its first line) of a RASP file, every line checked."""
    text = _read_text(path)
    motors = []  # dicts: header fields, header line number, curve
    headerless = None  # curve of data lines seen before any header
    headerless_line = 0
    current = None
    for lineno, raw in enumerate(text.splitlines(), start=1):
        line = raw.split(";", 1)[0].strip()
        if not line:
            continue
        where = f"line {lineno}"
        fields = line.split()
        if len(fields) == 2 and all(_number(x) is not None for x in fields):
            if current is None:
                if headerless is None:
                    headerless = _Curve(path, "the curve")
                    headerless_line = lineno
                headerless.add(_number(fields[0]), _number(fields[1]), where)
            else:
                current["curve"].add(_number(fields[0]), _number(fields[1]), where)
            continue
        if len(fields) >= 7:
            if headerless is not None:
                raise ConfigError(
                    f"{path}: {where}: header line {_show(line)} after data lines without a"
                    f" header (from line {headerless_line}); expected every motor to start"
                    f" with a header line '{_RASP_HEADER}'"
                )
            current = _rasp_header(path, fields, lineno)
            motors.append(current)
            continue
        raise ConfigError(
            f"{path}: {where}: found {_show(line)}; expected a data line 'time_s thrust_n'"
            f" (two numbers) or a 7-field RASP header line '{_RASP_HEADER}'"
        )
    return motors, headerless, headerless_line


def _load_rasp(path: Path, name: str | None, propellant_mass_kg: float | None) -> Motor:
    motors, headerless, headerless_line = _parse_rasp(path)
    if headerless is not None:
        if propellant_mass_kg is None:
            raise ConfigError(
                f"{path}: the file has no header line (line {headerless_line} is already"
                f" thrust data) {_NO_HEADER_HINT}"
            )
        t, f = headerless.arrays(f"line {headerless_line}")
        return _bare_motor(path, name, propellant_mass_kg, t, f)
    if not motors:
        raise ConfigError(
            f"{path}: no motor found (empty or comments only); expected a RASP header line"
            f" '{_RASP_HEADER}' followed by 'time_s thrust_n' lines"
        )
    # Every motor is checked, so a file with one broken curve is reported, not half-used.
    curves = [m["curve"].arrays(f"line {m['line']}") for m in motors]
    index = _pick(path, [m["name"] for m in motors], name, "motor named")
    m = motors[index]
    t, f = curves[index]
    mp = propellant_mass_kg if propellant_mass_kg is not None else m["propellant_kg"]
    if mp <= 0.0:
        raise ConfigError(
            f"{path}: line {m['line']}: header propellant mass is {m['propellant_kg']!r} kg;"
            f" expected > 0, or give `propellant_mass_kg` in the rocket file's [motor] table"
        )
    total = m["total_kg"]
    if total < mp:
        what = "its propellant mass" if propellant_mass_kg is None else "`propellant_mass_kg`"
        raise ConfigError(
            f"{path}: line {m['line']}: header total mass {total!r} kg is less than {what}"
            f" {mp!r} kg; expected total (case + propellant) >= propellant"
        )
    return Motor(
        name=m["name"],
        diameter_m=m["diameter_mm"] / 1000.0,
        length_m=m["length_mm"] / 1000.0,
        propellant_mass_kg=mp,
        total_mass_kg=total,
        time_s=t,
        thrust_n=f,
        source=path,
    )


def _rasp_header(path: Path, fields: list[str], lineno: int) -> dict:
    header = {"name": fields[0], "line": lineno}
    for key, token in zip(
        ("diameter_mm", "length_mm", None, "propellant_kg", "total_kg"), fields[1:6]
    ):
        if key is None:  # delays: free text such as "6-10-14", "P" or "0"
            continue
        value = _number(token)
        if value is None or value < 0.0 or (key in ("diameter_mm", "length_mm") and value == 0.0):
            expected = "a positive number" if key.endswith("_mm") else "a number >= 0"
            raise ConfigError(
                f"{path}: line {lineno}: header field {key} is {token!r}; expected {expected}"
                f" (header '{_RASP_HEADER}')"
            )
        header[key] = value
    header["curve"] = _Curve(path, f"motor {fields[0]!r}")
    return header


def _parse_rse(path: Path) -> list:
    """The <engine> elements of a RockSim file: attributes, line and data points of each."""
    data = _read_bytes(path)
    engines = []  # dicts: attrs, line, points [(attrs, line)]
    parser = expat.ParserCreate()

    def start(tag, attrs):
        line = parser.CurrentLineNumber
        if tag == "engine":
            engines.append({"attrs": attrs, "line": line, "points": []})
        elif tag == "eng-data":
            if not engines:
                raise ConfigError(f"{path}: line {line}: <eng-data> outside any <engine>")
            engines[-1]["points"].append((attrs, line))

    parser.StartElementHandler = start
    try:
        parser.Parse(data, True)
    except expat.ExpatError as exc:
        raise ConfigError(
            f"{path}: line {exc.lineno}: not well-formed XML ({expat.ErrorString(exc.code)});"
            f" expected a RockSim .rse engine file"
        ) from None
    except UnicodeError:
        raise ConfigError(f"{path}: cannot decode the XML text; expected UTF-8") from None
    if not engines:
        raise ConfigError(
            f"{path}: no <engine> element found; expected a RockSim .rse file"
            f" <engine-database><engine-list><engine ...>"
        )
    for e in engines:  # the code is how a rocket file names the engine it flies
        if not e["attrs"].get("code"):
            raise ConfigError(
                f"{path}: line {e['line']}: <engine> has no 'code' attribute; expected one"
            )
    return engines


def _load_rse(path: Path, name: str | None, propellant_mass_kg: float | None) -> Motor:
    engines = _parse_rse(path)
    codes = [e["attrs"].get("code") for e in engines]
    engine = engines[_pick(path, codes, name, "engine with code")]
    attrs, eline = engine["attrs"], engine["line"]

    def attr(key, required):
        token = attrs.get(key)
        if token is None:
            if required:
                raise ConfigError(
                    f"{path}: line {eline}: <engine> has no {key!r} attribute; expected one"
                )
            return None
        value = _number(token)
        if value is None or value < 0.0:
            raise ConfigError(
                f"{path}: line {eline}: <engine> attribute {key}={token!r}; expected a number >= 0"
            )
        return value

    code = attrs["code"]
    dia_mm = attr("dia", True)
    len_mm = attr("len", True)
    prop_g = attr("propWt", propellant_mass_kg is None)
    init_g = attr("initWt", False)
    curve = _Curve(path, f"engine {code!r}")
    for pattrs, pline in engine["points"]:
        values = []
        for key, unit in (("t", "s"), ("f", "N")):
            token = pattrs.get(key)
            value = None if token is None else _number(token)
            if value is None:
                raise ConfigError(
                    f"{path}: line {pline}: <eng-data> attribute {key}={token!r};"
                    f" expected a number [{unit}]"
                )
            values.append(value)
        curve.add(values[0], values[1], f"line {pline}")
    t, f = curve.arrays(f"line {eline}")
    mp = propellant_mass_kg if propellant_mass_kg is not None else prop_g / 1000.0
    if mp <= 0.0:
        raise ConfigError(
            f"{path}: line {eline}: <engine> propWt is {prop_g!r} g; expected > 0,"
            f" or give `propellant_mass_kg` in the rocket file's [motor] table"
        )
    return Motor(
        name=code,
        diameter_m=dia_mm / 1000.0,
        length_m=len_mm / 1000.0,
        propellant_mass_kg=mp,
        total_mass_kg=None if init_g is None else init_g / 1000.0,
        time_s=t,
        thrust_n=f,
        source=path,
    )


def _load_csv(path: Path, name: str | None, propellant_mass_kg: float | None) -> Motor:
    if propellant_mass_kg is None:
        raise ConfigError(
            f"{path}: a .csv thrust curve carries no propellant mass {_NO_HEADER_HINT}"
        )
    text = _read_text(path)
    curve = _Curve(path, "the curve")
    first = None  # line of the first data point
    seen_content = False
    for lineno, raw in enumerate(text.splitlines(), start=1):
        line = raw.strip()
        if not line:
            continue
        fields = [x.strip() for x in line.split(",")]
        values = [_number(x) for x in fields]
        if len(fields) == 2 and None not in values:
            curve.add(values[0], values[1], f"line {lineno}")
            first = lineno if first is None else first
            seen_content = True
            continue
        if not seen_content and None in values:
            seen_content = True
            continue  # one header line, e.g. "time_s,thrust_n"
        raise ConfigError(
            f"{path}: line {lineno}: found {_show(line)}; expected 'time_s,thrust_n'"
            f" (two comma-separated numbers)"
        )
    if first is None:
        raise ConfigError(
            f"{path}: no thrust data found; expected lines 'time_s,thrust_n'"
            f" (one header line allowed)"
        )
    t, f = curve.arrays(f"line {first}")
    return _bare_motor(path, name, propellant_mass_kg, t, f)


def _bare_motor(path: Path, name, propellant_mass_kg: float, t, f) -> Motor:
    """A motor known only by its thrust curve and the rocket file's propellant mass."""
    return Motor(name=name if name is not None else path.stem, diameter_m=None, length_m=None,
                 propellant_mass_kg=propellant_mass_kg, total_mass_kg=None, time_s=t,
                 thrust_n=f, source=path)


__all__ = ["Motor", "load_motor", "motor_names", "ACCEPTED_FORMATS"]
