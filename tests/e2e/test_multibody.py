"""MultiBody: composite bodies, redundant joints, equations of motion (issue 6).

Independent checks: the MSL Elementary.Pendulum/DoublePendulum Dymola results,
hand-written Lagrangians (double pendulum, heavy symmetric top) integrated by
scipy, energy conservation of the missile seeker gimbal, and its closed-loop
step response.
"""
from __future__ import annotations

import json
from pathlib import Path

import numpy as np
import pytest
import sympy as sp

from conftest import EXAMPLES, ROOT, mdlc

scipy_integrate = pytest.importorskip("scipy.integrate")

HERE = Path(__file__).parent / "multibody"
SEEKER = EXAMPLES / "MultiBody" / "MissileSeeker.mdl"
REFS = Path("/work/shared/reference-results")


def _check_json(path, *extra):
    proc = mdlc("check", path, "--json", *extra)
    assert proc.returncode == 0, proc.stderr
    return json.loads(proc.stdout)


def test_seeker_check_statistics():
    s = _check_json(SEEKER, "--model", "MissileSeeker")
    assert len(s["bodies"]) == 9
    assert [set(g) for g in s["composite_bodies"]] == [
        {"housing", "pitchConnectorA", "pitchConnectorB"},
        {"gimbalRing", "yawConnectorA", "yawConnectorB"},
        {"shaftA", "shaftB", "camera"}]
    assert s["removed_joints"] == ["pitchB", "yawB"]
    assert s["dof"] == 2
    mech_elec = {"pitchA.phi", "pitchA.w", "yawA.phi", "yawA.w", "pitchL.i", "yawL.i"}
    assert mech_elec <= set(s["states"])
    controller = set(s["states"]) - mech_elec
    assert controller == {"pitchController.x_I", "pitchController.x_D",
                          "yawController.x_I", "yawController.x_D"}
    text = mdlc("check", SEEKER, "--model", "MissileSeeker").stdout
    assert "composite bodies  3" in text and "removed joints    2: pitchB, yawB" in text
    assert "degrees of freedom 2" in text


def test_non_multibody_json_unchanged():
    s = _check_json(EXAMPLES / "Electrical" / "RLC.mdl")
    assert "bodies" not in s and "dof" not in s


def _seeker_energy(tmp_path, g):
    model = tmp_path / "SeekerFree.mdl"
    model.write_text(f"""model SeekerFree
  extends SeekerGimbal(g = {g}, w0_pitch = 1.5, w0_yaw = -2.5);
  annotation(experiment(StopTime = 10, Interval = 0.01, Tolerance = 1e-12));
end SeekerFree;
""")
    out = tmp_path / "free.csv"
    proc = mdlc("simulate", model, "-I", SEEKER.parent, "--quiet", "--output", out)
    assert proc.returncode == 0, proc.stderr
    from mdlc.resultfile import read_csv
    return read_csv(out)


def _col(res, name):
    return np.asarray(res.time if name == "time" else res.columns[name], float)


def test_seeker_kinetic_energy_conserved_without_gravity(tmp_path):
    res = _seeker_energy(tmp_path, 0)
    T = _col(res, "world.kineticEnergy")
    assert T[0] > 1e-4
    drift = np.max(np.abs(T - T[0])) / T[0]
    assert drift < 1e-6, drift
    # the motion is really 3D: both axes turn a lot, the yaw inertia seen by pitch varies
    assert np.ptp(_col(res, "pitchA.phi")) > 5 and np.ptp(_col(res, "yawA.phi")) > 5
    # the removed (redundant) joints follow the kept ones
    assert np.allclose(_col(res, "pitchB.phi"), _col(res, "pitchA.phi"))
    assert np.allclose(_col(res, "yawB.phi"), -_col(res, "yawA.phi"))


def test_seeker_total_energy_conserved_with_gravity(tmp_path):
    res = _seeker_energy(tmp_path, 9.80665)
    E = _col(res, "world.kineticEnergy") + _col(res, "world.potentialEnergy")
    T0 = _col(res, "world.kineticEnergy")[0]
    drift = np.max(np.abs(E - E[0])) / T0
    assert drift < 1e-6, drift
    assert np.ptp(_col(res, "world.potentialEnergy")) > 1e-4  # gravity does work


def _lagrange_rhs(T, V, q, qd):
    """q'' from a hand-written Lagrangian, by sympy's Euler-Lagrange equations."""
    n = len(q)
    L = T - V
    M = sp.Matrix(n, n, lambda i, j: sp.diff(T, qd[i], qd[j]))
    rest = sp.Matrix([sum(sp.diff(sp.diff(L, qd[i]), q[k]) * qd[k] for k in range(n))
                      - sp.diff(L, q[i]) for i in range(n)])
    fM = sp.lambdify([q, qd], M, "numpy")
    fr = sp.lambdify([q, qd], rest, "numpy")

    def rhs(_t, x):
        qq, ww = x[:n], x[n:]
        a = np.linalg.solve(np.asarray(fM(qq, ww), float), -np.asarray(fr(qq, ww), float).ravel())
        return np.concatenate([ww, a])
    return rhs


