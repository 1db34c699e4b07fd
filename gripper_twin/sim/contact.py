"""Contact forces between the fingers and the object, and the grasp: program, close with the field, hold.

Per finger: the sum over its contacts with the object of the normal force (scalar, N), the tangential
(friction) force (vector, N) and the total force the finger exerts on the object (world frame, N), from
``mujoco.mj_contactForce``. ``grasp`` reports the grip force (each finger's normal force, and their mean) and
whether the object is held against gravity once released (it must stay within ``slip_tol_m`` of where it was
in the grip, relative to the base, with the contacts carrying its weight).
"""
from __future__ import annotations

import time
from dataclasses import asdict, dataclass, field

import numpy as np

from ..errors import ParameterError


@dataclass
class FingerContact:
    normal_N: float = 0.0                   # Σ normal forces (≥ 0)
    tangential_N: np.ndarray = field(default_factory=lambda: np.zeros(3))   # Σ friction forces on the object, world
    force_on_object_N: np.ndarray = field(default_factory=lambda: np.zeros(3))  # Σ total force on the object, world
    n_contacts: int = 0

    @property
    def tangential_magnitude_N(self) -> float:
        return float(np.linalg.norm(self.tangential_N))

    def to_dict(self) -> dict:
        return {"normal_N": self.normal_N, "tangential_N": self.tangential_N.tolist(),
                "tangential_magnitude_N": self.tangential_magnitude_N,
                "force_on_object_N": self.force_on_object_N.tolist(), "n_contacts": self.n_contacts}


class ContactReader:
    """Maps contacts to fingers once (geom ids), then sums forces on demand."""

    def __init__(self, model, fingers=("A", "B"), object_body: str = "object"):
        import mujoco

        self.model = model
        self.fingers = tuple(fingers)
        self.geom_finger = {}
        for g in range(model.ngeom):
            name = mujoco.mj_id2name(model, mujoco.mjtObj.mjOBJ_GEOM, g) or ""
            for F in self.fingers:
                if name.startswith(f"{F}_"):
                    self.geom_finger[g] = F
        ob = mujoco.mj_name2id(model, mujoco.mjtObj.mjOBJ_BODY, object_body)
        self.object_geoms = set(np.flatnonzero(model.geom_bodyid == ob).tolist()) if ob >= 0 else set()
        self._f6 = np.zeros(6)

    def read(self, data) -> dict[str, FingerContact]:
        import mujoco

        out = {F: FingerContact() for F in self.fingers}
        f6 = self._f6
        for i in range(data.ncon):
            c = data.contact[i]
            g1, g2 = int(c.geom[0]), int(c.geom[1])
            if g1 in self.object_geoms and g2 in self.geom_finger:
                F, sign = self.geom_finger[g2], -1.0     # f6 acts on geom2 (the finger): the object gets −f6
            elif g2 in self.object_geoms and g1 in self.geom_finger:
                F, sign = self.geom_finger[g1], 1.0      # f6 acts on geom2 (the object)
            else:
                continue
            mujoco.mj_contactForce(self.model, data, i, f6)
            frame = c.frame.reshape(3, 3)
            # contact frame rows: normal (from geom1 to geom2), two tangents; f6: force on geom2 from geom1
            normal_w = frame[0] * f6[0]
            tang_w = frame[1] * f6[1] + frame[2] * f6[2]
            fc = out[F]
            fc.normal_N += float(f6[0])
            fc.tangential_N += sign * tang_w
            fc.force_on_object_N += sign * (normal_w + tang_w)
            fc.n_contacts += 1
        return out


@dataclass
class GraspResult:
    fingers: dict                  # F -> FingerContact at the end of the hold
    grip_force_N: float            # mean normal force per finger
    held: bool
    slip_m: float                  # object displacement relative to the base during the hold
    weight_N: float
    friction_capacity_N: float     # μ·Σ normal
    support_N: float               # upward force of the contacts on the object
    H_program: float
    retention: float
    H_grip: float
    H_grip_kA_m: float
    phases: list                   # (name, sim time s, wall s)
    settled: bool
    coupling: dict
    closed: dict = field(default_factory=dict)   # F -> FingerContact after closing, object still held by the weld
    scene_path: str | None = None
    design: dict | None = None

    def to_dict(self) -> dict:
        d = asdict(self)
        d["fingers"] = {F: fc.to_dict() for F, fc in self.fingers.items()}
        d["closed"] = {F: fc.to_dict() for F, fc in self.closed.items()}
        return d


class _Progress:
    def __init__(self, log):
        self.log = log or (lambda *a: None)
        self.t0 = time.perf_counter()

    def __call__(self, msg):
        self.log(f"[grasp {time.perf_counter() - self.t0:6.2f} s] {msg}")


