"""MuJoCo's per-finger normal force on an object against the FE contact solution of the same configuration.

Configuration (finger frame: x along the finger from the clamp, y toward the MAE side, lengths in h). The
finger is programmed with the paper's protocol (the surrogate table's design and program); a rigid object
(cylinder seen end-on = circle, box = square) is placed touching the programmed FE finger

* ``"tip"``:  above the inner tip corner (its centre at the corner's x), moved along y until it touches;
* ``"mid"``:  at mid-finger (arc length s = L/2 of the MAE face): a cylinder's centre on the face normal there
  at its radius; a box (edges along x and y, as the gripper holds it) with its tip-side lower edge there;

and held in place (FE: a fixed rigid obstacle, :class:`~gripper_twin.fe.contact_solver.ContactCantilever`;
MuJoCo: the scene's ``object_hold`` weld, at the same finger-frame position). The field then ramps through
the listed values (frictionless, constant temperature: the held states do not depend on the path, so one
run per object gives every field). Compared per field:

* the normal resultant of the finger on the object, per finger: FE per unit width × the design's width
  (plane strain), MuJoCo |Σ normal force vectors| of the finger's contacts (``mj_contactForce``);
* the contact location, the arc length s of the force centroid along the contact surface (FE: pressure-
  weighted face points; MuJoCo: each contact point's position along its segment, force-weighted).

Criteria per row: |F_MJ/F_FE − 1| ≤ 10 %, |s_MJ − s_FE| ≤ one segment length L/N. MuJoCo runs both fingers
of the gripper with the object centred on the mirror plane: their pushes cancel on the object, so its weld
carries (almost) nothing. (With one finger the weld gave way by 1.1 mm at 1.35 N and the force read 44 % low
at mid-finger.) The fingers do not collide with each other, so small objects at mid-finger, where the curled
tips pass each other, are still a valid per-finger configuration.
"""
from __future__ import annotations

import math
import time
from dataclasses import dataclass

import numpy as np

from ..errors import ConvergenceError, ParameterError
from ..units import Scales
from .design import GripperDesign, ObjectSpec

FORCE_TARGET = 0.10
SHAPES = ("cylinder", "box")
PLACES = ("tip", "mid")
DEFAULT_SIZES_MM = (5.0, 10.0, 20.0, 40.0)
DEFAULT_FIELDS_KA_M = (22.0, 45.0, 90.0, 134.0, 178.0)
#: the MuJoCo object's mass (gravity off: it sets only how stiff its holding weld is, MuJoCo's constraint impedance
#: scaling with the body's mass). At 10 g the weld gave way by 1.2 mm under the 5 mm cylinder's end-face push at the
#: tip (the two fingers' axial pushes add up there instead of cancelling), the FE's obstacle being fixed
VALIDATION_OBJECT_KG = 1.0


@dataclass(frozen=True)
class ContactCase:
    """An object of ``size_mm`` (cylinder diameter / box edge) touching the programmed finger at ``place``."""

    shape: str
    size_mm: float
    place: str

    def __post_init__(self):
        if self.shape not in SHAPES:
            raise ParameterError(f"contact case shape = {self.shape!r}; allowed: {', '.join(SHAPES)}")
        if self.place not in PLACES:
            raise ParameterError(f"contact case place = {self.place!r}; allowed: {', '.join(PLACES)}")
        if not 0.5 <= self.size_mm <= 200.0:
            raise ParameterError(f"contact case size_mm = {self.size_mm!r} is outside the allowed range [0.5, 200] mm")

    @property
    def label(self) -> str:
        return f"{self.shape} {self.size_mm:g} mm at {self.place}"


def default_cases(sizes=DEFAULT_SIZES_MM, shapes=SHAPES, places=PLACES) -> list[ContactCase]:
    return [ContactCase(sh, float(s), p) for sh in shapes for p in places for s in sizes]


def _numbers(name: str, text: str) -> list[float]:
    try:
        return [float(v) for v in str(text).split(",") if v.strip()]
    except ValueError:
        raise ParameterError(f"{name} {text!r}: expected comma-separated numbers") from None


