"""MSL-style components (plain equations on connector variables, no `branches`) on the
linear-graph method: which edges they become, how those are classified, and the MLS 9.2
equations for connectors that define no energy domain."""
from __future__ import annotations

import pytest

from mdlc.ir.flat import REFERENCE, ElementKind
from mdlc.ir.source import MdlcError

from helpers import compiled

PIN = """
connector Pin
  Real v(unit = "V");
  flow Real i(unit = "A");
end Pin;
model Ground
  Pin p;
equation
  p.v = 0;
end Ground;
"""


def flat_of(text: str):
    return compiled(text, "M", "flat").flat


def edges_of(flat, component: str):
    return [e for e in flat.edges if e.component == component]


@pytest.mark.parametrize("equations", [
    "v = p.v - n.v; 0 = p.i + n.i; i = p.i;",       # MSL's OnePort
    "p.v - n.v = v; p.i = i; n.i = -i;",            # other sides, the second flow by w
    "v = -(n.v - p.v); -i = n.i; p.i + n.i = 0;",   # the same with other signs
])
def test_two_terminal_form_becomes_one_edge(equations):
    flat = flat_of(PIN + f"""
model Cap
  Pin p; Pin n; Real v(start = 1); Real i; parameter Real C = 1;
equation
  {equations}
  i = C*der(v);
end Cap;
model M
  Cap c; Ground g;
equation
  connect(c.n, g.p);
end M;""")
    (edge,) = edges_of(flat, "c")
    assert (edge.from_terminal, edge.to_terminal, edge.across, edge.through) == \
        ("c.p", "c.n", "c.v", "c.i")
    assert edge.kind == ElementKind.ACROSS_STORE
    # the three equations of the form are replaced by the edge; the constitutive one stays
    assert [e.origin for e in flat.equations].count("c") == 1


def test_reversed_orientation_follows_the_across_definition():
    """PartialCompliant: phi_rel = flange_b.phi - flange_a.phi, flange_b.tau = tau:
    the edge runs flange_b -> flange_a."""
    flat = flat_of("""
connector Flange
  Real phi(unit = "rad");
  flow Real tau(unit = "N.m");
end Flange;
model Spring
  Flange flange_a; Flange flange_b; Real phi_rel; Real tau; parameter Real c = 1;
equation
  phi_rel = flange_b.phi - flange_a.phi;
  flange_b.tau = tau;
  flange_a.tau = -tau;
  tau = c*phi_rel;
end Spring;
model M
  Spring s;
end M;""")
    (edge,) = edges_of(flat, "s")
    assert (edge.from_terminal, edge.to_terminal) == ("s.flange_b", "s.flange_a")


def test_inconsistent_flow_signs_are_not_a_two_terminal_element():
    """i = p.i with n.i = i is no element (both flows into it): each pin gets its own
    terminal edge, and the equations stay as written."""
    flat = flat_of(PIN + """
model Odd
  Pin p; Pin n; Real v; Real i;
equation
  v = p.v - n.v; i = p.i; n.i = i; v = 2*i;
end Odd;
model M
  Odd o; Ground g;
equation
  connect(o.n, g.p);
end M;""")
    edges = edges_of(flat, "o")
    assert sorted((e.from_terminal, e.to_terminal, e.across, e.through) for e in edges) == [
        ("o.n", REFERENCE, "o.n.v", "o.n.i"), ("o.p", REFERENCE, "o.p.v", "o.p.i")]
    assert [e.origin for e in flat.equations].count("o") == 4


def test_element_classes_of_msl_style_components():
    flat = flat_of(PIN + """
partial model OnePort
  Pin p; Pin n; Real v; Real i;
equation
  v = p.v - n.v; 0 = p.i + n.i; i = p.i;
end OnePort;
model Ind  extends OnePort; equation der(i) = v; end Ind;
model Src  extends OnePort; equation v = 10; end Src;
model Res  extends OnePort; equation v = 2*i; end Res;
model M
  Ind l; Src s; Res r; Ground g;
equation
  connect(s.p, r.p); connect(r.n, l.p); connect(l.n, s.n); connect(s.n, g.p);
end M;""")
    kinds = {e.component: e.kind for e in flat.edges}
    assert kinds == {"l": ElementKind.THROUGH_STORE, "s": ElementKind.ACROSS_DRIVER,
                     "r": ElementKind.DISSIPATOR, "g": ElementKind.ACROSS_DRIVER}


