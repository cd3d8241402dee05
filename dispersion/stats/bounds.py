"""Bounds and the verdict: the probability of leaving the range, and go / no-go.

outside_range
    Landings outside the site's boundary polygon. The polygon's vertices (lat/lon) are converted to
    the pad's ENU tangent plane with :mod:`dispersion.geo` and the test is shapely's (GEOS)
    point-in-polygon on (east, north), the frame the landings are computed in, with the polygon
    closed: a landing exactly on the boundary line is inside (:func:`dispersion.boundary.contains`).
    Edges are straight in that plane (close to geodesics near the pad: a 20 km edge differs from a
    straight line in lat/lon by a few metres). ``upper_95`` is the one-sided 95 % Clopper-Pearson
    upper bound on the probability (Clopper & Pearson, Biometrika 26, 1934):
    ``beta.ppf(0.95, k + 1, n - k)``, 1.0 when k = n; about 3 / n when k = 0.

Separated bodies (issue 20) are scenarios of their own: the verdict requires each of them to
pass as each of the rocket's scenarios must. A rocket that never released a body
(``not_released``) carried it down: that landing is the rocket's, assessed in the rocket's own
scenarios, so it is left out of the body's bound instead of being counted as outside.
"""

import math

from dispersion import rundir
from dispersion.flight.state import NOT_RELEASED as _NOT_RELEASED_CODE
from dispersion.flight.state import STATUS_NAMES

__all__ = ["NOT_RELEASED", "clopper_pearson_upper", "unassessed", "verdict"]

#: A body's landing status when its rocket never released it (it came down with the rocket)
NOT_RELEASED = STATUS_NAMES[_NOT_RELEASED_CODE]


def clopper_pearson_upper(k, n, confidence=0.95):
    """One-sided Clopper-Pearson upper confidence bound on a binomial probability.

    Parameters
    ----------
    k : int
        Number of hits (e.g. landings outside the range).
    n : int
        Number of trials.
    confidence : float
        One-sided confidence level.

    Returns
    -------
    float
        ``beta.ppf(confidence, k + 1, n - k)``; 1.0 when k >= n (and when n = 0: no information).
        For k = 0 this is 1 - (1 - confidence)^(1/n), about 3/n at 95 % (the "rule of three").

    Notes
    -----
    Clopper, C. J. & Pearson, E. S. (1934), "The use of confidence or fiducial limits illustrated
    in the case of the binomial", Biometrika 26(4), 404-413.
    """
    k = int(k)
    n = int(n)
    if n <= 0 or k >= n:
        return 1.0
    # delayed: scipy.special's import is a third of a second that `fly` and `--version` skip
    from scipy import special

    return float(special.betaincinv(k + 1, n - k, confidence))  # the Beta(k+1, n-k) quantile


def unassessed(blk, rows=None):
    """Rockets of a run of ``rows`` rows without an ok landing in a scenario (landing block
    ``blk`` of the summary), which the verdict counts as landing outside: every rocket but the
    ``n`` of ``outside_range`` and, for a separated body, those that never released it
    (they landed with the rocket). ``rows`` None: none."""
    out = blk.get("outside_range") or {}
    n = out.get("n", blk.get("n") or 0)
    kept = (blk.get("status_counts") or {}).get(NOT_RELEASED, 0)
    return max(0, (rows if rows is not None else n) - n - kept)


def verdict(summary, max_outside=1e-3, run_dir=None):
    """Go / no-go against the range boundary.

    ``run_dir``: where the run is, so that the line of an incomplete run gives the command that
    finishes it, runnable from any directory (:func:`dispersion.rundir.resume_command`).

    Returns
    -------
    (code, lines) : (int, list of str)
        0 go (every flown scenario's ``upper_95`` <= max_outside, each separated body's
        included), 3 no-go (one line per failing scenario; a flown scenario with no ok landing
        fails: nothing is known about it), 2 when the site has no boundary.

    Notes
    -----
    The verdict is conservative about what the run does not know: an incomplete run (fewer rows
    than the manifest's N) is no-go, and a rocket with no landing in a scenario (any status but
    ``ok``) counts as landing outside in that scenario's bound (but for a body's
    ``not_released``: :func:`unassessed`). ``summary.json`` itself keeps the SPEC's
    statistics over ok rockets.
    """
    if not (summary.get("range") or {}).get("boundary"):
        return 2, ["no range boundary given (site boundary_deg): cannot check go / no-go"]
    failing, passing = [], []
    expected, rows = summary.get("samples"), summary.get("rows")
    if expected is not None and rows is not None and rows < expected:
        command = (rundir.resume_command(run_dir) if run_dir is not None else
                   f"dispersion run --resume --run-id {summary.get('run_id')} --out <the "
                   f"directory holding the run>")
        failing.append(f"NO-GO run incomplete: {rows} of {expected} rockets flown; finish it "
                       f"with `{command}`")
    for s in summary.get("scenarios") or []:
        blk = (summary.get("landing") or {}).get(s) or {}
        out = blk.get("outside_range")
        kept = (blk.get("status_counts") or {}).get(NOT_RELEASED, 0)
        if not blk.get("n") or out is None:
            why = "no rocket released it" if kept and not blk.get("n") else "no ok landing"
            failing.append(f"NO-GO {s}: {why} in this scenario, nothing to assess")
            continue
        unknown = unassessed(blk, rows)
        rule = summary.get("until_decided")
        if rule:  # a run that may have stopped once decided: the anytime-valid bound
            upper = out["upper_anytime"]  # summarize's, the rockets without a landing counted
            kind = "anytime-valid"
        else:
            upper = (out["upper_95"] if unknown == 0
                     else clopper_pearson_upper(out["count"] + unknown, out["n"] + unknown))
            kind = "95 %"
        line = (
            f"{s}: {out['count']} of {out['n']} landings outside the range "
            + (f"({kept} rockets never released it: it landed with them) " if kept else "")
            + f"(p = {out['probability']:.2e}, {kind} upper bound {upper:.2e}"
            + (f", counting the {unknown} rockets without a landing as outside" if unknown
               else "")
        )
        if upper > max_outside:
            hint = ""
            if out["count"] + unknown == 0 and 0 < max_outside < 1 and not rule:
                # smallest N whose zero-hit bound 1 - 0.05^(1/N) is <= max_outside
                need = math.ceil(math.log(0.05) / math.log1p(-max_outside))
                hint = f"; too few rockets to show it: zero outside needs N >= {need}"
            failing.append(f"NO-GO {line} > {max_outside:.2e}){hint}")
        else:
            passing.append(f"go {line} <= {max_outside:.2e})")
    if not failing and not passing:
        return 3, ["NO-GO: no scenario to assess"]
    if failing:
        return 3, failing
    every = "every scenario and body" if summary.get("bodies") else "every scenario"
    return 0, [f"GO: {every} within P(outside) upper bound {max_outside:.2e}"] + passing