def cases_from_text(shapes: str, places: str, sizes_mm: str, fields_kA_m: str):
    """(cases, fields) from the CLI's comma-separated lists; each item checked."""
    sizes = _numbers("--sizes-mm", sizes_mm)
    fields = _numbers("--fields-kA-m", fields_kA_m)
    if not sizes or not fields:
        raise ParameterError("--sizes-mm and --fields-kA-m need at least one value each")
    cases = default_cases(sizes, [v.strip() for v in shapes.split(",") if v.strip()],
                          [v.strip() for v in places.split(",") if v.strip()])
    if not cases:
        raise ParameterError("--shapes and --places need at least one value each")
    return cases, fields


# ---------------------------------------------------------------------------------------------- placement
def _face_point(c, u, s: float):
    """Position and outward (toward +y side) unit normal of the deformed MAE face at material arc length s (h)."""
    sf = c.contact.surface
    on_top = sf.s <= c.model.geometry.length + 1e-12
    x = sf.positions(u)[on_top]
    X = sf.s[on_top]
    o = np.argsort(X, kind="stable")
    X, xs = X[o], x[o]
    X, keep = np.unique(X, return_index=True)
    xs = xs[keep]
    p = np.array([np.interp(s, X, xs[:, 0]), np.interp(s, X, xs[:, 1])])
    ds = 1e-3 * c.model.geometry.length
    t = np.array([np.interp(s + ds, X, xs[:, 0]) - np.interp(s - ds, X, xs[:, 0]),
                  np.interp(s + ds, X, xs[:, 1]) - np.interp(s - ds, X, xs[:, 1])])
    t /= np.linalg.norm(t)
    return p, np.array([-t[1], t[0]])


def place_object(c, u, case: ContactCase, scales: Scales):
    """The obstacle (:mod:`gripper_twin.fe.obstacles`, h) of ``case`` touching the finger at displacement ``u``."""
    from ..fe.grip_contact import place_at_gap
    from ..fe.obstacles import Circle, Rectangle

    r = 0.5 * scales.length_from_mm(case.size_mm)
    L = c.model.geometry.length
    if case.place == "tip":
        corner = c.contact.surface.positions(u)[np.isclose(c.contact.surface.s, L)][0]
        ob = Circle(float(corner[0]), float(corner[1]) + 2 * r + 1.0, r) if case.shape == "cylinder" else \
            Rectangle(float(corner[0]), float(corner[1]) + 2 * r + 1.0, r, r)
        return place_at_gap(c, ob, u, 0.0)
    p, n = _face_point(c, u, 0.5 * L)
    if case.shape == "cylinder":
        q = p + r * n
        return Circle(float(q[0]), float(q[1]), r)
    ob = Rectangle(float(p[0] - r), float(p[1] + r + 1.0), r, r)
    return place_at_gap(c, ob, u, 0.0)


# ---------------------------------------------------------------------------------------------- FE side
@dataclass
class FEContactRow:
    H: float
    force: np.ndarray | None   # normal resultant (finger on object), per unit width, dimensionless, finger frame
    s_centroid: float | None   # h
    patch: tuple | None        # h
    penetration: float         # h
    jumps: tuple = ()          # contact jumps the path took (snaps accepted at the jump floor), up to this field
    failure: str = ""          # the FE found no quasi-static state at this field (its one-line reason)


class FEContactReference:
    """The programmed FE finger of the surrogate table's design, reused for every object."""

    def __init__(self, table, H_program: float, retention: float = 1.0, steps_per_field: int = 4):
        from ..fe.contact_solver import ContactCantilever
        from ..fe.program import Program, Segment, paper_program
        from ..surrogate.spec import heating_temperature

        d = table.spec.design
        model = d.model()
        base = paper_program(H=H_program, steps=d.steps, field_steps=d.field_steps)
        segs = list(base.segments)
        if retention < 1.0:
            segs.append(Segment("heated", d.steps, Theta=heating_temperature(d.niti, retention)))
        self.c = ContactCantilever(model)
        t0 = time.perf_counter()
        self.programmed = self.c.run(Program(tuple(segs), base.initial)).final_state
        self.program_s = time.perf_counter() - t0
        self.steps_per_field = steps_per_field

    def run(self, obstacle, fields) -> list[FEContactRow]:
        from ..fe.program import Program, Segment

        c = self.c
        c.set_obstacle(obstacle)
        c.contact_log.clear()
        Hs = [float(h) for h in fields]
        segs = tuple(Segment(f"field{i}", self.steps_per_field, H=h) for i, h in enumerate(Hs))
        failure = ""
        try:
            c.run(Program(segs, self.programmed.load), state=c.with_history(self.programmed))
        except ConvergenceError as e:   # e.g. the path ends at a limit point: the fields beyond it have no FE value
            failure = (str(e).splitlines() or ["refused"])[0]   # the whole one-line reason: where and why
        rows, jumps = [], []
        for i, H in enumerate(Hs):
            log = [x for x in c.contact_log if x["stage"] == f"field{i}"]
            for x in log:
                jumps.extend(x.get("jumps", ()))
            if not log or not math.isclose(log[-1]["H"], H, rel_tol=1e-9, abs_tol=1e-12):
                rows.append(FEContactRow(H, None, None, None, 0.0, tuple(jumps), failure or "no FE state"))
                continue
            e = log[-1]
            s_c = None
            if e["profile"] is not None and e["active_points"]:
                s, p = e["profile"]
                if p.sum() > 0:
                    s_c = float((s * p).sum() / p.sum())
            rows.append(FEContactRow(H, np.asarray(e["force_normal"], float).copy(), s_c, e["patch"],
                                     float(e["penetration"]), tuple(jumps)))
        c.set_obstacle(None)
        return rows


