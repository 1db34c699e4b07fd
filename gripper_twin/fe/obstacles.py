"""Rigid obstacles in the finger's frame (2-D): signed gap, outward normal and its derivative, vectorised.

Dimensionless lengths (h = 1) in the finger's frame: x along the finger from the clamp, y toward the MAE
(inner, closing) side. For a point x (..., 2), :meth:`gap` returns

* g (...): signed distance to the obstacle's boundary, > 0 outside (open), < 0 inside (penetration);
* n (..., 2): the obstacle's outward normal at the nearest boundary point, n = ∇g;
* Hn (..., 2, 2): ∂n/∂x = ∇∇g, the curvature term of the contact tangent ((I − n⊗n)/r outside a circle or a
  rectangle's corner, 0 on a rectangle's flat faces).

SI constructors (``*_mm``) take millimetres and the :class:`~..units.Scales` of the finger.
"""
from __future__ import annotations

import math
from dataclasses import dataclass

import numpy as np

from ..errors import ParameterError, check_range
from ..units import PAPER_SCALES, Scales


@dataclass(frozen=True)
class Circle:
    """A cylinder seen end-on: centre (cx, cy) and radius r (in h)."""

    cx: float
    cy: float
    r: float

    def __post_init__(self):
        check_range("circle radius", self.r, 0.0, 1e6, lo_open=True)
        for nm in ("cx", "cy"):
            check_range(f"circle {nm}", getattr(self, nm), -1e6, 1e6)

    def gap(self, x: np.ndarray):
        d = x - np.array([self.cx, self.cy])
        rho = np.maximum(np.linalg.norm(d, axis=-1), 1e-300)
        n = d / rho[..., None]
        Hn = (np.eye(2) - n[..., :, None] * n[..., None, :]) / rho[..., None, None]
        return rho - self.r, n, Hn

    def describe(self, scales: Scales = PAPER_SCALES) -> str:
        return (f"cylinder D = {scales.length_to_mm(2 * self.r):.3g} mm at ({scales.length_to_mm(self.cx):.3g}, "
                f"{scales.length_to_mm(self.cy):.3g}) mm")


@dataclass(frozen=True)
class Rectangle:
    """A box / plate seen end-on: centre (cx, cy), half sizes (a along its own x, b along its own y), rotated by
    ``angle`` (radians, counter-clockwise) about its centre; ``edge_radius`` rounds its edges (0: sharp).

    A rounded box is the set within ``edge_radius`` of the rectangle shrunk by it (g = g_inner − r), so its normal
    turns continuously round an edge. A sharp edge pressed into the soft face has no mesh-converged force:
    frictionless, the corner's normal cone spans 90°, the face points that dig in next to it take the normal of
    whichever face they are nearer, and local refinement changes the force by 8–19 % per halving without an
    observed order (the MAE under the edge collapses at the finest level), while a 0.2 h rounded edge converges to
    1 % (``python -m gripper_twin.bench.contact edge``: the box edge at mid-finger of ``sim validate-contact``)."""

    cx: float
    cy: float
    a: float
    b: float
    angle: float = 0.0
    edge_radius: float = 0.0

    def __post_init__(self):
        check_range("rectangle half size a", self.a, 0.0, 1e6, lo_open=True)
        check_range("rectangle half size b", self.b, 0.0, 1e6, lo_open=True)
        check_range("rectangle angle", self.angle, -2 * math.pi, 2 * math.pi, unit="rad")
        for nm in ("cx", "cy"):
            check_range(f"rectangle {nm}", getattr(self, nm), -1e6, 1e6)
        check_range("rectangle edge radius", self.edge_radius, 0.0, min(self.a, self.b), hi_open=True)

    def gap(self, x: np.ndarray):
        c, s = math.cos(self.angle), math.sin(self.angle)
        R = np.array([[c, -s], [s, c]])           # local → frame
        q = (x - np.array([self.cx, self.cy])) @ R  # frame → local: q = Rᵀ (x − c)
        sg = np.where(q >= 0.0, 1.0, -1.0)
        re = self.edge_radius
        d = np.abs(q) - np.array([self.a - re, self.b - re])  # > 0: outside that slab (of the inner rectangle)
        dpos = np.maximum(d, 0.0)
        out = np.linalg.norm(dpos, axis=-1)
        outside = out > 0.0
        # inside: the nearest face is the slab with the largest (least negative) d
        face_x = d[..., 0] >= d[..., 1]
        n_in = np.stack([np.where(face_x, sg[..., 0], 0.0), np.where(face_x, 0.0, sg[..., 1])], axis=-1)
        n_out = sg * dpos / np.maximum(out, 1e-300)[..., None]
        nl = np.where(outside[..., None], n_out, n_in)
        g = np.where(outside, out, np.maximum(d[..., 0], d[..., 1])) - re
        corner = (d[..., 0] > 0.0) & (d[..., 1] > 0.0)
        Hl = np.where(corner[..., None, None],
                      (np.eye(2) - nl[..., :, None] * nl[..., None, :]) / np.maximum(out, 1e-300)[..., None, None], 0.0)
        n = nl @ R.T
        Hn = R @ Hl @ R.T
        return g, n, Hn

    def describe(self, scales: Scales = PAPER_SCALES) -> str:
        return (f"box {scales.length_to_mm(2 * self.a):.3g} x {scales.length_to_mm(2 * self.b):.3g} mm at "
                f"({scales.length_to_mm(self.cx):.3g}, {scales.length_to_mm(self.cy):.3g}) mm, "
                f"angle {math.degrees(self.angle):.3g} deg"
                + (f", edges rounded to {scales.length_to_mm(self.edge_radius):.3g} mm" if self.edge_radius else ""))


