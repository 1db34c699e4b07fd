"""Structured triangle mesh of the bi-layer cantilever, graded toward the NiTi layer.

NiTi occupies 0 <= y <= h_N (bottom), MAE h_N <= y <= 1 (top); the clamp is the edge x = 0.
Element heights: NiTi cells are uniform (h_N / nN); MAE cells grow geometrically away from the interface
from the NiTi cell height up to at most ``size_ratio`` (paper: 10) times it. Along x the cells are graded
toward the clamp, where stresses concentrate.
"""
from __future__ import annotations

from dataclasses import dataclass

import numpy as np
from skfem import MeshQuad, MeshTri

from ..errors import ParameterError
from .params import Geometry

# name: (nx, nN, nM) = cells along the length, through the NiTi, through the MAE
MESH_LEVELS: dict[str, tuple[int, int, int]] = {
    "coarse": (20, 2, 4),
    "draft": (30, 2, 5),
    "default": (40, 3, 6),
    "medium": (60, 3, 8),
    "fine": (80, 4, 10),
    "xfine": (120, 6, 14),
    "xxfine": (160, 8, 18),
}


#: thinnest NiTi layer (in h) the mesh resolves: below it the NiTi cells' aspect ratio (≥ 1e5 at nx = 20)
#: makes the element maps and the tangent meaningless (h_N = 1e-300 overflowed the basis, 1e-9 inverted
#: elements at the first load increment); h_N = 0 is the pure-MAE finger
MIN_NITI_THICKNESS = 1e-6


@dataclass(frozen=True)
class MeshSpec:
    nx: int
    nN: int
    nM: int
    size_ratio: float = 10.0
    clamp_grading: float = 2.0   # ratio of the largest to the smallest cell length along x

    @classmethod
    def from_level(cls, level) -> "MeshSpec":
        """A MeshSpec from a level name of :data:`MESH_LEVELS`, an "nx,nN,nM" string (the CLI's ``--mesh``),
        an (nx, nN, nM) sequence or a MeshSpec. Raises ParameterError naming the value and what is allowed."""
        if isinstance(level, MeshSpec):
            return level
        if isinstance(level, str) and "," in level:
            try:
                level = tuple(int(v) for v in level.split(","))
            except ValueError:
                raise ParameterError(f"mesh {level!r}: expected a level name or nx,nN,nM integers") from None
        if isinstance(level, str):
            if level not in MESH_LEVELS:
                raise ParameterError(f"mesh = {level!r}; allowed levels: {', '.join(MESH_LEVELS)} "
                                     "or nx,nN,nM integers (a tuple (nx, nN, nM) in Python)")
            return cls(*MESH_LEVELS[level])
        try:
            nx, nN, nM = (int(v) for v in level)
        except (TypeError, ValueError):
            raise ParameterError(f"mesh = {level!r}; expected a level name or (nx, nN, nM)") from None
        for n, v, lo in (("nx", nx, 1), ("nN", nN, 1), ("nM", nM, 1)):
            if v < lo or v > 2000:
                raise ParameterError(f"mesh {n} = {v} is outside the allowed range [{lo}, 2000]")
        return cls(nx, nN, nM)


def graded_coordinates(length: float, n: int, ratio: float) -> np.ndarray:
    """n cells on [0, length], geometric sizes with last/first = ratio (ratio = 1: uniform)."""
    if n == 1 or abs(ratio - 1.0) < 1e-12:
        return np.linspace(0.0, length, n + 1)
    q = ratio ** (1.0 / (n - 1))
    sizes = q ** np.arange(n)
    x = np.concatenate([[0.0], np.cumsum(sizes)]) * (length / sizes.sum())
    x[-1] = length  # exact end (the cumulative sum misses it by rounding)
    return x


def grading_for_first_cell(length: float, n: int, first: float, max_ratio: float = 1e4) -> float:
    """The largest ratio in [1, ``max_ratio``] whose :func:`graded_coordinates` first cell is at least ``first``
    (1: even uniform cells are shorter; bisection, the first cell falls as the ratio grows)."""
    cell = lambda ratio: graded_coordinates(length, n, ratio)[1]  # noqa: E731
    if n == 1 or cell(1.0) <= first:
        return 1.0
    lo, hi = 1.0, max_ratio
    for _ in range(60):
        mid = 0.5 * (lo + hi)
        lo, hi = (mid, hi) if cell(mid) >= first else (lo, mid)
    return lo


def y_coordinates(h_N: float, spec: MeshSpec) -> np.ndarray:
    """Through-thickness node coordinates: uniform in the NiTi, geometric in the MAE."""
    if h_N == 0.0:
        return np.linspace(0.0, 1.0, spec.nM + spec.nN + 1)
    yN = np.linspace(0.0, h_N, spec.nN + 1)
    dyN = h_N / spec.nN
    hM = 1.0 - h_N
    # choose the growth so that the first MAE cell is ≈ dyN, capped at size_ratio
    uniform = hM / spec.nM
    ratio = 1.0 if uniform <= dyN else min(spec.size_ratio, _growth_for(hM, spec.nM, dyN, spec.size_ratio))
    yM = h_N + graded_coordinates(hM, spec.nM, ratio)
    y = np.concatenate([yN, yM[1:]])
    y[-1] = 1.0
    return y


def _growth_for(total, n, first, cap):
    """Ratio last/first of n geometric cells summing to ``total`` whose first cell is ``first``."""
    if n == 1 or cap <= 1.0:
        return 1.0
    lo, hi = 1.0, cap
    for _ in range(60):
        mid = 0.5 * (lo + hi)
        q = mid ** (1.0 / (n - 1))
        s = first * (q ** n - 1.0) / (q - 1.0)
        lo, hi = (mid, hi) if s < total else (lo, mid)
    return 0.5 * (lo + hi)


def make_mesh(geometry: Geometry, level="default", pattern: str = "diag") -> tuple[MeshTri, MeshSpec]:
    """The cantilever mesh for ``geometry`` at a resolution level. Returns (mesh, spec)."""
    spec = MeshSpec.from_level(level)
    if 0.0 < geometry.h_N < MIN_NITI_THICKNESS:
        raise ParameterError(f"h_N = {geometry.h_N!r} is too thin to mesh; allowed: 0 (pure MAE) or "
                             f"[{MIN_NITI_THICKNESS:g}, 1)")
    x = graded_coordinates(geometry.length, spec.nx, spec.clamp_grading)
    y = y_coordinates(geometry.h_N, spec)
    if pattern == "x":
        mesh = MeshQuad.init_tensor(x, y).to_meshtri(style="x")
    else:
        mesh = MeshTri.init_tensor(x, y)
    return mesh, spec


def niti_elements(mesh: MeshTri, h_N: float) -> np.ndarray:
    """Boolean mask of the elements that lie in the NiTi layer (centroid below h_N)."""
    if h_N == 0.0:
        return np.zeros(mesh.t.shape[1], dtype=bool)
    yc = mesh.p[1, mesh.t].mean(axis=0)
    return yc < h_N
