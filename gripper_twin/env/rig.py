"""The grasp task's physical set-up on top of :class:`gripper_twin.sim.GripperSim`.

What this adds to the simulator (through its public API; nothing in :mod:`gripper_twin.sim` is changed):

* **A lift carriage** (:func:`with_lift_carriage`). In the generated scene the fingers hang from the mocap body
  ``base``. A mocap body has no velocity in MuJoCo, so when it is moved the fingers are teleported and friction,
  a velocity-level constraint, does not drag a pinched object along: measured, a 10 g box gripped with 2 × 1.2 N
  stays where it is while the base rises 3 cm. The scene is therefore rewritten so that the fingers (and the
  base geom) hang from a dynamic body ``carriage`` on a vertical slide joint, driven by an actuator
  ``carriage_lift``: ctrl = commanded velocity, its integral (the actuator's activation) = commanded height,
  force = kp·(height − z) − kv·ż + weight (:attr:`GraspRig.LIFT_BANDWIDTH_HZ`). The env sets a constant
  velocity per force-check chunk (5 ms), so the commanded height is piecewise linear and continuous inside
  MuJoCo's own stepping (``mj_step(nstep)``, no Python per physics step). Two earlier variants were measured
  and rejected: the carriage welded to the mocap with the mocap moved every 5 ms (the stiff weld jerks the
  carriage and a pinched object slips 4–5 mm per 3 cm lift even with a 10× friction margin), and the mocap
  moved at every physics step (no slip, but a Python loop over physics steps: +30 % env overhead). The mocap
  ``base`` is kept at the commanded height (for code that reads it, e.g. :meth:`GripperSim.tip`).
* **The object on the table**: the ``object_hold`` weld (which holds the object weightless for
  :func:`gripper_twin.sim.grasp`) starts inactive and the object's gravity compensation is 0.
* **Per-episode object parameters** (:meth:`GraspRig.set_object`): size, mass, friction are written into the
  model (geom size, bounding sphere and box, body mass and inertia, friction), and the table is moved so that
  the object stands on it with its centre at the programmed fingertips' height. ``mj_resetData`` does not
  reset model fields, so every reset writes all of them.
* **Fast per-finger normal forces** (:meth:`GraspRig.normal_forces`): the sum of the contacts' normal forces
  from ``efc_force`` (elliptic cones: the first row of a contact is its normal force), vectorised with the
  geom → finger map of :class:`gripper_twin.sim.contact.ContactReader`. It equals ``ContactReader.read`` (a
  test checks it) at a fraction of the cost, which matters for the env's overhead.
"""
from __future__ import annotations

import dataclasses
import math
import time
import xml.etree.ElementTree as ET

import mujoco
import numpy as np

from ..errors import ParameterError

_SURROGATES: dict = {}



SHAPES = {"box": int(mujoco.mjtGeom.mjGEOM_BOX), "cylinder": int(mujoco.mjtGeom.mjGEOM_CYLINDER),
          "sphere": int(mujoco.mjtGeom.mjGEOM_SPHERE)}
GRIP_SENSOR_SLOTS = 16   # contacts a grip sensor reports (more found: GraspRig.normal_forces falls back to a loop)


def surrogate_for(path=None):
    """The surrogate of a table path (None = the shipped paper finger), loaded once per process."""
    key = None if path is None else str(path)
    if key not in _SURROGATES:
        from ..surrogate import Surrogate, load

        _SURROGATES[key] = Surrogate(load(path))
    return _SURROGATES[key]


