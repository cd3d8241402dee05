"""The loop of the vectorised flight engine: all rockets step together from the rail to the ground.

State is struct-of-arrays: ``y`` has shape (6, M) (east, north, up [m]; their rates [m/s]) in
the pad's East-North-Up frame, and every rocket row has its own clock ``t``, phase, step size and
parameters. One explicit Runge-Kutta step (a Butcher tableau, data) serves every phase; phases and
parachutes select forces through per-row arrays, not copies of the loop.

A flight is two integrations with the same machinery:

1. **ascent** of N rockets: on the rail (1-DoF along it, never sliding back), then powered and
   coasting point-mass flight with thrust along the air-relative velocity, until apogee;
2. **descent** of every rocket that reached apogee, once per scenario (``main``, ``drogue``,
   ``ballistic``), from its apogee state: parachutes open at their triggers, the ground ends it.

Events are located inside the step, never rounded to a step end:

- *time events* (thrust-curve knots, burnout, parachute openings, end of inflation) are known in
  advance: the step is shortened to end on them exactly;
- *state events* (rail exit, apogee, deployment altitude, landing) are sign changes of a function
  linear in the state. When one occurs in a step, its instant is found on the cubic Hermite
  interpolant of the step and the step is taken again, from its start, to that instant.

Rows that finished leave the working arrays when fewer than half are still flying, so the cost
follows the rockets in the air. One rocket's trouble is its ``status`` (``no_liftoff``,
``nonfinite``, ``max_time``), never an exception.

Sources: point-mass equations of motion with zero angle of attack as in the seed thesis (Ucar
2020, ch. 3) and RocketPy's 3-DoF mode; Coriolis in a local ENU frame; classical RK4 (Butcher,
*Numerical Methods for ODEs*, 2008, table 232); Hermite event location as in scipy's dense
output (Hairer, Norsett & Wanner, *Solving ODEs I*, II.6).
"""

from __future__ import annotations

from dataclasses import dataclass

import numpy as np

from dispersion.flight.events import (
    event_functions,
    event_rates,
    hermite_root,
    time_events,
    trigger_keys,
)
from dispersion.flight.forces import AttitudeForces, PointMassForces
from dispersion.flight.state import (
    BOOST,
    COAST,
    DESCENT,
    DONE,
    INVALID_INPUT,
    MAX_TIME,
    NO_LIFTOFF,
    NONFINITE,
    NOT_FLOWN,
    NOT_RELEASED,
    OK,
    RAIL,
    SCENARIOS,
    STATUS_NAMES,
    TERMINAL,
    Rows,
)
from dispersion.flight.stepper import DEFAULT_SCHEDULE, StepSchedule, rk_step
from dispersion.flight.terminal import TerminalDescent
from dispersion.flight.vehicle import Environment, Vehicle, full_parameters
from dispersion.geo import enu_to_geodetic
from dispersion.sampling import physically_valid

# ---------------------------------------------------------------------------------------------
# The engine


@dataclass
class FlightResult:
    """Per-rocket outputs (SPEC 3.4 names) and status, and optional trajectories."""

    columns: dict[str, np.ndarray]
    status: np.ndarray  # int8 codes into STATUS_NAMES: the ascent's
    trajectories: dict | None = None
    steps: int = 0  # rocket-steps taken (for throughput figures)
    #: per scenario name, int8 codes of that descent (see state.STATUS_NAMES)
    landing_status: dict[str, np.ndarray] | None = None
    cells: int = 0  # rocket-cells of the settled canopy descent's height quadrature

    def status_names(self, scenario: str | None = None) -> np.ndarray:
        """Status names of the ascent, or of one scenario's descent."""
        codes = self.status if scenario is None else self.landing_status[scenario]
        return np.asarray(STATUS_NAMES, dtype=object)[codes]

    def rows(self, lo: int, hi: int) -> "FlightResult":
        """The rockets lo .. hi - 1 of a batch (no trajectories): the outputs those rockets
        have in any batch. ``steps`` and ``cells`` are the batch's shared in proportion to the
        rockets (the batch does not count them per rocket)."""
        n = max(self.status.size, 1)
        share = (hi - lo) / n
        return FlightResult({k: v[lo:hi] for k, v in self.columns.items()}, self.status[lo:hi],
                            None, round(self.steps * share),
                            None if self.landing_status is None else
                            {s: v[lo:hi] for s, v in self.landing_status.items()},
                            round(self.cells * share))


#: what each scenario's landing records (``landing_<scenario>_<quantity>``)
LANDING_QUANTITIES = ("time_s", "east_m", "north_m", "lat_deg", "lon_deg", "speed_mps")

OUTPUT_COLUMNS = (
    "rail_exit_time_s", "rail_exit_speed_mps", "burnout_time_s", "burnout_altitude_m",
    "max_speed_mps", "max_mach", "max_accel_mps2", "max_q_pa", "apogee_time_s",
    "apogee_altitude_m", "apogee_east_m", "apogee_north_m",
    "rail_exit_stability_cal", "min_stability_cal", "max_angle_of_attack_deg",
    "burnout_roll_rate_rad_s", "max_roll_rate_rad_s",
    "main_deploy_time_s", "main_deploy_east_m", "main_deploy_north_m",
) + tuple(f"landing_{s}_{q}" for s in SCENARIOS for q in LANDING_QUANTITIES)


def output_columns(vehicle) -> tuple[str, ...]:
    """The outputs of a flight of this vehicle: :data:`OUTPUT_COLUMNS`, and for each separated
    body (issue 20) its landing (as a scenario's) and its release's time and height."""
    out = OUTPUT_COLUMNS
    for b in vehicle.bodies:
        out += tuple(f"landing_{b.name}_{q}" for q in LANDING_QUANTITIES)
        out += (f"release_{b.name}_time_s", f"release_{b.name}_altitude_m")
    return out


def output_unit(name: str) -> str:
    """The unit of an output column, from its name."""
    return "1" if name == "max_mach" else "rad/s" if name.endswith("_rad_s") else \
        name.rsplit("_", 1)[1]


OUTPUT_UNITS = {name: output_unit(name) for name in OUTPUT_COLUMNS}

#: the angle of attack counts where the dynamic pressure is at least this fraction of the
#: rocket's largest (near apogee the air speed is a few m/s and the angle means nothing)
AOA_Q_FRACTION = 0.1


