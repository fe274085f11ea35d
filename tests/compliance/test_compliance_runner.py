"""The compliance runner itself, on a small suite of our own: one test model per
outcome, whose right outcome follows from the suite's rules (a valid model
simulates without a failed assert to its annotated StopTime; an invalid model
is rejected with a positioned message or stopped by an assert)."""
from __future__ import annotations

import sys
from pathlib import Path

import pytest

HERE = Path(__file__).resolve().parent
sys.path.insert(0, str(HERE))
import suite_runner as sr  # noqa: E402

run = sr.load_script(HERE / "run.py", "compliance_run")


def _test_model(name: str, should_pass: bool, body: str, stop: float | None = 0.1) -> str:
    experiment = f", experiment(StopTime = {stop})" if stop is not None else ""
    return (f"within ModelicaCompliance.Basics;\n\nmodel {name}\n{body}\n  annotation(\n"
            f"    __ModelicaAssociation(TestCase(shouldPass = {str(should_pass).lower()}, "
            f"section = {{\"1.0\"}})){experiment});\nend {name};\n")


DECAY = "  Real x(start = 1, fixed = true);\nequation\n  der(x) = -x;"
MODELS = {
    # valid, simulates: PASS
    "Decays": (True, DECAY, 0.1),
    # valid; the assert holds up to t = 0.05, and the run stops at 0.01 (its StopTime): PASS
    "AssertBeforeStop": (True, DECAY + '\n  assert(time < 0.05, "late");', 0.01),
    # the same assert, run to 0.1: the assert fails at run time
    "AssertAfterStop": (True, DECAY + '\n  assert(time < 0.05, "late");', 0.1),
    # no experiment annotation: the default stop time is 1 s, past the assert
    "DefaultStop": (True, DECAY + '\n  assert(time < 0.5, "late");', None),
    # valid model with an undeclared name: a wrong rejection
    "UsesUnknown": (True, DECAY + "\n  y = x;", 0.1),
    # invalid model that mdlc rejects with a positioned message: PASS
    "InvalidRejected": (False, DECAY + "\n  z = x;", 0.1),
    # an 'invalid' model that is in fact fine: accepted
    "InvalidAccepted": (False, DECAY, 0.1),
    # invalid by a failing assert at run time: PASS
    "InvalidAssert": (False, DECAY + '\n  assert(time < 0.05, "late");', 0.1),
}
EXPECTED = {"Decays": "PASS", "AssertBeforeStop": "PASS", "AssertAfterStop": "RUNTIME_FAIL",
            "DefaultStop": "RUNTIME_FAIL", "UsesUnknown": "REJECTED", "InvalidRejected": "PASS",
            "InvalidAccepted": "ACCEPTED", "InvalidAssert": "PASS"}


def _suite(root: Path, template: bool = True) -> Path:
    pkg = root / "ModelicaCompliance"
    (pkg / "Basics").mkdir(parents=True)
    (pkg / "package.mo").write_text("package ModelicaCompliance\nend ModelicaCompliance;\n")
    (pkg / "Basics" / "package.mo").write_text("within ModelicaCompliance;\npackage Basics\n"
                                               "end Basics;\n")
    if template:
        (pkg / "Template.mo").write_text(
            "within ModelicaCompliance;\nmodel Template\n  annotation(__ModelicaAssociation("
            "TestCase(shouldPass = true, section = {\"\"})), experiment(StopTime = 0.01));\n"
            "end Template;\n")
    for name, (should_pass, body, stop) in MODELS.items():
        (pkg / "Basics" / f"{name}.mo").write_text(_test_model(name, should_pass, body, stop))
    return root


def test_discover_reads_the_annotations(tmp_path):
    tests = {t.name.split(".")[-1]: t for t in run.discover(_suite(tmp_path))}
    assert set(tests) == set(MODELS)  # the Template is the probe, not a test
    assert tests["InvalidAccepted"].should_pass is False
    assert tests["AssertBeforeStop"].stop_time == 0.01
    assert tests["DefaultStop"].stop_time == 1.0
    assert all(t.category == "Basics" for t in tests.values())


@pytest.fixture(scope="module")
def basics(tmp_path_factory):
    """The small suite, run once: (suite, outcomes, library loads, wall time)."""
    suite = _suite(tmp_path_factory.mktemp("suite"))
    return (suite, *run.run(run.discover(suite), suite, jobs=2))


def test_every_outcome_is_classified(basics):
    suite, outcomes, loads, wall = basics
    assert loads
    got = {o.test.name.split(".")[-1]: o.outcome for o in outcomes}
    assert got == EXPECTED
    by_name = {o.test.name.split(".")[-1]: o for o in outcomes}
    assert "assertion failed" in by_name["AssertAfterStop"].message
    assert "InvalidRejected.mo:" in by_name["InvalidRejected"].message  # file:line:col
    assert all(o.facts.wall_s > 0 for o in outcomes) and wall > 0


def test_rejections_do_not_count_before_the_suite_loads(tmp_path):
    """Without a passing probe, a rejection may be the library's fault, not the rule's."""
    suite = _suite(tmp_path, template=False)
    outcomes, loads, _ = run.run(run.discover(suite), suite, jobs=1)
    assert not loads
    got = {o.test.name.split(".")[-1]: o.outcome for o in outcomes}
    assert got["InvalidRejected"] == "WRONG_REASON"
    assert got["InvalidAssert"] == "PASS"  # a failed assert at run time is still right


