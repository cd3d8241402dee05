"""The right-hand side: forces on every row, as pure array arithmetic over the rows.

``PointMassForces`` is the seed thesis's model (Ucar 2020, ch. 3; RocketPy's 3-DoF mode): a point
mass whose thrust points along the air-relative velocity (zero angle of attack), with drag
``0.5 rho |v_air| v_air Cd(M, Re) A_ref``, WGS84 normal gravity, Coriolis, the rail constraint
and the parachutes' drag areas. The environment is looked up on the 1 m table of
:class:`~dispersion.flight.vehicle.Environment`.
"""

from __future__ import annotations

import math
from typing import NamedTuple

import numpy as np

from dispersion import aero, gravity
from dispersion import wind as wind_mod
from dispersion.arrays import clip
from dispersion.flight.state import DONE, RAIL, Rows

_MEMBER_ARRAYS: dict = {}


def _member_arrays(env, rows):
    """Flat value and slope arrays of the members' tables for the quantities ``rows``: member
    m's node i at m * nodes + i (the slope 0 at each member's last node), cached per process
    with the tables themselves."""
    key = (env._member_key(), rows)
    got = _MEMBER_ARRAYS.get(key)
    if got is None:
        tables = env.member_tables()
        values = [np.ascontiguousarray(tables[:, r].ravel()) for r in rows]
        slopes = [np.concatenate([np.diff(tables[:, r], axis=1),
                                  np.zeros((tables.shape[0], 1))], axis=1).ravel()
                  for r in rows]
        _MEMBER_ARRAYS.clear()
        got = _MEMBER_ARRAYS[key] = (values, slopes)
    return got