class Flight:
    """Flies many perturbed copies of one vehicle in one environment.

    Parameters
    ----------
    vehicle, env : Vehicle, Environment
    params : dict of name -> array_like, shape (N,) or scalar
        Per-rocket values by uncertainty name (SPEC 3.2, 3.3); missing names are nominal.
    turbulence : (east, north) arrays of shape (N, K) on ``env.turbulence_grid()``, optional
    member : array_like of int, shape (N,), optional
        Each rocket's weather member, an index into ``env.members``: the rocket flies that
        member's wind and air (:meth:`Environment.member_tables`). None: ``env``'s own profile.
    schedule : StepSchedule
    record : bool
        Keep every step's state of every row (for one nominal flight; costly for many).
    """

    def __init__(self, vehicle: Vehicle, env: Environment, params=None, turbulence=None,
                 schedule: StepSchedule = DEFAULT_SCHEDULE, record: bool = False, n=None,
                 member=None):
        params = dict(params or {})
        if n is None:
            n = max([np.size(v) for v in params.values()] + [1])
        self.vehicle, self.env, self.schedule, self.n = vehicle, env, schedule, n
        self.p = full_parameters(vehicle, env, params, n)
        self.given = tuple(params)
        self.turbulence = turbulence
        self.member = None if member is None else _member_indices(member, env, n)
        members = self.member is not None
        self.attitude = vehicle.attitude == "dynamic"
        model = AttitudeForces if self.attitude else PointMassForces
        self.forces = model(vehicle, env, turbulence, n, members)
        # what the attitude model's rows become once every one hangs under a canopy
        self._point_mass = (PointMassForces(vehicle, env, turbulence, n, members)
                            if self.attitude else None)
        # the rocket is free when its upper rail button clears the rail's top (SPEC 2)
        self.rail_travel = env.rail_length_m - vehicle.rail_button_m
        self.record = record
        self.tracks: list = []
        m = vehicle.motor
        self._knots = np.asarray(m.time_s, float)
        self.steps = 0
        self.cells = 0
        self._descent = False
        # the settled canopy descent, integrated in height (terminal.py), and the rows the
        # time-stepping loop handed to it
        self.terminal = None  # built at the first descent, up to the highest apogee
        self._stash: list[Rows] = []
        self._aoa: list = []  # angle-of-attack candidates (see _aoa_candidates)
        # each rocket's last sample of (q, angle of attack), see _aoa_candidates
        self._aoa_last = np.full((2, n), np.nan)
        self.rolling = self.attitude and vehicle.roll is not None
        # Separated bodies (issue 20): scenario s >= len(SCENARIOS) is body s - len(SCENARIOS).
        # A body leaves on the ascent, or after apogee on the rocket's first scenario's descent
        # (main, drogue open, when it has chutes); its rows are flown after the rocket's.
        self.bodies = vehicle.bodies
        self.names = SCENARIOS + tuple(b.name for b in self.bodies)
        self._source = SCENARIOS.index(vehicle.scenarios[0])
        self._spawned: list[Rows] = []


    def _deriv(self, t, y, rows, extras=False):
        return self.forces(t, y, rows, self._descent, extras)

    def _step(self, t, y, h, rows, k1=None):
        return rk_step(lambda tt, yy: self.forces(tt, yy, rows, self._descent), t, y, h,
                       self.schedule.method, k1)

    def _step_sizes(self, rows: Rows, extras):
        s = self.schedule
        ph = rows.a["phase"]
        h = np.where(ph == RAIL, s.rail_s, np.where(ph == BOOST, s.boost_s, np.where(
            ph == COAST, s.coast_s, s.freefall_s)))
        desc = ph == DESCENT
        if self._descent:
            a = rows.a
            chute = desc & (a["c_to"] > 0)
            # extras["k"] is k |v_air|, the drag relaxation rate [1/s]; while a canopy inflates
            # it grows within the step, so take it at the largest area the step could reach.
            with np.errstate(divide="ignore", invalid="ignore"):
                growth = np.maximum(a["c_to"] / self.forces.canopy_area(a["t"], a), 1.0)
                cap = s.stiffness / (extras["k"] * growth)
            # a body falling free has its free-fall drag area as canopy 1, but is no canopy
            # at terminal speed: the free-fall step, not the canopy's
            tumbling = (a["scenario"] >= len(SCENARIOS)) & (a["t"] < a["open2"])
            h = np.where(chute, np.minimum(np.where(tumbling, s.freefall_s, s.chute_s), cap), h)
        cap = self.forces.max_step(rows, extras, s.pitch)
        if cap is not None:
            if s.settled_pitch > s.pitch:  # coasting or falling with a settled attitude
                settled = self._settled_attitude(rows, extras)
                cap = np.where(settled, cap * (s.settled_pitch / s.pitch), cap)
            h = np.minimum(h, cap)
        return h

    def _settled_attitude(self, rows, ex):
        """Rows whose attitude has settled along the air-relative velocity [bool (M,)].

        The body axis then follows the velocity with a trim angle of about (damping / w^2)
        times the path's turn rate, w the pitch frequency, and nothing oscillates: the step
        can exceed 1 / w, as long as RK4 stays stable. Asked of each row's own state at the
        step's start (a rocket flies the same alone or in a batch), every step anew: motor out,
        angle of attack, residual body rate over w (the oscillation's amplitude) and the turn
        rate g / |v_air| over w all below ``settled_deg``.
        """
        a, tol_deg = rows.a, self.schedule.settled_deg
        tol = np.radians(tol_deg)
        rate, vair = ex["rate"], ex["vair"]
        w = np.sqrt(np.sum(rows.y[9:12] ** 2, axis=0))
        g = self.forces.gravity_poly[2]
        return ((rate > 0) & (a["t"] >= a["t_burn"]) & (ex["alpha"] < tol_deg)
                & (w < tol * rate) & (g < tol * rate * vair))

    def _integrate(self, rows: Rows, on_event):
        """Step every row until each is DONE; ``on_event(kind, rows, sub)`` acts on events."""
        max_time = self.schedule.max_time_s
        while len(rows):
            a = rows.a
            active = a["phase"] < DONE
            n_active = int(active.sum())
            if n_active == 0:
                break
            if n_active < 0.5 * len(rows):
                if self.record:  # keep the last state of the rows about to leave
                    self._track(rows.take(np.flatnonzero(~active)), None, final=True)
                rows.compact(active)
                a = rows.a
                active = np.ones(len(rows), bool)
            t, y = a["t"], rows.y
            if self._descent:
                a["c_from"], a["c_to"], a["c_t0"], a["c_rate"] = self.forces.canopy(a)
                if rows.y.shape[0] > 6 and np.all(self.forces.canopy_area(t, a)[active] > 0):
                    # Every row flying hangs under a canopy, whose area only grows: the
                    # attitude is frozen for good, so the rows go on as point masses (the same
                    # arithmetic the attitude model's all-canopy path does, on half the state).
                    rows.y = np.ascontiguousarray(rows.y[:6])
                    y = rows.y
                    self.forces = self._point_mass
            k1, ex = self._deriv(t, y, rows, extras=True)
            self._track(rows, ex)
            self._maxima(rows, ex, active)
            if self._descent and self.schedule.terminal:
                settled = self._settled(rows, k1, active)
                if settled.any():  # the height quadrature takes them from here
                    self._stash.append(rows.take(np.flatnonzero(settled)))
                    a["phase"] = np.where(settled, TERMINAL, a["phase"])
                    active &= ~settled
                    n_active = int(active.sum())
                    if n_active == 0:
                        continue
            h = self._step_sizes(rows, ex)
            nxt = time_events(rows, self._knots, len(self.bodies))
            clipped = t + h >= nxt
            h = np.where(clipped, nxt - t, h)
            # every flying row advances: a zero step (a time event rounded onto the row's own
            # clock) would otherwise repeat forever
            h = np.where(active, np.maximum(h, 1e-9), 0.0)
            y1 = self._step(t, y, h, rows, k1)
            t1 = np.where(clipped & active, nxt, t + h)
            self.steps += n_active

            # state events inside the step
            nb = len(self.bodies)
            g0 = event_functions(rows, y, self.rail_travel, nb)
            g1 = event_functions(rows, y1, self.rail_travel, nb)
            crossed = (g0 > 0) & (g1 <= 0) & active
            hit = crossed.any(axis=0)
            fired = np.zeros_like(crossed)  # (events, rows): what happens at the step's end
            if hit.any():
                idx = np.flatnonzero(hit)
                sub = rows.take(idx)
                ts, hs = t[idx], h[idx]
                dy1 = self._deriv(t1[idx], y1[:, idx], sub)
                d0 = event_rates(sub, k1[:, idx], nb)
                d1 = event_rates(sub, dy1, nb)
                theta = np.where(crossed[:, idx],
                                 hermite_root(g0[:, idx], d0, g1[:, idx], d1, hs), np.inf)
                first = np.argmin(theta, axis=0)
                th = theta[first, np.arange(idx.size)]
                hs2 = hs * th
                y1[:, idx] = self._step(ts, y[:, idx], hs2, sub, k1[:, idx])
                t1[idx] = ts + hs2
                # every event at that instant fires, not only the first found: a release
                # altitude that is also a deployment altitude, two bodies at one height
                fired[:, idx] = theta <= th * (1.0 + 1e-9) + 1e-12

            bad = active & ~np.all(np.isfinite(y1), axis=0)
            if bad.any():
                y1[:, bad] = y[:, bad]
                t1[bad] = t[bad]
                self._finish(rows, bad, NONFINITE)
            self.forces.project(y1)
            rows.y = y1
            a["t"] = t1
            for code in range(g0.shape[0]):
                sel = fired[code] & ~bad
                if sel.any():
                    on_event(code, rows, sel)
            if hit.any():  # a trigger met at the same instant but not crossed (g ~ 0 at the
                # step's end, so it never would be): fired now too
                g_end = event_functions(rows, rows.y, self.rail_travel, nb)[3:]
                missed = np.isfinite(g_end) & (g_end <= 0) & (
                    active & ~bad & (a["phase"] == DESCENT))
                for i in np.flatnonzero(missed.any(axis=1)):
                    on_event(3 + i, rows, missed[i])
            # time-triggered actions (burnout, openings) happen at the step's end, after the
            # state events, so that an opening with no delay is seen at its trigger instant
            on_event("time", rows, active & ~bad)
            late = (a["phase"] < DONE) & (a["t"] > max_time)
            if late.any():
                self._finish(rows, late, MAX_TIME)
        if self.record:
            self._track(rows, None, final=True)

    def _settled(self, rows, k1, active):
        """Descent rows ready for the height quadrature: under a fully open canopy, with no
        timed opening still to come and the motor out, and settled near terminal speed (the
        acceleration ``k1[3:6]`` below the schedule's fractions of g)."""
        a, s = rows.a, self.schedule
        t = a["t"]
        full = (a["c_to"] > 0) & ((a["c_rate"] == 0) | ((t - a["c_t0"]) * a["c_rate"] >= 1.0))
        ready = active & (a["phase"] == DESCENT) & full & (t >= a["t_burn"])
        for k in (1, 2):
            o = a[f"open{k}"]
            ready &= (o <= t) | np.isinf(o)
        for j in range(len(self.bodies)):  # a release still to come happens in time
            ready &= np.isinf(a[f"rel{j}"])
        g = 9.80665
        ready &= np.abs(k1[5]) < s.settle_vertical * g
        ready &= np.hypot(k1[3], k1[4]) < s.settle_horizontal * g
        return ready

    def _descend(self, rows: Rows):
        """A descent: the time-stepping loop, and the height quadrature for the rows it hands
        over, which come back to the loop at a deployment altitude, until every row is done."""
        while len(rows):
            self._integrate(rows, self._on_descent_event)
            if not self._stash:
                return
            settled = Rows.concatenate(self._stash, 6)  # the attitude is frozen under a canopy
            self._stash = []
            # built once up to the highest apogee (a body released on the ascent may rise a
            # little above its rocket's: then again, taller)
            top = float(np.nanmax(np.append(self.out["apogee_altitude_m"], settled.y[2])))
            if self.terminal is None or top > self._terminal_top:
                self._terminal_top = top
                self.terminal = TerminalDescent(
                    self._point_mass or self.forces, self.env, self.schedule.cell_m, top)
            if self._point_mass is not None:
                self.forces = self._point_mass
            rows = self._terminal_phase(settled)

    def _terminal_phase(self, rows: Rows) -> Rows:
        """Integrate settled canopy rows in height to the ground or their next deployment
        altitude. Landings are recorded; the rows that reached a deployment altitude are
        returned, their opening scheduled, for the time-stepping loop."""
        term, max_time = self.terminal, self.schedule.max_time_s
        a = rows.a
        a["delta"] = term.start(rows.y, a)
        triggers = trigger_keys(len(self.bodies))
        stop = 0.0
        for key in triggers:  # (NaN, no trigger, is ignored)
            stop = np.fmax(stop, a[key])
        a["stop"] = stop
        back = []
        while len(rows):
            a = rows.a
            live = a["phase"] == DESCENT
            n_live = int(live.sum())
            if n_live == 0:
                break
            if n_live < 0.5 * len(rows):
                rows.compact(live)
                a = rows.a
                live = np.ones(len(rows), bool)
            t1, y1, d1, ended = term.cell(a["t"], rows.y, a["delta"], a["stop"], a)
            self.cells += n_live
            bad = live & ~np.all(np.isfinite(y1), axis=0)
            if bad.any():
                self._finish(rows, bad, NONFINITE)
            ok = live & ~bad
            rows.y = np.where(ok, y1, rows.y)
            a["t"] = np.where(ok, t1, a["t"])
            a["delta"] = np.where(ok, d1, a["delta"])
            ended &= ok
            landed = ended & (a["stop"] <= 0.0)
            if landed.any():
                self._on_descent_event(2, rows, landed)
            deployed = ended & ~landed
            if deployed.any():
                for i, key in enumerate(triggers):
                    at = deployed & (a[key] == a["stop"])
                    if at.any():
                        self._on_descent_event(3 + i, rows, at)
                self._on_descent_event("time", rows, deployed)
            if self.record:  # after the openings, so a canopy opening at once labels its instant
                self._track(rows.take(np.flatnonzero(ok)), None, final=True)
            if deployed.any():
                back.append(rows.take(np.flatnonzero(deployed)))
                a["phase"] = np.where(deployed, DONE, a["phase"])
            late = (a["phase"] == DESCENT) & (a["t"] > max_time)
            if late.any():
                self._finish(rows, late, MAX_TIME)
        if not back:
            return Rows({}, np.zeros((6, 0)))
        out = Rows.concatenate(back, 6)
        for key in ("delta", "stop"):
            del out.a[key]
        return out

    def _finish(self, rows, sel, status):
        """Ends the selected rows with a failure code: the rocket's in the ascent, only that
        scenario's in a descent (one scenario's failure never removes another's landing)."""
        rows.a["phase"] = np.where(sel, DONE, rows.a["phase"])
        rid = rows.a["rocket"][sel]
        if self._descent:
            codes = self.landing_status
            idx = (rows.a["scenario"][sel], rid)
            codes[idx] = np.where(codes[idx] == OK, status, codes[idx])
        else:
            self.status[rid] = np.where(self.status[rid] == OK, status, self.status[rid])

    # -- bookkeeping ------------------------------------------------------------------------

    def _maxima(self, rows, ex, active):
        asc = active & (rows.a["phase"] != DESCENT)
        if not asc.any():
            return
        rid = rows.a["rocket"][asc]
        speed = np.sqrt(np.sum(rows.y[3:6, asc] ** 2, axis=0))
        for name, value in (("max_speed_mps", speed), ("max_mach", ex["mach"][asc]),
                            ("max_accel_mps2", ex["accel"][asc]), ("max_q_pa", ex["q"][asc])):
            col = self.out[name]
            col[rid] = np.fmax(col[rid], value)
        if self.attitude:  # over the powered and coasting flight, not on the rail
            free = asc & (rows.a["phase"] != RAIL)
            if free.any():
                r = rows.a["rocket"][free]
                col = self.out["min_stability_cal"]
                col[r] = np.fmin(col[r], ex["margin"][free])
                if "roll" in ex:
                    col = self.out["max_roll_rate_rad_s"]
                    col[r] = np.fmax(col[r], np.abs(ex["roll"][free]))
                self._aoa_candidates(r, ex["q"][free], ex["alpha"][free])

    def _aoa_candidates(self, rocket, q, alpha):
        """Keeps the (rocket, q, angle of attack) of steps that may count towards
        ``max_angle_of_attack_deg``, with the rocket's sample before (q, angle): those with q
        at least AOA_Q_FRACTION of the rocket's largest q so far (the final largest can only be
        larger, so nothing else can count); :meth:`_max_angle_of_attack` applies the final
        threshold. Pruned as q grows, so few are held at any time."""
        before = self._aoa_last[:, rocket]
        self._aoa_last[0, rocket], self._aoa_last[1, rocket] = q, alpha
        low = AOA_Q_FRACTION * self.out["max_q_pa"][rocket]
        keep = (q >= low) | (before[0] >= low)  # (a step across the threshold, either way)
        if keep.any():
            self._aoa.append((rocket[keep], q[keep], alpha[keep], before[0, keep],
                              before[1, keep]))
        if len(self._aoa) >= 64:
            self._aoa = [self._prune_aoa()]

    def _prune_aoa(self):
        r, q, alpha, q0, alpha0 = (np.concatenate([c[i] for c in self._aoa]) for i in range(5))
        low = AOA_Q_FRACTION * self.out["max_q_pa"][r]
        keep = (q >= low) | (q0 >= low)
        return r[keep], q[keep], alpha[keep], q0[keep], alpha0[keep]

    def _max_angle_of_attack(self):
        """The largest angle of attack of each rocket where q >= AOA_Q_FRACTION max q [deg]
        (0 for a rocket that never left the rail).

        The largest is often where q first reaches that fraction, early in the burn, the
        angle still falling from the rail exit's (or where q falls below it again, towards
        apogee): there the angle is interpolated linearly in q between the samples either side
        of the threshold, not taken at the first sample past it (which a longer step puts
        later, at a smaller angle: Calisto's largest angle came out up to a third low at the
        0.1 s powered step against a quarter of it)."""
        col = self.out["max_angle_of_attack_deg"]
        if self._aoa:
            r, q, alpha, q0, alpha0 = self._prune_aoa()
            low = AOA_Q_FRACTION * self.out["max_q_pa"][r]
            inside = q >= low
            np.maximum.at(col, r[inside], alpha[inside])
            across = inside != (q0 >= low)  # (NaN, no sample before: not across)
            across &= np.isfinite(q0)
            if across.any():
                f = (low[across] - q0[across]) / (q[across] - q0[across])
                np.maximum.at(col, r[across],
                              alpha0[across] + f * (alpha[across] - alpha0[across]))
        self._aoa = []

    def _track(self, rows, ex, final=False):
        """Keep the state of every row still flying (``final``: of every row, as it ended)."""
        if not self.record:
            return
        a = rows.a
        if final:
            live = np.ones(len(rows), bool)
            if self._descent and "c_from" not in a:  # rows that ended before any step
                a["c_from"], a["c_to"], a["c_t0"], a["c_rate"] = self.forces.canopy(a)
            ex = self._deriv(a["t"], rows.y, rows, extras=True)[1] if len(rows) else None
        else:
            live = a["phase"] < DONE
        if not live.any():
            return
        ph = a["phase"]
        if self._descent:
            stage = np.where(a["t"] >= a["open2"], 2, np.where(a["t"] >= a["open1"], 1, 0))
            label = np.where(ph == DONE, 6, 3 + stage)
        else:
            label = np.where(ph == DONE, np.where(np.isfinite(
                self.out["apogee_time_s"][a["rocket"]]), 7, 8), ph)
        self.tracks.append({"row": a["row"][live], "t": a["t"][live], "y": rows.y[:6, live],
                            "label": label[live],
                            **{k: ex[k][live] for k in ("mach", "accel", "mass", "thrust",
                                                        "drag")}})

    # -- ascent and descent -------------------------------------------------------------------

    def _ascent_rows(self):
        n, p = self.n, self.p
        el = np.radians(p["rail_elevation_deg"])
        az = np.radians(p["rail_azimuth_deg"])
        off = np.radians(p["wind_from_offset_deg"])
        t_burn = self.vehicle.motor.burn_time_s * p["burn_time_scale"]
        t0 = self._liftoff_times(np.sin(el))
        arrays = {
            "t": np.where(np.isfinite(t0), t0, t_burn), "phase": np.full(n, RAIL),
            # an ascent shares its id with its rocket's first scenario's descent, so that the
            # trajectory of that id is one whole flight
            "row": SCENARIOS.index(self.vehicle.scenarios[0]) * n + np.arange(n),
            "rocket": np.arange(n),
            "rail_e": np.cos(el) * np.sin(az), "rail_n": np.cos(el) * np.cos(az),
            "rail_u": np.sin(el), "wind_cos": np.cos(off), "wind_sin": np.sin(off),
            "t_burn": t_burn,
        }
        if self.member is not None:
            arrays["member"] = self.member.copy()
        for k in (1, 2):
            arrays.update({f"open{k}": np.full(n, np.inf), f"cds{k}": np.zeros(n),
                           f"infl{k}": np.zeros(n), f"trig{k}": np.full(n, np.nan),
                           f"delay{k}": np.zeros(n)})
        for name in ("thrust_scale", "burn_time_scale", "cd_scale", "dry_mass_kg",
                     "wind_speed_scale"):
            arrays[name] = p[name].copy()
        y = np.zeros((self.forces.size, n))
        if self.attitude:  # the body axis starts along the rail, at rest
            y[6], y[7], y[8] = arrays["rail_e"], arrays["rail_n"], arrays["rail_u"]
        if self.rolling:  # the rail buttons' side: the rail's underside (AttitudeForces._rolling)
            arrays.update(self._asymmetry_arrays(np.arange(n)))
            y[13], y[14], y[15] = np.sin(el) * np.sin(az), np.sin(el) * np.cos(az), -np.cos(el)

        def release_time(j, body):
            """A release known at liftoff (a time after it, burnout) plus the body's delay;
            the others come at apogee and after (:meth:`_descent_rows`)."""
            start = {"time": t0 + (body.release_time_s or 0.0), "burnout": t_burn}.get(
                body.release)
            return np.inf if start is None else start + self.p[body.parameter("delay_s")]

        arrays.update(self._release_arrays(np.arange(n), release_time))
        return Rows(arrays, y)

    def _release_arrays(self, idx, release_time, trigger=None):
        """Per-row arrays of the bodies' releases: each body j's mass ``rmass{j}`` [kg] and
        delay ``rdelay{j}`` [s], its pending release time ``rel{j}`` [s] (inf: none pending:
        released, or never), and the height it is released at while descending ``rtrig{j}``
        (NaN: none). ``release_time(j, body)`` and ``trigger(j, body)`` give the last two."""
        out, m = {}, idx.size
        for j, b in enumerate(self.bodies):
            out[f"rmass{j}"] = self.p[b.parameter("mass_kg")][idx]
            out[f"rdelay{j}"] = self.p[b.parameter("delay_s")][idx]
            out[f"rel{j}"] = np.asarray(release_time(j, b), float) + np.zeros(m)
            out[f"rtrig{j}"] = (np.full(m, np.nan) if trigger is None
                                else np.asarray(trigger(j, b), float) + np.zeros(m))
        return out

    def _liftoff_times(self, sin_elevation):
        """First instant thrust exceeds the weight's component along the rail [s] (inf: never).

        Before it the rocket rests on the rail and nothing needs integrating; starting each
        rocket there puts the one kink the rail clamp would cause exactly on a step boundary.
        Found on the thrust-curve knots, then by the secant method inside the first segment
        where the excess changes sign (thrust is linear there, mass nearly so).
        """
        m, p = self.vehicle.motor, self.p
        g0 = self.env.table[3, 0]
        ts, bs, dry = p["thrust_scale"], p["burn_time_scale"], p["dry_mass_kg"]

        def excess(t, ts=ts, bs=bs, dry=dry, sin_el=sin_elevation):
            """Thrust minus the weight along the rail [N]; t of shape (n,) or (n, K)."""
            return m.thrust(t, ts, bs) - (dry + m.propellant_mass(t, ts, bs)) * g0 * sin_el

        column = {"ts": ts[:, None], "bs": bs[:, None], "dry": dry[:, None],
                  "sin_el": sin_elevation[:, None]}
        knots = self._knots[None, :] * bs[:, None]  # (n, K)
        f = excess(knots, **column)
        above = f > 0
        first = np.argmax(above, axis=1)
        never = ~above.any(axis=1)
        rows = np.arange(self.n)
        k = np.maximum(first, 1)
        lo, hi = knots[rows, k - 1], knots[rows, k]
        flo, fhi = f[rows, k - 1], f[rows, k]
        mid = lo
        for _ in range(4):  # regula falsi; thrust is linear here, so it converges at once
            with np.errstate(invalid="ignore", divide="ignore"):
                mid = np.clip(lo - flo * (hi - lo) / (fhi - flo), lo, hi)
            fm = excess(mid)
            left = fm > 0
            hi, fhi = np.where(left, mid, hi), np.where(left, fm, fhi)
            lo, flo = np.where(left, lo, mid), np.where(left, flo, fm)
        t_lift = np.where(first == 0, knots[:, 0], mid)
        return np.where(never, np.inf, t_lift)

    def _on_ascent_event(self, kind, rows, sel):
        a, out = rows.a, self.out
        rid = a["rocket"][sel]
        if kind == "time":
            self._release(rows, sel)
            burnt = sel & (a["t"] >= a["t_burn"]) & np.isnan(out["burnout_time_s"][a["rocket"]])
            if burnt.any():
                r = a["rocket"][burnt]
                out["burnout_time_s"][r] = a["t"][burnt]
                out["burnout_altitude_m"][r] = rows.y[2, burnt]
                self._burnout_roll(rows, burnt)
                a["phase"] = np.where(burnt & (a["phase"] == BOOST), COAST, a["phase"])
            # still on the rail, motor out and not moving: it never left
            speed = (rows.y[3] * a["rail_e"] + rows.y[4] * a["rail_n"] + rows.y[5] * a["rail_u"])
            stuck = sel & (a["phase"] == RAIL) & (a["t"] >= a["t_burn"]) & (speed <= 0)
            if stuck.any():
                self._finish(rows, stuck, NO_LIFTOFF)
        elif kind == 0:  # rail exit
            out["rail_exit_time_s"][rid] = a["t"][sel]
            out["rail_exit_speed_mps"][rid] = np.sqrt(np.sum(rows.y[3:6, sel] ** 2, axis=0))
            if self.attitude:
                sub = rows.take(np.flatnonzero(sel))
                out["rail_exit_stability_cal"][rid] = self._deriv(sub.a["t"], sub.y, sub,
                                                                  extras=True)[1]["margin"]
            a["phase"] = np.where(sel, np.where(a["t"] < a["t_burn"], BOOST, COAST), a["phase"])
        elif kind == 1:  # apogee
            out["apogee_time_s"][rid] = a["t"][sel]
            out["apogee_altitude_m"][rid] = rows.y[2, sel]
            out["apogee_east_m"][rid] = rows.y[0, sel]
            out["apogee_north_m"][rid] = rows.y[1, sel]
            self.apogee_state[:, rid] = rows.y[:, sel]
            # the rocket flies on as it was at apogee: its mass, the releases still to come
            self.apogee_dry[rid] = a["dry_mass_kg"][sel]
            for j in range(len(self.bodies)):
                self.apogee_rel[j, rid] = a[f"rel{j}"][sel]
            a["phase"] = np.where(sel, DONE, a["phase"])

    def _release(self, rows, sel):
        """The bodies whose release time the selected rows reached leave them: each such row
        flies on lighter by the body's mass (a point mass at the dry CG: the CG and the
        inertias stay), and the rows that carry the body (the ascent's, or after apogee the
        source scenario's) each start one row of the body's descent (:meth:`_body_rows`)."""
        a = rows.a
        # a rocket still on the rail with its motor out never left: it releases nothing
        sel = sel & ~((a["phase"] == RAIL) & (a["t"] >= a["t_burn"]))
        for j, body in enumerate(self.bodies):
            due = sel & (a["t"] >= a[f"rel{j}"])
            if not due.any():
                continue
            a["dry_mass_kg"] = np.where(due, a["dry_mass_kg"] - a[f"rmass{j}"], a["dry_mass_kg"])
            a[f"rel{j}"] = np.where(due, np.inf, a[f"rel{j}"])
            if self._descent:
                due &= a["scenario"] == self._source
            idx = np.flatnonzero(due)
            if idx.size:
                r = a["rocket"][idx]
                self.out[f"release_{body.name}_time_s"][r] = a["t"][idx]
                self.out[f"release_{body.name}_altitude_m"][r] = rows.y[2, idx]
                self.landing_status[len(SCENARIOS) + j, r] = OK
                self._spawned.append(self._body_rows(rows, idx, j))

    def _body_rows(self, rows, idx, j) -> Rows:
        """Body j's descent from the rows ``idx`` at their release: a point mass with the
        rocket's position and velocity, wind draw and weather member, under its free-fall drag
        area at once (canopy 1) and its parachute (canopy 2) descending through its deployment
        altitude, or at release (inflating from the free-fall area) without one or below it."""
        body, p, src = self.bodies[j], self.p, rows.a
        m, s_index = idx.size, len(SCENARIOS) + j
        r, t = src["rocket"][idx], src["t"][idx]
        y = np.ascontiguousarray(rows.y[:6, idx])
        arr = {"t": t.copy(), "phase": np.full(m, DESCENT), "row": s_index * self.n + r,
               "rocket": r.copy(), "scenario": np.full(m, s_index),
               "t_burn": np.full(m, -np.inf),  # no motor: never powered
               "main_slot": np.zeros(m, int),
               "dry_mass_kg": p[body.parameter("mass_kg")][r]}
        for key in ("rail_e", "rail_n", "rail_u", "wind_cos", "wind_sin", "thrust_scale",
                    "burn_time_scale", "cd_scale", "wind_speed_scale") + (
                        ("member",) if self.member is not None else ()):
            arr[key] = src[key][idx]
        zero, none = np.zeros(m), np.full(m, np.nan)
        arr.update(open1=t.copy(), cds1=p[body.parameter("free_cds_m2")][r], infl1=zero,
                   trig1=none, delay1=zero)
        if body.cds_m2 is None:
            arr.update(open2=np.full(m, np.inf), cds2=zero, infl2=zero, trig2=none,
                       delay2=zero)
        else:
            h = p[body.parameter("deploy_altitude_m")][r]  # NaN: opens at release
            later = y[2] > h
            arr.update(open2=np.where(later, np.inf, t), cds2=p[body.parameter("cds_m2")][r],
                       infl2=np.full(m, body.inflation_time_s), trig2=np.where(later, h, np.nan),
                       delay2=zero)
        arr.update(self._release_arrays(r, lambda k, b: np.inf))
        return Rows(arr, y)

    def _burnout_roll(self, rows, burnt):
        """Records the roll rate at burnout (0 without roll; NaN stays without attitude)."""
        if self.attitude:
            self.out["burnout_roll_rate_rad_s"][rows.a["rocket"][burnt]] = (
                rows.y[12, burnt] if rows.y.shape[0] > 12 else 0.0)

    def _asymmetry_arrays(self, idx):
        """Per-row sizes of the asymmetries in the body frame, for AttitudeForces._rolling: the thrust
        line's tilt (sin delta cos psi, sin delta sin psi, cos delta), the thrust point's and
        the CG's offsets across the axis [m], one fin's misalignment [rad] and direction, the
        cant [rad] and its cosine, and the constant parts of the thrust's moment [m]."""
        p = self.p

        def across(size, azimuth):
            psi = np.radians(p[azimuth][idx])
            return size * np.cos(psi), size * np.sin(psi)

        tilt = np.radians(p["thrust_misalignment_deg"][idx])
        out = {"mis_c": np.cos(tilt)}
        out["mis_x"], out["mis_y"] = across(np.sin(tilt), "thrust_misalignment_azimuth_deg")
        out["off_x"], out["off_y"] = across(p["thrust_offset_m"][idx], "thrust_offset_azimuth_deg")
        out["cg_x"], out["cg_y"] = across(p["cg_offset_m"][idx], "cg_offset_azimuth_deg")
        out["fm_x"], out["fm_y"] = across(1.0, "fin_misalignment_azimuth_deg")
        out["fin_mis"] = np.radians(p["fin_misalignment_deg"][idx])
        out["cant"] = np.radians(p["fin_cant_deg"][idx])
        out["cos_cant"] = np.cos(out["cant"])
        # the thrust's moment about the CG in the body frame (r, s, b), per newton of thrust:
        # (px, py, -lever) x (mis_x, mis_y, mis_c), px, py the thrust point's offset from the
        # CG; its parts that do not change with the CG's travel along the axis
        px, py = out["off_x"] - out["cg_x"], out["off_y"] - out["cg_y"]
        out["tq_r"], out["tq_s"] = py * out["mis_c"], -px * out["mis_c"]
        out["tq_b"] = px * out["mis_y"] - py * out["mis_x"]
        return out

    def _descent_rows(self):
        """One row per (scenario, rocket at apogee), starting from the apogee state."""
        p, out = self.p, self.out
        reached = np.flatnonzero(np.isfinite(out["apogee_time_s"]) & (self.status == OK))
        rows = []
        for s_index, scenario in enumerate(SCENARIOS):
            if scenario not in self.vehicle.scenarios:
                continue
            m = reached.size
            t_apo = out["apogee_time_s"][reached]
            el = np.radians(p["rail_elevation_deg"][reached])
            az = np.radians(p["rail_azimuth_deg"][reached])
            off = np.radians(p["wind_from_offset_deg"][reached])
            arr = {"t": t_apo.copy(), "phase": np.full(m, DESCENT),
                   "row": s_index * self.n + reached, "rocket": reached.copy(),
                   "scenario": np.full(m, s_index),
                   "rail_e": np.cos(el) * np.sin(az), "rail_n": np.cos(el) * np.cos(az),
                   "rail_u": np.sin(el), "wind_cos": np.cos(off), "wind_sin": np.sin(off),
                   "t_burn": self.vehicle.motor.burn_time_s * p["burn_time_scale"][reached]}
            if self.member is not None:
                arr["member"] = self.member[reached]
            if self.rolling:
                arr.update(self._asymmetry_arrays(reached))
            for name in ("thrust_scale", "burn_time_scale", "cd_scale", "wind_speed_scale"):
                arr[name] = p[name][reached]
            arr["dry_mass_kg"] = self.apogee_dry[reached]  # less what left on the ascent
            apo_alt = out["apogee_altitude_m"][reached]

            def release_time(j, b, t_apo=t_apo, reached=reached):
                if b.release == "apogee":
                    return t_apo + p[b.parameter("delay_s")][reached]
                return self.apogee_rel[j, reached]  # pending from the ascent, or inf

            def trigger(j, b, apo_alt=apo_alt):
                # released descending through its altitude; from a lower apogee never (the
                # body comes down with the rocket: not_released)
                if b.release != "altitude":
                    return np.nan
                return np.where(apo_alt > b.release_altitude_m, b.release_altitude_m, np.nan)

            arr.update(self._release_arrays(reached, release_time, trigger))
            chutes = self.vehicle.scenario_chutes(scenario)
            arr["main_slot"] = np.zeros(m, int)
            for k in (1, 2):
                c = chutes[k - 1] if len(chutes) >= k else None
                if c is None:
                    arr.update({f"open{k}": np.full(m, np.inf), f"cds{k}": np.zeros(m),
                                f"infl{k}": np.zeros(m), f"trig{k}": np.full(m, np.nan),
                                f"delay{k}": np.zeros(m)})
                    continue
                cds = p[f"{c.role}_cds_m2"][reached]
                delay = p[f"{c.role}_delay_s"][reached]
                trig = (p[f"{c.role}_deploy_altitude_m"][reached] if c.deploy == "altitude"
                        else np.full(m, np.nan))
                # A deployment altitude above apogee fires as soon as the rocket descends.
                at_apogee = (c.deploy == "apogee") | (apo_alt <= trig)
                arr[f"open{k}"] = np.where(at_apogee, t_apo + delay, np.inf)
                arr[f"trig{k}"] = np.where(at_apogee, np.nan, trig)
                arr.update({f"cds{k}": cds, f"infl{k}": np.full(m, c.inflation_time_s),
                            f"delay{k}": delay})
                if scenario == "main" and c.role == "main" or (scenario == "main"
                                                              and len(chutes) == 1):
                    arr["main_slot"] = np.full(m, k)
            rows.append((arr, self.apogee_state[:, reached]))
        if not rows:
            return Rows({}, np.zeros((self.forces.size, 0)))
        keys = rows[0][0].keys()
        return Rows({k: np.concatenate([r[0][k] for r in rows]) for k in keys},
                     np.concatenate([r[1] for r in rows], axis=1))

    def _on_descent_event(self, kind, rows, sel):
        a, out = rows.a, self.out
        if kind == "time":
            self._release(rows, sel)
            # a rocket so slow it peaked under thrust burns out on the way down (a body's rows
            # have no motor)
            burnt = sel & (a["t"] >= a["t_burn"]) & np.isnan(out["burnout_time_s"][a["rocket"]])
            burnt &= a["scenario"] < len(SCENARIOS)
            if burnt.any():
                r = a["rocket"][burnt]
                out["burnout_time_s"][r] = a["t_burn"][burnt]
                out["burnout_altitude_m"][r] = rows.y[2, burnt]
                self._burnout_roll(rows, burnt)
            # main deployment: the step ended on the opening instant
            for k in (1, 2):
                at = sel & (a["main_slot"] == k) & (a["t"] >= a[f"open{k}"])
                at &= np.isnan(out["main_deploy_time_s"][a["rocket"]])
                if at.any():
                    r = a["rocket"][at]
                    out["main_deploy_time_s"][r] = a["t"][at]
                    out["main_deploy_east_m"][r] = rows.y[0, at]
                    out["main_deploy_north_m"][r] = rows.y[1, at]
            return
        if kind == 2:  # landing
            rid, scen = a["rocket"][sel], a["scenario"][sel]
            for s_index, scenario in enumerate(self.names):
                m = scen == s_index
                if not m.any():
                    continue
                r = rid[m]
                ys = rows.y[:, sel][:, m]
                out[f"landing_{scenario}_time_s"][r] = a["t"][sel][m]
                out[f"landing_{scenario}_east_m"][r] = ys[0]
                out[f"landing_{scenario}_north_m"][r] = ys[1]
                out[f"landing_{scenario}_speed_mps"][r] = np.sqrt(np.sum(ys[3:6] ** 2, axis=0))
            a["phase"] = np.where(sel, DONE, a["phase"])
            return
        if kind >= 5:  # release altitude of body j reached: it leaves after its delay
            j = kind - 5
            a[f"rel{j}"] = np.where(sel, a["t"] + a[f"rdelay{j}"], a[f"rel{j}"])
            a[f"rtrig{j}"] = np.where(sel, np.nan, a[f"rtrig{j}"])
            return
        k = kind - 2  # deployment altitude of chute k reached
        a[f"open{k}"] = np.where(sel, a["t"] + a[f"delay{k}"], a[f"open{k}"])
        a[f"trig{k}"] = np.where(sel, np.nan, a[f"trig{k}"])

    def run(self) -> FlightResult:
        n = self.n
        self.out = {name: np.full(n, np.nan) for name in output_columns(self.vehicle)}
        for name in ("max_speed_mps", "max_mach", "max_accel_mps2", "max_q_pa") + (
                ("max_angle_of_attack_deg", "max_roll_rate_rad_s") if self.attitude else ()):
            self.out[name][:] = 0.0
        self.status = np.zeros(n, np.int8)
        self.landing_status = np.zeros((len(self.names), n), np.int8)
        self.landing_status[len(SCENARIOS):] = NOT_RELEASED  # until a body leaves its rocket
        self.apogee_state = np.full((self.forces.size, n), np.nan)
        self.apogee_dry = self.p["dry_mass_kg"].copy()
        self.apogee_rel = np.full((len(self.bodies), n), np.inf)
        ascent = self._ascent_rows()
        # A draw no rocket could have (negative mass, a rail past vertical...) is not flown.
        given = {k: self.p[k] for k in self.given}
        invalid = ~physically_valid(given, n)
        if self.bodies:  # the bodies must leave a rocket with some mass of its own
            carried = sum(self.p[b.parameter("mass_kg")] for b in self.bodies)
            invalid |= ~(self.p["dry_mass_kg"] - carried > 0.0)
        if invalid.any():
            self.status[invalid] = INVALID_INPUT
            ascent.a["phase"] = np.where(invalid, DONE, ascent.a["phase"])
        with np.errstate(over="ignore", invalid="ignore"):
            self._descent = False
            if self.bodies:  # a release due at liftoff itself
                self._release(ascent, ascent.a["phase"] < DONE)
            self._integrate(ascent, self._on_ascent_event)
            self._max_angle_of_attack()
            descent = self._descent_rows()
            self._descent = True
            if len(descent):
                # a canopy opening at apogee itself (no delay) is recorded at its instant
                self._on_descent_event("time", descent, np.ones(len(descent), bool))
            if self.attitude and len(descent):
                # Ballistic rows fly the attitude model to the ground; the others only until a
                # canopy opens. Flown apart, the canopy rows leave the attitude state (see
                # _integrate) instead of carrying it through the whole ballistic fall. Rows are
                # independent, so each result is the same bit for bit.
                attitude = self.forces
                ballistic = descent.a["scenario"] == SCENARIOS.index("ballistic")
                for group in (ballistic, ~ballistic):
                    if group.any():
                        self.forces = attitude
                        self._descend(descent.take(np.flatnonzero(group)))
                self.forces = attitude
            elif len(descent):
                self._descend(descent)
            if self._spawned:  # the bodies, point masses all, from their releases
                bodies, self._spawned = Rows.concatenate(self._spawned, 6), []
                flying = self.forces
                self.forces = self._point_mass or self.forces
                grounded = bodies.y[2] <= 0.0  # left on the ground (on the rail): lands there
                if grounded.any():
                    self._on_descent_event(2, bodies, grounded)
                self._descend(bodies)
                self.forces = flying
        out = self.out
        # a descent never flown: its ascent's code, or not_flown for a scenario not had
        landing = {}
        for k, scenario in enumerate(self.names):
            codes = np.where(self.status != OK, self.status, self.landing_status[k])
            if k < len(SCENARIOS) and scenario not in self.vehicle.scenarios:
                codes = np.full(n, NOT_FLOWN, np.int8)
            landing[scenario] = codes.astype(np.int8)
        source = SCENARIOS[self._source]
        for b in self.bodies:  # a body never released came down with its rocket
            kept = landing[b.name] == NOT_RELEASED
            for q in ("time_s", "east_m", "north_m", "speed_mps"):
                out[f"landing_{b.name}_{q}"] = np.where(kept, out[f"landing_{source}_{q}"],
                                                       out[f"landing_{b.name}_{q}"])
        for scenario in self.names:
            e, nn = out[f"landing_{scenario}_east_m"], out[f"landing_{scenario}_north_m"]
            lat, lon, _ = enu_to_geodetic(e, nn, np.zeros_like(e), self.env.latitude_deg,
                                          self.env.longitude_deg, self.env.elevation_m)
            out[f"landing_{scenario}_lat_deg"] = np.where(np.isfinite(e), lat, np.nan)
            out[f"landing_{scenario}_lon_deg"] = np.where(np.isfinite(e), lon, np.nan)
        return FlightResult(out, self.status, self._trajectories() if self.record else None,
                            self.steps, landing, self.cells)

    def _trajectories(self):
        """Per row id, a dict of arrays (time_s, east_m, ..., phase) in time order.

        Row s N + r is rocket r's descent in scenario ``SCENARIOS[s]``, from apogee; the
        ascent shares the id of the rocket's first scenario (``main`` when it has one), so that
        row is the whole flight. Row (3 + j) N + r is body j's descent from its release.
        """
        if not self.tracks:
            return {}
        cols = {k: np.concatenate([s[k] for s in self.tracks]) for k in
                ("row", "t", "label", "mach", "accel", "mass", "thrust", "drag")}
        y = np.concatenate([s["y"] for s in self.tracks], axis=1)
        result = {}
        for row in np.unique(cols["row"]):
            s_index = row // self.n
            if s_index < len(SCENARIOS):
                canopies = [c.role for c in self.vehicle.scenario_chutes(SCENARIOS[s_index])]
            else:  # a body: falling free from its release, then under its parachute
                canopies = ["free_fall", "parachute"]
            names = np.array(["rail", "powered", "coast", "freefall"]
                             + canopies + ["none"] * (2 - len(canopies))
                             + ["landed", "apogee", "stopped"], dtype=object)
            m = cols["row"] == row
            order = np.argsort(cols["t"][m], kind="stable")
            # the apogee ends the ascent and starts the descent: keep it once (the first,
            # labelled "apogee"); insertion order puts the ascent's record first
            order = order[np.r_[True, np.diff(cols["t"][m][order]) > 0]]
            yy = y[:, m][:, order]
            result[int(row)] = {
                "time_s": cols["t"][m][order], "east_m": yy[0], "north_m": yy[1],
                "altitude_m": yy[2], "speed_mps": np.sqrt(np.sum(yy[3:6] ** 2, axis=0)),
                "mach": cols["mach"][m][order], "accel_mps2": cols["accel"][m][order],
                "mass_kg": cols["mass"][m][order], "thrust_n": cols["thrust"][m][order],
                "drag_n": cols["drag"][m][order], "phase": names[cols["label"][m][order]]}
        return result


