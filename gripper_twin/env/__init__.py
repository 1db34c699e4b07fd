"""Gymnasium environments of the gripper (:mod:`.grasp`), baseline controllers (:mod:`.baselines`), policies
(:mod:`.policies`), training (:mod:`.cem`, :mod:`.ppo`, :mod:`.training_output`; CLI in :mod:`.train`) and the
env benchmark (:mod:`.bench`).

Importing this package registers the ids (gymnasium and numpy only; no mujoco import):

* ``GripperTwin/Grasp-v0``: continuous field command in [-1, 1] of the maximum field;
* ``GripperTwin/GraspSwitch-v0``: discrete field 0 off, 1 on, 2 reversed.

``gym.make("gripper_twin.env:GripperTwin/Grasp-v0")`` imports this module first (useful in fresh processes).

Both are registered with ``max_episode_steps`` = :data:`MAX_EPISODE_STEPS` (90: the default schedule, 1.8 s, at
the default 20 ms per step), so ``gym.make`` adds gymnasium's ``TimeLimit`` and wrappers that need a known
horizon (``TimeAwareObservation``) accept the env. The env truncates by itself at the end of its schedule;
with another ``schedule`` or ``frame_skip`` pass ``max_episode_steps=env.unwrapped.n_steps`` (or -1: no
TimeLimit) to ``gym.make``, or the TimeLimit cuts the episode at 90 steps. No ``reward_threshold`` is
registered: the return does not decide success (``info["is_success"]`` does): a successful episode that
lifts late can score ≈ 6, while crushing the object at the end of a carried episode still scores ≈ 14.
"""
MAX_EPISODE_STEPS = 90

ENV_IDS = {
    "GripperTwin/Grasp-v0": "gripper_twin.env.grasp:GraspEnv",
    "GripperTwin/GraspSwitch-v0": "gripper_twin.env.grasp:GraspSwitchEnv",
}


def register_envs() -> None:
    """Register the ids with gymnasium (idempotent)."""
    import gymnasium

    for env_id, entry_point in ENV_IDS.items():
        if env_id not in gymnasium.registry:
            gymnasium.register(id=env_id, entry_point=entry_point, max_episode_steps=MAX_EPISODE_STEPS)


register_envs()