def _compare(res, names, rhs, x0, stop):
    t = _col(res, "time")
    sol = scipy_integrate.solve_ivp(rhs, (0, stop), x0, t_eval=t, method="DOP853",
                                    rtol=1e-12, atol=1e-12)
    assert sol.success
    worst = 0.0
    for k, name in enumerate(names):
        ours = _col(res, name)
        err = np.max(np.abs(ours - sol.y[k])) / max(1.0, np.max(np.abs(sol.y[k])))
        worst = max(worst, err)
    return worst


def test_double_pendulum_matches_hand_lagrangian(simulate):
    res = simulate(HERE / "PlanarDouble.mdl", "--tolerance", "1e-12")
    t1, t2, w1, w2 = sp.symbols("t1 t2 w1 w2")
    m1, l1c, J1, L1, m2, l2c, J2, g = 1.2, 0.4, 0.02, 0.7, 0.6, 0.25, 0.01, 9.80665
    x1, y1 = l1c * sp.cos(t1), l1c * sp.sin(t1)
    x2 = L1 * sp.cos(t1) + l2c * sp.cos(t1 + t2)
    y2 = L1 * sp.sin(t1) + l2c * sp.sin(t1 + t2)
    dt = lambda e: sp.diff(e, t1) * w1 + sp.diff(e, t2) * w2  # noqa: E731
    T = (m1 * (dt(x1) ** 2 + dt(y1) ** 2) + J1 * w1 ** 2
         + m2 * (dt(x2) ** 2 + dt(y2) ** 2) + J2 * (w1 + w2) ** 2) / 2
    V = g * (m1 * y1 + m2 * y2)
    rhs = _lagrange_rhs(T, V, [t1, t2], [w1, w2])
    err = _compare(res, ["rev1.phi", "rev2.phi", "rev1.w", "rev2.w"], rhs,
                   [0.3, -0.8, 0.5, 0.0], 5.0)
    assert err < 1e-6, err


def test_symmetric_top_matches_hand_lagrangian(simulate):
    res = simulate(HERE / "Top.mdl", "--tolerance", "1e-12")
    psi, th, ph, dpsi, dth, dph = sp.symbols("psi th ph dpsi dth dph")
    m, l, A, B, g = 0.5, 0.1, 2e-3, 1.2e-3, 9.80665
    Bp = B + m * l ** 2  # transverse inertia about the pivot
    T = A * (dph + dpsi * sp.sin(th)) ** 2 / 2 + Bp * (dth ** 2 + dpsi ** 2 * sp.cos(th) ** 2) / 2
    V = m * g * l * sp.sin(th)
    rhs = _lagrange_rhs(T, V, [psi, th, ph], [dpsi, dth, dph])
    err = _compare(res, ["precession.phi", "tilt.phi", "spin.phi",
                         "precession.w", "tilt.w", "spin.w"], rhs,
                   [0, 0.5, 0, 0.4, 0, 40], 3.0)
    assert err < 1e-6, err


@pytest.mark.parametrize("name", ["Pendulum", "DoublePendulum"])
def test_msl_elementary_reference(tmp_path, name):
    ref = REFS / name / f"{name}.csv"
    if not ref.exists():
        pytest.skip("reference results not available")
    out = tmp_path / f"{name}.csv"
    proc = mdlc("simulate", HERE / f"{name}.mdl", "--tolerance", "1e-9", "--quiet",
                "--output", out)
    assert proc.returncode == 0, proc.stderr
    cmp = mdlc("compare", out, ref)
    assert cmp.returncode == 0, cmp.stdout + cmp.stderr


def test_seeker_step_response_settles(simulate):
    res = simulate(SEEKER, "--model", "MissileSeeker")
    t = _col(res, "time")
    for name, ref in (("pitchA.phi", 0.2), ("yawA.phi", -0.15)):
        y = _col(res, name)
        late = t >= 1.5
        assert np.max(np.abs(y[late] - ref)) < 0.01 * abs(ref), name


@pytest.mark.parametrize("model, words", [
    ("Loop", ["closed kinematic loop", "j1", "j2", "j3", "{b1}", "not supported"]),
    ("Locked", ["over-constrains", "'j2'", "'j1'", "not parallel"]),
])
def test_unsupported_loops_are_reported(model, words):
    proc = mdlc("check", HERE / f"{model}.mdl")
    assert proc.returncode == 1
    for w in words:
        assert w in proc.stderr, proc.stderr
    assert "Traceback" not in proc.stderr


def test_msl_defaults_of_bodybox_and_fixedrotation(simulate):
    """MSL defaults: BodyBox width = height = length/20 (world.defaultWidthFraction),
    FixedRotation n = {1, 0, 0}. The box (length 0.5 along x) spins at 1 rad/s about z
    at its end, and a point mass of 1 kg sits 0.2 m along x of a frame turned by 90
    degrees about FixedRotation's default axis: about x it stays on the box's line
    (0.7 m from the axis; about z it would be at (0.5, 0.2)), so T = w^2/2 * (I_box +
    1 kg * 0.7^2) with the box's inertia about its end, m ((L^2 + w^2)/12 + L^2/4),
    m = 7700 L w^2."""
    res = simulate(HERE / "SpinningBox.mdl")
    L = 0.5
    w = L / 20
    m = 7700 * L * w * w
    inertia = m * ((L * L + w * w) / 12 + L * L / 4) + 1 * 0.7 ** 2
    T = _col(res, "world.kineticEnergy")
    assert np.allclose(T, 0.5 * inertia, rtol=1e-9), (T[0], 0.5 * inertia)
