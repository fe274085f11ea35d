"""Independent truths of the event examples (examples/Events): each example's
equations written out by hand, between events solved in closed form (a parabola,
a first-order response to a sine, a matrix exponential), the events located by
hand-derived formulas or by root finding on the closed form (scipy.optimize.brentq
to 1e-15 s). Nothing here reads mdlc's output.

Each *_exact(t) function returns (times, {signal: values}): the result's own times
plus every event time of the truth twice (the values just before and just after),
so that the csv-compare tube spans each jump as it does at the result's events.
"""
from __future__ import annotations

from dataclasses import dataclass

import numpy as np


def _with_events(t: np.ndarray, events: np.ndarray) -> tuple[np.ndarray, np.ndarray]:
    """The grid of a hybrid truth: the result's times (each once) and every event
    time twice. Returns (times, left) where left[j] says row j takes the left limit."""
    t = np.unique(np.asarray(t, float))
    ev = np.asarray(events, float)
    ev = ev[(ev >= t[0]) & (ev <= t[-1])]
    # an event instant the result also has, up to the CSV's 15 digits (a sample time
    # n*Ts rounded by an ulp), is taken at the result's time: the same instant
    j = np.clip(np.searchsorted(t, ev), 1, t.size - 1)
    nearest = np.where(np.abs(t[j] - ev) < np.abs(t[j - 1] - ev), t[j], t[j - 1])
    ev = np.where(np.abs(nearest - ev) <= 1e-12 * np.maximum(1.0, np.abs(ev)), nearest, ev)
    times = np.concatenate([t, ev, ev])
    left = np.concatenate([np.zeros(t.size, bool), np.ones(ev.size, bool), np.zeros(ev.size, bool)])
    order = np.lexsort((~left, times))  # at equal times the left limit first
    return times[order], left[order]


def _segment(starts, times, left) -> np.ndarray:
    """For each row, the index of the last event (in sorted `starts`) at or before it:
    on a left-limit row the events at its time do not count yet. Times within
    1e-12 (relative) of an event are at the event (see _with_events)."""
    starts = np.asarray(starts, float)
    eps = 1e-12 * np.maximum(1.0, np.abs(times))
    right = np.searchsorted(starts, times + eps, side="right")
    before = np.searchsorted(starts, times - eps, side="left")
    return np.where(left, before, right) - 1


def with_jumps(fn, events):
    """A closed form fn(t) -> {signal: values} that jumps at the known `events` (an
    input step), as a hybrid truth: each event twice, the left row evaluated just
    before it (the next float below)."""
    def truth(t):
        times, left = _with_events(t, events)
        at = np.where(left, np.nextafter(times, -np.inf), times)
        return times, dict(fn(at))
    return truth


# --------------------------------------------------------------------------- bouncing ball

@dataclass(frozen=True)
class Impact:
    time: float
    v_before: float  # upward velocity just before (negative)
    v_after: float   # just after (0 once the ball rests)


def bouncing_ball_impacts(h0: float = 1.0, e: float = 0.8, g: float = 9.81,
                          v_rest: float = 0.01) -> list[Impact]:
    """Every impact of BouncingBall: the first after the free fall from h0,
    t1 = sqrt(2 h0/g); each rebound with speed e*|v| lasts 2 e |v|/g; the first
    impact slower than v_rest leaves the ball at rest (the last impact)."""
    t = np.sqrt(2 * h0 / g)
    speed = g * t
    impacts = []
    while True:
        if speed < v_rest:
            impacts.append(Impact(float(t), -speed, 0.0))
            return impacts
        impacts.append(Impact(float(t), -speed, e * speed))
        t += 2 * e * speed / g
        speed *= e


