"""The range safety report: one self-contained HTML file (``report.html``) plus ``figures/*.png``.

Order (SPEC 3.5): verdict; input warnings; run facts; inputs (rocket and motor, rail, parachutes,
each uncertainty with its size, the range boundary's vertices, the wind flown as a plot and a
table, the run's copies of its input files); nominal flight; apogee histogram; one map per
scenario with its tables (distances from the pad, outside-range count, the 99 % and 3-sigma
ellipses' smallest distance to the boundary, ellipses); sensitivity (rank correlation);
assumptions and limits. A key that an older run's manifest or summary lacks renders as a short
"not recorded for this run" line.

The HTML embeds its figures as base64 PNG, loads no script, no font and nothing from the network,
and prints on A4 (``@media print`` rules). Every string that comes from a user's file is escaped
with :func:`html.escape`. :func:`write_report` also writes ``landing.kml`` and ``landing.geojson``
(through :mod:`dispersion.export`) unless ``exports=False``, so that ``dispersion report RUN_DIR``
is one call.
"""

import base64
import html
import io
import math
from pathlib import Path

import matplotlib

matplotlib.use("Agg")  # headless: the report never needs a display
import matplotlib.pyplot as plt  # noqa: E402
import numpy as np  # noqa: E402
from matplotlib.lines import Line2D  # noqa: E402
from matplotlib.patches import Patch  # noqa: E402

from dispersion import __version__, config, export, stats, wind  # noqa: E402

RAIL_EXIT_MIN_MPS = 15.0
MAP_POINTS = 2000  # scatter points drawn per map (every k-th rocket), keeps rendering fast
_MEMBER_COLOR = "#6a1b9a"  # the weather members' mean landing points and their ellipse
_ELLIPSE_STYLE = {0.5: (":", 1.2), 0.9: ("-.", 1.2), 0.95: ("--", 1.4), 0.99: ("-", 1.6)}

__all__ = ["write_report", "render_figures", "RAIL_EXIT_MIN_MPS"]


def _e(x):
    """Escape any value for HTML text and attributes."""
    return html.escape("" if x is None else str(x), quote=True)


def _num(x, fmt="{:,.0f}", none="n/a"):
    if x is None:
        return none
    if isinstance(x, bool) or not isinstance(x, (int, float)):
        return _e(x)  # not a number (a hand-edited manifest): shown as text, escaped
    return fmt.format(x)


def _g(x, unit=""):
    """A parameter value as the user wrote it (``%g``), with its unit; escaped if not a number."""
    if isinstance(x, bool) or not isinstance(x, (int, float)):
        return _e(x)
    return f"{x:g}" + (f" {unit}" if unit else "")


def _png(fig):
    buf = io.BytesIO()
    fig.savefig(buf, format="png", dpi=110)
    plt.close(fig)
    return buf.getvalue()


def _nice(x):
    """A round number (1, 2 or 5 times a power of ten) close to and not above x (x > 0)."""
    if not x > 0:
        return 1.0
    p = 10 ** math.floor(math.log10(x))
    for m in (5, 2, 1):
        if m * p <= x:
            return m * p
    return p


def _km(d):
    return f"{d / 1000:g} km" if d >= 1000 else f"{d:g} m"


# ------------------------------------------------------------------------------- figures


def _apogee_figure(values, summary):
    ap = summary["apogee_altitude_m"]
    fig, ax = plt.subplots(figsize=(9, 3.6), layout="constrained")
    if values.size:
        lo, hi = float(values.min()), float(values.max())
        bins = 60 if hi > lo else 1
        ax.hist(values, bins=bins, range=(lo, hi) if hi > lo else (lo - 1, hi + 1), color="#8fb3d9", edgecolor="#4a6f99", linewidth=0.4)
    ymax = ax.get_ylim()[1]
    ax.set_ylim(0, ymax * 1.22)
    marks = [("p01", "p1"), ("p05", "p5"), ("p50", "median"), ("p95", "p95"), ("p99", "p99")]
    for i, (key, lab) in enumerate(marks):
        v = ap.get(key)
        if v is None:
            continue
        ax.axvline(v, color="#333333", lw=1.0, ls="--" if key != "p50" else "-")
        # alternate label heights so neighbouring percentiles never print on top of each other
        ax.text(v, ymax * (1.16 if i % 2 == 0 else 1.06), f" {lab}\n {v:,.0f} m", fontsize=8,
                va="top", ha="left", color="#222222")
    nom = (summary.get("nominal") or {}).get("apogee_altitude_m")
    if nom is not None:
        ax.axvline(nom, color="#c0392b", lw=1.5)
        ax.text(nom, ymax * 0.55, " nominal", color="#c0392b", fontsize=8, rotation=90, va="center")
    ax.set_xlabel("apogee altitude above the pad [m]")
    ax.set_ylabel("rockets")
    ax.set_title(f"Apogee altitude, {int(values.size):,} ok rockets")
    ax.grid(alpha=0.25)
    return fig


def _outline(ell, n=120):
    return stats.ellipse_outline(ell["center_east_m"], ell["center_north_m"], ell["semi_major_m"],
                                 ell["semi_minor_m"], ell["orientation_deg"], n=n)


def _square_limits(xs, ys, margin=0.08, min_half=50.0):
    xs, ys = np.asarray(xs, float), np.asarray(ys, float)
    x0, x1, y0, y1 = xs.min(), xs.max(), ys.min(), ys.max()
    half = max((x1 - x0), (y1 - y0)) / 2 * (1 + margin) + 1e-9
    half = max(half, min_half)
    cx, cy = (x0 + x1) / 2, (y0 + y1) / 2
    return (cx - half, cx + half), (cy - half, cy + half)


def _draw_map(ax, blk, pts, bnd, color, xlim, ylim, title, members=None):
    """One landing map; ``members`` (``summary["wind_members"]["landing"][s]``, member runs
    only) adds each weather member's mean landing point and their 1-sigma ellipse."""
    from mpl_toolkits.axes_grid1.anchored_artists import AnchoredSizeBar

    span = xlim[1] - xlim[0]
    # distance rings around the pad, labelled to the north-east
    far = math.hypot(max(abs(xlim[0]), abs(xlim[1])), max(abs(ylim[0]), abs(ylim[1])))
    near = 0.0 if (xlim[0] <= 0 <= xlim[1] and ylim[0] <= 0 <= ylim[1]) else math.hypot(
        max(xlim[0], 0, -xlim[1]), max(ylim[0], 0, -ylim[1]))
    step = _nice(max(far - near, span) / 4)
    t = np.linspace(0, 2 * np.pi, 241)
    r = step * max(1, math.ceil(near / step))
    count = 0
    while r <= far and count < 12:
        ax.plot(r * np.sin(t), r * np.cos(t), color="#9a9a9a", lw=0.6, ls=(0, (4, 4)), zorder=1)
        for az in (45, 225):
            lx, ly = r * math.sin(math.radians(az)), r * math.cos(math.radians(az))
            if xlim[0] < lx < xlim[1] and ylim[0] < ly < ylim[1]:
                ax.text(lx, ly, _km(r), fontsize=7, color="#666666", ha="left", va="bottom", zorder=1,
                        bbox=dict(boxstyle="round,pad=0.1", fc="white", ec="none", alpha=0.7))
                break
        r += step
        count += 1
    if bnd is not None:
        bx, by = np.append(bnd[0], bnd[0][0]), np.append(bnd[1], bnd[1][0])
        ax.plot(bx, by, color=export.BOUNDARY_COLOR, lw=2.2, zorder=3)
    if pts[0].size:
        ax.scatter(pts[0], pts[1], s=3, color=color, alpha=0.35, linewidths=0, zorder=2, rasterized=True)
        if bnd is not None:
            out = ~stats.points_in_polygon(pts[0], pts[1], *bnd)
            if out.any():  # the landings that make the verdict: drawn so they cannot be missed
                ax.scatter(pts[0][out], pts[1][out], s=14, marker="s", facecolor="none", edgecolor="#8b0000",
                           linewidths=0.8, zorder=6, rasterized=True)
    for ell in blk["ellipses"]:
        ls, lw = _ELLIPSE_STYLE.get(ell["p"], ("-", 1.2))
        e, n = _outline(ell)
        ax.plot(e, n, color=color, ls=ls, lw=lw, zorder=4)
    e, n = _outline(blk["three_sigma"])
    ax.plot(e, n, color="black", lw=2.0, zorder=5)
    ax.plot(blk["center_east_m"], blk["center_north_m"], marker="X", ms=9, color="black", mec="white", zorder=6, ls="none")
    if members:
        _draw_member_means(ax, members)
    ax.plot(0, 0, marker="^", ms=10, color="#111111", mec="white", zorder=7, ls="none")
    ax.set_xlim(*xlim)
    ax.set_ylim(*ylim)
    ax.set_aspect("equal", adjustable="box")
    ax.set_xlabel("metres east of the pad")
    ax.set_ylabel("metres north of the pad")
    ax.ticklabel_format(style="plain", useOffset=False)
    ax.tick_params(labelsize=8)
    ax.set_title(title, fontsize=10)
    ax.grid(alpha=0.15)
    bar = _nice(span / 5)
    ax.add_artist(AnchoredSizeBar(ax.transData, bar, _km(bar), "lower right", pad=0.5, sep=4, frameon=True,
                                  size_vertical=span / 250, fontproperties={"size": 8}))
    ax.annotate("", xy=(0.06, 0.90), xytext=(0.06, 0.76), xycoords="axes fraction",
                arrowprops=dict(arrowstyle="-|>,head_width=0.35,head_length=0.7", lw=1.8, color="black"))
    ax.text(0.06, 0.955, "N", transform=ax.transAxes, ha="center", va="center", fontsize=11, fontweight="bold",
            bbox=dict(boxstyle="round,pad=0.15", fc="white", ec="none", alpha=0.85))


def _member_means(members):
    """The weather members' mean landing points (east, north) [m] and their row counts."""
    rows = [m for m in members.get("members") or [] if isinstance(m, dict)]
    return (np.array([m["mean_east_m"] for m in rows], dtype=float),
            np.array([m["mean_north_m"] for m in rows], dtype=float),
            np.array([m["n"] for m in rows], dtype=float))


def _draw_member_means(ax, members):
    """Small diamonds at the members' mean landing points, and the 1-sigma ellipse of those
    means (the between-member covariance's axes) around their count-weighted centre."""
    east, north, n = _member_means(members)
    if not east.size:
        return
    ax.scatter(east, north, s=14, marker="D", facecolor="white", edgecolor=_MEMBER_COLOR, linewidths=0.8, zorder=6)
    if members.get("between_semi_major_m"):
        e, nn = stats.ellipse_outline(float(n @ east / n.sum()), float(n @ north / n.sum()),
                                      members["between_semi_major_m"], members["between_semi_minor_m"],
                                      members["between_orientation_deg"], n=120)
        ax.plot(e, nn, color=_MEMBER_COLOR, lw=1.2, zorder=5)


