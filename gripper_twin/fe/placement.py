"""Placing a rigid obstacle at a stated gap to the finger's contact faces (2-D and 3-D).

One function for :mod:`.grip_contact` (2-D obstacles of :mod:`.obstacles`) and :mod:`.grip_contact3d` (the
:mod:`.obstacles3d` shapes): the obstacle is translated along a direction of the (x, y) plane until its smallest
signed gap to the contact-face points of the finger at displacement u is the stated one (h).
"""
from __future__ import annotations

from dataclasses import replace

import numpy as np

from ..errors import ParameterError
from ..units import PAPER_SCALES, Scales


def moved(obstacle, dx: float, dy: float):
    """The obstacle translated by (dx, dy) (h): its own ``moved`` (3-D shapes) or its centre (cx, cy) replaced."""
    if hasattr(obstacle, "moved"):
        return obstacle.moved(dx, dy)
    return replace(obstacle, cx=obstacle.cx + dx, cy=obstacle.cy + dy)


def place_at_gap(c, obstacle, u: np.ndarray, gap: float, direction=(0.0, 1.0), scales: Scales = PAPER_SCALES):
    """The obstacle translated along ``direction`` (x, y) so that its smallest gap to the contact faces
    (``c.contact.surface``) of the finger at displacement ``u`` is ``gap`` (h; 0: touching). Bisection on the
    shift (the gap is monotone in it for an obstacle on the far side of the faces along ``direction``).
    Raises ParameterError (one line, the object in mm of ``scales``) when no shift gives that gap."""
    d = np.asarray(direction, float) / np.linalg.norm(direction)
    x = c.contact.surface.positions(u)

    def min_gap(shift):
        return float(moved(obstacle, shift * d[0], shift * d[1]).gap(x)[0].min())

    lo, hi = -1.0, 1.0
    for _ in range(12):          # shifts up to ±4096 h (further, the shapes refuse their centre: |c| ≤ 10⁶ h)
        if min_gap(lo) < gap:
            break
        lo *= 2.0
    for _ in range(12):
        if min_gap(hi) > gap:
            break
        hi *= 2.0
    if not (min_gap(lo) <= gap <= min_gap(hi)):
        what = obstacle.describe(scales) if hasattr(obstacle, "describe") else "object"
        raise ParameterError(f"cannot place the {what} at gap {gap:.3g} h by moving it along "
                             f"({d[0]:.3g}, {d[1]:.3g}): it does not come over the finger's contact faces "
                             "(move it across that direction)")
    for _ in range(80):
        mid = 0.5 * (lo + hi)
        if min_gap(mid) < gap:
            lo = mid
        else:
            hi = mid
    return moved(obstacle, hi * d[0], hi * d[1])
