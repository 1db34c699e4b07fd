"""MuJoCo gripper: two surrogate-driven bi-layer fingers, contact forces on a gripped object, validation.

Modules: :mod:`design` (SI dataclasses), :mod:`chain` (hinge-chain layout and centreline fit),
:mod:`mjcf` (MJCF generation), :mod:`coupling` (surrogate → rest angles, stiffness, damping),
:mod:`simulator` (model + data + coupling), :mod:`contact` (contact forces, :func:`grasp`),
:mod:`validate` (MuJoCo vs FE), :mod:`contact_validation` (MuJoCo's grip force vs FE contact), :mod:`bench`
(speed), :mod:`render` (offscreen PNG).
"""
from .design import FingerSpec, GripperDesign, ObjectSpec, load_design

__all__ = ["FingerSpec", "GripperDesign", "ObjectSpec", "load_design", "build_scene", "load_scene", "GripperSim",
           "grasp"]


def __getattr__(name):
    if name in ("build_scene", "load_scene"):
        from . import mjcf

        return getattr(mjcf, name)
    if name == "GripperSim":
        from .simulator import GripperSim

        return GripperSim
    if name == "grasp":
        from .contact import grasp

        return grasp
    raise AttributeError(name)
