"""Package data: the shipped trained models (``models/``) and scenes (``envs/``) of an installed package.

In the repository they are the top-level folders ``models/`` and ``envs/``; ``pyproject.toml`` installs them as
``gripper_twin/data/models`` and ``gripper_twin/data/envs``. :func:`gripper_twin.io.data_path` is the one lookup
that knows both layouts.
"""
