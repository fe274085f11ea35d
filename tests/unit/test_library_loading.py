"""Libraries stored as Modelica stores them (MLS §13.4): folder packages with
package.mo and package.order, single-file packages, `within` checked against
the file's place, lazy reading (a broken file that no lookup needs is never
parsed), -I and MODELICAPATH roots, and models named by class without a file."""
from __future__ import annotations

from pathlib import Path

import pytest

from mdlc import cli, driver
from mdlc.ir.source import MdlcError

DECAY = """within Lib;
model Decay "x' = -k x"
  parameter Real k = Sub.rate;
  Real x(start = 1, fixed = true);
equation
  der(x) = -k * x;
end Decay;
"""


def write(root: Path, files: dict[str, str | bytes]) -> Path:
    for name, text in files.items():
        path = root / name
        path.parent.mkdir(parents=True, exist_ok=True)
        if isinstance(text, bytes):
            path.write_bytes(text)
        else:
            path.write_text(text)
    return root


@pytest.fixture(autouse=True)
def cache(tmp_path, monkeypatch):
    monkeypatch.setenv("MDLC_CACHE", str(tmp_path / "cache"))
    monkeypatch.delenv("MODELICAPATH", raising=False)


@pytest.fixture
def lib(tmp_path) -> Path:
    """Lib/ (package.mo, package.order) with Decay.mo, the subpackage Sub/ and a
    Broken.mo that does not parse; Tools.mo is a single-file package."""
    return write(tmp_path / "libs", {
        "Lib/package.mo": "package Lib\n  constant Real g = 9.81;\n"
                          "  type Rate = Real(unit = \"1/s\");\nend Lib;\n",
        "Lib/package.order": "Sub\nDecay\nBroken\nRate\ng\n",
        "Lib/Decay.mo": DECAY,
        "Lib/Broken.mo": "within Lib;\nmodel Broken\n  Real x\nequation\nend Broken;\n",
        "Lib/Sub/package.mo": "within Lib;\npackage Sub\n  constant Real rate = 2;\nend Sub;\n",
        "Tools.mo": "within;\npackage Tools\n  model Grow\n    Real y(start = 1, fixed = true);\n"
                    "  equation\n    der(y) = Lib.g * y;\n  end Grow;\nend Tools;\n",
    })


def flat_value(c: driver.Compilation, name: str) -> float:
    driver.compile_model(c, "flat")
    return c.flat.variables[name].value


def read_files(c: driver.Compilation) -> set[str]:
    return {Path(p).name for p in c.library.files if p.endswith(".mo")}


def test_a_folder_package_class_is_found_by_name_and_reads_only_what_it_needs(lib):
    c = driver.load(None, [str(lib)], "Lib.Decay")
    assert c.main is None and c.model_name == "Lib.Decay"
    assert flat_value(c, "k") == 2.0  # Sub.rate, found from Decay.mo through Lib's folder
    assert read_files(c) == {"Decay.mo", "package.mo"}  # Lib's and Sub's; never Broken.mo
    assert "Broken.mo" not in read_files(c) and "Tools.mo" not in read_files(c)


def test_package_order_orders_a_folders_classes(lib):
    c = driver.load(None, [str(lib)], "Lib.Decay")
    package = c.library.lookup("Lib", c.library.root, None)
    assert list(package.children)[:3] == ["Sub", "Decay", "Broken"]  # not by name
    assert "Rate" in package.children  # declared in package.mo


def test_a_single_file_package_at_a_root(lib):
    c = driver.load(None, [str(lib)], "Tools.Grow")
    driver.compile_model(c, "flat")
    assert "y" in c.flat.variables
    assert c.library.find("Tools.Grow", c.library.root).ast.kind == "model"


def test_a_needed_file_that_does_not_parse_gives_its_own_error(lib):
    c = driver.load(None, [str(lib)], "Lib.Broken")
    with pytest.raises(MdlcError) as err:
        driver.compile_model(c, "flat")
    span = err.value.diagnostics[0].span
    assert Path(span.file).name == "Broken.mo" and (span.line, span.col) == (4, 1)


def test_an_unknown_class_suggests_known_names_without_reading_the_library(lib):
    with pytest.raises(MdlcError) as err:
        driver.load(None, [str(lib)], "Lib.Decy")
    d = err.value.diagnostics[0]
    assert "Lib.Decy" in d.message
    assert "did you mean 'Lib.Decay'?" in d.notes
    assert any(str(lib) in note for note in d.notes)  # the roots searched


def test_within_must_name_the_package_the_file_lies_in(lib):
    (lib / "Lib" / "Decay.mo").write_text(DECAY.replace("within Lib;", "  within Other;"))
    c = driver.load(None, [str(lib)], "Lib.Decay")
    with pytest.raises(MdlcError) as err:
        driver.compile_model(c, "flat")
    d = err.value.diagnostics[0]
    assert "within Other;" in d.message and "within Lib;" in d.message
    assert Path(d.span.file).name == "Decay.mo" and (d.span.line, d.span.col) == (1, 3)


