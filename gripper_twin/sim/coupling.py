"""Surrogate → MuJoCo coupling: each finger's spring rest angles, stiffnesses and damping for the current field.

MuJoCo has no magnetic forces. The field acts through the FE surrogate of the programmed finger: for a field H
(dimensionless, along the world +x axis = the closing direction) every finger's chain gets

* rest angles ``model.qpos_spring``: the chain fitted to the FE centreline at H (:mod:`gripper_twin.sim.chain`),
  so that a free finger settles on the FE shape;
* joint stiffnesses ``model.jnt_stiffness``: k_SI = k̄·G_MAE·h²·width (k̄ per unit width, dimensionless), with k̄
  from one of three rules (``GripperDesign.stiffness``):

  - ``"tip-rotation"``: uniform k̄ = N / C_θθ, C = inv(FE tip stiffness). A hinge chain's rotation under a tip
    moment is Σ 1/k_j exactly, so the chain has the FE's tip-moment compliance; its force compliances C_xx, C_yy
    then follow from the chain geometry (reported by ``gripper-twin sim validate``).
  - ``"field-response"`` (default): the profile for which the springs' response to a field change equals the
    magnetic couple's: k̄_j = dτ_j/dH ÷ dq_j/dH, with dτ_j/dH = M̄r·(1 − h_N)·Σ_{m≥j} l_m cos φ_m (the generalised
    force of the paper's uniform body couple on the rigid segments) and dq_j/dH from the surrogate (central
    differences of the C¹ slice). Values outside [0.1, 10]·(N / C_θθ) are clipped and counted.
  - ``"hybrid"``: that profile, with the tip joint re-set so that Σ 1/k̄_j = C_θθ exactly.

  Why not the uniform rule: measured on the paper's finger (``gripper-twin sim validate``, N = 8), it gives
  C_yy errors of −9 … +28 % and a blocked force 14–115 % too high, because the FE finger's bending stiffness
  is not uniform (the soft MAE contributes through shear lag: much near the clamp, little near the free end).
  The field-response profile gives C_yy within −2.5 … −6.5 % and the blocked force within 9 % for N = 6 … 16,
  but its C_θθ depends on N (≈ −28 % + 3.7 %·N: the FE's field response contains a local rotation of the free
  end which the tip joint absorbs); at the default N = 8 it is within 5 %. ``"hybrid"`` makes C_θθ exact
  for any N, at the price of a blocked force that grows with N (+10 % at N = 8, +14 % at N = 10, small fields).

* damping ``model.dof_damping``: stiffness-proportional, d_j = β·k_j with β = 2ζ/ω₁, so the first bending mode
  has damping ratio ζ (``GripperDesign.damping_ratio``, default 1: critical). The paper gives no damping (the
  FE is static); critical damping of the mode that carries the grip is the fastest settling without overshoot,
  so a field step gives a clean quasi-static response in ~5/ω₁ (≈ 20 ms); the higher modes are then
  overdamped (ζ_n = ζ·ω_n/ω₁), which keeps the light tip segments from ringing against contacts. With the
  ``discrete`` integrator stiffness and damping are implicit, so the time step is not limited by them.
  ω₁ comes from the generalised eigenproblem (K, M(q)) with MuJoCo's mass matrix at the first field set after
  programming; for later fields it is scaled as √(mean k).

The model is rewritten only when the field changes (:meth:`SurrogateCoupling.set_field` returns at once for
an unchanged value). The surrogate slice is evaluated once per programmed state, on a fine field grid, into a
table of chain parameters (``evaluation="table"``, default; an update is then an interpolation), or at every
field change (``evaluation="direct"``). :attr:`n_updates` counts model rewrites and :attr:`n_evaluations` the
surrogate evaluations, so that a scene without field changes can be shown to cost nothing.

Field sign. A finger's own field is H_f = s_f·(H_world · y_f) with s_f the sign of its remanent magnetisation
along its own x axis (``<custom><numeric name="gripper_twin/F/magnetization_sign">``): +1 for A, −1 for B.
Both get H_f = H for a world field H along +x (see :mod:`gripper_twin.sim.mjcf`).
"""
from __future__ import annotations

import bisect
import math
import time

import numpy as np

from ..errors import ParameterError
from .chain import CentrelineFit, pin_rotational_compliance, stiffness_field_response
from .mjcf import FIELD_AXIS, FINGER_AXES, MAGNETIZATION_SIGN, Scene