def _map_figure(s, blk, pts, bnd, members=None):
    color = export.SCENARIO_COLORS.get(s, "#555555")
    t3 = blk["three_sigma"]
    e99 = blk["ellipses"][-1]
    o3, o99 = _outline(t3), _outline(e99)
    me, mn, _ = _member_means(members or {})
    # close-up: the 99 % and 3-sigma ellipses, the members' means (and the pad when it is near them)
    xs = np.concatenate([o3[0], o99[0], [blk["center_east_m"]], me])
    ys = np.concatenate([o3[1], o99[1], [blk["center_north_m"]], mn])
    xl, yl = _square_limits(xs, ys, margin=0.25)
    half = (xl[1] - xl[0]) / 2
    if math.hypot(blk["center_east_m"], blk["center_north_m"]) < 2.5 * half:
        xl, yl = _square_limits(np.append(xs, 0), np.append(ys, 0), margin=0.2)
    # range view: boundary, pad, every plotted landing and the 3-sigma ellipse
    rx = [xs, [0.0], pts[0]]
    ry = [ys, [0.0], pts[1]]
    if bnd is not None:
        rx.append(bnd[0])
        ry.append(bnd[1])
    rxl, ryl = _square_limits(np.concatenate(rx), np.concatenate(ry), margin=0.08)
    fig, axes = plt.subplots(1, 2, figsize=(11, 5.8))
    _draw_map(axes[0], blk, pts, bnd, color, rxl, ryl, "Range view" + (" (boundary in black)" if bnd is not None else ""),
              members)
    _draw_map(axes[1], blk, pts, bnd, color, xl, yl, "Close-up on the ellipses", members)
    handles = [
        Line2D([], [], ls="none", marker="o", ms=4, color=color, alpha=0.6, label=f"landings ({pts[0].size:,} of {blk['n']:,} shown)"),
        *[Line2D([], [], color=color, ls=_ELLIPSE_STYLE[p][0], lw=_ELLIPSE_STYLE[p][1], label=f"{int(p * 100)} % containment") for p in (0.5, 0.9, 0.95, 0.99)],
        Line2D([], [], color="black", lw=2.0, label="3-sigma ellipse"),
        Line2D([], [], ls="none", marker="X", ms=8, color="black", label="mean landing point"),
        Line2D([], [], ls="none", marker="^", ms=8, color="#111111", label="pad"),
    ]
    if me.size:
        handles += [Line2D([], [], ls="none", marker="D", ms=5, mfc="white", mec=_MEMBER_COLOR,
                           label=f"mean of each weather member ({me.size})"),
                    Line2D([], [], color=_MEMBER_COLOR, lw=1.2, label="1-sigma ellipse of the member means")]
    if bnd is not None:
        handles.append(Line2D([], [], color=export.BOUNDARY_COLOR, lw=2.2, label="range boundary"))
        if (blk.get("outside_range") or {}).get("count"):
            handles.append(Line2D([], [], ls="none", marker="s", ms=5, mfc="none", mec="#8b0000", label="landing outside boundary"))
    handles.append(Line2D([], [], color="#9a9a9a", lw=0.8, ls=(0, (4, 4)), label="distance from pad"))
    fig.legend(handles=handles, loc="lower center", ncol=5, fontsize=8, frameon=False)
    fig.subplots_adjust(left=0.08, right=0.98, top=0.95, bottom=0.18, wspace=0.28)
    return fig


def _apogee_values(run_dir):
    vals = []
    for b in stats._iter_batches(run_dir, ["status", "apogee_altitude_m"]):
        a = b["apogee_altitude_m"]
        vals.append(a[(b["status"] == "ok") & np.isfinite(a)])
    return np.concatenate(vals) if vals else np.zeros(0)


def _wind_profile(manifest):
    """The wind profile flown, from ``manifest["wind"]["profile"]``, or None (older runs).

    Returns
    -------
    dict with ndarrays ``z`` (height above the pad [m]), ``speed`` [m/s], ``from_deg`` [deg] and,
    when recorded for the same heights, ``temperature_k`` [K] and ``pressure_pa`` [Pa]; sorted by
    height, non-finite rows dropped.
    """
    w = manifest.get("wind")
    prof = w.get("profile") if isinstance(w, dict) else None
    if not isinstance(prof, dict) or any(prof.get(k) is None for k in ("height_agl_m", "speed_mps", "from_deg")):
        return None
    try:
        z = np.asarray(prof.get("height_agl_m"), dtype=float).ravel()
        v = np.asarray(prof.get("speed_mps"), dtype=float).ravel()
        d = np.asarray(prof.get("from_deg"), dtype=float).ravel()
    except (TypeError, ValueError):
        return None
    if z.size == 0 or z.shape != v.shape or z.shape != d.shape:
        return None
    out = {"z": z, "speed": v, "from_deg": d}
    for key in ("temperature_k", "pressure_pa"):
        try:
            a = np.asarray(prof.get(key), dtype=float).ravel() if prof.get(key) is not None else None
        except (TypeError, ValueError):
            a = None
        if a is not None and a.shape == z.shape:
            out[key] = a
    keep = np.isfinite(z) & np.isfinite(v) & np.isfinite(d)
    if not keep.any():
        return None
    order = np.argsort(z[keep], kind="stable")
    return {k: a[keep][order] for k, a in out.items()}


def _wind_top(prof, summary):
    """Top of the wind plot and table, and the highest apogee (None when unknown). [m]

    15 % above the highest apogee of the run (the nominal one when no rocket reached apogee), but
    not above the recorded profile's top when that already clears the apogee.
    """
    apo = (summary.get("apogee_altitude_m") or {}).get("max")
    if not isinstance(apo, (int, float)):
        apo = (summary.get("nominal") or {}).get("apogee_altitude_m")
    recorded = float(prof["z"].max())
    if isinstance(apo, (int, float)) and apo > 0:
        top = 1.15 * float(apo)
        return (min(top, recorded) if recorded >= apo else top), float(apo)
    return max(recorded, 100.0), None


def _flown_wind(prof, z):
    """Nominal wind at heights z [m] AGL as the model flies it: components interpolated linearly
    between the profile's nodes and held beyond its ends (:meth:`dispersion.wind.WindProfile.east_north`).
    Returns (speed [m/s], from-direction [deg] in [0, 360))."""
    east, north = wind.components_from(prof["speed"], prof["from_deg"])
    return wind.speed_from(np.interp(z, prof["z"], east), np.interp(z, prof["z"], north))


def _number(x):
    return float(x) if isinstance(x, (int, float)) and not isinstance(x, bool) and math.isfinite(x) else None


def _wind_figure(prof, summary, block):
    """Speed and from-direction of the nominal wind flown against height above the pad.

    ``block`` is ``manifest["wind"]``: its ``top_agl_m`` / ``bottom_agl_m`` (the wind data's
    extent; None for an analytic model) shade where the engine holds the data's end value.
    """
    top, apo = _wind_top(prof, summary)
    z = np.linspace(0.0, top, 600)
    speed, frm = _flown_wind(prof, z)
    fig, (a1, a2) = plt.subplots(1, 2, figsize=(9, 3.8), sharey=True, layout="constrained")
    a1.plot(speed, z, color="#1f4e8c", lw=1.6)
    nodes = (prof["z"] >= 0) & (prof["z"] <= top)
    if np.count_nonzero(nodes) <= 80:  # few recorded levels: show them; many draw as a curve
        a1.plot(prof["speed"][nodes], prof["z"][nodes], "o", ms=3, color="#1f4e8c")
        a2.plot(prof["from_deg"][nodes] % 360.0, prof["z"][nodes], "o", ms=3, color="#7a3b00")
    calm = speed < 0.05  # no direction in calm air
    a2.plot(frm[~calm], z[~calm], ".", ms=1.6, color="#7a3b00")
    data_top, data_bot = _number(block.get("top_agl_m")), _number(block.get("bottom_agl_m"))
    recorded = float(prof["z"].max())
    shades = []
    if data_top is not None and data_top < top:
        shades.append((max(data_top, 0.0), top, "above the wind data: its top value held"))
    elif recorded < top:
        shades.append((recorded, top, "above the recorded profile"))
    if data_bot is not None and data_bot > 0:
        shades.append((0.0, min(data_bot, top), "below the wind data: its lowest value held"))
    for ax in (a1, a2):
        if apo is not None:
            ax.axhline(apo, color="#c0392b", lw=1.2, ls="--")
        for lo, hi, _ in shades:
            ax.axhspan(lo, hi, color="#b08900", alpha=0.14, lw=0)
        ax.grid(alpha=0.25)
        ax.set_ylim(0, top)
    for lo, hi, label in shades:
        a2.text(4, (lo + hi) / 2, label, fontsize=7.5, color="#6b4e00", va="center",
                bbox=dict(boxstyle="round,pad=0.1", fc="white", ec="none", alpha=0.7))
    if apo is not None:
        a1.text(0.02, apo, f"highest apogee {apo:,.0f} m", color="#c0392b", fontsize=8, ha="left", va="bottom",
                transform=a1.get_yaxis_transform(), bbox=dict(boxstyle="round,pad=0.1", fc="white", ec="none", alpha=0.8))
    a1.set_xlim(left=0)
    a1.set_xlabel("wind speed [m/s]")
    a1.set_ylabel("height above the pad [m]")
    a2.set_xlim(0, 360)
    a2.set_xticks([0, 90, 180, 270, 360], ["N 0", "E 90", "S 180", "W 270", "N 360"])
    a2.set_xlabel("wind from [deg, clockwise from true north]")
    a1.ticklabel_format(axis="y", style="plain", useOffset=False)
    fig.suptitle("Nominal wind flown (before the per-rocket wind uncertainties)", fontsize=10)
    return fig


def _member_profiles(block):
    """The members' wind from ``manifest["wind"]["members"]["profiles"]``, or None.

    Returns
    -------
    dict with ``z`` (H,) height above the pad [m], ``speed`` (M, H) [m/s] and ``from_deg``
    (M, H) [deg]; non-finite values are NaN.
    """
    prof = block.get("profiles") if isinstance(block, dict) else None
    if not isinstance(prof, dict):
        return None
    try:
        z = np.asarray(prof.get("height_agl_m"), dtype=float).ravel()
        speed = np.atleast_2d(np.asarray(prof.get("speed_mps"), dtype=float))
        frm = np.atleast_2d(np.asarray(prof.get("from_deg"), dtype=float))
    except (TypeError, ValueError):
        return None
    if z.size == 0 or speed.shape != frm.shape or speed.shape[1] != z.size:
        return None
    return {"z": z, "speed": speed, "from_deg": frm}


_ENVELOPE_KEYS = ("speed_min_mps", "speed_p10_mps", "speed_median_mps", "speed_p90_mps", "speed_max_mps",
                  "mean_from_deg", "direction_spread_deg")


def _member_envelope(env):
    """The members' envelope (``wind_members.envelope``) as arrays (None marks NaN), or None."""
    if not isinstance(env, dict):
        return None
    try:
        out = {"z": np.asarray(env.get("height_agl_m"), dtype=float).ravel()}
        for key in _ENVELOPE_KEYS:
            out[key] = np.asarray([np.nan if v is None else v for v in env.get(key) or []], dtype=float)
    except (TypeError, ValueError):
        return None
    if out["z"].size == 0 or any(out[k].shape != out["z"].shape for k in _ENVELOPE_KEYS):
        return None
    return out


def _up_to(z, top):
    """Mask of the heights z [m] not above top, and of the first one above it."""
    keep = z <= top
    above = np.nonzero(~keep)[0]
    if above.size:
        keep[above[np.argmin(z[above])]] = True
    return keep


def _wrap_about(deg, centre):
    """Directions [deg] moved by whole turns into [centre - 180, centre + 180)."""
    return centre + (np.asarray(deg, dtype=float) - centre + 180.0) % 360.0 - 180.0


def _broken(x, z):
    """x, z with NaN inserted where x jumps by more than half a turn (a direction wrapped at the
    edge of the axis), so that a line is not drawn across the plot."""
    at = np.nonzero(np.abs(np.diff(x)) > 180.0)[0] + 1
    return np.insert(x, at, np.nan), np.insert(z, at, np.nan)


def _members_block(manifest):
    """``manifest["wind"]["members"]`` (a dict), or {} when the run records none."""
    w = manifest.get("wind")
    block = w.get("members") if isinstance(w, dict) else None
    return block if isinstance(block, dict) else {}


