"""MuJoCo gripper vs the FE model of the same finger: free tip, tip stiffness, blocked force.

1. Free fingers: the settled MuJoCo tip (end-face midpoint, both fingers, no gravity) vs the FE tip from the
   surrogate, over the field range. Error |Δ(u_x, u_y)| as a fraction of the finger length (target 2 %).
   At the table's grid nodes the surrogate returns the FE values themselves.
2. Tip stiffness: small known end-face loads (f_x, f_y, moment; ± for a central difference) applied with
   ``xfrc_applied`` to the settled finger; the measured tip kinematics give MuJoCo's 3×3 compliance, compared
   with the FE tangent compliance C = inv(K_FE) (target 5 % on C_yy and C_θθ; C_θθ is exact by construction
   for ``stiffness="tip-rotation"``). Cross terms are compared with the symmetric part of the FE's C, whose
   force–rotation terms are not symmetric (up to a factor 2 at large deflection: its kinematics — end-face
   midpoint and end-face chord rotation — are not work-conjugate to its end-face loads), which no chain can
   match; the asymmetry is reported (``fe_asymmetry_*``).
3. Blocked force (paper §4): the programmed finger settles at H = 0, a weld then holds its tip (position and
   rotation) where it is, the field is ramped to H and the weld's reaction is read; the FE reference is the
   reaction on the held end face from :func:`gripper_twin.fe.grip.grip_force` (same design and programming;
   several fields are computed in one FE run with successive held segments, which at constant temperature is
   path independent — checked against ``grip_force`` itself at 90 kA/m). Target 10 %.

All comparisons are in the finger frame; forces are reported per unit width (N/m) and for the design's width.

Either surrogate table: a 2-D (plane-strain) table is held to the 2-D FE ``Cantilever`` per unit width (its newtons
are "per width × the design's width"); a 3-D table (``FingerDesign.dimension = 3``, the whole finger at its width)
to the 3-D FE :class:`~gripper_twin.fe.finger3d.Finger3D` of the same design (:func:`~gripper_twin.fe.make_finger`),
whose reaction is the finger's total force / width, so its newtons have no assumed width. Compliances are in the
table's basis (``FingerDesign.stiffness_basis``: per unit width or the whole finger).
"""
from __future__ import annotations

import math
import time
from dataclasses import dataclass, field

import numpy as np

from ..units import Scales
from .design import GripperDesign

FREE_TIP_TARGET = 0.02
STIFFNESS_TARGET = 0.05
BLOCKED_TARGET = 0.10
DEFAULT_FIELDS = (-0.2, -0.1, 0.0, 0.05, 0.1, 0.15, 0.2)


def _fields_in_range(sur, Hs):
    lo, hi = sur.ranges["H"]
    return [float(h) for h in Hs if lo - 1e-12 <= h <= hi + 1e-12]


def _sim(design: GripperDesign, sur, **kw):
    from .simulator import GripperSim

    d = design.replace(object=None, gravity=False, table=False, **kw)
    return GripperSim(d, sur)


# ---------------------------------------------------------------------------------------------- 1. free tip
def free_tip(sur, design: GripperDesign | None = None, fields=DEFAULT_FIELDS, sim=None, tol=1e-7) -> list[dict]:
    """Settled MuJoCo tip vs FE (surrogate) tip for each field; both fingers."""
    design = design or GripperDesign()
    sim = sim or _sim(design, sur)
    L = sim.scene.layout.length
    h_mm = design.finger.thickness_m * 1e3
    rows = []
    for H in _fields_in_range(sur, fields):
        sim.set_field(H)
        sim.settle(tol=tol, max_time_s=3.0, min_time_s=0.02)
        fe = sim.coupling.slice.tip(H)
        row = {"H": H, "H_kA_m": sim.scales.field_to_kA_m(H), "fe_tip_h": fe.tolist()}
        errs = []
        for F in sim.fingers:
            mj = sim.tip_displacement_h(F)
            e = float(np.hypot(*(mj[:2] - fe[:2])) / L)
            errs.append(e)
            row[f"mujoco_tip_h_{F}"] = mj.tolist()
            row[f"error_{F}"] = e
        row["error"] = max(errs)
        row["error_mm"] = row["error"] * L * h_mm
        row["rotation_error_deg"] = float(np.degrees(max(abs(sim.tip_displacement_h(F)[2] - fe[2]) for F in sim.fingers)))
        row["pass"] = row["error"] <= FREE_TIP_TARGET
        rows.append(row)
    return rows