# ---------------------------------------------------------------------------------------------- MuJoCo side
def mujoco_placement(case: ContactCase, obstacle, design: GripperDesign) -> tuple[float, ObjectSpec]:
    """(inner gap at the clamp, the object) of the gripper whose two fingers see the obstacle at its finger-frame
    position: the object centred on the mirror plane x = 0, at the depth of the obstacle's centre."""
    h = design.finger.thickness_m
    gap = 2.0 * (obstacle.cy - 1.0) * h
    if gap <= 0.0:
        raise ParameterError(f"{case.label}: the object's centre is {obstacle.cy * h * 1e3:.3g} mm from the clamp's "
                             "NiTi face, not beyond the MAE face: no mirror-symmetric two-finger placement")
    pos = (0.0, 0.0, design.base_height_m - obstacle.cx * h)
    D = case.size_mm * 1e-3
    length = 3.0 * design.finger.width_m           # longer than the finger is wide: a line contact over its width
    size = (D, length) if case.shape == "cylinder" else (D, length, D)
    return gap, ObjectSpec(shape=case.shape, size_m=size, mass_kg=VALIDATION_OBJECT_KG, friction=0.0, position_m=pos)


def _contact_s(sim, geom: int, p_world: np.ndarray) -> float:
    """Arc length (h) along the finger's contact surface of a contact point on one of its geoms."""
    m, d = sim.model, sim.data
    lay = sim.scene.layout
    h = sim.design.finger.thickness_m
    b = int(m.geom_bodyid[geom])
    q = d.xmat[b].reshape(3, 3).T @ (p_world - d.xpos[b]) / h
    name = m.body(b).name
    if name.endswith("_root"):
        return float(np.clip(q[0], 0.0, lay.stub_len))
    j = int(name.rsplit("seg", 1)[1]) - 1
    ln = lay.seg_len[j]
    s = lay.hinge_s[j] + float(np.clip(q[0], 0.0, ln))
    if j == lay.N - 1 and q[0] >= ln - 1e-6:
        s += max(0.0, (1.0 - lay.y_axis) - float(q[1]))      # on the end face: down from the inner corner
    return s


def mujoco_contact(sim, F: str = "A"):
    """(normal resultant on the object in the finger frame (N, 2-vector), force-weighted s (h) or None, Σ f_n (N))."""
    import mujoco

    m, d = sim.model, sim.data
    ob = sim.object_body
    f6 = np.zeros(6)
    fn_vec = np.zeros(3)
    ws = wsum = total = 0.0
    for i in range(d.ncon):
        c = d.contact[i]
        g1, g2 = int(c.geom[0]), int(c.geom[1])
        b1, b2 = int(m.geom_bodyid[g1]), int(m.geom_bodyid[g2])
        if b2 == ob and b1 != ob:
            fg, sign = g1, 1.0          # f6: force on geom2 (the object) from geom1
        elif b1 == ob and b2 != ob:
            fg, sign = g2, -1.0
        else:
            continue
        if not (m.geom(fg).name or "").startswith(f"{F}_"):
            continue
        mujoco.mj_contactForce(m, d, i, f6)
        fn = f6[0]
        fn_vec += sign * c.frame.reshape(3, 3)[0] * fn
        total += fn
        ws += fn * _contact_s(sim, fg, c.pos.copy())
        wsum += fn
    fv = sim.vec_to_finger_frame(F, fn_vec)[:2]
    return fv, (ws / wsum if wsum > 0 else None), total


