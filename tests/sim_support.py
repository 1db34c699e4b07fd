"""Shared fixture of the tests/test_sim_*.py modules: a tiny FE surrogate of the paper's finger (built once, ~3 s)."""
from __future__ import annotations

import numpy as np
import pytest

from gripper_twin.surrogate import FingerDesign, Surrogate, SurrogateSpec, load
from gripper_twin.surrogate import build as build_mod

TINY = SurrogateSpec(design=FingerDesign(mesh=(12, 2, 3), steps=3, field_steps=1), H_program=(0.0, 0.1),
                     retention=(0.0, 1.0), H=tuple(np.round(np.linspace(-0.2, 0.2, 9), 6)), n_centreline=11)
_CACHE: dict = {}


@pytest.fixture(scope="module")
def tiny_sur(tmp_path_factory):
    if "sur" not in _CACHE:
        out = tmp_path_factory.mktemp("sim_sur")
        build_mod.build(TINY, out, workers=1, progress=False, log=lambda *a: None)
        _CACHE["sur"] = Surrogate(load(out))
    return _CACHE["sur"]