# ---------------------------------------------------------------------------------------------- 2. stiffness
def _apply_tip_load(sim, F: str, load_f: np.ndarray):
    """Finger-frame load (f_x, f_y [N], m [N m]) at the tip site, as xfrc_applied on the last segment."""
    from .mjcf import FINGER_AXES

    R = FINGER_AXES[F]
    b = sim.tip_body[F]
    fw = R @ np.array([load_f[0], load_f[1], 0.0])
    mw = R @ np.array([0.0, 0.0, load_f[2]])
    r = sim.data.site_xpos[sim.site_tip[F]] - sim.data.xipos[b]
    sim.data.xfrc_applied[b, :3] = fw
    sim.data.xfrc_applied[b, 3:] = mw + np.cross(r, fw)


def load_width_factor(sim) -> float:
    """W of the surrogate table's basis (``FingerDesign.width_factor``): w/h for a 2-D table (per unit width), 1
    for a 3-D one (the whole finger). A dimensionless force f̄ is f̄·G·h²·W newtons, a compliance C̄ is C̄/(G·h·W) m/N."""
    d = sim.design
    return sim.coupling.sur.table.spec.design.width_factor(d.finger.width_m, d.finger.thickness_m, "sim validate")


def mujoco_compliance(sim, F: str = "A", rel_load: float = 2e-4, tol=1e-9) -> np.ndarray:
    """Dimensionless 3×3 tip compliance of the MuJoCo finger at the current field (central differences), in the
    surrogate table's basis (per unit width for a 2-D table, the whole finger for a 3-D one)."""
    d = sim.design
    G, h = d.finger.G_MAE_Pa, d.finger.thickness_m
    W = load_width_factor(sim)
    f_unit = G * h * h * W        # N per unit dimensionless force (per width: G h w)
    m_unit = G * h ** 3 * W       # N m per unit dimensionless moment (per width: G h² w)
    scale = np.array([f_unit, f_unit, m_unit])
    C = np.zeros((3, 3))
    for j in range(3):
        tips = []
        for s in (+1.0, -1.0):
            ld = np.zeros(3)
            ld[j] = s * rel_load * scale[j]
            _apply_tip_load(sim, F, ld)
            sim.settle(tol=tol, max_time_s=3.0, min_time_s=0.02)
            tips.append(sim.tip_displacement_h(F))
        sim.data.xfrc_applied[:] = 0.0
        C[:, j] = (tips[0] - tips[1]) / (2 * rel_load)
    sim.settle(tol=tol, max_time_s=3.0)
    return C


def tip_stiffness(sur, design: GripperDesign | None = None, fields=DEFAULT_FIELDS, sim=None) -> list[dict]:
    design = design or GripperDesign()
    sim = sim or _sim(design, sur)
    si = design.finger.G_MAE_Pa * design.finger.thickness_m * load_width_factor(sim)   # C̄ / si = C in m/N
    rows = []
    for H in _fields_in_range(sur, fields):
        sim.set_field(H)
        sim.settle(tol=1e-9, max_time_s=3.0, min_time_s=0.02)
        Cm = mujoco_compliance(sim, "A")
        Cf = np.linalg.inv(sim.coupling.slice.stiffness(H))
        Cs = 0.5 * (Cf + Cf.T)       # the chain's compliance is symmetric; the FE's is not (see below)
        rel = lambda a, b: float(Cm[a, b] / Cf[a, b] - 1.0)   # noqa: E731
        norm = lambda a, b: math.sqrt(Cf[a, a] * Cf[b, b])   # noqa: E731
        cross = lambda a, b: float((0.5 * (Cm[a, b] + Cm[b, a]) - Cs[a, b]) / norm(a, b))   # noqa: E731
        asym = lambda a, b: float(0.5 * abs(Cf[a, b] - Cf[b, a]) / norm(a, b))   # noqa: E731
        row = {"H": H, "H_kA_m": sim.scales.field_to_kA_m(H), "C_fe": Cf.tolist(), "C_mujoco": Cm.tolist(),
               "err_Cxx": rel(0, 0), "err_Cyy": rel(1, 1), "err_Ctt": rel(2, 2),
               "err_Cxy": cross(0, 1), "err_Cxt": cross(0, 2), "err_Cyt": cross(1, 2),
               "fe_asymmetry_xt": asym(0, 2), "fe_asymmetry_yt": asym(1, 2),
               "C_yy_SI_m_per_N": float(Cm[1, 1] / si), "C_yy_fe_SI_m_per_N": float(Cf[1, 1] / si)}
        row["pass"] = abs(row["err_Cyy"]) <= STIFFNESS_TARGET and abs(row["err_Ctt"]) <= STIFFNESS_TARGET
        rows.append(row)
    return rows


