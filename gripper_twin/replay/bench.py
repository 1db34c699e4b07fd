"""Overhead of recording an FE program: recorded / unrecorded wall time, measured in one process.

Each repetition runs the same program twice from a fresh :class:`~gripper_twin.fe.solver.Cantilever`
(mesh and assembly set-up included in both): once plain, once with ``keep_states=True`` followed by
:func:`~.fe.record_program` into a temporary folder. The order alternates between repetitions so that a
drift of the machine's speed does not favour one side; medians are reported. The one-off cost of importing
rerun and matplotlib is measured before, separately, and is not in the ratio; one unrecorded warm-up run
(not counted) precedes the measurements.
"""
from __future__ import annotations

import statistics
import tempfile
import time
from pathlib import Path


def bench_overhead(model, program, repeat: int = 3, color_by: str = "u_y") -> dict:
    from ..fe import Cantilever
    from .fe import record_program

    t0 = time.perf_counter()
    import matplotlib  # noqa: F401
    import rerun  # noqa: F401
    import rerun.blueprint  # noqa: F401
    import_s = time.perf_counter() - t0

    t0 = time.perf_counter()
    Cantilever(model).run(program)  # warm-up (solver libraries, caches), not counted
    warmup_s = time.perf_counter() - t0
    plain, recorded, run_states, record = [], [], [], []
    size = steps = dofs = None
    tips = []
    with tempfile.TemporaryDirectory(prefix="gt_replay_bench_") as tmp:
        out = Path(tmp) / "bench.rrd"
        for i in range(repeat):
            for which in (("plain", "recorded") if i % 2 == 0 else ("recorded", "plain")):
                t0 = time.perf_counter()
                cant = Cantilever(model)
                if which == "plain":
                    res = cant.run(program)
                    plain.append(time.perf_counter() - t0)
                    tips.append(res.history[-1].tip_uy)
                else:
                    res = cant.run(program, keep_states=True)
                    t1 = time.perf_counter()
                    record_program(res, out, color_by=color_by, cantilever=cant)
                    t2 = time.perf_counter()
                    recorded.append(t2 - t0)
                    run_states.append(t1 - t0)
                    record.append(t2 - t1)
                    size = out.stat().st_size
                    steps, dofs = len(res.history), res.dofs
                    tips.append(res.history[-1].tip_uy)
    med = statistics.median
    return {
        "method": __doc__.split("\n\n")[1].replace("\n", " "),
        "repeat": repeat, "load_steps": steps, "dofs": dofs, "color_by": color_by,
        "plain_s": med(plain), "recorded_s": med(recorded), "ratio": med(recorded) / med(plain),
        "ratio_of_minima": min(recorded) / min(plain), "record_over_plain": med(record) / med(plain),
        "run_with_states_s": med(run_states), "record_s": med(record),
        "record_per_step_ms": 1e3 * med(record) / max(steps or 1, 1),
        "file_bytes": size, "import_rerun_matplotlib_s": import_s, "warmup_s": warmup_s,
        # identical runs differ in the last digits with the threaded PARDISO solver, so compare with a tolerance
        "tip_uy_spread": max(tips) - min(tips),
        "same_answer": max(tips) - min(tips) <= 1e-9 * max(1.0, max(abs(t) for t in tips)),
        "samples": {"plain_s": plain, "recorded_s": recorded},
    }
