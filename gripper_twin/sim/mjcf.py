"""MJCF text of the two-finger gripper (SI: m, kg, N, s), generated from a :class:`GripperDesign`.

Each finger is a chain of N segments (two boxes each: the NiTi layer and the MAE layer, with their own
densities) joined by hinges about the width axis, on a rigid stub clamped to the base (see
:mod:`gripper_twin.sim.chain` for the layout). Every finger body uses the same local frame: x along the
finger, y toward its MAE layer, z = hinge axis, so a positive joint angle bends a finger toward its MAE side.

Mirroring and magnetisation. Finger A hangs at x < 0 with its MAE layer facing +x; finger B is its mirror
image in the plane x = 0 (MAE facing −x). Its body frame is A's turned by 180° about z, which keeps the
geometry a mirror image because a finger is symmetric across its width. Magnetisation is an axial vector: the
mirror image of A's remanent magnetisation M_r (along +x_f, i.e. −z in the world) is +z, i.e. −x_f in B's own
frame. So B's MAE is magnetised antiparallel to A's along the finger axis. Then one uniform field H along +x
(world) gives the same couple μ0·M_r × H in both fingers' own frames: A sees M_r x̂_f × H ŷ_f, B sees
(−M_r x̂_f) × (−H ŷ_f). Both fingers therefore see "+H" of the surrogate (field along their own +y with M_r
along their own +x) and bend toward each other: the field closes the grip, and the same field, applied
during programming, programs both fingers toward each other. MuJoCo has no magnetic forces: the field acts
only through :mod:`gripper_twin.sim.coupling`, which reads the signs from the model's ``<custom>`` data.

A generated file is self-describing: ``<custom><text name="gripper_twin/scene">`` holds the design and the
resolved geometry as JSON, so :func:`load_scene` can couple it to the surrogate again.
"""
from __future__ import annotations

import json
import math
import tempfile
from dataclasses import dataclass, field
from pathlib import Path
from xml.sax.saxutils import quoteattr

import numpy as np

from ..errors import ParameterError
from ..io import atomic_write_text
from .chain import ChainLayout, kinematics
from .design import GripperDesign, check_against_table, neutral_axis

# world-frame axes of each finger's frame: columns x_f (along the finger), y_f (toward its MAE side), z_f (hinge)
FINGER_AXES = {
    "A": np.array([[0.0, 1.0, 0.0], [0.0, 0.0, -1.0], [-1.0, 0.0, 0.0]]),
    "B": np.array([[0.0, -1.0, 0.0], [0.0, 0.0, 1.0], [-1.0, 0.0, 0.0]]),
}
MAGNETIZATION_SIGN = {"A": 1.0, "B": -1.0}   # M_r along +x_f (A) and −x_f (B): antiparallel along the axis
FIELD_AXIS = np.array([1.0, 0.0, 0.0])        # the closing direction: a field along +x closes the grip

CONTYPE_FINGER, CONAFFINITY_FINGER = 1, 0
CONTYPE_OBJECT, CONAFFINITY_OBJECT = 0, 1
TIP_PAD_RADIUS = 0.1   # fingertip pad radius / h
PAD_INSET = 0.8        # the pad centre's distance from the end face and from the MAE face / its radius (see _finger_xml)
END_FACE_DEPTH = 0.5  # depth (along the finger, / h) of the last segment's end-face collision box
OBJECT_CONDIM = 3


