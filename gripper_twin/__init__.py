"""gripper-twin: digital twin of a NiTi / magnetoactive-elastomer bi-layer soft gripper."""
__version__ = "0.1.0"

# `import gripper_twin` registers GripperTwin/Grasp-v0 and GripperTwin/GraspSwitch-v0 with gymnasium (a
# dependency; gymnasium and numpy only: mujoco and rerun are imported when an environment or a recording is made).
# It registers no CLI command: the command layer (gripper_twin.cli) is imported only by the console script.
from .env import register_envs as _register_envs  # noqa: E402,F401