def bouncing_ball_exact(t, h0: float = 1.0, e: float = 0.8, g: float = 9.81,
                        v_rest: float = 0.01):
    impacts = bouncing_ball_impacts(h0, e, g, v_rest)
    times, left = _with_events(t, [i.time for i in impacts])
    t_imp = np.array([i.time for i in impacts])
    # the number of impacts at each row: right-continuous, left limits at the events
    n = _segment(t_imp, times, left) + 1
    h = np.empty_like(times)
    v = np.empty_like(times)
    fall = n == 0
    h[fall] = h0 - 0.5 * g * times[fall] ** 2
    v[fall] = -g * times[fall]
    for k in range(1, len(impacts) + 1):
        sel = n == k
        imp = impacts[k - 1]
        tau = times[sel] - imp.time
        if imp.v_after == 0.0:
            h[sel], v[sel] = 0.0, 0.0
        else:
            h[sel] = imp.v_after * tau - 0.5 * g * tau ** 2
            v[sel] = imp.v_after - g * tau
    return times, {"h": h, "v": v, "impacts": n.astype(float)}


# --------------------------------------------------------------------------- rectifier

@dataclass(frozen=True)
class Rectifier:
    """HalfWaveRectifier: source V sin(2 pi f t) -> Rs -> ideal diode -> C || R.

    The diode with its `s` parametrisation conducts (s >= 0) with resistance Ron,
    blocks (s < 0) with conductance Goff; both states are a conductance G in series
    with Rs, so the capacitor obeys C vC' = G (vs - vC) - vC/R, a first-order linear
    ODE with a sine input:  vC' = -lam vC + beta sin(w t). The sign of s is the
    sign of the diode current, i.e. of vs - vC: the switching function."""
    V: float = 10.0
    f: float = 50.0
    Rs: float = 1.0
    Ron: float = 1e-5
    Goff: float = 1e-5
    C: float = 1e-3
    R: float = 100.0

    def conductance(self, on: bool) -> float:
        return 1 / (self.Rs + self.Ron) if on else 1 / (self.Rs + 1 / self.Goff)

    def vc(self, t, t0: float, v0: float, on: bool):
        """vC(t) from vC(t0) = v0 in one diode state (closed form)."""
        w = 2 * np.pi * self.f
        G = self.conductance(on)
        lam, beta = (G + 1 / self.R) / self.C, G * self.V / self.C

        def particular(s):
            return beta * (lam * np.sin(w * s) - w * np.cos(w * s)) / (lam ** 2 + w ** 2)
        return particular(t) + (v0 - particular(t0)) * np.exp(-lam * (np.asarray(t) - t0))

    def source(self, t):
        return self.V * np.sin(2 * np.pi * self.f * np.asarray(t))

    def segments(self, t_end: float) -> list[tuple[float, float, bool]]:
        """(start time, vC at start, conducting) of every interval between switchings,
        from vC(0) = 0 with the diode conducting (s = 0 at t = 0)."""
        from scipy.optimize import brentq
        segs = [(0.0, 0.0, True)]
        h = 1e-5  # scan step for the next sign change of vs - vC (period 20 ms, tau >= 1 ms)
        while True:
            t0, v0, on = segs[-1]

            def gap(s):
                return self.source(s) - self.vc(s, t0, v0, on)
            grid = t0 + h * np.arange(1, int((t_end - t0) / h) + 2)
            g = gap(grid)
            crossed = np.nonzero(g < 0)[0] if on else np.nonzero(g >= 0)[0]
            if crossed.size == 0 or grid[crossed[0]] > t_end + h:
                return segs
            j = crossed[0]
            a = grid[j - 1] if j > 0 else t0 + 1e-12
            ts = brentq(gap, a, grid[j], xtol=1e-15, rtol=4 * np.finfo(float).eps)
            segs.append((ts, float(self.vc(ts, t0, v0, on)), not on))


def half_wave_rectifier_exact(t, p: Rectifier = Rectifier()):
    t = np.asarray(t, float)
    segs = p.segments(float(t[-1]))
    times, left = _with_events(t, [s[0] for s in segs[1:]])
    starts = np.array([s[0] for s in segs])
    k = np.maximum(_segment(starts, times, left), 0)
    vc = np.empty_like(times)
    i = np.empty_like(times)
    for j, (t0, v0, on) in enumerate(segs):
        sel = k == j
        vc[sel] = p.vc(times[sel], t0, v0, on)
        i[sel] = p.conductance(on) * (p.source(times[sel]) - vc[sel])
    vd = p.source(times) - p.Rs * i - vc
    return times, {"C.v": vc, "D.i": i, "D.v": vd, "load.i": vc / p.R}


