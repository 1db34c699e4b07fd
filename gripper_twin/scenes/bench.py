"""Cost of recording a scene's replay against the scene's own simulation (``python -c "from
gripper_twin.scenes.bench import bench_scene_overhead as b; print(b(repeat=7))"``)."""
from __future__ import annotations

import statistics
import tempfile
import time
from pathlib import Path

from .run import run_scene


def bench_scene_overhead(scene="paper_gripper", repeat: int = 5) -> dict:
    """Cost of recording a scene (:func:`gripper_twin.scenes.run_scene`): recorded minus unrecorded wall time.

    Each repetition runs the scene twice, unrecorded and recorded to a temporary .rrd (alternating order);
    the wall times are of the whole ``run_scene`` call (set-up, phase loop, opening and closing the
    recording). ``record_over_sim`` = median(recorded − unrecorded) / median(unrecorded phase loop): the
    recording's cost in units of the simulation's own; ``pair_ratio_min`` / ``pair_ratio_median``: the same
    ratio per repetition, (recorded − unrecorded) / its unrecorded phase loop, less sensitive to a slow
    repetition on a shared machine. CPU times (``time.process_time``: all threads of the
    process, rerun's encoder included) are reported too; they depend less on other load on the machine than
    wall times. One unrecorded and one recorded warm-up run (imports,
    the surrogate's cache, rerun's first stream) are not counted.
    """
    from ..io import data_path

    path = data_path("envs", f"{scene}.toml") if "/" not in str(scene) and not str(scene).endswith(".toml") else scene
    plain, recorded, loop, sim_s, grips = [], [], [], None, []
    cpu = {"plain": [], "recorded": []}
    with tempfile.TemporaryDirectory(prefix="gt_scene_bench_") as tmp:
        out = Path(tmp) / "scene.rrd"
        run_scene(path, rerun=False)
        run_scene(path, rerun=str(out))
        for i in range(repeat):
            for which in (("plain", "recorded") if i % 2 == 0 else ("recorded", "plain")):
                t0, c0 = time.perf_counter(), time.process_time()
                r = run_scene(path, rerun=False if which == "plain" else str(out))
                dt = time.perf_counter() - t0
                cpu[which].append(time.process_time() - c0)
                (plain if which == "plain" else recorded).append(dt)
                if which == "plain":
                    loop.append(r.wall_s)
                sim_s = r.sim_time_s
                grips.append(r.grip_force_N)
        size = out.stat().st_size
    med = statistics.median
    extra = [r - p for r, p in zip(recorded, plain)]
    pair = [e / lp for e, lp in zip(extra, loop)]
    return {"scene": str(path), "repeat": repeat, "sim_time_s": sim_s,
            "plain_s": med(plain), "recorded_s": med(recorded), "phase_loop_s": med(loop),
            "record_s": med(extra), "record_over_sim": med(extra) / med(loop),
            "pair_ratio_min": min(pair), "pair_ratio_median": med(pair),
            "sim_wall_per_sim_s": med(loop) / sim_s, "record_wall_per_sim_s": med(extra) / sim_s,
            "cpu_plain_s": med(cpu["plain"]), "cpu_recorded_s": med(cpu["recorded"]),
            "cpu_record_over_plain_run": (med(cpu["recorded"]) - med(cpu["plain"])) / med(cpu["plain"]),
            "file_bytes": size, "same_answer": len(set(grips)) == 1,
            "samples": {"plain_s": plain, "recorded_s": recorded, "phase_loop_s": loop, "pair_ratio": pair}}
