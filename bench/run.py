"""`make bench`: the scalable models at several sizes, the peers side by side,
simulation speed against reference integrators; writes docs/benchmarks.md.

Every measurement runs in a fresh process, as a user would run it:
`mdlc build --no-cache --timings` (per-stage times, peak RSS of the compiler
and gcc), then the simulator (`--stats`: CPU time of initialization and
integration; peak RSS). Total = build + simulation wall time, .mdl to
finished simulation (CSV written).

usage: python bench/run.py [--quick] [--no-peers] [--out docs/benchmarks.md]
"""
from __future__ import annotations

import argparse
import compileall
import json
import math
import os
import platform
import re
import shutil
import statistics
import subprocess
import sys
import tempfile
import time
from dataclasses import dataclass, field
from pathlib import Path

BENCH = Path(__file__).resolve().parent
ROOT = BENCH.parent
sys.path.insert(0, str(ROOT / "compiler"))
sys.path.insert(0, str(BENCH))
sys.path.insert(0, str(BENCH / "peers"))

import peers  # noqa: E402
import reference  # noqa: E402
from flat_ladder import flat_ladder_modelica  # noqa: E402
from rc_circuit import rc_circuit_modelica  # noqa: E402

STAGES = ("parse", "elaborate", "events", "graph", "normaltree", "structure", "codegen", "gcc")
# the issue's goals for the RC circuit, .mdl to finished simulation on this machine
RC_GOALS = {1000: 1.0, 4000: 4.0, 9000: 8.0}
# the flat RC ladder the issue measured the peers on, and its figures (compile + simulate s)
FLAT_N = 5000
FLAT_ISSUE = {"rumoca": "10 + 3", "pymoca": "18 + 3", "modelica": "3 + 6"}
# published totals (model build + simulate), 128-thread EPYC, for comparison
PUBLISHED = {1000: "OpenModelica 76.6 s, ModelingToolkit 122 s, JuliaSimCompiler 4.2 s",
             4000: "OpenModelica 381.6 s, ModelingToolkit 1818 s, JuliaSimCompiler 38.3 s",
             9000: "OpenModelica 1604.8 s, JuliaSimCompiler 172.9 s"}


@dataclass
class Run:
    model: str
    n: int
    states: int = 0
    stages: dict[str, float] = field(default_factory=dict)
    build_wall: float = 0.0
    compiler_rss_mb: float = 0.0
    sim_wall: float = 0.0
    sim_cpu: float = 0.0
    sim_rss_mb: float = 0.0
    sim_vars_wall: float = float("nan")  # the simulator writing only RC_VARS (RCCircuit)
    error: str = ""

    @property
    def total(self) -> float:
        return self.build_wall + self.sim_wall


def machine() -> str:
    cpu = platform.processor()
    try:
        for line in Path("/proc/cpuinfo").read_text().splitlines():
            if line.startswith("model name"):
                cpu = line.split(":", 1)[1].strip()
                break
        mem = next(ln for ln in Path("/proc/meminfo").read_text().splitlines()
                   if ln.startswith("MemTotal"))
        ram = f"{int(mem.split()[1]) / 2**20:.0f} GiB RAM"
    except (OSError, StopIteration):
        ram = "RAM unknown"
    gcc = subprocess.run(["gcc", "--version"], capture_output=True, text=True).stdout.split("\n")[0]
    return (f"{cpu}, {os.cpu_count()} cores, {ram}; {gcc}; Python {platform.python_version()}; "
            f"{platform.system()} {platform.release()}")


_PEAK_RSS: Path | None = None


def peak_rss_launcher() -> Path:
    """bench/peak_rss.c, compiled once per run (why: see its header)."""
    global _PEAK_RSS
    if _PEAK_RSS is None:
        exe = Path(tempfile.mkdtemp()) / "peak_rss"
        subprocess.run(["gcc", "-O1", "-o", str(exe), str(BENCH / "peak_rss.c")], check=True)
        _PEAK_RSS = exe
    return _PEAK_RSS