def _members_figure(wm, block, summary):
    """Speed and from-direction of every weather member against height above the pad.

    ``wm`` is ``summary["wind_members"]`` (labels, nominal, envelope), ``block``
    ``manifest["wind"]["members"]`` (each member's profile). Left: one thin line per member, the
    p10-p90 band and the min-max envelope shaded, the median dashed, the nominal member in red.
    Right: the from-direction of the members' mean wind vector with +- their circular standard
    deviation shaded, each member's direction as grey dots (where it blows over 1 m/s). None when
    neither the profiles nor the envelope are recorded.
    """
    prof = _member_profiles(block)
    env = _member_envelope(wm.get("envelope")) or _member_envelope(block.get("envelope"))
    if prof is None and env is None:
        return None
    top, apo = _wind_top({"z": (prof or env)["z"]}, summary)
    # heights up to the plot's top (and the next level, so the lines reach it): the speed axis fits them
    prof = prof and {k: a[..., _up_to(prof["z"], top)] for k, a in prof.items()}
    env = env and {k: a[_up_to(env["z"], top)] for k, a in env.items()}
    labels = [str(x) for x in wm.get("labels") or []]
    nominal = labels.index(wm["nominal"]) if wm.get("nominal") in labels else None
    if prof is None or nominal is None or nominal >= prof["speed"].shape[0]:
        nominal = None  # no profile of it to draw
    fig, (a1, a2) = plt.subplots(1, 2, figsize=(9, 4.4), sharey=True, layout="constrained")
    handles = []
    if env is not None:
        a1.fill_betweenx(env["z"], env["speed_min_mps"], env["speed_max_mps"], color="#1f4e8c", alpha=0.13, lw=0)
        a1.fill_betweenx(env["z"], env["speed_p10_mps"], env["speed_p90_mps"], color="#1f4e8c", alpha=0.3, lw=0)
        a1.plot(env["speed_median_mps"], env["z"], color="#1f4e8c", lw=1.4, ls="--")
        handles += [Patch(color="#1f4e8c", alpha=0.13, lw=0, label="min to max of the members"),
                    Patch(color="#1f4e8c", alpha=0.3, lw=0, label="10 % to 90 % of the members"),
                    Line2D([], [], color="#1f4e8c", lw=1.4, ls="--", label="median")]
    if prof is not None:
        for row in prof["speed"]:
            a1.plot(row, prof["z"], color="#444444", lw=0.4, alpha=0.45)
        handles.append(Line2D([], [], color="#444444", lw=0.6, label=f"each member ({prof['speed'].shape[0]})"))
    # the direction axis is centred on the members' mean direction, so a spread across north stays whole
    dirs = env["mean_from_deg"] if env is not None else prof["from_deg"].ravel()
    rad = np.radians(dirs[np.isfinite(dirs)])
    centre = float(np.degrees(np.arctan2(np.sin(rad).mean(), np.cos(rad).mean()))) % 360.0 if rad.size else 180.0
    if prof is not None:
        fast = prof["speed"] > 1.0
        for row, ok in zip(prof["from_deg"], fast):
            a2.plot(_wrap_about(row[ok], centre), prof["z"][ok], ".", ms=1.2, color="#444444", alpha=0.35)
    if env is not None:
        mean = _wrap_about(env["mean_from_deg"], centre)
        spread = env["direction_spread_deg"]
        band = np.isfinite(mean) & np.isfinite(spread)
        a2.fill_betweenx(env["z"], mean - spread, mean + spread, where=band, color="#7a3b00", alpha=0.2, lw=0)
        a2.plot(*_broken(mean, env["z"]), color="#7a3b00", lw=1.5)
        handles += [Line2D([], [], color="#7a3b00", lw=1.5, label="direction of the members' mean wind"),
                    Patch(color="#7a3b00", alpha=0.2, lw=0, label="\u00b1 circular std of their directions")]
    if nominal is not None:
        lab = labels[nominal]
        a1.plot(prof["speed"][nominal], prof["z"], color="#c0392b", lw=1.8)
        ok = prof["speed"][nominal] > 1.0
        a2.plot(_wrap_about(prof["from_deg"][nominal][ok], centre), prof["z"][ok], ".", ms=2.4, color="#c0392b")
        handles.append(Line2D([], [], color="#c0392b", lw=1.8, label=f"nominal member ({lab})"))
    for ax in (a1, a2):
        if apo is not None:
            ax.axhline(apo, color="#c0392b", lw=1.0, ls="--")
        ax.grid(alpha=0.25)
        ax.set_ylim(0, top)
    if apo is not None:
        handles.append(Line2D([], [], color="#c0392b", lw=1.0, ls="--", label=f"highest apogee {apo:,.0f} m"))
    a1.set_xlim(left=0)
    a1.set_xlabel("wind speed [m/s]")
    a1.set_ylabel("height above the pad [m]")
    a1.ticklabel_format(axis="y", style="plain", useOffset=False)
    ticks = np.arange(90.0 * math.ceil((centre - 180.0) / 90.0), centre + 180.0, 90.0)
    a2.set_xlim(centre - 180.0, centre + 180.0)
    a2.set_xticks(ticks, [f"{'NESW'[int(round(t % 360 / 90)) % 4]} {t % 360:.0f}" for t in ticks])
    a2.set_xlabel("wind from [deg, clockwise from true north]")
    fig.legend(handles=handles, loc="outside lower center", ncol=3, fontsize=7.5, frameon=False)
    fig.suptitle("Weather members: the wind each rocket may fly", fontsize=10)
    return fig


def render_figures(run_dir, summary):
    """Render the report's figures; write ``figures/*.png`` and return {name: png bytes}.

    Names: ``apogee_histogram``, ``wind_profile`` when the manifest records the wind flown,
    ``wind_members`` in a run flying weather members (their profiles or envelope recorded), and
    ``landing_<scenario>`` for every flown scenario with landings (with the members' mean landing
    points in a member run). At most :data:`MAP_POINTS` landing points are drawn per map (every
    k-th rocket).
    """
    run_dir = Path(run_dir)
    manifest = stats.load_manifest(run_dir)
    site = (manifest.get("site") or {}).get("config") or {}
    bnd = stats.boundary_enu(site)
    figs = {"apogee_histogram": _png(_apogee_figure(_apogee_values(run_dir), summary))}
    prof = _wind_profile(manifest)
    if prof is not None:
        figs["wind_profile"] = _png(_wind_figure(prof, summary, manifest["wind"]))
    wm = summary.get("wind_members") or {}
    if wm:
        fig = _members_figure(wm, _members_block(manifest), summary)
        if fig is not None:
            figs["wind_members"] = _png(fig)
    for s in summary.get("scenarios") or []:
        blk = summary["landing"].get(s) or {}
        if not blk.get("n"):
            continue
        pts = stats.sample_points(run_dir, f"landing_{s}_east_m", f"landing_{s}_north_m", MAP_POINTS, n_valid=blk["n"])
        figs[f"landing_{s}"] = _png(_map_figure(s, blk, pts, bnd, (wm.get("landing") or {}).get(s)))
    for name, data in figs.items():
        stats.atomic_write_bytes(run_dir / "figures" / f"{name}.png", data)
    return figs


# ---------------------------------------------------------------------------------- HTML

_CSS = """
body { font-family: "DejaVu Sans", "Helvetica Neue", Arial, sans-serif; font-size: 10.5pt; color: #111;
       max-width: 1000px; margin: 1.5em auto; padding: 0 1em; line-height: 1.4; }
h1 { font-size: 17pt; margin: 0 0 0.3em 0; }
h2 { font-size: 13pt; border-bottom: 2px solid #333; padding-bottom: 2px; margin-top: 1.6em; }
h3 { font-size: 11.5pt; margin: 1.2em 0 0.4em 0; }
.verdict { font-size: 14pt; font-weight: bold; padding: 0.6em 0.9em; border: 3px solid; margin: 0.8em 0; }
.verdict small { display: block; font-size: 9.5pt; font-weight: normal; margin-top: 0.3em; }
.go { color: #0b5d1e; border-color: #0b5d1e; background: #e6f4ea; }
.nogo { color: #8b0000; border-color: #8b0000; background: #fdecea; }
.noboundary { color: #6b4e00; border-color: #b08900; background: #fff8e1; }
.warn { color: #8b0000; font-weight: bold; }
.notes { background: #fff8e1; border-left: 4px solid #b08900; padding: 0.4em 0.8em; margin: 0.6em 0; }
.inputwarn { background: #fff1e0; border: 3px solid #b35900; color: #4a2500; padding: 0.4em 0.8em; margin: 0.6em 0; }
.inputwarn ul { margin: 0.2em 0; }
td.cross { color: #8b0000; background: #fdecea; font-weight: bold; }
p.small { font-size: 9pt; color: #444; }
.lead { background: #eef4fb; border-left: 4px solid #1f4e8c; padding: 0.3em 0.7em; margin: 0.6em 0; }
.lead ul { margin: 0.2em 0; }
td.nw { white-space: nowrap; }
table { border-collapse: collapse; margin: 0.4em 0 0.8em 0; font-size: 9.5pt; }
th, td { border: 1px solid #bbb; padding: 2px 7px; text-align: right; vertical-align: top; }
th { background: #eee; }
td.l, th.l { text-align: left; white-space: nowrap; }
table.facts td:first-child { text-align: left; font-weight: bold; background: #f6f6f6; }
table.facts td { text-align: left; }
.grid { display: flex; flex-wrap: wrap; gap: 1.2em; }
.bar { display: inline-block; height: 0.7em; vertical-align: middle; }
.bar.pos { background: #c0392b; } .bar.neg { background: #2e6db4; }
figure { margin: 0.5em 0; }
figure img { width: 100%; height: auto; border: 1px solid #ddd; }
figcaption { font-size: 9pt; color: #444; }
.mono { font-family: "DejaVu Sans Mono", monospace; font-size: 9pt; word-break: break-all; }
@media print {
  @page { size: A4; margin: 14mm 12mm; }
  body { max-width: none; margin: 0; padding: 0; font-size: 9.5pt; }
  h2 { page-break-after: avoid; break-after: avoid; }
  h3 { page-break-after: avoid; break-after: avoid; }
  figure, table, .verdict, .scenario-head { page-break-inside: avoid; break-inside: avoid; }
  .scenario { page-break-before: always; break-before: page; }
  .verdict, .go, .nogo, .noboundary, .inputwarn, td.cross, th, .bar, .lead { -webkit-print-color-adjust: exact; print-color-adjust: exact; }
}
"""


def _img(name, png, alt):
    b64 = base64.b64encode(png).decode("ascii")
    return f'<img src="data:image/png;base64,{b64}" alt="{_e(alt)}" id="fig-{_e(name)}">'


def _facts_table(rows):
    body = "".join(f"<tr><td>{_e(k)}</td><td>{v}</td></tr>" for k, v in rows)
    return f'<table class="facts">{body}</table>'


def _verdict_html(summary, max_outside):
    code, lines = stats.verdict(summary, max_outside)
    crit = (f"Criterion: in every scenario, the one-sided 95 % upper confidence bound on the probability "
            f"of landing outside the range boundary must not exceed {max_outside:.1e}.")
    detail = "<br>".join(_e(x) for x in lines if not x.startswith("GO:"))
    if code == 0:
        return f'<div class="verdict go">GO: landing outside the range boundary is demonstrated unlikely<small>{_e(crit)}<br>{detail}</small></div>'
    if code == 2:
        return ('<div class="verdict noboundary">NO VERDICT: no range boundary given<small>The site file has no '
                "<code>[range] boundary_deg</code>: the probability of landing outside the range was not computed. "
                "Judge the maps and distances below against the range by hand.</small></div>")
    return f'<div class="verdict nogo">NO-GO: landing outside the range boundary is not shown unlikely enough<small>{_e(crit)}<br>{detail}</small></div>'


