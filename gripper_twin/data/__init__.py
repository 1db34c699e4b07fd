"""Where the shipped data lives: the trained models (``models/``) and the scenes (``envs/``).

In the repository they are the top-level folders ``models/`` and ``envs/``; an installed package (wheel or
``pip install .``) carries them as package data ``gripper_twin/data/models`` and ``gripper_twin/data/envs``
(``pyproject.toml`` maps the folders there). :func:`data_dir` is the one place that knows both layouts.
"""
from __future__ import annotations

from importlib import resources
from pathlib import Path

KINDS = ("models", "envs")


def data_dir(kind: str) -> Path:
    """The folder of shipped ``models`` or ``envs``: the installed package data if present, else the repository's
    top-level folder next to the package (a source checkout or an editable install)."""
    if kind not in KINDS:
        from ..errors import ParameterError

        raise ParameterError(f"data kind {kind!r}; allowed: {', '.join(KINDS)}")
    packaged = resources.files(__name__) / kind
    if packaged.is_dir():
        return Path(str(packaged))
    return Path(str(resources.files("gripper_twin"))).parent / kind
