"""The solvers' two-lane loops (runtime/src/vec2.h) against the one-lane build
(-DMDLC_NO_VECTOR, what a compiler without GCC's vector extension gets): each
lane does the scalar operations in the scalar order, so the results must be
the same to the last bit, for an odd number of states (a padding lane) and
an even one, through bdf and auto (dopri5, then bdf)."""
from __future__ import annotations

import subprocess

import pytest

from conftest import EXAMPLES

from mdlc.build import build_executable
from mdlc.driver import compile_model, load

LADDER = (EXAMPLES / "Electrical" / "RCLadder.mdl").read_text()


def _simulator(tmp_path, text: str, name: str, flags: list[str]):
    model = tmp_path / f"{name}.mdl"
    model.write_text(text)
    return build_executable(compile_model(load(str(model))).sources, tmp_path / name,
                            extra_flags=flags)


@pytest.mark.parametrize("sections", [37, 40])
@pytest.mark.parametrize("solver", ["bdf", "auto"])
def test_vector_and_scalar_builds_agree_bit_for_bit(tmp_path, sections, solver):
    text = LADDER.replace("N = 10", f"N = {sections}")
    outputs = []
    for flags in ([], ["-DMDLC_NO_VECTOR"]):
        exe = _simulator(tmp_path, text, f"ladder{len(flags)}", flags)
        csv = tmp_path / f"out{len(flags)}.csv"
        proc = subprocess.run([str(exe), "--solver", solver, "--stop-time", "2", "--tolerance",
                               "1e-7", "--quiet", "--stats", "--output", str(csv)],
                              capture_output=True, text=True)
        assert proc.returncode == 0, proc.stderr
        assert "bdf" in proc.stderr  # the implicit solver ran (auto switches on this ladder)
        outputs.append(csv.read_bytes())
    assert outputs[0] == outputs[1]
