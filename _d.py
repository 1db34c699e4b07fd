import sys, numpy as np, mujoco
sys.path.insert(0, "tests")
from sim_support import TINY
from gripper_twin.surrogate import Surrogate, load
from gripper_twin.surrogate import build as build_mod
from gripper_twin.sim.design import GripperDesign, ObjectSpec
from gripper_twin.sim.simulator import GripperSim
build_mod.build(TINY, "/tmp/tiny_sur", workers=1, progress=False, log=lambda *a: None)
sur = Surrogate(load("/tmp/tiny_sur"))
for name, ob in {"sphere": ObjectSpec(shape="sphere", size_m=(0.008,), mass_kg=0.0005, friction=0.2), "default": ObjectSpec()}.items():
    sim = GripperSim(GripperDesign(object=ob), sur)
    lo, hi = sim.coupling.field_range
    rng = np.random.default_rng(0)
    m, d = sim.model, sim.data
    bad = []; worst = (0, None)
    for k in range(20000):
        sim.set_field(float(rng.choice([0.0, hi, lo, rng.uniform(lo, hi)])))
        for _ in range(5):
            mujoco.mj_step(m, d)
            if d.ncon:
                i = int(np.argmin(d.contact.dist)); dm = d.contact.dist[i]
                if dm < -2.5e-3:
                    c = d.contact[i]
                    bad.append((int(round(d.time/m.opt.timestep)), float(dm), m.geom(c.geom1).name, m.geom(c.geom2).name))
    print(name, "steps beyond 2.5 mm:", len(bad), "of 100000")
    # group into episodes of consecutive steps
    runs = []
    for b in bad:
        if runs and b[0] - runs[-1][-1][0] <= 1: runs[-1].append(b)
        else: runs.append([b])
    for r in runs[:10]:
        print("  run", r[0][0], "len", len(r), "min", min(x[1] for x in r), set((x[2], x[3]) for x in r))
    print("  runs:", len(runs), "longest", max((len(r) for r in runs), default=0))