def _ellipse_table(blk, with_latlon=True):
    head = ("<tr><th>ellipse</th><th>fraction inside</th><th>semi-major [m]</th><th>semi-minor [m]</th>"
            "<th>major axis azimuth [deg]</th><th>centre E [m]</th><th>centre N [m]</th>"
            + ("<th>centre lat [deg]</th><th>centre lon [deg]</th>" if with_latlon else "") + "</tr>")
    rows = []
    entries = [(f"{int(round(e['p'] * 100))} %", e) for e in blk["ellipses"]]
    if blk.get("three_sigma"):
        entries.append(("3-sigma", blk["three_sigma"]))
    for label, e in entries:
        ll = (f"<td>{_num(e.get('center_lat_deg'), '{:.6f}')}</td><td>{_num(e.get('center_lon_deg'), '{:.6f}')}</td>"
              if with_latlon else "")
        rows.append(
            f"<tr><td class='l'>{label}</td><td>{100 * e['containment']:.2f} %</td>"
            f"<td>{_num(e['semi_major_m'])}</td><td>{_num(e['semi_minor_m'])}</td><td>{e['orientation_deg']:.1f}</td>"
            f"<td>{_num(e['center_east_m'])}</td><td>{_num(e['center_north_m'])}</td>{ll}</tr>"
        )
    return f"<table>{head}{''.join(rows)}</table>"


def _scenario_html(s, blk, figs, max_outside, has_boundary=True):
    label = export.SCENARIO_LABELS.get(s, s)
    out = [f'<section class="scenario"><h3 class="scenario-head">Landing: {_e(label)}</h3>']
    if not blk.get("n"):
        out.append(f"<p class='warn'>No ok rocket has a landing in this scenario ({_e(blk.get('note'))}).</p></section>")
        return "".join(out)
    failed = {k: v for k, v in (blk.get("status_counts") or {}).items() if k != "ok"}
    if failed:
        why = ", ".join(f"{v} {_e(k)}" for k, v in failed.items())
        out.append(f"<p class='warn'>{sum(failed.values())} rockets have no landing in this "
                   f"scenario ({why}); the statistics below are over the {blk['n']} that have "
                   "one, and the go / no-go check counts the others as outside.</p>")
    png = figs.get(f"landing_{s}")
    if png is not None:
        out.append(
            f"<figure>{_img(f'landing_{s}', png, f'map of {label} landings')}<figcaption>Left: the whole range; right: close-up. "
            "Points are simulated landings (every k-th rocket when there are many); coloured lines are the containment "
            "ellipses, black the 3-sigma ellipse, X the mean landing point, triangle the pad. Axes in metres east and "
            "north of the pad, equal scale.</figcaption></figure>"
        )
    d = blk["distance_from_pad_m"]
    o = blk.get("outside_range")
    spd = blk.get("landing_speed_mps") or {}
    tm = blk.get("landing_time_s") or {}
    out.append('<div class="grid"><div>')
    out.append(
        "<table><tr><th class='l'>distance from pad</th><th>p50</th><th>p95</th><th>p99</th><th>max</th></tr>"
        f"<tr><td class='l'>[m]</td><td>{_num(d['p50'])}</td><td>{_num(d['p95'])}</td><td>{_num(d['p99'])}</td>"
        f"<td>{_num(d['max'])}</td></tr></table>"
    )
    out.append("</div><div>")
    if o and o.get("upper_anytime") is not None:  # run --until-decided: the valid bound
        flag = " class='warn'" if o["upper_anytime"] > max_outside else ""
        out.append(
            "<table><tr><th class='l'>outside range</th><th>count</th><th>of</th><th>probability</th>"
            "<th>anytime-valid upper bound</th><th>fixed-N 95 % bound (not valid after stopping)</th></tr>"
            f"<tr><td class='l'>landings</td><td>{o['count']:,}</td><td>{o['n']:,}</td><td>{o['probability']:.2e}</td>"
            f"<td{flag}>{o['upper_anytime']:.2e}</td><td>{o['upper_95']:.2e}</td></tr></table>"
        )
    elif o:
        flag = " class='warn'" if o["upper_95"] > max_outside else ""
        out.append(
            "<table><tr><th class='l'>outside range</th><th>count</th><th>of</th><th>probability</th><th>95 % upper bound</th></tr>"
            f"<tr><td class='l'>landings</td><td>{o['count']:,}</td><td>{o['n']:,}</td><td>{o['probability']:.2e}</td>"
            f"<td{flag}>{o['upper_95']:.2e}</td></tr></table>"
        )
    else:
        out.append("<p>Outside-range probability: not computed (no range boundary).</p>")
    out.append("</div><div>")
    out.append(
        "<table><tr><th class='l'>at landing</th><th>mean</th><th>max</th></tr>"
        f"<tr><td class='l'>speed [m/s]</td><td>{_num(spd.get('mean'), '{:.1f}')}</td><td>{_num(spd.get('max'), '{:.1f}')}</td></tr>"
        f"<tr><td class='l'>time of flight [s]</td><td>{_num(tm.get('mean'), '{:.0f}')}</td><td>{_num(tm.get('max'), '{:.0f}')}</td></tr></table>"
    )
    out.append("</div></div>")
    out.append(_margin_html(blk, has_boundary))
    out.append(_ellipse_table(blk))
    out.append("</section>")
    return "".join(out)


def _sensitivity_html(summary):
    sens = summary.get("sensitivity") or {}
    rho = sens.get("rho") or {}
    if not sens.get("inputs"):
        return "<p>No perturbed inputs: nothing to rank.</p>"
    names = {"apogee_altitude_m": "apogee altitude"}
    for s in stats.SCENARIOS:
        names[f"landing_{s}_distance_m"] = f"landing distance, {export.SCENARIO_LABELS[s]}"
    order = [f"landing_{s}_distance_m" for s in stats.SCENARIOS] + ["apogee_altitude_m"]
    tables = []
    for t in order:
        if t not in rho:
            continue
        items = sorted(rho[t].items(), key=lambda kv: -abs(kv[1]) if kv[1] is not None else 1.0)
        rows = []
        for rank, (inp, r) in enumerate(items, 1):
            if r is None:
                cell, bar = "constant", ""
            else:
                cell = f"{r:+.2f}"
                bar = f'<span class="bar {"pos" if r >= 0 else "neg"}" style="width:{abs(r) * 60:.0f}px"></span>'
            rows.append(f"<tr><td>{rank}</td><td class='l'>{_e(inp)}</td><td>{cell}</td><td class='l'>{bar}</td></tr>")
        tables.append(
            f"<div><table><tr><th colspan='4' class='l'>{_e(names.get(t, t))}</th></tr>"
            "<tr><th>#</th><th class='l'>input</th><th>rho</th><th class='l'></th></tr>" + "".join(rows) + "</table></div>"
        )
    return (
        "<p>Spearman rank correlation of each perturbed input with the output, over ok rockets, inputs ranked by |rho|. "
        "+1: the output always grows with the input; 0: no monotone relation; 'constant': the input did not vary. "
        "A rank correlation shows which uncertainties matter most; it is not a causal decomposition.</p>"
        f'<div class="grid">{"".join(tables)}</div>'
    )


_ASSUMPTIONS = """
<ul>
{model}
<li><b>Ground.</b> Flat ground at pad elevation in a local East-North-Up frame; landing is height zero above
the pad. Terrain above or below the pad moves real landings; latitude/longitude come from an exact WGS84 conversion
of that flat-ground point.</li>
<li><b>Earth and air.</b> WGS84 normal gravity with the free-air term and Coriolis; U.S. Standard Atmosphere 1976
(shifted to the site's ground conditions or replaced by a sounding when given).</li>
<li><b>Wind.</b> Horizontal only, a function of altitude ({wind}), varied per rocket by the run's wind
uncertainties (and turbulence when configured). No vertical gusts, no change of the wind during the flight:
the landing zones are only as good as the forecast or sounding used.</li>
<li><b>Recovery.</b> Under a parachute only the parachute's drag is counted (body drag neglected, as RocketPy and
OpenRocket do). Scenarios: {scenarios}
<i>ballistic</i> = no parachute opens: the whole rocket falls with its body drag. Separated parts and debris are not modelled.</li>
<li><b>Settled canopy descent.</b> Once a canopy is fully open, no timed opening is still to come and the rocket's
acceleration has fallen below 0.02 g vertically and 0.1 g horizontally, the descent is integrated over height instead
of time, with the quadratic drag linearised about the local terminal state: the rocket sinks at the quasi-steady
terminal speed (with its lag behind the thickening air, and the slowing from the horizontal air speed) while its
horizontal velocity relaxes towards the wind plus the Coriolis offset, both solved in closed form over cells of at most
50 m (on the turbulence nodes; finer near the ground), ending exactly at the ground or at the main's deployment
altitude. Tested against the time-stepping engine at a quarter of every step, on the thesis rocket and Calisto,
with and without turbulence: landings within 0.45 m, landing times within 0.007 s, landing speeds within 0.15 m/s.</li>
<li><b>Containment ellipses</b> (50, 90, 95, 99 %): the sample covariance ellipse around the mean landing point, scaled
so that exactly that fraction of the simulated landings lies inside (the quantile of the Mahalanobis distance). They hold
their fraction for any shape of cloud, but they are ellipses: a curved or two-lobed cloud is covered loosely.</li>
<li><b>3-sigma ellipse</b> (the convention of FAA 14 CFR 101.29, "three standard deviations of the mean impact point"):
semi-axes three times the square roots of the covariance eigenvalues. In two dimensions it holds 1 - exp(-9/2) = 98.9 %
of a Gaussian cloud, not the 99.7 % of the one-dimensional rule; the tables give the fraction measured.</li>
<li><b>Probability of landing outside the range</b>: the fraction of simulated landings outside the boundary polygon
(tested in the pad's ENU plane; polygon edges are straight lines there) with a one-sided 95 % Clopper-Pearson upper bound
(Clopper &amp; Pearson 1934). With zero landings outside in N rockets the bound is about 3/N: a run can only demonstrate a
probability as small as its size allows.</li>
<li><b>Which rockets count where.</b> A rocket's ascent and each of its descents end with a status (run facts and
scenario sections). The apogee statistics, the run's extremes (such as the lowest rail exit speed) and the apogee and
main-deployment ellipses are over the rockets whose ascent ended ok. A scenario's landing statistics (its map, ellipses,
distances from the pad and to the boundary, landing speed and time, and the count and probability outside the range in
its table) are over the rockets whose ascent and whose descent in that scenario both ended ok, with a finite landing
point. The rank correlations use, for each output, the rockets its statistics use. The go / no-go verdict does not
leave anyone out: in each scenario, every rocket flown without such a landing is counted as landing outside the range
in the 95 % upper bound; a scenario with no such landing, or a run with fewer rockets than planned, is no-go. All
probabilities are conditional on the modelled uncertainties being the only ones.</li>
</ul>
"""



