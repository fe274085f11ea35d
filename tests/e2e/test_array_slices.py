"""Slices of component arrays in expressions and connect statements (MLS
10.5): R[:, 1] is column 1. Checked against Ohm's law by hand."""
from __future__ import annotations

GRID = """
model Grid
  // row k: R[k, 1] in series with R[k, 2], both rows across the source
  Electrical.Resistor R[2,2](R = {{1, 2}, {3, 4}});
  Electrical.ConstantVoltage src(V = 10);
  Electrical.Ground gnd;
  Real i_col1[2] = R[:, 1].i;
  Real v_row2[2] = R[2, :].v;
equation
  connect(R[:, 1].n, R[:, 2].p);
  connect(src.p, R[1, 1].p);
  connect(src.p, R[2, 1].p);
  connect(src.n, gnd.p);
  connect(R[1, 2].n, gnd.p);
  connect(R[2, 2].n, gnd.p);
end Grid;
"""


def test_column_slices_in_connect_and_in_expressions(tmp_path, simulate):
    path = tmp_path / "Grid.mdl"
    path.write_text(GRID)
    r = simulate(path, "--stop-time", "0.1")
    i1, i2 = 10 / (1 + 2), 10 / (3 + 4)  # the two rows in series
    for name, want in [("R[1,1].i", i1), ("R[1,2].i", i1), ("R[2,1].i", i2),
                       ("R[2,2].i", i2), ("i_col1[1]", i1), ("i_col1[2]", i2),
                       ("v_row2[1]", 3 * i2), ("v_row2[2]", 4 * i2)]:
        assert abs(float(r[name][-1]) - want) < 1e-9, name
