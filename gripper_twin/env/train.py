"""Training on the grasp envs: a dependency-free cross-entropy method (numpy, :mod:`.cem`) and Stable-Baselines3
PPO (optional, :mod:`.ppo`), with the policies in :mod:`.policies` and the log and learning curve in
:mod:`.training_output`; their public names are re-exported here.

* **CEM** (:func:`train_cem`): a diagonal Gaussian over the 23 parameters of :class:`TanhPolicy` (a grip map
  and a release map of 7 normalised observation entries plus the force ratio and a contact flag, biases per
  schedule phase, then tanh), refitted to the elite of each iteration's population.
* **PPO** (:func:`train_ppo`): Stable-Baselines3 (needs ``stable-baselines3`` and ``torch``).

Both write ``policy.npz`` / ``policy.zip``, ``learning_curve.png`` and ``train_log.json`` to ``--out``;
``gripper-twin evaluate --policy FILE`` reads either (:func:`load_trained`).
"""
from __future__ import annotations

from .cem import ScoringPool, train_cem  # noqa: F401
from .policies import FEATURES, OBS_OFFSET, OBS_SCALE, TRAIN_SEEDS, SB3Policy, TanhPolicy, load_trained  # noqa: F401
from .ppo import train_ppo  # noqa: F401
from .training_output import plot_curve, write_train_log  # noqa: F401