# --------------------------------------------------------------------------- sampled DC motor

@dataclass(frozen=True)
class SampledMotor:
    """SampledDCMotor: armature R-L-EMF, rotor J with viscous friction d, a PD
    position controller sampled every Ts from t = 0 (output held, limited to +-uMax),
    a set-point step at t_ref, a load torque step at t_load.

    Plant x = (i, phi, w):  L i' = u - R i - k w,  phi' = w,  J w' = k i - d w + tau.
    At sample n (t = n Ts): y = kp (ref - phi) - kd (phi - phi_prev)/Ts, u = clip(y)."""
    R: float = 1.0
    L: float = 1e-3
    k: float = 0.05
    J: float = 1e-4
    d: float = 1e-5
    kp: float = 20.0
    kd: float = 0.5
    Ts: float = 1e-3
    u_max: float = 12.0
    ref: float = 1.0
    t_ref: float = 0.0105
    tau_load: float = -0.05
    t_load: float = 0.3

    def matrices(self):
        A = np.array([[-self.R / self.L, 0, -self.k / self.L],
                      [0, 0, 1],
                      [self.k / self.J, 0, -self.d / self.J]])
        B = np.array([[1 / self.L, 0], [0, 0], [0, 1 / self.J]])  # inputs (u, tau)
        return A, B


def sampled_dc_motor_run(t_end: float, p: SampledMotor = SampledMotor()):
    """The exact run: returns (sample times, states x at the samples, controller
    outputs y and limited u from each sample on) and a function x(t) between them."""
    from scipy.linalg import expm
    A, B = p.matrices()
    M = np.zeros((5, 5))
    M[:3, :3], M[:3, 3:] = A, B

    def advance(x, u, tau, dt):
        if dt <= 0:
            return x.copy()
        return (expm(M * dt) @ np.concatenate([x, [u, tau]]))[:3]

    def load(t):
        return p.tau_load if t >= p.t_load else 0.0

    n_samples = int(np.floor(t_end / p.Ts + 1e-9)) + 1
    ts = np.arange(n_samples) * p.Ts  # the simulator's instants: start + n*interval
    xs = np.zeros((n_samples, 3))
    ys = np.zeros(n_samples)
    x, previous = np.zeros(3), 0.0
    for n, tn in enumerate(ts):
        xs[n] = x
        ref = p.ref if tn >= p.t_ref else 0.0
        ys[n] = p.kp * (ref - x[1]) - p.kd * (x[1] - previous) / p.Ts
        previous = x[1]
        u = float(np.clip(ys[n], -p.u_max, p.u_max))
        t_next = ts[n + 1] if n + 1 < n_samples else t_end
        # the load step may fall inside the sample interval
        if tn < p.t_load < t_next:
            x = advance(x, u, load(tn), p.t_load - tn)
            x = advance(x, u, load(p.t_load), t_next - p.t_load)
        else:
            x = advance(x, u, load(tn), t_next - tn)
    us = np.clip(ys, -p.u_max, p.u_max)

    def state(t: float, left: bool = False) -> np.ndarray:
        n = max(int(_segment(ts, np.array([t]), np.array([left]))[0]), 0)
        tn = ts[n]
        if tn < p.t_load < t:
            x = advance(xs[n], us[n], load(tn), p.t_load - tn)
            return advance(x, us[n], load(p.t_load), t - p.t_load)
        return advance(xs[n], us[n], load(tn), t - tn)
    return ts, xs, ys, us, state


def sampled_dc_motor_exact(t, p: SampledMotor = SampledMotor()):
    t = np.asarray(t, float)
    ts, xs, ys, us, state = sampled_dc_motor_run(float(t[-1]), p)
    times, left = _with_events(t, ts[1:])
    x = np.array([state(tt, lf) for tt, lf in zip(times, left)])
    n = np.maximum(_segment(ts, times, left), 0)
    return times, {"L.i": x[:, 0], "J.phi": x[:, 1], "J.w": x[:, 2],
                   "controller.y": ys[n], "limiter.y": us[n]}


