"""Recording hook of :func:`gripper_twin.sim.contact.grasp` (the rerun module plugs in here).

A recorder is any object with three methods, called by ``grasp``:

* ``begin(sim)`` once, after the gripper is programmed (``sim``: :class:`~gripper_twin.sim.simulator.GripperSim`,
  with ``sim.model``, ``sim.data``, ``sim.H``, ``sim.scene``);
* ``log(sim, phase)`` after every control step (phase: "programmed", "closing", "release", "hold");
* ``end(sim, result)`` once, with the :class:`~gripper_twin.sim.contact.GraspResult`.

:class:`TrajectoryRecorder` keeps arrays in memory (time, field, qpos, per-finger contact forces). The CLI's
``--rrd FILE`` asks :func:`make_recorder` for the recorder named by ``RERUN_RECORDER`` (module:factory, called
with the output path or an ``rr.RecordingStream``): :class:`RerunGraspRecorder`, an adapter to :class:`gripper_twin.replay.sim.SimRecorder`;
if that module or rerun is missing it says so before the run starts.
"""
from __future__ import annotations

import importlib

import numpy as np

from ..errors import ParameterError

RERUN_RECORDER = "gripper_twin.sim.recording:RerunGraspRecorder"


class TrajectoryRecorder:
    """In-memory recording: ``t``, ``H`` (dimensionless), ``qpos``, ``normal_N`` per finger, ``phase``."""

    def __init__(self, every: int = 1):
        self.every = max(1, int(every))
        self.t, self.H, self.qpos, self.phase = [], [], [], []
        self.normal_N: dict[str, list] = {}
        self.result = None
        self._n = 0
        self._reader = None

    def begin(self, sim):
        from .contact import ContactReader

        self._reader = ContactReader(sim.model, sim.fingers)
        self.normal_N = {F: [] for F in sim.fingers}

    def log(self, sim, phase: str):
        self._n += 1
        if self._n % self.every:
            return
        self.t.append(float(sim.data.time))
        self.H.append(float(sim.H))
        self.qpos.append(sim.data.qpos.copy())
        self.phase.append(phase)
        for F, fc in self._reader.read(sim.data).items():
            self.normal_N[F].append(fc.normal_N)

    def end(self, sim, result):
        self.result = result

    def arrays(self) -> dict:
        return {"t": np.array(self.t), "H": np.array(self.H), "qpos": np.array(self.qpos),
                "phase": np.array(self.phase), **{f"normal_N_{F}": np.array(v) for F, v in self.normal_N.items()}}


def make_recorder(path, spec: str = RERUN_RECORDER):
    """The rerun recorder writing ``path`` (factory ``module:name`` called with the path)."""
    mod, _, name = spec.partition(":")
    try:
        factory = getattr(importlib.import_module(mod), name)
    except (ImportError, AttributeError):
        raise ParameterError(f"rerun recording is not available: {spec} does not exist (--rrd needs it)") from None
    return factory(path)


class RerunGraspRecorder:
    """Rerun recording of a grasp through :class:`gripper_twin.replay.sim.SimRecorder` (bodies, contacts and
    contact forces every ``every`` control steps; scalars: field, each finger's normal force, object height).
    ``path``: an .rrd path or a configured ``rr.RecordingStream`` (left open at the end)."""

    def __init__(self, path, every: int = 2):
        try:
            from ..replay.sim import SimRecorder
        except ImportError:
            raise ParameterError("rerun recording needs gripper_twin.replay (and rerun-sdk)") from None
        self.rec = SimRecorder(path, every=every, force_scale=0.02, app_id="gripper_twin_grasp")
        self._reader = None
        self._phase = None
        self.path = path

    def begin(self, sim):
        from ..replay.sim import mujoco_geoms
        from .contact import ContactReader

        self._reader = ContactReader(sim.model, sim.fingers)
        self.rec.log_geometry(mujoco_geoms(sim.model))

    def log(self, sim, phase: str):
        rec = self.rec
        if rec.live and phase != self._phase:     # a live stream gets each finished phase at once
            rec.flush()
        self._phase = phase
        if not rec.due():
            rec.log_frame(0.0)     # not due: only advances the counter
            return
        fc = self._reader.read(sim.data)
        scalars = {"field/kA_m": sim.scales.field_to_kA_m(sim.H)}
        scalars.update({f"grip/normal_{F}_N": c.normal_N for F, c in fc.items()})
        if sim.object_body >= 0:
            scalars["object/z_mm"] = 1e3 * float(sim.data.xpos[sim.object_body, 2])
        rec.log_mujoco(sim.model, sim.data, scalars=scalars)

    def end(self, sim, result):
        self.rec.close()
