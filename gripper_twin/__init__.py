"""gripper-twin: digital twin of a NiTi / magnetoactive-elastomer bi-layer soft gripper."""
__version__ = "0.1.0"

# `import gripper_twin` registers GripperTwin/Grasp-v0 and GripperTwin/GraspSwitch-v0 with gymnasium
# (gymnasium only; mujoco and rerun are imported when an environment or a recording is made)
try:
    from .env import register_envs as _register_envs
except ImportError:  # pragma: no cover - gymnasium not installed
    _register_envs = None
