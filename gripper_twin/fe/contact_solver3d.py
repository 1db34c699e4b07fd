"""The 3-D finger with a rigid obstacle: :class:`ContactFinger3D` = the 2-D contact solver's load step on
:class:`~.finger3d.Finger3D`.

The augmented-Lagrangian loop, the residual callback, the clamp-overlap refusal, the step records and the
StepFailure / ConvergenceError that name the contact are :class:`~.contact_solver.ContactCantilever`'s (reused
through the class hierarchy: ContactFinger3D → ContactCantilever → Finger3D → Cantilever); only the contact
faces and the contact law are the 3-D ones of :mod:`.contact3d`. Default: the half model (symmetry plane at
mid-width): the obstacle must be symmetric about it (every :class:`~.obstacles3d.Prism`, a sphere at z = 0).
"""
from __future__ import annotations

import numpy as np

from .contact import ContactSettings
from .contact3d import ContactSurface3D, FaceContact3D
from .contact_solver import ContactCantilever
from .finger3d import Finger3D
from .params import Model


class ContactFinger3D(ContactCantilever, Finger3D):
    """Finger3D + one rigid obstacle touching its top (MAE) face and end face (``finger_kw``: Finger3D's options:
    element, half, side_uz, linear, pressure)."""

    def __init__(self, model: Model | None = None, obstacle=None, settings: ContactSettings | None = None,
                 **finger_kw):
        Finger3D.__init__(self, model, **finger_kw)
        self.contact_settings = settings or ContactSettings()
        G_cell = np.ones(self.mesh.t.shape[1])
        if self.g_niti.n_elements:  # the NiTi cells: martensite shear modulus (the softer phase)
            p = self.model.niti
            G_cell[self.g_niti.elements] = p.E_M / (2.0 * (1.0 + p.nu))
        cs = self.contact_settings
        surface = ContactSurface3D(self.basis, self.model.geometry.length, cs.faces, cs.points, G_cell,
                                   self.width_modelled, mirrored=self.half)
        self.contact = FaceContact3D(surface, None, cs)
        self.set_obstacle(obstacle)
        self._ctx = None
        self.contact_log: list[dict] = []

    def set_obstacle(self, obstacle):
        if obstacle is not None and self.half and not _symmetric_about_mid_width(obstacle):
            from ..errors import ParameterError

            raise ParameterError("the half model (symmetry plane at mid-width, z = 0) needs an object symmetric about "
                                 f"mid-width; {obstacle.describe() if hasattr(obstacle, 'describe') else obstacle!r} "
                                 "is not (place it at z = 0, or use half=False)")
        super().set_obstacle(obstacle)

    def record(self, state, stage, step, info, cuts):
        rec = super().record(state, stage, step, info, cuts)
        cp = getattr(state, "points", None)
        self.contact_log[-1]["patch_z"] = self.contact.patch_z(cp) if cp is not None and self.enabled else None
        return rec


def _symmetric_about_mid_width(obstacle) -> bool:
    cz = getattr(obstacle, "cz", 0.0)
    return abs(cz) < 1e-12