class PointMassForces:
    """Forces of the point-mass model, built once per flight (state: east, north, up [m] and
    their rates [m/s], shape (6, M))."""

    size = 6

    def __init__(self, vehicle, env, turbulence=None, n=1, members=False):
        self.vehicle, self.env = vehicle, env
        self.members = bool(members)
        self.turbulence = turbulence
        if turbulence is not None:
            self.turb_grid = env.turbulence_grid()
            te, tn = (np.ascontiguousarray(x, dtype=float) for x in turbulence)
            if te.shape != (n, self.turb_grid.size) or tn.shape != te.shape:
                raise ValueError(f"turbulence must be two arrays of shape "
                                 f"{(n, self.turb_grid.size)}, got {te.shape}, {tn.shape}")
            # flat value and slope arrays so one 1-D `take` per quantity does the gather
            k = self.turb_grid.size
            slopes = [np.concatenate([np.diff(x, axis=1), np.zeros((n, 1))], axis=1)
                      for x in (te, tn)]
            self._turb = [x.ravel() for x in (te, slopes[0], tn, slopes[1])]
            self._turb_k = k
        self._lat = math.radians(env.latitude_deg)
        self.coriolis = env.coriolis  # public: the terminal descent applies it too
        # one contiguous value and slope array per quantity: `take` on 1-D arrays is the
        # cheapest gather numpy has (5x a 2-D fancy index here)
        # Looked up: density, speed of sound, wind east, wind north, and the viscosity only for
        # a drag model that uses the Reynolds number. Gravity is exactly quadratic in height
        # (the WGS84 free-air form), so it is evaluated, not looked up.
        self._needs_reynolds = not isinstance(vehicle.drag, aero.TableDrag)
        rows = (0, 1, 4, 5) + ((2,) if self._needs_reynolds else ())
        if self.members:
            # weather members: every member's table end to end, a row's member picking its
            # stretch (lookup's `member`); each rocket costs an index, not a copy of a profile
            self._inv_dh = 1.0 / env.member_step_m
            self._tab, self._slope = _member_arrays(env, rows)
            self._nh = env.member_tables().shape[2]
        else:
            self._inv_dh = 1.0 / env.grid_step_m
            self._nh = env.table.shape[1]
            self._tab = [np.ascontiguousarray(env.table[r]) for r in rows]
            self._slope = [np.ascontiguousarray(np.append(np.diff(env.table[r]), 0.0))
                           for r in rows]
        h3 = np.array([0.0, 0.5, 1.0]) * env.grid_top_m
        g3 = np.interp(h3, env.grid(), env.table[3])
        # public: the terminal descent and the engine evaluate gravity with these coefficients
        self.gravity_poly = np.polyfit(h3, g3, 2)  # [C, B, A]: g = A + h (B + C h) [m/s^2]

    def lookup(self, up, member=None):
        """Environment at heights ``up`` [m]: rho, a, wind_e, wind_n (and mu, if needed);
        ``member`` (the rows' member indices) with weather members, else None."""
        x = clip(up * self._inv_dh, 0.0, self._nh - 1.000001)
        # A NaN height (a rocket gone non-finite within a stage) must not index out of the
        # table: fmax sends it to row 0 and f = x - i keeps it NaN, so the row ends `nonfinite`.
        i = np.fmax(x, 0.0).astype(np.intp)
        f = x - i
        if member is not None:
            i += member * self._nh
        return [v.take(i) + f * s.take(i) for v, s in zip(self._tab, self._slope)]

    def turbulence_at(self, up, rocket):
        grid = self.turb_grid
        x = clip(up / (grid[1] - grid[0]), 0.0, grid.size - 1.000001)
        i = np.fmax(x, 0.0).astype(np.intp)  # NaN height: see _lookup
        f = x - i
        flat = rocket * self._turb_k + i
        te, se, tn, sn = self._turb
        return te.take(flat) + f * se.take(flat), tn.take(flat) + f * sn.take(flat)

    @staticmethod
    def canopy(a):
        """The canopy each row flies under during the step starting at ``a["t"]``.

        Returns (from, to, t0, rate): the drag area [m^2] is ``from + (to - from) *
        clip((t - t0) rate, 0, 1)`` at any time t of the step (linear inflation; rate = 1 /
        inflation time, and from = to when a canopy opens at once). Whether a canopy is open is
        decided at the step's start, not at the stage time: a step that ends on an opening
        instant is flown wholly without it, so the jump in drag never leaks into its last stage
        (which would make the scheme first order).
        """
        start = a["t"]
        o1, o2 = start >= a["open1"], start >= a["open2"]
        i1, i2 = a["infl1"], a["infl2"]
        with np.errstate(divide="ignore", invalid="ignore"):
            r1 = np.where(i1 > 0, 1.0 / i1, 0.0)
            r2 = np.where(i2 > 0, 1.0 / i2, 0.0)
            # area of chute 1 when chute 2 starts opening (0 if chute 1 was not open then)
            at2 = np.where(a["open1"] <= a["open2"], np.where(
                i1 > 0, a["cds1"] * clip((a["open2"] - a["open1"]) * r1, 0.0, 1.0),
                a["cds1"]), 0.0)
        to = np.where(o2, a["cds2"], np.where(o1, a["cds1"], 0.0))
        frm = np.where(o2, np.where(i2 > 0, at2, to), np.where(o1 & (i1 > 0), 0.0, to))
        t0 = np.where(o2, a["open2"], np.where(o1, a["open1"], 0.0))
        rate = np.where(o2, r2, np.where(o1, r1, 0.0))
        return frm, to, t0, rate

    @staticmethod
    def canopy_area(t, a):
        """Drag area of the canopy at time t within the step (see :meth:`canopy`). [m^2]"""
        frm = a["c_from"]
        return frm + (a["c_to"] - frm) * clip((t - a["c_t0"]) * a["c_rate"], 0.0, 1.0)

    def _air(self, t, y, rows: Rows, area):
        """What every model shares: the air-relative velocity, the motor, the drag.

        ``area`` is the canopy's drag area at t (:meth:`canopy_area`) in a descent, else None.
        Returns rho [kg/m^3], the air-relative velocity (east, north, up) and its magnitude
        [m/s], Mach, thrust [N], mass [kg] and k [1/s], the drag acceleration being -k v_air.
        """
        a = rows.a
        v = y[3:6]
        looked = self.lookup(y[2], a["member"] if self.members else None)
        rho, sound, we, wn = looked[:4]
        we, wn = wind_mod.turn(we, wn, a["wind_speed_scale"], a["wind_cos"], a["wind_sin"])
        if self.turbulence is not None:
            te, tn = self.turbulence_at(y[2], a["rocket"])
            we, wn = we + te, wn + tn
        vae, van, vau = v[0] - we, v[1] - wn, v[2]
        vair = np.sqrt(vae * vae + van * van + vau * vau)
        # power-on drag and thrust while the motor burns, decided at the step start as the
        # canopies are (see canopy)
        powered = a["t"] < a["t_burn"]
        mach = vair / sound
        if powered.any():
            motor = self.vehicle.motor
            ts, bs = a["thrust_scale"], a["burn_time_scale"]
            thrust = motor.thrust(t, ts, bs)
            mass = a["dry_mass_kg"] + motor.propellant_mass(t, ts, bs)
        else:
            thrust, mass = np.zeros_like(t), a["dry_mass_kg"]
        reynolds = rho * vair / looked[4] if self._needs_reynolds else None
        cda = self.vehicle.drag.cd(mach, reynolds, powered) * (
            a["cd_scale"] * self.vehicle.reference_area_m2)
        if area is not None:
            cda = np.where(area > 0.0, area, cda)
        k = 0.5 * rho * vair * cda / mass  # drag acceleration = -k v_air  [1/s]
        return rho, vae, van, vau, vair, mach, thrust, mass, k

    def _gravity_coriolis_rail(self, ax, ay, az, y, a, on_rail):
        """Adds gravity and Coriolis to an acceleration and applies the rail constraint."""
        v = y[3:6]
        c2, c1, c0 = self.gravity_poly
        az = az - (c0 + y[2] * (c1 + c2 * y[2]))
        if self.coriolis:
            ce, cn, cu = gravity.coriolis_enu(self._lat, v[0], v[1], v[2])
            ax, ay, az = ax + ce, ay + cn, az + cu
        if on_rail.any():
            # On the rail only the component along it acts, and it never pushes the rocket back
            # down the rail from rest (SPEC 2: no sliding backwards). At liftoff the net force
            # is zero to rounding; holding the rocket only when it is clearly negative (below
            # -1e-6 m/s^2) keeps that first decision, and so the flight, from hanging on the
            # last bit of a sum.
            along = ax * a["rail_e"] + ay * a["rail_n"] + az * a["rail_u"]
            speed = v[0] * a["rail_e"] + v[1] * a["rail_n"] + v[2] * a["rail_u"]
            along = np.where((speed <= 0) & (along < -1e-6), 0.0, along)
            ax = np.where(on_rail, along * a["rail_e"], ax)
            ay = np.where(on_rail, along * a["rail_n"], ay)
            az = np.where(on_rail, along * a["rail_u"], az)
        return ax, ay, az

    def __call__(self, t, y, rows: Rows, descent=False, extras=False):
        """dy/dt for the given rows: (6, M). With ``extras``, also the recorded quantities."""
        area = self.canopy_area(t, rows.a) if descent else None
        return self._point_mass(t, y, rows, area, extras)

    def _point_mass(self, t, y, rows: Rows, area, extras):
        a = rows.a
        v = y[3:6]
        rho, vae, van, vau, vair, mach, thrust, mass, k = self._air(t, y, rows, area)
        on_rail = a["phase"] == RAIL
        with np.errstate(invalid="ignore", divide="ignore"):
            inv = np.where(vair > 0, 1.0 / vair, 0.0)
        # Thrust along the rail on it, else along the air-relative velocity (zero incidence).
        ue = np.where(on_rail, a["rail_e"], vae * inv)
        un = np.where(on_rail, a["rail_n"], van * inv)
        uu = np.where(on_rail, a["rail_u"], vau * inv)
        # A rocket standing still in still air: thrust points up the rail direction.
        still = ~on_rail & (vair == 0)
        if still.any():
            ue, un, uu = (np.where(still, a["rail_e"], ue), np.where(still, a["rail_n"], un),
                          np.where(still, a["rail_u"], uu))
        tm = thrust / mass
        ax, ay, az = self._gravity_coriolis_rail(tm * ue - k * vae, tm * un - k * van,
                                                 tm * uu - k * vau, y, a, on_rail)
        dy = np.array([v[0], v[1], v[2], ax, ay, az])  # (np.stack's wrapper costs 5 us more)
        if not extras:
            return dy
        drag = k * vair * mass  # k already carries one |v_air|
        accel = np.sqrt(ax * ax + ay * ay + az * az)
        return dy, dict(mach=mach, accel=accel, mass=mass, thrust=thrust, drag=drag,
                        q=0.5 * rho * vair * vair, k=k, vair=vair)

    def max_step(self, rows: Rows, extras, factor):
        """A per-row cap on the step [s] from this model's dynamics (none for a point mass)."""
        return None

    def project(self, y):
        """Puts a state back on its constraints after a step (a point mass has none)."""

    # -- one step -------------------------------------------------------------------------



