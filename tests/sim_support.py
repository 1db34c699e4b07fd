"""Shared by the sim and env tests: a tiny FE surrogate of the paper's finger (built once, ~3 s), and the
offscreen-GL check of the rendering tests."""
from __future__ import annotations

import numpy as np
import pytest

from gripper_twin.surrogate import FingerDesign, Surrogate, SurrogateSpec, load
from gripper_twin.sim.render import ensure_offscreen_gl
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


def offscreen_gl_or_skip():
    """Skip (with the reason) only if no offscreen GL context can be made for a trivial model at all; an env
    that fails to render where this works fails its test."""
    import os

    import mujoco

    backend = ensure_offscreen_gl()   # MUJOCO_GL=egl unless set
    try:
        with mujoco.Renderer(mujoco.MjModel.from_xml_string("<mujoco><worldbody><geom size='1'/></worldbody></mujoco>"),
                             16, 16) as r:
            r.render()
    except Exception as e:  # noqa: BLE001 - any failure to get a context means: no GL here
        pytest.skip(f"no offscreen GL (MUJOCO_GL={os.environ.get('MUJOCO_GL', backend)}: {type(e).__name__}: {e}); "
                    "install Debian's libegl-mesa0 libgl1-mesa-dri (or libosmesa6 with MUJOCO_GL=osmesa)")
