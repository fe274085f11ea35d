"""The stdlib contract of STDLIB.md (all of it except MultiBody and the event-driven
elements): every class exists under its path, with its ports, its parameters and their
defaults, its documented variables, a description string, and units on its variables."""
from __future__ import annotations

import pytest

from mdlc.elaborate import elaborate
from mdlc.library import Library, mdl_files, stdlib_dir
from mdlc.syntax import parse
from mdlc.units import check_units

from helpers import library_with

# class: (parameters = defaults, physical ports, signal ports {name: causality},
#         documented variables, conditional ports (enabled by the Boolean parameter))
E, T, R, H, B = "Electrical", "Translational", "Rotational", "Thermal", "Hydraulic"
TWO_PIN = ["p", "n"]
CONTRACT = {
    f"{E}.Resistor": ({"R": 1, "T_ref": 300.15, "alpha": 0, "useHeatPort": 0}, TWO_PIN, {},
                      ["v", "i", "LossPower"], {"useHeatPort": ["heatPort"]}),
    f"{E}.Conductor": ({"G": 1}, TWO_PIN, {}, ["v", "i"], {}),
    f"{E}.Capacitor": ({"C": 1}, TWO_PIN, {}, ["v", "i"], {}),
    f"{E}.Inductor": ({"L": 1}, TWO_PIN, {}, ["v", "i"], {}),
    f"{E}.Ground": ({}, ["p"], {}, [], {}),
    f"{E}.ConstantVoltage": ({"V": 1}, TWO_PIN, {}, ["v", "i"], {}),
    f"{E}.StepVoltage": ({"V": 1, "offset": 0, "startTime": 0}, TWO_PIN, {}, ["v", "i"], {}),
    f"{E}.SineVoltage": ({"V": 1, "f": 1, "phase": 0, "offset": 0, "startTime": 0}, TWO_PIN,
                         {}, ["v", "i"], {}),
    f"{E}.RampVoltage": ({"V": 1, "duration": 1, "offset": 0, "startTime": 0}, TWO_PIN, {},
                         ["v", "i"], {}),
    f"{E}.ConstantCurrent": ({"I": 1}, TWO_PIN, {}, ["v", "i"], {}),
    f"{E}.StepCurrent": ({"I": 1, "offset": 0, "startTime": 0}, TWO_PIN, {}, ["v", "i"], {}),
    f"{E}.SineCurrent": ({"I": 1, "f": 1, "phase": 0, "offset": 0, "startTime": 0}, TWO_PIN,
                         {}, ["v", "i"], {}),
    f"{E}.SignalVoltage": ({}, TWO_PIN, {"v": "input"}, ["i"], {}),
    f"{E}.SignalCurrent": ({}, TWO_PIN, {"i": "input"}, ["v"], {}),
    f"{E}.VoltageSensor": ({}, TWO_PIN, {"v": "output"}, [], {}),
    f"{E}.CurrentSensor": ({}, TWO_PIN, {"i": "output"}, [], {}),
    f"{E}.PotentialSensor": ({}, ["p"], {"phi": "output"}, [], {}),
    f"{E}.EMF": ({"k": 1}, ["p", "n", "flange"], {}, ["v", "i", "w"], {"useSupport": ["support"]}),
    f"{E}.IdealTransformer": ({"n": 1}, ["p1", "n1", "p2", "n2"], {}, ["v1", "i1", "v2", "i2"],
                              {}),
    f"{T}.Mass": ({"m": 1, "L": 0}, ["flange_a", "flange_b"], {}, ["s", "v", "a"], {}),
    f"{T}.Spring": ({"c": 1, "s_rel0": 0}, ["flange_a", "flange_b"], {}, ["s_rel", "f"], {}),
    f"{T}.Damper": ({"d": 0}, ["flange_a", "flange_b"], {}, ["s_rel", "v_rel", "f"], {}),
    f"{T}.SpringDamper": ({"c": 1, "d": 0, "s_rel0": 0}, ["flange_a", "flange_b"], {},
                          ["s_rel", "v_rel", "f"], {}),
    f"{T}.Fixed": ({"s0": 0}, ["flange"], {}, [], {}),
    f"{T}.Force": ({"useSupport": 0}, ["flange"], {"f": "input"}, [], {"useSupport": ["support"]}),
    f"{T}.ConstantForce": ({"f_constant": 1}, ["flange"], {}, [], {"useSupport": ["support"]}),
    f"{T}.PositionSensor": ({}, ["flange"], {"s": "output"}, [], {}),
    f"{T}.SpeedSensor": ({}, ["flange"], {"v": "output"}, [], {}),
    f"{T}.ForceSensor": ({}, ["flange_a", "flange_b"], {"f": "output"}, [], {}),
    f"{R}.Inertia": ({"J": 1}, ["flange_a", "flange_b"], {}, ["phi", "w", "a"], {}),
    f"{R}.Spring": ({"c": 1, "phi_rel0": 0}, ["flange_a", "flange_b"], {}, ["phi_rel", "tau"], {}),
    f"{R}.Damper": ({"d": 0}, ["flange_a", "flange_b"], {}, ["phi_rel", "w_rel", "tau"], {}),
    f"{R}.SpringDamper": ({"c": 1, "d": 0, "phi_rel0": 0}, ["flange_a", "flange_b"], {},
                          ["phi_rel", "w_rel", "tau"], {}),
    f"{R}.Fixed": ({"phi0": 0}, ["flange"], {}, [], {}),
    f"{R}.IdealGear": ({"ratio": 1, "useSupport": 0}, ["flange_a", "flange_b"], {}, [],
                       {"useSupport": ["support"]}),
    f"{R}.Torque": ({"useSupport": 0}, ["flange"], {"tau": "input"}, [],
                    {"useSupport": ["support"]}),
    f"{R}.ConstantTorque": ({"tau_constant": 1}, ["flange"], {}, [], {"useSupport": ["support"]}),
    f"{R}.TorqueStep": ({"stepTorque": 1, "offsetTorque": 0, "startTime": 0}, ["flange"], {},
                        [], {"useSupport": ["support"]}),
    f"{R}.AngleSensor": ({}, ["flange"], {"phi": "output"}, [], {}),
    f"{R}.SpeedSensor": ({}, ["flange"], {"w": "output"}, [], {}),
    f"{R}.TorqueSensor": ({}, ["flange_a", "flange_b"], {"tau": "output"}, [], {}),
    f"{H}.HeatCapacitor": ({"C": 1}, ["port"], {}, ["T"], {}),
    f"{H}.ThermalConductor": ({"G": 1}, ["port_a", "port_b"], {}, ["Q_flow", "dT"], {}),
    f"{H}.ThermalResistor": ({"R": 1}, ["port_a", "port_b"], {}, ["Q_flow", "dT"], {}),
    f"{H}.FixedTemperature": ({"T": 293.15}, ["port"], {}, [], {}),
    f"{H}.PrescribedTemperature": ({}, ["port"], {"T": "input"}, [], {}),
    f"{H}.FixedHeatFlow": ({"Q_flow": 0}, ["port"], {}, [], {}),
    f"{H}.PrescribedHeatFlow": ({}, ["port"], {"Q_flow": "input"}, [], {}),
    f"{H}.TemperatureSensor": ({}, ["port"], {"T": "output"}, [], {}),
    f"{B}.FixedPressure": ({"p": 101325}, ["port"], {}, [], {}),
    f"{B}.LaminarResistance": ({"R": 1}, ["port_a", "port_b"], {}, ["dp", "q"], {}),
    f"{B}.Capacitance": ({"C": 1}, ["port"], {}, ["p"], {}),
    f"{B}.Inertance": ({"I": 1}, ["port_a", "port_b"], {}, ["dp", "q"], {}),
    f"{B}.ConstantFlow": ({"q": 0}, ["port"], {}, [], {}),
    f"{B}.FlowSource": ({}, ["port"], {"q": "input"}, [], {}),
    f"{B}.PressureSource": ({}, ["port"], {"p": "input"}, [], {}),
    f"{B}.Pump": ({"D": 1}, ["port_a", "port_b", "flange"], {}, ["q", "w"], {}),
    f"{B}.Cylinder": ({"A": 1}, ["port", "flange"], {}, ["p", "q", "s", "v", "f"], {}),
    "Blocks.Constant": ({"k": 1}, [], {"y": "output"}, [], {}),
    "Blocks.Step": ({"height": 1, "offset": 0, "startTime": 0}, [], {"y": "output"}, [], {}),
    "Blocks.Sine": ({"amplitude": 1, "f": 1, "phase": 0, "offset": 0, "startTime": 0}, [],
                    {"y": "output"}, [], {}),
    "Blocks.Ramp": ({"height": 1, "duration": 1, "offset": 0, "startTime": 0}, [],
                    {"y": "output"}, [], {}),
    "Blocks.Gain": ({"k": 1}, [], {"u": "input", "y": "output"}, [], {}),
    "Blocks.Add": ({"k1": 1, "k2": 1}, [], {"u1": "input", "u2": "input", "y": "output"}, [], {}),
    "Blocks.Feedback": ({}, [], {"u1": "input", "u2": "input", "y": "output"}, [], {}),
    "Blocks.Product": ({}, [], {"u1": "input", "u2": "input", "y": "output"}, [], {}),
    "Blocks.Integrator": ({"k": 1, "y_start": 0}, [], {"u": "input", "y": "output"}, [], {}),
    "Blocks.FirstOrder": ({"k": 1, "T": 1, "y_start": 0}, [], {"u": "input", "y": "output"}, [],
                          {}),
    "Blocks.PI": ({"k": 1, "T": 1}, [], {"u": "input", "y": "output"}, [], {}),
    "Blocks.PID": ({"k": 1, "Ti": 1, "Td": 0.1, "Nd": 10}, [], {"u": "input", "y": "output"}, [],
                   {}),
    "Blocks.TransferFunction": ({"b[1]": 1, "a[1]": 1}, [],  # MSL defaults: y = u
                                {"u": "input", "y": "output"}, [], {}),
}
_LIB: list[Library] = []


