"""Surrogate → MuJoCo coupling: each finger's spring rest angles, stiffnesses and damping for the current field.

MuJoCo has no magnetic forces. The field acts through the FE surrogate of the programmed finger: for a field H
(dimensionless, along the world +x axis = the closing direction) every finger's chain gets

* rest angles ``model.qpos_spring``: the chain fitted to the FE centreline at H (:mod:`gripper_twin.sim.chain`),
  so that a free finger settles on the FE shape;
* joint stiffnesses ``model.jnt_stiffness``: k_SI = k̄·G_MAE·h²·width (k̄ per unit width, dimensionless, from a
  2-D table; from a 3-D table k̄ is the whole finger's at the table's width, k_SI = k̄·G_MAE·h³), with k̄
  from one of five rules (``GripperDesign.stiffness``):

  - ``"calibrated"`` (default, :func:`~gripper_twin.sim.chain.stiffness_calibrated`):
    k̄_j(H) = M̄r(1 − h_N)·(α·d0_j + β)/s_j, with s_j = (q_j(H) − q_j(0))/H the secant slope of the rest angles
    from the programmed, field-off pose q(0) (dq_j/dH at H ≈ 0) and d0_j the axial lever arm from hinge j to the
    tip site at that pose. Physics: with the tip held at the programmed pose, a field H then loads the springs
    with k_j·(q_j(H) − q_j(0)) = H·M̄r(1 − h_N)·(α·d0_j + β), the generalised force of an end force
    α·M̄r(1 − h_N)·H plus an end moment β·M̄r(1 − h_N)·H. For α = 1, β = (½ − y_a)·sin φ_N(0) that is the
    paper's uniform body couple on the rigid segments (its joint torques are Σ_{m≥j} l_m cos φ_m·M̄r(1 − h_N)·H
    = (d0_j + (½ − y_a) sin φ_N)·M̄r(1 − h_N)·H), so a held finger is not deformed internally and its reaction
    is that end load, for any (α, β). The two factors are solved per field (bracketed Newton in β/α, α in closed
    form) so that the chain's analytic tip compliance at the field's rest shape (``chain.compliance``) has the
    FE's C_yy and C_θθ (C = inv(K_FE)) exactly. Rows where that fails (a rest angle not moving with the field's
    sign, a target out of reach, k̄ outside [0.1, 10]·N/C_θθ) fall back to ``"field-response"``, with a
    ``RuntimeWarning`` and the count in :attr:`n_calibration_failed`.
  - ``"field-response"`` (the default until the C_yy miss below): the profile for which the springs' response
    to a field change equals the magnetic couple's: k̄_j = dτ_j/dH ÷ dq_j/dH, with dτ_j/dH = M̄r·(1 − h_N)·
    Σ_{m≥j} l_m cos φ_m (the generalised force of the paper's uniform body couple on the rigid segments) and
    dq_j/dH from the surrogate (central differences of the C¹ slice). Values outside [0.1, 10]·(N / C_θθ) are
    clipped and counted.
  - ``"tip-rotation"``: uniform k̄ = N / C_θθ. A hinge chain's rotation under a tip moment is Σ 1/k_j exactly,
    so the chain has the FE's tip-moment compliance; C_xx, C_yy then follow from the chain geometry.

  Measured (``gripper-twin sim validate [--stiffness R] [--segments N]``, paper finger, dt = 1 ms, fields
  −178 … +178 kA/m; blocked force 22 … 178 kA/m; targets 2 % / 5 % / 10 %):

  ==============  ==  ============  =============  ==============  =================
  rule            N   C_yy          C_θθ           blocked force   blocked direction
  ==============  ==  ============  =============  ==============  =================
  calibrated      6   ≤ 0.01 %      ≤ 0.01 %       −1.3 … +5.5 %   +2.7 … +3.5°
  calibrated      8   ≤ 0.01 %      ≤ 0.01 %       −2.3 … +3.4 %   +2.7 … +3.5°
  calibrated      12  ≤ 0.01 %      ≤ 0.01 %       −4.0 … +0.8 %   +2.7 … +3.5°
  field-response  6   −6.5 … −3.3   −12.7 … −2.9   −6.0 … +8.5 %   −26.4 … +3.0°
  field-response  8   −5.8 … −2.8   −4.8 … +4.5    −5.6 … +8.4 %   −29.0 … +2.9°
  field-response  12  −5.1 … −2.5   +10.7 … +19.5  −4.8 … +8.4 %   −31.5 … +2.8°
  (calib.-exp)   6   ≤ 0.01 %      ≤ 0.01 %       −11.3 … +11.0   −38.3 … +8.2°
  (calib.-exp)   8   ≤ 0.01 %      ≤ 0.01 %       −10.4 … +5.7    −61.5 … −24.2°
  (calib.-exp)   12  ≤ 0.01 %      ≤ 0.01 %       +26.5 … +62.2   −84.8 … −72.8°
  ==============  ==  ============  =============  ==============  =================

  (free tip: 0.67 / 0.96 / 0.45 % of L at N = 8 / 6 / 12 for every rule: the settled free shape is the rest
  shape.) Why the end-load form and not a correction of the field-response profile: in a hinge chain the held
  (blocked) reaction is W = C(q0)⁻¹·J0·(q(H) − q(0)) with a nearly singular C (the chain is almost rigid along
  its chord), so any change of k̄ that is not of the end-load form deforms the held finger internally and turns
  its reaction; a profile × exp(a + b·s_j/L) fitted to C_yy and C_θθ (the removed rule "calibrated-exp") got
  the compliance exactly and the blocked force up to 10–62 % off and turned by up to 38–85°.
  Within the end-load form the blocked force is α·M̄r(1 − h_N)·H, a prediction: α = 0.896 … 0.953 for H in
  (0, 0.2] at N = 8, while the FE's held reaction is 0.914 … 0.916 of the rigid-section couple M̄r(1 − h_N)·H at
  every field; its direction stays within 3.5° of the FE's. (For H < 0, α = 0.95 … 1.15; the validation has no
  FE blocked force there.) Not calibrated, and reported by the validation: C_xx
  (−1.4 … +2.3 %), C_xy (−3.9 … −1.0 % of √(C_xx C_yy)) and C_yθ (+5.8 … +29.7 %, where the FE's own compliance
  is asymmetric by up to 19 %). The uniform rule gives C_yy errors of −9 … +28 % and a blocked force 14–115 %
  too high: the FE finger's bending stiffness is not uniform (the soft MAE contributes through shear lag).
  Cost: the rule is evaluated once per programmed state into the field table (801 fields, one vectorised
  bracketed Newton solve; programming ≈ 4 ms and 2409 surrogate evaluations, against ≈ 24 ms and 5607 for
  ``"field-response"``, whose per-field loop and finite differences are now only computed where needed); a
  field change is the same interpolation as before (``gripper-twin sim bench``, adjacent runs on the shared
  machine: 10.8 vs 11.3 μs per update, 11.2 vs 11.3 μs per physics step for calibrated vs field-response).
  With ``evaluation="direct"`` (the scenes) a field change costs ≈ 0.3 ms with either rule.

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
import warnings

import numpy as np

from ..errors import ParameterError
from .chain import (CentrelineFit, fitted_lengths, stiffness_calibrated,
                    stiffness_field_response, tip_jacobian_batch)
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
        # k̄ is in the table's basis: per unit width (2-D table, W = w/h) or the whole finger (3-D table at its own
        # width, W = 1; another finger width is refused). N·m per (dimensionless k̄): G_MAE·h³·W
        h = d.finger.thickness_m
        W = fd.width_factor(d.finger.width_m, h, "MuJoCo finger width_m")
        self.k_scale = d.finger.G_MAE_Pa * h ** 3 * W
        # the magnetic couple per unit length in the same basis as k̄ (per width, or times w/h for a 3-D table)
        self.couple_per_area = fd.mae.Mr * (1.0 - fd.h_N) * (fd.width if fd.stiffness_basis == "total" else 1.0)
        self.fingers = tuple(d.fingers)
        self.jid, self.qadr, self.dadr, self.h_sign = {}, {}, {}, {}
        N = self.layout.N
        self._length_slots = _length_slots(model, self.fingers, N, d.finger.thickness_m, scene.layout)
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
        self.n_calibration_failed = 0
        self.calibration = None
        self._q0 = None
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
        self._set_lengths()
        self._ev0 = self.slice.n_evaluations
        self.H = None
        self._omega_ref = None
        self.state = {}
        self._table = None
        self._q0 = None
        if self.evaluation == "table":
            x = self.slice.x
            t = np.linspace(0.0, 1.0, self.TABLE_REFINE + 1)[:-1]
            Hg = np.concatenate([(x[:-1, None] + np.diff(x)[:, None] * t[None, :]).ravel(), x[-1:]])
            q, k = self._params_batch(Hg)
            self._table = (Hg, Hg.tolist(), q, k)
            # rows [q, k_SI] and Σk per table field, for set_field's interpolation (one lerp per update)
            self._rows = np.concatenate([q, k * self.k_scale], axis=1)
            self._ksum = k.sum(axis=1).tolist()
        self.n_evaluations = self.slice.n_evaluations - self._ev0

    def _set_lengths(self):
        """Segments as long as this programmed state's FE axis chords (:func:`~.chain.fitted_lengths`; the
        nominal ones for a straight, unprogrammed finger): the chain layout, its fit and the model's segment
        offsets (``body_pos``) and the last segment's pad, end-face box and tip sites (``geom_pos``, ``site_pos``).
        The boxes keep the lengths the scene was built with (they differ by < 1.3 %: 0.08 mm)."""
        sl = self.slice
        lay = fitted_lengths(self.scene.layout, self.sur.table.centreline_x, sl.centreline(0.0, clamp=True),
                             sl.tip(0.0, clamp=True))
        self.layout = lay
        self.fit = CentrelineFit(lay, self.sur.table.centreline_x)
        h = self.scene.design.finger.thickness_m
        lens = lay.seg_len * h
        m = self.model
        for bodies, geoms, sites in self._length_slots.values():
            for j, b in enumerate(bodies):           # seg2..segN: offset along the previous segment
                m.body_pos[b, 0] = lens[j]
            for g, dx in geoms:                      # at the end of the last segment (dx from its end)
                m.geom_pos[g, 0] = lens[-1] + dx
            for sid, dx in sites:
                m.site_pos[sid, 0] = lens[-1] + dx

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
        C = np.linalg.inv(K)
        C_tt = C[:, 2, 2]
        k_u = (self.layout.N / C_tt)[:, None] * np.ones((1, self.layout.N))
        if self.mode == "tip-rotation":
            return q, k_u
        e = self.FD_STEP
        if self.mode != "calibrated":
            return q, self._field_response(H, q, C_tt, k_u, np.ones(H.size, dtype=bool))
        # "calibrated": the secant slope from the programmed pose (dq/dH near H = 0)
        q0, d0 = self._programmed_pose()
        small = np.abs(H) < e
        with np.errstate(divide="ignore", invalid="ignore"):
            slope = (q - q0) / np.where(small, 1.0, H)[:, None]
        if small.any():
            slope[small] = self._dq_dH(H[small])
        f = tip_jacobian_batch(self.layout, q)[:, 1, :] ** 2
        k, ok, alpha, beta = stiffness_calibrated(d0, slope, self.couple_per_area, f, C[:, 1, 1], C_tt, k_u)
        if not ok.all():
            self._count_failures(H, ok, "no (α, β) of the end-load-compatible profile")
            k[~ok] = self._field_response(H, q, C_tt, k_u, ~ok)[~ok]
        self.calibration = {"H": H, "alpha": alpha, "beta": beta, "ok": ok}
        return q, k

    def _dq_dH(self, H: np.ndarray) -> np.ndarray:
        """(n, N) central differences of the rest angles (step FD_STEP, one-sided at the slice's ends)."""
        sl, e = self.slice, self.FD_STEP
        Ha, Hb = np.maximum(H - e, sl.lo), np.minimum(H + e, sl.hi)
        both = np.concatenate([Ha, Hb])
        qab = self.fit.rest_angles(sl.centreline(both), sl.tip(both))
        return (qab[H.size:] - qab[:H.size]) / (Hb - Ha)[:, None]

    def _field_response(self, H, q, C_tt, k_u, rows) -> np.ndarray:
        """The "field-response" profile on ``rows`` (bool mask); other rows NaN."""
        k = np.full_like(q, np.nan)
        idx = np.flatnonzero(rows)
        dq = self._dq_dH(H[idx])
        for m, i in enumerate(idx):
            k[i], nclip = stiffness_field_response(self.layout, np.cumsum(q[i]), dq[m], self.couple_per_area, k_u[i])
            self.n_clipped += nclip
        return k

    def _programmed_pose(self):
        """Rest angles q(0) of the programmed, field-off finger and its lever arms d0 (row y of the tip Jacobian)."""
        if self._q0 is None:
            sl = self.slice
            H0 = np.array([min(max(0.0, sl.lo), sl.hi)])
            q0 = self.fit.rest_angles(sl.centreline(H0), sl.tip(H0))[0]
            self._q0 = (q0, tip_jacobian_batch(self.layout, q0)[1])
        return self._q0

    def _count_failures(self, H, ok, what: str):
        nbad = int(H.size - ok.sum())
        if nbad:
            self.n_calibration_failed += nbad
            bad = H[~ok]
            warnings.warn(f"stiffness {self.mode!r}: {what} matches the FE's C_yy and C_θθ at {nbad} of {H.size} "
                          f"fields (H in [{bad.min():.4g}, {bad.max():.4g}]); the uncorrected field-response profile "
                          "is used there", RuntimeWarning, stacklevel=4)

    def chain_parameters(self, H: float):
        """(rest angles q (N,), dimensionless stiffness k̄ (N,)) of one finger at its own field H."""
        if self._table is not None:
            _, _, Q, Kt = self._table
            i, t = self._table_cell(H)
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
        m = self.model
        qs, ks, dd = m.qpos_spring, m.jnt_stiffness, m.dof_damping
        if self._table is not None:
            self._set_from_table(H, qs, ks, dd)
        else:
            done = {}
            for F in self.fingers:
                Hf = self.h_sign[F] * H
                if Hf not in done:
                    done[Hf] = self.chain_parameters(Hf)
                q, k = done[Hf]
                kSI = k * self.k_scale
                qs[self.qadr[F]] = q
                ks[self.jid[F]] = kSI
                self.state[F] = (Hf, q, kSI)
            beta = self._beta(done)
            for F in self.fingers:
                dd[self.dadr[F]] = beta * self.state[F][2]
        self.H = H
        self.n_updates += 1
        self.n_evaluations = self.slice.n_evaluations - self._ev0
        self.update_time_s += time.perf_counter() - t0
        return True

    def _table_cell(self, H: float) -> tuple[int, float]:
        """(interval i, fraction t) of field H in the chain-parameter table; ParameterError outside it."""
        Hg, Hl, _, _ = self._table
        if not Hg[0] <= H <= Hg[-1]:
            raise ParameterError(f"H = {H:.6g} is outside the surrogate's range [{Hg[0]:g}, {Hg[-1]:g}]")
        i = min(max(bisect.bisect_right(Hl, H) - 1, 0), len(Hl) - 2)
        return i, (H - Hl[i]) / (Hl[i + 1] - Hl[i])

    def _set_from_table(self, H: float, qs, ks, dd) -> None:
        """set_field's table path: one interpolated row [q, k_SI] per distinct finger field (the same result as
        chain_parameters + _beta; the row layout saves the per-array work, measured 27 → 12 μs in the env)."""
        N = self.layout.N
        rows, ksum = self._rows, self._ksum
        done = {}
        for F in self.fingers:
            Hf = self.h_sign[F] * H
            if Hf not in done:
                i, t = self._table_cell(Hf)
                r0 = rows[i]
                done[Hf] = (r0 + t * (rows[i + 1] - r0), ksum[i] + t * (ksum[i + 1] - ksum[i]))
            row = done[Hf][0]
            qs[self.qadr[F]] = row[:N]
            ks[self.jid[F]] = row[N:]
            self.state[F] = (Hf, row[:N], row[N:])
        kmean = sum(v[1] for v in done.values()) / (len(done) * N) * self.k_scale
        beta = self._beta_from_kmean(kmean)
        for F in self.fingers:
            dd[self.dadr[F]] = beta * self.state[F][2]

    def _beta(self, done) -> float:
        """β = 2ζ/ω₁ (stiffness-proportional damping, damping ratio ζ of the first bending mode)."""
        kmean = sum(float(v[1].sum()) for v in done.values()) / (len(done) * self.layout.N) * self.k_scale
        return self._beta_from_kmean(kmean)

    def _beta_from_kmean(self, kmean: float) -> float:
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
                "calibration_failed_fields": self.n_calibration_failed,
                "stiffness_mode": self.mode}


