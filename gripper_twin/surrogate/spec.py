"""What a surrogate table covers: the finger design and the grids of its three inputs.

Inputs (dimensionless, paper units):
  H_program  the field applied during the paper's programming protocol (field on at 313 K, cool to 293 K,
             field off); 0 = "not programmed" (cooled without field: straight martensite).
  retention  fraction of the programmed phase strain that remains after partial heating (eq. 4):
             r = (exp(a0 φ) − 1)/(exp(a0) − 1) for martensite fraction φ reached on heating; 1 = as programmed
             (martensite at 293 K), 0 = fully recovered (straight austenite above Af).
  H          the operating field (along +y in the finger's frame), both signs.
Outputs per point: tip (u_x, u_y, rotation), the mid-thickness centreline at fixed points, and the 3×3
tangent tip stiffness (inverse compliance from the FE tangent).
"""
from __future__ import annotations

import hashlib
import json
import math
from dataclasses import asdict, dataclass, field

import numpy as np

from ..errors import ParameterError, check_range
from ..fe.params import Geometry, MAEParams, Model, NiTiParams, SolverSettings


@dataclass(frozen=True)
class FingerDesign:
    """A finger: geometry, materials and FE settings (dimensionless)."""

    h_N: float = 0.1
    length: float = 10.0
    niti: NiTiParams = field(default_factory=NiTiParams)
    mae: MAEParams = field(default_factory=MAEParams)
    order: int = 2
    mesh: str = "default"
    steps: int = 8          # temperature-stage steps of the programming protocol
    field_steps: int = 2    # steps of each programming field ramp
    dimension: int = 2      # 2: plane strain (the table is per unit width); 3: the 3-D finger of this width
    width: float | None = None  # finger width / h; required (and only allowed) with dimension 3

    def __post_init__(self):
        Geometry(length=self.length, h_N=self.h_N, width=self.width)  # validates
        check_range("steps", self.steps, 1, 10000)
        check_range("field_steps", self.field_steps, 1, 10000)
        if self.dimension not in (2, 3):
            raise ParameterError(f"design dimension = {self.dimension!r}; allowed: 2, 3")
        if (self.dimension == 3) != (self.width is not None):
            raise ParameterError("design width: a 3-D design (dimension 3) needs a width > 0 (in h) and a 2-D one "
                                 f"(plane strain, per unit width) has none; got dimension {self.dimension}, width "
                                 f"{self.width!r}")
        if isinstance(self.mesh, list):
            object.__setattr__(self, "mesh", tuple(int(v) for v in self.mesh))

    @property
    def stiffness_basis(self) -> str:
        """What the table's stiffness and forces refer to: ``"per_width"`` (2-D: G_MAE·h^(a_i+a_j) per unit
        width, times a width for SI) or ``"total"`` (3-D: the whole finger of width ``width``, G_MAE·h^(1+a_i+a_j))."""
        return "total" if self.dimension == 3 else "per_width"

    def width_factor(self, width_m: float | None, h_m: float, what: str = "the finger") -> float:
        """The factor W that turns this table's stiffness into the whole finger's, in G_MAE·h^(1+a_i+a_j):
        per unit width (2-D) W = w/h of the finger ``width_m`` (required); a 3-D table is already for its own
        width, W = 1, and refuses another ``width_m`` (None: its own). Raises ParameterError (one line)."""
        if self.stiffness_basis == "per_width":
            if width_m is None:
                raise ParameterError(f"{what}: a plane-strain (2-D) surrogate table is per unit width; a finger width "
                                     "is needed to turn it into newtons")
            return width_m / h_m
        own = self.width * h_m
        if width_m is not None and not math.isclose(width_m, own, rel_tol=1e-6):
            raise ParameterError(f"{what}: width {width_m * 1e3:.6g} mm, but the 3-D surrogate table is for a "
                                 f"{own * 1e3:.6g} mm wide finger (its stiffness is the whole finger's, not per "
                                 "width); build a 3-D table for that width (gripper-twin surrogate build --model FILE "
                                 "--dimension 3 --width-mm W) or use a 2-D table")
        return 1.0

    def model(self) -> Model:
        return Model(geometry=Geometry(length=self.length, h_N=self.h_N, width=self.width), niti=self.niti,
                     mae=self.mae, solver=SolverSettings(order=self.order, mesh=self.mesh, dimension=self.dimension))

    def to_dict(self) -> dict:
        """As a dict; a 2-D design leaves out ``dimension`` and ``width`` (so 2-D tables and their column files
        keep the keys and hashes they had before 3-D designs existed)."""
        d = asdict(self)
        if isinstance(d["mesh"], tuple):
            d["mesh"] = list(d["mesh"])
        if self.dimension == 2:
            d.pop("dimension")
            d.pop("width")
        return d

    @classmethod
    def from_dict(cls, d: dict) -> "FingerDesign":
        d = dict(d)
        allowed = set(cls.__dataclass_fields__)
        bad = set(d) - allowed
        if bad:
            raise ParameterError(f"unknown design keys {sorted(bad)}; allowed: {sorted(allowed)}")
        if "niti" in d:
            d["niti"] = NiTiParams(**d["niti"])
        if "mae" in d:
            d["mae"] = MAEParams(**d["mae"])
        return cls(**d)


