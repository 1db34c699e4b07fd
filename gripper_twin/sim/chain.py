"""The hinge-chain discretisation of one finger and its fit to the FE centreline (dimensionless, finger frame).

Finger frame: x along the undeformed finger from the clamp, y toward the MAE side (the side a finger programmed
with H > 0 bends to), y = 0 the NiTi outer face, y = 1 the MAE inner face; lengths in h.

Layout (N segments). The hinges sit on the bending neutral axis y = y_a (:func:`design.neutral_axis`) at
s_j = (j − ½)·L/N, j = 1..N: a rigid stub of length L/(2N) stays with the clamp, segments 1..N−1 are L/N long
and the last one L/(2N). Placing the hinges mid-element makes the chain's tip-force compliance of a uniform
beam Σ (L − s_j)²/k = L³/(3EI)·(1 − 1/(4N²)) instead of the (1 + 3/(2N)) error of hinges at element ends.

Fit. For a field H the surrogate gives the mid-thickness centreline u(x) at fixed x and the end-face
kinematics. The axis line is recovered as p_mid(x) + R(θ(x))·(0, y_a − ½), with θ the tangent angle of the
(cubic-spline) centreline; each segment aims from the chain's own hinge at the next of its points at the hinges
and the end face (:meth:`CentrelineFit.segment_angles`), which gives the segments' absolute angles φ_j; the joint
angles (rest angles of the springs) are q_j = φ_j − φ_{j−1}.
"""
from __future__ import annotations

import math
from dataclasses import dataclass

import numpy as np
from scipy.interpolate import CubicSpline


@dataclass(frozen=True)
class ChainLayout:
    """Hinges at the material arc lengths ``hinge_s``; ``lengths`` (N values, h) the segments' physical lengths
    (None: L/N and L/(2N) for the last, the undeformed finger's), see :func:`fitted_lengths`."""

    N: int
    length: float     # L / h
    y_axis: float     # neutral axis height / h
    lengths: tuple | None = None

    def __post_init__(self):
        if self.lengths is not None:
            v = tuple(float(x) for x in self.lengths)
            if len(v) != self.N or not all(x > 0.0 for x in v):
                raise ValueError(f"ChainLayout lengths: expected {self.N} positive values, got {self.lengths!r}")
            object.__setattr__(self, "lengths", v)

    @property
    def l(self) -> float:
        return self.length / self.N

    @property
    def hinge_s(self) -> np.ndarray:
        return (np.arange(self.N) + 0.5) * self.l

    @property
    def nominal_len(self) -> np.ndarray:
        """(N,) the segments' material lengths (L/N, L/(2N) for the last): what their mass is."""
        s = np.full(self.N, self.l)
        s[-1] = 0.5 * self.l
        return s

    @property
    def seg_len(self) -> np.ndarray:
        return self.nominal_len if self.lengths is None else np.array(self.lengths)

    def with_lengths(self, lengths) -> "ChainLayout":
        return ChainLayout(self.N, self.length, self.y_axis, None if lengths is None else tuple(lengths))

    @property
    def stub_len(self) -> float:
        return 0.5 * self.l


