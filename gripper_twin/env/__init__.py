"""Gymnasium environments of the gripper (:mod:`.grasp`), baseline controllers (:mod:`.baselines`), policies
(:mod:`.policies`), training (:mod:`.cem`, :mod:`.ppo`, :mod:`.training_output`; CLI in :mod:`.train`) and the
env benchmark (:mod:`.bench`).

Importing this package registers the ids (gymnasium and numpy only; no mujoco import):

* ``GripperTwin/Grasp-v0``: continuous field command in [-1, 1] of the maximum field;
* ``GripperTwin/GraspSwitch-v0``: discrete field 0 off, 1 on, 2 reversed.

``gym.make("gripper_twin.env:GripperTwin/Grasp-v0")`` imports this module first (useful in fresh processes).
"""
ENV_IDS = {
    "GripperTwin/Grasp-v0": "gripper_twin.env.grasp:GraspEnv",
    "GripperTwin/GraspSwitch-v0": "gripper_twin.env.grasp:GraspSwitchEnv",
}


def register_envs() -> None:
    """Register the ids with gymnasium (idempotent)."""
    import gymnasium

    for env_id, entry_point in ENV_IDS.items():
        if env_id not in gymnasium.registry:
            gymnasium.register(id=env_id, entry_point=entry_point)


register_envs()
