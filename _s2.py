import time, numpy as np
from gripper_twin.surrogate import load, Surrogate
from gripper_twin.surrogate.spec import SurrogateSpec
from gripper_twin.surrogate.build import compute_column
t = load(); sur = Surrogate(t); spec = t.spec
for hp, r, hs in [(0.014206244146936303, 0.15588758046297002, [-0.10425783206207723, 0.0960]), (0.1160740427658757, 0.5783585575305464, [0.13469074888479063])]:
    s2 = SurrogateSpec(design=spec.design, H_program=(0.0, hp), retention=(0.0, r), H=spec.H, n_centreline=spec.n_centreline)
    t0 = time.perf_counter()
    fe = compute_column(s2.to_dict(), 1, 1, H_values=np.array(hs))
    print(hp, r, "wall", time.perf_counter() - t0, fe["tip"][:, 1])
    q = sur.query(hp, r, np.array(hs))
    print(np.abs(q.tip[:, :2] - fe["tip"][:, :2]).max(1) / np.maximum(np.abs(fe["tip"][:, 1]), 0.2))
