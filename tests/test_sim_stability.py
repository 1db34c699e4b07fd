"""Long episodes stay numerically stable: 10^5 physics steps with the field switched at every control step,
for the default object and for extreme objects (heavy and large, light and small, slippery). Penetration
(MuJoCo's contact distance, ``data.contact.dist``) and speeds are checked after every physics step; a state
that went non-finite would make MuJoCo reset the data, which the final ``data.time`` check catches."""
from __future__ import annotations

import mujoco
import numpy as np
import pytest

from gripper_twin.sim.design import GripperDesign, ObjectSpec
from gripper_twin.sim.simulator import GripperSim

from sim_support import tiny_sur  # noqa: F401

N_STEPS = 100_000       # physics steps per episode (dt = 1 ms: 100 s simulated)
CONTROL_EVERY = 5       # physics steps per control step: the field changes at every one of them
# Stated tolerance on contact interpenetration: half the finger thickness (2.5 mm), after every physics step.
# The 0.5 g, 8 mm sphere was the hardest case: its placement weld flings it back into a finger at up to 2.6 m/s,
# 2.6 mm deep in the step before the contact is found, and with MuJoCo's time constant clamped at 2·dt
# (refsafe) it reached 3.34–3.39 mm. Box and sphere contacts now use a time constant of one step, in MuJoCo's
# direct (−stiffness, −damping) form that is not clamped (GripperDesign.contact_timeconst): measured 2.27 mm
# for it and 1.69–1.70 mm for the boxes (2.21–2.22 mm before); the cylinder keeps two steps.
PENETRATION_TOL_M = 2.5e-3

OBJECTS = {
    "default box": ObjectSpec(),
    "heavy large box": ObjectSpec(shape="box", size_m=(0.03, 0.03, 0.03), mass_kg=0.1, friction=1.5),
    "light small sphere": ObjectSpec(shape="sphere", size_m=(0.008,), mass_kg=0.0005, friction=0.2),
    "slippery cylinder": ObjectSpec(shape="cylinder", size_m=(0.02, 0.01), mass_kg=0.02, friction=0.05),
    # corners of the gymnasium env's domain randomisation (gripper_twin/env/grasp.py: extents 0.8–1.0 ×
    # the nominal 20 mm box, mass 5–50 g, friction 0.3–1.0)
    "randomisation: small light slippery": ObjectSpec(size_m=(0.016, 0.016, 0.016), mass_kg=0.005, friction=0.3),
    "randomisation: small heavy slippery": ObjectSpec(size_m=(0.016, 0.016, 0.016), mass_kg=0.05, friction=0.3),
    "randomisation: large heavy grippy": ObjectSpec(size_m=(0.02, 0.02, 0.02), mass_kg=0.05, friction=1.0),
}


@pytest.mark.parametrize("name", list(OBJECTS))
def test_long_episode_with_field_switching_every_control_step(tiny_sur, name):  # noqa: F811
    sim = GripperSim(GripperDesign(object=OBJECTS[name]), tiny_sur)
    lo, hi = sim.coupling.field_range
    rng = np.random.default_rng(0)
    m, d = sim.model, sim.data
    step = mujoco.mj_step
    max_speed, min_dist, worst_at = 0.0, np.inf, -1
    for k in range(N_STEPS // CONTROL_EVERY):
        # switch among off, on, reversed and random levels: the harshest control an agent can send
        sim.set_field(float(rng.choice([0.0, hi, lo, rng.uniform(lo, hi)])))
        for _ in range(CONTROL_EVERY):   # one physics step at a time: penetration and speed after every step
            step(m, d)
            if d.ncon:
                dmin = d.contact.dist.min()
                if dmin < min_dist:
                    min_dist, worst_at = float(dmin), int(round(d.time / m.opt.timestep))
            v = np.abs(d.qvel).max()
            if v > max_speed:
                max_speed = float(v)
    assert d.time == pytest.approx(N_STEPS * m.opt.timestep, rel=1e-9)  # never auto-reset by MuJoCo
    assert np.all(np.isfinite(d.qpos)) and np.all(np.isfinite(d.qvel))
    # no energy blow-up: joint/body speeds stay physical (a free-falling object reaches ~2 m/s on this rig;
    # the fingers' first mode at full stroke ~ 240 rad/s × O(1) rad)
    assert max_speed < 1e3, max_speed
    assert min_dist > -PENETRATION_TOL_M, (f"{name}: {-min_dist * 1e3:.2f} mm deep at step {worst_at} "
                                           f"(> {PENETRATION_TOL_M * 1e3:g} mm)")
