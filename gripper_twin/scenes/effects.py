"""The optional effects of a scene, each of which costs nothing when the scene leaves it out.

* ``magnetic``: the field acts through the surrogate coupling (:mod:`gripper_twin.sim.coupling`, evaluated
  directly at every field change so the cost is counted); off: the field stays 0 and the surrogate is never
  evaluated after programming.
* ``thermal``: :class:`ThermalFinger`, a first-order lumped model of the finger temperature,
  dT/dt = (T_set − T)/τ, integrated exactly over each control step (piecewise-constant set point). The
  temperature gives the martensite fraction on the heating branch of the paper's eq. (1) (κ = 0),
  φ = ½(1 − cos πζ), ζ = (Af − T)/(Af − As), clipped to [0, 1]; the reverse transformation is irreversible
  within the scene (φ only decreases; cooling again does not re-form oriented martensite). φ gives the
  retention r through eq. (4), r = (e^{a0 φ} − 1)/(e^{a0} − 1) (the surrogate's retention axis), and the
  fingers are re-programmed (a new surrogate slice) whenever r has moved by ``dr`` or reached 0. Above Af,
  φ = 0, r = 0: straight austenite. Off: no thermal steps, the temperature and the retention stay constant.
* ``contact``: MuJoCo contacts; off: every geom gets contype = conaffinity = 0 (no contact pairs at all).
* ``gravity``: off: zero gravity in the model.
* ``large_deflection``: off: :class:`LinearFieldResponse`, the response linearised about zero field: the
  finger's centreline and tip are c(H) = c(0) + H·dc/dH|₀ and t(H) = t(0) + H·dt/dH|₀, with the slopes
  from the surrogate at H = 0 (central difference, step 1e-3), and the hinge chain's rest angles are fitted
  to that linear shape (the coupling's own centreline fit); stiffness and damping stay at their H = 0 values.
  A free finger's tip is therefore linear in H (to the chain fit's accuracy). The surrogate is evaluated
  only when this linearisation is set up (3 field values), never per field change.
"""
from __future__ import annotations

import math

import numpy as np

from ..surrogate.spec import phi_from_retention, retention_from_phi


def heating_phi(niti, T: float) -> float:
    """Martensite fraction on the heating branch of eq. (1) (κ = 0) at temperature T (K), from φ = 1."""
    if T <= niti.As:
        return 1.0
    if T >= niti.Af:
        return 0.0
    zeta = (niti.Af - T) / (niti.Af - niti.As)
    return 0.5 * (1.0 - math.cos(math.pi * zeta))


class ThermalFinger:
    """Lumped finger temperature and the retention it implies (both fingers share it)."""

    def __init__(self, niti, tau_s: float, T0_K: float, retention0: float, dr: float = 0.01):
        self.niti, self.tau, self.T = niti, float(tau_s), float(T0_K)
        self.phi = min(float(phi_from_retention(niti.a0, retention0)), heating_phi(niti, self.T))
        self.retention = float(retention_from_phi(niti.a0, self.phi))
        self.applied = float(retention0)     # retention the fingers are programmed with
        self.dr = dr
        self.steps = 0

    def step(self, dt: float, T_set: float | None) -> float:
        if T_set is not None:
            self.T = T_set + (self.T - T_set) * math.exp(-dt / self.tau)
        self.steps += 1
        self.phi = min(self.phi, heating_phi(self.niti, self.T))
        self.retention = float(retention_from_phi(self.niti.a0, self.phi))
        return self.retention

    def needs_reprogram(self) -> bool:
        r, a = self.retention, self.applied
        return abs(r - a) >= self.dr or (r == 0.0 and a != 0.0)


class LinearFieldResponse:
    """Small-deflection fingers: centreline and tip linear in H about H = 0 (slopes from the surrogate at
    H = 0), the chain fitted to that linearised shape; stiffness and damping frozen at their H = 0 values."""

    STEP = 1e-3

    def __init__(self, coupling):
        c = self.c = coupling
        e = self.STEP
        c.set_field(0.0, force=True)     # stiffness and damping at H = 0 (kept from now on)
        sl = c.slice
        Hs = np.array([0.0, e, -e])
        tip, cl = np.asarray(sl.tip(Hs)), np.asarray(sl.centreline(Hs))
        self.tip0, self.dtip = tip[0], (tip[1] - tip[2]) / (2 * e)
        self.cl0, self.dcl = cl[0], (cl[1] - cl[2]) / (2 * e)
        self.H = 0.0
        self.n_updates = 0

    def shape(self, Hf: float):
        """Linearised (dimensionless) centreline and tip (u_x, u_y, rotation) at the finger's own field Hf."""
        return self.cl0 + Hf * self.dcl, self.tip0 + Hf * self.dtip

    def set_field(self, H: float) -> bool:
        H = float(H)
        if H == self.H:
            return False
        c = self.c
        done = {}
        for F in c.fingers:
            Hf = c.h_sign[F] * H
            if Hf not in done:
                cl, tip = self.shape(Hf)
                done[Hf] = c.fit.rest_angles(cl[None], tip[None])[0]
            c.model.qpos_spring[c.qadr[F]] = done[Hf]
        self.H = H
        self.n_updates += 1
        return True
