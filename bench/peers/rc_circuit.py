"""The RC circuit benchmark as plain, self-contained Modelica for the peer
compilers: small Pin/Resistor/Capacitor/source classes and N explicit sections
(no library, no component arrays, so every peer reads the same flat text)."""
from __future__ import annotations

CLASSES = """connector Pin
  Real v;
  flow Real i;
end Pin;

model Resistor
  parameter Real R = 1;
  Pin p;
  Pin n;
equation
  p.v - n.v = R*p.i;
  p.i + n.i = 0;
end Resistor;

model Capacitor
  parameter Real C = 1;
  Real v(start = 0, fixed = true);
  Pin p;
  Pin n;
equation
  v = p.v - n.v;
  C*der(v) = p.i;
  p.i + n.i = 0;
end Capacitor;

model SineVoltage
  parameter Real f = 10;
  Pin p;
  Pin n;
equation
  p.v - n.v = sin(2*3.141592653589793*f*time);
  p.i + n.i = 0;
end SineVoltage;

model Ground
  Pin p;
equation
  p.v = 0;
end Ground;
"""


def rc_circuit_modelica(n: int, name: str = "RCCircuit") -> str:
    """R_k = 1/k, C_k = 1/k^2, v_k(0) = k; 10 Hz sine source; grounded."""
    lines = [CLASSES, f"model {name}", "  SineVoltage source(f = 10);", "  Ground ground;"]
    for k in range(1, n + 1):
        lines.append(f"  Resistor R{k}(R = {1.0 / k!r});")
        lines.append(f"  Capacitor C{k}(C = {1.0 / (k * k)!r}, v(start = {float(k)!r}, fixed = true));")
    lines.append("equation")
    lines.append("  connect(source.p, R1.p);")
    lines.append("  connect(source.n, ground.p);")
    for k in range(1, n + 1):
        lines.append(f"  connect(R{k}.n, C{k}.p);")
        lines.append(f"  connect(C{k}.n, ground.p);")
        if k < n:
            lines.append(f"  connect(R{k}.n, R{k + 1}.p);")
    lines.append(f"end {name};")
    return "\n".join(lines) + "\n"
