"""Result records of an FE run (dimensionless: lengths in h, stresses in G_MAE, fields in sqrt(G/mu0))."""
from __future__ import annotations

import math
from dataclasses import asdict, dataclass, field

import numpy as np

from ..units import PAPER_SCALES, Scales


@dataclass
class StepRecord:
    """Outputs after one load step. Tip = end-face midpoint (x = l, y = h/2); rotation in radians."""

    stage: str
    step: int
    H: float
    field_angle: float
    Theta: float
    tip_ux: float
    tip_uy: float
    tip_rotation: float
    max_phase_strain_xx: float
    max_stress_intensity: float
    mean_phase_fraction: float
    newton_iterations: int
    residual: float
    cuts: int
    min_detF: float
    min_stretch_mae: float
    negative_pivots: int = -1

    def to_dict(self):
        return {k: (None if isinstance(v, float) and not math.isfinite(v) else v) for k, v in asdict(self).items()}


@dataclass
class NodalFields:
    """Final fields at mesh vertices (P1 view of the solution) for plotting and replay."""

    points: np.ndarray           # (nv, 2) reference coordinates
    triangles: np.ndarray        # (nt, 3)
    displacement: np.ndarray     # (nv, 2)
    stress_intensity: np.ndarray  # (nv,) element means averaged to vertices
    phase_strain_xx: np.ndarray  # (nv,)
    is_niti: np.ndarray          # (nt,) bool


@dataclass
class ProgramResult:
    """One run of a program. newton_iterations, assemblies, cuts and timing (seconds: assembly, constitutive,
    solve) count this run only; ``Cantilever.counters`` holds the totals over the Cantilever's lifetime."""

    model: object
    program: object
    history: list[StepRecord]
    stages: dict[str, StepRecord]
    reactions: dict
    fields: NodalFields
    final_state: object
    states: list = field(default_factory=list)
    dofs: int = 0
    wall_s: float = 0.0
    newton_iterations: int = 0
    assemblies: int = 0
    cuts: int = 0
    timing: dict = field(default_factory=dict)
    mesh_spec: object = None

    @property
    def max_phase_strain_xx(self) -> float:
        return max((r.max_phase_strain_xx for r in self.history), default=0.0)

    def to_dict(self, scales: Scales | None = PAPER_SCALES) -> dict:
        """JSON-ready summary in the paper's dimensionless units; stages also in SI for ``scales``.

        With ``scales`` (the model's: h and G_MAE, e.g. ``ModelFile.scales``) every stage carries ``tip_ux_mm``,
        ``tip_uy_mm``, ``tip_rotation_deg`` and ``H_kA_m`` next to the dimensionless values; None: dimensionless only.
        """
        si = {d["name"]: d for d in self.stages_si(scales)} if scales is not None else {}
        return {
            "units": "dimensionless (h = 1, G_MAE = 1, H in sqrt(G_MAE/mu0)); *_mm, *_deg, *_kA_m: SI at 'scales'",
            "scales": None if scales is None else {"h_mm": scales.h_m * 1e3, "G_MAE_kPa": scales.G_MAE_Pa / 1e3,
                                                   "field_unit_kA_m": scales.field_A_per_m / 1e3},
            "stages": [{"name": k, "tip_ux": v.tip_ux, "tip_uy": v.tip_uy, "tip_rotation": v.tip_rotation,
                        "H": v.H, "Theta": v.Theta, "max_phase_strain_xx": v.max_phase_strain_xx,
                        "max_stress_intensity": v.max_stress_intensity,
                        **{f: si[k][f] for f in ("tip_ux_mm", "tip_uy_mm", "tip_rotation_deg", "H_kA_m") if k in si}}
                       for k, v in self.stages.items()],
            "history": [r.to_dict() for r in self.history],
            "reactions": self.reactions,
            "max_phase_strain_xx": self.max_phase_strain_xx,
            "dofs": self.dofs,
            "newton_iterations": self.newton_iterations,
            "cuts": self.cuts,
            "wall_s": self.wall_s,
            "model": self.model.to_dict(),
            "program": self.program.to_dict(),
        }

    def stages_si(self, scales: Scales = PAPER_SCALES) -> list[dict]:
        """Stage tip displacements in mm and fields in kA/m."""
        return [{"name": k, "tip_ux_mm": scales.length_to_mm(v.tip_ux), "tip_uy_mm": scales.length_to_mm(v.tip_uy),
                 "tip_rotation_deg": math.degrees(v.tip_rotation), "H_kA_m": scales.field_to_kA_m(v.H),
                 "Theta_K": v.Theta} for k, v in self.stages.items()]
