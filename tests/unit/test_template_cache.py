"""The compiled-template cache (codegen/render.py): templates compiled once
per cache folder, a cached template renders exactly what a freshly compiled
one does, and an edited template is compiled again."""
from __future__ import annotations

from pathlib import Path

from mdlc.codegen.render import template_environment


def _render(folder: Path, **context) -> str:
    return template_environment(folder).get_template("t.j2").render(**context)


def test_cached_template_renders_like_a_fresh_one(tmp_path, monkeypatch):
    monkeypatch.setenv("MDLC_CACHE", str(tmp_path / "cache"))
    templates = tmp_path / "templates"
    templates.mkdir()
    (templates / "t.j2").write_text("{% for x in xs %}\n  f({{ x }});\n{% endfor %}\n")
    first = _render(templates, xs=[1, 2])
    entries = list((tmp_path / "cache" / "templates").rglob("*.cache"))
    assert len(entries) == 1
    assert _render(templates, xs=[1, 2]) == first == "  f(1);\n  f(2);\n"

    (templates / "t.j2").write_text("{% for x in xs %}g({{ x }}){% endfor %}\n")
    assert _render(templates, xs=[1, 2]) == "g(1)g(2)"  # the new text, not the cached code


def test_damaged_entry_is_compiled_again(tmp_path, monkeypatch):
    monkeypatch.setenv("MDLC_CACHE", str(tmp_path / "cache"))
    templates = tmp_path / "templates"
    templates.mkdir()
    (templates / "t.j2").write_text("{{ a }}+{{ b }}\n")
    assert _render(templates, a=1, b=2) == "1+2\n"
    for entry in (tmp_path / "cache" / "templates").rglob("*.cache"):
        entry.write_bytes(b"not a template")
    assert _render(templates, a=3, b=4) == "3+4\n"
