"""Scales between the paper's dimensionless units (h = 1, G_MAE = 1) and SI.

Dimensionless quantities (paper §2.3, eq. 8):
  length  x̄ = x / h
  stress  σ̄ = σ / G_MAE
  field   H̄ = sqrt(mu0 / G_MAE) · H           (same for M_r)
  force per unit width  f̄ = f / (G_MAE · h)    (plane strain: per unit out-of-plane width)

The defaults are the paper's §4: G_MAE = 1 MPa and h = 5 mm, so H̄ = 0.1 ↔ 89.2 kA/m.
"""
from __future__ import annotations

import math
from dataclasses import dataclass

from .errors import check_range

MU0 = 4e-7 * math.pi  # magnetic constant, T·m/A


@dataclass(frozen=True)
class Scales:
    """SI scales: ``G_MAE_Pa`` shear modulus of the MAE (Pa), ``h_m`` finger thickness (m)."""

    G_MAE_Pa: float = 1.0e6
    h_m: float = 5.0e-3

    def __post_init__(self):
        check_range("G_MAE_Pa", self.G_MAE_Pa, 0, None, lo_open=True, unit="Pa")
        check_range("h_m", self.h_m, 0, None, lo_open=True, unit="m")

    @property
    def field_A_per_m(self) -> float:
        """SI field (A/m) of one dimensionless field unit: sqrt(G_MAE / mu0)."""
        return math.sqrt(self.G_MAE_Pa / MU0)

    def field_to_kA_m(self, H_bar: float) -> float:
        return H_bar * self.field_A_per_m / 1e3

    def field_from_kA_m(self, H_kA_m: float) -> float:
        return H_kA_m * 1e3 / self.field_A_per_m

    def length_to_mm(self, x_bar: float) -> float:
        return x_bar * self.h_m * 1e3

    def length_from_mm(self, x_mm: float) -> float:
        return x_mm / (self.h_m * 1e3)

    def stress_to_MPa(self, s_bar: float) -> float:
        return s_bar * self.G_MAE_Pa / 1e6

    def force_per_width_to_N_per_m(self, f_bar: float) -> float:
        return f_bar * self.G_MAE_Pa * self.h_m

    def force_to_N(self, f_bar: float, width_m: float) -> float:
        """Force (N) on a finger of out-of-plane width ``width_m`` from a dimensionless force per width."""
        return self.force_per_width_to_N_per_m(f_bar) * width_m

    def force_per_width_from_N(self, f_N: float, width_m: float) -> float:
        return f_N / (width_m * self.G_MAE_Pa * self.h_m)


PAPER_SCALES = Scales()