# ---------------------------------------------------------------------------------------------- 3. blocked force
def fe_blocked_forces(table, H_program: float, retention: float, fields, steps_per_field: int = 2) -> dict:
    """FE reaction (f_x, f_y) per unit width (dimensionless, the force of the finger on the held end face, finger
    frame) for each field ≥ 0, in one run: the paper's programming, then held segments at increasing H. The FE
    finger is the table's: the 2-D ``Cantilever`` or, for a 3-D table, ``Finger3D`` (:func:`~gripper_twin.fe.
    make_finger`; its reaction is the total force on the held end face / width)."""
    from ..fe.finger3d import make_finger
    from ..fe.program import Program, Segment, paper_program
    from ..surrogate.spec import heating_temperature

    d = table.spec.design
    base = paper_program(H=H_program, steps=d.steps, field_steps=d.field_steps)
    segs = list(base.segments)
    if retention < 1.0:
        segs.append(Segment("heated", d.steps, Theta=heating_temperature(d.niti, retention)))
    Hs = sorted(float(h) for h in fields if h > 0)
    segs += [Segment(f"held{i}", steps_per_field, H=h, hold=("tip",)) for i, h in enumerate(Hs)]
    t0 = time.perf_counter()
    res = make_finger(d.model()).run(Program(tuple(segs), base.initial))
    out = {0.0: (0.0, 0.0)}
    for i, h in enumerate(Hs):
        fx, fy = res.reactions[f"held{i}"]["held"]
        out[h] = (-fx, -fy)
    out["wall_s"] = time.perf_counter() - t0
    out["dimension"] = d.dimension
    return out


def hold_tip(sim, F: str):
    """Activate the weld ``F_tip_hold`` at the tip's current pose (anchor: the end-face midpoint)."""
    import mujoco

    m, d = sim.model, sim.data
    eq = mujoco.mj_name2id(m, mujoco.mjtObj.mjOBJ_EQUALITY, f"{F}_tip_hold")
    b = sim.tip_body[F]
    site = d.site_xpos[sim.site_tip[F]].copy()
    R1 = d.xmat[b].reshape(3, 3)
    q = np.zeros(4)
    mujoco.mju_negQuat(q, d.xquat[b])
    m.eq_data[eq, 0:3] = site                       # anchor on body2 (world)
    m.eq_data[eq, 3:6] = R1.T @ (site - d.xpos[b])  # the same point on body1
    m.eq_data[eq, 6:10] = q                         # relative orientation body1 → world
    d.eq_active[eq] = 1
    mujoco.mj_forward(m, d)
    return eq


def weld_force_on_holder(sim, eq: int, F: str) -> np.ndarray:
    """Force (N) the finger exerts on the weld's anchor, in the finger frame (x, y)."""
    import mujoco

    d = sim.data
    rows = [i for i in range(d.nefc) if d.efc_type[i] == mujoco.mjtConstraint.mjCNSTR_EQUALITY and d.efc_id[i] == eq]
    f_on_finger = d.efc_force[rows[:3]]
    return sim.vec_to_finger_frame(F, -f_on_finger)[:2]


