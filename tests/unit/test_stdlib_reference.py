"""docs/stdlib.md is generated from the stdlib and current; the MSL classes the
stdlib says it mirrors exist, and literal defaults of parameters that the
mirrored MSL class declares itself agree with the stdlib's (read from the MSL
text, when ../shared/msl is there)."""
from __future__ import annotations

import re
from pathlib import Path

import pytest

from mdlc.elaborate.elaborator import Elaborator
from mdlc.ir import ast
from mdlc.ir.ast_print import format_expr
from mdlc.stdlib_reference import annotation_value, reference, stdlib_library

from conftest import ROOT

MSL = next((p for p in (ROOT.parent / "shared" / "msl", Path("/work/shared/msl"))
            if (p / "Modelica").is_dir()), None)


def test_docs_stdlib_md_is_current():
    committed = (ROOT / "docs" / "stdlib.md").read_text(encoding="utf-8")
    assert committed == reference(stdlib_library()), \
        "docs/stdlib.md is stale: run `make docs` and commit it"


def _mirrored():
    lib = stdlib_library()
    return lib, [(n, annotation_value(n.ast, "__mdlc_mirrors")) for n in lib.all_classes()
                 if annotation_value(n.ast, "__mdlc_mirrors")]


def _msl_class_text(qualified: str) -> str | None:
    """The text of an MSL class from its file (MLS 13 layout): the longest prefix
    of the name stored as a file or folder, then the class's own `... end Name;`."""
    parts = qualified.split(".")
    for k in range(len(parts), 0, -1):
        base = MSL.joinpath(*parts[:k])
        for f in (base.with_suffix(".mo"), base / "package.mo"):
            if f.is_file():
                text = f.read_text(encoding="utf-8", errors="replace")
                name = parts[-1]
                m = re.search(rf"^\s*(?:(?:partial|encapsulated|replaceable|operator|final)\s+)*"
                              rf"(?:model|block|connector|record|type|package|function)\s+"
                              rf"{name}\b(.*?)^\s*end {name};", text, re.M | re.S)
                if m:
                    return m.group(0)
                if k == len(parts):  # a short class (`type X = Real(...)`) has no end
                    return text
                m = re.search(rf"^\s*(?:\w+\s+)*(?:model|block|connector|record|type)\s+{name}\s*="
                              rf"[^;]*;", text, re.M)
                return m.group(0) if m else None
    return None


def _number_list(text: str) -> list[float] | None:
    text = text.strip()
    if text in ("true", "false"):
        return [1.0 if text == "true" else 0.0]
    items = text[1:-1].split(",") if text.startswith("{") and text.endswith("}") else [text]
    try:
        return [float(x) for x in items]
    except ValueError:
        return None


@pytest.mark.skipif(MSL is None, reason="the MSL (../shared/msl) is not here")
def test_mirrored_classes_exist_and_their_literal_defaults_agree():
    lib, mirrored = _mirrored()
    assert len(mirrored) > 80
    missing, disagree, compared = [], [], 0
    for node, target in mirrored:
        text = _msl_class_text(target)
        if text is None:
            missing.append(f"{node.qualified} -> {target}")
            continue
        if node.ast.short is not None or node.ast.kind == "package":
            continue
        for comp, _ in Elaborator(lib).expand(node).components:
            binding = comp.modification.binding if comp.modification is not None else None
            ours = _number_list(format_expr(binding)) if binding is not None else None
            if comp.variability != "parameter" or ours is None:
                continue
            m = re.search(rf"\bparameter\s+[\w.]+(?:\[[^\]]*\])?\s+{comp.name}\b\s*"
                          rf"(?:\[[^\]]*\])?\s*(?:\((?:[^()]|\([^()]*\))*\))?\s*=\s*"
                          rf"([^\"\n;]+?)\s*(?:\"|annotation|;)", text)
            theirs = _number_list(m.group(1)) if m else None
            if theirs is None:
                continue  # declared in an MSL base class, or not a literal there
            compared += 1
            if ours != pytest.approx(theirs):
                disagree.append(f"{node.qualified}.{comp.name} = {format_expr(binding)}, "
                                f"{target}: {m.group(1)}")
    assert not missing, missing
    assert not disagree, disagree
    assert compared > 50  # the check reads something