def _model_html(rcfg, nominal):
    """The flight model's paragraph of the limits: which ascent model flew, and what it means."""
    mass = rcfg.get("mass") or {}
    if mass.get("attitude", "aligned") != "dynamic":
        return ("<li><b>Model.</b> Each rocket is a point mass in three degrees of freedom (3-DoF) at "
                "zero angle of attack (the rocket file gives no [rocket.mass] stability inputs, or asks "
                "for <i>aligned</i>): thrust and drag act along the air-relative velocity, so the rocket "
                "turns into the wind at once where a real one weathercocks over a second or so. Checked "
                "against RocketPy 6-DoF on its reference rocket (Calisto): in still air the apogee agrees "
                "to 0.1 %; in a 5 m/s crosswind this model puts the apogee about 700 m further upwind and "
                "the landing zones hundreds of metres from RocketPy's. In wind, read the landing zones "
                "with that bias in mind; give the stability inputs to fly the attitude model.</li>")
    margin = nominal.get("rail_exit_stability_cal")
    shown = f"{margin:.2f} calibers" if isinstance(margin, (int, float)) and margin == margin else "n/a"
    warn = (" <b>The nominal rocket is UNSTABLE at rail exit (CP ahead of CG): a real one would "
            "tumble; these zones describe a flight that would not happen.</b>"
            if isinstance(margin, (int, float)) and margin < 0 else "")
    return ("<li><b>Model.</b> Each rocket pitches and yaws about its centre of mass (no roll): the "
            "Barrowman normal force (nose, body, tail, fins with fin-body interference, compressibility; "
            "or the CP and CN<sub>&alpha;</sub> given in the rocket file) acts at the centre of pressure, "
            "with aerodynamic pitch damping and jet damping; thrust along the body axis, drag along the "
            "air-relative velocity; centre of mass and inertia change over the burn (propellant as a "
            "cylinder of the grain size: an estimate). The rocket leaves the rail when its upper button "
            f"clears it. Nominal static margin at rail exit: {shown}.{warn} Not modelled: roll, fin and "
            "thrust misalignment, body lift at large angles. Checked against RocketPy 6-DoF on Calisto "
            "(benchmarks/validation), with the centre-of-mass sign fix of RocketPy issue #1186: apogee "
            "within 0.2 % in still air and in winds to 10 m/s from four directions, main-parachute "
            "landings within 6 % of the wind's effect on them, drogue within 11 %, ballistic within "
            "3 %.</li>")

# ------------------------------------------------------------------------- weather members

_LANDING_WORDS = {"main": "main-parachute", "drogue": "drogue-only", "ballistic": "ballistic"}
MEMBER_ROWS = 60  # rows of the per-member table at most; summary.json has them all


def _length(d):
    """A distance in words: ``740 m``, ``1.2 km``."""
    return f"{d / 1000:.1f} km" if d >= 1000 else f"{d:.0f} m"


def _time_steps(labels):
    """The times of labels that are ISO times (an ensemble member's `` #k`` suffix dropped):
    ``step_h`` (the smallest step [h], None for one time), ``times`` (distinct times), ``spans``
    (runs of steps ``step_h`` apart), ``first`` and ``last`` (as labelled); None when the labels
    are not times."""
    from datetime import datetime

    stamps = {}
    for label in labels:
        text = str(label).split(" #")[0]
        try:
            stamps[datetime.fromisoformat(text.replace("Z", "+00:00")).timestamp()] = text
        except ValueError:
            return None
    if not stamps:
        return None
    t = np.array(sorted(stamps))
    steps = np.diff(t) / 3600.0
    step = float(steps.min()) if steps.size else None
    spans = 1 + int(np.count_nonzero(steps > step * (1 + 1e-9))) if steps.size else 1
    return {"step_h": step, "times": int(t.size), "spans": spans, "first": stamps[t[0]], "last": stamps[t[-1]]}


def _members_words(wm):
    """(what the members span, what one of them is) in words, e.g. ("the 44 hourly time steps
    of the window 2023-10-13T00:00:00Z to 2023-10-14T19:00:00Z", "one time step")."""
    count = wm.get("count") or len(wm.get("labels") or [])
    kind = wm.get("kind")
    window = wm.get("window")
    if kind == "time":
        t = _time_steps(wm.get("labels") or []) or {}
        step = t.get("step_h")
        hourly = step is not None and abs(step - 1) < 1e-9
        every = ("" if step is None or hourly else f" (every {step:g} h)" if step >= 1
                 else f" (every {60 * step:.0f} min)")
        steps = f"{'hourly ' if hourly else ''}time steps{every}"
        if window:
            span = f" of the window {_e(window[0])} to {_e(window[1])}"
        elif t:
            span = f" of the weather file, {_e(t['first'])} to {_e(t['last'])}"
        else:
            span = " of the weather file"
        if t.get("spans", 1) > 1:
            span += f" (in {t['spans']} separate spans)"
        times = t.get("times")
        if times and times < count:  # several ensemble members at each time
            return (f"the {count} members ({times} {steps} x {count // times} ensemble members){span}",
                    "one member (one time step, one ensemble member)")
        return f"the {count} {steps}{span}", "one time step"
    if kind == "number":
        at = f" at {_e(window[0])}" if window else ""
        return f"the {count} ensemble members{at}", "one ensemble member"
    return f"the {count} {stats.member_kind_words(kind, count)}", f"one {stats.member_kind_words(kind, 1)}"


def _members_sentence(wm, s, blk):
    """What a range safety officer can act on, for one scenario: how far the weather moves the
    mean landing point, how much the other uncertainties spread it at one member's weather, and
    how much of the spread knowing the weather would remove. Follows "Across <the members>:"."""
    _, one = _members_words(wm)
    text = (f"the weather moves the mean {_LANDING_WORDS.get(s, _e(s))} landing point over up to "
            f"{_length(blk['member_separation_m'])} (the largest distance between two members' mean landing "
            f"points; 1-sigma ellipse of the member means: semi-axes {_length(blk['between_semi_major_m'])} x "
            f"{_length(blk['between_semi_minor_m'])}, major axis at {blk['between_orientation_deg']:.0f} deg from "
            f"north); within {one}, the other uncertainties spread it {_length(blk['within_rms_m'])} rms.")
    fraction = blk.get("between_fraction")
    if fraction is not None:
        text += (f" The members explain {100 * fraction:.0f} % of the spread (variance): knowing the weather "
                 f"exactly would bring the rms spread from {_length(blk['total_rms_m'])} down to about "
                 f"{_length(blk['within_rms_m'])} (on average over the members).")
    worst = blk.get("worst_member")
    if worst and worst.get("outside_count"):
        text += (f" Most landings outside the range: {_e(worst['label'])}, {worst['outside_count']:,} of "
                 f"{worst['n']:,} (95 % upper bound {100 * worst['upper_95']:.2g} % for that member alone).")
    elif worst:
        text += " No member's landings left the range."
    return text


def _members_fact(wm, block):
    """The run facts' line for a member run."""
    across, _ = _members_words(wm)
    per = list((wm.get("rockets_per_member") or {}).values())
    each = ("" if not per else f", {min(per):,} rockets each" if min(per) == max(per)
            else f", {min(per):,} to {max(per):,} rockets each")
    files = ", ".join(_e(_file_name(x)) for x in block.get("sources") or [])
    return (f"{across[0].upper()}{across[1:]}{each}" + (f" (<span class='mono'>{files}</span>)" if files else "")
            + "; see Weather members")


def _split_cells(blk, what):
    """Between, within, total and share cells of one row of the members' table."""
    if not blk.get("n"):
        return "<td colspan='4'>no ok rocket</td>"
    share = blk.get("between_fraction")
    return (f"<td>{_num(blk.get(f'between_{what}_m'))}</td><td>{_num(blk.get(f'within_{what}_m'))}</td>"
            f"<td>{_num(blk.get(f'total_{what}_m'))}</td><td>{'n/a' if share is None else f'{100 * share:.0f} %'}</td>")


def _members_html(summary, block, figs):
    """The "Weather members" section: the members' wind, the split of each spread into the part
    between the members and the part within them, and each member's mean landing points."""
    wm = summary["wind_members"]
    scenarios = [s for s in summary.get("scenarios") or [] if ((wm.get("landing") or {}).get(s) or {}).get("n")]
    out = ['<h2 class="scenario">Weather members</h2>']
    out.append("<p>Every rocket of this run flew the whole wind and air profile of one weather member, each member "
               "flown about equally often, and drew its other uncertainties (listed under Inputs) as in any run. "
               "So the landing zones above include the weather's variation over the members.</p>")
    if scenarios:
        across, _ = _members_words(wm)
        out.append(f"<div class='lead'>Across {across}:<ul>"
                   + "".join(f"<li><b>{_e(export.SCENARIO_LABELS.get(s, s))}</b>: "
                             f"{_members_sentence(wm, s, wm['landing'][s])}</li>" for s in scenarios)
                   + "</ul></div>")
    if "wind_members" in figs:
        out.append(f"<figure>{_img('wind_members', figs['wind_members'], 'weather members wind profiles')}<figcaption>"
                   "Left: wind speed of each member against height above the pad, with the range of the members "
                   "shaded; right: the direction the members' mean wind blows from, shaded by the circular standard "
                   "deviation of their directions, and each member's direction (dots, where it blows over 1 m/s). Red: "
                   "the member the nominal flight flew.</figcaption></figure>")
    else:
        out.append(f"<p>The members' wind profiles: {NOT_RECORDED}.</p>")
    rows = []
    ap = wm.get("apogee_altitude_m") or {}
    rows.append(f"<tr><td class='l'>apogee altitude: std</td><td>{_num(ap.get('n'))}</td>{_split_cells(ap, 'std')}"
                "<td>-</td><td>-</td></tr>")
    for s in summary.get("scenarios") or []:
        blk = (wm.get("landing") or {}).get(s) or {}
        ellipse = (f"{_num(blk.get('between_semi_major_m'))} x {_num(blk.get('between_semi_minor_m'))} "
                   f"@ {_num(blk.get('between_orientation_deg'))} deg" if blk.get("n") else "-")
        rows.append(f"<tr><td class='l'>landing, {_e(_LANDING_WORDS.get(s, s))}: rms radius</td>"
                    f"<td>{_num(blk.get('n'))}</td>{_split_cells(blk, 'rms')}<td class='nw'>{ellipse}</td>"
                    f"<td>{_num(blk.get('member_separation_m'))}</td></tr>")
    out.append("<table><tr><th class='l'>output</th><th>rockets</th><th>between the members [m]</th>"
               "<th>within a member [m]</th><th>total [m]</th><th>share of the variance explained by the members</th>"
               "<th>1-sigma ellipse of the member means, semi-axes [m] @ azimuth</th>"
               "<th>largest distance between two member means [m]</th></tr>" + "".join(rows) + "</table>")
    out.append("<p>The spread of each output splits exactly into the part <i>between</i> the members (how far apart "
               "the members' mean outcomes lie, each member weighted by its rockets) and the part <i>within</i> them "
               "(the spread the other uncertainties give at one member's weather, pooled over the members): total "
               "variance = within + between (the law of total variance, with population moments). For the landings "
               "the variances are summed over east and north, so the values are rms radii about the mean landing "
               "point. Spreads add in squares: between<sup>2</sup> + within<sup>2</sup> = total<sup>2</sup>. On the "
               "landing maps the purple diamonds are the members' mean landing points and the purple ellipse "
               "their 1-sigma ellipse.</p>")
    out.append(_member_table(wm, scenarios))
    for note in wm.get("notes") or []:
        out.append(f"<p class='small'>Note: {_e(note)}</p>")
    return "".join(out)


def _member_table(wm, scenarios):
    """Each member's rockets and mean landing point per scenario (the first :data:`MEMBER_ROWS`)."""
    per = wm.get("rockets_per_member") or {}
    means = {s: {m.get("label"): m for m in (wm["landing"][s].get("members") or [])} for s in scenarios}
    labels = list(per)
    body = []
    for label in labels[:MEMBER_ROWS]:
        mark = " (nominal)" if label == wm.get("nominal") else ""
        cells = []
        for s in scenarios:
            m = means[s].get(label)
            out = (f" ({m['outside_count']:,} outside)" if m and m.get("outside_count") else "")
            cells.append(f"<td>{_num(m['mean_east_m'])} / {_num(m['mean_north_m'])}{out}</td>" if m
                         else "<td>-</td>")
        body.append(f"<tr><td class='l'>{_e(label)}{mark}</td><td>{_num(per[label])}</td>{''.join(cells)}</tr>")
    head = ("<tr><th class='l'>member</th><th>rockets</th>"
            + "".join(f"<th>mean landing, {_e(_LANDING_WORDS.get(s, s))}: E / N [m]</th>" for s in scenarios) + "</tr>")
    more = (f"<p class='small'>The first {MEMBER_ROWS} of {len(labels)} members; summary.json "
            "(<span class='mono'>wind_members</span>) has them all.</p>" if len(labels) > MEMBER_ROWS else "")
    return f"<table>{head}{''.join(body)}</table>{more}"


