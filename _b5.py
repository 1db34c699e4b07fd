import time, rerun as rr
from gripper_twin.scenes.run import SceneRuntime, load_scene
from gripper_twin.replay.sim import mujoco_geoms, _archetype, _part
rt = SceneRuntime(load_scene("envs/paper_gripper.toml"), None)
g = mujoco_geoms(rt.sim.model)
print(len(g), {x.kind for x in g})
s = rr.RecordingStream("x"); s.save("/tmp/y.rrd")
for rep in range(3):
    t=time.perf_counter(); a=[_archetype(rr, x) for x in g]; t1=time.perf_counter()
    names=[f"world/bodies/{_part(x.body or 'w')}/{_part(x.name)}" for x in g]; t2=time.perf_counter()
    for n, x in zip(names, a): s.log(n, x, static=True)
    t3=time.perf_counter()
    print(f"arch {1e3*(t1-t):.1f} part {1e3*(t2-t1):.1f} log {1e3*(t3-t2):.1f} ms")