@dataclass
class Scene:
    """A generated model: its MJCF text and the geometry it was resolved to (SI)."""

    xml: str
    design: GripperDesign
    layout: ChainLayout            # dimensionless chain layout (lengths in h)
    gap_m: float
    base_pos: np.ndarray
    object_pos: np.ndarray | None
    finger_origin: dict = field(default_factory=dict)   # F -> (3,) clamp origin (NiTi outer face, x_f = 0)
    surrogate_path: str | None = None
    path: Path | None = None
    joint_values: dict = field(default_factory=dict)    # F -> (springref, stiffness, damping) at H = 0
    keyframe_qpos: np.ndarray | None = None

    @property
    def h_m(self) -> float:
        return self.design.finger.thickness_m

    def finger_rotation(self, F: str) -> np.ndarray:
        return FINGER_AXES[F]

    def meta(self) -> dict:
        return {"design": self.design.to_dict(), "gap_m": self.gap_m, "base_pos": self.base_pos.tolist(),
                "object_pos": None if self.object_pos is None else self.object_pos.tolist(),
                "finger_origin": {k: v.tolist() for k, v in self.finger_origin.items()},
                "layout": {"N": self.layout.N, "length": self.layout.length, "y_axis": self.layout.y_axis,
                           "lengths": None if self.layout.lengths is None else list(self.layout.lengths)},
                "surrogate_path": self.surrogate_path,
                "magnetization_sign": MAGNETIZATION_SIGN, "field_axis": FIELD_AXIS.tolist()}

    def write(self, path=None) -> Path:
        """Write the MJCF to ``path`` (default: a file in the temp folder ``gripper_twin/``)."""
        if path is None:
            d = Path(tempfile.gettempdir()) / "gripper_twin"
            d.mkdir(parents=True, exist_ok=True)
            path = d / "gripper_scene.xml"
        path = Path(path)
        atomic_write_text(path, self.xml)
        self.path = path
        return path


def _f(v) -> str:
    return " ".join(f"{float(x):.9g}" for x in np.atleast_1d(v))


def _quat(R: np.ndarray) -> str:
    import mujoco

    q = np.zeros(4)
    mujoco.mju_mat2Quat(q, np.ascontiguousarray(R, dtype=float).ravel())
    return _f(q)


def programmed_corner(layout: ChainLayout, fit, slice_, H: float = 0.0):
    """Finger-frame (x, y) in h of the tip's inner (MAE-side) corner of the chain at field H."""
    cl, tip = slice_.centreline(H, clamp=True), slice_.tip(H, clamp=True)
    q = fit.rest_angles(cl, tip)
    hinges, _, phi = kinematics(layout, q)
    end = hinges[-1] + layout.seg_len[-1] * np.array([np.cos(phi), np.sin(phi)])
    return end + (1.0 - layout.y_axis) * np.array([-np.sin(phi), np.cos(phi)])


def build_scene(design: GripperDesign | None = None, surrogate=None) -> Scene:
    """Resolve the geometry (gap, object position) with the surrogate's programmed shape, generate the MJCF."""
    from ..surrogate import Surrogate, load
    from .chain import CentrelineFit, fitted_lengths

    design = design or GripperDesign()
    if surrogate is None:
        surrogate = Surrogate(load(design.surrogate))
    table = surrogate.table
    check_against_table(design, table)
    fd = table.spec.design
    layout = ChainLayout(design.segments, fd.length, neutral_axis(fd))
    sl = surrogate.slice(design.H_program, design.retention)
    layout = fitted_lengths(layout, table.centreline_x, sl.centreline(0.0, clamp=True), sl.tip(0.0, clamp=True))
    fit = CentrelineFit(layout, table.centreline_x)
    h = design.finger.thickness_m
    corner = programmed_corner(layout, fit, sl, 0.0)         # (x, y) in h, finger frame
    ob = design.object
    if design.gap_m is not None:
        gap = design.gap_m
    else:
        half = ob.half_width_x if ob is not None else 0.0
        gap = 2.0 * ((corner[1] - 1.0) * h + half + design.clearance_m)
        gap = max(gap, 2.0 * design.clearance_m)
    base = np.array([0.0, 0.0, design.base_height_m])
    origins = {"A": base + np.array([-(gap / 2 + h), 0.0, 0.0]), "B": base + np.array([gap / 2 + h, 0.0, 0.0])}
    obj_pos = None
    if ob is not None:
        obj_pos = np.array(ob.position_m) if ob.position_m is not None else \
            np.array([0.0, 0.0, design.base_height_m - corner[0] * h])
    spath = None
    if design.surrogate is not None:
        spath = str(design.surrogate)
    scene = Scene(xml="", design=design, layout=layout, gap_m=float(gap), base_pos=base, object_pos=obj_pos,
                  finger_origin={F: origins[F] for F in design.fingers}, surrogate_path=spath)
    scene.xml = _xml(scene)
    # second pass: write the programmed state at H = 0 into the joints (springref, stiffness, damping) and a
    # keyframe, so that the file also stands alone (e.g. in MuJoCo's viewer) in the programmed shape
    import mujoco

    from .coupling import SurrogateCoupling

    m = mujoco.MjModel.from_xml_string(scene.xml)
    c = SurrogateCoupling(m, scene, surrogate, evaluation="direct")
    c.set_field(0.0)
    scene.joint_values = {F: (np.asarray(m.qpos_spring[c.qadr[F]]).copy(), np.asarray(m.jnt_stiffness[c.jid[F]]).copy(),
                              np.asarray(m.dof_damping[c.dadr[F]]).copy()) for F in design.fingers}
    qpos = m.qpos0.copy()
    for F in design.fingers:
        qpos[c.qadr[F]] = m.qpos_spring[c.qadr[F]]
    scene.keyframe_qpos = qpos
    scene.xml = _xml(scene)
    return scene


