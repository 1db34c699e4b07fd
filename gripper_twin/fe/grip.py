"""Blocked grip force, paper §4: program the finger, fix the contact patch, apply the field, integrate the reaction.

The paper: "the boundary of the gripped object of length l_c coincides with the boundary of the cantilever and
is located on the right edge (displacements in the contact area are fixed)". With l_c = h that is the end face
(``patch="tip"``, the default); ``patch="contact"`` fixes instead the top (MAE, inner) surface over the last
l_c of the finger. The force is per unit width in both models: plane strain (2-D) by construction, the 3-D
finger (``model.solver.dimension = 3``, :func:`~.finger3d.make_finger`) as its total force / width.
"""
from __future__ import annotations

import math
from dataclasses import dataclass

from ..errors import ParameterError, check_range
from ..units import PAPER_SCALES, Scales
from .params import Model
from .program import Program, Segment, paper_program


@dataclass
class GripForce:
    """Force of the finger on the object at the held patch. Dimensionless force per unit width f̄ = f / (G_MAE·h)."""

    fx: float
    fy: float
    H_program: float
    H_grip: float
    patch: str
    contact_length: float
    programmed_tip_uy: float

    @property
    def magnitude(self) -> float:
        return math.hypot(self.fx, self.fy)

    def per_width_N_per_m(self, scales: Scales = PAPER_SCALES) -> float:
        return scales.force_per_width_to_N_per_m(self.magnitude)

    def newtons(self, width_m: float, scales: Scales = PAPER_SCALES) -> float:
        return scales.force_to_N(self.magnitude, width_m)


def grip_force(model: Model | None = None, H_program: float = 0.1, H_grip: float = 0.1, contact_length: float = 1.0,
               patch: str = "tip", steps: int = 10) -> GripForce:
    """Program with the paper's protocol at ``H_program``, hold ``patch``, ramp the field to ``H_grip``.

    Returns the force the finger exerts on the object through the held patch (the grip force; f_y > 0 toward
    the MAE side, the side the finger closes to); the object pushes back with the opposite force.
    """
    if patch not in ("tip", "contact"):
        raise ParameterError(f"patch = {patch!r}; allowed: 'tip' (end face), 'contact' (top surface)")
    check_range("H_grip", H_grip, -10, 10)
    model = model or Model()
    if patch == "tip" and abs(contact_length - 1.0) > 1e-12:
        raise ParameterError(f"contact_length = {contact_length} with patch='tip': the end face has length h = 1")
    base = paper_program(H=H_program, steps=steps)
    prog = Program(base.segments + (Segment("grip", steps, H=H_grip, hold=(patch,), contact_length=contact_length),),
                   base.initial)
    from .finger3d import make_finger

    res = make_finger(model).run(prog)
    fx, fy = res.reactions["grip"]["held"]
    return GripForce(fx=-fx, fy=-fy, H_program=H_program, H_grip=H_grip, patch=patch, contact_length=contact_length,
                     programmed_tip_uy=res.stages["field_off"].tip_uy)
