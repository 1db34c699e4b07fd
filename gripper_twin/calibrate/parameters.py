"""The fitted parameters: model-file keys, their start values, bounds and the fit coordinate.

A positive range is fitted in log space (x = ln p: relative steps, products and ratios are linear), any other
range scaled by its bounds (x = (p - lo) / (hi - lo)). Default bounds: x/÷ 3 around the start value.
"""
from __future__ import annotations

import math
from dataclasses import dataclass

from ..errors import ParameterError
from ..model_file import MODEL_KEYS, NUMERIC_KEYS, ModelFile, si_values

DEFAULT_FACTOR = 3.0


@dataclass(frozen=True)
class Parameter:
    key: str
    start: float
    lo: float
    hi: float

    @property
    def log(self) -> bool:
        return self.lo > 0

    def to_x(self, p: float) -> float:
        return math.log(p) if self.log else (p - self.lo) / (self.hi - self.lo)

    def from_x(self, x: float) -> float:
        return math.exp(x) if self.log else self.lo + x * (self.hi - self.lo)


def parameters(mf: ModelFile, names: list[str], bounds: dict | None = None) -> list[Parameter]:
    """Check ``names`` against the model file and give each its start value and bounds (``bounds`` over
    the file's [bounds] over the default)."""
    if not names:
        raise ParameterError("--fit: name at least one model-file key, e.g. mae.shear_modulus_kPa")
    values = si_values(mf.model, mf.scales)
    out = []
    for n in names:
        if n not in MODEL_KEYS:
            import difflib

            near = difflib.get_close_matches(n, NUMERIC_KEYS, n=1, cutoff=0.5)
            hint = f"did you mean {near[0]}? " if near else ""
            raise ParameterError(f"--fit {n}: not a model-file key; {hint}allowed: {', '.join(NUMERIC_KEYS)}")
        if n not in NUMERIC_KEYS or not math.isfinite(values[n]):
            raise ParameterError(f"--fit {n}: not a finite number of this model file; allowed: {', '.join(NUMERIC_KEYS)}")
        if n in [p.key for p in out]:
            raise ParameterError(f"--fit {n}: named twice")
        p0 = values[n]
        b = (bounds or {}).get(n) or mf.bounds.get(n)
        if b is None:
            if p0 == 0:
                raise ParameterError(f"--fit {n}: start value 0 has no default range; give bounds.{n} = [lo, hi] "
                                     "in the model file")
            lo, hi = sorted((p0 / DEFAULT_FACTOR, p0 * DEFAULT_FACTOR))
        else:
            lo, hi = (float(v) for v in b)
        if not lo < hi or not lo <= p0 <= hi:
            raise ParameterError(f"bounds of {n} = [{lo:g}, {hi:g}] exclude the start value {p0:g}")
        out.append(Parameter(n, p0, lo, hi))
    return out


def held_with(mf: ModelFile, names: list[str]) -> dict:
    """Overrides that keep the MAE Poisson ratio when its shear modulus is fitted (otherwise a fixed Lamé or
    bulk modulus in kPa would change the Poisson ratio with G)."""
    fits_G = any(n.startswith("mae.shear_modulus") for n in names)
    fits_K = any(n.startswith(("mae.bulk_modulus", "mae.lame", "mae.poisson")) for n in names)
    if fits_G and not fits_K:
        return {"mae.poisson": si_values(mf.model, mf.scales)["mae.poisson"]}
    return {}