def grasp(scene=None, surrogate=None, H_grip_kA_m: float = 90.0, H_program: float | None = None,
          retention: float | None = None, ramp_s: float = 0.2, settle_s: float = 0.3, hold_s: float = 0.5,
          release_s: float = 0.1, control_dt: float = 5e-3, slip_tol_m: float = 1e-3, log=print,
          recorder=None, sim=None) -> GraspResult:
    """Program the gripper, close it on the object with the field, release the object, report the grip.

    ``scene``: a :class:`~gripper_twin.sim.mjcf.Scene`, a :class:`~gripper_twin.sim.design.GripperDesign` or
    None (the paper's gripper). Phases: programmed at H = 0, the object held in place, weightless, by the
    ``object_hold`` weld (as if placed by a hand); the field ramps linearly to H_grip over ``ramp_s`` and the
    fingers settle; the weld is released and the object's weight is brought in over ``release_s`` (the table,
    if any, is lowered away); after ``hold_s`` the object must not have moved by more than ``slip_tol_m``
    relative to the base, with the contacts carrying its weight.

    ``recorder``: optional object with ``begin(sim)``, ``log(sim, phase)`` (called every control step) and
    ``end(sim, result)`` — the hook for a rerun recording (:mod:`gripper_twin.sim.recording`).
    """
    import mujoco

    from .simulator import GripperSim

    say = _Progress(log)
    if sim is None:
        sim = GripperSim(scene, surrogate)
    d = sim.design
    if d.object is None:
        raise ParameterError("the scene has no object to grasp")
    if H_program is not None or retention is not None:
        sim.program(d.H_program if H_program is None else H_program, d.retention if retention is None else retention)
    m, data = sim.model, sim.data
    reader = ContactReader(m, sim.fingers)
    H_grip = sim.scales.field_from_kA_m(H_grip_kA_m)
    eq_obj = mujoco.mj_name2id(m, mujoco.mjtObj.mjOBJ_EQUALITY, "object_hold")
    table = mujoco.mj_name2id(m, mujoco.mjtObj.mjOBJ_GEOM, "table")
    phases = []
    say(f"programmed: H_program = {sim.coupling.H_program:.4f} ({sim.scales.field_to_kA_m(sim.coupling.H_program):.1f} kA/m), "
        f"retention = {sim.coupling.retention:.2f}; N = {d.segments} segments/finger, dt = {m.opt.timestep * 1e3:g} ms, "
        f"gap {sim.scene.gap_m * 1e3:.2f} mm, object {d.object.shape} {d.object.mass_kg * 1e3:g} g")
    phase = "programmed"

    def on_control(s):
        if recorder is not None:
            recorder.log(s, phase)

    if recorder is not None:
        recorder.begin(sim)
    w0 = time.perf_counter()
    sim.settle(max_time_s=settle_s, on_control=on_control)
    phases.append(("programmed", data.time, time.perf_counter() - w0))
    phase = "closing"
    say(f"closing: field 0 -> {H_grip_kA_m:g} kA/m (H = {H_grip:.4f}) over {ramp_s:g} s")
    w0 = time.perf_counter()
    sim.ramp_field(H_grip, ramp_s, control_dt, on_control=on_control)
    sim.settle(max_time_s=settle_s, min_time_s=0.05, on_control=on_control)
    phases.append(("closed", data.time, time.perf_counter() - w0))
    closed = reader.read(data)
    say("closed: " + ", ".join(f"{F}: N = {fc.normal_N:.3f} N ({fc.n_contacts} contacts)" for F, fc in closed.items()))
    phase = "release"
    w0 = time.perf_counter()
    # the object is weightless while held (gravcomp 1, compiled in by mjcf); release the weld, then bring its
    # weight in over release_s (and lower the table, if any, out of the way)
    if eq_obj >= 0:
        data.eq_active[eq_obj] = 0
    n = max(1, int(round(release_s / control_dt)))
    sub = max(1, int(round(control_dt / m.opt.timestep)))
    z0 = m.geom_pos[table, 2].copy() if table >= 0 else None
    gc0 = float(m.body_gravcomp[sim.object_body])
    for i in range(1, n + 1):
        m.body_gravcomp[sim.object_body] = gc0 * (1.0 - i / n)
        if table >= 0:
            m.geom_pos[table, 2] = z0 - 0.02 * i / n
        sim.step(sub)
        on_control(sim)
    phases.append(("released", data.time, time.perf_counter() - w0))
    say("released the object: its weight is on the fingers")
    phase = "hold"
    base = data.mocap_pos[sim.base_mocap].copy()
    rel0 = sim.object_pos() - base
    w0 = time.perf_counter()
    sim.settle(max_time_s=hold_s, min_time_s=hold_s, on_control=on_control)
    settled = sim.finger_speed() < 1e-3
    phases.append(("hold", data.time, time.perf_counter() - w0))
    rel1 = sim.object_pos() - data.mocap_pos[sim.base_mocap]
    slip = float(np.linalg.norm(rel1 - rel0))
    fin = reader.read(data)
    weight = float(m.body_subtreemass[sim.object_body] * np.linalg.norm(m.opt.gravity))
    normals = [fc.normal_N for fc in fin.values()]
    support = float(sum(fc.force_on_object_N[2] for fc in fin.values()))
    cap = float(d.object.friction * sum(normals))
    in_contact = all(fc.n_contacts > 0 for fc in fin.values())
    held = bool(in_contact and slip <= slip_tol_m and (weight == 0 or support >= 0.9 * weight))
    res = GraspResult(fingers=fin, grip_force_N=float(np.mean(normals)), held=held, slip_m=slip, weight_N=weight,
                      friction_capacity_N=cap, support_N=support, H_program=sim.coupling.H_program,
                      retention=sim.coupling.retention, H_grip=H_grip, H_grip_kA_m=H_grip_kA_m, phases=phases,
                      settled=settled, coupling=sim.coupling.stats(), closed=closed,
                      scene_path=str(sim.scene.path) if sim.scene.path else None, design=d.to_dict())
    say("hold: " + ", ".join(f"{F}: normal {fc.normal_N:.3f} N, friction {fc.tangential_magnitude_N:.3f} N"
                             for F, fc in fin.items())
        + f"; object weight {weight:.3f} N, contact support {support:.3f} N, slip {slip * 1e3:.3f} mm -> "
        + ("HELD" if held else "NOT HELD"))
    if recorder is not None:
        recorder.end(sim, res)
    return res
