"""The golden suite's registry: for every example, the signals that matter and the
independent truth a new golden must agree with before `make golden` writes it.

REGISTRY maps an example's key ("<Domain>/<Model>", see suite.py) to a Case:

* Case(signals, truth)             the golden holds `signals`; `truth` checks them;
* Case(signals, None, no_truth=why) the example is known but has no independent truth
                                    yet: the runner skips it with `why`, regenerate.py
                                    writes no golden for it.

An example under examples/ with no entry here fails the suite (tell what its truth
is, or say why there is none).

Kinds of truth (each compares with mdlc compare's function, the csv-compare tube):

* Analytic          a closed-form solution (or a matrix exponential), evaluated at the
                    result's own times; a tight tube (default 1e-4), since it is exact;
* MSLReference      a Modelica Standard Library reference result (computed by Dymola,
                    /work/shared/reference-results), at the MSL's tolerance 2e-3;
* Integrated        the example's equations written out by hand (integrated.py) and
                    integrated by SciPy at a tight tolerance; tube 1e-3;
* SecondSolver      the same model run again with another integration method
                    (e.g. fixed-step RK4 with a small step), at a tight tube;
* AllOf             several of these, each on some of the signals.
"""
from __future__ import annotations

import csv
import hashlib
import time
from dataclasses import dataclass
from pathlib import Path
from typing import Callable, Mapping, Sequence

import numpy as np

from golden import analytic
from golden.suite import Check, Result, compare, read_csv, reference_results_dir, simulate


class TruthUnavailable(Exception):
    """The truth cannot be evaluated here (e.g. the MSL reference files are absent)."""


class Truth:
    kind = "truth"
    description = ""
    rel = 1e-4
    abs_tol = 0.0

    def reference(self, result: Result, path: Path) -> Result:
        raise NotImplementedError

    def check(self, key: str, result: Result, path: Path, signals: Sequence[str]) -> Check:
        """Compare `signals` of `result` against this truth (a Check of kind "truth")."""
        t0 = time.perf_counter()
        detail = f"{self.kind}, rel {self.rel:g}: {self.description}"
        try:
            ref = self.reference(result, path)
        except TruthUnavailable as why:
            return Check(key, "truth", skipped=str(why), seconds=time.perf_counter() - t0,
                         detail=detail)
        report = compare(result, ref, list(signals), rel=self.rel, abs_tol=self.abs_tol)
        return Check(key, "truth", report, seconds=time.perf_counter() - t0, detail=detail)


@dataclass(frozen=True)
class Analytic(Truth):
    """Closed-form trajectories: fn(t) -> {signal: values at t}."""
    fn: Callable[[np.ndarray], Mapping[str, np.ndarray]]
    description: str
    rel: float = 1e-4
    abs_tol: float = 0.0
    kind: str = "analytic"

    def reference(self, result: Result, path: Path) -> Result:
        t = np.asarray(result.time, dtype=float)
        return Result.from_arrays(t, dict(self.fn(t)), path=f"{self.kind}: {self.description}")


@dataclass(frozen=True)
class MSLReference(Truth):
    """/work/shared/reference-results/<case>/<case>.csv (sha256 checked against
    MANIFEST.csv when the manifest is there)."""
    case: str
    description: str = "Modelica Standard Library reference result (Dymola, DASSL)"
    rel: float = 2e-3
    abs_tol: float = 0.0
    kind: str = "MSL reference"

    def path(self) -> Path:
        return reference_results_dir() / self.case / f"{self.case}.csv"

    def reference(self, result: Result, path: Path) -> Result:
        p = self.path()
        if not p.is_file():
            raise TruthUnavailable(f"the MSL reference {p} is not available "
                                   "(set MDLC_REFERENCE_RESULTS)")
        manifest = p.parent.parent / "MANIFEST.csv"
        if manifest.is_file():
            with open(manifest, newline="", encoding="utf-8") as fh:
                rows = {r["case"]: r for r in csv.DictReader(fh)}
            want = rows.get(self.case, {}).get("sha256")
            if want and hashlib.sha256(p.read_bytes()).hexdigest() != want:
                raise TruthUnavailable(f"{p} does not match its sha256 in {manifest}")
        return read_csv(p)


