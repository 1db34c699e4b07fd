"""Issue 17's whole-process comparison in one run: this solver's ``program --mesh 100,4,8 --steps 20`` and the
NGSolve peer (:mod:`ngsolve_paper`, same settings), alternating, in fresh processes (a stand-alone script).

Per process: wall time and CPU time (user + system of the process and its children: the peer's C++
compiler included); for the peer also its own JSON split (compile, assembly, factorisation, solve per
Newton iteration). Prints one JSON line per process and a summary line with the ratios (ours / peer) of the
medians.

Run from the repository root (the package of this checkout; the peer with NGSolve's venv)::

    /work/venv/bin/python bench/peers/same_run.py --rounds 2 --ngs-python /work/venv-ngs/bin/python
"""
from __future__ import annotations

import argparse
import json
import os
import resource
import statistics
import subprocess
import sys
import time
from pathlib import Path

HERE = Path(__file__).resolve().parent
ROOT = HERE.parent.parent


def timed(cmd: list[str], env: dict) -> tuple[float, float, str]:
    """(wall s, CPU s of the child and its children, stdout) of one fresh process."""
    r0 = resource.getrusage(resource.RUSAGE_CHILDREN)
    t0 = time.perf_counter()
    out = subprocess.run(cmd, capture_output=True, text=True, env=env, cwd=ROOT)
    wall = time.perf_counter() - t0
    r1 = resource.getrusage(resource.RUSAGE_CHILDREN)
    if out.returncode != 0:
        raise SystemExit(f"{' '.join(cmd)} failed: {out.stderr.strip().splitlines()[-1:]}")
    cpu = (r1.ru_utime - r0.ru_utime) + (r1.ru_stime - r0.ru_stime)
    return wall, cpu, out.stdout


def main() -> int:
    ap = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    ap.add_argument("--rounds", type=int, default=2)
    ap.add_argument("--mesh", default="100,4,8")
    ap.add_argument("--steps", type=int, default=20)
    ap.add_argument("--python", default=sys.executable, help="Python of this package (default: this one)")
    ap.add_argument("--ngs-python", default="/work/venv-ngs/bin/python", help="Python with NGSolve ('' to skip)")
    ap.add_argument("--peer-args", default="", help="extra arguments of the peer, e.g. '--no-realcompile'")
    a = ap.parse_args()
    env = dict(os.environ, PYTHONPATH=str(ROOT))
    ngs_env = dict(os.environ, PATH=f"{Path(a.ngs_python).parent}:{os.environ.get('PATH', '')}")
    ours_cmd = [a.python, "-m", "gripper_twin", "program", "--mesh", a.mesh, "--steps", str(a.steps)]
    peer_cmd = [a.ngs_python, str(HERE / "ngsolve_paper.py"), "--mesh", a.mesh, "--steps", str(a.steps),
                *a.peer_args.split()]
    rows = {"ours": [], "peer": []}
    for k in range(a.rounds):
        wall, cpu, out = timed(ours_cmd, env)
        line = next(s for s in out.splitlines() if "Newton iterations" in s)
        row = {"who": "ours", "round": k, "wall_s": round(wall, 3), "cpu_s": round(cpu, 3), "summary": line.strip()}
        rows["ours"].append(row)
        print(json.dumps(row), flush=True)
        if a.ngs_python:
            wall, cpu, out = timed(peer_cmd, ngs_env)
            row = {"who": "peer", "round": k, "wall_s": round(wall, 3), "cpu_s": round(cpu, 3),
                   **json.loads(out.strip().splitlines()[-1])}
            rows["peer"].append(row)
            print(json.dumps(row), flush=True)
    med = {w: {q: statistics.median(r[q] for r in v) for q in ("wall_s", "cpu_s")} for w, v in rows.items() if v}
    summary = {"load_average": round(os.getloadavg()[0], 1), "median": med}
    if "peer" in med:
        summary["ratio_ours_over_peer"] = {q: round(med["ours"][q] / med["peer"][q], 3) for q in ("wall_s", "cpu_s")}
    print(json.dumps(summary))
    return 0


if __name__ == "__main__":
    raise SystemExit(main())
