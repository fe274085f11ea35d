"""Translation statistics (`mdlc check`, `--json`) and the Graphviz system graph.

The JSON keys are a public contract: components, nodes, edges,
graph_components, branches, chords, states, equations, algebraic_loops,
zero_crossings, time_events, when_clauses, discrete.
"""
from __future__ import annotations

from .driver import Compilation
from .ir import expr as fx


def translation_stats(c: Compilation) -> dict:
    assert c.flat and c.graph and c.equations and c.causal
    g, eqs, cm = c.graph, c.equations, c.causal
    used_nodes = {n for comp in g.components for n in comp.nodes}
    per_domain: dict[str, int] = {}
    for comp in g.components:
        per_domain[comp.domain.name] = per_domain.get(comp.domain.name, 0) + 1
    loops = [len(b.unknowns) for b in cm.blocks if b.solution is None]
    return {
        "model": cm.name,
        "components": len(c.flat.components),
        "nodes": len(used_nodes),
        "edges": len(g.edges),
        "graph_components": per_domain,
        "branches": len(eqs.tree.branches) if eqs.tree else 0,
        "chords": len(eqs.tree.chords) if eqs.tree else 0,
        "states": [fx.to_text(s.var) for s in cm.states],
        "dependent_stores": list(eqs.tree.dependent_stores) if eqs.tree else [],
        "equations": len(eqs.equations),
        "variables": len(cm.outputs),
        "algebraic_loops": loops,
        "initial_equations": len(eqs.initial_equations),
        "warnings": [d.format() for d in c.warnings],
        "replaceables": [_choice_cost(ch, c) for ch in c.flat.replaceables],
        **_event_stats(c),
        **_multibody_stats(c),
    }


def _event_stats(c: Compilation) -> dict:
    """Relations watched for zero crossings, sample() time events, when-clauses
    and the discrete variables (all zero/empty for a continuous model)."""
    info = c.causal.events if c.causal else None
    discrete = [n for n, v in c.flat.variables.items() if v.variability == "discrete"] \
        if c.flat else []
    return {
        "zero_crossings": len(info.relations) if info is not None else 0,
        "time_events": len(info.samples) if info is not None else 0,
        "when_clauses": len(info.whens) if info is not None else 0,
        "discrete": discrete,
    }


def _multibody_stats(c: Compilation) -> dict:
    """MultiBody models only: bodies, composite bodies (member lists), removed
    (redundant) joints and degrees of freedom, from the multibody stage."""
    mb = c.flat.multibody if c.flat else None
    if mb is None:
        return {}
    return {"bodies": list(mb.bodies), "composite_bodies": [list(g) for g in mb.composite_bodies],
            "removed_joints": list(mb.removed_joints), "dof": mb.dof}


def _choice_cost(choice, c: Compilation) -> dict:
    """What the class chosen for a replaceable part costs: its states,
    equations and algebraic loops (the part's share of the whole model)."""
    assert c.equations and c.causal
    inside = lambda name: name == choice.path or name.startswith(choice.path + ".")  # noqa: E731
    loops = [len(b.unknowns) for b in c.causal.blocks
             if b.solution is None and any(inside(v.name) for v in b.unknowns)]
    return {
        "path": choice.path, "default": choice.default, "chosen": choice.chosen,
        "redeclared": choice.redeclared,
        "states": sum(inside(st.name) for st in c.causal.states),
        "equations": sum(inside(e.origin) for e in c.equations.equations),
        "algebraic_loops": loops,
    }


def format_stats(s: dict) -> str:
    domains = ", ".join(f"{n} {d}" for d, n in s["graph_components"].items()) or "none"
    loops = s["algebraic_loops"]
    states = s["states"]
    shown = ", ".join(states[:12]) + (f", ... ({len(states) - 12} more)" if len(states) > 12
                                      else "")
    lines = [
        f"model {s['model']}: ok",
        f"  components        {s['components']}",
        f"  nodes             {s['nodes']}",
        f"  edges             {s['edges']}",
        f"  graph components  {domains}",
        f"  tree branches     {s['branches']}",
        f"  chords            {s['chords']}",
        f"  states            {len(states)}" + (f": {shown}" if states else ""),
    ]
    if s["dependent_stores"]:
        lines.append(f"  dependent stores  {', '.join(s['dependent_stores'])}")
    lines += [
        f"  equations         {s['equations']}",
        f"  variables         {s['variables']}",
        f"  algebraic loops   {len(loops)}" + (f" (sizes {', '.join(map(str, loops))})"
                                              if loops else ""),
    ]
    if s["zero_crossings"] or s["time_events"] or s["when_clauses"] or s["discrete"]:
        lines.append(f"  events            {s['zero_crossings']} zero crossings, "
                     f"{s['time_events']} time events (sample), {s['when_clauses']} "
                     f"when-clauses, {len(s['discrete'])} discrete variables")
    if "bodies" in s:
        groups = "; ".join("{" + ", ".join(g) + "}" for g in s["composite_bodies"])
        lines += [
            f"  bodies            {len(s['bodies'])}" + (f": {', '.join(s['bodies'])}"
                                                        if s["bodies"] else ""),
            f"  composite bodies  {len(s['composite_bodies'])}" + (f": {groups}" if groups
                                                                   else ""),
            f"  removed joints    {len(s['removed_joints'])}" + (
                f": {', '.join(s['removed_joints'])} (redundant)" if s["removed_joints"] else ""),
            f"  degrees of freedom {s['dof']}",
        ]
    for r in s.get("replaceables", []):
        how = "redeclared" if r["redeclared"] else "default"
        lines.append(f"  replaceable       {r['path']}: {r['chosen']} ({how}; {r['states']} states,"
                     f" {r['equations']} equations, {len(r['algebraic_loops'])} loops)")
    return "\n".join(lines)


