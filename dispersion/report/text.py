"""Small formatting and escaping helpers shared by the report's HTML sections and its figures.

Every string that comes from a user's file goes through :func:`escape` (or a helper here that
escapes what is not a number) before it reaches the HTML.
"""

import base64
import html
import math
from pathlib import Path

__all__ = ["NOT_RECORDED", "escape", "num", "as_written", "pct", "finite", "nice", "km", "length", "latlon",
           "file_name", "img", "facts_table"]

NOT_RECORDED = "not recorded for this run (written by an older version)"


def escape(x):
    """Escape any value for HTML text and attributes."""
    return html.escape("" if x is None else str(x), quote=True)


def num(x, fmt="{:,.0f}", none="n/a"):
    """A number formatted with ``fmt`` (``none`` for None); anything else escaped as text."""
    if x is None:
        return none
    if isinstance(x, bool) or not isinstance(x, (int, float)):
        return escape(x)  # not a number (a hand-edited manifest): shown as text, escaped
    return fmt.format(x)


def as_written(x, unit=""):
    """A parameter value as the user wrote it (``%g``), with its unit; escaped if not a number."""
    if isinstance(x, bool) or not isinstance(x, (int, float)):
        return escape(x)
    return f"{x:g}" + (f" {unit}" if unit else "")


def pct(x):
    """A fraction as a signed percentage (``0.05`` -> ``+5 %``); escaped if not a number."""
    return f"{100 * x:+g} %" if isinstance(x, (int, float)) and not isinstance(x, bool) else escape(x)


def finite(x):
    """x as a float when it is a finite number (not a bool), else None."""
    return float(x) if isinstance(x, (int, float)) and not isinstance(x, bool) and math.isfinite(x) else None


def nice(x):
    """A round number (1, 2 or 5 times a power of ten) close to and not above x (x > 0)."""
    if not x > 0:
        return 1.0
    p = 10 ** math.floor(math.log10(x))
    for m in (5, 2, 1):
        if m * p <= x:
            return m * p
    return p


def km(d):
    """A distance label for the maps: ``500 m``, ``2 km`` (``%g``, for the round steps of :func:`nice`)."""
    return f"{d / 1000:g} km" if d >= 1000 else f"{d:g} m"


def length(d):
    """A distance in words: ``740 m``, ``1.2 km``."""
    return f"{d / 1000:.1f} km" if d >= 1000 else f"{d:.0f} m"


def latlon(lat, lon, fmt="{:.5f}"):
    """Signed WGS84 degrees as N/S and E/W, e.g. ``32.99025 N, 106.97500 W``."""
    def one(x, pos, neg):
        if isinstance(x, bool) or not isinstance(x, (int, float)):
            return escape(x if x is not None else "n/a")
        return f"{fmt.format(abs(x))} {pos if x >= 0 else neg}"
    return f"{one(lat, 'N', 'S')}, {one(lon, 'E', 'W')}"


def file_name(path):
    """The last part of a recorded path (None when there is none)."""
    return Path(str(path)).name if path else None


def img(name, png, alt):
    """A PNG embedded as a base64 ``<img>`` with ``id="fig-<name>"``."""
    b64 = base64.b64encode(png).decode("ascii")
    return f'<img src="data:image/png;base64,{b64}" alt="{escape(alt)}" id="fig-{escape(name)}">'


def facts_table(rows):
    """A two-column facts table of (label, HTML value) rows; the labels are escaped."""
    body = "".join(f"<tr><td>{escape(k)}</td><td>{v}</td></tr>" for k, v in rows)
    return f'<table class="facts">{body}</table>'