def run_measured(cmd: list[str], timeout: float, env=None):
    """Run cmd; (returncode, stdout, stderr, wall s, peak RSS MB of cmd and its children)."""
    with tempfile.TemporaryFile("w+") as out, tempfile.TemporaryFile("w+") as err, \
            tempfile.NamedTemporaryFile("r") as report:
        t0 = time.perf_counter()
        proc = subprocess.Popen([str(peak_rss_launcher()), report.name, *cmd], stdout=out,
                                stderr=err, env=env, start_new_session=True)
        while proc.poll() is None:  # polled finely: Popen.wait(timeout) sleeps up to 50 ms
            if time.perf_counter() - t0 > timeout:
                os.killpg(proc.pid, 9)
                proc.wait()
                raise subprocess.TimeoutExpired(cmd, timeout)
            time.sleep(0.002)
        wall = time.perf_counter() - t0
        out.seek(0)
        err.seek(0)
        kb = report.read().strip()
        return proc.returncode, out.read(), err.read(), wall, float(kb or "nan") / 1024


def sized_model(name: str, n: int, folder: Path) -> Path:
    text = (BENCH / f"{name}.mdl").read_text()
    text, count = re.subn(r"parameter Integer N = \d+", f"parameter Integer N = {n}", text)
    assert count == 1, name
    path = folder / f"{name}.mdl"
    path.write_text(text)
    return path


def mdlc_env() -> dict[str, str]:
    return dict(os.environ, PYTHONPATH=str(ROOT / "compiler"))


RC_VARS = "C[*].v"  # the states: what the peers' APIs return


def measure_mdlc(name: str, n: int, folder: Path, opt: str = "1", timeout: float = 300) -> Run:
    run = Run(name, n)
    model = sized_model(name, n, folder)
    exe = folder / f"{name}{n}"
    try:
        rc, _, err, run.build_wall, run.compiler_rss_mb = run_measured(
            [sys.executable, "-m", "mdlc", "build", str(model), "-o", str(exe), "--timings",
             "--no-cache", f"-O{opt}"], timeout, env=mdlc_env())
        if rc != 0:
            run.error = err.strip().splitlines()[-1][:160] if err.strip() else f"exit {rc}"
            return run
        for line in err.splitlines():
            m = re.match(r"\s+(\S+)\s+([\d.]+) ms", line)
            if m:
                run.stages[m.group(1)] = run.stages.get(m.group(1), 0.0) + float(m.group(2)) / 1000
        rc, _, err, run.sim_wall, run.sim_rss_mb = run_measured(
            [str(exe), "--quiet", "--stats", "--output", str(folder / "out.csv")], timeout)
        if rc != 0:
            run.error = "simulation failed: " + (err.strip().splitlines() or ["?"])[-1][:120]
            return run
        run.sim_cpu = _cpu_time(err)
        run.states = _count_states(exe)
        if name == "RCCircuit":  # the same run writing the capacitor voltages only
            rc, _, _, wall, _ = run_measured(
                [str(exe), "--quiet", "--vars", RC_VARS, "--output", str(folder / "vars.csv")],
                timeout)
            if rc == 0:
                run.sim_vars_wall = wall
    except subprocess.TimeoutExpired:
        run.error = f"timed out after {timeout:.0f} s"
    return run


def measure_flat(n: int, folder: Path, timeout: float = 300) -> tuple[Run, float]:
    """mdlc on the flat ladder, the same text and output grid as the peers get:
    (the run, v1 at the end)."""
    run = Run("FlatLadder", n)
    model = folder / "FlatLadder.mdl"
    model.write_text(flat_ladder_modelica(n))
    exe = folder / "FlatLadder"
    try:
        rc, _, err, run.build_wall, run.compiler_rss_mb = run_measured(
            [sys.executable, "-m", "mdlc", "build", str(model), "-o", str(exe), "--timings",
             "--no-cache"], timeout, env=mdlc_env())
        if rc != 0:
            run.error = err.strip().splitlines()[-1][:160] if err.strip() else f"exit {rc}"
            return run, float("nan")
        rc, _, err, run.sim_wall, run.sim_rss_mb = run_measured(
            [str(exe), "--quiet", "--stop-time", "10", "--interval", "0.01", "--output",
             str(folder / "out.csv")], timeout)
        if rc != 0:
            run.error = "simulation failed: " + (err.strip().splitlines() or ["?"])[-1][:120]
            return run, float("nan")
    except subprocess.TimeoutExpired:
        run.error = f"timed out after {timeout:.0f} s"
        return run, float("nan")
    return run, final_value(folder / "out.csv", "v1")


