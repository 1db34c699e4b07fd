"""Command line of a benchmark made of named parts: ``python -m gripper_twin.bench.X PART [--json OUT]``."""
from __future__ import annotations

import argparse
import json
import os
import time
from pathlib import Path

from ..io import atomic_write_text, json_default


def run_part(prog: str, parts: dict, argv=None) -> dict:
    """Run the part named on the command line (each part: ``f(log=print) -> dict``), add its wall time (s) and
    the load average, write it to ``--json`` (atomically) if given, and return it."""
    p = argparse.ArgumentParser(prog=prog)
    p.add_argument("part", choices=sorted(parts))
    p.add_argument("--json")
    a = p.parse_args(argv)
    t0 = time.perf_counter()
    out = parts[a.part](log=lambda *x: print(*x, flush=True))
    out["total_wall_s"] = time.perf_counter() - t0
    out["load_average"] = os.getloadavg()
    if a.json:
        atomic_write_text(Path(a.json), json.dumps(out, indent=1, default=json_default))
    return out
