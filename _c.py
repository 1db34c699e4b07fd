import json, time, sys
import gymnasium as gym
import gripper_twin.env
from gripper_twin.env.baselines import evaluate, load_policy, ScriptedController
from gripper_twin.env.compare import paired_difference
n = int(sys.argv[1])
e = gym.make("GripperTwin/Grasp-v0", randomize=True)
t = time.perf_counter()
tr = evaluate(load_policy("trained"), env=e, episodes=n)
sc = evaluate(ScriptedController(), env=e, episodes=n)
pdiff = paired_difference(tr.success_flags, sc.success_flags)
print(n, "episodes", round(time.perf_counter() - t, 1), "s", tr.success_rate, sc.success_rate, json.dumps(pdiff.to_dict()))
