"""A running gripper: MuJoCo model + data + surrogate coupling, with field control and finger-frame read-outs."""
from __future__ import annotations

import numpy as np

from ..errors import ParameterError, SimulationError  # noqa: F401  (SimulationError: re-exported here)
from ..units import Scales
from .coupling import SurrogateCoupling
from .design import GripperDesign
from .mjcf import FINGER_AXES, Scene, build_scene


class GripperSim:
    """``GripperSim(scene or design)``: the programmed gripper at H = 0, fingers placed on their rest shape.

    Field values are dimensionless (surrogate units, world +x); :meth:`set_field_kA_m` converts with the
    design's G_MAE. ``model.qpos_spring`` etc. are model fields: :meth:`reset` puts the data back to the
    programmed state but the coupling keeps the model at the last field set (mj_resetData does not reset them).
    """

    def __init__(self, scene: Scene | GripperDesign | None = None, surrogate=None):
        import mujoco

        from ..surrogate import Surrogate, load

        if scene is None or isinstance(scene, GripperDesign):
            design = scene or GripperDesign()
            if surrogate is None:
                surrogate = Surrogate(load(design.surrogate))
            scene = build_scene(design, surrogate)
        if surrogate is None:
            surrogate = Surrogate(load(scene.design.surrogate or scene.surrogate_path))
        self.scene = scene
        self.design = scene.design
        self.sur = surrogate
        self.model = mujoco.MjModel.from_xml_string(scene.xml)
        self.data = mujoco.MjData(self.model)
        self.scales = Scales(G_MAE_Pa=self.design.finger.G_MAE_Pa, h_m=self.design.finger.thickness_m)
        self.coupling = SurrogateCoupling(self.model, scene, surrogate)
        self.fingers = self.coupling.fingers
        self.site_tip = {F: mujoco.mj_name2id(self.model, mujoco.mjtObj.mjOBJ_SITE, f"{F}_tip") for F in self.fingers}
        self.site_corner = {F: mujoco.mj_name2id(self.model, mujoco.mjtObj.mjOBJ_SITE, f"{F}_corner") for F in self.fingers}
        self.tip_body = {F: mujoco.mj_name2id(self.model, mujoco.mjtObj.mjOBJ_BODY, f"{F}_seg{self.design.segments}")
                         for F in self.fingers}
        self.base_mocap = int(self.model.body_mocapid[mujoco.mj_name2id(self.model, mujoco.mjtObj.mjOBJ_BODY, "base")])
        self.object_body = mujoco.mj_name2id(self.model, mujoco.mjtObj.mjOBJ_BODY, "object")
        self.set_field(0.0)
        self.reset()

    # ------------------------------------------------------------------ state
    def reset(self, field: float | None = None):
        """Data back to t = 0 with every finger on its current rest shape (and the object at its start)."""
        import mujoco

        if field is not None:
            self.set_field(field)
        mujoco.mj_resetData(self.model, self.data)
        for F in self.fingers:
            self.data.qpos[self.coupling.qadr[F]] = self.model.qpos_spring[self.coupling.qadr[F]]
        self.data.mocap_pos[self.base_mocap] = self.scene.base_pos
        mujoco.mj_forward(self.model, self.data)

    def program(self, H_program: float, retention: float = 1.0):
        """Re-program the fingers (a new surrogate slice); field back to 0 and data reset."""
        self.coupling.program(H_program, retention)
        self.set_field(0.0)
        self.reset()

    # ------------------------------------------------------------------ field
    @property
    def H(self) -> float:
        return self.coupling.H

    def set_field(self, H: float) -> bool:
        lo, hi = self.coupling.field_range
        if not lo <= H <= hi:
            raise ParameterError(f"field H = {H:.6g} ({self.scales.field_to_kA_m(H):.1f} kA/m) is outside the "
                                 f"surrogate's range [{lo:g}, {hi:g}] ([{self.scales.field_to_kA_m(lo):.1f}, "
                                 f"{self.scales.field_to_kA_m(hi):.1f}] kA/m)")
        return self.coupling.set_field(H)

    def set_field_kA_m(self, H_kA_m: float) -> bool:
        return self.set_field(self.scales.field_from_kA_m(H_kA_m))

    # ------------------------------------------------------------------ stepping
    def step(self, n: int = 1):
        import mujoco

        mujoco.mj_step(self.model, self.data, nstep=int(n))

    def ramp_field(self, H_target: float, duration_s: float, control_dt: float = 5e-3, on_control=None):
        """Linear field ramp from the current field, the coupling updated every control step."""
        H0 = self.H
        n_ctrl = max(1, int(round(duration_s / control_dt)))
        sub = max(1, int(round(control_dt / self.model.opt.timestep)))
        for i in range(1, n_ctrl + 1):
            self.set_field(H0 + (H_target - H0) * i / n_ctrl)
            self.step(sub)
            if on_control is not None:
                on_control(self)

    def finger_speed(self) -> float:
        """Largest finger joint speed (rad/s)."""
        return max(float(np.abs(self.data.qvel[self.coupling.dadr[F]]).max()) for F in self.fingers)

    def settle(self, tol: float = 1e-4, max_time_s: float = 2.0, min_time_s: float = 0.0, chunk: int = 20,
               on_control=None) -> float:
        """Step until every finger joint speed < tol (rad/s); returns the simulated time it took."""
        import mujoco

        dt = self.model.opt.timestep
        n = 0
        while True:
            self.step(chunk)
            n += chunk
            if on_control is not None:
                on_control(self)
            t = n * dt            # counted, not data.time: MuJoCo resets the data (time = 0) if it goes unstable
            speed = self.finger_speed()
            if not np.isfinite(speed) or self.data.warning[mujoco.mjtWarning.mjWARN_BADQACC].number > 0:
                raise SimulationError(f"the simulation went unstable (bad acceleration) at t = {self.data.time:.4f} s; "
                                      f"reduce the time step (now {dt:g} s)")
            if t >= min_time_s and speed < tol:
                return t
            if t >= max_time_s:
                return t

    # ------------------------------------------------------------------ read-outs
    def to_finger_frame(self, F: str, p_world: np.ndarray) -> np.ndarray:
        """World point → finger frame (m): x along the finger from the clamp, y toward the MAE side."""
        return FINGER_AXES[F].T @ (np.asarray(p_world) - self.data.mocap_pos[self.base_mocap]
                                   - (self.scene.finger_origin[F] - self.scene.base_pos))

    def vec_to_finger_frame(self, F: str, v_world: np.ndarray) -> np.ndarray:
        return FINGER_AXES[F].T @ np.asarray(v_world)

    def tip(self, F: str) -> np.ndarray:
        """(x, y, rotation) of the end-face midpoint in the finger frame: metres, metres, radians."""
        p = self.to_finger_frame(F, self.data.site_xpos[self.site_tip[F]])
        rot = float(self.data.qpos[self.coupling.qadr[F]].sum())
        return np.array([p[0], p[1], rot])

    def tip_displacement_h(self, F: str) -> np.ndarray:
        """(u_x, u_y, rotation) of the end-face midpoint in h: the FE's tip kinematics."""
        t = self.tip(F)
        h = self.design.finger.thickness_m
        return np.array([t[0] / h - self.scene.layout.length, t[1] / h - 0.5, t[2]])

    def object_pos(self) -> np.ndarray | None:
        return None if self.object_body < 0 else self.data.xpos[self.object_body].copy()