def with_lift_carriage(scene):
    """A copy of ``scene`` whose fingers (and the base geom) hang from a driven carriage (see the module doc)."""
    root = ET.fromstring(scene.xml)
    wb = root.find("worldbody")
    base = wb.find("body[@name='base']") if wb is not None else None
    if base is None or base.get("mocap") != "true":
        raise ParameterError("the scene has no mocap body 'base': not a gripper_twin scene")
    car = ET.Element("body", {"name": "carriage", "pos": base.get("pos")})
    ET.SubElement(car, "joint", {"name": "carriage_z", "type": "slide", "axis": "0 0 1"})
    ET.SubElement(car, "inertial", {"pos": "0 0 0", "mass": "0.01", "diaginertia": "1e-6 1e-6 1e-6"})
    for child in list(base):
        if child.tag in ("body", "geom"):
            base.remove(child)
            car.append(child)
    wb.insert(list(wb).index(base) + 1, car)
    act = root.find("actuator")
    if act is None:
        act = ET.SubElement(root, "actuator")
    # ctrl = commanded velocity (m/s), act = its integral = commanded height; force = kp·(act − q) − kv·q̇ + m·g
    # (gains set after compilation, from the carriage's subtree mass: GraspRig)
    ET.SubElement(act, "general", {"name": "carriage_lift", "joint": "carriage_z", "dyntype": "integrator",
                                   "gaintype": "fixed", "gainprm": "1", "biastype": "affine", "biasprm": "0 -1 0"})
    eq = root.find("equality")
    for w in (eq.findall("weld") if eq is not None else []):
        if w.get("name") == "object_hold":
            w.set("active", "false")
    ob = wb.find("body[@name='object']")
    if ob is None:
        raise ParameterError("the scene has no body 'object' to grasp")
    ob.set("gravcomp", "0")
    # per finger, a contact sensor on (finger subtree, object): MuJoCo fills it inside mj_step (GraspRig.normal_forces)
    sens = root.find("sensor")
    if sens is None:
        sens = ET.SubElement(root, "sensor")
    for b in car.iter("body"):
        name = b.get("name", "")
        if name.endswith("_root"):
            ET.SubElement(sens, "contact", {"name": f"grip_{name[:-5]}", "subtree1": name, "body2": "object",
                                            "data": "found force", "reduce": "maxforce",
                                            "num": str(GRIP_SENSOR_SLOTS)})
    return dataclasses.replace(scene, xml=ET.tostring(root, encoding="unicode"), path=None)


def box_inertia(mass: float, full_size) -> np.ndarray:
    a, b, c = full_size
    return mass / 12.0 * np.array([b * b + c * c, a * a + c * c, a * a + b * b])