def _finger_xml(scene: Scene, F: str, indent: str) -> str:
    d = scene.design
    fs = d.finger
    lay = scene.layout
    h, w = fs.thickness_m, fs.width_m
    hN = fs.h_N * h
    ya = lay.y_axis * h
    lens = lay.seg_len * h
    stub = lay.stub_len * h
    origin = scene.finger_origin[F] - scene.base_pos
    out = [f'{indent}<body name="{F}_root" pos="{_f(origin)}" quat="{_quat(FINGER_AXES[F])}">']
    i2 = indent + "  "

    def layers(length, x0, y0, name, collide=True, material_length=None):
        # boxes of one segment: NiTi from y = 0 to hN, MAE from hN to h (finger frame), y measured from the
        # segment frame's origin on the neutral axis (y0 = −ya) ...; a segment fitted longer than its material
        # (chain.fitted_lengths: the programmed NiTi is stretched) keeps the material's mass
        g = []
        ml = length if material_length is None else material_length
        if hN > 0:
            g.append(f'<geom name="{name}_niti" class="niti" size="{_f([length / 2, hN / 2, w / 2])}" '
                     f'pos="{_f([x0 + length / 2, y0 + hN / 2, 0])}" mass="{_f(fs.density_niti * ml * hN * w)}"/>')
        nc = "" if collide else ' contype="0" conaffinity="0"'
        g.append(f'<geom name="{name}_mae" class="mae" size="{_f([length / 2, (h - hN) / 2, w / 2])}" '
                 f'pos="{_f([x0 + length / 2, y0 + (h + hN) / 2, 0])}" mass="{_f(fs.density_mae * ml * (h - hN) * w)}"{nc}/>')
        return g

    mat = lay.nominal_len * h
    for g in layers(stub, 0.0, 0.0, f"{F}_stub"):
        out.append(i2 + g)
    ind = i2
    closes = []
    for j in range(lay.N):
        pos = [stub, ya, 0.0] if j == 0 else [lens[j - 1], 0.0, 0.0]
        out.append(f'{ind}<body name="{F}_seg{j + 1}" pos="{_f(pos)}">')
        ind2 = ind + "  "
        jv = scene.joint_values.get(F)
        jattr = "" if jv is None else (f' springref="{_f(jv[0][j])}" stiffness="{_f(jv[1][j])}" '
                                       f'damping="{_f(jv[2][j])}"')
        out.append(f'{ind2}<joint name="{F}_j{j + 1}" class="finger_hinge"{jattr}/>')
        for g in layers(lens[j], 0.0, -ya, f"{F}_seg{j + 1}", collide=j < lay.N - 1, material_length=mat[j]):
            out.append(ind2 + g)
        if j == lay.N - 1:
            out.append(f'{ind2}<site name="{F}_tip" pos="{_f([lens[j], h / 2 - ya, 0])}" size="{_f(h / 10)}" rgba="0 0.6 1 1"/>')
            out.append(f'{ind2}<site name="{F}_corner" pos="{_f([lens[j], h - ya, 0])}" size="{_f(h / 20)}" rgba="1 0.8 0 1"/>')
            # fingertip pad: the last segment collides through a capsule along the width that rounds the inner
            # (MAE-side) edge of the end face; a box corner on a face is fragile in MuJoCo's box-box collider
            # (the contact is lost for a step, then found 0.5 mm deep, and the object is kicked). Toward an
            # object over the tip (the tip face turned by φ, 39° when programmed) a pad inset c from both faces
            # loses r − c(sin φ + cos φ) against the FE's sharp corner: 0.2 mm for c = r (tangent to both faces,
            # as before; 8–16 % of the FE force at 22 kA/m, sim.contact_validation), 0.06 mm for c = 0.8 r, which
            # stands out 0.02 h from both faces. Tried: c = r/√2 (surface through the corner) and c = 0.75 r
            # matched the force too but changed the guarded first contact of envs/fragile_object.toml (peak 0.318
            # / 0.307 N over its 0.3 N limit, the sphere dropped); r = 0.03 h (tangent) let the 20 mm cylinder of
            # tests/test_sim_grasp.py roll out (slip 3–7 mm). Below the pad an end-face box (the NiTi outer face up
            # to the pad's centre, END_FACE_DEPTH deep) makes the end face collide, as the FE's does; the rest of
            # the last segment collides only through the pad.
            r = TIP_PAD_RADIUS * h
            c = PAD_INSET * r
            out.append(f'{ind2}<geom name="{F}_tip_pad" class="mae" type="capsule" size="{_f([r, w / 2])}" '
                       f'pos="{_f([lens[j] - c, h - ya - c, 0])}" mass="0"/>')
            if END_FACE_DEPTH > 0:
                t = min(END_FACE_DEPTH * h, lens[j])
                top = h - ya - c
                out.append(f'{ind2}<geom name="{F}_tip_face" class="mae" size="{_f([t / 2, (top + ya) / 2, w / 2])}" '
                           f'pos="{_f([lens[j] - t / 2, (top - ya) / 2, 0])}" mass="0"/>')
        closes.append(f"{ind}</body>")
        ind = ind2
    out.extend(reversed(closes))
    out.append(f"{indent}</body>")
    return "\n".join(out)


