"""Scenes: TOML files that say which effects to simulate (magnetic, thermal, contact, gravity,
large_deflection) and a phase schedule; :func:`run_scene` runs one with per-effect cost counters."""
from .schema import EFFECTS, Effects, Phase, SceneSpec, load_scene, parse_scene
from .run import SceneResult, SceneRuntime, run_scene, scene_design

__all__ = ["EFFECTS", "Effects", "Phase", "SceneSpec", "load_scene", "parse_scene", "SceneResult", "SceneRuntime",
           "run_scene", "scene_design"]
