"""``run_scene(path) -> SceneResult``: build the gripper a scene file describes and run its phases,
simulating only the effects it calls for (:mod:`gripper_twin.scenes.effects`), with per-effect counters.

Counters (``SceneResult.counters``):

* ``programming``: surrogate evaluations while programming (the coupling's slice, the linearisation if
  large_deflection is off) and, with ``programming.method = "fe"``, the FE run's Newton iterations and wall time;
* ``magnetic``: model updates from field changes and the surrogate evaluations they cost;
* ``thermal``: integration steps, re-programmings and their surrogate evaluations;
* ``contact``: contact pairs generated (Σ data.ncon over the control steps) and the largest count at once;
* ``large_deflection``: field updates through the full (nonlinear) surrogate response, or through the linear
  response when it is off (those cost no surrogate evaluations).

The hook for other code (e.g. a gym env's ``scene=`` kwarg): :func:`scene_design` (``load_scene(path)`` →
GripperDesign) for the model alone, or :class:`SceneRuntime` for the effects as well:
``rt = SceneRuntime(load_scene(path), scene_transform=...)`` gives ``rt.sim`` (a :class:`~gripper_twin.sim.simulator.GripperSim`
with the effects applied), ``rt.apply(H_kA_m=..., T_set_K=...)`` before each control step, ``rt.step()`` for
one control step, and ``rt.counters()``.

Force limits: a phase with ``force_limit_N`` is guarded by :class:`~gripper_twin.scenes.force_guard.ForceGuard`,
which sees the largest finger normal force after every physics step; ``SceneResult.peak_step_N`` is its
maximum (``peak_normal_N`` samples the control steps only). A ``release`` phase switches the object's placement
weld off at once, or softens it over ``release_s`` first (:class:`WeldRelease`).
"""
from __future__ import annotations

import time
from dataclasses import asdict, dataclass

import numpy as np

from ..errors import ParameterError, SimulationError
from .effects import LinearFieldResponse, ThermalFinger
from .force_guard import ForceGuard
from .schema import EFFECTS, SceneSpec, load_scene

SLIP_TOL_M = 1e-3


@dataclass
class SceneResult:
    name: str
    path: str | None
    description: str
    effects: dict                 # effect -> requested on/off
    effects_ran: list             # effects that were simulated
    counters: dict                # per effect (see the module doc)
    sim_time_s: float
    wall_s: float                 # wall time of the phase loop (setup and programming not included)
    wall_per_sim_s: float         # wall seconds per simulated second
    setup_s: float
    phases: list                  # per phase end: state summary
    grip_force_N: float | None    # mean finger normal force at the end (scenes with contact and an object)
    peak_normal_N: float | None   # largest finger normal force at the control steps
    held: bool | None
    straightness: float           # max over fingers |tip displacement from straight| / finger length, at the end
    programming: dict
    rerun: str | None = None
    peak_step_N: float | None = None   # largest finger normal force over every physics step (scenes with a force limit)

    def to_dict(self) -> dict:
        return asdict(self)

    def summary(self) -> str:
        lines = [f"scene {self.name}: {self.description}",
                 f"  effects run: {', '.join(self.effects_ran) or 'none'}; off: "
                 + (", ".join(e for e, on in self.effects.items() if not on) or "none"),
                 f"  simulated {self.sim_time_s:.3f} s in {self.wall_s:.2f} s wall ({self.wall_per_sim_s:.2f} s per "
                 f"simulated second; setup {self.setup_s:.2f} s)"]
        for ph in self.phases:
            s = (f"  [{ph['name']}] t = {ph['t_s']:.3f} s, H = {ph['H_kA_m']:.1f} kA/m, tip y A = {ph['tip_y_mm'].get('A', float('nan')):.3f} mm")
            if ph.get("T_K") is not None:
                s += f", T = {ph['T_K']:.1f} K, retention {ph['retention']:.4f}"
            if ph.get("normal_N"):
                s += ", normal " + ", ".join(f"{F} {v:.3f} N" for F, v in ph["normal_N"].items())
            if "held_by_fingers" in ph:
                s += ", held" if ph["held_by_fingers"] else ", not held"
            lines.append(s)
        if self.grip_force_N is not None:
            lines.append(f"  grip force: {self.grip_force_N:.3f} N per finger (mean normal), peak {self.peak_normal_N:.3f} N; "
                         f"object {'HELD' if self.held else 'NOT HELD'}")
        if self.peak_step_N is not None:
            lines.append(f"  force limit checked at every physics step: peak {self.peak_step_N:.3f} N")
        lines.append(f"  straightness at the end: {self.straightness:.2e} of the finger length")
        p = self.programming
        if "fe_tip_uy_mm" in p:
            lines.append(f"  FE programming ({p.get('fe_dimension', 2)}-D, {p['fe_mesh']}): programmed tip u_y = {p['fe_tip_uy_mm']:.3f} mm; surrogate "
                         f"{p['surrogate_tip_uy_mm']:.3f} mm")
        for eff, c in self.counters.items():
            lines.append(f"  counters {eff}: " + ", ".join(f"{k} = {v:.4g}" if isinstance(v, float) else f"{k} = {v}"
                                                          for k, v in c.items()))
        if self.rerun:
            lines.append(f"  replay: {self.rerun}")
        return "\n".join(lines)