def _integrated(name: str):
    from golden import integrated
    return getattr(integrated, name)


@dataclass(frozen=True)
class Integrated(Analytic):
    """Hand-written equations integrated by SciPy (tests/golden/integrated.py): a second,
    independent method; the tube (default 1e-3) allows for both integrators' errors."""
    fn: Callable[[np.ndarray], Mapping[str, np.ndarray]] = None
    description: str = ""
    rel: float = 1e-3
    abs_tol: float = 0.0
    kind: str = "SciPy integration"


@dataclass(frozen=True)
class Hybrid(Analytic):
    """A closed-form solution between events, with its own event times
    (tests/golden/hybrid.py): fn(t) -> (times, {signal: values}), where times are the
    result's times plus each truth event twice (left and right limits), so the tube
    spans every jump of the truth as it spans the result's."""
    kind: str = "piecewise analytic"

    def reference(self, result: Result, path: Path) -> Result:
        times, signals = self.fn(np.asarray(result.time, dtype=float))
        return Result.from_arrays(times, dict(signals), path=f"{self.kind}: {self.description}")


@dataclass(frozen=True)
class SecondSolver(Truth):
    """The same example simulated again with `flags` (another method or step)."""
    flags: tuple[str, ...]
    description: str
    rel: float = 1e-4
    abs_tol: float = 0.0
    kind: str = "second solver"

    def reference(self, result: Result, path: Path) -> Result:
        return simulate(path, self.flags)


@dataclass(frozen=True)
class AllOf(Truth):
    """Several truths, each for some of the signals (None: all of the case's signals).
    It passes when every part passes; it is unavailable when any part is. Each signal
    line is labelled with its part's kind."""
    parts: tuple[tuple[Truth, tuple[str, ...] | None], ...]
    description: str = ""
    kind: str = "all of"

    def __post_init__(self):
        if not self.description:
            object.__setattr__(self, "description", " + ".join(
                f"{t.kind} ({', '.join(sig) if sig else 'all'})" for t, sig in self.parts))
        object.__setattr__(self, "rel", min(t.rel for t, _ in self.parts))

    def check(self, key: str, result: Result, path: Path, signals: Sequence[str]) -> Check:
        t0 = time.perf_counter()
        merged = None
        for truth, sig in self.parts:
            part = truth.check(key, result, path, list(sig) if sig else list(signals))
            if part.report is None:
                part.detail = f"{self.kind}: {self.description}"
                return part
            for s in part.report.signals:
                s.name = f"{s.name} [{truth.kind}, rel {truth.rel:g}]"
            if merged is None:
                merged = part.report
            else:
                merged.signals.extend(part.report.signals)
                merged.problems.extend(part.report.problems)
        return Check(key, "truth", merged, seconds=time.perf_counter() - t0,
                     detail=f"{self.kind}: {self.description}")


@dataclass(frozen=True)
class Case:
    signals: tuple[str, ...]
    truth: Truth | None = None
    no_truth: str = ""
    rel: float = 2e-3  # the golden tube

    def __post_init__(self):
        assert self.signals, "a case needs signals"
        assert (self.truth is None) == bool(self.no_truth), \
            "give a truth, or (only without one) the reason why there is none"


# --------------------------------------------------------------------------- truths

def _hybrid(name: str):
    from golden import hybrid
    return getattr(hybrid, name)


def _rlc(t):
    return {"C.v": analytic.rlc_exact(t), "L.i": analytic.rlc_current_exact(t)}


def _ladder(t):
    x = analytic.rc_ladder_exact(t, N=10, R=1.0, C=1e-3, V=1.0)
    out = {f"C[{k}].v": x[:, k - 1] for k in (1, 2, 5, 10)}
    out["R[1].i"] = (1.0 - x[:, 0]) / 1.0  # the source current through the first resistor
    return out