def _object_xml(scene: Scene, indent: str) -> str:
    ob = scene.design.object
    d = scene.design
    common = (f'mass="{_f(ob.mass_kg)}" friction="{_f([ob.friction, 0.005, 0.0001])}" priority="1" condim="{OBJECT_CONDIM}" '
              f'contype="{CONTYPE_OBJECT}" conaffinity="{CONAFFINITY_OBJECT}" solref="{_f(d.contact_solref_mujoco)}" '
              f'solimp="{_f(d.contact_solimp)}" material="object"')
    if ob.shape == "box":
        geom = f'<geom name="object" type="box" size="{_f(np.array(ob.size_m) / 2)}" {common}/>'
    elif ob.shape == "sphere":
        geom = f'<geom name="object" type="sphere" size="{_f(ob.size_m[0] / 2)}" {common}/>'
    else:
        geom = (f'<geom name="object" type="cylinder" size="{_f([ob.size_m[0] / 2, ob.size_m[1] / 2])}" '
                f'zaxis="0 1 0" {common}/>')
    # gravcomp="1": the object is weightless until grasp() ramps its weight in (body_gravcomp 1 -> 0); the
    # attribute must be non-zero at compile time for MuJoCo to compute gravity compensation at all
    return (f'{indent}<body name="object" pos="{_f(scene.object_pos)}" gravcomp="1">\n{indent}  <freejoint name="object"/>\n'
            f'{indent}  {geom}\n{indent}</body>')