def blocked_force(sur, design: GripperDesign | None = None, fields=(0.0, 0.025, 0.05, 0.1, None, 0.15, 0.2),
                  fe=None, ramp_s: float = 0.2, log=None) -> tuple[list[dict], dict]:
    """MuJoCo weld reaction vs the FE's held-end-face reaction. ``None`` in ``fields`` = the paper's 90 kA/m."""
    design = design or GripperDesign()
    sc = Scales(G_MAE_Pa=design.finger.G_MAE_Pa, h_m=design.finger.thickness_m)
    Hs = sorted({sc.field_from_kA_m(90.0) if h is None else float(h) for h in fields})
    Hs = [h for h in _fields_in_range(sur, Hs) if h >= 0]
    if fe is None:
        if log:
            log(f"FE blocked-force reference: {len(Hs)} fields, design of the surrogate table ...")
        fe = fe_blocked_forces(sur.table, design.H_program, design.retention, Hs)
        if log:
            log(f"  done in {fe['wall_s']:.1f} s")
    per_width = design.finger.G_MAE_Pa * design.finger.thickness_m   # N/m per dimensionless unit
    rows = []
    for H in Hs:
        sim = _sim(design, sur)        # fresh: programmed at H = 0, tip held there
        sim.settle(tol=1e-9, max_time_s=3.0, min_time_s=0.02)
        eq = hold_tip(sim, "A")
        sim.ramp_field(H, ramp_s)
        sim.settle(tol=1e-9, max_time_s=3.0, min_time_s=0.05)
        f_mj = weld_force_on_holder(sim, eq, "A") / (per_width * design.finger.width_m)   # dimensionless per width
        f_fe = np.array(fe[min(fe, key=lambda k: abs(k - H) if not isinstance(k, str) else 1e9)])
        mag_mj, mag_fe = float(np.hypot(*f_mj)), float(np.hypot(*f_fe))
        row = {"H": H, "H_kA_m": sc.field_to_kA_m(H), "fe_f": f_fe.tolist(), "mujoco_f": f_mj.tolist(),
               "fe_N_per_m": mag_fe * per_width, "mujoco_N_per_m": mag_mj * per_width,
               "fe_N": mag_fe * per_width * design.finger.width_m, "mujoco_N": mag_mj * per_width * design.finger.width_m}
        if mag_fe > 1e-9:
            row["error"] = mag_mj / mag_fe - 1.0
            row["direction_error_deg"] = float(np.degrees(np.arctan2(f_mj[0], f_mj[1]) - np.arctan2(f_fe[0], f_fe[1])))
            row["pass"] = abs(row["error"]) <= BLOCKED_TARGET
        else:
            row["error"] = None
            row["abs_error_N_per_m"] = mag_mj * per_width
            row["pass"] = mag_mj * per_width < 0.5     # zero field: no force (< 0.5 N/m)
        rows.append(row)
    return rows, fe


@dataclass
class ValidationReport:
    design: dict
    free_tip: list
    tip_stiffness: list
    blocked_force: list
    paper_case: dict = field(default_factory=dict)
    wall_s: float = 0.0
    dimension: int = 2               # the surrogate table's and FE reference's: 2 (plane strain) or 3 (Finger3D)
    stiffness_basis: str = "per_width"

    def summary(self) -> dict:
        def worst(rows, key):
            vals = [abs(r[key]) for r in rows if r.get(key) is not None]
            return max(vals) if vals else None

        return {"free_tip_max_error_of_L": worst(self.free_tip, "error"),
                "stiffness_max_err_Cyy": worst(self.tip_stiffness, "err_Cyy"),
                "stiffness_max_err_Ctt": worst(self.tip_stiffness, "err_Ctt"),
                "blocked_max_error": worst(self.blocked_force, "error"),
                "all_pass": all(r["pass"] for r in self.free_tip + self.tip_stiffness + self.blocked_force)}

    def to_dict(self) -> dict:
        return {"design": self.design, "free_tip": self.free_tip, "tip_stiffness": self.tip_stiffness,
                "blocked_force": self.blocked_force, "paper_case": self.paper_case, "summary": self.summary(),
                "targets": {"free_tip_of_L": FREE_TIP_TARGET, "stiffness": STIFFNESS_TARGET, "blocked": BLOCKED_TARGET},
                "wall_s": self.wall_s, "dimension": self.dimension, "stiffness_basis": self.stiffness_basis}