def _length_slots(model, fingers, N: int, h: float, layout) -> dict:
    """Per finger: the body ids of seg2..segN, and (id, x offset from the last segment's end in m) of the geoms
    and sites placed relative to that end (pad, end-face box, tip and corner sites), read from the model."""
    import mujoco

    end = layout.seg_len[-1] * h
    out = {}
    for F in fingers:
        bodies = [mujoco.mj_name2id(model, mujoco.mjtObj.mjOBJ_BODY, f"{F}_seg{j + 1}") for j in range(1, N)]
        geoms = [(g, float(model.geom_pos[g, 0]) - end) for g in
                 (mujoco.mj_name2id(model, mujoco.mjtObj.mjOBJ_GEOM, f"{F}_{nm}") for nm in ("tip_pad", "tip_face"))
                 if g >= 0]
        sites = [(i, float(model.site_pos[i, 0]) - end) for i in
                 (mujoco.mj_name2id(model, mujoco.mjtObj.mjOBJ_SITE, f"{F}_{nm}") for nm in ("tip", "corner")) if i >= 0]
        out[F] = ([b for b in bodies if b >= 0], geoms, sites)
    return out


def _as_slice(idx: np.ndarray):
    """A contiguous index array as a slice (basic indexing of the model arrays is several times faster)."""
    idx = np.asarray(idx)
    if idx.size and np.all(np.diff(idx) == 1):
        return slice(int(idx[0]), int(idx[-1]) + 1)
    return idx
