"""MuJoCo's per-finger normal force against FE contact of the 3-D finger (issue 18, 3-D part).

The 2-D table of :mod:`.contact_validation` (same cases, placements, criteria and MuJoCo side) with the FE
reference on :class:`~gripper_twin.fe.contact_solver3d.ContactFinger3D` of the 3-D surrogate table's design
(half model, the table's mesh): the object is the 2-D placement's section extruded across the width
(:class:`~gripper_twin.fe.obstacles3d.Prism`, spanning it, as MuJoCo's object is longer than the finger is
wide), placed touching the programmed 3-D finger's contact faces anywhere across the width (their points
projected on the x–y plane). The FE force is the whole finger's: per unit width × the design's width.
Use: ``validate_contact3d(sur3d, design, cases, fields, FEContactReference3D(sur3d.table, ...))`` (as
``sim validate-contact`` on a 3-D table does: the rows of an FE refusal say so), or
``validate_contact(..., fe=FEContactReference3D(...))`` of the 2-D module directly.
"""
from __future__ import annotations

import time

import numpy as np

from ..fe.obstacles3d import Prism
from .contact_validation import FEContactReference


class _PlaneSurface:
    """The 3-D contact surface seen in the x–y plane (the placement functions of the 2-D module read it)."""

    def __init__(self, surface):
        self._s = surface
        self.s = surface.s

    def positions(self, u):
        return self._s.positions(u)[..., :2]


class _PlaneContact:
    def __init__(self, surface):
        self.surface = _PlaneSurface(surface)


class _PlaneView:
    """What :func:`.contact_validation.place_object` and the table read of the FE finger: its model and its
    contact surface in the x–y plane."""

    def __init__(self, finger):
        self.model = finger.model
        self.contact = _PlaneContact(finger.contact.surface)


class FEContactReference3D(FEContactReference):
    """The programmed 3-D FE finger of the (3-D) surrogate table's design, reused for every object."""

    def __init__(self, table, H_program: float, retention: float = 1.0, steps_per_field: int = 4):
        from ..fe.contact_solver3d import ContactFinger3D
        from ..fe.program import Program, Segment, paper_program
        from ..surrogate.spec import heating_temperature

        d = table.spec.design
        base = paper_program(H=H_program, steps=d.steps, field_steps=d.field_steps)
        segs = list(base.segments)
        if retention < 1.0:
            segs.append(Segment("heated", d.steps, Theta=heating_temperature(d.niti, retention)))
        self.finger = ContactFinger3D(d.model())
        t0 = time.perf_counter()
        self.programmed = self.finger.run(Program(tuple(segs), base.initial)).final_state
        self.program_s = time.perf_counter() - t0
        self.steps_per_field = steps_per_field
        self.c = _PlaneView(self.finger)

    def run(self, obstacle, fields):
        """The rows of :meth:`FEContactReference.run` for ``obstacle`` (a 2-D section) extruded across the width.
        A field the FE run is refused at (ConvergenceError, caught there) and the later ones get rows with no
        force (None) and the refusal in ``failure``; it is kept in ``last_refusal`` (None when every field
        converged)."""
        view, self.c = self.c, self.finger
        self.last_refusal = None
        try:
            rows = super().run(Prism(obstacle), fields)
        finally:
            self.c = view
        for r in rows:
            if r.force is not None:
                r.force = np.asarray(r.force[:2], float)
            if r.failure and self.last_refusal is None:   # the 2-D run keeps the rows a refusal leaves (force None)
                self.last_refusal = r.failure
        return rows


def validate_contact3d(sur, design, cases, fields_kA_m, fe: FEContactReference3D, log=None) -> list[dict]:
    """:func:`.contact_validation.validate_contact` case by case on the 3-D reference; the fields at and after an
    FE refusal (ConvergenceError: e.g. the tip sliding off a small cylinder) are rows with ``pass`` False whose
    note is the refusal's first 160 characters."""
    from .contact_validation import validate_contact

    rows = []
    for case in cases:
        got = validate_contact(sur, design, [case], fields_kA_m, fe=fe, log=log)
        if fe.last_refusal is not None:
            if log is not None:
                log(f"{case.label}: FE refused: {fe.last_refusal[:160]}")
            for r in got:
                if r["fe_N"] is None or not np.isfinite(r["fe_N"]):
                    r.update(error=None, ds_mm=None, fe_s_mm=None, direction_error_deg=None, fe_patch_mm=None)
                    r["pass"] = False
                    r["note"] = "FE refused: " + fe.last_refusal[:160]
        rows.extend(got)
    return rows