def validate(sur, design: GripperDesign | None = None, fields=DEFAULT_FIELDS, blocked_fields=None,
             check_grip_force: bool = True, log=print) -> ValidationReport:
    """All three checks; ``check_grip_force`` also runs :func:`gripper_twin.fe.grip.grip_force` at 90 kA/m."""
    t0 = time.perf_counter()
    design = design or GripperDesign()
    table_design = sur.table.spec.design
    table_design.width_factor(design.finger.width_m, design.finger.thickness_m, "sim validate")  # a 3-D table: its width
    log = log or (lambda *a: None)
    log(f"(1) free tip, {len(fields)} fields ...")
    ft = free_tip(sur, design, fields)
    log(f"(2) tip stiffness, {len(fields)} fields ...")
    ts = tip_stiffness(sur, design, fields)
    log("(3) blocked force ...")
    bf_fields = blocked_fields if blocked_fields is not None else (0.0, 0.025, 0.05, 0.1, None, 0.15, 0.2)
    bf, fe = blocked_force(sur, design, bf_fields, log=log)
    sc = Scales(G_MAE_Pa=design.finger.G_MAE_Pa, h_m=design.finger.thickness_m)
    H90 = sc.field_from_kA_m(90.0)
    paper = {"H_kA_m": 90.0, "H": H90}
    r90 = min(bf, key=lambda r: abs(r["H"] - H90))
    paper.update({"fe_chained_f": r90["fe_f"], "fe_N_per_m": r90["fe_N_per_m"], "mujoco_N_per_m": r90["mujoco_N_per_m"],
                  "fe_N": r90["fe_N"], "mujoco_N": r90["mujoco_N"], "error": r90["error"],
                  "paper_N": 1.25, "width_m": design.finger.width_m})
    if check_grip_force:
        from ..fe.grip import grip_force

        d = sur.table.spec.design
        log("    grip_force(90 kA/m) with the table's design (direct FE run) ...")
        g = grip_force(d.model(), H_program=design.H_program, H_grip=H90, steps=d.steps)
        paper.update({"grip_force_fx": g.fx, "grip_force_fy": g.fy, "grip_force_dimensionless": g.magnitude,
                      "grip_force_N_per_m": g.per_width_N_per_m(sc),
                      "chained_vs_grip_force": float(np.hypot(*r90["fe_f"]) / g.magnitude - 1.0)})
    return ValidationReport(design=design.to_dict(), free_tip=ft, tip_stiffness=ts, blocked_force=bf, paper_case=paper,
                            wall_s=time.perf_counter() - t0, dimension=table_design.dimension,
                            stiffness_basis=table_design.stiffness_basis)