def circle_mm(diameter_mm: float, at_mm: tuple[float, float], scales: Scales = PAPER_SCALES) -> Circle:
    """A cylinder of diameter ``diameter_mm`` centred at ``at_mm`` (finger frame, mm)."""
    check_range("object size (cylinder diameter)", diameter_mm, 0.0, 1000.0, lo_open=True, unit="mm")
    cx, cy = _pair("object position", at_mm)
    return Circle(scales.length_from_mm(cx), scales.length_from_mm(cy), scales.length_from_mm(0.5 * diameter_mm))


def box_mm(size_mm: tuple[float, float], at_mm: tuple[float, float], angle_deg: float = 0.0,
           scales: Scales = PAPER_SCALES) -> Rectangle:
    """A box of size (along x, along y) ``size_mm`` centred at ``at_mm`` (finger frame, mm)."""
    sx, sy = _pair("object size (box)", size_mm)
    for nm, v in (("object size x (box)", sx), ("object size y (box)", sy)):
        check_range(nm, v, 0.0, 1000.0, lo_open=True, unit="mm")
    cx, cy = _pair("object position", at_mm)
    return Rectangle(scales.length_from_mm(cx), scales.length_from_mm(cy), scales.length_from_mm(0.5 * sx),
                     scales.length_from_mm(0.5 * sy), math.radians(angle_deg))


def _pair(name, v):
    if isinstance(v, (str, bytes)) or not hasattr(v, "__len__") or len(v) != 2:
        raise ParameterError(f"{name} must be a pair (x, y) in mm, got {v!r}")
    for c, x in zip("xy", v):
        check_range(f"{name} {c}", x, -1e4, 1e4, unit="mm")
    return float(v[0]), float(v[1])


OBJECT_KINDS = ("cylinder", "box")


def obstacle_from_spec(kind: str, size_mm, at_mm, scales: Scales = PAPER_SCALES):
    """The obstacle of a CLI / program-file spec: ``kind`` "cylinder" (size D[, length]: diameter, length
    along the finger's width) or "box" (size D[, length]: a D × D cross-section, length along the width),
    centred at ``at_mm`` (finger frame, mm). Returns (obstacle, length_mm or None)."""
    if kind not in OBJECT_KINDS:
        raise ParameterError(f"object = {kind!r}; allowed: {', '.join(OBJECT_KINDS)}")
    size = [size_mm] if isinstance(size_mm, (int, float)) else list(size_mm)
    if not 1 <= len(size) <= 2:
        raise ParameterError(f"object size = {size_mm!r}: expected D or D,length in mm")
    length = None
    if len(size) == 2:
        check_range("object length", size[1], 0.0, 1e4, lo_open=True, unit="mm")
        length = float(size[1])
    if kind == "cylinder":
        return circle_mm(size[0], at_mm, scales), length
    return box_mm((size[0], size[0]), at_mm, scales=scales), length