def test_a_file_must_hold_the_class_it_is_named_after(lib):
    (lib / "Lib" / "Decay.mo").write_text(DECAY.replace("Decay", "Decline"))
    c = driver.load(None, [str(lib)], "Lib.Decay")
    with pytest.raises(MdlcError, match="exactly the class 'Decay'"):
        driver.compile_model(c, "flat")


def test_a_class_stored_both_as_file_and_folder_is_an_error(lib):
    write(lib, {"Lib/Sub.mo": "within Lib;\npackage Sub\nend Sub;\n"})
    with pytest.raises(MdlcError, match="'Sub' is stored twice"):
        driver.compile_model(driver.load(None, [str(lib)], "Lib.Decay"), "flat")


def test_a_class_both_in_package_mo_and_in_its_own_file_is_defined_twice(lib):
    write(lib, {"Lib/package.mo": "package Lib\n  model Decay\n  end Decay;\nend Lib;\n"})
    c = driver.load(None, [str(lib)], "Lib.Decay")
    with pytest.raises(MdlcError, match="'Lib.Decay' is defined twice"):
        driver.compile_model(c, "flat")


def test_modelicapath_folders_are_roots_after_the_include_folders(lib, tmp_path, monkeypatch):
    other = write(tmp_path / "other", {
        "Lib.mo": "package Lib\n  model Decay\n  end Decay;\nend Lib;\n",  # hidden by -I's Lib
        "Extra/package.mo": "package Extra\n  type Length = Real(unit = \"m\");\nend Extra;\n"})
    monkeypatch.setenv("MODELICAPATH", f"{tmp_path / 'missing'}:{other}:{lib}")
    c = driver.load(None, [], "Extra")  # found through MODELICAPATH alone
    assert c.library.find("Extra.Length", c.library.root) is not None
    c = driver.load(None, [str(lib)], "Lib.Decay")  # -I comes first
    assert flat_value(c, "k") == 2.0
    assert c.library.roots[1:] == [lib, other]  # the missing folder skipped, lib once


def test_a_versioned_folder_name_stores_the_unversioned_class(tmp_path):
    libs = write(tmp_path / "libs",
                 {"Lib 1.2/package.mo": "package Lib\n  type T = Real;\nend Lib;\n"})
    c = driver.load(None, [str(libs)], "Lib")
    assert c.library.find("Lib.T", c.library.root).ast.kind == "type"


def test_the_model_file_inside_an_include_folder_is_the_librarys_class(lib):
    decay = lib / "Lib" / "Decay.mo"
    c = driver.load(str(decay), [str(lib)], None)  # not "defined twice"
    assert c.model_name == "Lib.Decay"
    assert flat_value(c, "k") == 2.0
    c = driver.load(str(decay), [str(lib)], "Lib.Decay")
    assert c.library.find("Lib.Decay", c.library.root).ast is c.main.classes[0]


def test_a_model_file_elsewhere_adds_its_classes_to_the_within_package(lib, tmp_path):
    model = write(tmp_path, {
        "Twice.mo": "within Lib;\nmodel Twice\n  Decay d(k = 2 * Sub.rate);\nend Twice;\n"})
    c = driver.load(str(model / "Twice.mo"), [str(lib)], None)
    assert c.model_name == "Lib.Twice"
    assert flat_value(c, "d.k") == 4.0


def test_a_model_file_elsewhere_that_redefines_a_library_class_is_an_error(lib, tmp_path):
    copy = write(tmp_path, {"Decay.mo": DECAY})
    with pytest.raises(MdlcError, match="'Lib.Decay' is defined twice"):
        driver.load(str(copy / "Decay.mo"), [str(lib)], None)


def test_a_model_file_in_a_library_with_the_wrong_within_is_an_error(lib):
    (lib / "Lib" / "Decay.mo").write_text(DECAY.replace("within Lib;", "within;"))
    with pytest.raises(MdlcError, match="must have within Lib;"):
        driver.load(str(lib / "Lib" / "Decay.mo"), [str(lib)], None)


def test_used_libraries_must_be_on_a_root(lib, tmp_path):
    ok = 'model M\n  Lib.Decay d;\n  annotation(uses(Lib(version = "1.0")));\nend M;\n'
    nowhere = ok.replace("uses(Lib", "uses(Lib(version = \"1.0\"), Nowhere")
    write(tmp_path, {"M.mo": ok, "N.mo": nowhere})
    assert driver.load(str(tmp_path / "M.mo"), [str(lib)], None).model_name == "M"
    with pytest.raises(MdlcError) as err:
        driver.load(str(tmp_path / "N.mo"), [str(lib)], None)
    d = err.value.diagnostics[0]
    assert "'Nowhere'" in d.message and (d.span.line, d.span.col) == (3, 41)
    assert any(str(lib) in note for note in d.notes)