# ------------------------------------------------------------------------- the inputs flown

NOT_RECORDED = "not recorded for this run (written by an older version)"


def _short_sha(x):
    return f"sha256 {_e(str(x)[:12])}" if x else "no sha256 recorded"


def _latlon(lat, lon, fmt="{:.5f}"):
    """Signed WGS84 degrees as N/S and E/W, e.g. ``32.99025 N, 106.97500 W``."""
    def one(x, pos, neg):
        if isinstance(x, bool) or not isinstance(x, (int, float)):
            return _e(x if x is not None else "n/a")
        return f"{fmt.format(abs(x))} {pos if x >= 0 else neg}"
    return f"{one(lat, 'N', 'S')}, {one(lon, 'E', 'W')}"


def _file_name(path):
    return Path(str(path)).name if path else None


def _input_files(manifest):
    """``manifest["inputs"]`` (role, path, copy, sha256 of each input file), or None."""
    rows = manifest.get("inputs")
    return [r for r in rows if isinstance(r, dict)] if isinstance(rows, list) else None


def _input_copy(run_dir, manifest, role_prefix):
    """The run's own copy of an input file (``inputs/...``) and its record, else (None, None)."""
    for r in _input_files(manifest) or []:
        if str(r.get("role", "")).startswith(role_prefix) and r.get("copy"):
            p = Path(str(r["copy"]))
            p = p if p.is_absolute() else Path(run_dir) / p
            if p.is_file():
                return p, r
    return None, None


def _motor_facts(run_dir, manifest, mcfg):
    """Motor facts, read from the run's copy of the motor file when it has one, else from the path
    the rocket file named (which may have changed since the run: said so)."""
    from dispersion import motor as motor_mod

    path, rec = _input_copy(run_dir, manifest, "motor")
    where = "the run's copy" if path is not None else "the file at its path, today"
    if path is None and mcfg.get("file"):
        path = Path(str(mcfg["file"]))
    if path is None:
        return None, "no motor file recorded"
    try:
        m = motor_mod.load_motor(path, name=mcfg.get("name"), propellant_mass_kg=mcfg.get("propellant_mass_kg"))
    except Exception as exc:  # any unreadable file: the report still renders, and says why
        return None, f"could not be read from {where} ({type(exc).__name__}: {exc})"
    return m, where


def _impulse_class(total_ns):
    """NAR/TRA motor class letter: A is 1.26-2.5 N s, each next letter doubles the range."""
    if not total_ns > 2.5:
        return "A or smaller"
    return chr(ord("A") + math.ceil(math.log2(total_ns / 2.5)))


def _rocket_html(run_dir, manifest, rcfg):
    rocket = manifest.get("rocket") or {}
    mcfg = rcfg.get("motor") or {}
    if not mcfg and not rcfg.get("dry_mass_kg"):
        return f"<p>Rocket inputs: {NOT_RECORDED}.</p>"
    rows = []
    default = " (the built-in default rocket)" if rocket.get("default") else ""
    rows.append(("Rocket file", f"<span class='mono'>{_e(rocket.get('path'))}</span>{_e(default)}"))
    geom = [f"dry mass {_g(rcfg.get('dry_mass_kg'), 'kg')} (motor case included)"]
    if rcfg.get("diameter_m") is not None:
        geom.append(f"diameter {_g(rcfg.get('diameter_m'), 'm')}")
    if rcfg.get("length_m") is not None:
        geom.append(f"length {_g(rcfg.get('length_m'), 'm')}")
    rows.append(("Rocket", ", ".join(geom)))
    drag = rcfg.get("drag") or {}
    if drag:
        if drag.get("model") == "table":
            files = ", ".join(_e(_file_name(drag.get(k))) for k in ("power_off", "power_on") if drag.get(k))
            rows.append(("Drag", f"table (Mach, Cd): <span class='mono'>{files}</span>"))
        else:
            rows.append(("Drag", f"{_e(drag.get('model'))} build-up from the geometry"))
    mass = rcfg.get("mass") or {}
    if mass:
        rows.append(("Attitude model", f"{_e(mass.get('attitude'))}; dry centre of mass {_g(mass.get('cg_m'), 'm')} "
                                       f"from the nose tip, pitch inertia {_g(mass.get('pitch_inertia_kgm2'), 'kg m&sup2;')}"))
    m, where = _motor_facts(run_dir, manifest, mcfg)
    _, rec = _input_copy(run_dir, manifest, "motor")
    fname = _e(_file_name(mcfg.get("file"))) or "n/a"
    sha = f", {_short_sha(rec.get('sha256'))}" if rec else ""
    if m is None:
        rows.append(("Motor", f"<span class='mono'>{fname}</span>{sha}: <span class='warn'>{_e(where)}</span>"))
    else:
        it = m.total_impulse_ns
        prop = f"{m.propellant_mass_kg:.3f} kg" + (" (given in the rocket file)" if mcfg.get("propellant_mass_kg") is not None else " (from the motor file)")
        loaded = f", loaded mass {m.total_mass_kg:.3f} kg" if m.total_mass_kg is not None else ""
        rows.append(("Motor", f"<b>{_e(m.name)}</b> from <span class='mono'>{fname}</span>{sha} (read from {_e(where)})"))
        rows.append(("Motor figures", f"total impulse {it:,.0f} N s (class {_impulse_class(it)}), burn time {m.burn_time_s:.2f} s, "
                                      f"average thrust {it / m.burn_time_s:,.0f} N, peak {float(m.thrust_n.max()):,.0f} N; "
                                      f"propellant {prop}{loaded}"))
    return _facts_table(rows)


def _until_decided_html(rule):
    """``run --until-decided``: how many rockets were needed, why it stopped, and the method."""
    return (f"<code>--until-decided</code> against P(outside) &le; {_g(rule.get('max_outside'))}: "
            f"{_e(rule.get('stopped') or 'not finished')}. Bound: {_e(rule.get('method'))} "
            f"(Robbins 1970; Howard et al. 2021), at {_g(100 * (1 - rule.get('alpha', 0.05)))} % "
            f"confidence over every N at once, so it stays valid when the run stops once decided; "
            f"a Clopper-Pearson bound recomputed after every chunk would not.")


def _launch_html(site, aim=None):
    launch = site.get("launch") or {}
    if not launch:
        return f"<p>Launch rail: {NOT_RECORDED}.</p>"
    rows = [
        ("Rail length", _g(launch.get("rail_length_m"), "m")),
        ("Rail elevation", f"{_g(launch.get('elevation_deg'), 'deg')} from horizontal"),
        ("Rail azimuth", f"{_g(launch.get('azimuth_deg'), 'deg')} clockwise from true north"),
    ]
    if isinstance(aim, dict):
        rows.append(("Rail aimed", _aim_text(aim)))
    return _facts_table(rows)


def _aim_text(aim):
    """What ``dispersion aim --run`` recorded: the aimed setting and what it was aimed from."""
    bw = aim.get("ballistic_wind") or {}
    wind = (f"; ballistic wind {_g(bw.get('speed_mps'), 'm/s')} from {_g(bw.get('from_deg'), 'deg')}"
            if bw.get("well_defined") else "")
    limit = "within" if aim.get("within_limits") else "<span class='warn'>NOT within</span>"
    source = _e(aim.get("site_path")) + (f" with the wind file {_e(aim.get('wind_file'))}"
                                         if aim.get("wind_file") else "")
    return (f"by <code>dispersion aim</code> from {source}: elevation "
            f"{_g(aim.get('elevation_deg'), 'deg')} (the site's {_g(aim.get('site_elevation_deg'), 'deg')}), "
            f"azimuth {_g(aim.get('azimuth_deg'), 'deg')} (the site's {_g(aim.get('site_azimuth_deg'), 'deg')}), "
            f"to put the nominal {_e(aim.get('scenario'))} impact on {_e(aim.get('target'))} "
            f"({_g(aim.get('target_east_m'), 'm')} E, {_g(aim.get('target_north_m'), 'm')} N; "
            f"predicted miss {_g(aim.get('miss_m'), 'm')}){wind}; tilt "
            f"{_g(aim.get('tilt_deg'), 'deg')}, {limit} the {_g(aim.get('max_tilt_deg'), 'deg')} limit")


def _recovery_html(rcfg):
    if "drogue" not in rcfg and "main" not in rcfg:
        return f"<p>Parachutes: {NOT_RECORDED}.</p>"
    rows = []
    for role in ("drogue", "main"):
        c = rcfg.get(role)
        if not c:
            continue
        if c.get("deploy") == "apogee":
            trig = "at apogee"
        else:
            trig = f"descending through {_g(c.get('deploy_altitude_m'), 'm')} above the pad"
        infl = c.get("inflation_time_s")
        infl_txt = "instant" if infl == 0 else (_g(infl) if infl is not None else "n/a")
        rows.append(f"<tr><td class='l'>{role}</td><td>{_g(c.get('cds_m2'))}</td><td class='l'>{trig}</td>"
                    f"<td>{_g(c.get('delay_s'))}</td><td>{infl_txt}</td></tr>")
    if not rows:
        return "<p>No parachute: every rocket falls ballistic.</p>"
    return ("<table><tr><th class='l'>parachute</th><th>drag area C<sub>d</sub>S [m&sup2;]</th><th class='l'>trigger</th>"
            "<th>delay after the trigger [s]</th><th>inflation time [s]</th></tr>" + "".join(rows) + "</table>"
            "<p>The delay runs from the trigger to the start of inflation; during inflation the drag area grows "
            "to its full value.</p>")


def _uncertainty_nominal(name, rcfg, site):
    """The nominal value a perturbation is centred on (the mean of a normal without ``mean``)."""
    launch = site.get("launch") or {}
    chute = rcfg.get(name.split("_", 1)[0]) or {}
    return {
        "thrust_scale": 1.0, "burn_time_scale": 1.0, "cd_scale": 1.0, "wind_speed_scale": 1.0,
        "wind_from_offset_deg": 0.0, "dry_mass_kg": rcfg.get("dry_mass_kg"),
        "drogue_cds_m2": chute.get("cds_m2"), "main_cds_m2": chute.get("cds_m2"),
        "drogue_delay_s": chute.get("delay_s"), "main_delay_s": chute.get("delay_s"),
        "main_deploy_altitude_m": chute.get("deploy_altitude_m"),
        "rail_elevation_deg": launch.get("elevation_deg"), "rail_azimuth_deg": launch.get("azimuth_deg"),
    }.get(name)


def _unit(name):
    u = config.ROCKET_UNCERTAIN.get(name) or config.SITE_UNCERTAIN.get(name) or ""
    return {"1": "", "m2": "m&sup2;"}.get(u, u)


def _pct(x):
    return f"{100 * x:+g} %" if isinstance(x, (int, float)) and not isinstance(x, bool) else _e(x)


