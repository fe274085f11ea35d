"""The peer compilers, each in its own virtualenv under the bench cache
(~/.cache/mdlc-bench/venvs, or $MDLC_BENCH_HOME/venvs), installed from PyPI on
first use; `run` calls bench/peers/run_peer.py there with a timeout."""
from __future__ import annotations

import json
import subprocess
import time
from dataclasses import dataclass
from pathlib import Path

PEERS = ("rumoca", "pymoca", "modelica")
TIMEOUT = 120.0
# (python, pip requirements); pymoca's casadi backend needs casadi < 3.8,
# the `modelica` package needs Python >= 3.12
PYENV = Path.home() / ".pyenv" / "versions"
SPECS = {
    "rumoca": ("3.11", ["rumoca", "numpy"]),
    "pymoca": ("3.11", ["pymoca", "casadi<3.8", "numpy", "scipy"]),
    "modelica": ("3.12", ["modelica[sim]"]),
}
RUNNER = Path(__file__).resolve().parent / "peers" / "run_peer.py"


@dataclass
class PeerResult:
    ok: bool
    compile_s: float = 0.0
    simulate_s: float = 0.0
    check: float = float("nan")
    error: str = ""

    def cell(self) -> str:
        if not self.ok:
            return self.error
        return f"{self.compile_s:.1f} + {self.simulate_s:.1f} = {self.compile_s + self.simulate_s:.1f}"


def _python_for(version: str) -> str:
    candidates = sorted(PYENV.glob(f"{version}.*"))
    if candidates:
        return str(candidates[-1] / "bin" / "python")
    return f"python{version}"


def venv(peer: str, home: Path) -> Path | None:
    """The peer's python, installing the virtualenv on first use (None: failed)."""
    root = home / "venvs" / peer
    python = root / "bin" / "python"
    if (root / ".installed").is_file():
        return python
    version, reqs = SPECS[peer]
    try:
        subprocess.run([_python_for(version), "-m", "venv", "--clear", str(root)], check=True,
                       capture_output=True, timeout=300)
        subprocess.run([str(python), "-m", "pip", "install", "-q", *reqs], check=True,
                       capture_output=True, timeout=900)
    except (subprocess.SubprocessError, OSError):
        return None
    (root / ".installed").write_text(" ".join(reqs) + "\n")
    return python


def run(peer: str, mo: Path, model: str, stop: float, points: int, probe: str, home: Path,
        timeout: float = TIMEOUT) -> PeerResult:
    python = venv(peer, home)
    if python is None:
        return PeerResult(False, error="install failed")
    t0 = time.perf_counter()
    try:
        proc = subprocess.run([str(python), str(RUNNER), peer, str(mo), model, repr(stop),
                               str(points), probe], capture_output=True, text=True,
                              timeout=timeout, cwd=mo.parent)
    except subprocess.TimeoutExpired:
        return PeerResult(False, error=f"timed out ({timeout:.0f} s)")
    if proc.returncode != 0:
        last = (proc.stderr.strip().splitlines() or [f"exit {proc.returncode}"])[-1]
        return PeerResult(False, error="failed: " + last.replace("|", "/")[:100])
    try:
        data = json.loads(proc.stdout.strip().splitlines()[-1])
    except (ValueError, IndexError):
        return PeerResult(False, error=f"no result ({time.perf_counter() - t0:.0f} s)")
    return PeerResult(True, data["compile_s"], data["simulate_s"], data["check"])
