"""What the paper study computes (:class:`PaperConfig`) and the numbers the paper states (:data:`PAPER`)."""
from __future__ import annotations

import os
from dataclasses import dataclass, replace

from ..errors import ParameterError

# the numbers the paper states in §3
PAPER = {
    "H0": 0.1,
    "fig5_max_phase_strain_xx": 0.016,
    "fig7_in_field_max": 5.5,
    "fig7_in_field_h_N": 0.088,
    "fig7_field_off_max": 4.6,
    "fig7_field_off_h_N": 0.106,
}

STAGES = ("field_on", "cooled", "field_off")


# ------------------------------------------------------------------------------------------ configuration

@dataclass(frozen=True)
class PaperConfig:
    """What to compute. ``mesh`` is a level name of :data:`gripper_twin.fe.mesh.MESH_LEVELS` or (nx, nN, nM)."""

    mesh: object = "default"
    steps: int = 10                      # load steps per stage (the paper's k is not stated)
    H: float = 0.1                       # programming field of Figs. 4–7 and 9
    h_N: float = 0.1                     # NiTi thickness of Figs. 4, 5, 8, 9
    fig6_h_N: tuple = (0.05, 0.1, 0.15, 0.2, 0.3)
    sweep_h_N: tuple = (0.02, 0.04, 0.06, 0.08, 0.1, 0.12, 0.14, 0.17, 0.2, 0.25, 0.3, 0.4)
    sweep_H: tuple = (0.0, 0.025, 0.05, 0.075, 0.1, 0.125, 0.15)
    fig5_meshes: tuple = ("default", "medium", "fine")
    fig9_meshes: tuple = ("coarse", "draft", "default", "medium", "fine", "xfine")
    xatol: float = 1e-3                  # h_N tolerance of the bounded optimisation (Fig. 7 maxima)
    jobs: int = 2
    quick: bool = False

    def __post_init__(self):
        if int(self.steps) != self.steps or not 1 <= self.steps <= 1000:
            raise ParameterError(f"steps = {self.steps!r} is outside the allowed range [1, 1000]")
        if int(self.jobs) != self.jobs or not 1 <= self.jobs <= 256:
            raise ParameterError(f"jobs = {self.jobs!r} is outside the allowed range [1, 256]")
        if not 0 < self.xatol <= 0.05:
            raise ParameterError(f"xatol = {self.xatol!r} is outside the allowed range (0, 0.05]")
        if len(self.sweep_h_N) < 3:
            raise ParameterError("sweep_h_N needs at least 3 values")


def make_config(quick: bool = False, mesh=None, steps: int | None = None, jobs: int | None = None) -> PaperConfig:
    """The default configuration, or the quick one (coarse mesh, few points: a smoke test in well under a minute).

    An explicit ``mesh`` sets the working mesh and the three Fig. 5 levels (it and the next two finer levels).
    """
    from ..fe.mesh import MESH_LEVELS, MeshSpec

    if quick:
        cfg = PaperConfig(mesh="coarse", steps=5, fig6_h_N=(0.05, 0.1, 0.2, 0.3), sweep_h_N=(0.05, 0.1, 0.15, 0.2, 0.3),
                          sweep_H=(0.05, 0.1, 0.15), fig5_meshes=("coarse", "draft", "default"),
                          fig9_meshes=("coarse", "draft", "default"), xatol=5e-3, quick=True)
    else:
        cfg = PaperConfig()
    if mesh is not None:
        if isinstance(mesh, str) and "," in mesh:
            try:
                mesh = tuple(int(v) for v in mesh.split(","))
            except ValueError:
                raise ParameterError(f"mesh = {mesh!r}; expected a level name or nx,nN,nM") from None
        MeshSpec.from_level(mesh)  # validates
        levels = list(MESH_LEVELS)
        if isinstance(mesh, str):
            i = levels.index(mesh)
            fig5 = tuple(levels[i:i + 3]) if i + 3 <= len(levels) else tuple(levels[-3:])
        else:
            nx, nN, nM = mesh
            fig5 = (tuple(mesh), (nx * 3 // 2, nN + 1, nM + 2), (nx * 2, nN * 2, nM * 2))
        cfg = replace(cfg, mesh=mesh, fig5_meshes=fig5)
    if steps is not None:
        cfg = replace(cfg, steps=int(steps))
    cfg = replace(cfg, jobs=int(jobs) if jobs is not None else max(1, min(2, os.cpu_count() or 1)))
    return cfg


def mesh_label(mesh) -> str:
    """A mesh level name, or "nxxnNxnM"."""
    return mesh if isinstance(mesh, str) else "x".join(str(int(v)) for v in mesh)

