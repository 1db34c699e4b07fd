"""Grip force on a rigid object by FE contact: program the finger, place the object, ramp the field, hold.

The finger is programmed without the object (the paper's protocol, :func:`~.program.paper_program`, or any
program), then the obstacle is placed (as given, or moved along y until its smallest gap to the finger's
contact faces is ``gap``), the field ramps to ``H_grip`` and is held. Per step: the normal and tangential
resultants of the finger on the object, the contact patch along the contact surface (arc length s from the
clamp along the top face, then down the end face: s ∈ [l, l + h] on the end face) and the pressure along it.

By symmetry, one finger against the object's mirror plane (a rectangle whose lower face is that plane)
models a two-finger grasp: the force is then the grip force per finger. Plane strain: forces per unit width,
in N for a stated width.
"""
from __future__ import annotations

import math
import time
from dataclasses import dataclass, field, replace

import numpy as np

from ..errors import check_range
from ..units import PAPER_SCALES, Scales
from .contact import ContactSettings
from .contact_solver import ContactCantilever
from .params import Model
from .placement import place_at_gap  # (also re-exported: bench.contact imports it from here)
from .program import Program, Segment, paper_program


@dataclass
class ContactGripStep:
    """One recorded step of the grip (SI: N for the stated width, mm, kA/m; pressure in kPa = nominal)."""

    stage: str
    step: int
    H_kA_m: float
    force_N: float            # normal resultant of the finger on the object
    tangential_N: float       # tangential (friction) resultant
    force_vector_N: tuple[float, float]  # total force (normal + tangential) in the finger frame
    patch_mm: tuple[float, float] | None
    max_penetration_mm: float
    active_points: int
    sticking_points: int
    uzawa: int
    newton_iterations: int
    cuts: int
    active_changes: int
    pressure_s_mm: list = field(default_factory=list, repr=False)
    pressure_kPa: list = field(default_factory=list, repr=False)
    jumps: list = field(default_factory=list)  # contact jumps accepted in this step (snaps of the path; H dimensionless)

    def to_dict(self) -> dict:
        d = dict(self.__dict__)
        d["patch_mm"] = None if self.patch_mm is None else list(self.patch_mm)
        d["force_vector_N"] = list(self.force_vector_N)
        return d


@dataclass
class ContactGrip:
    """Result of :func:`contact_grip`: final-step values and the per-step history (grip stages only)."""

    force_N: float
    tangential_N: float
    patch_mm: tuple[float, float] | None
    width_mm: float
    obstacle: str
    settings: ContactSettings
    history: list[ContactGripStep]
    programmed_tip_uy_mm: float
    wall_s: float
    newton_iterations: int
    cuts: int
    force_per_width: tuple[float, float] = (0.0, 0.0)  # dimensionless normal, tangential (G_MAE·h)

    def to_dict(self) -> dict:
        return {"units": "N (for width_mm), mm, kA/m, kPa (nominal: per reference area)",
                "force_N": self.force_N, "tangential_N": self.tangential_N,
                "patch_mm": None if self.patch_mm is None else list(self.patch_mm),
                "width_mm": self.width_mm, "obstacle": self.obstacle,
                "contact": {"penalty": self.settings.penalty, "tol_h": self.settings.tol, "mu": self.settings.mu,
                            "faces": list(self.settings.faces)},
                "programmed_tip_uy_mm": self.programmed_tip_uy_mm, "wall_s": self.wall_s,
                "newton_iterations": self.newton_iterations, "cuts": self.cuts,
                "history": [h.to_dict() for h in self.history]}


def grip_from_programmed(c, programmed, obstacle, gap, H_grip, grip_steps, hold_steps, extra, scales, width_m):
    """The grip run of :func:`contact_grip` (2-D) and :func:`~.grip_contact3d.contact_grip3d` on the contact finger
    ``c`` from its ``programmed`` state: build ``obstacle`` (a shape, or a function (finger, programmed u) → shape),
    move it to ``gap`` (h) if given, ramp to ``H_grip``, hold, run ``extra``.
    Returns (obstacle, run result, SI history, last contact-log entry)."""
    if callable(obstacle) and not hasattr(obstacle, "gap"):  # built from the programmed finger
        obstacle = obstacle(c, programmed.u)
    if gap is not None:
        check_range("gap", gap, -0.5, 1e4)
        obstacle = place_at_gap(c, obstacle, programmed.u, gap, scales=scales)
    c.set_obstacle(obstacle)
    c.contact_log.clear()
    segs = [Segment("grip", grip_steps, H=H_grip)]
    if hold_steps:
        segs.append(Segment("hold", hold_steps))
    segs.extend(extra)
    res = c.run(Program(tuple(segs), programmed.load), state=c.with_history(programmed))
    hist = [_si_step(e, scales, width_m) for e in c.contact_log]
    return obstacle, res, hist, c.contact_log[-1]


