"""Offscreen rendering of a gripper scene to PNG (MUJOCO_GL=egl or osmesa; no display needed).

Debian packages: ``libegl-mesa0 libgl1-mesa-dri`` for EGL (default here) or ``libosmesa6`` for OSMesa.
MUJOCO_GL must be set before mujoco creates a GL context; :func:`ensure_offscreen_gl` sets it to ``egl``
if unset (call it before the first render).
"""
from __future__ import annotations

import os
from pathlib import Path

import numpy as np

from ..io import atomic_write_bytes, save_figure


def ensure_offscreen_gl(default: str = "egl") -> str:
    """Select an offscreen GL backend (MUJOCO_GL, default ``egl``), also when mujoco is already imported.

    mujoco reads MUJOCO_GL once, when its GL-context module is imported (usually with ``import mujoco``);
    if that chose GLFW (no MUJOCO_GL set) and there is no display, the context class is swapped for the
    EGL/OSMesa one here, before the first renderer is made.
    """
    backend = os.environ.setdefault("MUJOCO_GL", default).lower()
    if backend in ("egl", "osmesa"):
        os.environ.setdefault("PYOPENGL_PLATFORM", backend)
    import sys

    gl = sys.modules.get("mujoco.rendering.classic.gl_context")
    if gl is not None and backend in ("egl", "osmesa") and getattr(gl, "_MUJOCO_GL", "") != backend:
        if backend == "egl":
            from mujoco.egl import GLContext
        else:
            from mujoco.osmesa import GLContext
        gl.GLContext = GLContext
        gl._MUJOCO_GL = backend
    return backend


def render(model, data, camera: str = "front", width: int = 960, height: int = 720, show_contacts: bool = True,
           show_forces: bool = False) -> np.ndarray:
    """RGB image (height, width, 3) uint8 of the current state."""
    ensure_offscreen_gl()
    import mujoco

    opt = mujoco.MjvOption()
    if show_contacts:
        opt.flags[mujoco.mjtVisFlag.mjVIS_CONTACTPOINT] = True
    if show_forces:
        opt.flags[mujoco.mjtVisFlag.mjVIS_CONTACTFORCE] = True
    with mujoco.Renderer(model, height, width) as r:
        r.update_scene(data, camera=camera, scene_option=opt)
        return r.render().copy()


def save_png(img: np.ndarray, path) -> Path:
    """Write an RGB uint8 image as PNG (matplotlib, already a dependency), atomically."""
    import io

    import matplotlib

    matplotlib.use("Agg", force=False)
    import matplotlib.image as mpimg

    path = Path(path)
    buf = io.BytesIO()
    mpimg.imsave(buf, img, format="png")
    atomic_write_bytes(path, buf.getvalue())
    return path


def panel(images: list[np.ndarray], labels: list[str], path, title: str | None = None) -> Path:
    """Side-by-side panel of images with captions (matplotlib)."""
    import matplotlib

    matplotlib.use("Agg", force=False)
    import matplotlib.pyplot as plt

    n = len(images)
    h, w = images[0].shape[:2]
    fig, axes = plt.subplots(1, n, figsize=(4.2 * n, 4.2 * h / w + 0.5), dpi=150)
    axes = np.atleast_1d(axes)
    for ax, im, lab in zip(axes, images, labels):
        ax.imshow(im)
        ax.set_title(lab, fontsize=10)
        ax.axis("off")
    if title:
        fig.suptitle(title, fontsize=11)
    return save_figure(fig, path)


def render_grasp_figure(design=None, surrogate=None, path="docs/grasp.png", H_grip_kA_m: float = 90.0,
                        width: int = 720, height: int = 720) -> Path:
    """Two views of the paper's gripper: programmed without field, and closed on the object at H_grip."""
    ensure_offscreen_gl()
    from .contact import grasp
    from .simulator import GripperSim

    sim = GripperSim(design, surrogate)
    sim.settle(max_time_s=0.2)
    img_open = render(sim.model, sim.data, "front", width, height)
    res = grasp(sim=sim, H_grip_kA_m=H_grip_kA_m, log=None)
    img_closed = render(sim.model, sim.data, "front", width, height, show_forces=True)
    img_persp = render(sim.model, sim.data, "perspective", width, height)
    d = sim.design
    title = (f"NiTi/MAE bi-layer gripper (paper §4, Fig. 10) in MuJoCo: fingers {d.finger.length_m * 1e3:g}×"
             f"{d.finger.thickness_m * 1e3:g}×{d.finger.width_m * 1e3:g} mm, N = {d.segments} segments, programmed at "
             f"{sim.scales.field_to_kA_m(sim.coupling.H_program):.0f} kA/m")
    labels = ["programmed, no field",
              f"{H_grip_kA_m:g} kA/m: grip {res.grip_force_N:.2f} N/finger, " + ("held" if res.held else "not held"),
              f"perspective ({d.object.mass_kg * 1e3:g} g {d.object.shape}, μ = {d.object.friction:g})"]
    return panel([img_open, img_closed, img_persp], labels, path, title)