# --------------------------------------------------------------------------- end stop

@dataclass(frozen=True)
class EndStop:
    """MassOnEndStop: a mass m (position s, velocity v) pushed by F towards an
    ElastoGap end stop at s_stop. With the gap's s_rel = s_stop - s, v_rel = -v:
    in contact (s_rel < 0) f_c = -c |s_rel|^n, the damping d v_rel limited to
    [f_c, -f_c], f = f_c + f_d; out of contact f = 0; and m a = F + f."""
    m: float = 1.0
    c: float = 1e4
    d: float = 20.0
    n: float = 1.0
    F: float = 2.0
    s_stop: float = 0.5
    s0: float = 0.0
    v0: float = 1.0

    def force(self, s: float, v: float) -> float:
        s_rel = self.s_stop - s
        if s_rel >= 0:
            return 0.0
        f_c = -self.c * abs(s_rel) ** self.n
        f_d = min(max(self.d * -v, f_c), -f_c)
        return f_c + f_d


def end_stop_run(t_end: float, p: EndStop = EndStop()):
    """Integrate piece by piece (DOP853, rtol 1e-12), stopping at every switch of the
    force law (contact, and the limits of the damping force) so no step straddles a
    kink. Returns the dense solutions and the contact times [(t, contact after)]."""
    from scipy.integrate import solve_ivp

    def rhs(t, x):
        return [x[1], (p.F + p.force(x[0], x[1])) / p.m]

    def gap(t, x):
        return p.s_stop - x[0]

    def clip_low(t, x):  # d v_rel = f_c (continuous; out of contact: v = 0)
        return p.d * -x[1] + p.c * max(x[0] - p.s_stop, 0.0) ** p.n

    def clip_high(t, x):  # d v_rel = -f_c
        return p.d * -x[1] - p.c * max(x[0] - p.s_stop, 0.0) ** p.n
    for e in (gap, clip_low, clip_high):
        e.terminal = True
    pieces, contacts = [], []
    t, x = 0.0, np.array([p.s0, p.v0])
    while t < t_end:
        sol = solve_ivp(rhs, (t, t_end), x, method="DOP853", rtol=1e-12, atol=1e-14,
                        events=(gap, clip_low, clip_high), dense_output=True)
        pieces.append((t, sol.t[-1], sol.sol))
        if sol.status != 1:
            break
        t_new = sol.t[-1]
        x = sol.y[:, -1]
        if sol.t_events[0].size:
            contacts.append((float(sol.t_events[0][0]), bool(x[1] > 0)))  # moving in: contact
        # restart just past the switch (one Euler step of 1e-13 s), so the event is not
        # found again at the start of the next piece
        x = x + 1e-13 * np.array(rhs(t_new, x))
        t = t_new + 1e-13
    return pieces, contacts


def mass_on_end_stop_exact(t, p: EndStop = EndStop()):
    t = np.asarray(t, float)
    pieces, contacts = end_stop_run(float(t[-1]), p)
    times, left = _with_events(t, [c[0] for c in contacts])
    x = np.empty((times.size, 2))
    starts = np.array([a for a, _, _ in pieces])
    k = np.clip(np.searchsorted(starts, times, side="right") - 1, 0, len(pieces) - 1)
    for j, (a, b, sol) in enumerate(pieces):
        sel = k == j
        if sel.any():
            x[sel] = sol(np.clip(times[sel], a, b)).T
    c_times = np.array([c[0] for c in contacts])
    c_state = np.array([c[1] for c in contacts])
    n = _segment(c_times, times, left)
    contact = np.where(n >= 0, c_state[np.maximum(n, 0)], False).astype(float)
    f = np.array([p.force(s, v) for s, v in x])
    # on the left-limit row of a contact change the force is 0 either way (f is continuous)
    return times, {"mass.s": x[:, 0], "mass.v": x[:, 1], "stop.f": f, "stop.contact": contact}
