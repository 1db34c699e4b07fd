"""Structured hexahedral (or tetrahedral) mesh of the finite-width bi-layer finger, graded toward the NiTi
layer, the clamp and the free side face.

Coordinates in h: 0 <= x <= l (clamp at x = 0), NiTi 0 <= y <= h_N, MAE h_N <= y <= 1, and across the width
0 <= z <= w/2 (half model, symmetry plane z = 0 at mid-width) or −w/2 <= z <= w/2 (full width). Through the
thickness and along x the grading is the 2-D mesh's (:mod:`.mesh`); across the width the cells shrink toward
the free side face (ratio ``edge_grading``), where the anticlastic bending of a wide finger concentrates.
"""
from __future__ import annotations

import dataclasses
import math
from dataclasses import dataclass

import numpy as np
from skfem import MeshHex, MeshTet

from ..errors import ParameterError
from .mesh import MIN_NITI_THICKNESS, MeshSpec, graded_coordinates, grading_for_first_cell, y_coordinates
from .params import Geometry

# name: (nx, nN, nM, nz) = cells along the length, through the NiTi, through the MAE, across the half-width
# (nz for a half-width up to 1 h; wider fingers get nz·sqrt(w/2h) cells, at most 4 nz, see make_mesh3d).
# Tip error of the paper's program at w = 2 h with the default element (20-node hexahedra, reduced
# integration) against a 27-node (40, 3, 5, 3) reference (python -m gripper_twin.bench.fe3d elements_reduced;
# README): draft 1.07 %, medium 0.37 %, fine 0.37 %, xfine 0.16 %.
MESH_LEVELS_3D: dict[str, tuple[int, int, int, int]] = {
    "coarse": (8, 1, 1, 1),
    "draft": (10, 1, 2, 1),
    "default": (12, 1, 2, 1),
    "medium": (16, 1, 3, 1),
    "fine": (20, 2, 3, 2),
    "xfine": (28, 2, 4, 2),
    "xxfine": (40, 3, 5, 3),
}

ELEMENTS_3D = ("hex20", "hex20r", "hex2", "tet2")

#: shortest cell along x at the clamp (in h) that make_mesh3d grades to (MeshSpec3D.min_clamp_cell; 0: none).
#: The SVK MAE's compressive stretch at the clamped top corner falls as that cell shrinks (the corner is
#: singular; README "The 3-D finger", clamped corner): every measured run with a clamp cell of 0.044 h or more
#: converged (2-D P2, 3-D with the thin cells fully integrated), runs at 0.030–0.043 h were refused in cooling.
#: Only meshes finer than the levels reach it (xxfine's clamp cell: 0.074 h, the 50k mesh (67, 4, 6, 5): 0.044 h).
MIN_CLAMP_CELL = 0.04