#: Rockets integrated together at most; larger N is flown in batches of this size, so working
#: memory stays flat as N grows (a rocket flies the same in any batch: see the tests).
MAX_BATCH = 8192


def _member_indices(member, env, n):
    """Rockets' member indices as an intp array of shape (n,), each naming one of
    ``env.members``; ValueError otherwise."""
    m = np.asarray(member)
    if not env.members:
        raise ValueError("member indices given, but the environment has no weather members")
    if m.shape != (n,) or not np.issubdtype(m.dtype, np.integer):
        raise ValueError(f"member must be {n} integers, got {m.dtype} of shape {m.shape}")
    if m.size and (m.min() < 0 or m.max() >= len(env.members)):
        raise ValueError(f"member indices must lie in 0..{len(env.members) - 1}")
    return m.astype(np.intp)


def fly(vehicle, env, params=None, turbulence=None, schedule=DEFAULT_SCHEDULE, record=False,
        n=None, max_batch: int = MAX_BATCH, member=None) -> FlightResult:
    """Fly N rockets (see :class:`Flight`; ``member``: each rocket's weather member) and
    return their outputs.

    N above ``max_batch`` is flown in consecutive batches whose outputs are concatenated; the
    working arrays, about 2 kB per rocket, never hold more than one batch.
    """
    params = dict(params or {})
    if n is None:
        n = max([np.size(v) for v in params.values()] + [1])
    if n <= max_batch or record:
        return Flight(vehicle, env, params, turbulence, schedule, record, n, member).run()
    parts = []
    for lo in range(0, n, max_batch):
        sl = slice(lo, min(lo + max_batch, n))
        sub = {k: (np.asarray(v)[sl] if np.ndim(v) else v) for k, v in params.items()}
        turb = None if turbulence is None else tuple(np.asarray(x)[sl] for x in turbulence)
        mem = None if member is None else np.asarray(member)[sl]
        parts.append(Flight(vehicle, env, sub, turb, schedule, False, sl.stop - lo,
                            mem).run())
    return FlightResult({k: np.concatenate([p.columns[k] for p in parts]) for k in
                         parts[0].columns},
                        np.concatenate([p.status for p in parts]), None,
                        sum(p.steps for p in parts),
                        {s: np.concatenate([p.landing_status[s] for p in parts])
                         for s in parts[0].landing_status}, sum(p.cells for p in parts))

