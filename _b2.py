import time
import numpy as np
from gripper_twin.scenes.run import SceneRuntime, load_scene
from gripper_twin.replay.sim import SimRecorder, mujoco_geoms, mujoco_frame
import rerun
spec = load_scene("envs/paper_gripper.toml")
rt = SceneRuntime(spec, None)
sim = rt.sim
for rep in range(3):
    T = {}
    t = time.perf_counter(); rec = SimRecorder("/tmp/x.rrd", every=2); T["open"] = time.perf_counter() - t
    t = time.perf_counter(); g = mujoco_geoms(sim.model); T["geoms"] = time.perf_counter() - t
    t = time.perf_counter(); rec.log_geometry(g); T["log_geometry"] = time.perf_counter() - t
    t = time.perf_counter()
    for i in range(95):
        fr = mujoco_frame(sim.model, sim.data, scalars={"a/b": 1.0, "a/c": 2.0, "x/y": 3.0})
    T["mujoco_frame x95"] = time.perf_counter() - t
    t = time.perf_counter()
    for i in range(190):
        rec.log_frame(fr["time"] + i, fr["bodies"], fr["contacts"], fr["forces"], fr["scalars"])
    T["log_frame x190"] = time.perf_counter() - t
    t = time.perf_counter(); rec.flush(); T["flush"] = time.perf_counter() - t
    t = time.perf_counter(); rec._rec.send_blueprint(__import__("gripper_twin.replay.blueprint", fromlist=["x"]).sim_blueprint(["a", "x"])); T["blueprint"] = time.perf_counter() - t
    t = time.perf_counter(); rec._rec.close(); T["close"] = time.perf_counter() - t
    print({k: round(v * 1e3, 1) for k, v in T.items()}, "ms")
