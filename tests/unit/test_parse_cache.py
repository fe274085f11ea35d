"""The parse cache of library files (driver.load): a cached syntax tree is
the parser's tree, an edited file is parsed again, a damaged entry is
harmless, and the user's own model file is never cached."""
from __future__ import annotations

from pathlib import Path

import pytest

from mdlc import driver
from mdlc.library import mdl_files, stdlib_dir
from mdlc.syntax import parse

LIB = """package Lib
  model Box
    parameter Real k = {k};
    Real x(start = 1, fixed = true);
  equation
    der(x) = -k * x;
  end Box;
end Lib;
"""


@pytest.fixture
def cache(tmp_path, monkeypatch):
    monkeypatch.setenv("MDLC_CACHE", str(tmp_path / "cache"))
    return tmp_path / "cache"


def _entries(cache: Path) -> list[Path]:
    return sorted((cache / "ast").rglob("*.pickle"))


def test_cached_trees_equal_parsed_trees(cache):
    files = mdl_files(stdlib_dir())
    for f in files:  # first pass fills the cache
        text = f.read_text(encoding="utf-8")
        assert driver._parse_cached(text, str(f)) == parse(text, str(f))
    assert len(_entries(cache)) == len(files)
    for f in files:  # second pass reads it
        text = f.read_text(encoding="utf-8")
        assert driver._parse_cached(text, str(f)) == parse(text, str(f))


def _load(tmp_path: Path, k: str):
    lib = tmp_path / "lib"
    lib.mkdir(exist_ok=True)
    (lib / "Lib.mdl").write_text(LIB.replace("{k}", k))
    model = tmp_path / "M.mdl"
    model.write_text("model M\n  Lib.Box b;\nend M;\n")
    c = driver.load(str(model), include=[str(lib)])
    return c, c.library.lookup("Lib.Box", c.library.root, None).ast


def _binding(box) -> str:
    comp = next(c for c in box.components if c.name == "k")
    return repr(comp.modification.binding)


def test_second_load_is_served_from_the_cache(cache, tmp_path, monkeypatch):
    _, box = _load(tmp_path, "2")
    n = len(_entries(cache))
    assert n == len(mdl_files(stdlib_dir())) + 1  # the stdlib and Lib.mdl, not M.mdl
    calls = []
    real_parse = driver.parse
    monkeypatch.setattr(driver, "parse", lambda text, path: calls.append(path) or real_parse(text, path))
    _, box2 = _load(tmp_path, "2")
    assert calls == [str(tmp_path / "M.mdl")]  # only the user's file is parsed
    assert box2 == box


def test_an_edited_library_file_is_parsed_again(cache, tmp_path):
    _, box = _load(tmp_path, "2")
    _, box3 = _load(tmp_path, "3")
    assert "2" in _binding(box) and "3" in _binding(box3)
    assert len(_entries(cache)) == len(mdl_files(stdlib_dir())) + 1  # replaced, not added


def test_a_damaged_entry_is_parsed_again(cache, tmp_path):
    _, box = _load(tmp_path, "2")
    for entry in _entries(cache):
        entry.write_bytes(b"\x80\x05garbage")
    _, again = _load(tmp_path, "2")
    assert again == box
    _, again = _load(tmp_path, "2")  # rewritten by the previous load
    assert again == box