def scene_design(spec: SceneSpec):
    """The :class:`~gripper_twin.sim.design.GripperDesign` a scene describes (gravity from effects.gravity)."""
    from ..sim.design import FingerSpec, GripperDesign, ObjectSpec

    g = spec.gripper
    obj = None
    if spec.object is not None:
        o = spec.object
        obj = ObjectSpec(shape=o.shape, size_m=o.size_m, mass_kg=o.mass_kg, friction=o.friction)
    return GripperDesign(finger=FingerSpec(width_m=g.width_m), segments=g.segments, H_program=g.H_program,
                         retention=g.retention, object=obj, gravity=spec.effects.gravity, timestep=g.timestep_s,
                         fingers=g.fingers, damping_ratio=g.damping_ratio, surrogate=g.surrogate,
                         table=g.table)


class SceneRuntime:
    """A GripperSim with only the scene's effects switched on, and their counters."""

    def __init__(self, spec: SceneSpec, surrogate=None, scene_transform=None):
        """``scene_transform``: optional ``f(Scene) -> Scene`` applied to the generated MuJoCo scene before it
        is compiled (e.g. the env's lift carriage, ``gripper_twin.env.rig.with_lift_carriage``)."""
        from ..sim.coupling import SurrogateCoupling
        from ..sim.mjcf import build_scene
        from ..sim.simulator import GripperSim
        from ..surrogate import Surrogate, load

        t0 = time.perf_counter()
        self.spec = spec
        eff = self.effects = spec.effects
        design = scene_design(spec)
        self.sur = surrogate if surrogate is not None else Surrogate(load(design.surrogate))
        self.niti = self.sur.table.spec.design.niti
        self.programming = {"method": spec.programming.method}
        if spec.programming.method == "fe":
            self._fe_programming(design)
        mj_scene = build_scene(design, self.sur)
        if scene_transform is not None:
            mj_scene = scene_transform(mj_scene)
        sim = self.sim = GripperSim(mj_scene, self.sur)
        n_table = sim.coupling.n_evaluations   # GripperSim's own (table) coupling, replaced below
        # direct evaluation: every field change evaluates the surrogate, so its cost is counted (and is 0
        # when the scene leaves the field out)
        sim.coupling = SurrogateCoupling(sim.model, sim.scene, self.sur, evaluation="direct")
        self.c = {"programming": {"surrogate_evaluations": int(n_table)},
                  "magnetic": {"field_updates": 0, "surrogate_evaluations": 0},
                  "thermal": {"steps": 0, "reprograms": 0, "surrogate_evaluations": 0},
                  "contact": {"contacts_generated": 0, "max_contacts": 0},
                  "large_deflection": {"nonlinear_updates": 0, "linear_updates": 0}}
        self._last = (None, 0)
        self.linear = None
        self.thermal = None
        if eff.thermal:
            th = spec.thermal
            self.thermal = ThermalFinger(self.niti, th.tau_s, th.T0_K, design.retention)
            if self.thermal.needs_reprogram():   # T0 already above As
                self._reprogram(self.thermal.retention, count="programming")
        sim.coupling.set_field(0.0, force=True)
        if not eff.large_deflection:
            self.linear = LinearFieldResponse(sim.coupling)
        self._drain("programming")
        if not eff.contact:
            sim.model.geom_contype[:] = 0
            sim.model.geom_conaffinity[:] = 0
        sim.reset()
        self.H = 0.0
        self.T_set = None
        sub = spec.control_dt_s / design.timestep
        self.sub = max(1, int(round(sub)))
        self.dt = self.sub * design.timestep
        self.reader = None
        if eff.contact and sim.object_body >= 0:
            from ..sim.contact import ContactReader

            self.reader = ContactReader(sim.model, sim.fingers)
        # a force limit is checked at every physics step, not only at the control steps
        self.watch_force = self.reader is not None and any(p.force_limit_N is not None for p in spec.phases)
        self.peak_step_N = 0.0
        self._f6 = np.zeros(6)
        self.setup_s = time.perf_counter() - t0

    # ------------------------------------------------------------------ programming
    def _fe_programming(self, design):
        """The FE run of the programming protocol for the surrogate table's finger: the 2-D ``Cantilever`` or, for a
        3-D table, ``Finger3D`` at the table's width (:func:`gripper_twin.fe.make_finger`; ``fe_mesh`` is then a
        3-D level of the same name)."""
        from ..fe import Model, SolverSettings, make_finger, paper_program
        from ..fe.params import Geometry

        p = self.spec.programming
        fd = self.sur.table.spec.design
        model = Model(geometry=Geometry(length=fd.length, h_N=fd.h_N, width=fd.width), niti=fd.niti, mae=fd.mae,
                      solver=SolverSettings(order=fd.order, mesh=p.fe_mesh, dimension=fd.dimension))
        w = time.perf_counter()
        res = make_finger(model).run(paper_program(H=design.H_program, steps=p.fe_steps, field_steps=1))
        h_mm = design.finger.thickness_m * 1e3
        sl = self.sur.slice(design.H_program, 1.0)
        tip_s = np.asarray(sl.tip(np.array([0.0])))[0]
        self.programming.update({
            "fe_mesh": p.fe_mesh, "fe_steps": p.fe_steps, "fe_dimension": int(fd.dimension),
            "fe_newton_iterations": int(res.newton_iterations),
            "fe_wall_s": time.perf_counter() - w, "fe_dofs": int(res.dofs),
            "fe_stages_tip_uy_mm": {k: float(r.tip_uy) * h_mm for k, r in res.stages.items()},
            "fe_tip_uy_mm": float(res.stages["field_off"].tip_uy) * h_mm,
            "surrogate_tip_uy_mm": float(tip_s[1]) * h_mm})
        self._fe_evals = sl.n_evaluations

    def _drain(self, effect: str):
        c = self.sim.coupling
        sl, seen = self._last
        n = c.slice.n_evaluations - (seen if sl is c.slice else 0)
        self._last = (c.slice, c.slice.n_evaluations)
        self.c[effect]["surrogate_evaluations"] += int(n)

    def _reprogram(self, r: float, count: str = "thermal"):
        c = self.sim.coupling
        self._drain("magnetic" if count == "thermal" else count)
        c.program(c.H_program, r)
        H = 0.0 if getattr(self, "H", None) is None else self.H
        if self.linear is not None:
            self.linear = LinearFieldResponse(c)
            self.linear.set_field(H)
        else:
            c.set_field(H, force=True)
        self.thermal.applied = r
        self.c["thermal"]["reprograms"] += 1 if count == "thermal" else 0
        self._drain(count)

    # ------------------------------------------------------------------ control
    def apply(self, H_kA_m: float | None = None, T_set_K: float | None = None):
        """Set the field (ignored when magnetic is off) and the thermal set point (ignored when thermal is off)."""
        if H_kA_m is not None and self.effects.magnetic:
            H = self.sim.scales.field_from_kA_m(H_kA_m)
            lo, hi = self.sim.coupling.field_range
            if not lo <= H <= hi:
                raise ParameterError(f"field {H_kA_m:g} kA/m (H = {H:.4g}) is outside the surrogate's range [{lo:g}, {hi:g}]")
            if H != self.H:
                self.c["magnetic"]["field_updates"] += 1
                if self.linear is not None:
                    self.linear.set_field(H)
                    self.c["large_deflection"]["linear_updates"] += 1
                else:
                    self.sim.coupling.set_field(H)
                    self.c["large_deflection"]["nonlinear_updates"] += 1
                    self._drain("magnetic")
                self.H = H
        if T_set_K is not None and self.thermal is not None:
            self.T_set = T_set_K

    def step(self, on_force=None):
        """One control step: thermal update (if on), then the physics. Scenes with a force limit read the
        largest finger normal force after every physics step (``peak_step_N``) and pass it to ``on_force``."""
        if self.thermal is not None:
            self.thermal.step(self.dt, self.T_set)
            self.c["thermal"]["steps"] += 1
            if self.thermal.needs_reprogram():
                self._reprogram(self.thermal.retention)
        if self.watch_force:
            for _ in range(self.sub):      # the same physics as one mj_step(nstep=sub), read at every step
                self.sim.step(1)
                F = self.max_normal()
                self.peak_step_N = max(self.peak_step_N, F)
                if on_force is not None:
                    on_force(F)
        else:
            self.sim.step(self.sub)
        n = int(self.sim.data.ncon)
        self.c["contact"]["contacts_generated"] += n
        self.c["contact"]["max_contacts"] = max(self.c["contact"]["max_contacts"], n)

    def counters(self) -> dict:
        return {k: dict(v) for k, v in self.c.items()}

    def max_normal(self) -> float:
        """The largest finger normal force (N): ``max(normals().values())``, summed in the same order, without
        the tangential and total forces (read after every physics step of a scene with a force limit)."""
        import mujoco

        r, data = self.reader, self.sim.data
        sums = dict.fromkeys(r.fingers, 0.0)
        if data.ncon:
            f6, gf, obj = self._f6, r.geom_finger, r.object_geoms
            for i, (g1, g2) in enumerate(data.contact.geom[:data.ncon].tolist()):
                F = gf.get(g2) if g1 in obj else gf.get(g1) if g2 in obj else None
                if F is not None:
                    mujoco.mj_contactForce(self.sim.model, data, i, f6)
                    sums[F] += float(f6[0])
        return max(sums.values(), default=0.0)

    def normals(self) -> dict:
        if self.reader is None:
            return {}
        return {F: fc.normal_N for F, fc in self.reader.read(self.sim.data).items()}

    def straightness(self) -> float:
        sim = self.sim
        h, L = sim.design.finger.thickness_m, sim.design.finger.length_m
        return max(float(np.hypot(*sim.tip_displacement_h(F)[:2])) * h / L for F in sim.fingers)