class CentrelineFit:
    """Precomputed linear operators from the surrogate's centreline samples to the chain's rest angles."""

    def __init__(self, layout: ChainLayout, centreline_x: np.ndarray):
        self.layout = layout
        xc = np.asarray(centreline_x, dtype=float)
        if abs(xc[-1] - layout.length) > 1e-6 * layout.length or abs(xc[0]) > 1e-9:
            raise ValueError(f"centreline spans [{xc[0]}, {xc[-1]}], expected [0, {layout.length}]")
        self.xc = xc
        sp = CubicSpline(xc, np.eye(xc.size), axis=0)
        s = layout.hinge_s
        self.Sv = sp(s)          # (N, nC): spline values at the hinges
        self.Sd = sp(s, 1)       # (N, nC): derivatives d/dx
        self.d_off = layout.y_axis - 0.5
        self._lens = layout.seg_len

    def axis_points(self, centreline: np.ndarray, tip: np.ndarray) -> np.ndarray:
        """(..., N + 1, 2) points of the axis line at the hinges and at the end face."""
        cl = np.asarray(centreline, dtype=float)
        X = self.xc + cl[..., 0]
        Y = 0.5 + cl[..., 1]
        px, py = X @ self.Sv.T, Y @ self.Sv.T
        dx, dy = X @ self.Sd.T, Y @ self.Sd.T
        inv = 1.0 / np.hypot(dx, dy)
        sn, cs = dy * inv, dx * inv
        qx = px - sn * self.d_off
        qy = py + cs * self.d_off
        t = np.asarray(tip, dtype=float)
        L = self.layout.length
        tx = L + t[..., 0] - np.sin(t[..., 2]) * self.d_off
        ty = 0.5 + t[..., 1] + np.cos(t[..., 2]) * self.d_off
        return np.stack([np.concatenate([qx, tx[..., None]], -1), np.concatenate([qy, ty[..., None]], -1)], -1)

    def segment_angles(self, centreline, tip) -> np.ndarray:
        """(..., N) absolute angles φ_j of the segments: each one aims from the chain's own hinge j at the FE's
        axis point of hinge j + 1 (the end face for the last), starting from the clamped stub's end.

        The stub is rigid, but the FE finger bends most near the clamp: its axis point at the first hinge
        (s = l/2) lies 0.18 mm (0.035 h) above the stub's end when programmed (paper finger, N = 8). Chords
        between the FE's points (φ_j = angle of p_{j+1} − p_j) copied that offset to the whole chain, so the tip
        corner sat 0.2 mm behind the FE's, which cost 10–25 % of the FE contact force over the tip at 22–45 kA/m
        (:mod:`gripper_twin.sim.contact_validation`). Aiming from the chain's own hinges takes it out: the first
        segment turns up by the offset over l, and the error left at each hinge is the chord-length mismatch."""
        p = self.axis_points(centreline, tip)
        lay = self.layout
        cur = np.broadcast_to(np.array([lay.hinge_s[0], lay.y_axis]), p.shape[:-2] + (2,)).copy()
        phis = []
        for j in range(lay.N):
            d = p[..., j + 1, :] - cur
            phi = np.arctan2(d[..., 1], d[..., 0])
            phis.append(phi)
            cur = cur + self._lens[j] * np.stack([np.cos(phi), np.sin(phi)], axis=-1)
        return np.stack(phis, axis=-1)

    def chord_lengths(self, centreline, tip) -> np.ndarray:
        """(N,) distances the segments of :meth:`segment_angles` would need to reach the FE's axis points exactly:
        from the stub's end to hinge 2's point, then between the FE's points (the end face's for the last)."""
        p = np.asarray(self.axis_points(centreline, tip))
        lay = self.layout
        start = np.array([lay.hinge_s[0], lay.y_axis])
        q = np.vstack([start, p[1:]])
        return np.linalg.norm(np.diff(q, axis=0), axis=1)

    def rest_angles(self, centreline, tip) -> np.ndarray:
        """(..., N) joint angles q_j = φ_j − φ_{j−1} (φ_0 = 0: the clamp stub)."""
        phi = self.segment_angles(centreline, tip)
        return np.diff(phi, axis=-1, prepend=0.0)


def fitted_lengths(layout: ChainLayout, centreline_x, centreline, tip) -> ChainLayout:
    """The layout with its segments as long as the FE's axis chords of one (the programmed, field-off) shape.

    The programmed finger's axis line (y = y_a, in the NiTi) is not the undeformed length: it is stretched by the
    retained phase strain by 0.15–0.24 % between the hinges and the first chord (from the rigid stub's end to the
    second hinge's point, which the clamp's deflection lifts 0.035 h) is 1.2 % longer than l, the last one 0.66 %
    shorter (paper finger, N = 8). With segments of the undeformed lengths the chain's hinges fell 0.015–0.028 h
    short of the FE's points and its inner tip corner 0.12 mm behind the FE's (≈ 0.05 N, 15 % of the FE contact
    force over the tip at 22 kA/m, :mod:`gripper_twin.sim.contact_validation`). With these lengths the chain passes
    through every FE axis point but the first at that shape; at other fields the chords change by < 0.15 %
    (measured 0 → 178 kA/m), so the same lengths are kept for every field."""
    fit = CentrelineFit(layout, centreline_x)
    return layout.with_lengths(fit.chord_lengths(centreline, tip))