REGISTRY: dict[str, Case] = {
    "Electrical/RLC": Case(
        ("C.v", "L.i"),
        Analytic(_rlc, "underdamped series RLC step response, v and i = C dv/dt")),
    "Electrical/RCLadder": Case(
        ("C[1].v", "C[2].v", "C[5].v", "C[10].v", "R[1].i"),
        Analytic(_ladder, "x(t) = A^-1 (e^{At} - I) b, the ladder's matrix exponential",
                 kind="matrix exponential")),
    "Electrical/ResistorBridge": Case(
        ("C.v", "R1.i", "R6.i"),
        Analytic(analytic.resistor_bridge_exact,
                 "Thevenin equivalent of the bridge (nodal analysis), first-order charge")),
    "Electrical/ParallelCapacitors": Case(
        ("C1.v", "C2.v", "C2.i"),
        Analytic(analytic.parallel_capacitors_exact,
                 "one time constant R (C1 + C2); the current splits as C1 : C2")),
    "Electrical/SeriesInductors": Case(
        ("L1.i", "L2.v"),
        Analytic(analytic.series_inductors_exact,
                 "one time constant (L1 + L2)/R; the voltage splits as L1 : L2")),
    "Electrical/CauerLowPassAnalog": Case(
        ("C1.v", "C3.v", "C5.v", "L1.i", "L2.i"),  # the MSL's comparisonSignals.txt
        MSLReference("CauerLowPassAnalog")),
    "Electrical/ShowSaturatingInductor": Case(
        ("Inductance1.i", "SaturatingInductance1.Psi", "SaturatingInductance1.i"),
        AllOf(((MSLReference("ShowSaturatingInductor"),
                ("Inductance1.i", "SaturatingInductance1.Psi")),
               (Analytic(analytic.saturating_inductor_exact,
                         "Psi = U sin t on both; i of the atan flux law solved by bisection"),
                None)))),
    "Electrical/Resistor": Case(
        ("resistor.i", "resistor.LossPower", "resistor.T_heatPort"),
        AllOf(((MSLReference("Resistor"), ("resistor.i", "resistor.LossPower")),
               (Analytic(analytic.msl_resistor_exact,
                         "no states: the temperature rise solves a quadratic at each instant"),
                None)))),
    # the MSL rebuilds of the other domains: the signals of the MSL's comparisonSignals.txt
    "Translational/Oscillator": Case(
        ("damper1.s_rel", "damper1.v_rel", "mass1.s", "mass1.v"), MSLReference("Oscillator")),
    "Translational/SignConvention": Case(
        ("mass1.s", "mass1.v", "mass2.s", "mass2.v", "mass3.s", "mass3.v"),
        MSLReference("SignConvention")),
    "Translational/Damper": Case(
        ("damper1.s_rel", "damper1.v_rel", "damper2.s_rel", "damper2.v_rel",
         "springDamper3.s_rel", "springDamper3.v_rel"), MSLReference("Damper")),
    "Rotational/First": Case(
        ("damper.phi_rel", "damper.w_rel", "inertia3.phi", "inertia3.w"), MSLReference("First")),
    "Thermal/TwoMasses": Case(("mass1.T", "mass2.T"), MSLReference("TwoMasses")),
    "Electrical/DCPM_Start": Case(("dcpm.la.i", "loadInertia.phi", "loadInertia.w"),
                                  MSLReference("DCPM_Start")),
    "Blocks/PID_Controller": Case(
        ("PI.I.y", "inertia1.phi", "inertia1.w", "integrator.y", "spring.phi_rel", "spring.w_rel"),
        MSLReference("PID_Controller")),
    # examples of our own: hand-derived equations of motion, solved exactly
    "Thermal/HeatedResistor": Case(
        ("body.T", "resistor.LossPower", "resistor.v", "cooling.Q_flow"),
        Analytic(analytic.heated_resistor_exact,
                 "C dT' = I^2 R (1 + alpha dT) - G dT: linear, one exponential")),
    "Translational/MassSpringDamper": Case(
        ("mass.s", "mass.v", "forceSensor.f"),
        # the force step at 0.1 is an event (two rows): the truth has it as a jump too
        Hybrid(lambda t: _hybrid("with_jumps")(analytic.mass_spring_damper_exact, (0.1,))(t),
               "m s'' + d s' + c s = F from t = 0.1, solved by the matrix exponential",
               kind="matrix exponential")),
    "Rotational/GearedDriveTrain": Case(
        ("motorInertia.w", "load.phi", "loadSpeed.w", "shaftTorque.tau"),
        Analytic(analytic.geared_drive_train_exact,
                 "motor inertia reflected through the gear (ratio^2 J1), two-mass shaft model",
                 kind="matrix exponential")),
    "Mixed/DCMotorSpeedControl": Case(
        ("L.i", "speed.w", "controller.y"),
        Analytic(analytic.dc_motor_speed_control_exact,
                 "armature, rotor and PI integrator: a 3-state linear system, load step at 0.5",
                 kind="matrix exponential")),
    "Hydraulic/PumpCylinder": Case(
        ("rotor.w", "oil.p", "piston.s", "pump.q"),
        Analytic(analytic.pump_cylinder_exact,
                 "rotor, line pressure and piston: a 4-state linear system",
                 kind="matrix exponential")),
    "Drives/PositionDrive": Case(
        ("load.phi", "load.w", "motor.Larm.i", "controller.y"),
        Analytic(analytic.position_drive_exact,
                 "default levels (DCMotorRL, GearIdeal): P control of a 3-state linear drive",
                 kind="matrix exponential")),
    # nonlinear examples: their equations written out by hand, integrated by SciPy
    # y = der(x) is left out: on the output grid (1 s) it is a few samples of needle-like
    # spikes during the jumps, present or not depending on a sub-millisecond jump time
    "Stiff/VanDerPol": Case(
        ("x",),
        Integrated(lambda t: _integrated("van_der_pol")(t),
                   "the Van der Pol equations, mu = 1000, by LSODA at rtol 1e-10")),
    "Stiff/Robertson": Case(
        ("y1", "y2", "y3"),
        Integrated(lambda t: _integrated("robertson")(t),
                   "Robertson's kinetics by LSODA at rtol 1e-10, atol 1e-20")),
    "Mechanics/PendulumCartesian": Case(
        ("x", "y", "lambda", "E"),
        Integrated(lambda t: _integrated("pendulum_cartesian")(t),
                   "the pendulum in its angle (an ODE, no DAE), DOP853 at rtol 1e-12")),
    "Electrical/NonlinearLoop": Case(
        ("C.v", "C.i", "D1.v", "R2.v"),
        Integrated(lambda t: _integrated("nonlinear_loop")(t),
                   "the diode network as an index-reduced ODE in (vC, vD1, vb), DOP853")),
    # no hand-derived equations of motion for the 9-body gimbal: the truth is the weakest
    # kind, a second integration method (checks the integration, not the model)
    "MultiBody/MissileSeeker": Case(
        ("pitchA.phi", "pitchA.w", "yawA.phi", "yawA.w"),
        SecondSolver(("--solver", "rk4", "--step", "1e-5"),
                     "fixed-step RK4, h = 1e-5, against the default adaptive solver")),
    # the event examples: closed forms between events, events located by formula or brentq
    "Events/BouncingBall": Case(
        ("h", "v", "impacts"),
        Hybrid(lambda t: _hybrid("bouncing_ball_exact")(t),
               "free-fall parabolas; impact k+1 at t_k + 2 e^k v1/g; rests once |v| < vRest")),
    "Events/HalfWaveRectifier": Case(
        ("C.v", "D.i", "D.v", "load.i"),
        Hybrid(lambda t: _hybrid("half_wave_rectifier_exact")(t),
               "C vC' = G (vs - vC) - vC/R per diode state in closed form, switchings by brentq",
               rel=1e-5)),
    "Events/SampledDCMotor": Case(
        ("J.phi", "J.w", "L.i", "controller.y", "limiter.y"),
        Hybrid(lambda t: _hybrid("sampled_dc_motor_exact")(t),
               "the plant's matrix exponential between 1 ms samples, the PD law in Python")),
    "Events/SampledDCMotorC": Case(
        ("J.phi", "J.w", "L.i", "controller.y", "limiter.y"),
        Hybrid(lambda t: _hybrid("sampled_dc_motor_exact")(t),
               "the plant's matrix exponential between 1 ms samples, the PD law in Python")),
    "Events/MassOnEndStop": Case(
        ("mass.s", "mass.v", "stop.f", "stop.contact"),
        Hybrid(lambda t: _hybrid("mass_on_end_stop_exact")(t),
               "m a = F + f(s, v) of the gap law by hand, DOP853 at rtol 1e-12 piece by piece "
               "between the force law's switches", kind="SciPy integration")),
}
