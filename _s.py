import json, time, numpy as np
from gripper_twin.surrogate import load, Surrogate
from gripper_twin.surrogate.spec import SurrogateSpec
from gripper_twin.surrogate.build import compute_column
t = load(); m = t.meta
rows = m["accuracy"]["rows"]
cols = {}
for r in rows: cols.setdefault((r["H_program"], r["retention"]), []).append(r)
for k, v in cols.items(): print(k, len(v), round(v[0]["fe_wall_s_per_point"],2), [round(x["H"],3) for x in v])
print(m["accuracy"].keys())
print({k: m["accuracy"][k] for k in m["accuracy"] if k != "rows"})