def _xml(scene: Scene) -> str:
    d = scene.design
    fs = d.finger
    h, w, L = fs.thickness_m, fs.width_m, fs.length_m
    g = "0 0 -9.81" if d.gravity else "0 0 0"
    gap = scene.gap_m
    half_x = gap / 2 + h + 0.006
    zb = d.base_height_m
    meta = json.dumps(scene.meta(), sort_keys=True)
    fingers = "\n".join(_finger_xml(scene, F, "      ") for F in d.fingers)
    obj = _object_xml(scene, "    ") if d.object is not None else ""
    table = ""
    floor_z = zb - L - 0.03
    if d.table and d.object is not None:
        top = scene.object_pos[2] - d.object.half_height_z
        table = (f'    <geom name="table" type="box" size="0.08 0.08 0.01" pos="{_f([0, 0, top - 0.01])}" '
                 f'contype="{CONTYPE_FINGER}" conaffinity="0" material="table"/>')
        floor_z = top - 0.02
    hold = ""
    if d.object is not None:
        hold = (f'    <weld name="object_hold" body1="object" active="true" solref="{_f([2 * d.timestep, 1])}" '
                f'solimp="0.99 0.999 0.001 0.5 2"/>\n')
    welds = hold + "\n".join(
        f'    <weld name="{F}_tip_hold" body1="{F}_seg{d.segments}" active="false" solref="{_f([2 * d.timestep, 1])}" '
        f'solimp="0.9999 0.9999 0.001 0.5 2"/>' for F in d.fingers)
    # the front camera looks along +y at the bending plane and frames the fingers and the object
    extent = max(L + 0.02, gap + 2 * h + 0.03)
    cam_dist = 0.62 * extent / math.tan(math.radians(22.5))
    look_z = zb - 0.5 * L
    keyframe = ""
    if scene.keyframe_qpos is not None:
        keyframe = f'  <keyframe>\n    <key name="programmed" qpos="{_f(scene.keyframe_qpos)}"/>\n  </keyframe>\n'
    mag = "\n".join(f'    <numeric name="gripper_twin/{F}/magnetization_sign" data="{_f(MAGNETIZATION_SIGN[F])}"/>'
                    for F in d.fingers)
    return f"""<mujoco model="gripper_twin">
  <!-- Generated by gripper_twin.sim.mjcf: two NiTi/MAE bi-layer fingers as hinge chains (N = {d.segments}),
       SI units (m, kg, N, s). Joint stiffness, damping and rest angles (qpos_spring) are overwritten every
       time the field changes by gripper_twin.sim.coupling from the FE surrogate; the values below (and the
       keyframe "programmed") are the programmed state at H = 0. Finger B's remanent magnetization is antiparallel to A's along the finger
       axis (mirror image), so a uniform field along +x closes both fingers. -->
  <compiler angle="radian" autolimits="true"/>
  <option timestep="{_f(d.timestep)}" integrator="{d.integrator}" gravity="{g}" cone="elliptic" impratio="10"/>
  <!-- meanmass 1: contact-force arrows are drawn 0.02 m per N (MuJoCo scales them by 1/meanmass) -->
  <statistic meanmass="1" meansize="0.005"/>
  <custom>
    <text name="gripper_twin/scene" data={quoteattr(meta)}/>
{mag}
  </custom>
  <visual>
    <global offwidth="1280" offheight="960"/>
    <quality shadowsize="4096"/>
    <map znear="0.01" zfar="50" force="0.02"/>
    <scale forcewidth="0.4" contactwidth="0.6" contactheight="0.15"/>
    <headlight diffuse="0.5 0.5 0.5" ambient="0.25 0.25 0.25" specular="0.1 0.1 0.1"/>
  </visual>
  <asset>
    <texture name="sky" type="skybox" builtin="gradient" rgb1="0.55 0.65 0.75" rgb2="0.08 0.1 0.14" width="256" height="256"/>
    <texture name="grid" type="2d" builtin="checker" rgb1="0.92 0.92 0.92" rgb2="0.82 0.82 0.84" width="256" height="256"/>
    <material name="floor" texture="grid" texrepeat="20 20" reflectance="0.05"/>
    <material name="niti" rgba="0.74 0.75 0.78 1" specular="0.9" shininess="0.8"/>
    <material name="mae" rgba="0.16 0.14 0.13 1" specular="0.2"/>
    <material name="base" rgba="0.45 0.47 0.52 1" specular="0.5"/>
    <material name="object" rgba="0.9 0.35 0.1 1" specular="0.3"/>
    <material name="table" rgba="0.62 0.45 0.28 1"/>
  </asset>
  <default>
    <default class="finger_hinge">
      <joint type="hinge" axis="0 0 1" stiffness="1" springref="0" damping="0.01" armature="0"/>
    </default>
    <default class="niti">
      <geom type="box" density="{_f(fs.density_niti)}" material="niti" contype="0" conaffinity="0" group="1"/>
    </default>
    <default class="mae">
      <geom type="box" density="{_f(fs.density_mae)}" material="mae" contype="{CONTYPE_FINGER}" conaffinity="{CONAFFINITY_FINGER}" group="2"/>
    </default>
  </default>
  <worldbody>
    <light name="key" pos="{_f([0.08, -0.25, zb + 0.3])}" dir="{_f([-0.08, 0.25, -0.3 - 0.5 * L])}" diffuse="0.7 0.7 0.7" castshadow="true"/>
    <light name="fill" pos="-0.4 -0.3 0.3" dir="0.4 0.3 -0.3" diffuse="0.3 0.3 0.3" castshadow="false"/>
    <geom name="floor" type="plane" size="1 1 0.01" pos="0 0 {_f(floor_z)}" material="floor" contype="0" conaffinity="0"/>
    <camera name="front" pos="{_f([0, -cam_dist, look_z])}" xyaxes="1 0 0 0 0 1" fovy="45"/>
    <camera name="perspective" pos="{_f([0.55 * cam_dist, -0.75 * cam_dist, look_z + 0.45 * cam_dist])}"
            xyaxes="0.8 0.6 0 -0.3 0.4 0.866" fovy="45"/>
    <body name="base" pos="{_f(scene.base_pos)}" mocap="true">
      <geom name="base" type="box" size="{_f([half_x, w / 2 + 0.004, 0.006])}" pos="0 0 0.006" material="base" contype="0" conaffinity="0"/>
{fingers}
    </body>
{obj}
{table}
  </worldbody>
  <equality>
{welds}
  </equality>
{keyframe}</mujoco>
"""