def kinematics(layout: ChainLayout, q: np.ndarray):
    """Hinge positions (N, 2), tip site (end-face midpoint) (2,) and tip angle of the chain for joint angles q."""
    phi = np.cumsum(q)
    lens = layout.seg_len
    steps = lens[:, None] * np.stack([np.cos(phi), np.sin(phi)], 1)
    hinges = np.vstack([[layout.hinge_s[0], layout.y_axis], steps[:-1]]).cumsum(0)
    end = hinges[-1] + steps[-1]
    off = 0.5 - layout.y_axis
    tip = end + off * np.array([-np.sin(phi[-1]), np.cos(phi[-1])])
    return hinges, tip, float(phi[-1])


def tip_jacobian(layout: ChainLayout, q: np.ndarray) -> np.ndarray:
    """3×N derivative of the tip site (x, y) and tip angle w.r.t. the joint angles."""
    hinges, tip, _ = kinematics(layout, q)
    d = tip[None, :] - hinges
    return np.stack([-d[:, 1], d[:, 0], np.ones(layout.N)])


def compliance(layout: ChainLayout, q: np.ndarray, k: np.ndarray) -> np.ndarray:
    """3×3 tip compliance of the chain (loads f_x, f_y, moment at the tip site; small-load tangent)."""
    J = tip_jacobian(layout, q)
    return (J / k) @ J.T


def stiffness_tip_rotation(N: int, K_fe: np.ndarray) -> np.ndarray:
    """Uniform joint stiffness k = N / C_θθ with C = inv(K_FE): the chain's tip-moment compliance Σ 1/k_j
    equals the FE's exactly (dimensionless, per unit width: moment per width in G·h², rotation in rad)."""
    C = np.linalg.inv(K_fe)
    return np.full(N, N / C[2, 2])


def stiffness_field_response(layout: ChainLayout, phi: np.ndarray, dq_dH: np.ndarray, couple_per_area: float,
                             k_ref: np.ndarray, bounds=(0.1, 10.0)) -> tuple[np.ndarray, int]:
    """Joint stiffnesses that make the springs' response to the field equal to the magnetic couple's.

    A field change dH adds a uniform body couple dc = M̄r·dH per unit MAE area (the paper's linearised
    magnetic term). On the rigid segments it does the generalised work δW = Σ_m dc·A_m·cos φ_m·δφ_m
    (A_m = (1 − h_N)·l_m), so joint j receives dτ_j = dc·Σ_{m≥j} A_m cos φ_m. A chain whose rest angles move by
    dq_j under that field change must have k_j = dτ_j/dq_j for the two to be the same elastic response.
    ``couple_per_area``: M̄r·(1 − h_N). Values outside ``bounds``·k_ref are clipped; returns (k, n_clipped).
    """
    lens = layout.seg_len
    dtau = np.cumsum((couple_per_area * lens * np.cos(phi))[::-1])[::-1]
    with np.errstate(divide="ignore", invalid="ignore"):
        k = dtau / dq_dH
    lo, hi = bounds[0] * k_ref, bounds[1] * k_ref
    bad = ~np.isfinite(k) | (k < lo) | (k > hi)
    k = np.where(np.isfinite(k), np.clip(k, lo, hi), k_ref)
    return k, int(bad.sum())