# ---------------------------------------------------------------------------------------------- recording
class _Recorder:
    """A scene's replay (:class:`~gripper_twin.replay.sim.SimRecorder`): bodies, contacts and their forces every
    ``every`` control steps, and the scalars field, thermal state, each finger's normal force and tip y.
    ``target``: an .rrd path, or a live ``rr.RecordingStream`` (then the frames go out while the scene runs:
    every ``SimRecorder.LIVE_FLUSH_S`` of wall time and at the end of every phase)."""

    def __init__(self, target, every, rt: SceneRuntime):
        from ..replay.sim import SimRecorder, mujoco_geoms
        from ..sim.simulator import FINGER_AXES

        self.rec = SimRecorder(target, every=every, force_scale=0.02, app_id="gripper_twin_scene")
        self.rec.log_geometry(mujoco_geoms(rt.sim.model))
        sim = rt.sim
        # tip y in the finger frame (GripperSim.tip(F)[1]) as one dot product: y axis · (site − base offset)
        self._tips = [(f"tip/{F}_y_mm", sim.site_tip[F], FINGER_AXES[F][:, 1],
                       sim.scene.finger_origin[F] - sim.scene.base_pos) for F in sim.fingers]

    def log(self, rt: SceneRuntime, normals: dict | None = None):
        """One control step. ``normals``: the fingers' normal forces (``rt.normals()``) if the caller has them
        for this state already."""
        rec = self.rec
        if not rec.due():
            rec.log_frame(0.0)     # not due: only advances the counter
            return
        sim, data = rt.sim, rt.sim.data
        sc = {"field/kA_m": sim.scales.field_to_kA_m(rt.H)}
        if rt.thermal is not None:
            sc["thermal/T_K"] = rt.thermal.T
            sc["thermal/retention"] = rt.thermal.retention
        for F, v in (rt.normals() if normals is None else normals).items():
            sc[f"grip/normal_{F}_N"] = v
        base = data.mocap_pos[sim.base_mocap]
        for name, site, ey, off in self._tips:
            sc[name] = 1e3 * float(ey @ (data.site_xpos[site] - base - off))
        rec.log_mujoco(sim.model, data, scalars=sc)

    def phase_done(self):
        """End of a phase: a live stream gets what is buffered now."""
        if self.rec.live:
            self.rec.flush()

    def close(self):
        return self.rec.close()

    def abort(self):
        self.rec.abort()