class _Body(NamedTuple):
    """The attitude model's shared quantities per row (see AttitudeForces._body)."""

    every: bool  # every row flies free (no masks needed)
    vectors: tuple  # body axis b, unit air-relative velocity, pitch/yaw rate w (ENU each)
    cos_a: np.ndarray
    s0: np.ndarray
    s1: np.ndarray
    x_cg: np.ndarray
    inertia: np.ndarray
    fn: np.ndarray  # the normal force's size q A CN_alpha, 0 for rows not free [N]
    restoring: np.ndarray  # q A CN_alpha (x_cp - x_cg) [N m]
    damping: np.ndarray  # aerodynamic and jet pitch damping [N m s]
    half_rho_v: np.ndarray  # 0.5 rho |v_air| [kg/(m^2 s)]
    lift1: np.ndarray | None  # one fin panel's A_ref CN_alpha (the rolling model's) [m^2/rad]
    burning: bool  # some row's motor burns


def _cross(ax, ay, az, bx, by, bz):
    """The cross product a x b of vectors given by components (arrays or scalars)."""
    return ay * bz - az * by, az * bx - ax * bz, ax * by - ay * bx


class AttitudeForces(PointMassForces):
    """Pitch and yaw of a rigid rocket about its centre of mass, with the point mass's
    translation (and roll, for a vehicle with asymmetries: see :meth:`_rolling`). State, shape (12, M): position and velocity (ENU) [m, m/s], the body axis b
    (unit vector from tail to nose, ENU) and the angular velocity w (ENU, kept normal to b)
    [rad/s].

    Forces: thrust T b; axial drag -0.5 rho |v_air| v_air Cd A (the zero-incidence drag, along
    the air-relative velocity); normal force q A CN_alpha(M) ((v^ . b) b - v^), whose size is
    q A CN_alpha sin(alpha) (a form bounded at any angle, SPEC 2), acting at the CP. Moments
    about the CG: the normal force's q A CN_alpha (x_cp - x_cg) (b x v^) (restoring when the CP
    is behind the CG), aerodynamic pitch damping -0.5 rho |v_air| A sum CN_alpha,i
    (x_i - x_cg)^2 w (Barrowman 1967; Mandell, Caporaso & Bengen 1973, ch. 5, the "C2A" term)
    and jet damping -mdot ((x_nozzle - x_cg)^2 - k_p^2 - (x_p - x_cg)^2) w: the exhaust's
    angular momentum flux (Mandell et al., "C2R") less the inertia the burning propellant takes
    with it, -dI/dt w, dI/dt = -mdot (k_p^2 + (x_p - x_cg)^2) (the CG's own motion drops out;
    variable-mass rigid body, e.g. RocketPy's generalized equations), with the inertia and
    CG of :class:`~dispersion.flight.vehicle.MassModel` at the current propellant mass:
    I dw/dt = M, db/dt = w x b. On the rail the axis is the rail's and w = 0. Under an open
    canopy the rocket is a point mass again (the attitude is frozen, no normal force).
    """

    size = 12

    def __init__(self, vehicle, env, turbulence=None, n=1, members=False):
        super().__init__(vehicle, env, turbulence, n, members)
        self.stability, self.mass_model = vehicle.stability, vehicle.mass_model
        self.area = vehicle.reference_area_m2
        self.diameter = vehicle.diameter_m
        m = vehicle.motor
        self._flow = m.propellant_mass_kg / m.total_impulse_ns  # kg of propellant per N s
        self.roll = vehicle.roll
        if self.roll is not None:
            self.size = 16
        # the Mach tables looked up per stage: the moments of the normal force, and one fin
        # panel's lift with them when both share a grid (one lookup, not two)
        st, fins = self.stability, self.roll.fins if self.roll is not None else None
        columns = (st.s0, st.s1, st.s2)
        self._fused = (fins is not None and fins.mach_step == st.mach_step
                       and fins.lift1.size == st.s0.size)
        if self._fused:
            columns += (fins.lift1,)
        self._mach_table = aero.UniformTable(st.mach_step, columns)
        self._fin_cp = None if fins is None else aero.UniformTable(fins.mach_step, (fins.x_cp,))

    def __call__(self, t, y, rows: Rows, descent=False, extras=False):
        a = rows.a
        on_rail = a["phase"] == RAIL
        free = ~on_rail & (a["phase"] != DONE)
        area = None
        if descent:
            area = self.canopy_area(t, a)
            free = free & ~(area > 0.0)
            if not free.any():  # every row under a canopy (most descent steps): a point mass
                return self._frozen(self._point_mass(t, y[:6], rows, area, extras), y)
        air = self._air(t, y, rows, area)
        body = self._body(y, rows, free, air)
        if self.roll is not None:
            return self._rolling(t, y, rows, free, air, body, extras)
        rho, vae, van, vau, vair, mach, thrust, mass, k = air
        be, bn, bu, ue, un, uu, we, wn, wu = body.vectors
        v = y[3:6]
        tm = thrust / mass
        fm = body.fn / mass
        cos_a = body.cos_a
        ax = tm * be + fm * (cos_a * be - ue) - k * vae
        ay = tm * bn + fm * (cos_a * bn - un) - k * van
        az = tm * bu + fm * (cos_a * bu - uu) - k * vau
        ax, ay, az = self._gravity_coriolis_rail(ax, ay, az, y, a, on_rail)
        ri, di = body.restoring / body.inertia, body.damping / body.inertia
        if not body.every:
            ri, di = np.where(free, ri, 0.0), np.where(free, di, 0.0)
        dwe = ri * (bn * uu - bu * un) - di * we
        dwn = ri * (bu * ue - be * uu) - di * wn
        dwu = ri * (be * un - bn * ue) - di * wu
        dbe, dbn, dbu = wn * bu - wu * bn, wu * be - we * bu, we * bn - wn * be
        if not body.every:
            dbe, dbn, dbu = (np.where(free, dbe, 0.0), np.where(free, dbn, 0.0),
                             np.where(free, dbu, 0.0))
        dy = np.array([v[0], v[1], v[2], ax, ay, az, dbe, dbn, dbu, dwe, dwn, dwu])
        if not extras:
            return dy
        return dy, self._extras(air, body, free, ax, ay, az)

    def _body(self, y, rows: Rows, free, air) -> "_Body":
        """What the pitch/yaw and the rolling model share: the body axis, the air's direction,
        the normal force and the symmetric rocket's moments per row (see the class doc)."""
        a = rows.a
        rho, vae, van, vau, vair, mach, thrust, mass, k = air
        # (what is moot for every row is skipped: the masks when all rows fly free, the
        # propellant's CG, inertia and jet damping when no motor burns; equal to rounding)
        every = bool(free.all())
        nb = np.sqrt(y[6] * y[6] + y[7] * y[7] + y[8] * y[8])
        be, bn, bu = y[6] / nb, y[7] / nb, y[8] / nb
        with np.errstate(invalid="ignore", divide="ignore"):
            inv = np.where(vair > 0, 1.0 / vair, 0.0)
        ue, un, uu = vae * inv, van * inv, vau * inv  # unit air-relative velocity (0 if none)
        cos_a = be * ue + bn * un + bu * uu
        looked = self._mach_table(mach)
        s0, s1, s2 = looked[:3]
        lift1 = looked[3] if self._fused else None
        dry = a["dry_mass_kg"]
        mm = self.mass_model
        if mass is not dry and not np.array_equal(mass, dry):
            x_cg, inertia = mm.at(dry, mass - dry)
        else:  # no propellant left in any row: the dry CG and inertia
            x_cg, inertia = mm.dry_cg_m, mm.dry_inertia_kgm2
        half_rho_v = 0.5 * rho * vair
        qa = half_rho_v * vair * self.area
        fn = qa * s0 if every else np.where(free, qa * s0, 0.0)  # q A CN_alpha [N]
        # moments about the CG [N m]
        restoring = qa * (s1 - x_cg * s0)  # q A CN_alpha (x_cp - x_cg)
        damping = half_rho_v * self.area * (s2 - x_cg * (2.0 * s1 - x_cg * s0))
        burning = bool(np.any(thrust))
        if burning:  # jet damping, while some motor burns
            mdot = self._flow * thrust / a["thrust_scale"]
            arm, grain = mm.nozzle_m - x_cg, mm.propellant_cg_m - x_cg
            damping = damping + mdot * (arm * arm - mm.propellant_k2_m2 - grain * grain)
        we, wn, wu = y[9], y[10], y[11]
        wb = we * be + wn * bn + wu * bu
        we, wn, wu = we - wb * be, wn - wb * bn, wu - wb * bu  # the pitch and yaw rate
        return _Body(every, (be, bn, bu, ue, un, uu, we, wn, wu), cos_a, s0, s1, x_cg, inertia,
                     fn, restoring, damping, half_rho_v, lift1, burning)

    def _extras(self, air, body: "_Body", free, ax, ay, az, roll=None, roll_rate=None):
        """The recorded quantities of an attitude-model derivative; ``roll`` the roll rate,
        ``roll_rate`` the roll damping's decay rate [1/s] (for the step cap), with roll."""
        rho, vae, van, vau, vair, mach, thrust, mass, k = air
        accel = np.sqrt(ax * ax + ay * ay + az * az)
        with np.errstate(invalid="ignore", divide="ignore"):
            # the fastest attitude rate: the pitch oscillation's sqrt(restoring / I) and the
            # damping's decay rate [1/s]; rows not free get none
            rate = np.where(free, np.maximum(np.sqrt(np.maximum(body.restoring, 0.0)
                                                     / body.inertia),
                                             body.damping / body.inertia), 0.0)
            if roll_rate is not None:
                rate = np.maximum(rate, roll_rate)
            margin = (body.s1 / body.s0 - body.x_cg) / self.diameter
        alpha = np.degrees(np.arccos(clip(body.cos_a, -1.0, 1.0)))
        out = dict(mach=mach, accel=accel, mass=mass, thrust=thrust, drag=k * vair * mass,
                   q=0.5 * rho * vair * vair, k=k, vair=vair, rate=rate, margin=margin,
                   alpha=np.where(vair > 0, alpha, 0.0))
        if roll is not None:
            out["roll"] = roll
        return out

    def _rolling(self, t, y, rows: Rows, free, air, body: "_Body", extras):
        """dy/dt with roll and the rocket's own asymmetries: the state of 16 rows
        (:class:`AttitudeForces`' 12, the roll rate p [rad/s] and the body's reference
        direction r, a unit vector normal to b).

        The body frame is (r, s = b x r, b), r the side of the rail buttons: on the rail it
        is the rail's underside, the unit normal to the rail in its vertical plane pointing
        down (at a vertical rail, towards the rail's azimuth). An asymmetry's azimuth psi puts
        it along d = cos psi r + sin psi s. Kept normal to b and of unit length on every use
        (db/dt = w x b, dr/dt = (w + p b) x r; w, the pitch and yaw rate, normal to b).

        Rigid axisymmetric body, pitch inertia I_t, roll inertia I_r (Etkin, *Dynamics of
        Atmospheric Flight*, 1972, ch. 4; Zipfel, *Modeling and Simulation of Aerospace Vehicle
        Dynamics*, 2007, sec. 6.2): H = I_t w + I_r p b gives
        I_t dw/dt = M_perp - I_r p (w x b) (the gyroscopic coupling) and I_r dp/dt = M . b.
        The propellant's share of I_r changes during the burn (its roll jet damping, the
        exhaust's angular momentum, is neglected: for Calisto's grains 5 % of I_r).

        Forces and moments of the asymmetries (sizes per row in ``rows.a``, see
        Flight._asymmetry_arrays): a thrust line tilted by delta_T towards d_T, T (cos delta_T
        b + sin delta_T d_T), through a point at the nozzle offset by e d_e (RocketPy's thrust
        eccentricity) and a CG offset by c d_c from the axis: the thrust's moment about the CG
        is (x_nozzle - x_cg) T (d_T sin delta_T x b) + (e d_e - c d_c) x T-vector; the
        aerodynamic force, acting on the axis, adds -c d_c x F_aero. Fins
        (:class:`~dispersion.aero.FinRoll`): cant delta_c rolls with q N K_f arm lift1
        delta_c b, damped by (q / v) N K_d cos delta_c int c xi^2 / A_fin lift1 p; one panel
        off by delta_f at d_f adds a normal force q K_T lift1 delta_f (b x d_f) at the fins'
        CP and the roll forcing of one panel.
        """
        a = rows.a
        v = y[3:6]
        rho, vae, van, vau, vair, mach, thrust, mass, k = air
        be, bn, bu, ue, un, uu, we, wn, wu = body.vectors
        x_cg, inertia, fn = body.x_cg, body.inertia, body.fn
        if body.every:
            def only_free(x):
                return x
        else:
            def only_free(x):
                return np.where(free, x, 0.0)
        # the reference direction as the state carries it: normal to b and of unit length
        # after every step (project), within a stage to the step's truncation error
        re_, rn, ru = y[13], y[14], y[15]
        se, sn, su = _cross(be, bn, bu, re_, rn, ru)
        # Moments about the CG beyond the symmetric rocket's, in the body frame (r, s, b),
        # right-handed (r x s = b) [N m]: across the axis along r and s, and about it (roll).
        mr = ms = 0.0
        # forces [N]: thrust, normal force, axial drag, one misaligned fin
        burning = body.burning
        te = tn = tu = 0.0  # (skipped when no motor burns, as its moment)
        if burning:
            mx, my, mc = a["mis_x"], a["mis_y"], a["mis_c"]
            te = thrust * (mc * be + mx * re_ + my * se)
            tn = thrust * (mc * bn + mx * rn + my * sn)
            tu = thrust * (mc * bu + mx * ru + my * su)
            # (px, py, -lever) x T (mis_x, mis_y, mis_c), lever the nozzle's distance behind
            # the CG (the constant parts tq_* from Flight._asymmetry_arrays)
            lever = self.mass_model.nozzle_m - x_cg
            mr = thrust * (a["tq_r"] + lever * my)
            ms = thrust * (a["tq_s"] - lever * mx)
            mb = thrust * a["tq_b"]
        else:
            mb = np.zeros_like(t)
        cos_a = body.cos_a
        fae = fn * (cos_a * be - ue) - k * vae * mass
        fan = fn * (cos_a * bn - un) - k * van * mass
        fau = fn * (cos_a * bu - uu) - k * vau * mass
        fins = self.roll.fins
        damp = None
        if fins is not None:
            lift1 = body.lift1 if body.lift1 is not None else fins.lookup(mach)[0]
            ql = only_free(body.half_rho_v * vair * lift1)  # q lift1
            df = a["fin_mis"]
            if np.any(df):
                # one panel off: a normal force side (b x d_f) = side (fx s - fy r) at the
                # fins' CP, a distance arm behind the CG, whose moment (-arm b) x that force
                # is arm side (fx r + fy s)
                fx, fy = a["fm_x"], a["fm_y"]
                side = fins.k_t * ql * df
                fae = fae + side * (fx * se - fy * re_)
                fan = fan + side * (fx * sn - fy * rn)
                fau = fau + side * (fx * su - fy * ru)
                x_f = self._fin_cp(mach)[0]
                arm_side = (x_f - x_cg) * side
                mr, ms = mr + arm_side * fx, ms + arm_side * fy
            # cant forcing and roll damping, q / v = 0.5 rho |v_air|
            damp = only_free(body.half_rho_v * lift1 * (
                (fins.count * fins.k_d * fins.damping_m2) * a["cos_cant"]))
            mb = mb + (fins.k_f * fins.arm_m) * ql * (fins.count * a["cant"] + df) - damp * y[12]
        ax = (te + fae) / mass
        ay = (tn + fan) / mass
        az = (tu + fau) / mass
        ax, ay, az = self._gravity_coriolis_rail(ax, ay, az, y, a, a["phase"] == RAIL)
        cx, cy = a["cg_x"], a["cg_y"]
        if np.any(cx) or np.any(cy):
            # a CG off the axis by (cx, cy, 0): the aerodynamic force, on the axis, has the
            # moment (-cx, -cy, 0) x F, F in body components
            fr = fae * re_ + fan * rn + fau * ru
            fs = fae * se + fan * sn + fau * su
            fb = fae * be + fan * bn + fau * bu
            mr, ms, mb = mr - cy * fb, ms + cx * fb, mb + (cy * fr - cx * fs)
        p = y[12]
        i_roll = self.roll.inertia(mass - a["dry_mass_kg"])
        ri, di = only_free(body.restoring / inertia), only_free(body.damping / inertia)
        gyro = (i_roll / inertia) * p
        ge, gn, gu = _cross(we, wn, wu, be, bn, bu)  # w x b, also db/dt
        ke, kn, ku = _cross(be, bn, bu, ue, un, uu)
        dwe = ri * ke - di * we - only_free(gyro * ge)
        dwn = ri * kn - di * wn - only_free(gyro * gn)
        dwu = ri * ku - di * wu - only_free(gyro * gu)
        if not np.isscalar(mr):  # the moments across the axis, turned to ENU
            mr, ms = only_free(mr / inertia), only_free(ms / inertia)
            dwe = dwe + (mr * re_ + ms * se)
            dwn = dwn + (mr * rn + ms * sn)
            dwu = dwu + (mr * ru + ms * su)
        dp = only_free(mb / i_roll)
        # dr/dt = (w + p b) x r = p s - (w . s) b, w and r both normal to b
        ws = we * se + wn * sn + wu * su
        dre, drn, dru = p * se - ws * be, p * sn - ws * bn, p * su - ws * bu
        dy = np.array([v[0], v[1], v[2], ax, ay, az, only_free(ge), only_free(gn),
                       only_free(gu), dwe, dwn, dwu, dp, only_free(dre), only_free(drn),
                       only_free(dru)])
        if not extras:
            return dy
        return dy, self._extras(air, body, free, ax, ay, az, roll=p,
                                roll_rate=None if damp is None else damp / i_roll)

    def project(self, y):
        """Puts the reference direction of a rolling state (rows 13-15 of y, shape (16, M))
        back on its constraints after a step, in place: normal to the body axis and of unit
        length. The exact flow keeps both; the step's truncation error does not (a projection
        method: Hairer, Lubich & Wanner, *Geometric Numerical Integration*, 2006, IV.4)."""
        if y.shape[0] < 16:
            return
        nb = np.sqrt(y[6] * y[6] + y[7] * y[7] + y[8] * y[8])
        b = y[6:9] / nb
        r = y[13:16]
        r -= np.sum(r * b, axis=0) * b
        r /= np.sqrt(np.sum(r * r, axis=0))

    @staticmethod
    def _frozen(result, y):
        """A point-mass derivative (and extras) padded with a frozen attitude."""
        dy, ex = result if isinstance(result, tuple) else (result, None)
        dy = np.concatenate([dy, np.zeros((y.shape[0] - 6, y.shape[1]))])
        if ex is None:
            return dy
        zero = np.zeros(y.shape[1])
        return dy, dict(ex, rate=zero, margin=np.full(y.shape[1], np.nan), alpha=zero,
                        roll=y[12] if y.shape[0] > 12 else zero)

    def max_step(self, rows: Rows, extras, factor):
        """Cap on each row's step [s]: ``factor`` over its fastest attitude rate (inf if none).

        Explicit RK4 resolves an oscillation of frequency w to ~(h w)^4 / 120 per step in
        phase and is stable to h w ~ 2.8; the pitch frequency grows with dynamic pressure (10-20
        rad/s for Calisto near burnout), so a fixed coast step of 0.4 s would be unstable.
        """
        with np.errstate(divide="ignore"):
            return np.where(extras["rate"] > 0, factor / extras["rate"], np.inf)
