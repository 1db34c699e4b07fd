"""Named accuracy presets: points of the measured accuracy-vs-time Pareto front (``gripper-twin bench accuracy``).

Each preset fixes the element order, the mesh level and the load steps of the paper's program; the
tolerance is the tip-deflection error (cooled and field-off stages, relative to the reference solution)
that the preset was measured to stay below for the paper's case (h_N = 0.1, H0 = 0.1).
"""
from __future__ import annotations

from dataclasses import dataclass

from ..errors import ParameterError


@dataclass(frozen=True)
class AccuracyPreset:
    name: str
    order: int
    mesh: str
    steps: int          # steps of the temperature stages (path dependent)
    field_steps: int    # steps of the field ramps (path independent at constant temperature)
    target_error: float  # relative tip-deflection error bound it was chosen for


ACCURACY_PRESETS: dict[str, AccuracyPreset] = {
    "draft": AccuracyPreset("draft", 2, "coarse", 4, 1, 0.05),
    "default": AccuracyPreset("default", 2, "default", 8, 2, 0.01),
    "fine": AccuracyPreset("fine", 2, "fine", 20, 2, 0.002),
}


def accuracy_preset(name: str) -> AccuracyPreset:
    if name not in ACCURACY_PRESETS:
        raise ParameterError(f"accuracy = {name!r}; allowed: {', '.join(ACCURACY_PRESETS)}")
    return ACCURACY_PRESETS[name]