def load_scene(path) -> Scene:
    """Re-read a scene written by :meth:`Scene.write` (the MJCF carries its design and geometry)."""
    import mujoco

    p = Path(path)
    if not p.is_file():
        raise ParameterError(f"scene file {str(p)!r} does not exist")
    xml = p.read_text()
    try:
        m = mujoco.MjModel.from_xml_string(xml)
    except Exception as e:  # noqa: BLE001
        raise ParameterError(f"scene file {str(p)!r} is not a valid MJCF model: {e}") from None
    meta = scene_meta(m)
    if meta is None:
        raise ParameterError(f"scene file {str(p)!r} has no <custom><text name=\"gripper_twin/scene\"> entry: "
                             "generate it with gripper_twin.sim.mjcf.build_scene(...).write(path)")
    design = GripperDesign.from_dict(meta["design"])
    lay = meta["layout"]
    return Scene(xml=xml, design=design, layout=ChainLayout(int(lay["N"]), float(lay["length"]), float(lay["y_axis"]),
                                                       lay.get("lengths")),
                 gap_m=float(meta["gap_m"]), base_pos=np.array(meta["base_pos"]),
                 object_pos=None if meta["object_pos"] is None else np.array(meta["object_pos"]),
                 finger_origin={k: np.array(v) for k, v in meta["finger_origin"].items()},
                 surrogate_path=meta.get("surrogate_path"), path=p)


def scene_meta(model) -> dict | None:
    import mujoco

    i = mujoco.mj_name2id(model, mujoco.mjtObj.mjOBJ_TEXT, "gripper_twin/scene")
    if i < 0:
        return None
    adr, n = model.text_adr[i], model.text_size[i]
    raw = bytes(model.text_data[adr:adr + n]).split(b"\0", 1)[0].decode()
    return json.loads(raw)