def initial_gap(sim, F: str = "A", distmax: float = 0.01) -> float:
    """Smallest distance (m) between finger F's colliding geoms and the object (MuJoCo's own geometry)."""
    import mujoco

    m, d = sim.model, sim.data
    obj = [g for g in range(m.ngeom) if m.geom_bodyid[g] == sim.object_body]
    fin = [g for g in range(m.ngeom) if (m.geom(g).name or "").startswith(f"{F}_") and m.geom_contype[g]]
    ft = np.zeros(6)
    return float(min(mujoco.mj_geomDistance(m, d, a, b, distmax, ft) for a in fin for b in obj))


def mujoco_contact_forces(sur, design: GripperDesign, case: ContactCase, obstacle, fields, ramp_s: float = 0.1,
                          tol: float = 1e-7, max_settle_s: float = 3.0) -> list[dict]:
    """Settled MuJoCo contact of fingers A and B with the welded object at each field (in the given order)."""
    from .simulator import GripperSim

    gap, obj = mujoco_placement(case, obstacle, design)
    d = design.replace(fingers="AB", gravity=False, table=False, gap_m=gap, object=obj)
    sim = GripperSim(d, sur)
    sim.settle(tol=tol, max_time_s=max_settle_s, min_time_s=0.02)
    p0 = sim.object_pos()
    gap0 = initial_gap(sim, "A")
    out = []
    for H in fields:
        sim.ramp_field(float(H), ramp_s)
        sim.settle(tol=tol, max_time_s=max_settle_s, min_time_s=0.05)
        fv, s, total = mujoco_contact(sim, "A")
        fvB, sB, totalB = mujoco_contact(sim, "B")
        out.append({"H": float(H), "force_N": fv, "s_h": s, "sum_fn_N": total, "speed": sim.finger_speed(),
                    "force_B_N": fvB, "object_shift_m": float(np.linalg.norm(sim.object_pos() - p0)),
                    "gap0_m": gap0})
    return out


# ---------------------------------------------------------------------------------------------- the table
def surrogate_fields(sur, design: GripperDesign, fields_kA_m) -> list[float]:
    """The fields (kA/m) as dimensionless H of the design's finger; ParameterError (one line) for a field outside
    the surrogate table's range. Cheap: callers check before the FE work (programming the 3-D finger: minutes)."""
    sc = Scales(G_MAE_Pa=design.finger.G_MAE_Pa, h_m=design.finger.thickness_m)
    lo, hi = sur.ranges["H"]
    Hs = []
    for f in fields_kA_m:
        H = sc.field_from_kA_m(f)
        if not lo - 1e-9 <= H <= hi + 1e-9:
            raise ParameterError(f"field {f:g} kA/m is outside the surrogate's range "
                                 f"[{sc.field_to_kA_m(lo):.1f}, {sc.field_to_kA_m(hi):.1f}] kA/m")
        Hs.append(min(max(H, lo), hi))
    return Hs


