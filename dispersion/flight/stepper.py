"""One Runge-Kutta step, any explicit method: methods are data (Butcher tableaux), and the step
schedule (fixed step sizes per phase, with the canopy's stiffness cap) is data too.

Sources: classical RK4 and Kutta's 3/8 rule (Butcher, *Numerical Methods for ODEs*, 2008,
table 232); scipy's ``integrate/_ivp/rk.py`` for the layout (a method is its tableau).
"""

from __future__ import annotations

import dataclasses
from dataclasses import dataclass


@dataclass(frozen=True)
class ButcherTableau:
    """An explicit Runge-Kutta method: nodes ``c``, matrix ``a`` (strictly lower), weights ``b``."""

    name: str
    c: tuple[float, ...]
    a: tuple[tuple[float, ...], ...]
    b: tuple[float, ...]
    order: int


RK4 = ButcherTableau("rk4", (0.0, 0.5, 0.5, 1.0),
                     ((), (0.5,), (0.0, 0.5), (0.0, 0.0, 1.0)),
                     (1 / 6, 1 / 3, 1 / 3, 1 / 6), 4)
#: Kutta's 3/8 rule, a second fourth-order method to cross-check RK4.
RK38 = ButcherTableau("rk38", (0.0, 1 / 3, 2 / 3, 1.0),
                      ((), (1 / 3,), (-1 / 3, 1.0), (1.0, -1.0, 1.0)),
                      (1 / 8, 3 / 8, 3 / 8, 1 / 8), 4)


@dataclass(frozen=True)
class StepSchedule:
    """Step sizes per phase [s]: a fixed, deterministic schedule.

    Under a parachute the drag time constant 1 / (k |v_air|), with k = rho CdS / (2 m), falls to a
    fraction of a second when a main opens at drogue speed; explicit RK4 diverges past
    h k |v| ~ 1.4. Each row's step is therefore also capped at ``stiffness / (k |v_air|)``: small
    while the canopy opens, long (``chute_s``) once it hangs at terminal speed. The cap depends on
    the row's own state only, so a rocket flies the same alone or in a batch.

    The sizes are chosen by measured error (``benchmarks/step_accuracy.py``): against the same
    schedule at a quarter step, flown in time to the ground, they keep every landing within
    0.4 m and the apogee within 3e-5 on the example rockets (issue 22's bar: 1 m and 1e-4).
    The earlier sizes (0.02 s on the rail, 0.05 s powered, 0.2 s coasting and falling) took
    388 steps per Calisto rocket against 288, at errors 2-3 times smaller. An error-controlled step per
    row (an embedded estimate) was tried and took fewer steps still, but no less wall time:
    the rows drift apart in step count, and the loop's iterations, which cost the same however
    many rows still fly, stayed as many (the issue 22 note).
    """

    rail_s: float = 0.04
    boost_s: float = 0.1
    coast_s: float = 0.4
    freefall_s: float = 0.3
    chute_s: float = 1.0
    stiffness: float = 0.5
    max_time_s: float = 3600.0
    method: ButcherTableau = RK4
    #: with the attitude model, each free row's step is also capped at ``pitch`` over its
    #: fastest attitude rate (pitch frequency or damping rate, see AttitudeForces.max_step)
    pitch: float = 1.0
    #: ... and at ``settled_pitch`` over it where the attitude has settled along the
    #: air-relative velocity: angle of attack, residual body rate over the pitch frequency and
    #: the path's turn rate g / |v_air| over it all below ``settled_deg`` [deg], motor out
    #: (see Flight._settled_attitude). RK4 is stable for |h lambda| <= 2.5 in the whole left
    #: half-plane (|R| <= 0.87), so 2 keeps a margin while it damps what little is left.
    settled_pitch: float = 2.0
    settled_deg: float = 1.0
    #: Under a settled canopy, integrate in height (:mod:`.terminal`) instead of time: cells of
    #: at most ``cell_m`` [m], entered once the acceleration is below ``settle_vertical`` g
    #: vertically and ``settle_horizontal`` g horizontally. ``terminal=False`` steps in time
    #: to the ground (the reference the quadrature is tested against).
    terminal: bool = True
    cell_m: float = 50.0
    settle_vertical: float = 0.02
    settle_horizontal: float = 0.1

    def scaled(self, factor: float) -> "StepSchedule":
        """Every step, cell and settling threshold multiplied by ``factor`` (for convergence
        studies)."""
        return dataclasses.replace(
            self, rail_s=self.rail_s * factor, boost_s=self.boost_s * factor,
            coast_s=self.coast_s * factor, freefall_s=self.freefall_s * factor,
            chute_s=self.chute_s * factor, stiffness=self.stiffness * factor,
            pitch=self.pitch * factor, settled_pitch=self.settled_pitch * factor,
            cell_m=self.cell_m * factor,
            settle_vertical=self.settle_vertical * factor,
            settle_horizontal=self.settle_horizontal * factor)


DEFAULT_SCHEDULE = StepSchedule()



def rk_step(deriv, t, y, h, method: ButcherTableau, k1=None):
    """One explicit Runge-Kutta step of every row: y(t + h) for ``dy/dt = deriv(t, y)``.

    t, h : ndarray, shape (M,)  each row's time and step [s]; y : ndarray, shape (K, M).
    ``k1``, when given, is deriv(t, y) already evaluated (the first stage is reused).
    """
    ks = [deriv(t, y) if k1 is None else k1]
    for i in range(1, len(method.c)):
        yi = y.copy()
        for j, aij in enumerate(method.a[i]):
            if aij:
                yi += (h * aij) * ks[j]
        ks.append(deriv(t + method.c[i] * h, yi))
    out = y.copy()
    for bi, ki in zip(method.b, ks):
        out += (h * bi) * ki
    return out
