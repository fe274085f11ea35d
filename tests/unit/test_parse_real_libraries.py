"""Every .mo file of the Modelica Standard Library 4.0 and of the Modelica
compliance suite parses, and a sample of them prints back to the same tree.

The libraries are test input outside the repository (/work/shared, or
<repo>/../shared); the tests skip when they are absent.
"""
from __future__ import annotations

from pathlib import Path

import pytest

from mdlc.ir.ast_print import format_stored_definition
from mdlc.ir.source import MdlcError
from mdlc.syntax import parse

from test_syntax import strip

_REPO = Path(__file__).resolve().parents[2]


def _library(name: str) -> Path | None:
    for base in (Path("/work/shared"), _REPO.parent / "shared"):
        if (base / name).is_dir():
            return base / name
    return None


def _mo_files(name: str) -> list[Path]:
    root = _library(name)
    if root is None:
        pytest.skip(f"{name} is not installed (looked in /work/shared and {_REPO.parent}/shared)")
    files = sorted(root.rglob("*.mo"))
    assert files, f"no .mo files under {root}"
    return files


def _failures(files: list[Path]) -> list[str]:
    out = []
    for f in files:
        try:
            parse(f.read_text(encoding="utf-8", errors="replace"), str(f))
        except MdlcError as e:
            out.append(str(e).splitlines()[0])
    return out


def test_every_msl_file_parses():
    failures = _failures(_mo_files("msl"))
    assert not failures, f"{len(failures)} files do not parse:\n" + "\n".join(failures[:20])


def test_every_compliance_file_parses():
    # No compliance test marked `shouldPass = false` is about syntax (section 2), so
    # every file must parse: their errors are for elaboration to find.
    failures = _failures(_mo_files("modelica-compliance"))
    assert not failures, f"{len(failures)} files do not parse:\n" + "\n".join(failures[:20])


@pytest.mark.parametrize("name", ["msl", "modelica-compliance"])
def test_printed_real_files_parse_to_the_same_tree(name):
    for f in _mo_files(name)[::25]:  # a sample: the round trip costs several parses
        first = parse(f.read_text(encoding="utf-8", errors="replace"), str(f))
        second = parse(format_stored_definition(first), str(f))
        assert strip(second) == strip(first), f