class GraspRig:
    """GripperSim + carriage + table, with object parameters settable per episode.

    ``LIFT_BANDWIDTH_HZ``: the carriage's position loop (critically damped, ω = 2π·50 Hz, weight compensated):
    it lags a 0.157 m/s peak lift speed by 1 mm.

    ``design``: a :class:`~gripper_twin.sim.design.GripperDesign` with an object (its object is the nominal one;
    the gap between the fingers is resolved for it). The table is always added.
    """

    LIFT_BANDWIDTH_HZ = 50.0

    def __init__(self, design, surrogate=None):
        from ..sim import GripperSim, build_scene
        from ..sim.contact import ContactReader

        if design.object is None:
            raise ParameterError("the grasp task needs a design with an object")
        design = design.replace(table=True)
        sur = surrogate if surrogate is not None else surrogate_for(design.surrogate)
        self.scene = with_lift_carriage(build_scene(design, sur))
        self.sim = GripperSim(self.scene, sur)
        m = self.model = self.sim.model
        self.data = self.sim.data
        self.design = design
        self.fingers = tuple(self.sim.fingers)
        name2id = lambda kind, n: mujoco.mj_name2id(m, kind, n)  # noqa: E731
        self.obj_body = self.sim.object_body
        self.obj_geom = name2id(mujoco.mjtObj.mjOBJ_GEOM, "object")
        self.table_geom = name2id(mujoco.mjtObj.mjOBJ_GEOM, "table")
        self.carriage = name2id(mujoco.mjtObj.mjOBJ_BODY, "carriage")
        j = name2id(mujoco.mjtObj.mjOBJ_JOINT, "object")
        self.obj_qadr, self.obj_dadr = int(m.jnt_qposadr[j]), int(m.jnt_dofadr[j])
        self.mocap = self.sim.base_mocap
        self.lift = name2id(mujoco.mjtObj.mjOBJ_ACTUATOR, "carriage_lift")
        jz = name2id(mujoco.mjtObj.mjOBJ_JOINT, "carriage_z")
        self.car_qadr, self.car_dadr = int(m.jnt_qposadr[jz]), int(m.jnt_dofadr[jz])
        mass = float(m.body_subtreemass[self.carriage])
        w = 2 * math.pi * self.LIFT_BANDWIDTH_HZ
        kp, kv = mass * w * w, 2.0 * mass * w
        m.actuator_gainprm[self.lift, 0] = kp
        m.actuator_biasprm[self.lift, :3] = (mass * float(np.linalg.norm(m.opt.gravity)), -kp, -kv)
        self.base0 = np.array(self.scene.base_pos, dtype=float)
        self.object0 = np.array(self.scene.object_pos, dtype=float)     # centre of the nominal object
        self.shape = design.object.shape
        self.tip_sites = np.array([self.sim.site_tip[F] for F in self.fingers])
        # geom -> finger index (−1: not a finger), object geoms, from the sim's own contact reader
        reader = ContactReader(m, self.fingers)
        self.geom_finger = np.full(m.ngeom, -1, dtype=np.int64)
        for g, F in reader.geom_finger.items():
            self.geom_finger[g] = self.fingers.index(F)
        self.geom_is_object = np.zeros(m.ngeom, dtype=bool)
        self.geom_is_object[list(reader.object_geoms)] = True
        self.reader = reader
        self._gf = {int(g): self.fingers.index(F) for g, F in reader.geom_finger.items()}
        self._obj = set(int(g) for g in reader.object_geoms)
        self._grip = []
        for F in self.fingers:
            sid = name2id(mujoco.mjtObj.mjOBJ_SENSOR, f"grip_{F}")
            if sid < 0 or int(m.sensor_dim[sid]) != 4 * GRIP_SENSOR_SLOTS:
                raise ParameterError(f"the scene has no grip sensor for finger {F}: not built by with_lift_carriage")
            self._grip.append((int(m.sensor_adr[sid]), GRIP_SENSOR_SLOTS))
        self._sensordata = self.data.sensordata      # a view: mjData's buffer does not move
        if m.opt.cone != mujoco.mjtCone.mjCONE_ELLIPTIC:
            raise ParameterError("GraspRig.normal_forces needs elliptic friction cones (the generated scenes use them)")
        self.mj_time_s = 0.0      # wall time spent inside mj_step (for the env's overhead measurement)

    # ------------------------------------------------------------------ per-episode parameters
    def set_object(self, size_m, mass_kg: float, friction: float, shape: str | None = None) -> None:
        """Write the object's size (full extents, as :class:`ObjectSpec`), mass and friction into the model and
        put the table under it. ``shape`` ("box", "cylinder" with its axis along y, "sphere"; None = keep the
        current one) rewrites the geom's type and orientation (MuJoCo dispatches collisions on the type at run
        time)."""
        m = self.model
        g, b = self.obj_geom, self.obj_body
        if shape is not None and shape != self.shape:
            if shape not in SHAPES:
                raise ParameterError(f"object_shape = {shape!r}; allowed: {', '.join(SHAPES)}")
            m.geom_type[g] = SHAPES[shape]
            quat = np.array([1.0, 0.0, 0.0, 0.0])
            if shape == "cylinder":
                mujoco.mju_quatZ2Vec(quat, np.array([0.0, 1.0, 0.0]))
            m.geom_quat[g] = quat
            m.geom_size[g] = 0.0
            self.shape = shape
        size = np.asarray(size_m, dtype=float)
        if self.shape == "box":
            half = size / 2
            m.geom_size[g] = half
            rbound = float(np.linalg.norm(half))
            aabb = half
            inertia = box_inertia(mass_kg, size)
            half_z = half[2]
        elif self.shape == "sphere":
            r = size[0] / 2
            m.geom_size[g, 0] = r
            rbound, aabb = r, np.array([r, r, r])
            inertia = np.full(3, 0.4 * mass_kg * r * r)
            half_z = r
        else:   # cylinder, axis along y (geom frame z)
            r, hl = size[0] / 2, size[1] / 2
            m.geom_size[g, :2] = (r, hl)
            rbound, aabb = math.hypot(r, hl), np.array([r, r, hl])
            ix = mass_kg * (3 * r * r + 4 * hl * hl) / 12
            inertia = np.array([ix, ix, 0.5 * mass_kg * r * r])
            half_z = r
        m.geom_rbound[g] = rbound
        if hasattr(m, "geom_aabb"):
            m.geom_aabb[g, :3] = 0.0
            m.geom_aabb[g, 3:] = aabb
        m.body_mass[b] = mass_kg
        m.body_inertia[b] = inertia
        m.body_ipos[b] = 0.0
        m.body_iquat[b] = m.geom_quat[g]
        m.geom_friction[g, 0] = friction
        self.half_z = float(half_z)
        if self.table_geom >= 0:
            top = self.object0[2] - half_z
            m.geom_pos[self.table_geom, 2] = top - m.geom_size[self.table_geom, 2]

    def reset(self, x_offset_m: float = 0.0) -> None:
        """Field 0, fingers on their programmed shape, base at its start, the object on the table."""
        self.sim.reset(field=0.0)
        d = self.data
        q = self.obj_qadr
        d.qpos[q:q + 3] = self.object0 + np.array([x_offset_m, 0.0, 0.0])
        d.qpos[q + 3:q + 7] = (1.0, 0.0, 0.0, 0.0)
        d.qvel[self.obj_dadr:self.obj_dadr + 6] = 0.0
        mujoco.mj_forward(self.model, d)

    # ------------------------------------------------------------------ stepping
    def step(self, n: int) -> None:
        """``n`` physics steps (``mj_step`` wall time accumulated in :attr:`mj_time_s`)."""
        t0 = time.perf_counter()
        mujoco.mj_step(self.model, self.data, nstep=int(n))
        self.mj_time_s += time.perf_counter() - t0

    # ------------------------------------------------------------------ read-outs
    def normal_forces(self) -> list:
        """Σ contact normal force (N) between each finger and the object, a list (one float per finger).

        Read from the fingers' contact sensors (``grip_A``, ``grip_B``: data "found force", the first force
        component of a contact is its normal force in the contact frame), which MuJoCo computes inside
        ``mj_step`` from the same ``efc_force`` the loop of :meth:`normal_forces_loop` sums. In the env's step,
        right after ``mj_step``, the loop took 7–12 µs per call (its memory is cold), the sensor read ≈ 2 µs.
        With more contacts than the sensor's slots it falls back to the loop."""
        sd = self._sensordata
        out = []
        for adr, slots in self._grip:
            found = int(sd[adr])
            if found > slots:
                return self.normal_forces_loop()
            out.append(float(sd[adr + 1:adr + 1 + 4 * found:4].sum()) if found else 0.0)
        return out

    def normal_forces_loop(self) -> list:
        """:meth:`normal_forces` by a plain loop over ``data.contact`` (≈ 3 µs for 8 contacts when warm)."""
        d = self.data
        out = [0.0] * len(self.fingers)
        if d.ncon:
            con, ef, gf, obj = d.contact, d.efc_force, self._gf, self._obj
            for (g1, g2), a in zip(con.geom.tolist(), con.efc_address.tolist()):
                if g2 in obj:
                    F = gf.get(g1)
                elif g1 in obj:
                    F = gf.get(g2)
                else:
                    continue
                if F is not None and a >= 0:
                    out[F] += ef[a]
        return out

    def tips_rel_base(self) -> np.ndarray:
        """(n_fingers, 3) fingertip (end-face midpoint) positions relative to the carriage, world axes (m)."""
        return self.data.site_xpos[self.tip_sites] - self.data.xpos[self.carriage]

    def base_rise(self) -> float:
        """Height of the carriage (the gripper) above its start (m)."""
        return float(self.data.xpos[self.carriage, 2] - self.base0[2])

    def object_state(self):
        """Object centre relative to its start (m) and its linear velocity (m/s), world frame."""
        q, v = self.obj_qadr, self.obj_dadr
        return self.data.qpos[q:q + 3] - self.object0, self.data.qvel[v:v + 3]