def test_missing_feature_message_is_the_wrong_reason():
    test = run.Test("ModelicaCompliance.Basics.X", "Basics", False, Path("X.mo"), 1.0)
    unsupported = sr.Facts(test.name, "compile", "error",
                           "X.mo:3:5: error: enumeration types are not supported by mdlc", True)
    unpositioned = sr.Facts(test.name, "compile", "error", "error: under-determined", False)
    rule = sr.Facts(test.name, "compile", "error", "X.mo:3:5: error: 'x' is declared twice", True)
    assert run.classify(test, unsupported)[0] == "WRONG_REASON"
    assert run.classify(test, unpositioned)[0] == "WRONG_REASON"
    assert run.classify(test, rule)[0] == "PASS"
    for message in ("X.mo:3:5: error: unexpected ','; expected ')'",
                    "X.mo:3:5: error: unknown function 'delay'",
                    "X.mo:3:5: error: unknown class 'Real'"):
        assert run.classify(test, sr.Facts(test.name, "compile", "error", message, True))[0] \
            == "WRONG_REASON", message
    user_function = sr.Facts(test.name, "compile", "error", "X.mo:3:5: error: unknown function "
                             "'f2'", True)
    assert run.classify(test, user_function)[0] == "PASS"


def test_hung_workers_are_killed_and_replaced(tmp_path):
    """A compile limit below any compile time: every case times out, each in a new worker."""
    suite = _suite(tmp_path)
    tests = run.discover(suite)[:3]
    facts = sr.run_cases([run.case_of(t, suite) for t in tests], jobs=1,
                         limits=sr.Limits(compile_s=0.001))
    assert [facts[t.name].kind for t in tests] == ["timeout"] * 3
    assert all("compile did not finish" in facts[t.name].message for t in tests)


def test_the_simulator_is_timed_out(tmp_path):
    """A run that takes far longer than its limit (a billion radians of a fast
    oscillation) is stopped by the worker at the run limit."""
    f = tmp_path / "Slow.mo"
    f.write_text("model Slow\n  Real x(start = 0, fixed = true);\nequation\n"
                 "  der(x) = cos(1e4 * time);\nend Slow;\n")
    case = sr.Case("Slow", str(f), [], ["--stop-time=1e7", "--interval=1"])
    facts = sr.run_cases([case], jobs=1, limits=sr.Limits(run_s=1.0))["Slow"]
    assert (facts.stage, facts.kind) == ("run", "timeout")
    assert 1.0 <= facts.run_s < 5.0


def test_the_ratchet_only_grows(tmp_path):
    right = tmp_path / "right.txt"
    t = lambda n, sp: run.Test(f"ModelicaCompliance.Basics.{n}", "Basics", sp, Path(), 1.0)  # noqa
    ok = sr.Facts("", "done", "ok")
    rejected = sr.Facts("", "compile", "error", "A.mo:1:1: error: unknown class 'Q'", True)
    first = [run.Outcome(t("A", True), "PASS", "", ok), run.Outcome(t("B", True), "REJECTED",
                                                                     rejected.message, rejected)]
    assert run.update_right(first, right) == 1
    assert run.read_right(right) == ["ModelicaCompliance.Basics.A"]
    # A regresses, B now passes: B is added, A stays and is reported
    second = [run.Outcome(t("A", True), "REJECTED", rejected.message, rejected),
              run.Outcome(t("B", True), "PASS", "", ok)]
    assert run.regressions(second, run.read_right(right)) == [
        "ModelicaCompliance.Basics.A: REJECTED: A.mo:1:1: error: unknown class 'Q'"]
    assert run.update_right(second, right) == 1
    assert run.read_right(right) == ["ModelicaCompliance.Basics.A", "ModelicaCompliance.Basics.B"]


def test_the_table_counts_per_category(basics):
    suite, outcomes, loads, wall = basics
    doc = run.render(outcomes, loads, wall, suite)
    # valid: 5 tests, 2 right, 1 rejected, 2 run-time failures
    assert "| Basics | 5 | 2 (40%) | 1 | 2 | 0 | 0 |" in doc
    # invalid: 3 tests, 2 right, 0 wrong reason, 1 accepted
    assert "| Basics | 3 | 2 (67%) | 0 | 1 | 0 | 0 | 0 |" in doc
    assert "| AssertAfterStop | true | RUNTIME_FAIL |" in doc


@pytest.mark.parametrize("text, expected", [
    ("model A\n  model B = C(x = 1);\n  block D\n  end D;\nend A;", ["A", "A.B", "A.D"]),
    ("within P.Q;\npartial model A \"end A;\"\n  // end A;\n  Real x;\nequation\n"
     "  if x > 1 then\n  end if;\nend A;", ["P.Q.A"]),
    ("package P\n  operator record R\n  end R;\n  model extends M\n  end M;\nend P;",
     ["P", "P.R", "P.M"]),
    ("model T\n  replaceable class B\n  end B constrainedby A;\n  B b;\n"
     "  annotation(__ModelicaAssociation(TestCase(shouldPass = false)));\nend T;", ["T", "T.B"]),
    ("model T\n  function f\n  algorithm\n    z := g(1, function h(y = x));\n  end f;\n"
     "end T;", ["T", "T.f"]),
])
def test_the_scanner_finds_classes(tmp_path, text, expected):
    f = tmp_path / "f.mo"
    f.write_text(text)
    found = [c.qualified for top in sr.scan_classes(f) for c in top.walk()]
    assert found == expected


def test_an_absent_suite_is_skipped_with_a_message(tmp_path, capsys):
    assert run.main(["--suite", str(tmp_path / "nowhere")]) == 0
    assert "the suite is not at" in capsys.readouterr().out