def _cpu_time(stats: str) -> float:
    m = re.search(r"CPU time\s+([\d.eE+-]+) s", stats)
    return float(m.group(1)) if m else float("nan")


def _count_states(exe: Path) -> int:
    proc = subprocess.run([str(exe), "--list-vars"], capture_output=True, text=True)
    return sum(1 for line in proc.stdout.splitlines()
               if line.startswith("variable\tder("))


def median_sim_cpu(exe: Path, repeats: int, folder: Path) -> float:
    times = []
    for _ in range(repeats):
        proc = subprocess.run([str(exe), "--quiet", "--stats", "--output", str(folder / "r.csv")],
                              capture_output=True, text=True, check=True)
        times.append(_cpu_time(proc.stderr))
    return statistics.median(times)


def build_handwritten(source: str, size_macro: str, n: int, folder: Path) -> Path:
    """bench/handwritten/<source> for size n (-D<size_macro>=n), linked against the runtime."""
    from mdlc.build import WARNINGS, runtime_library
    lib, include = runtime_library()
    exe = folder / f"handwritten{n}"
    subprocess.run(["gcc", *WARNINGS, "-O2", f"-D{size_macro}={n}", "-I", str(include),
                    str(BENCH / "handwritten" / source), str(lib), "-lm", "-o", str(exe)],
                   check=True)
    return exe


@dataclass
class SpeedTable:
    """One model's simulation-speed table: the generated simulator and the references."""
    model: str
    n: int
    problem: reference.Problem
    gen_cpu: float
    gen_final: float  # the problem's checked state at the stop time
    rows: list[tuple[str, float, float, str]] = field(default_factory=list)  # (integrator, s, final, goal)


def final_value(csv: Path, column: str) -> float:
    from mdlc.resultfile import read_csv
    return float(read_csv(csv)[column][-1])


# ------------------------------------------------------------------ report

def exponent(t1: float, t2: float, n1: int, n2: int) -> float:
    return math.log(t2 / t1) / math.log(n2 / n1) if t1 > 0 and t2 > 0 else float("nan")


def fmt(x: float, digits: int = 2) -> str:
    return "-" if x != x else f"{x:.{digits}f}"


def stage_table(runs: list[Run]) -> list[str]:
    stages = [s for s in STAGES if any(s in r.stages for r in runs)]
    stages += sorted({s for r in runs for s in r.stages} - set(stages))
    head = ["model", "N", "states", *stages, "build", "sim", "total", "compiler MB", "sim MB"]
    lines = ["| " + " | ".join(head) + " |", "|" + "---|" * len(head)]
    for r in runs:
        if r.error:
            lines.append(f"| {r.model} | {r.n} | failed: {r.error} |" + " |" * (len(head) - 3))
            continue
        cells = [r.model, str(r.n), str(r.states), *(fmt(r.stages.get(s, float("nan"))) for s in stages),
                 fmt(r.build_wall), fmt(r.sim_wall), f"**{fmt(r.total)}**",
                 fmt(r.compiler_rss_mb, 0), fmt(r.sim_rss_mb, 0)]
        lines.append("| " + " | ".join(cells) + " |")
    return lines


def warm_up(tmp: Path) -> None:
    """What an installed mdlc has before a user's build: bytecode of its modules
    (pip compiles them at install), the parsed stdlib and the compiled templates
    in its cache (the first build writes them)."""
    compileall.compile_dir(str(ROOT / "compiler" / "mdlc"), quiet=1)
    subprocess.run([sys.executable, "-m", "mdlc", "build", str(ROOT / "examples" / "Electrical"
                    / "RLC.mdl"), "-o", str(tmp / "warm-up"), "--no-cache"], check=True,
                   env=mdlc_env(), capture_output=True)