def graph_dot(c: Compilation) -> str:
    """The system graph in Graphviz: tree branches bold, chords dashed."""
    assert c.graph and c.equations and c.equations.tree
    g = c.graph
    in_tree = set(c.equations.tree.branches)

    def q(text: str) -> str:
        return '"' + text.replace("\\", "\\\\").replace('"', '\\"') + '"'
    out = [f"digraph {q(c.model_name)} {{", "  rankdir=LR;", "  node [shape=circle];"]
    for k, node in enumerate(g.nodes):
        label = f"{node.domain.name} reference" if node.is_reference else \
            "\\n".join(node.terminals[:4]) + ("\\n..." if len(node.terminals) > 4 else "")
        shape = "doublecircle" if node.is_reference else "circle"
        out.append(f"  n{k} [label={q(label)}, shape={shape}];")
    for k, ge in enumerate(g.edges):
        e = ge.edge
        style = "bold" if k in in_tree else "dashed"
        label = f"{e.component} ({e.kind.name.lower().replace('_', ' ')})"
        out.append(f"  n{ge.from_node} -> n{ge.to_node} [label={q(label)}, style={style}];")
    out.append("}")
    return "\n".join(out) + "\n"


def emit_text(c: Compilation, what: str) -> str:
    """Readable dumps of each IR for `mdlc check --emit`."""
    if what == "flat":
        f = c.flat
        assert f
        lines = [f"model {f.name}"]
        for v in f.variables.values():
            extra = f" = {fx.to_text(v.binding)}" if v.binding is not None else ""
            lines.append(f"  {v.variability} {v.type} {v.name}{extra};")
        lines += [f"  edge {e.component}: {e.across}, {e.through} : {e.from_terminal} -> "
                  f"{e.to_terminal} [{e.kind.name.lower()}]" for e in f.edges]
        lines += [f"  connect({cn.a}, {cn.b});" for cn in f.connections]
        lines.append("equation")
        lines += [f"  {fx.to_text(e.lhs)} = {fx.to_text(e.rhs)};" for e in f.equations]
        lines += _events_text(f.events)
        return "\n".join(lines) + "\n"
    if what == "equations":
        eqs = c.equations
        assert eqs
        return "\n".join(f"{e.kind:10s} {fx.to_text(e.lhs)} = {fx.to_text(e.rhs)}"
                         for e in eqs.equations) + "\n"
    if what == "causal":
        cm = c.causal
        assert cm
        lines = [f"states: {', '.join(fx.to_text(s.var) for s in cm.states)}"]
        if cm.memory:
            lines.append(f"event memory: {', '.join(cm.memory)}")
        for k, b in enumerate(cm.blocks, 1):
            unknowns = ", ".join(fx.to_text(v) for v in b.unknowns)
            if b.solution is not None:
                lines.append(f"block {k}: {unknowns} := {fx.to_text(b.solution)}")
            else:
                lines.append(f"block {k}: solve for {unknowns} ({'linear' if b.linear else 'nonlinear'})")
                lines += [f"    0 = {fx.to_text(fx.sub(e.lhs, e.rhs))}" for e in b.equations]
        return "\n".join(lines) + "\n"
    if what == "c":
        return "".join(text for name, text in sorted(c.sources.items()) if name.endswith(".c"))
    raise ValueError(what)


def _events_text(info) -> list[str]:
    """The events stage's products, for --emit flat."""
    if info is None:
        return []
    lines = ["events"]
    lines += [f"  $rel[{k}]: {r.text}" for k, r in enumerate(info.relations)]
    lines += [f"  $sample[{k}]: sample({fx.to_text(smp.start)}, {fx.to_text(smp.interval)})"
              for k, smp in enumerate(info.samples)]
    branch = 0
    for w in info.whens:
        for b in w.branches:
            lines.append(f"  when $when[{branch}] {fx.to_text(b.condition)}:")
            branch += 1
            for a in b.actions:
                value = fx.to_text(a.value) if a.value is not None else repr(a.message)
                lines.append(f"    {a.kind} {a.target + ' := ' if a.target else ''}{value}")
    lines += [f"  assert {fx.to_text(a.condition)}: {a.message!r}" for a in info.assertions]
    return lines
