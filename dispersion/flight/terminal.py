"""The steady descent under a canopy, integrated in height instead of time.

Once a canopy is fully open and the rocket has settled to its terminal speed, the motion is
nearly steady: it sinks at the local terminal speed and drifts with the local wind. A time step
would still be capped by the canopy's stiffness (about 0.28 s, 1.5 m of height, under Calisto's
main), so this phase is a quadrature over height cells instead, with the fast relaxations solved
in closed form. Linearising quadratic drag about the terminal state (Notes):

- the sink rate is the local quasi-steady terminal speed ``u(h) = v_t (1 + eps)``, with
  ``v_t = sqrt(2 m g_eff / (rho CdS))`` and the lag ``eps = (v_t^2 / 2 g) d ln v_t / dh`` (the
  rocket falls slightly faster than the local terminal speed, which shrinks as the air
  thickens), plus a vertical transient ``delta`` left from the ODE phase, decaying as
  ``exp(-2 s / L)`` over the distance descended s, ``L = v_t^2 / g``;
- the horizontal velocity relaxes towards the wind plus the Coriolis offset:
  ``dv/ds = (w(s) + a_c / lambda - v) / L``, ``lambda = g / v_t``, solved exactly over a cell
  with the wind linear in it; the drift follows from ``dx = (f - v') dt`` as
  ``dx = int f dt - (v_1 - v_0) / lambda``, f = w + a_c / lambda;
- the time ``int ds / u`` and the wind's ``int w ds / u`` come from cumulative integrals of the
  environment table (exact for the table's linear interpolation, whatever the wind profile);
  the per-rocket turbulence is linear between its nodes, which are cell boundaries.

Cells end on the turbulence nodes (or every ``StepSchedule.cell_m``), on 1, 2, 4, ... m near the
ground, at the row's stop: the ground (landing time, position and velocity exactly there) or the
next deployment altitude (the engine's ODE takes over again for the opening).

Notes
-----
Neglected, and bounded in ``tests/test_flight.py``: the horizontal air speed in ``|v_air|``
(relative (a / u)^2 / 4 on the sink rate, a = |v - w| ~ L dw/dh), the variation of lambda and of
the Coriolis acceleration inside a cell, second-order terms of the lag, and the transient's
nonlinearity once settled (the engine hands over when the acceleration is below
``settle_vertical`` g vertically and ``settle_horizontal`` g horizontally). Linearised drag about
terminal: Hoerner, *Fluid-Dynamic Drag* (1965), ch. 14; the exact solution of a linear
relaxation with linear forcing, e.g. Bender & Orszag (1978), ch. 1.
"""

from __future__ import annotations

import math

import numpy as np

from dispersion import gravity
from dispersion import wind as wind_mod
from dispersion.arrays import clip

#: Heights [m] near the ground that are always cell boundaries: the steep power-law wind of the
#: first metres is linear between the table's nodes, and the landing velocity depends on it.
NEAR_GROUND_M = (1.0, 2.0, 4.0, 8.0, 16.0, 32.0)


def _air_speed_factor(b2):
    """u / u_s for a horizontal air speed b u_s (b2 = b^2): the root of c^2 (c^2 + b^2) = 1."""
    return np.sqrt(2.0 / (np.sqrt(b2 * b2 + 4.0) + b2))