def main() -> None:
    ap = argparse.ArgumentParser()
    ap.add_argument("--quick", action="store_true", help="small sizes only (a few minutes)")
    ap.add_argument("--no-peers", action="store_true")
    ap.add_argument("--out", default=str(ROOT / "docs" / "benchmarks.md"))
    args = ap.parse_args()
    t_start = time.perf_counter()
    if args.quick:
        rc_sizes, exp_pair = [100, 1000], (100, 1000)
        others = {"MassSpringChain": [100, 1000], "ThermalGrid": [10, 30], "GearTrain": [10, 100]}
        peer_sizes, ratio_n, repeats = [1000], 1000, 3
    else:
        # 9000 is left out by default to keep `make bench` near 15 min here
        rc_sizes = [int(x) for x in os.environ.get("BENCH_RC_SIZES", "1000,4000,10000").split(",")]
        exp_pair = (1000, 10000)
        others = {"MassSpringChain": [1000, 3000], "ThermalGrid": [30, 50],
                  "GearTrain": [100, 300]}
        peer_sizes, ratio_n, repeats = [1000, 4000], 1000, 5
    out: list[str] = []
    say = print
    cache = Path(os.environ.get("MDLC_BENCH_HOME") or Path.home() / ".cache" / "mdlc-bench")
    with tempfile.TemporaryDirectory() as tmpdir:
        tmp = Path(tmpdir)
        os.environ["MDLC_CACHE"] = str(tmp / "mdlc-cache")  # runtime built once, models never cached
        from mdlc.build import runtime_library
        runtime_library()  # built here, before any timing
        warm_up(tmp)
        # --- mdlc on every model and size
        runs: list[Run] = []
        for name, sizes in [("RCCircuit", rc_sizes), *others.items()]:
            for n in sizes:
                folder = tmp / f"{name}{n}"
                folder.mkdir()
                r = measure_mdlc(name, n, folder)
                say(f"mdlc {name} N={n}: {r.error or f'total {r.total:.2f} s'} {r.stages}")
                runs.append(r)
        rc_runs = {r.n: r for r in runs if r.model == "RCCircuit" and not r.error}
        # --- simulation speed against the references, at one size per model
        speed_models = [("RCCircuit", ratio_n, "rc_circuit.c", "RC_N"),
                        ("MassSpringChain", 1000, "mass_spring_chain.c", "MSC_N"),
                        ("ThermalGrid", 30, "thermal_grid.c", "GRID_N"),
                        ("GearTrain", 100, "gear_train.c", "GEAR_N")]
        speed: list[SpeedTable] = []
        for name, n, source, size_macro in speed_models:
            folder = tmp / f"{name}{n}"
            gen_exe = folder / f"{name}{n}"
            if not gen_exe.is_file():
                say(f"ratios {name} N={n}: no generated simulator (build failed or size not run)")
                continue
            problem = reference.PROBLEMS[name](n)
            table = SpeedTable(name, n, problem, median_sim_cpu(gen_exe, repeats, folder),
                               final_value(folder / "r.csv", problem.check_name))
            o2_exe = folder / f"{name}{n}-O2"  # the hand-written C is built with -O2
            subprocess.run([sys.executable, "-m", "mdlc", "build", str(folder / f"{name}.mdl"),
                            "-o", str(o2_exe), "--no-cache", "-O2"], check=True,
                           env=mdlc_env(), capture_output=True)
            o2_cpu = median_sim_cpu(o2_exe, repeats, folder)
            o2_final = final_value(folder / "r.csv", problem.check_name)
            hw = build_handwritten(source, size_macro, n, folder)
            hw_cpu = median_sim_cpu(hw, repeats, folder)
            sp_time, sp_final = reference.run_scipy(problem, max(1, repeats // 2))
            ca_time, ca_final = reference.run_casadi(problem, repeats)
            table.rows = [("mdlc generated simulator built with -O2", o2_cpu, o2_final, ""),
                          ("hand-written C RHS (-O2), same runtime", hw_cpu,
                           final_value(folder / "r.csv", problem.check_name), "within 1.3x"),
                          ("scipy solve_ivp BDF, numpy RHS + sparse Jacobian", sp_time, sp_final,
                           ">= 30x faster"),
                          ("casadi cvodes (csparse), same equations", ca_time, ca_final, "faster")]
            speed.append(table)
            say(f"ratios {name} N={n}: generated {table.gen_cpu:.4f} s; "
                + "; ".join(f"{what} {t:.4f} s" for what, t, _, _ in table.rows))
        # --- peers
        peer_rows: dict[int, dict[str, str]] = {}
        if not args.no_peers:
            failed_at: dict[str, int] = {}
            for n in peer_sizes:
                mo_dir = tmp / f"peer{n}"
                mo_dir.mkdir()
                mo = mo_dir / "RCCircuit.mo"
                mo.write_text(rc_circuit_modelica(n))
                peer_rows[n] = {}
                for peer in peers.PEERS:
                    if peer in failed_at:
                        peer_rows[n][peer] = f"not run (failed at N={failed_at[peer]})"
                        continue
                    res = peers.run(peer, mo, "RCCircuit", 10.0, 1001, f"C{n}.v", cache,
                                    timeout=peers.TIMEOUT)
                    peer_rows[n][peer] = res.cell()
                    if not res.ok:
                        failed_at[peer] = n
                    say(f"peer {peer} N={n}: {res.cell()}")
        # --- the flat ladder: mdlc and every peer on one text
        flat_dir = tmp / "flat"
        flat_dir.mkdir()
        flat_n = 500 if args.quick else FLAT_N
        flat_run, flat_final = measure_flat(flat_n, flat_dir)
        say(f"mdlc FlatLadder N={flat_n}: {flat_run.error or f'total {flat_run.total:.2f} s'}")
        flat_peers: dict[str, peers.PeerResult] = {}
        if not args.no_peers:
            (flat_dir / "FlatLadder.mo").write_text(flat_ladder_modelica(flat_n))
            for peer in peers.PEERS:
                flat_peers[peer] = peers.run(peer, flat_dir / "FlatLadder.mo", "FlatLadder",
                                             10.0, 1001, "v1", cache,
                                             timeout=peers.TIMEOUT)
                say(f"peer {peer} FlatLadder N={flat_n}: {flat_peers[peer].cell()}")
    elapsed = time.perf_counter() - t_start

    # ------------------------------------------------------------ the document
    out += ["# Benchmarks", "",
            "Generated by `make bench` (`bench/run.py`" + (" --quick" if args.quick else "") +
            f") in {elapsed / 60:.1f} min. Do not edit by hand.", "",
            f"Machine: {machine()}.", ""]
    out += ["## The RC circuit: .mdl to finished simulation", "",
            "The RC circuit scaling benchmark (`bench/RCCircuit.mdl`): a 10 Hz `Blocks.Sine` drives a "
            "`SignalVoltage`; N resistors in series (R_k = 1/k), a capacitor (C_k = 1/k^2, v_k(0) = k) "
            "from each resistor's right node to ground; 0 to 10 s, output every 10 ms, tolerance 1e-6. "
            "Total = `mdlc build` (fresh process, no cache) + the simulator run, wall time; the "
            "simulator writes every variable (17 per section: 310 MB of CSV at N = 1000). The "
            f"next column is the same build with the simulator writing the states alone "
            f"(`--vars '{RC_VARS}'`), as the peers' APIs return them.", "",
            "| N | mdlc total s | states only | goal s | " + " | ".join(peers.PEERS) +
            " | published (128-thread EPYC) |",
            "|---|---|---|---|" + "---|" * len(peers.PEERS) + "---|"]
    for n in rc_sizes:
        r = rc_runs.get(n)
        total = f"**{r.total:.2f}**" if r else "failed"
        lean = f"{r.build_wall + r.sim_vars_wall:.2f}" if r and r.sim_vars_wall == r.sim_vars_wall \
            else "-"
        goal = f"{RC_GOALS[n]:.0f}" if n in RC_GOALS else ("30 (build)" if n == 10000 else "-")
        cells = [peer_rows.get(n, {}).get(p, "not run") for p in peers.PEERS]
        out.append(f"| {n} | {total} | {lean} | {goal} | " + " | ".join(cells) +
                   f" | {PUBLISHED.get(n, '')} |")
    out += ["", "Peer cells: compile s + simulate s, from the peer's own Python API, in its own "
            f"virtualenv, timeout {peers.TIMEOUT:.0f} s per run; the Modelica text for them is "
            "`bench/peers/rc_circuit.py` (self-contained classes, N explicit sections).", ""]
    out += [f"## A flat RC ladder, N = {flat_n}", "",
            "The kind of model the peers' figures in the issue were measured on: "
            "`bench/peers/flat_ladder.py` writes N scalar equations "
            "`C*der(vk) = (v(k-1) - vk)/R - (vk - v(k+1))/R` (1 ohm, 1 mF, a 10 Hz sine at the "
            "first node) with no classes or connections; every compiler gets the same text and "
            "the same output grid (0 to 10 s, 1001 points). Cells: compile s + simulate s, wall; "
            "v1(10) shows that they computed the same thing.", "",
            "| compiler | compile + simulate s | v1(10) | the issue's figure |", "|---|---|---|---|"]
    if flat_run.error:
        out.append(f"| mdlc | {flat_run.error} | | |")
    else:
        out.append(f"| mdlc | **{flat_run.build_wall:.1f} + {flat_run.sim_wall:.1f} = "
                   f"{flat_run.total:.1f}** | {flat_final:.6g} | |")
    for peer in peers.PEERS:
        res = flat_peers.get(peer)
        cell = res.cell() if res is not None else "not run"
        check = f"{res.check:.6g}" if res is not None and res.ok else ""
        out.append(f"| {peer} | {cell} | {check} | {FLAT_ISSUE[peer]} |")
    out.append("")
    out += ["## Compile time per stage, memory", "",
            "Seconds per stage from `mdlc build --timings`; build = whole `mdlc build` process "
            "(Python start-up included), sim = simulator wall time (CSV written); "
            "compiler MB = peak RSS of `mdlc build` and its gcc; sim MB = peak RSS of the simulator.", ""]
    out += stage_table(runs)
    n1, n2 = exp_pair
    if n1 in rc_runs and n2 in rc_runs:
        a, b = rc_runs[n1], rc_runs[n2]
        nlogn = exponent(n1 * math.log(n1), n2 * math.log(n2), n1, n2)
        out += ["", f"Scaling exponent per stage, RC circuit N = {n1} -> {n2} "
                f"(t ~ N^e; N log N corresponds to e = {nlogn:.2f}):", "",
                "| stage | e |", "|---|---|"]
        for s in [*a.stages]:
            if s in b.stages:
                out.append(f"| {s} | {fmt(exponent(a.stages[s], b.stages[s], n1, n2))} |")
        out.append(f"| build (total) | {fmt(exponent(a.build_wall, b.build_wall, n1, n2))} |")
        out.append(f"| simulator RSS | {fmt(exponent(a.sim_rss_mb, b.sim_rss_mb, n1, n2))} |")
    if speed:
        out += ["", "## Simulation speed", "",
                "CPU time of initialization + integration (output excluded: the simulator's "
                f"`--stats`), median of {repeats} runs (scipy: {max(1, repeats // 2)}); references: "
                "integration time only. Every integrator uses the model's experiment annotation "
                "(stop time, output grid) and tolerance 1e-6. The references are the model's "
                "equations written by hand (`bench/handwritten/`, `bench/reference.py`); the final "
                "value of one state shows that they integrate the same equations."]
        for table in speed:
            p = table.problem
            out += ["", f"### {table.model}, N = {table.n}: {len(p.x0)} states, 0 to {p.stop:g} s, "
                    f"{p.points} output points", "",
                    f"| integrator | seconds | {p.check_name}({p.stop:g}) | generated is ... x faster | goal |",
                    "|---|---|---|---|---|",
                    f"| mdlc generated simulator (default -O1) | {table.gen_cpu:.4f} | "
                    f"{table.gen_final:.6g} | 1 | |"]
            for what, t, final, goal in table.rows:
                out.append(f"| {what} | {t:.4f} | {final:.6g} | {t / table.gen_cpu:.2f} | {goal} |")
    Path(args.out).parent.mkdir(parents=True, exist_ok=True)
    Path(args.out).write_text("\n".join(out) + "\n")
    print(f"wrote {args.out} ({elapsed:.0f} s)")


if __name__ == "__main__":
    main()
