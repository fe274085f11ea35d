"""End-to-end: models built from a small MSL-style library (tests/e2e/mls_style/lib:
connectors with plain variables, components with plain equations, no `branches`),
simulated and checked against analytic solutions and conservation laws.

Errors are peak-normalised: max |y - y_exact| / max |y_exact|.
"""
from __future__ import annotations

import json
import os
from pathlib import Path

import numpy as np
import pytest

from conftest import mdlc

HERE = Path(__file__).parent / "mls_style"
LIB = HERE / "lib"


def peak_error(y, exact) -> float:
    return float(np.max(np.abs(y - exact)) / np.max(np.abs(exact)))


def run(simulate, name: str, *flags: str):
    return simulate(HERE / f"{name}.mdl", "-I", LIB, *flags)


def check_json(name: str) -> dict:
    proc = mdlc("check", HERE / f"{name}.mdl", "-I", LIB, "--json")
    assert proc.returncode == 0, proc.stderr
    return json.loads(proc.stdout)


def test_rc_discharge(simulate):
    res = run(simulate, "RC", "--tolerance", "1e-9")
    # R = 2, C = 0.5: v(t) = 3 exp(-t/(RC)), RC = 1
    assert peak_error(res["C.v"], 3 * np.exp(-res.time)) < 1e-6
    # the connection equations: equal potentials, Kirchhoff's current law
    assert np.max(np.abs(res["C.p.v"] - res["R.p.v"])) < 1e-12
    assert np.max(np.abs(res["C.p.i"] + res["R.p.i"])) < 1e-9
    assert np.max(np.abs(res["G.p.v"])) == 0


def test_rc_normal_tree_picks_the_capacitor_voltage():
    info = check_json("RC")
    for key in ("components", "nodes", "edges", "graph_components", "branches", "chords",
                "states", "equations", "algebraic_loops"):
        assert key in info
    assert info["states"] == ["C.v"] and info["dependent_stores"] == []
    # R and C become one edge each, the ground a terminal edge: 3 edges, 2 nodes + datum
    assert (info["edges"], info["nodes"], info["branches"], info["chords"]) == (3, 3, 2, 1)


def test_parallel_capacitors_one_state_one_dependent_store(simulate):
    info = check_json("ParallelCapacitors")
    assert info["states"] == ["C1.v"] and info["dependent_stores"] == ["C2.v"]
    res = run(simulate, "ParallelCapacitors", "--tolerance", "1e-9")
    # one RC with C = C1 + C2 = 1, R = 4
    assert peak_error(res["C1.v"], 2 * np.exp(-res.time / 4)) < 1e-6
    assert np.max(np.abs(res["C2.v"] - res["C1.v"])) < 1e-9


def test_series_rlc_step(simulate):
    res = run(simulate, "RLC", "--tolerance", "1e-10")
    # V = 1, R = 0.5, L = 1, C = 0.25: alpha = R/(2L), w0^2 = 1/(LC), underdamped
    t = res.time
    alpha, wd = 0.25, np.sqrt(4 - 0.25 ** 2)
    v = 1 - np.exp(-alpha * t) * (np.cos(wd * t) + alpha / wd * np.sin(wd * t))
    assert peak_error(res["C.v"], v) < 1e-6
    # the loop current: i = C dv/dt
    i = 0.25 * np.exp(-alpha * t) * (alpha ** 2 / wd + wd) * np.sin(wd * t)
    assert peak_error(res["L.i"], i) < 1e-6


def test_two_inertias_and_a_spring(simulate):
    res = run(simulate, "TwoInertias", "--tolerance", "1e-10")
    t = res.time
    # J1 = 2 at w = 3, J2 = 1 at rest, c = 6: momentum J1*w1 + J2*w2 = 6 is kept, the
    # relative angle oscillates at w = sqrt(c (J1 + J2)/(J1 J2)) = 3 from speed -3
    assert np.max(np.abs(2 * res["J1.w"] + res["J2.w"] - 6)) < 1e-7
    assert peak_error(res["S.phi_rel"], -np.sin(3 * t)) < 1e-6
    assert np.max(np.abs(res["energy"] - 9)) < 1e-6
    # the flanges of the connection have one angle, their torques sum to zero
    assert np.max(np.abs(res["J1.flange_b.phi"] - res["S.flange_a.phi"])) < 1e-12
    assert np.max(np.abs(res["J1.flange_b.tau"] + res["S.flange_a.tau"])) < 1e-9


def test_thermal_equalization(simulate):
    res = run(simulate, "ThermalPair", "--tolerance", "1e-10")
    t = res.time
    # C1 = 2 at 400 K, C2 = 3 at 300 K, G = 0.5: the difference decays at G (1/C1 + 1/C2)
    diff = 100 * np.exp(-0.5 * (1 / 2 + 1 / 3) * t)
    assert peak_error(res["H1.T"] - res["H2.T"], diff) < 1e-6
    assert np.max(np.abs(res["energy"] - (2 * 400 + 3 * 300))) < 1e-6
    assert res["H1.T"][-1] == pytest.approx(340, abs=0.01)  # (C1 T1 + C2 T2)/(C1 + C2)
    assert res["H2.T"][-1] == pytest.approx(340, abs=0.01)