@dataclass(frozen=True)
class MeshSpec3D:
    nx: int
    nN: int
    nM: int
    nz: int
    size_ratio: float = 10.0     # MAE: largest / smallest cell height (as in 2-D)
    clamp_grading: float = 8.0   # along x: largest / smallest cell length (2-D: 2; 3-D clamp layer, see README)
    edge_grading: float = 2.0    # across the width: cell at mid-width / cell at the side face
    scale_nz: bool = False       # nz is for a half-width of 1 h: grow it with the width (levels, 3-tuples)
    min_clamp_cell: float = MIN_CLAMP_CELL   # in h: the clamp grading is lowered so the first cell is no shorter

    @classmethod
    def from_level(cls, level) -> "MeshSpec3D":
        if isinstance(level, MeshSpec3D):
            return level
        if isinstance(level, str) and "," in level:   # the CLI's --mesh nx,nN,nM,nz
            try:
                level = tuple(int(v) for v in level.split(","))
            except ValueError:
                raise ParameterError(f"mesh {level!r}: expected a 3-D level name or nx,nN,nM,nz integers") from None
        if isinstance(level, str):
            if level not in MESH_LEVELS_3D:
                raise ParameterError(f"mesh = {level!r}; allowed 3-D levels: {', '.join(MESH_LEVELS_3D)} "
                                     "or a tuple (nx, nN, nM, nz)")
            return cls(*MESH_LEVELS_3D[level], scale_nz=True)
        try:
            vals = tuple(int(v) for v in level)
            if len(vals) not in (3, 4) or any(int(v) != v for v in level):
                raise ValueError
        except (TypeError, ValueError):
            raise ParameterError(f"mesh = {level!r}; expected a 3-D level name, (nx, nN, nM, nz) or (nx, nN, nM) "
                                 "(then nz = 1 up to w = 2 h, growing like sqrt(w/2h))") from None
        for n, v in zip(("nx", "nN", "nM", "nz"), vals):
            if v < 1 or v > 500:
                raise ParameterError(f"mesh {n} = {v} is outside the allowed range [1, 500]")
        if len(vals) == 3:   # a 2-D mesh spec: the width resolution follows the levels' rule
            return cls(*vals, 1, scale_nz=True)
        return cls(*vals)

    def plane(self) -> MeshSpec:
        """The 2-D spec of the x–y grid (same grading through the thickness and along x)."""
        return MeshSpec(self.nx, self.nN, self.nM, self.size_ratio, self.clamp_grading)


def z_coordinates(width: float, spec: MeshSpec3D, half: bool = True) -> np.ndarray:
    """Across-width node coordinates: 0..w/2 (half) or −w/2..w/2, cells shrinking toward the side face."""
    zh = graded_coordinates(0.5 * width, spec.nz, 1.0 / spec.edge_grading)
    if half:
        return zh
    return np.concatenate([-zh[::-1], zh[1:]])


def make_mesh3d(geometry: Geometry, level="default", element: str = "hex20r", half: bool = True):
    """The finger mesh for ``geometry`` (width required). Returns (mesh, spec): MeshHex or, for "tet2",
    MeshTet on the same grid (each cell split into tetrahedra by scikit-fem's tensor constructor)."""
    if geometry.width is None:
        raise ParameterError("the 3-D finger needs a width: Geometry.width (in h) must be a number > 0, not None")
    if element not in ELEMENTS_3D:
        raise ParameterError(f"element = {element!r}; allowed: {', '.join(map(repr, ELEMENTS_3D))}")
    spec = MeshSpec3D.from_level(level)
    if 0.0 < geometry.h_N < MIN_NITI_THICKNESS:
        raise ParameterError(f"h_N = {geometry.h_N!r} is too thin to mesh; allowed: 0 (pure MAE) or "
                             f"[{MIN_NITI_THICKNESS:g}, 1)")
    if spec.scale_nz and geometry.width > 2.0:   # a level's nz is for a half-width up to 1 h
        nz = min(4 * spec.nz, int(math.ceil(spec.nz * math.sqrt(0.5 * geometry.width))))
        spec = dataclasses.replace(spec, nz=nz)
    spec = _clamp_floor(geometry.length, spec)
    x = graded_coordinates(geometry.length, spec.nx, spec.clamp_grading)
    y = y_coordinates(geometry.h_N, spec.plane())
    z = z_coordinates(geometry.width, spec, half)
    cls = MeshTet if element == "tet2" else MeshHex
    return cls.init_tensor(x, y, z), spec


def _clamp_floor(length: float, spec: MeshSpec3D) -> MeshSpec3D:
    """``spec`` with its clamp grading lowered (toward uniform) so that the first cell along x is at least
    ``spec.min_clamp_cell`` (unchanged if it already is; uniform if even uniform cells are shorter)."""
    floor = spec.min_clamp_cell
    if floor <= 0.0 or spec.nx == 1 or graded_coordinates(length, spec.nx, spec.clamp_grading)[1] >= floor:
        return spec
    return dataclasses.replace(spec, clamp_grading=grading_for_first_cell(length, spec.nx, floor, spec.clamp_grading))