class TerminalDescent:
    """Height cells of the steady canopy descent for one environment, built once per flight.

    Parameters
    ----------
    forces : PointMassForces
        Gives the gravity polynomial, Coriolis switch and the per-rocket turbulence.
    env : Environment
    cell_m : float
        Largest cell [m] (the turbulence grid's spacing, if smaller, is used instead).
    top_m : float
        Height up to which the tables are built [m]: at least the highest apogee. The values
        below it do not depend on it (the integrals run from the ground up).
    """

    def __init__(self, forces, env, cell_m: float, top_m: float):
        self.forces = forces
        self.members = forces.members
        if self.members:  # one table per weather member, end to end (see PointMassForces)
            dh, tables, grid = env.member_step_m, env.member_tables(), env.member_grid()
        else:
            dh, tables, grid = env.grid_step_m, env.table[None], env.grid()
        nh = min(int(math.ceil(top_m / dh)) + 2, tables.shape[2])
        h = grid[:nh]
        c2, c1, c0 = forces.gravity_poly
        g = c0 + h * (c1 + c2 * h)
        rho, we, wn = tables[:, 0, :nh], tables[:, 4, :nh], tables[:, 5, :nh]
        q = np.sqrt(rho / g)
        # integrands q = sqrt(rho / g), h q, w_e q, w_n q and their integrals from the ground,
        # each the exact integral of the integrand's linear interpolation between nodes
        f = np.stack([q, h * q, we * q, wn * q])  # (4, members, K)
        cum = np.concatenate([np.zeros(f.shape[:2] + (1,)),
                              np.cumsum(0.5 * dh * (f[..., 1:] + f[..., :-1]), axis=2)], axis=2)
        values = np.concatenate([np.stack([rho, we, wn]), cum, f])  # (11, members, K)
        slopes = np.concatenate([np.diff(values, axis=2), np.zeros(values.shape[:2] + (1,))],
                                axis=2)
        # member m's node i at column m * K + i
        self._values = np.ascontiguousarray(values.reshape(11, -1))
        self._slopes = np.ascontiguousarray(slopes.reshape(11, -1))
        self._inv_dh, self._dh, self._nh = 1.0 / dh, dh, h.size
        step = cell_m
        if forces.turbulence is not None:  # every turbulence node is a boundary
            spacing = forces.turb_grid[1] - forces.turb_grid[0]
            step = spacing / math.ceil(spacing / cell_m - 1e-9)
        nodes = np.arange(1, int(h[-1] // step) + 1) * step
        near = [x for x in NEAR_GROUND_M if x < 0.99 * step]
        self.boundaries = np.unique(np.concatenate([[0.0], near, nodes]))
        self._lat = math.radians(env.latitude_deg)

    def _index(self, up, a):
        """Table column and fraction of heights ``up`` [m] (in the row's member's table)."""
        x = clip(up * self._inv_dh, 0.0, self._nh - 1.000001)
        i = np.fmax(x, 0.0).astype(np.intp)  # a NaN height stays NaN through f
        f = x - i
        if self.members:
            i += a["member"] * self._nh
        return i, f

    def _at(self, up, a):
        """Table quantities at heights ``up`` [m]: rho, w_e, w_n (linear) and the cumulative
        integrals of q, h q, w_e q, w_n q from the ground."""
        i, f = self._index(up, a)
        v = self._values.take(i, axis=1)
        s = self._slopes.take(i, axis=1)
        lin = v[:3] + f * s[:3]
        cum = v[3:7] + (self._dh * f) * (v[7:] + (0.5 * f) * s[7:])
        return lin, cum

    def _sink(self, up, rho, kk, g_eff, a):
        """Quasi-steady sink rate u(h) [m/s], its g_eff-to-g factor, and g at ``up``."""
        c2, c1, c0 = self.forces.gravity_poly
        g = c0 + up * (c1 + c2 * up)
        vt2 = g_eff / kk
        # d ln v_t / dh from the table's density slope and gravity's quadratic
        i, _ = self._index(up, a)
        drho = self._slopes[0].take(i) * self._inv_dh
        dlnvt = 0.5 * ((c1 + 2.0 * c2 * up) / g - drho / rho)
        eps = vt2 / (2.0 * g_eff) * dlnvt
        # u = v_t (1 + eps + 3.5 eps^2): the quasi-steady expansion of u du/dh = k u^2 - g to
        # second order, for v_t^2 exponential in height (the air's scale height varies slowly)
        lag = 1.0 + eps * (1.0 + 3.5 * eps)
        return np.sqrt(vt2) * lag, np.sqrt(g_eff / g) * lag

    def wind(self, up, base_e, base_n, a):
        """The rocket's wind at ``up`` from the table's base wind: turned, scaled, turbulent."""
        we, wn = wind_mod.turn(base_e, base_n, a["wind_speed_scale"], a["wind_cos"],
                               a["wind_sin"])
        if self.forces.turbulence is not None:
            te, tn = self.forces.turbulence_at(up, a["rocket"])
            return we + te, wn + tn, te, tn
        return we, wn, 0.0, 0.0

    def start(self, y, a):
        """The vertical transient delta [m/s] of rows entering the terminal phase."""
        up = y[2]
        lin, _ = self._at(up, a)
        kk = 0.5 * lin[0] * a["c_to"] / a["dry_mass_kg"]
        g_eff = self._g_eff(up, y[3])
        u, _ = self._sink(up, lin[0], kk, g_eff, a)
        return -y[5] - u

    def _g_eff(self, up, v_east):
        c2, c1, c0 = self.forces.gravity_poly
        g = c0 + up * (c1 + c2 * up)
        if self.forces.coriolis:  # the Coriolis acceleration's upward part, 2 w v_e cos(lat)
            g = g - 2.0 * gravity.EARTH_ROTATION_RAD_S * math.cos(self._lat) * v_east
        return g

    def cell(self, t, y, delta, stop, a):
        """One height cell of every row: from its height down to the next boundary or ``stop``.

        t : (M,) [s]; y : (K, M) state (only rows 0-5 are read and written); delta : (M,) the
        vertical transient [m/s]; stop : (M,) the height the phase ends at [m].
        Returns (t1, y1, delta1, ended), ``ended`` the rows that reached ``stop``.
        """
        h0 = y[2]
        ve0, vn0, u0 = y[3], y[4], -y[5]
        j = np.searchsorted(self.boundaries, h0, side="left") - 1
        h1 = np.maximum(self.boundaries[np.maximum(j, 0)], stop)
        ended = h1 <= stop
        ds = h0 - h1
        lin0, cum0 = self._at(h0, a)
        lin1, cum1 = self._at(h1, a)
        half_k = 0.5 * a["c_to"] / a["dry_mass_kg"]  # k / rho = CdS / (2 m) [m^2/kg]
        kk0, kk1 = half_k * lin0[0], half_k * lin1[0]
        g0, g1 = self._g_eff(h0, ve0), self._g_eff(h1, ve0)
        us0, phi0 = self._sink(h0, lin0[0], kk0, g0, a)
        us1, phi1 = self._sink(h1, lin1[0], kk1, g1, a)
        we0, wn0, te0, tn0 = self.wind(h0, lin0[1], lin0[2], a)
        we1, wn1, te1, tn1 = self.wind(h1, lin1[1], lin1[2], a)
        kk = 0.5 * (kk0 + kk1)  # 1 / L [1/m]
        ubar = 0.5 * (us0 + us1)
        # The horizontal air speed b u_s (b = |v - w| / u_s) adds to |v_air|: the steady sink
        # rate is then u_s c(b), u^2 (u^2 + b^2 u_s^2) = u_s^4, and the horizontal relaxation
        # rate per metre kk / c^2 (held at its value at the cell's start).
        c0 = _air_speed_factor(((ve0 - we0) ** 2 + (vn0 - wn0) ** 2) / (us0 * us0))
        mu = kk / (c0 * c0)
        lam = kk * ubar / c0  # horizontal relaxation rate [1/s]
        with np.errstate(invalid="ignore", divide="ignore"):
            inv_ds = np.where(ds > 0, 1.0 / ds, 0.0)
        # horizontal velocity: dv/ds = mu (f - v), f = w + a_c / lambda linear in s over the
        # cell, the Coriolis acceleration a_c held at its value at the cell's start
        if self.forces.coriolis:
            ce, cn, _ = gravity.coriolis_enu(self._lat, ve0, vn0, -u0)
        else:
            ce = cn = 0.0
        oe, on = ce / lam, cn / lam
        decay = np.exp(-mu * ds)
        fe0, fn0 = we0 + oe, wn0 + on
        se, sn = (we1 - we0) * inv_ds / mu, (wn1 - wn0) * inv_ds / mu  # f' / mu
        ve1 = fe0 + (we1 - we0) - se + (ve0 - fe0 + se) * decay
        vn1 = fn0 + (wn1 - wn0) - sn + (vn0 - fn0 + sn) * decay
        # vertical: u = u_s + delta, delta relaxing as d delta / ds = 2 kk (e - delta) towards
        # the air speed's offset e = u_s (c - 1), linear over the cell (c at the end from v1);
        # int delta ds = int e ds - (delta1 - delta0) / (2 kk)
        c1 = _air_speed_factor(((ve1 - we1) ** 2 + (vn1 - wn1) ** 2) / (us1 * us1))
        e0, e1 = us0 * (c0 - 1.0), us1 * (c1 - 1.0)
        r = (e1 - e0) * inv_ds / (2.0 * kk)
        delta1 = e1 - r + (delta - e0 + r) * np.exp(-2.0 * kk * ds)
        i_eq = 0.5 * ds * (e0 + e1)
        i_tr = -(delta1 - delta) / (2.0 * kk)
        inv_u2 = 1.0 / (ubar * ubar)
        dcum = cum0 - cum1  # integrals over the cell, from h1 up to h0
        # 1 / u_s = q sqrt(CdS / 2 m) / phi, phi = sqrt(g_eff / g) (1 + eps)
        scale = np.sqrt(half_k) / (0.5 * (phi0 + phi1))
        dt = scale * dcum[0] - (i_eq + i_tr) * inv_u2  # int ds / u, to first order in delta
        # the wind integrated over time: the base wind from the table's integrals, the
        # turbulence (linear over the cell) from those of q and h q
        ibe, ibn = wind_mod.turn(dcum[2], dcum[3], a["wind_speed_scale"], a["wind_cos"],
                                 a["wind_sin"])
        if self.forces.turbulence is not None:
            moment = dcum[1] - h1 * dcum[0]  # int (h - h1) q dh
            ibe = ibe + te1 * dcum[0] + (te0 - te1) * inv_ds * moment
            ibn = ibn + tn1 * dcum[0] + (tn0 - tn1) * inv_ds * moment
        wdt_e = scale * ibe - (0.5 * (we0 + we1) * i_eq + we0 * i_tr) * inv_u2
        wdt_n = scale * ibn - (0.5 * (wn0 + wn1) * i_eq + wn0 * i_tr) * inv_u2
        dx = wdt_e + oe * dt - (ve1 - ve0) / lam
        dy = wdt_n + on * dt - (vn1 - vn0) / lam
        y1 = y.copy()
        y1[0] += dx
        y1[1] += dy
        y1[2] = h1
        y1[3], y1[4], y1[5] = ve1, vn1, -(us1 + delta1)
        return t + dt, y1, delta1, ended