# ---------------------------------------------------------------------------------------------- run
def _phase_state(rt: SceneRuntime, name: str, force_limited: bool) -> dict:
    """The state summary at the end of a phase."""
    sim = rt.sim
    st = {"name": name, "t_s": float(sim.data.time), "H_kA_m": sim.scales.field_to_kA_m(rt.H),
          "tip_y_mm": {F: 1e3 * float(sim.tip(F)[1]) for F in sim.fingers},
          "straightness": rt.straightness(), "normal_N": rt.normals(),
          "T_K": rt.thermal.T if rt.thermal else None,
          "retention": rt.thermal.retention if rt.thermal else sim.coupling.retention,
          "force_limited": force_limited}
    if sim.object_body >= 0:
        st["object_pos_m"] = sim.object_pos().tolist()
        st["held_by_fingers"] = _held(rt) if rt.reader is not None else False
    return st


def _final_grip(rt: SceneRuntime, rel_hold) -> tuple[float, bool]:
    """Mean finger normal force (N) at the end, and whether the object is held: both fingers touch it, it
    slipped at most SLIP_TOL_M relative to the base since its release, and the contacts carry ≥ 90 % of its weight."""
    sim, m, data = rt.sim, rt.sim.model, rt.sim.data
    fin = rt.reader.read(data)
    grip = float(np.mean([fc.normal_N for fc in fin.values()]))
    weight = float(m.body_subtreemass[sim.object_body] * np.linalg.norm(m.opt.gravity))
    support = float(sum(fc.force_on_object_N[2] for fc in fin.values()))
    rel = sim.object_pos() - data.mocap_pos[sim.base_mocap]
    slip = 0.0 if rel_hold is None else float(np.linalg.norm(rel - rel_hold))
    held = bool(all(fc.n_contacts > 0 for fc in fin.values()) and slip <= SLIP_TOL_M
                and (weight == 0 or support >= 0.9 * weight))
    return grip, held