def format_report(rep: ValidationReport) -> str:
    L = []
    L.append("FE reference: " + ("the 3-D finger (Finger3D) at its width: forces in N without an assumed width, "
                                 "compliance of the whole finger" if rep.dimension == 3 else
                                 "the 2-D plane-strain finger per unit width (N = N/m × the design's width)"))
    L.append("(1) free tip: MuJoCo settled end-face midpoint vs FE (surrogate), error as % of finger length "
             f"(target {FREE_TIP_TARGET:.0%})")
    L.append(f"{'H':>8}{'kA/m':>8}{'FE ux/h':>9}{'FE uy/h':>9}{'MJ ux/h':>9}{'MJ uy/h':>9}{'err %L':>8}{'err mm':>8}{'drot deg':>9}  pass")
    for r in rep.free_tip:
        mj = r["mujoco_tip_h_A"]
        L.append(f"{r['H']:>8.3f}{r['H_kA_m']:>8.1f}{r['fe_tip_h'][0]:>9.3f}{r['fe_tip_h'][1]:>9.3f}{mj[0]:>9.3f}{mj[1]:>9.3f}"
                 f"{100 * r['error']:>8.3f}{r['error_mm']:>8.3f}{r['rotation_error_deg']:>9.3f}  {'yes' if r['pass'] else 'NO'}")
    L.append("")
    L.append(f"(2) tip compliance: MuJoCo (xfrc_applied, ±load) vs FE tangent; relative errors (target {STIFFNESS_TARGET:.0%} on C_yy, C_θθ)")
    L.append(f"{'H':>8}{'C_yy FE':>10}{'C_yy MJ':>10}{'err yy':>8}{'err θθ':>8}{'err xx':>8}{'err xy*':>8}{'err yθ*':>8}"
             f"{'FE asym yθ':>11}  pass")
    for r in rep.tip_stiffness:
        L.append(f"{r['H']:>8.3f}{r['C_fe'][1][1]:>10.3f}{r['C_mujoco'][1][1]:>10.3f}{100 * r['err_Cyy']:>7.1f}%"
                 f"{100 * r['err_Ctt']:>7.1f}%{100 * r['err_Cxx']:>7.1f}%{100 * r['err_Cxy']:>7.1f}%{100 * r['err_Cyt']:>7.1f}%"
                 f"{100 * r['fe_asymmetry_yt']:>10.1f}%  {'yes' if r['pass'] else 'NO'}")
    L.append("    (* cross terms vs the symmetric part of the FE compliance, relative to sqrt(C_aa C_bb); FE asym: its")
    L.append("     half-difference C_yθ − C_θy, which a symmetric model cannot match; lengths in h, forces " +
             ("of the whole finger in G·h²)" if rep.dimension == 3 else "per width in G·h)"))
    L.append("")
    L.append(f"(3) blocked force (tip welded at its H = 0 pose, field ramped): MuJoCo vs FE grip_force (target {BLOCKED_TARGET:.0%})")
    L.append(f"{'H':>8}{'kA/m':>8}{'FE N/m':>9}{'MJ N/m':>9}{'FE N':>8}{'MJ N':>8}{'err':>8}{'dir deg':>9}  pass")
    for r in rep.blocked_force:
        err = f"{100 * r['error']:>7.1f}%" if r["error"] is not None else f"{'—':>8}"
        dd = f"{r['direction_error_deg']:>9.2f}" if r.get("direction_error_deg") is not None else f"{'—':>9}"
        L.append(f"{r['H']:>8.4f}{r['H_kA_m']:>8.1f}{r['fe_N_per_m']:>9.2f}{r['mujoco_N_per_m']:>9.2f}{r['fe_N']:>8.3f}"
                 f"{r['mujoco_N']:>8.3f}{err}{dd}  {'yes' if r['pass'] else 'NO'}")
    p = rep.paper_case
    if p:
        s = (f"    paper case l_c = h, H0 = 90 kA/m: FE {p['fe_N_per_m']:.1f} N/m -> {p['fe_N']:.3f} N, MuJoCo "
             f"{p['mujoco_N_per_m']:.1f} N/m -> {p['mujoco_N']:.3f} N for a {p['width_m'] * 1e3:g} mm wide finger (paper: 1.25 N)")
        L.append(s)
        if "grip_force_dimensionless" in p:
            L.append(f"    grip_force() direct: {p['grip_force_dimensionless']:.5f} dimensionless = {p['grip_force_N_per_m']:.1f} N/m "
                     f"(chained-segment FE run differs by {100 * p['chained_vs_grip_force']:.2g} %)")
    s = rep.summary()
    L.append("")
    L.append(f"summary: free tip max {100 * s['free_tip_max_error_of_L']:.2f} % of L; C_yy max {100 * s['stiffness_max_err_Cyy']:.1f} %, "
             f"C_θθ max {100 * s['stiffness_max_err_Ctt']:.1f} %; blocked force max {100 * (s['blocked_max_error'] or 0):.1f} %; "
             f"{'all targets met' if s['all_pass'] else 'SOME TARGETS MISSED'} ({rep.wall_s:.1f} s)")
    return "\n".join(L)