def validate_contact(sur, design: GripperDesign | None = None, cases=None, fields_kA_m=DEFAULT_FIELDS_KA_M,
                     fe: FEContactReference | None = None, log=None) -> list[dict]:
    """One row per (case, field): FE and MuJoCo normal force per finger (N), contact location (mm), pass."""
    design = design or GripperDesign()
    log = log or (lambda *a: None)
    cases = default_cases() if cases is None else list(cases)
    sc = Scales(G_MAE_Pa=design.finger.G_MAE_Pa, h_m=design.finger.thickness_m)
    Hs = surrogate_fields(sur, design, fields_kA_m)
    if fe is None:
        log("FE: programming the table's finger ...")
        fe = FEContactReference(sur.table, design.H_program, design.retention)
        log(f"  done in {fe.program_s:.1f} s")
    w = design.finger.width_m
    N_per = design.finger.G_MAE_Pa * design.finger.thickness_m * w     # N per dimensionless force per width
    h_mm = design.finger.thickness_m * 1e3
    seg_mm = sur.table.spec.design.length / design.segments * h_mm
    rows = []
    for case in cases:
        t0 = time.perf_counter()
        ob = place_object(fe.c, fe.programmed.u, case, sc)
        fer = fe.run(ob, Hs)
        t1 = time.perf_counter()
        mjr = mujoco_contact_forces(sur, design, case, ob, Hs)
        t2 = time.perf_counter()
        log(f"{case.label}: FE {t1 - t0:.1f} s, MuJoCo {t2 - t1:.1f} s")
        for f_kA, a, b in zip(fields_kA_m, fer, mjr):
            F_fe = None if a.force is None else float(np.linalg.norm(a.force)) * N_per
            F_mj = float(np.linalg.norm(b["force_N"]))
            s_fe = None if a.s_centroid is None else a.s_centroid * h_mm
            s_mj = None if b["s_h"] is None else b["s_h"] * h_mm
            err = F_mj / F_fe - 1.0 if F_fe else None
            ds = None if s_fe is None or s_mj is None else s_mj - s_fe
            ok = err is not None and abs(err) <= FORCE_TARGET and ds is not None and abs(ds) <= seg_mm
            rows.append({"shape": case.shape, "size_mm": case.size_mm, "place": case.place, "H_kA_m": float(f_kA),
                         "object_at_mm": [ob.cx * h_mm, ob.cy * h_mm],
                         "fe_N": F_fe, "mujoco_N": F_mj, "mujoco_sum_fn_N": b["sum_fn_N"], "error": err,
                         "mujoco_B_N": float(np.linalg.norm(b["force_B_N"])),
                         "object_shift_mm": b["object_shift_m"] * 1e3, "mujoco_gap0_mm": b["gap0_m"] * 1e3,
                         "note": _note(a, b, L_h=fe.c.model.geometry.length),
                         "fe_s_mm": s_fe, "mujoco_s_mm": s_mj, "ds_mm": ds, "segment_mm": seg_mm,
                         "fe_patch_mm": None if a.patch is None else [v * h_mm for v in a.patch],
                         "fe_penetration_mm": a.penetration * h_mm, "fe_jumps": list(a.jumps),
                         "direction_error_deg": None if a.force is None else _angle(a.force, b["force_N"]),
                         "pass": bool(ok)})
    return rows


def _note(a: FEContactRow, b: dict, L_h: float) -> str:
    """What a row that cannot be compared at 10 % shows (slid off, on the end face), else ''."""
    out = []
    if a.failure:
        out.append(f"FE: no quasi-static state ({a.failure})")
    elif a.s_centroid is None:
        out.append("FE: no contact (slid off" + (", a snap of the path at a limit point)" if a.jumps else ")"))
    elif a.s_centroid > L_h + 1e-6:
        out.append("FE: contact on the end face")
    if b["s_h"] is None:
        out.append("MuJoCo: no contact")
    return "; ".join(out)


def _angle(a, b) -> float | None:
    if np.linalg.norm(a) == 0 or np.linalg.norm(b) == 0:
        return None
    return float(np.degrees(math.atan2(a[0] * b[1] - a[1] * b[0], a @ b)))


def format_rows(rows: list[dict]) -> str:
    L = [f"{'object':<22}{'kA/m':>6}{'FE N':>8}{'MJ N':>8}{'err':>8}{'s FE':>7}{'s MJ':>7}{'ds':>6}{'dir°':>6}{'gap0':>7}  pass"]
    for r in rows:
        lab = f"{r['shape']} {r['size_mm']:g} mm {r['place']}"
        e = "—" if r["error"] is None else f"{100 * r['error']:+.1f}%"
        sf = "—" if r["fe_s_mm"] is None else f"{r['fe_s_mm']:.1f}"
        sm = "—" if r["mujoco_s_mm"] is None else f"{r['mujoco_s_mm']:.1f}"
        ds = "—" if r["ds_mm"] is None else f"{r['ds_mm']:+.1f}"
        da = "—" if r["direction_error_deg"] is None else f"{r['direction_error_deg']:+.1f}"
        fe = "—" if r["fe_N"] is None else f"{r['fe_N']:.3f}"
        L.append(f"{lab:<22}{r['H_kA_m']:>6.0f}{fe:>8}{r['mujoco_N']:>8.3f}{e:>8}{sf:>7}{sm:>7}{ds:>6}{da:>6}"
                 f"{r['mujoco_gap0_mm']:>7.3f}  {'yes' if r['pass'] else 'NO'} {r['note']}")
    n = sum(r["pass"] for r in rows)
    L.append(f"{n} of {len(rows)} rows within {FORCE_TARGET:.0%} and one segment length")
    return "\n".join(L)