def _held(rt: SceneRuntime) -> bool:
    """Both fingers touch the object and their contacts carry ≥ 90 % of its (current) weight."""
    sim, m = rt.sim, rt.sim.model
    fin = rt.reader.read(sim.data)
    w = float(m.body_mass[sim.object_body] * (1.0 - m.body_gravcomp[sim.object_body]) * np.linalg.norm(m.opt.gravity))
    support = float(sum(fc.force_on_object_N[2] for fc in fin.values()))
    return bool(all(fc.n_contacts > 0 for fc in fin.values()) and (w == 0 or support >= 0.9 * w))


class WeldRelease:
    """Releases the object's placement weld ("object_hold") at once, or softens it over ``release_s``.

    Softening: the weld's time constant τ (``eq_solref[:, 0]``) grows geometrically from its compiled value τ0
    to 1 s over ``release_s``, then the weld is switched off. The constraint's stiffness scales as 1/τ², so
    the force the weld carries (here: the vertical squeeze of the fingertips on the object) passes to the
    contacts over ``release_s`` instead of within one physics step, slowly enough for the fingers and the
    force guard to follow."""

    TAU_END_S = 1.0

    def __init__(self, model, data, eq: int, release_s: float | None, control_dt: float):
        self.model, self.data, self.eq = model, data, eq
        self.tau0 = float(model.eq_solref[eq, 0])
        self.n = 0 if not release_s else max(1, int(round(release_s / control_dt)))
        if self.n == 0:
            data.eq_active[eq] = 0

    def advance(self, i: int) -> None:
        """Before control step ``i`` (1-based) of the phase."""
        if self.n == 0 or i > self.n + 1:
            return
        if i > self.n:
            self.data.eq_active[self.eq] = 0
            self.model.eq_solref[self.eq, 0] = self.tau0      # as compiled, for a later reset
            return
        self.model.eq_solref[self.eq, 0] = self.tau0 * (self.TAU_END_S / self.tau0) ** (i / self.n)


