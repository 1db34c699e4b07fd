"""Rigid obstacles for the 3-D finger: signed gap, outward normal and its derivative in 3-D, vectorised.

Same contract as the 2-D :mod:`.obstacles` (lengths in h, finger frame: x along the finger from the clamp, y toward
the MAE side, z across the width with z = 0 at mid-width): for points x (..., 3), ``gap(x)`` returns g (...)
(> 0 open, < 0 penetration), n = ∇g (..., 3) and Hn = ∇∇g (..., 3, 3).

* :class:`Prism`: a 2-D section (:class:`~.obstacles.Circle` = a cylinder, :class:`~.obstacles.Rectangle` = a box
  or plate) extruded along z, centred on mid-width, over |z| ≤ ``half_length`` (None: unbounded, it spans the
  finger's width). A finite prism is the intersection of the extrusion and the slab; its signed distance is
  g = |max(d, 0)| + min(max(d_s, d_z), 0) with d = (d_s, d_z), d_s the section's gap and d_z = |z| − half_length
  (exact outside, a lower bound inside — what a penalty needs). Beyond the rim (d_s, d_z > 0) the normal turns
  round the edge: n = (d_s n_s + d_z e_z)/g, Hn = (n_s⊗n_s + e_z⊗e_z − n⊗n + d_s ∇n_s)/g there.
* :class:`Sphere`: centre (cx, cy, cz), radius r: g = |x − c| − r, n radial, Hn = (I − n⊗n)/|x − c|.

Obstacles symmetric about mid-width (every Prism; a Sphere with cz = 0) work in the half model of
:class:`~.finger3d.Finger3D`. Each has ``cx``, ``cy``, ``moved(dx, dy)`` (used to place it at a gap by translation,
:func:`.placement.place_at_gap`) and ``describe``.
"""
from __future__ import annotations

from dataclasses import dataclass, replace

import numpy as np

from ..errors import ParameterError, check_range
from ..units import PAPER_SCALES, Scales
from .obstacles import Circle, Rectangle, circle_mm, box_mm, _pair


def _outer(n):
    return n[..., :, None] * n[..., None, :]


@dataclass(frozen=True)
class Prism:
    """A 2-D section extruded along z over |z| ≤ half_length (h; None: unbounded)."""

    section: Circle | Rectangle
    half_length: float | None = None

    def __post_init__(self):
        if not isinstance(self.section, (Circle, Rectangle)):
            raise ParameterError(f"prism section = {self.section!r}; allowed: a Circle or a Rectangle (fe.obstacles)")
        if self.half_length is not None:
            check_range("object half length along the width", self.half_length, 0.0, 1e6, lo_open=True)

    @property
    def cx(self) -> float:
        return self.section.cx

    @property
    def cy(self) -> float:
        return self.section.cy

    def moved(self, dx: float, dy: float) -> "Prism":
        return Prism(replace(self.section, cx=self.section.cx + dx, cy=self.section.cy + dy), self.half_length)

    def gap(self, x: np.ndarray):
        x = np.asarray(x, float)
        gs, ns, Hs = self.section.gap(x[..., :2])
        n = np.concatenate([ns, np.zeros(gs.shape + (1,))], axis=-1)
        H = np.zeros(gs.shape + (3, 3))
        H[..., :2, :2] = Hs
        if self.half_length is None:
            return gs, n, H
        z = x[..., 2]
        sz = np.where(z >= 0.0, 1.0, -1.0)
        dz = np.abs(z) - self.half_length
        rim = (gs > 0.0) & (dz > 0.0)
        cap = ~rim & (dz > gs)                       # the flat end: normal ±e_z, no curvature
        rho = np.hypot(np.maximum(gs, 0.0), np.maximum(dz, 0.0))
        g = np.where(rim, rho, np.maximum(gs, dz))
        rho = np.where(rim, rho, 1.0)                # (only the rim's points use it)
        nr = np.concatenate([gs[..., None] * ns, (sz * dz)[..., None]], axis=-1) / rho[..., None]
        ez = np.zeros(n.shape)
        ez[..., 2] = sz
        n = np.where(rim[..., None], nr, np.where(cap[..., None], ez, n))
        ns3 = np.concatenate([ns, np.zeros(gs.shape + (1,))], axis=-1)
        span = _outer(ns3) + _outer(ez)             # the plane of the section normal and e_z
        Hr = (span - _outer(nr) + gs[..., None, None] * H) / rho[..., None, None]
        H = np.where(rim[..., None, None], Hr, np.where(cap[..., None, None], 0.0, H))
        return g, n, H

    def describe(self, scales: Scales = PAPER_SCALES) -> str:
        s = self.section.describe(scales)
        if self.half_length is None:
            return s + ", spanning the width"
        return s + f", {scales.length_to_mm(2 * self.half_length):.3g} mm long across the width (centred)"


@dataclass(frozen=True)
class Sphere:
    """A sphere: centre (cx, cy, cz) and radius r (h)."""

    cx: float
    cy: float
    r: float
    cz: float = 0.0

    def __post_init__(self):
        check_range("sphere radius", self.r, 0.0, 1e6, lo_open=True)
        for nm in ("cx", "cy", "cz"):
            check_range(f"sphere {nm}", getattr(self, nm), -1e6, 1e6)

    def moved(self, dx: float, dy: float) -> "Sphere":
        return replace(self, cx=self.cx + dx, cy=self.cy + dy)

    def gap(self, x: np.ndarray):
        d = np.asarray(x, float) - np.array([self.cx, self.cy, self.cz])
        rho = np.maximum(np.linalg.norm(d, axis=-1), 1e-300)
        n = d / rho[..., None]
        return rho - self.r, n, (np.eye(3) - _outer(n)) / rho[..., None, None]

    def describe(self, scales: Scales = PAPER_SCALES) -> str:
        return (f"sphere D = {scales.length_to_mm(2 * self.r):.3g} mm at ({scales.length_to_mm(self.cx):.3g}, "
                f"{scales.length_to_mm(self.cy):.3g}, {scales.length_to_mm(self.cz):.3g}) mm")


OBJECT_KINDS_3D = ("cylinder", "box", "sphere")


def obstacle3d_from_spec(kind: str, size_mm, at_mm, scales: Scales = PAPER_SCALES):
    """The 3-D obstacle of a CLI / program spec, centred on mid-width at ``at_mm`` = (x, y) (finger frame, mm):
    "cylinder" (size D[, length]: axis along the width, length centred on mid-width; no length: it spans the
    width), "box" (D[, length]: a D × D cross-section), "sphere" (D)."""
    if kind not in OBJECT_KINDS_3D:
        raise ParameterError(f"object = {kind!r}; allowed: {', '.join(OBJECT_KINDS_3D)}")
    size = [size_mm] if isinstance(size_mm, (int, float)) else list(size_mm)
    if not 1 <= len(size) <= 2:
        raise ParameterError(f"object size = {size_mm!r}: expected D or D,length in mm")
    if kind == "sphere":
        if len(size) != 1:
            raise ParameterError(f"object size = {size_mm!r}: a sphere takes its diameter D only (mm)")
        c = circle_mm(size[0], _pair("object position", at_mm), scales)
        return Sphere(c.cx, c.cy, c.r)
    half = None
    if len(size) == 2:
        check_range("object length", size[1], 0.0, 1e4, lo_open=True, unit="mm")
        half = scales.length_from_mm(0.5 * float(size[1]))
    sec = circle_mm(size[0], at_mm, scales) if kind == "cylinder" else box_mm((size[0], size[0]), at_mm, scales=scales)
    return Prism(sec, half)