def _uncertainty_row(u, where, rcfg, site):
    """(name, file, distribution, centre, size, limits) cells of one ``[uncertainty]`` entry."""
    name = str(u.get("name"))
    unit = _unit(name)
    scale = name.endswith("_scale")
    dist = u.get("dist")
    nominal = _uncertainty_nominal(name, rcfg, site)
    if dist == "normal":
        mean = u.get("mean")
        centre = (_g(mean, unit) if mean is not None else f"{_g(nominal, unit)} (nominal)")
        std = u.get("std")
        size = f"sigma {_g(std, unit)}"
        if scale and isinstance(std, (int, float)):
            size += f" (1-sigma {100 * std:g} %)"
        lo, hi = u.get("low"), u.get("high")
        if lo is not None and hi is not None:
            limits = f"truncated to {_g(lo)} .. {_g(hi, unit)}"
        elif lo is not None:
            limits = f"truncated below {_g(lo, unit)}"
        elif hi is not None:
            limits = f"truncated above {_g(hi, unit)}"
        else:
            limits = "none"
    elif dist == "uniform":
        centre = "-"
        size = f"{_g(u.get('low'))} .. {_g(u.get('high'), unit)}"
        if scale and isinstance(u.get("low"), (int, float)) and isinstance(u.get("high"), (int, float)):
            size += f" ({_pct(u['low'] - 1)} .. {_pct(u['high'] - 1)})"
        limits = "the range"
    elif dist == "triangular":
        centre = f"mode {_g(u.get('mode'), unit)}"
        size = f"{_g(u.get('low'))} .. {_g(u.get('high'), unit)}"
        limits = "the range"
    else:
        centre, size, limits = "-", _e(u), "-"
    return (f"<td class='l'>{_e(name)}</td><td class='l'>{where}</td><td class='l'>{_e(dist)}</td>"
            f"<td class='nw'>{centre}</td><td class='nw'>{size}</td><td class='l'>{limits}</td>")


def _uncertainty_html(manifest, rcfg, site):
    entries = ([(u, "rocket") for u in rcfg.get("uncertainty") or [] if isinstance(u, dict)]
               + [(u, "site") for u in site.get("uncertainty") or [] if isinstance(u, dict)])
    names = [str(x) for x in manifest.get("uncertainty") or []]
    if not entries:
        if names:
            return (f"<p>Perturbed inputs: {_e(', '.join(names))}; their sizes are {NOT_RECORDED}.</p>")
        return "<p>No perturbed input: every rocket flies the nominal inputs.</p>"
    rows = "".join(f"<tr>{_uncertainty_row(u, where, rcfg, site)}</tr>" for u, where in entries)
    return ("<table><tr><th class='l'>input</th><th class='l'>file</th><th class='l'>distribution</th>"
            "<th>mean</th><th>size</th><th class='l'>limits</th></tr>" + rows + "</table>"
            "<p>Each rocket draws every listed input independently (sampler in the run facts); "
            "<i>_scale</i> inputs multiply the nominal value (1 = nominal), <i>wind_from_offset_deg</i> "
            "turns the whole wind profile, <i>wind_speed_scale</i> multiplies its speed. Inputs not "
            "listed fly at their nominal value.</p>")


def _boundary_html(site):
    bnd = site.get("boundary_deg")
    if not bnd:
        return "<p class='warn'>No range boundary given (site file <code>[range] boundary_deg</code>).</p>"
    enu = stats.boundary_enu(site)
    rows = []
    for i, v in enumerate(bnd):
        lat, lon = (v[0], v[1]) if isinstance(v, (list, tuple)) and len(v) >= 2 else (v, None)
        e = enu[0][i] if enu is not None and i < len(enu[0]) else None
        n = enu[1][i] if enu is not None and i < len(enu[1]) else None
        rows.append(f"<tr><td>{i + 1}</td><td>{_num(lat, '{:.6f}')}</td><td>{_num(lon, '{:.6f}')}</td>"
                    f"<td>{_num(e)}</td><td>{_num(n)}</td></tr>")
    return ("<table><tr><th>vertex</th><th>latitude [deg]</th><th>longitude [deg]</th>"
            "<th>east of pad [m]</th><th>north of pad [m]</th></tr>" + "".join(rows) + "</table>"
            f"<p>{len(bnd)} vertices, WGS84, closed from the last back to the first; edges are straight "
            "lines in the pad's East-North plane, where the landings are tested against it.</p>")


def _wind_rows(prof, top):
    """Indices of ~20 profile nodes from the pad to ``top``: the node nearest each of 20 evenly
    spaced heights (all nodes when there are few), plus the last node below the pad, if any."""
    z = prof["z"]
    inside = np.nonzero((z >= 0) & (z <= top))[0]
    picks = set()
    if inside.size <= 25:
        picks.update(inside.tolist())
    else:
        zi = z[inside]
        for h in np.linspace(0.0, min(top, zi[-1]), 20):
            picks.add(int(inside[np.argmin(np.abs(zi - h))]))
    below = np.nonzero(z < 0)[0]
    if below.size:
        picks.add(int(below[-1]))
    above = np.nonzero(z > top)[0]
    if above.size:
        picks.add(int(above[0]))
    return sorted(picks)


def _wind_html(manifest, site, summary, figs):
    w = manifest.get("wind")
    legacy = manifest.get("wind_file") or {}
    if not isinstance(w, dict):
        src = (f"--wind file <span class='mono'>{_e(_file_name(legacy.get('path')))}</span>, "
               f"{_short_sha(legacy.get('sha256'))}" if legacy.get("path") else "the site file's [wind] model")
        return (_facts_table([("Wind", _e(site.get("wind") or "n/a")), ("Source", src)])
                + f"<p>The wind profile flown is {NOT_RECORDED}.</p>")
    rows = [("Wind", _e(w.get("description") or site.get("wind") or "n/a"))]
    if w.get("source") == "file":
        src = "--wind file (replaces the site's wind for this run)"
    elif w.get("source") == "site":
        src = "the site file"
    else:
        src = _e(w.get("source") or "n/a")
    if w.get("path"):
        src += f": <span class='mono'>{_e(_file_name(w.get('path')))}</span>, {_short_sha(w.get('sha256'))}"
    rows.append(("Source", f"{src} ({_e(w.get('kind') or 'kind not recorded')})"))
    st = w.get("station")
    if isinstance(st, dict):
        ident = " ".join(_e(st.get(k)) for k in ("number", "id") if st.get(k))
        rows.append(("Station", f"{ident} {_e(st.get('name') or '')}: {_latlon(st.get('latitude_deg'), st.get('longitude_deg'), '{:.4f}')}, "
                                f"elevation {_num(st.get('elevation_m'))} m"))
        rows.append(("Observation time", _e(st.get("time") or "not given in the file")))
    if w.get("header"):
        rows.append(("File header", f"<span class='mono'>{_e(w.get('header')).replace(chr(10), '<br>')}</span>"))
    bot, top_agl = w.get("bottom_agl_m"), w.get("top_agl_m")
    if bot is not None or top_agl is not None:
        rows.append(("Profile covers", f"{_num(bot)} to {_num(top_agl)} m above the pad; beyond its ends the "
                                       "wind is held at the end value"))
    turb = ((site.get("wind_config") or {}).get("turbulence")) or None
    if isinstance(turb, dict):
        rows.append(("Turbulence", f"{_g(turb.get('std_mps'), 'm/s')} standard deviation, correlation length "
                                   f"{_g(turb.get('correlation_length_m'), 'm')}, drawn per rocket"))
    out = [_facts_table(rows)]
    warns = [str(x) for x in (w.get("warnings") or [])]
    if warns:
        out.append("<div class='inputwarn'><b>Wind warnings</b><ul>" + "".join(f"<li>{_e(x)}</li>" for x in warns)
                   + "</ul></div>")
    prof = _wind_profile(manifest)
    if prof is None:
        out.append(f"<p>The wind profile flown is {NOT_RECORDED}.</p>")
        return "".join(out)
    if "wind_profile" in figs:
        out.append(f"<figure>{_img('wind_profile', figs['wind_profile'], 'wind profile flown')}<figcaption>"
                   "Nominal wind speed and the direction it blows from against height above the pad, as flown "
                   "(components interpolated linearly between the levels recorded in the manifest, dots when few); "
                   "red dashed: the highest apogee of the run; shaded: outside the wind data, where the engine holds "
                   "its end value. Each rocket scales and turns this profile by its wind uncertainties (and adds "
                   "turbulence when configured).</figcaption></figure>")
    top, apo = _wind_top(prof, summary)
    has_t, has_p = "temperature_k" in prof, "pressure_pa" in prof
    head = ("<tr><th>height above pad [m]</th><th>speed [m/s]</th><th>from [deg]</th>"
            + ("<th>temperature [K]</th>" if has_t else "") + ("<th>pressure [hPa]</th>" if has_p else "") + "</tr>")
    body = []
    for i in _wind_rows(prof, top):
        z = prof["z"][i]
        mark = ""
        if z < 0:
            mark = " (below the pad)"
        elif apo is not None and z > apo and (i == 0 or prof["z"][i - 1] <= apo):
            mark = " (above the highest apogee)"
        body.append(f"<tr><td>{z:,.0f}{mark}</td><td>{prof['speed'][i]:.1f}</td><td>{prof['from_deg'][i] % 360:.0f}</td>"
                    + (f"<td>{prof['temperature_k'][i]:.1f}</td>" if has_t else "")
                    + (f"<td>{prof['pressure_pa'][i] / 100:.1f}</td>" if has_p else "") + "</tr>")
    out.append(f"<table>{head}{''.join(body)}</table>")
    n_nodes = int(prof["z"].size)
    out.append(f"<p>{len(body)} of the profile's {n_nodes:,} levels: those from the pad to 15 % above the highest "
               "apogee (thinned to the nearest of 20 evenly spaced heights when there are more than 25), and the "
               "nearest level on either side of that range.</p>" if len(body) < n_nodes else
               f"<p>All {n_nodes} levels of the profile.</p>")
    return "".join(out)


def _inputs_files_html(manifest):
    rows = _input_files(manifest)
    if rows is None:
        return f"<p>Copies of the input files: {NOT_RECORDED}.</p>"
    if not rows:
        return "<p>No input file copies recorded.</p>"
    body = "".join(
        f"<tr><td class='l'>{_e(r.get('role'))}</td><td class='l mono'>{_e(r.get('path'))}</td>"
        f"<td class='l mono'>{_e(r.get('copy'))}</td><td class='l mono'>{_e(str(r.get('sha256') or '')[:12])}</td></tr>"
        for r in rows)
    return ("<table><tr><th class='l'>role</th><th class='l'>read from</th><th class='l'>copy in this run</th>"
            "<th class='l'>sha256</th></tr>" + body + "</table>"
            "<p>The copies are the files as they were read when the run started (paths relative to the run "
            "directory).</p>")


def _input_warnings(manifest, summary):
    """Input warnings from the manifest, the summary and the wind record, in order, deduplicated;
    None when none of them is recorded (older runs)."""
    sources = [manifest.get("warnings"), summary.get("warnings"), (manifest.get("wind") or {}).get("warnings")
               if isinstance(manifest.get("wind"), dict) else None]
    if all(x is None for x in sources):
        return None
    seen, out = set(), []
    for src in sources:
        for w in src or []:
            if str(w) not in seen:
                seen.add(str(w))
                out.append(str(w))
    return out


def _input_warnings_html(manifest, summary):
    warns = _input_warnings(manifest, summary)
    if warns is None:
        return f"<p class='small'>Input warnings: {NOT_RECORDED}.</p>"
    if not warns:
        return "<p class='small'>Input warnings: none.</p>"
    return ("<div class='inputwarn'><b>Input warnings: check these before trusting the run</b><ul>"
            + "".join(f"<li>{_e(w)}</li>" for w in warns) + "</ul></div>")


def _wall_time_html(manifest):
    wall = manifest.get("wall_time_s")
    sessions = [x for x in manifest.get("sessions") or [] if isinstance(x, dict)]
    text = (f"{_num(wall, '{:.1f}')} s flying the chunks (worker start-up included), summed over "
            f"{len(sessions) or 1} session{'s' if len(sessions) > 1 else ''}; it excludes loading the inputs, the "
            "nominal flight, the statistics and this report, which the command line's wall time includes")
    if len(sessions) > 1:
        text += " (" + "; ".join(f"{_num(x.get('rockets'))} rockets in {_num(x.get('flight_wall_time_s'), '{:.1f}')} s"
                                 for x in sessions) + ")"
    return text