def run_scene(path, rerun=None, surrogate=None, effects: dict | None = None, log=None) -> SceneResult:
    """Run a scene file (or a :class:`SceneSpec`). ``rerun``: .rrd output (default: the scene's
    ``replay.rerun``; ``False``: none). ``effects``: overrides, e.g. ``{"thermal": False}``."""
    import mujoco

    spec = path if isinstance(path, SceneSpec) else load_scene(path)
    if effects:
        from dataclasses import replace

        bad = set(effects) - set(EFFECTS)
        if bad:
            raise ParameterError(f"unknown effects {sorted(bad)}; allowed: {', '.join(EFFECTS)}")
        spec = replace(spec, effects=replace(spec.effects, **effects))
    say = log or (lambda *a: None)
    rt = SceneRuntime(spec, surrogate)
    sim, m, data = rt.sim, rt.sim.model, rt.sim.data
    out = spec.replay.rerun if rerun is None else (rerun or None)
    rec = _Recorder(out, spec.replay.every, rt) if out else None
    eq_obj = mujoco.mj_name2id(m, mujoco.mjtObj.mjOBJ_EQUALITY, "object_hold")
    table = mujoco.mj_name2id(m, mujoco.mjtObj.mjOBJ_GEOM, "table")
    phases, peak = [], 0.0
    rel_hold = None
    guard = ForceGuard(dt=sim.design.timestep)
    H_before = [0.0]     # the field before the current control step (kA/m)

    def on_force(F):     # after every physics step of a scene with a force limit
        H_new = guard.observe(F, sim.scales.field_to_kA_m(rt.H), H_before[0])
        if H_new is not None:
            rt.apply(H_kA_m=H_new)

    w0 = time.perf_counter()
    try:
        for ph in spec.phases:
            n = max(1, int(round(ph.duration_s / rt.dt)))
            n_ramp = max(1, int(round((ph.duration_s if ph.ramp_s is None else ph.ramp_s) / rt.dt)))
            H0 = sim.scales.field_to_kA_m(rt.H)
            Ht = H0 if ph.field_kA_m is None else ph.field_kA_m
            z_table = float(m.geom_pos[table, 2]) if table >= 0 else 0.0
            gc0 = float(m.body_gravcomp[sim.object_body]) if sim.object_body >= 0 else 0.0
            weld = WeldRelease(m, data, eq_obj, ph.release_s, rt.dt) if ph.release and eq_obj >= 0 else None
            guard.start_phase(sets_field=ph.field_kA_m is not None, limit_N=ph.force_limit_N)
            for i in range(1, n + 1):
                H_before[0] = sim.scales.field_to_kA_m(rt.H)
                H_next = H0 + (Ht - H0) * min(1.0, i / n_ramp)
                if not guard.took_over and (not rt.watch_force or guard.allows(H_next, H_before[0])):
                    rt.apply(H_kA_m=H_next, T_set_K=ph.T_set_K)
                else:
                    rt.apply(T_set_K=ph.T_set_K)
                if weld is not None:
                    weld.advance(i)
                if ph.release and sim.object_body >= 0:
                    m.body_gravcomp[sim.object_body] = gc0 * (1.0 - min(1.0, i / max(1, n // 2)))
                if ph.table_shift_m is not None and table >= 0:
                    u = i / n   # smoothstep: no velocity jumps
                    m.geom_pos[table, 2] = z_table + ph.table_shift_m * (u * u * (3.0 - 2.0 * u))
                rt.step(on_force if rt.watch_force else None)
                if not np.all(np.isfinite(data.qpos)):
                    raise SimulationError(f"scene {spec.name}: the simulation went unstable in phase {ph.name!r}")
                nn = None
                if rt.reader is not None:
                    nn = rt.normals()
                    mx = max(nn.values()) if nn else 0.0
                    peak = max(peak, mx)
                if rec is not None:
                    rec.log(rt, nn)
            phases.append(_phase_state(rt, ph.name, guard.took_over))
            if rec is not None:
                rec.phase_done()
            if ph.release and sim.object_body >= 0:
                rel_hold = sim.object_pos() - data.mocap_pos[sim.base_mocap]
            say(f"[{spec.name}] phase {ph.name} done at t = {data.time:.3f} s")
    except BaseException:
        if rec is not None:
            rec.abort()
        raise
    wall = time.perf_counter() - w0
    written = rec.close() if rec is not None else None
    written = None if written is None else str(written)
    grip, held = _final_grip(rt, rel_hold) if rt.reader is not None else (None, None)
    eff = {e: getattr(spec.effects, e) for e in EFFECTS}
    c = rt.counters()
    ran = [e for e in EFFECTS if eff[e]]
    return SceneResult(name=spec.name, path=spec.path, description=spec.description, effects=eff, effects_ran=ran,
                       counters=c, sim_time_s=float(data.time), wall_s=wall,
                       wall_per_sim_s=wall / max(float(data.time), 1e-12), setup_s=rt.setup_s, phases=phases,
                       grip_force_N=grip, peak_normal_N=peak if rt.reader is not None else None, held=held,
                       straightness=rt.straightness(), programming=rt.programming, rerun=written,
                       peak_step_N=rt.peak_step_N if rt.watch_force else None)