def tip_jacobian_batch(layout: ChainLayout, q: np.ndarray) -> np.ndarray:
    """(..., 3, N) :func:`tip_jacobian` for a batch of joint-angle vectors q (..., N)."""
    q = np.asarray(q, dtype=float)
    phi = np.cumsum(q, axis=-1)
    lens = layout.seg_len
    steps = lens[:, None] * np.stack([np.cos(phi), np.sin(phi)], -1)              # (..., N, 2)
    h0 = np.array([layout.hinge_s[0], layout.y_axis])
    hinges = h0 + np.concatenate([np.zeros(steps[..., :1, :].shape), np.cumsum(steps[..., :-1, :], axis=-2)], -2)
    off = 0.5 - layout.y_axis
    tip = hinges[..., -1, :] + steps[..., -1, :] + off * np.stack([-np.sin(phi[..., -1]), np.cos(phi[..., -1])], -1)
    d = tip[..., None, :] - hinges
    return np.stack([-d[..., 1], d[..., 0], np.ones(q.shape)], -2)


def stiffness_calibrated(d0: np.ndarray, slope: np.ndarray, couple_per_area: float, f: np.ndarray, C_yy: np.ndarray,
                         C_tt: np.ndarray, k_ref: np.ndarray, bounds=(0.1, 10.0), max_iterations: int = 100):
    """The ``"calibrated"`` profile: k_j = M̄r(1 − h_N)·(α·d0_j + β)/s_j, with (α, β) per row from the FE compliance.

    Rows are fields H. ``slope`` (n, N): s_j = (q_j(H) − q_j(0))/H, the secant slope of the rest angles from
    the programmed (field-off) pose q(0) (dq_j/dH where H ≈ 0); ``d0`` (N,): the axial lever arms d_j from each
    hinge to the tip site at that pose (row y of :func:`tip_jacobian` at q(0)); ``f`` (n, N): the squared lever
    arms at the field's own rest shape, so that C_yy = Σ f_j/k_j and C_θθ = Σ 1/k_j (chain at its rest shape);
    ``C_yy``, ``C_tt`` (n,): the targets (the FE's, C = inv(K_FE)).

    Meaning: with the tip held at the programmed pose, a field H loads spring j with k_j·(q_j(H) − q_j(0)) =
    H·M̄r(1 − h_N)·(α·d0_j + β), the generalised force at that pose of a tip force α·M̄r(1 − h_N)·H (y) plus a tip
    moment β·M̄r(1 − h_N)·H. For α = 1, β = (½ − y_a)·sin φ_N this is exactly the paper's uniform body couple on
    the rigid segments (Σ_{m≥j} l_m cos φ_m = d0_j + (½ − y_a) sin φ_N), so the held finger is not deformed and its
    reaction is that end load: the magnetic load path stays statically equivalent to an end load for every (α, β).
    (α, β) are then chosen so that the chain's C_yy and C_θθ equal the FE's: with t = β/α the ratio C_yy/C_θθ =
    Σ f_j w_j / Σ w_j, w_j = s_j/(d0_j + t), depends on t alone and increases with it while f_j grows with d0_j
    (the weights move from the tip joints to the clamp joints); it is solved on t ∈ (−min d0, −min d0 + 10³·max|d0|]
    by a bracketed Newton iteration in ξ = ln(t + min d0) (bisection whenever a Newton step leaves the bracket),
    and α follows in closed form. A row fails (returned with ok = False and k = NaN) if some s_j ≤ 0 (the rest
    angle does not move with the field's sign), if the target ratio is out of reach, or if a k_j leaves
    ``bounds``·k_ref.

    Returns (k (n, N), ok (n,), alpha (n,), beta (n,)).
    """
    s = np.atleast_2d(np.asarray(slope, dtype=float))
    f = np.atleast_2d(np.asarray(f, dtype=float))
    d0 = np.asarray(d0, dtype=float)
    C_yy = np.asarray(C_yy, dtype=float).reshape(-1)
    C_tt = np.asarray(C_tt, dtype=float).reshape(-1)
    n = s.shape[0]
    t_min = -float(d0.min())
    scale = max(float(np.abs(d0).max()), 1e-12)
    with np.errstate(divide="ignore", invalid="ignore", over="ignore"):
        target = C_yy / C_tt

        def g(xi):
            """(ratio − target, d/dξ) at t = t_min + scale·e^ξ."""
            u = scale * np.exp(xi)
            inv = 1.0 / (d0 + (t_min + u)[:, None])
            w = s * inv
            sw, sfw = w.sum(-1), (f * w).sum(-1)
            dsw, dsfw = -(w * inv).sum(-1), -(f * w * inv).sum(-1)
            return sfw / sw - target, (dsfw * sw - sfw * dsw) / (sw * sw) * u

        ok = np.all(s > 0.0, -1) & np.isfinite(target) & (target > 0.0)
        if n == 1:      # one field (evaluation="direct"): the same iteration on Python floats, ≈ 10× faster
            t_1, ok_1 = _solve_end_load_ratio(d0.tolist(), s[0].tolist(), f[0].tolist(), float(target[0]), t_min,
                                              scale, max_iterations) if ok[0] else (0.0, False)
            t, ok = np.array([t_1]), np.array([ok_1])
        else:
            lo = np.full(n, _XI_LO)
            hi = np.full(n, _XI_HI)
            ok &= (g(lo)[0] <= 0.0) & (g(hi)[0] >= 0.0)
            xi = np.where(ok, _XI_START, 0.0)
            for _ in range(max_iterations):
                r, dr = g(xi)
                up = r > 0.0
                hi = np.where(up, xi, hi)
                lo = np.where(up, lo, xi)
                step = xi - r / dr
                inside = np.isfinite(step) & (step > lo) & (step < hi)
                new = np.where(inside, step, 0.5 * (lo + hi))
                done = ~ok | (np.abs(r) <= 1e-14 * target) | (np.abs(new - xi) < 1e-12) | (hi - lo < 1e-12)
                xi = np.where(done, xi, new)
                if done.all():
                    break
            t = t_min + scale * np.exp(xi)
        w = s / (d0 + t[:, None])                         # compliance · α · M̄r(1 − h_N)
        alpha = np.sum(w, -1) / (couple_per_area * C_tt)
        k = couple_per_area * alpha[:, None] * (d0 + t[:, None]) / s
        k_ref = np.broadcast_to(np.asarray(k_ref, dtype=float), k.shape)
        ok &= np.all(np.isfinite(k) & (k >= bounds[0] * k_ref) & (k <= bounds[1] * k_ref), -1)
    k = np.where(ok[:, None], k, np.nan)
    return k, ok, np.where(ok, alpha, np.nan), np.where(ok, alpha * t, np.nan)


