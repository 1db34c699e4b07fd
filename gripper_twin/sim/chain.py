"""The hinge-chain discretisation of one finger and its fit to the FE centreline (dimensionless, finger frame).

Finger frame: x along the undeformed finger from the clamp, y toward the MAE side (the side a finger programmed
with H > 0 bends to), y = 0 the NiTi outer face, y = 1 the MAE inner face; lengths in h.

Layout (N segments). The hinges sit on the bending neutral axis y = y_a (:func:`design.neutral_axis`) at
s_j = (j − ½)·L/N, j = 1..N: a rigid stub of length L/(2N) stays with the clamp, segments 1..N−1 are L/N long
and the last one L/(2N). Placing the hinges mid-element makes the chain's tip-force compliance of a uniform
beam Σ (L − s_j)²/k = L³/(3EI)·(1 − 1/(4N²)) instead of the (1 + 3/(2N)) error of hinges at element ends.

Fit. For a field H the surrogate gives the mid-thickness centreline u(x) at fixed x and the end-face
kinematics. The axis line is recovered as p_mid(x) + R(θ(x))·(0, y_a − ½), with θ the tangent angle of the
(cubic-spline) centreline; its points at the hinges and at the end face are joined by chords, whose angles
are the segments' absolute angles φ_j; the joint angles (rest angles of the springs) are q_j = φ_j − φ_{j−1}.
"""
from __future__ import annotations

from dataclasses import dataclass

import numpy as np
from scipy.interpolate import CubicSpline


@dataclass(frozen=True)
class ChainLayout:
    N: int
    length: float     # L / h
    y_axis: float     # neutral axis height / h

    @property
    def l(self) -> float:
        return self.length / self.N

    @property
    def hinge_s(self) -> np.ndarray:
        return (np.arange(self.N) + 0.5) * self.l

    @property
    def seg_len(self) -> np.ndarray:
        s = np.full(self.N, self.l)
        s[-1] = 0.5 * self.l
        return s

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
        """(..., N) absolute chord angles φ_j of the segments."""
        p = self.axis_points(centreline, tip)
        d = np.diff(p, axis=-2)
        return np.arctan2(d[..., 1], d[..., 0])

    def rest_angles(self, centreline, tip) -> np.ndarray:
        """(..., N) joint angles q_j = φ_j − φ_{j−1} (φ_0 = 0: the clamp stub)."""
        phi = self.segment_angles(centreline, tip)
        return np.diff(phi, axis=-1, prepend=0.0)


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


def pin_rotational_compliance(k: np.ndarray, C_tt: float, min_share: float = 0.2) -> np.ndarray:
    """Re-set the last (tip) joint so that Σ 1/k_j = C_θθ exactly, keeping the other joints.

    The FE's response to the field includes a local rotation of the free end (the soft MAE near the end face),
    which :func:`stiffness_field_response` attributes to the tip joint: its compliance then does not shrink
    with the segment length and the chain's C_θθ grows with N (≈ −28 % + 3.7 %·N for the paper's finger). Pinning
    the total to the FE tip compliance removes that N dependence. If the other joints alone already exceed
    C_θθ − min_share·C_θθ/N, all joints are scaled instead.
    """
    k = np.array(k, dtype=float)
    N = k.size
    rest = C_tt - float(np.sum(1.0 / k[:-1]))
    if rest > min_share * C_tt / N:
        k[-1] = 1.0 / rest
    else:
        k *= float(np.sum(1.0 / k)) / C_tt
    return k