def _margin_html(blk, has_boundary):
    """The smallest distance from the 99 % and 3-sigma ellipses to the range boundary."""
    if not has_boundary:
        return ""
    m = blk.get("boundary_margin_m")
    if not isinstance(m, dict):
        return f"<p>Distance from the ellipses to the range boundary: {NOT_RECORDED}.</p>"
    cells = []
    for key in ("ellipse_99", "three_sigma"):
        v = m.get(key)
        if not isinstance(v, (int, float)) or isinstance(v, bool):
            cells.append("<td>n/a</td>")
        elif v < 0:
            cells.append(f"<td class='cross'>{v:,.0f} CROSSES THE BOUNDARY</td>")
        else:
            cells.append(f"<td>{v:,.0f}</td>")
    return ("<table><tr><th class='l'>smallest distance to the range boundary [m]</th><th>99 % ellipse</th>"
            f"<th>3-sigma ellipse</th></tr><tr><td class='l'>positive: wholly inside, by this much at the closest; negative: it crosses, reaching this far outside</td>{''.join(cells)}</tr></table>")


def write_report(run_dir, summary=None, max_outside=1e-3, exports=True):
    """Write ``RUN_DIR/report.html`` and ``RUN_DIR/figures/*.png`` (and the KML/GeoJSON exports).

    Parameters
    ----------
    run_dir : path-like
        The run directory.
    summary : dict, optional
        From :func:`dispersion.stats.summarize`; ``summary.json`` is read (or computed) when None.
    max_outside : float
        Go / no-go threshold on the 95 % upper bound of the probability of landing outside the range.
    exports : bool
        Also write ``landing.kml`` and ``landing.geojson`` (the report links to them).

    Returns
    -------
    Path of ``report.html`` (written atomically).
    """
    run_dir = Path(run_dir)
    summary = summary if summary is not None else stats.read_summary(run_dir)
    manifest = stats.load_manifest(run_dir)
    site = (manifest.get("site") or {}).get("config") or {}
    rocket = manifest.get("rocket") or {}
    rcfg = rocket.get("config") or {}
    figs = render_figures(run_dir, summary)
    if exports:
        export.write_kml(run_dir, summary)
        export.write_geojson(run_dir, summary)

    rocket_name = rcfg.get("name") or "unnamed rocket"
    site_name = site.get("name") or "unnamed site"
    nominal = summary.get("nominal") or manifest.get("nominal") or {}
    outputs = summary.get("outputs") or {}
    parts = [
        "<!DOCTYPE html>",
        '<html lang="en"><head><meta charset="utf-8">',
        f"<title>Range safety report: {_e(rocket_name)} at {_e(site_name)}</title>",
        f"<style>{_CSS}</style></head><body>",
        f"<h1>Range safety report: {_e(rocket_name)} at {_e(site_name)}</h1>",
        f"<p>Run <span class='mono'>{_e(summary.get('run_id'))}</span>, created {_e(manifest.get('created'))}, "
        f"{_num(summary.get('samples'))} simulated rockets.</p>",
        _verdict_html(summary, max_outside),
        _input_warnings_html(manifest, summary),
    ]
    warnings = list(summary.get("notes") or [])
    rail_nom = nominal.get("rail_exit_speed_mps")
    rail_min = (outputs.get("rail_exit_speed_mps") or {}).get("min")
    if rail_nom is not None and rail_nom < RAIL_EXIT_MIN_MPS:
        warnings.insert(0, f"nominal rail exit speed {rail_nom:.1f} m/s is below {RAIL_EXIT_MIN_MPS:.0f} m/s: the rocket may not be stable off the rail")
    elif rail_min is not None and rail_min < RAIL_EXIT_MIN_MPS:
        warnings.insert(0, f"some perturbed rockets leave the rail at {rail_min:.1f} m/s, below {RAIL_EXIT_MIN_MPS:.0f} m/s")
    not_ok = sum(v for k, v in (summary.get("status_counts") or {}).items() if k != "ok")
    if not_ok:
        warnings.append(f"{not_ok} rockets without an ok ascent are left out of the statistics but counted as "
                        "landing outside the range in the go / no-go verdict")
    if warnings:
        parts.append("<div class='notes'><b>Warnings</b><ul>" + "".join(f"<li>{_e(w)}</li>" for w in warnings) + "</ul></div>")

    # ---- run facts
    counts = ", ".join(f"{_e(k)} {v:,}" for k, v in (summary.get("status_counts") or {}).items()) or "none"
    bnd = site.get("boundary_deg")
    parts.append("<h2>Run</h2>")
    site_rec = manifest.get("site") or {}
    wind_desc = (manifest["wind"].get("description") if isinstance(manifest.get("wind"), dict) else None) or site.get("wind")
    parts.append(_facts_table([
        ("Rocket", f"{_e(rocket_name)} <span class='mono'>({_e(rocket.get('path'))}, sha256 {_e(str(rocket.get('sha256') or '')[:12])})</span>"
                   + (" <b>built-in default rocket</b>" if rocket.get("default") else "")),
        ("Site", f"{_e(site_name)}: {_latlon(site.get('latitude_deg'), site.get('longitude_deg'))}, "
                 f"{_num(site.get('elevation_m'), '{:.0f}')} m <span class='mono'>({_e(site_rec.get('path'))}, "
                 f"sha256 {_e(str(site_rec.get('sha256') or '')[:12])})</span>"
                 + (" <b>built-in default site</b>" if site_rec.get("default") else "")),
        ("Range boundary", f"{len(bnd)} vertices (listed under Inputs)" if bnd else "<span class='warn'>none given</span>"),
        ("Wind", _e(wind_desc or "n/a")),
        *([("Weather members", _members_fact(summary["wind_members"], _members_block(manifest)))]
          if summary.get("wind_members") else []),
        ("Rockets (N)", f"{_num(summary.get('samples'))} (status: {counts})"),
        ("Perturbed inputs", _e(", ".join(manifest.get("uncertainty") or []) or "none")),
        ("Seed entropy", f"<span class='mono'>{_e(manifest.get('seed_entropy'))}</span>"),
        ("Sampler, chunk size", f"{_e(manifest.get('sampler'))}, {_e(manifest.get('chunk_size'))}"),
        ("Version", f"dispersion {_e(manifest.get('version'))} (report by {_e(__version__)})"),
        ("Created (UTC)", _e(manifest.get("created"))),
        ("Wall time", _wall_time_html(manifest)),
        *([("Stopping rule", _until_decided_html(manifest["until_decided"]))]
          if manifest.get("until_decided") else []),
    ]))

    # ---- inputs: everything the officer needs to check without opening a file
    parts.append("<h2>Inputs</h2>")
    parts.append("<h3>Rocket and motor</h3>" + _rocket_html(run_dir, manifest, rcfg))
    parts.append("<h3>Launch rail and parachutes</h3>" + _launch_html(site, manifest.get("aim"))
                 + _recovery_html(rcfg))
    parts.append("<h3>Uncertainties</h3>" + _uncertainty_html(manifest, rcfg, site))
    parts.append("<h3>Range boundary</h3>" + _boundary_html(site))
    parts.append("<h3>Wind flown</h3>" + _wind_html(manifest, site, summary, figs))
    parts.append("<h3>Input files</h3>" + _inputs_files_html(manifest))

    # ---- nominal flight
    parts.append("<h2>Nominal flight</h2>")
    accel = nominal.get("max_accel_mps2")
    rail_cell = f"{_num(rail_nom, '{:.1f}')} m/s"
    if rail_nom is not None and rail_nom < RAIL_EXIT_MIN_MPS:
        rail_cell += f" <span class='warn'>WARNING: below {RAIL_EXIT_MIN_MPS:.0f} m/s</span>"
    if rail_min is not None:
        rail_cell += f" (lowest over the run {rail_min:.1f} m/s" + (
            f", <span class='warn'>below {RAIL_EXIT_MIN_MPS:.0f} m/s</span>)" if rail_min < RAIL_EXIT_MIN_MPS else ")")
    parts.append(_facts_table([
        ("Apogee (above pad)", f"{_num(nominal.get('apogee_altitude_m'))} m at {_num(nominal.get('apogee_time_s'), '{:.1f}')} s"),
        ("Max Mach", _num(nominal.get("max_mach"), "{:.2f}")),
        ("Max speed", f"{_num(nominal.get('max_speed_mps'), '{:.0f}')} m/s"),
        ("Max acceleration", f"{_num(accel, '{:.0f}')} m/s&sup2;" + (f" ({accel / 9.80665:.1f} g)" if accel is not None else "")),
        ("Rail exit speed", rail_cell),
    ] + ([] if nominal.get("rail_exit_stability_cal") is None else [
        ("Static margin", f"{_num(nominal.get('rail_exit_stability_cal'), '{:.2f}')} calibers at "
         f"rail exit, {_num(nominal.get('min_stability_cal'), '{:.2f}')} at least over the ascent"
         + (" <span class='warn'>UNSTABLE: CP ahead of CG</span>"
            if nominal["rail_exit_stability_cal"] < 0 else "")),
        ("Largest angle of attack", f"{_num(nominal.get('max_angle_of_attack_deg'), '{:.1f}')} deg"),
    ]) + [
        ("Main-parachute landing", f"{_num(nominal.get('landing_main_east_m'))} m east, {_num(nominal.get('landing_main_north_m'))} m north of the pad"),
    ]))

    # ---- apogee
    ap = summary.get("apogee_altitude_m") or {}
    parts.append("<h2>Apogee</h2>")
    parts.append(f"<figure>{_img('apogee_histogram', figs['apogee_histogram'], 'apogee histogram')}</figure>")
    keys = ("mean", "std", "min", "p01", "p05", "p50", "p95", "p99", "max")
    parts.append("<table><tr>" + "".join(f"<th>{k}</th>" for k in keys) + "</tr><tr>"
                 + "".join(f"<td>{_num(ap.get(k))}</td>" for k in keys) + "</tr></table><p>Metres above the pad, over ok rockets.</p>")

    # ---- landing zones
    parts.append("<h2>Landing zones</h2>")
    parts.append(
        "<p>One map and table per descent scenario. Ellipse azimuths are clockwise from true north. "
        "The landing zones are also in <span class='mono'>landing.kml</span> (Google Earth) and "
        "<span class='mono'>landing.geojson</span>, next to this file.</p>"
    )
    for s in summary.get("scenarios") or []:
        parts.append(_scenario_html(s, summary["landing"].get(s) or {}, figs, max_outside, bool(site.get("boundary_deg"))))
    for key, title in (("apogee_position", "Apogee position"), ("main_deploy", "Main-parachute deployment point")):
        blk = summary.get(key) or {}
        if blk.get("n"):
            parts.append(f"<h3>{title}</h3>" + _ellipse_table(blk, with_latlon=False))

    # ---- weather members (runs flying --wind-members)
    if summary.get("wind_members"):
        parts.append(_members_html(summary, _members_block(manifest), figs))

    # ---- sensitivity and limits
    parts.append('<h2 class="scenario">What drives the landing distance</h2>')
    parts.append(_sensitivity_html(summary))
    parts.append("<h2>Assumptions and limits</h2>")
    if "drogue" in (summary.get("scenarios") or []):
        scen = ("<i>main</i> = drogue then main (nominal); <i>drogue</i> = the main never "
                "opens;")
    else:
        scen = "<i>main</i> = the rocket's one parachute opens (nominal);"
    parts.append(_ASSUMPTIONS.replace("{model}", _model_html(rcfg, nominal))
                 .replace("{scenarios}", scen)
                 .replace("{wind}", _e(wind_desc or "as configured")))
    parts.append(f"<p style='font-size:8.5pt;color:#555'>Generated by dispersion {_e(__version__)}. "
                 "Files: summary.json, landing.kml, landing.geojson, figures/, samples/ (one Parquet row per rocket).</p>")
    parts.append("</body></html>\n")
    path = run_dir / "report.html"
    stats.atomic_write_text(path, "\n".join(parts))
    return path