def contact_grip(model: Model | None, obstacle, H_grip: float = 0.1, H_program: float = 0.1, steps: int = 10,
                 grip_steps: int = 10, hold_steps: int = 0, settings: ContactSettings | None = None,
                 gap: float | None = None, program: Program | None = None, width_m: float = 0.01,
                 scales: Scales = PAPER_SCALES, extra: tuple[Segment, ...] = ()) -> ContactGrip:
    """Program the finger (``program``, default the paper's at ``H_program`` with ``steps``), place
    ``obstacle`` (if ``gap`` is given: moved along y to that smallest gap, h), ramp the field to ``H_grip`` in
    ``grip_steps``, hold ``hold_steps``, then run the ``extra`` segments (e.g. a field reversal).
    ``obstacle``: an :mod:`.obstacles` shape, or a function (cantilever, programmed u) → shape
    (e.g. :func:`end_face_box`).

    Returns a :class:`ContactGrip`; force_N is the normal resultant on the object per finger for a finger
    of width ``width_m`` (plane strain). Raises ConvergenceError naming the contact when a step fails.
    """
    check_range("H_grip", H_grip, -10, 10)
    check_range("width", width_m, 0.0, 10.0, lo_open=True, unit="m")
    model = model or Model()
    settings = settings or ContactSettings()
    t0 = time.perf_counter()
    c = ContactCantilever(model, None, settings)
    prog = program or paper_program(H=H_program, steps=steps)
    res0 = c.run(prog)
    programmed = res0.final_state
    obstacle, res, hist, last = grip_from_programmed(c, programmed, obstacle, gap, H_grip, grip_steps, hold_steps,
                                                     extra, scales, width_m)
    fn, ft = (float(np.linalg.norm(last["force_normal"])), float(np.linalg.norm(last["force_tangential"])))
    wall = time.perf_counter() - t0
    return ContactGrip(force_N=scales.force_to_N(fn, width_m), tangential_N=scales.force_to_N(ft, width_m),
                       patch_mm=hist[-1].patch_mm, width_mm=width_m * 1e3,
                       obstacle=obstacle.describe(scales) if hasattr(obstacle, "describe") else repr(obstacle),
                       settings=settings, history=hist,
                       programmed_tip_uy_mm=scales.length_to_mm(res0.history[-1].tip_uy), wall_s=wall,
                       newton_iterations=res0.newton_iterations + res.newton_iterations, cuts=res0.cuts + res.cuts,
                       force_per_width=(fn, ft))


def _si_step(e: dict, scales: Scales, width_m: float) -> ContactGripStep:
    fn, ft = np.asarray(e["force_normal"]), np.asarray(e["force_tangential"])
    tot = fn + ft
    patch = None if e["patch"] is None else tuple(scales.length_to_mm(v) for v in e["patch"])
    s_mm, p_kPa = [], []
    if e["profile"] is not None:
        s, p = e["profile"]
        on = p > 0.0
        s_mm = [scales.length_to_mm(float(v)) for v in s[on]]
        p_kPa = [float(v) * scales.G_MAE_Pa / 1e3 for v in p[on]]
    return ContactGripStep(stage=e["stage"], step=e["step"], H_kA_m=scales.field_to_kA_m(e["H"]),
                           force_N=scales.force_to_N(float(np.linalg.norm(fn)), width_m),
                           tangential_N=scales.force_to_N(float(np.linalg.norm(ft)), width_m),
                           force_vector_N=tuple(scales.force_to_N(float(v), width_m) for v in tot),
                           patch_mm=patch, max_penetration_mm=scales.length_to_mm(e["penetration"]),
                           active_points=e["active_points"], sticking_points=e["sticking_points"],
                           uzawa=e["uzawa"], newton_iterations=e["newton_iterations"], cuts=e["cuts"],
                           active_changes=e["active_changes"], pressure_s_mm=s_mm, pressure_kPa=p_kPa,
                           jumps=list(e.get("jumps", ())))


def end_face_box(c: ContactCantilever, u: np.ndarray, depth: float = 5.0, along: float = 5.0):
    """A rectangle whose face lies on the end face of the finger at displacement ``u`` (the chord from the
    bottom to the top corner), extending ``depth`` beyond it: the object of the paper's §4 held patch."""
    from .obstacles import Rectangle

    P = c.tip_probe
    ux, uy = P @ u[0::2], P @ u[1::2]
    L = c.model.geometry.length
    bot = np.array([L + ux[1], uy[1]])
    top = np.array([L + ux[2], 1.0 + uy[2]])
    e = (top - bot) / np.linalg.norm(top - bot)      # along the face
    nrm = np.array([e[1], -e[0]])                     # out of the finger
    mid = 0.5 * (bot + top)
    centre = mid + depth * nrm
    angle = math.atan2(nrm[1], nrm[0])                # the rectangle's own x along the face normal
    box = Rectangle(cx=float(centre[0]), cy=float(centre[1]), a=depth, b=along, angle=angle)
    # the deformed end face is not straight: move the box out until no face point penetrates it
    g_min = float(box.gap(c.contact.surface.positions(u))[0].min())
    return replace(box, cx=box.cx - g_min * nrm[0], cy=box.cy - g_min * nrm[1])
