"""A flat RC ladder in plain Modelica: N capacitor voltages and one scalar
equation each, no classes and no connections (the kind of model the issue's
peer figures were measured on). 1 ohm and 1 mF per section, a 10 Hz sine
source at the first node, every v_k(0) = 0; the same text is given to mdlc and
to every peer."""
from __future__ import annotations


def flat_ladder_modelica(n: int, name: str = "FlatLadder") -> str:
    lines = [f"model {name}", "  parameter Real R = 1;", "  parameter Real C = 1e-3;"]
    lines += [f"  Real v{k}(start = 0, fixed = true);" for k in range(1, n + 1)]
    lines.append("equation")
    source = "sin(2*3.141592653589793*10*time)"
    for k in range(1, n + 1):
        left = source if k == 1 else f"v{k - 1}"
        inflow = f"({left} - v{k})/R"
        outflow = f" - (v{k} - v{k + 1})/R" if k < n else ""
        lines.append(f"  C*der(v{k}) = {inflow}{outflow};")
    lines.append(f"end {name};")
    return "\n".join(lines) + "\n"
