import json
from gripper_twin.replay.bench import bench_scene_overhead
r = bench_scene_overhead(repeat=5); r.pop("samples"); print(json.dumps(r, indent=1))