def test_one_port_store_through_an_alias_names_its_state():
    """`T = port.T; C*der(T) = port.Q_flow`: the terminal edge is an across store and
    T (not port.T) is the state the normal tree prefers."""
    c = compiled("""
connector HeatPort
  Real T(unit = "K");
  flow Real Q_flow(unit = "W");
end HeatPort;
model Mass
  HeatPort port; Real T(start = 300, fixed = true); parameter Real C = 2;
equation
  T = port.T; C*der(T) = port.Q_flow;
end Mass;
model Wall
  HeatPort port_a; HeatPort port_b; Real Q; Real dT;
equation
  dT = port_a.T - port_b.T; port_a.Q_flow = Q; port_b.Q_flow = -Q; Q = 0.5*dT;
end Wall;
model M
  Mass a(T(start = 400)); Mass b; Wall w;
equation
  connect(a.port, w.port_a); connect(w.port_b, b.port);
end M;""", "M", "equations")
    (edge,) = edges_of(c.flat, "a")
    assert (edge.kind, edge.state, edge.to_terminal) == (ElementKind.ACROSS_STORE, "a.T",
                                                        REFERENCE)
    assert c.equations.state_priority["a.T"] < c.equations.state_priority.get("w.dT", 99)


def test_domains_are_identified_by_variables_and_units():
    """A connector of another library with the same variables and units (and a copy
    `Flange_b` of `Flange_a`) is one domain; other units are another."""
    flat = flat_of(PIN + """
connector OtherPin
  Real v(unit = "V");
  flow Real i(unit = "A");
end OtherPin;
connector Weird
  Real v(unit = "m");
  flow Real i(unit = "A");
end Weird;
model A Pin p; equation p.v = 0; end A;
model B OtherPin p; equation p.i = 0; end B;
model C Weird p; equation p.v = 0; end C;
model M
  A a; B b; C c; Electrical.Ground g;
equation
  connect(a.p, b.p); connect(b.p, g.p);
end M;""")
    t = flat.terminals
    assert t["a.p"].domain is t["b.p"].domain is t["g.p"].domain
    assert t["c.p"].domain is not t["a.p"].domain
    with pytest.raises(MdlcError, match="cannot connect"):
        flat_of(PIN + """
connector Weird
  Real v(unit = "m");
  flow Real i(unit = "A");
end Weird;
model C Weird p; equation p.v = 0; end C;
model M
  C c; Ground g;
equation
  connect(c.p, g.p);
end M;""")


TWO_FLOWS = """
connector Port
  Real e;
  flow Real f1;
  flow Real f2;
end Port;
model Part
  Port c;
equation
  c.e = 1;
end Part;
model Box "a composite: its port is outside in its own connect"
  Port c;
  Part part;
equation
  connect(c, part.c);
end Box;
"""


def _equations_text(flat) -> set[str]:
    from mdlc.ir.expr import to_text
    return {f"{to_text(e.lhs)} = {to_text(e.rhs)}" for e in flat.equations
            if e.kind == "connect"}


def test_connectors_with_two_flows_get_the_mls_equations():
    flat = flat_of(TWO_FLOWS + """
model M
  Part a; Part b; Box box; Part lone;
equation
  connect(a.c, b.c); connect(b.c, box.c);
end M;""")
    assert _equations_text(flat) == {
        # the set {a.c, b.c, box.c}, all inside: equal potentials, flows summing to zero
        "a.c.e = b.c.e", "a.c.e = box.c.e",
        "0 = a.c.f1 + b.c.f1 + box.c.f1", "0 = a.c.f2 + b.c.f2 + box.c.f2",
        # inside Box, its own port box.c is outside (minus), its part's port inside
        "box.c.e = box.part.c.e",
        "0 = -box.c.f1 + box.part.c.f1", "0 = -box.c.f2 + box.part.c.f2",
        # an unconnected part's flows are zero; its potential is left to the part
        "0 = lone.c.f1", "0 = lone.c.f2"}