_XI_LO, _XI_HI = math.log(1e-9), math.log(1e3)   # bracket of ξ = ln((t + min d0)/max|d0|)
_XI_START = math.log(0.3)                          # t ≈ 0.3 max|d0| above its lower limit


def _solve_end_load_ratio(d0, s, f, target, t_min, scale, max_iterations):
    """Scalar version of the bracketed Newton iteration of :func:`stiffness_calibrated`: (t, ok)."""
    def g(xi):
        u = scale * math.exp(xi)
        t = t_min + u
        sw = sfw = dsw = dsfw = 0.0
        for dj, sj, fj in zip(d0, s, f):
            inv = 1.0 / (dj + t)
            w = sj * inv
            sw += w
            sfw += fj * w
            dsw -= w * inv
            dsfw -= fj * w * inv
        return sfw / sw - target, (dsfw * sw - sfw * dsw) / (sw * sw) * u

    lo, hi = _XI_LO, _XI_HI
    if not (g(lo)[0] <= 0.0 <= g(hi)[0]):
        return 0.0, False
    xi = _XI_START
    for _ in range(max_iterations):
        r, dr = g(xi)
        if r > 0.0:
            hi = xi
        else:
            lo = xi
        step = xi - r / dr if dr != 0.0 else math.nan
        new = step if lo < step < hi else 0.5 * (lo + hi)
        if abs(r) <= 1e-14 * target or abs(new - xi) < 1e-12 or hi - lo < 1e-12:
            break
        xi = new
    return t_min + scale * math.exp(xi), True
