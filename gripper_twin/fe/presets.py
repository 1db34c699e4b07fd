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


# measured by `gripper-twin bench accuracy` (reference: P2 on mesh xfine, steps extrapolated; see README),
# re-measured with the finite-rotation completion of issue 17 round 3 (same errors; CPU time on the shared
# 2-core machine):
#   draft   P2 coarse, 4 + 1 steps:   max tip error 2.2 % (bound 4.4 %), 0.18 s CPU, 26 Newton iterations
#   default P2 medium, 10 + 2 steps:  max tip error 0.38 % (bound 0.74 %), the cheapest robust point < 1 %, 1.16 s,
#                                     53 Newton iterations
#   fine    P2 fine, 10 + 2 steps:    max tip error 0.17 % (bound 0.48 %), 1.99 s, 55 Newton iterations
# (field-ramp steps do not change the result: at constant temperature nothing transforms)
ACCURACY_PRESETS: dict[str, AccuracyPreset] = {
    "draft": AccuracyPreset("draft", 2, "coarse", 4, 1, 0.05),
    "default": AccuracyPreset("default", 2, "medium", 10, 2, 0.01),
    "fine": AccuracyPreset("fine", 2, "fine", 10, 2, 0.005),
}


def accuracy_preset(name: str) -> AccuracyPreset:
    if name not in ACCURACY_PRESETS:
        raise ParameterError(f"accuracy = {name!r}; allowed: {', '.join(ACCURACY_PRESETS)}")
    return ACCURACY_PRESETS[name]