def test_msl_style_capacitor_with_mdlc_resistor_and_ground(simulate):
    info = check_json("Mixed")
    assert info["states"] == ["C.v"] and len(info["graph_components"]) == 1
    res = run(simulate, "Mixed", "--tolerance", "1e-9")
    assert peak_error(res["C.v"], 3 * np.exp(-res.time)) < 1e-6
    assert np.max(np.abs(res["C.i"] + res["R.i"])) < 1e-9


def test_unconnected_pin_carries_no_current(simulate):
    res = run(simulate, "Unconnected", "--stop-time", "0.1")
    # R.n is connected to nothing: its flow is zero, so no current anywhere
    for name in ("R.n.i", "R.p.i", "V.i"):
        assert np.max(np.abs(res[name])) < 1e-12
    assert np.max(np.abs(res["R.n.v"] - 5)) < 1e-12  # no drop across R


def test_connector_with_two_flows(simulate):
    res = run(simulate, "TwoFlows", "--stop-time", "0.1")
    # MLS 9.2: L.c.e = S.c.e = E = 2; L.c.f1 = e/R1 = 0.5; each flow sums to zero;
    # the source splits f1 = 3 f2
    assert res["L.c.e"][0] == pytest.approx(2)
    assert res["L.c.f1"][0] == pytest.approx(0.5)
    assert res["S.c.f1"][0] == pytest.approx(-0.5)
    assert res["S.c.f2"][0] == pytest.approx(-0.5 / 3)
    assert res["L.c.f2"][0] == pytest.approx(0.5 / 3)


def test_connector_without_equations_is_reported_at_the_users_line(tmp_path):
    model = tmp_path / "ProbeUse.mdl"
    model.write_text("model ProbeUse\n  MslStyle.Electrical.Ground G;\n"
                     "  MslStyle.Electrical.Probe P;\nequation\n  connect(P.p, G.p);\n"
                     "end ProbeUse;\n")
    proc = mdlc("check", model, "-I", LIB)
    assert proc.returncode != 0
    assert f"{model}:3:" in proc.stderr
    assert "component 'P' has no equations for its connector 'P.p'" in proc.stderr
    assert "Traceback" not in proc.stderr


def test_rigidly_joined_inertias_are_one_mass(simulate):
    """J1.flange_b on J2.flange_a: one terminal edge of the pair is forced out of the
    tree, so J2's angle is a dependent store; with mdlc's Rotational.Fixed at the
    spring's other end the pair swings at w = sqrt(c/(J1 + J2)) = 2."""
    info = check_json("RigidInertias")
    assert info["dependent_stores"] == ["J2.phi"] and len(info["states"]) == 2
    res = run(simulate, "RigidInertias", "--tolerance", "1e-10")
    assert peak_error(res["J1.phi"], np.cos(2 * res.time)) < 1e-6
    assert np.max(np.abs(res["J2.phi"] - res["J1.phi"])) < 1e-9


REFS = Path(os.environ.get("MDLC_REFERENCE_RESULTS", "/work/shared/reference-results"))


def test_cauer_low_pass_tree_as_with_branches_components():
    """Built from MSL-style components, the filter's normal tree is that of the
    `branches` version in examples/: 5 states of 7 stores, C3 and C5 dependent."""
    info = check_json("CauerLowPass")
    assert info["states"] == ["C1.v", "L1.i", "C2.v", "L2.i", "C4.v"]
    assert info["dependent_stores"] == ["C3.v", "C5.v"]


@pytest.mark.skipif(not (REFS / "CauerLowPassAnalog").is_dir(),
                    reason=f"MSL reference results not found at {REFS}")
def test_cauer_low_pass_matches_the_msl_reference(tmp_path):
    case = REFS / "CauerLowPassAnalog"
    signals = [s for s in (case / "comparisonSignals.txt").read_text().split() if s != "time"]
    out = tmp_path / "cauer.csv"
    proc = mdlc("simulate", HERE / "CauerLowPass.mdl", "-I", LIB, "--quiet", "--output", out)
    assert proc.returncode == 0, proc.stderr
    proc = mdlc("compare", out, case / "CauerLowPassAnalog.csv", "--vars", ",".join(signals))
    assert f"compare: {len(signals)} passed, 0 failed" in proc.stdout, proc.stdout + proc.stderr


def test_a_balanced_component_may_leave_a_connector_to_its_connections(tmp_path, simulate):
    """MLS 9.2 with a component M whose third connector appears in none of its own
    equations (M is balanced: 3 equations, 6 unknowns less 3 flows): the connection
    set {m.c1, m.c2, m.c3} gives c3.e = c1.e = 2 and c3.f = -(3 + 4)."""
    model = tmp_path / "LeftToConnections.mdl"
    model.write_text(
        "model LeftToConnections\n  connector C\n    Real e;\n    flow Real f;\n  end C;\n"
        "  model M\n    C c1, c2, c3;\n  equation\n    c1.e = 2.0;\n    c1.f = 3.0;\n"
        "    c2.f = 4.0;\n  end M;\n  M m;\nequation\n  connect(m.c1, m.c2);\n"
        "  connect(m.c2, m.c3);\n  annotation(experiment(StopTime = 0.1, Interval = 0.1));\n"
        "end LeftToConnections;\n")
    res = simulate(model)
    assert res["m.c3.e"][-1] == pytest.approx(2.0) and res["m.c2.e"][-1] == pytest.approx(2.0)
    assert res["m.c3.f"][-1] == pytest.approx(-7.0)