def retention_from_phi(a0: float, phi):
    """Eq. (4): fraction of phase strain left at martensite fraction φ after heating from φ0 = 1."""
    return np.expm1(a0 * np.asarray(phi, dtype=float)) / math.expm1(a0)


def phi_from_retention(a0: float, r):
    return np.log1p(np.asarray(r, dtype=float) * math.expm1(a0)) / a0


def heating_temperature(niti: NiTiParams, r: float) -> float:
    """Temperature (K) on the heating branch of eq. (1) at which the retention is r (κ = 0)."""
    phi = float(phi_from_retention(niti.a0, r))
    if phi >= 1.0:
        return niti.As
    if phi <= 0.0:
        return niti.Af + 10.0
    zeta = math.acos(1.0 - 2.0 * phi) / math.pi   # φ = ½(1 − cos πζ)
    return niti.As - (zeta - 1.0) * (niti.Af - niti.As)


@dataclass(frozen=True)
class SurrogateSpec:
    """Grids of the table. Defaults: H_program 0..0.2 (9), retention 0..1 (7, denser near 0 where the martensite
    fraction changes fastest with it), H −0.2..0.2 (41), 21 centreline points."""

    design: FingerDesign = field(default_factory=FingerDesign)
    H_program: tuple = tuple(np.round(np.linspace(0.0, 0.2, 9), 6))
    retention: tuple = (0.0, 0.1, 0.2, 0.35, 0.5, 0.75, 1.0)
    H: tuple = tuple(np.round(np.linspace(-0.2, 0.2, 41), 6))
    n_centreline: int = 21

    def __post_init__(self):
        for name in ("H_program", "retention", "H"):
            g = np.asarray(getattr(self, name), dtype=float)
            if g.ndim != 1 or g.size < 2 or np.any(np.diff(g) <= 0):
                raise ParameterError(f"{name} grid must be strictly increasing with at least 2 values, got {g.tolist()}")
            object.__setattr__(self, name, tuple(float(v) for v in g))
        if min(self.H_program) < 0:
            raise ParameterError("H_program grid must be >= 0 (the sign of the programming field is the finger's side)")
        if min(self.retention) < 0 or max(self.retention) > 1:
            raise ParameterError("retention grid must lie in [0, 1]")
        if not (min(self.H) < 0 < max(self.H)) or 0.0 not in self.H:
            raise ParameterError("H grid must contain 0 and both signs")
        check_range("n_centreline", self.n_centreline, 2, 1000)

    def to_dict(self) -> dict:
        return {"design": self.design.to_dict(), "H_program": list(self.H_program), "retention": list(self.retention),
                "H": list(self.H), "n_centreline": self.n_centreline}

    @classmethod
    def from_dict(cls, d: dict) -> "SurrogateSpec":
        d = dict(d)
        allowed = set(cls.__dataclass_fields__)
        bad = set(d) - allowed
        if bad:
            raise ParameterError(f"unknown surrogate spec keys {sorted(bad)}; allowed: {sorted(allowed)}")
        if "design" in d:
            d["design"] = FingerDesign.from_dict(d["design"])
        return cls(**d)

    def column_key(self) -> str:
        """Hash of what determines one FE column's numbers (not the programming or retention grids)."""
        d = {"design": self.design.to_dict(), "H": list(self.H), "n_centreline": self.n_centreline}
        return hashlib.sha256(json.dumps(d, sort_keys=True).encode()).hexdigest()[:16]

    def key(self) -> str:
        """Hash of everything that determines the table's numbers."""
        return hashlib.sha256(json.dumps(self.to_dict(), sort_keys=True).encode()).hexdigest()[:16]
