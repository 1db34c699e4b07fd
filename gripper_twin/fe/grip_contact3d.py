"""Grip force on a rigid object by FE contact, 3-D finger: program, place the object, ramp the field, hold.

The 2-D program of :mod:`.grip_contact` on :class:`~.contact_solver3d.ContactFinger3D`: the finger is programmed
without the object, the obstacle (:mod:`.obstacles3d`) is placed (as given, or moved along y to a smallest gap),
the field ramps to ``H_grip`` and is held. Forces are the whole finger's (per unit width × the model's width
``geometry.width``, no assumed width): N per finger; by symmetry one finger against the object's mirror plane
models a two-finger grasp.
"""
from __future__ import annotations

import time
from dataclasses import dataclass

import numpy as np

from ..errors import check_range
from ..units import PAPER_SCALES, Scales
from .contact import ContactSettings
from .contact_solver3d import ContactFinger3D
from .grip_contact import ContactGrip, grip_from_programmed
from .obstacles import Rectangle
from .obstacles3d import Prism
from .params import Model
from .program import Program, Segment, paper_program


@dataclass
class ContactGrip3D(ContactGrip):
    """:class:`~.grip_contact.ContactGrip` of the 3-D finger (force_N: the whole finger's width) with the patch's
    extent across the width (z from mid-width, mm; half model: 0 … w/2)."""

    patch_z_mm: tuple[float, float] | None = None
    dofs: int = 0

    def to_dict(self) -> dict:
        d = super().to_dict()
        d["units"] = "N (whole finger of width_mm), mm, kA/m, kPa (nominal: per reference area)"
        d.update(dimension=3, dofs=self.dofs, patch_z_mm=None if self.patch_z_mm is None else list(self.patch_z_mm))
        return d


def end_face_box3d(c: ContactFinger3D, u: np.ndarray, depth: float = 5.0, along: float = 5.0) -> Prism:
    """A box spanning the width whose face lies on the end face of the finger at displacement ``u`` (the chord
    from the bottom to the top corner of the mid-width line), moved out until no face point penetrates it: the
    object of the paper's §4 held end face."""
    import math

    P = c.tip_probe
    ux, uy = P @ u[0::3], P @ u[1::3]
    L = c.model.geometry.length
    bot = np.array([L + ux[1], uy[1]])
    top = np.array([L + ux[2], 1.0 + uy[2]])
    e = (top - bot) / np.linalg.norm(top - bot)
    nrm = np.array([e[1], -e[0]])
    centre = 0.5 * (bot + top) + depth * nrm
    box = Prism(Rectangle(cx=float(centre[0]), cy=float(centre[1]), a=depth, b=along,
                          angle=math.atan2(nrm[1], nrm[0])))
    g_min = float(box.gap(c.contact.surface.positions(u))[0].min())
    return box.moved(-g_min * nrm[0], -g_min * nrm[1])


def contact_grip3d(model: Model, obstacle, H_grip: float = 0.1, H_program: float = 0.1, steps: int = 10,
                   grip_steps: int = 10, hold_steps: int = 0, settings: ContactSettings | None = None,
                   gap: float | None = None, program: Program | None = None, scales: Scales = PAPER_SCALES,
                   extra: tuple[Segment, ...] = (), finger: ContactFinger3D | None = None,
                   **finger_kw) -> ContactGrip3D:
    """:func:`~.grip_contact.contact_grip` for the 3-D finger (``model.geometry.width`` required; ``finger_kw``:
    Finger3D's options, or a ready ``finger``). ``obstacle``: a :mod:`.obstacles3d` shape or a function
    (finger, programmed u) → shape (e.g. :func:`end_face_box3d`). force_N: the whole finger's normal resultant
    on the object (N). Raises ConvergenceError naming the contact when a step fails."""
    check_range("H_grip", H_grip, -10, 10)
    t0 = time.perf_counter()
    c = finger or ContactFinger3D(model, None, settings or ContactSettings(), **finger_kw)
    settings = c.contact_settings
    width_m = scales.h_m * c.model.geometry.width
    c.set_obstacle(None)
    prog = program or paper_program(H=H_program, steps=steps)
    res0 = c.run(prog)
    programmed = res0.final_state
    obstacle, res, hist, last = grip_from_programmed(c, programmed, obstacle, gap, H_grip, grip_steps, hold_steps,
                                                     extra, scales, width_m)
    fn, ft = float(np.linalg.norm(last["force_normal"])), float(np.linalg.norm(last["force_tangential"]))
    pz = last.get("patch_z")
    return ContactGrip3D(force_N=scales.force_to_N(fn, width_m), tangential_N=scales.force_to_N(ft, width_m),
                         patch_mm=hist[-1].patch_mm, width_mm=width_m * 1e3, obstacle=obstacle.describe(scales),
                         settings=settings, history=hist,
                         programmed_tip_uy_mm=scales.length_to_mm(res0.history[-1].tip_uy),
                         wall_s=time.perf_counter() - t0,
                         newton_iterations=res0.newton_iterations + res.newton_iterations, cuts=res0.cuts + res.cuts,
                         force_per_width=(fn, ft),
                         patch_z_mm=None if pz is None else tuple(scales.length_to_mm(v) for v in pz), dofs=int(c.ndof))