class SurrogateCoupling:
    """Writes the surrogate's finger response into a MuJoCo model whenever the field changes."""

    FD_STEP = 2e-4   # dimensionless field step of the central difference dq/dH
    TABLE_REFINE = 20  # chain-parameter table points per surrogate field interval (evaluation="table")

    def __init__(self, model, scene: Scene, surrogate, H_program: float | None = None, retention: float | None = None,
                 evaluation: str = "table"):
        import mujoco

        if evaluation not in ("table", "direct"):
            raise ParameterError(f"evaluation = {evaluation!r}; allowed: 'table', 'direct'")
        self.evaluation = evaluation
        self.model = model
        self.scene = scene
        self.sur = surrogate
        d = scene.design
        fd = surrogate.table.spec.design
        self.layout = scene.layout
        self.fit = CentrelineFit(self.layout, surrogate.table.centreline_x)
        self.mode = d.stiffness
        self.zeta = d.damping_ratio
        self.k_scale = d.finger.G_MAE_Pa * d.finger.thickness_m ** 2 * d.finger.width_m   # N·m per (dimensionless k̄)
        self.couple_per_area = fd.mae.Mr * (1.0 - fd.h_N)
        self.fingers = tuple(d.fingers)
        self.jid, self.qadr, self.dadr, self.h_sign = {}, {}, {}, {}
        N = self.layout.N
        for F in self.fingers:
            ids = [mujoco.mj_name2id(model, mujoco.mjtObj.mjOBJ_JOINT, f"{F}_j{j + 1}") for j in range(N)]
            if min(ids) < 0:
                raise ParameterError(f"model has no joints {F}_j1..{F}_j{N}: not a gripper_twin scene with N = {N}")
            self.jid[F] = _as_slice(np.array(ids))
            self.qadr[F] = _as_slice(model.jnt_qposadr[ids])
            self.dadr[F] = _as_slice(model.jnt_dofadr[ids])
            nid = mujoco.mj_name2id(model, mujoco.mjtObj.mjOBJ_NUMERIC, f"gripper_twin/{F}/magnetization_sign")
            sgn = float(model.numeric_data[model.numeric_adr[nid]]) if nid >= 0 else MAGNETIZATION_SIGN[F]
            self.h_sign[F] = sgn * float(FINGER_AXES[F][:, 1] @ FIELD_AXIS)
        self._scratch = mujoco.MjData(model)
        self.n_updates = 0
        self.n_evaluations = 0
        self.n_clipped = 0
        self.update_time_s = 0.0
        self.H: float | None = None
        self.state: dict = {}
        self._omega_ref = None
        self.program(d.H_program if H_program is None else H_program, d.retention if retention is None else retention)

    # ------------------------------------------------------------------ programmed state
    def program(self, H_program: float, retention: float = 1.0):
        """Select the programmed state (surrogate slice); the next :meth:`set_field` updates the model.

        With ``evaluation="table"`` (default) the chain parameters are computed here, once, from the slice at
        ``TABLE_REFINE`` points per interval of the surrogate's field grid (one vectorised evaluation), and a
        field change then costs a linear interpolation of 2N numbers per finger (≈ 10 μs); the interpolation
        error is below 1e-6 rad (the parameters are smooth in H on a grid ≈ 5·10⁻⁴ apart). With
        ``evaluation="direct"`` every field change evaluates the surrogate slice (≈ 0.1–0.3 ms).
        """
        self.slice = self.sur.slice(H_program, retention)
        self.H_program, self.retention = float(H_program), float(retention)
        self._ev0 = self.slice.n_evaluations
        self.H = None
        self._omega_ref = None
        self.state = {}
        self._table = None
        if self.evaluation == "table":
            x = self.slice.x
            t = np.linspace(0.0, 1.0, self.TABLE_REFINE + 1)[:-1]
            Hg = np.concatenate([(x[:-1, None] + np.diff(x)[:, None] * t[None, :]).ravel(), x[-1:]])
            q, k = self._params_batch(Hg)
            self._table = (Hg, Hg.tolist(), q, k)
        self.n_evaluations = self.slice.n_evaluations - self._ev0

    @property
    def field_range(self) -> tuple[float, float]:
        return self.slice.lo, self.slice.hi

    # ------------------------------------------------------------------ per-field chain parameters
    def _params_batch(self, H: np.ndarray):
        """Rest angles (n, N) and dimensionless stiffness (n, N) at fields H (n,), one vectorised slice call."""
        sl = self.slice
        H = np.asarray(H, dtype=float)
        tip, cl, K = sl.tip(H), sl.centreline(H), sl.stiffness(H)
        q = self.fit.rest_angles(cl, tip)
        C_tt = np.linalg.inv(K)[:, 2, 2]
        k_u = (self.layout.N / C_tt)[:, None] * np.ones((1, self.layout.N))
        if self.mode == "tip-rotation":
            return q, k_u
        e = self.FD_STEP
        Ha, Hb = np.maximum(H - e, sl.lo), np.minimum(H + e, sl.hi)
        both = np.concatenate([Ha, Hb])
        qab = self.fit.rest_angles(sl.centreline(both), sl.tip(both))
        dq = (qab[H.size:] - qab[:H.size]) / (Hb - Ha)[:, None]
        k = np.empty_like(q)
        for i in range(H.size):
            k[i], nclip = stiffness_field_response(self.layout, np.cumsum(q[i]), dq[i], self.couple_per_area, k_u[i])
            self.n_clipped += nclip
            if self.mode == "hybrid":
                k[i] = pin_rotational_compliance(k[i], C_tt[i])
        return q, k

    def chain_parameters(self, H: float):
        """(rest angles q (N,), dimensionless stiffness k̄ (N,)) of one finger at its own field H."""
        if self._table is not None:
            Hg, Hl, Q, Kt = self._table
            if not Hg[0] <= H <= Hg[-1]:
                raise ParameterError(f"H = {H:.6g} is outside the surrogate's range [{Hg[0]:g}, {Hg[-1]:g}]")
            i = min(max(bisect.bisect_right(Hl, H) - 1, 0), len(Hl) - 2)
            t = (H - Hl[i]) / (Hl[i + 1] - Hl[i])
            return Q[i] + t * (Q[i + 1] - Q[i]), Kt[i] + t * (Kt[i + 1] - Kt[i])
        q, k = self._params_batch(np.array([H]))
        return q[0], k[0]

    def set_field(self, H: float, force: bool = False) -> bool:
        """Set the world field (dimensionless, along +x). Updates the model only if H changed; returns whether
        it did. Raises ParameterError outside the surrogate's field range."""
        H = float(H)
        if not force and self.H is not None and H == self.H:
            return False
        t0 = time.perf_counter()
        done = {}
        for F in self.fingers:
            Hf = self.h_sign[F] * H
            if Hf not in done:
                done[Hf] = self.chain_parameters(Hf)
            q, k = done[Hf]
            kSI = k * self.k_scale
            self.model.qpos_spring[self.qadr[F]] = q
            self.model.jnt_stiffness[self.jid[F]] = kSI
            self.state[F] = (Hf, q, kSI)
        beta = self._beta(done)
        for F in self.fingers:
            self.model.dof_damping[self.dadr[F]] = beta * self.state[F][2]
        self.H = H
        self.n_updates += 1
        self.n_evaluations = self.slice.n_evaluations - self._ev0
        self.update_time_s += time.perf_counter() - t0
        return True

    def _beta(self, done) -> float:
        """β = 2ζ/ω₁ (stiffness-proportional damping, damping ratio ζ of the first bending mode)."""
        kmean = sum(float(v[1].sum()) for v in done.values()) / (len(done) * self.layout.N) * self.k_scale
        if self._omega_ref is None:
            self._omega_ref = (self.first_mode_omega(), kmean)
        w0, k0 = self._omega_ref
        omega = w0 * math.sqrt(kmean / k0)
        self.omega1 = omega
        return 2.0 * self.zeta / omega

    def first_mode_omega(self) -> float:
        """ω₁ (rad/s) of finger 0's chain: smallest root of det(K − ω²M) with MuJoCo's M at the rest shape."""
        import mujoco
        from scipy.linalg import eigh

        F = self.fingers[0]
        Hf, q, kSI = self.state[F]
        d = self._scratch
        d.qpos[:] = self.model.qpos0
        for G in self.fingers:
            d.qpos[self.qadr[G]] = self.state[G][1]
        mujoco.mj_fwdPosition(self.model, d)
        M = np.zeros((self.model.nv, self.model.nv))
        mujoco.mj_fullM(self.model, d, M)
        idx = self.dadr[F]
        Mf = M[idx, idx] if isinstance(idx, slice) else M[np.ix_(idx, idx)]
        w2 = eigh(np.diag(kSI), Mf, eigvals_only=True, subset_by_index=[0, 0])[0]
        return float(np.sqrt(max(w2, 1e-30)))

    def stats(self) -> dict:
        return {"updates": self.n_updates, "surrogate_evaluations": self.n_evaluations, "evaluation": self.evaluation,
                "update_time_s": self.update_time_s, "clipped_stiffness_values": self.n_clipped,
                "stiffness_mode": self.mode}


def _as_slice(idx: np.ndarray):
    """A contiguous index array as a slice (basic indexing of the model arrays is several times faster)."""
    idx = np.asarray(idx)
    if idx.size and np.all(np.diff(idx) == 1):
        return slice(int(idx[0]), int(idx[-1]) + 1)
    return idx