def library() -> Library:
    if not _LIB:
        lib = Library()
        for f in mdl_files(stdlib_dir()):
            lib.add(parse(f.read_text(), str(f)))
        _LIB.append(lib)
    return _LIB[0]


@pytest.mark.parametrize("cls", sorted(CONTRACT))
def test_class_has_its_ports_parameters_and_variables(cls):
    params, ports, signals, variables, _ = CONTRACT[cls]
    flat = elaborate(library(), cls)  # as the top model: its own inputs may stay open
    assert sorted(p for p in flat.terminals if "." not in p and p in ports) == sorted(ports)
    for name, value in params.items():
        var = flat.variables[name]
        assert var.variability == "parameter", name
        assert var.value == pytest.approx(value), name
    for name, causality in signals.items():
        assert flat.variables[name].causality == causality, name
    for name in variables:
        assert flat.variables[name].variability == "continuous", name
    node = library().find(cls, library().root)
    assert node is not None and node.ast.description, f"{cls} needs a description string"


@pytest.mark.parametrize("cls", sorted(c for c, spec in CONTRACT.items() if spec[4]))
def test_conditional_ports_exist_only_when_enabled(cls):
    _, _, signals, _, conditional = CONTRACT[cls]
    for flag, ports in conditional.items():
        drive = "".join(f" Blocks.Constant c_{s};\n" for s, k in signals.items() if k == "input")
        conns = "".join(f" connect(c_{s}.y, x.{s});\n" for s, k in signals.items()
                        if k == "input")
        for on in (False, True):
            text = (f"model W\n {cls} x({flag} = {'true' if on else 'false'});\n{drive}"
                    f"equation\n{conns}end W;")
            flat = elaborate(library_with(text), "W")
            for p in ports:
                assert (f"x.{p}" in flat.terminals) == on, (cls, p, on)


@pytest.mark.parametrize("cls", sorted(CONTRACT))
def test_variables_carry_units_and_equations_are_consistent(cls):
    """Every continuous variable of a physical class has a unit, and the class's own
    equations pass the unit check."""
    flat = elaborate(library(), cls)
    if not cls.startswith("Blocks."):
        missing = [n for n, v in flat.variables.items()
                   if v.variability == "continuous" and not v.unit]
        assert not missing, f"{cls}: no unit on {missing}"
    assert check_units(flat, kinds=("user", "terminal")) == []