def test_bytes_that_are_not_utf8_are_reported_at_their_line_and_column(lib, tmp_path):
    text = "model Bad\n  Real x \"\xe9t\xe9\"".encode("utf-8") + b" \xff;\nend Bad;\n"
    bad = write(tmp_path, {"Bad.mo": text})
    with pytest.raises(MdlcError) as err:
        driver.load(str(bad / "Bad.mo"), [str(lib)], None)
    span = err.value.diagnostics[0].span
    assert (span.line, span.col) == (2, 16)  # characters, not bytes: each é is one column
    (lib / "Lib" / "Decay.mo").write_bytes(DECAY.encode() + b"\x80")
    c = driver.load(None, [str(lib)], "Lib.Decay")
    with pytest.raises(MdlcError, match="not UTF-8") as err:
        driver.compile_model(c, "flat")
    assert err.value.diagnostics[0].span.line == DECAY.count("\n") + 1


def test_library_files_go_through_the_parse_cache(lib, monkeypatch):
    driver.compile_model(driver.load(None, [str(lib)], "Lib.Decay"), "flat")
    calls = []
    real_parse = driver.parse
    monkeypatch.setattr(driver, "parse",
                        lambda text, path: calls.append(path) or real_parse(text, path))
    c = driver.compile_model(driver.load(None, [str(lib)], "Lib.Decay"), "flat")
    assert calls == [] and c.flat.variables["k"].value == 2.0


def test_all_classes_reads_every_file(lib):
    (lib / "Lib" / "Broken.mo").unlink()
    c = driver.load(None, [str(lib)], "Lib.Decay")
    names = {n.qualified for n in c.library.all_classes()}
    assert {"Lib.Decay", "Lib.Sub", "Tools.Grow", "Electrical.Resistor"} <= names


def test_the_cli_takes_a_class_name_for_the_file(lib, capsys):
    assert cli.main(["check", "-I", str(lib), "Lib.Decay"]) == 0
    assert "states            1: x" in capsys.readouterr().out
    assert cli.main(["check", "-I", str(lib), "--model", "Lib.Decay"]) == 0
    assert cli.main(["check", "-I", str(lib), "Lib/Missing.mo"]) == 1
    assert "no such file" in capsys.readouterr().err
    assert cli.main(["check", "-I", str(lib), "Lib.Broken"]) == 1
    assert "Broken.mo:4:1: error:" in capsys.readouterr().err


def test_a_package_folder_given_as_root_is_an_error_that_names_the_right_folder(lib):
    with pytest.raises(MdlcError, match=f"give the folder that holds it, '{lib.resolve()}'"):
        driver.load(None, [str(lib / "Lib")], "Decay")


def test_mdl_files_in_a_package_mdl_folder_must_say_within_that_package(tmp_path):
    libs = write(tmp_path / "libs", {
        "Pkg/package.mdl": "package Pkg\nend Pkg;\n",
        "Pkg/Parts.mdl": "within Pkg;\nmodel A\nend A;\n",
        "Free/Placed.mdl": "within Pkg;\nmodel B\nend B;\n"})  # free layout: within places it
    c = driver.load(None, [str(libs)], "Pkg.B")
    assert c.library.find("Pkg.A", c.library.root) is not None
    (libs / "Pkg" / "Parts.mdl").write_text("within Other;\nmodel A\nend A;\n")
    with pytest.raises(MdlcError, match="must have within Pkg;") as err:
        driver.load(None, [str(libs)], "Pkg.B")
    assert (err.value.diagnostics[0].span.line, err.value.diagnostics[0].span.col) == (1, 1)


def test_a_root_given_twice_is_searched_once(lib, monkeypatch):
    from mdlc.library import stdlib_dir
    monkeypatch.setenv("MODELICAPATH", str(lib))
    c = driver.load(None, [str(stdlib_dir()), str(lib)], "Electrical.Resistor")  # no "twice"
    assert c.library.roots == [stdlib_dir(), lib]


def test_of_several_close_names_the_one_in_the_named_package_is_suggested(lib):
    write(lib, {"Lib/Sub/Decay.mo": "within Lib.Sub;\nmodel Decay\nend Decay;\n"})
    for wrong, meant in (("Lib.Sub.Decy", "Lib.Sub.Decay"), ("Lib.Decy", "Lib.Decay")):
        with pytest.raises(MdlcError) as err:
            driver.load(None, [str(lib)], wrong)
        assert f"did you mean '{meant}'?" in err.value.diagnostics[0].notes


def test_a_model_file_in_a_library_tree_brings_its_library_without_include(lib):
    c = driver.load(str(lib / "Lib" / "Decay.mo"), [], None)
    assert c.model_name == "Lib.Decay"
    assert flat_value(c, "k") == 2.0  # Sub.rate: Lib's folder became a root
    assert c.library.roots[-1] == lib.resolve()