def test_stream_connector_is_refused_at_its_declaration():
    with pytest.raises(MdlcError, match="stream connectors are not supported") as err:
        flat_of("""
connector FluidPort
  Real p;
  flow Real m_flow;
  stream Real h_outflow;
end FluidPort;
model Pipe FluidPort a; equation a.p = 1; end Pipe;
model M Pipe pipe; end M;""")
    assert err.value.diagnostics[0].span.line == 5


def test_connector_without_equations_names_component_and_connector():
    text = PIN + """
model Probe Pin p; Real x; equation x = 1; end Probe;
model M
  Probe probe; Ground g;
equation
  connect(probe.p, g.p);
end M;"""
    with pytest.raises(MdlcError, match="component 'probe' has no equations for its "
                                        "connector 'probe.p'") as err:
        flat_of(text)
    # at the user's declaration `Probe probe;` in M
    assert err.value.diagnostics[0].span.line == text.splitlines().index("  Probe probe; Ground g;") + 1


def test_sliding_mass_with_length_is_an_across_store_on_both_flanges():
    """MSL's Mass: flange_a.s = s - L/2, flange_b.s = s + L/2 (L a parameter) tie both
    flanges to s, whose derivative enters m*der(v) = flange_a.f + flange_b.f."""
    flat = flat_of("""
connector Flange
  Real s(unit = "m");
  flow Real f(unit = "N");
end Flange;
model Mass
  parameter Real m = 1; parameter Real L = 0.2;
  Flange flange_a; Flange flange_b; Real s; Real v;
equation
  flange_a.s = s - L/2; flange_b.s = s + L/2; v = der(s); m*der(v) = flange_a.f + flange_b.f;
end Mass;
model M
  Mass mass;
end M;""")
    assert sorted((e.from_terminal, e.kind, e.state) for e in edges_of(flat, "mass")) == [
        ("mass.flange_a", ElementKind.ACROSS_STORE, "mass.s"),
        ("mass.flange_b", ElementKind.ACROSS_STORE, "mass.s")]


def test_signal_driven_source_is_recognized_and_an_across_driver():
    """MSL's SignalVoltage: its across u is the input v of the component."""
    flat = flat_of(PIN + """
model SignalVoltage
  Pin p; Pin n; input Real v; Real i;
equation
  v = p.v - n.v; 0 = p.i + n.i; i = p.i;
end SignalVoltage;
model M
  SignalVoltage s; Ground g;
equation
  s.v = 3; connect(s.n, g.p);
end M;""")
    (edge,) = edges_of(flat, "s")
    assert (edge.from_terminal, edge.to_terminal, edge.across, edge.kind) == \
        ("s.p", "s.n", "s.v", ElementKind.ACROSS_DRIVER)


def test_under_determined_model_names_the_unbalanced_component():
    """A one-port without its constitutive equation: the structural error says
    which component breaks the local balance (3 equations where 4 are needed)."""
    text = PIN + """
partial model OnePort
  Pin p; Pin n; Real v; Real i;
equation
  v = p.v - n.v; 0 = p.i + n.i; i = p.i;
end OnePort;
model Empty extends OnePort; end Empty;
model Res extends OnePort; equation v = 2*i; end Res;
model M
  Empty e; Res r; Ground g;
equation
  connect(e.p, r.p); connect(e.n, r.n); connect(r.n, g.p);
end M;"""
    with pytest.raises(MdlcError, match="under-determined") as err:
        compiled(text, "M", "causal")
    line = text.splitlines().index("  Empty e; Res r; Ground g;") + 1
    notes = err.value.diagnostics[0].notes
    assert any(f"test.mdl:{line}:" in n and "component 'e' (Empty) has 3 equations, a "
               "balanced one 4" in n for n in notes), notes
    assert not any("'r'" in n or "'g'" in n for n in notes if n.startswith("unbalanced"))
