"""Simulation replay helpers (MuJoCo grasp episodes): :class:`SimRecorder` and the :class:`RecordEpisode` wrapper.

Nothing here imports rerun (or mujoco, or gymnasium) at module import: a simulation package may import
this module unconditionally; rerun is imported when a :class:`SimRecorder` is opened with a path. A
recorder opened with ``path=None`` is disabled: every method returns at once.

Conventions (MuJoCo's, so that ``model``/``data`` arrays can be passed straight in):

* world frame z up, lengths in metres, time in seconds, forces in newtons;
* quaternions **(w, x, y, z)** (MuJoCo ``xquat``); rerun's xyzw order is handled here;
* geom sizes as MuJoCo's ``geom_size``: box half-sizes (3), sphere radius (1), cylinder and capsule
  (radius, half-length) along the local z axis, plane (half-x, half-y, spacing; 0 = 5 m).

Entity paths (:mod:`.blueprint`): ``world/static/<geom>`` for geoms fixed in the world,
``world/bodies/<body>`` (a Transform3D per frame) with its geoms as children ``world/bodies/<body>/<geom>``
(static, in body coordinates), ``world/contacts/points`` (Points3D), ``world/contacts/forces`` (Arrows3D
from the contact points, ``force_scale`` metres per newton), and ``plots/<name>`` per scalar.
Timelines: ``sim_time`` (duration, seconds) and ``frame`` (index of the :meth:`SimRecorder.log_frame` call).

Decimation: call :meth:`SimRecorder.log_frame` at every simulation step; it records calls 0, k, 2k, …
(``every = k``, default 1; for 500 Hz physics a k of 10 gives a 50 Hz replay). Check
:meth:`SimRecorder.due` first to skip building the arguments (contact extraction) on the other steps.
"""
from __future__ import annotations

from dataclasses import dataclass
from pathlib import Path

import numpy as np

from ..errors import ParameterError
from . import blueprint as bp

KINDS = ("box", "sphere", "cylinder", "capsule", "ellipsoid", "plane")


@dataclass
class Geom:
    """A primitive shape. ``size`` in MuJoCo's convention (see the module doc); ``pos``/``quat`` (w, x, y, z)
    in the frame of ``body`` (``None`` or ``"world"``: fixed in the world). ``rgba`` in 0–1."""

    name: str
    kind: str
    size: tuple
    rgba: tuple = (0.6, 0.6, 0.6, 1.0)
    body: str | None = None
    pos: tuple = (0.0, 0.0, 0.0)
    quat: tuple = (1.0, 0.0, 0.0, 0.0)

    def __post_init__(self):
        if self.kind not in KINDS:
            raise ParameterError(f"geom {self.name!r}: kind {self.kind!r}; allowed: {', '.join(KINDS)}")
        need = {"box": 3, "sphere": 1, "cylinder": 2, "capsule": 2, "ellipsoid": 3, "plane": 2}[self.kind]
        if len(np.atleast_1d(self.size)) < need:
            raise ParameterError(f"geom {self.name!r}: a {self.kind} needs {need} size values, got {self.size!r}")

    @classmethod
    def coerce(cls, g) -> "Geom":
        if isinstance(g, Geom):
            return g
        if isinstance(g, dict):
            d = dict(g)
            if "type" in d and "kind" not in d:
                d["kind"] = d.pop("type")
            return cls(**d)
        raise ParameterError(f"a geom must be a Geom or a dict, got {type(g).__name__}")


def _xyzw(q_wxyz) -> np.ndarray:
    q = np.asarray(q_wxyz, dtype=float).reshape(-1, 4)
    n = np.linalg.norm(q, axis=1, keepdims=True)
    q = np.where(n > 0, q / np.where(n > 0, n, 1.0), np.array([1.0, 0.0, 0.0, 0.0]))
    return q[:, [1, 2, 3, 0]]


def _rotate(q_wxyz, v) -> np.ndarray:
    w, x, y, z = np.asarray(q_wxyz, float) / np.linalg.norm(q_wxyz)
    R = np.array([[1 - 2 * (y * y + z * z), 2 * (x * y - z * w), 2 * (x * z + y * w)],
                  [2 * (x * y + z * w), 1 - 2 * (x * x + z * z), 2 * (y * z - x * w)],
                  [2 * (x * z - y * w), 2 * (y * z + x * w), 1 - 2 * (x * x + y * y)]])
    return R @ np.asarray(v, float)


def _rgba8(rgba) -> list:
    c = np.clip(np.asarray(rgba, float).ravel(), 0.0, 1.0)
    if c.size == 3:
        c = np.append(c, 1.0)
    return [int(round(v * 255)) for v in c[:4]]


def _archetype(rr, g: Geom):
    s = np.atleast_1d(np.asarray(g.size, float))
    col = [_rgba8(g.rgba)]
    quat = rr.Quaternion(xyzw=_xyzw(g.quat)[0])
    pos = np.asarray(g.pos, float)
    if g.kind == "box":
        return rr.Boxes3D(half_sizes=[s[:3]], centers=[pos], quaternions=[quat], colors=col, fill_mode="solid")
    if g.kind == "plane":
        hx = s[0] if s[0] > 0 else 5.0
        hy = s[1] if s[1] > 0 else 5.0
        return rr.Boxes3D(half_sizes=[[hx, hy, 0.0]], centers=[pos], quaternions=[quat], colors=col, fill_mode="solid")
    if g.kind in ("sphere", "ellipsoid"):
        hs = [s[0]] * 3 if g.kind == "sphere" else s[:3]
        return rr.Ellipsoids3D(half_sizes=[hs], centers=[pos], quaternions=[quat], colors=col, fill_mode="solid")
    if g.kind == "cylinder":
        return rr.Cylinders3D(lengths=[2 * s[1]], radii=[s[0]], centers=[pos], quaternions=[quat], colors=col,
                              fill_mode="solid")
    # capsule: rerun puts one end at the translation and the axis along local +z; MuJoCo centres it
    start = pos + _rotate(g.quat, [0.0, 0.0, -s[1]])
    return rr.Capsules3D(lengths=[2 * s[1]], radii=[s[0]], translations=[start], quaternions=[quat], colors=col,
                         fill_mode="solid")


def _part(name: str) -> str:
    from rerun import escape_entity_path_part

    return escape_entity_path_part(str(name))


class SimRecorder:
    """Records a simulation episode to ``path`` (.rrd, written atomically at :meth:`close`).

    ``every``: record every k-th :meth:`log_frame` call (see the module doc). ``force_scale``: arrow length
    per newton (m/N). ``path=None``: disabled recorder (no rerun import, all methods are no-ops).
    Use as a context manager, or call :meth:`close`.
    """

    def __init__(self, path, every: int = 1, force_scale: float = 0.01, app_id: str = "gripper_twin_sim",
                 scalar_groups=None):
        if int(every) != every or every < 1:
            raise ParameterError(f"every = {every!r}: must be a positive integer")
        self.every = int(every)
        self.force_scale = float(force_scale)
        self.calls = 0
        self.frames = 0
        self.path = None if path is None else Path(path)
        self._rec = None
        self._series_styled = set()
        self._groups = list(scalar_groups or ())
        if self.path is not None:
            from .recording import AtomicRecording

            # the layout is sent once, at close, when every scalar group is known
            self._rec = AtomicRecording(self.path, app_id)
            self._rr = self._rec.rr
            self._rec.log(bp.SIM_WORLD, self._rr.ViewCoordinates.RIGHT_HAND_Z_UP, static=True)

    @property
    def enabled(self) -> bool:
        return self._rec is not None and not self._rec.closed

    def due(self) -> bool:
        """Will the next :meth:`log_frame` call be recorded?"""
        return self.enabled and self.calls % self.every == 0

    def log_geometry(self, geoms) -> None:
        """Log the shapes once (static). ``geoms``: iterable of :class:`Geom` or dicts with its fields."""
        if not self.enabled:
            return
        rr = self._rr
        for g in map(Geom.coerce, geoms):
            if g.body in (None, "world", ""):
                entity = f"{bp.SIM_STATIC}/{_part(g.name)}"
            else:
                entity = f"{bp.SIM_BODIES}/{_part(g.body)}/{_part(g.name)}"
            self._rec.log(entity, _archetype(rr, g), static=True)

    def log_frame(self, sim_time: float, poses=None, contacts=None, forces=None, scalars=None) -> bool:
        """Record one frame if due (returns whether it was recorded); always advances the call counter.

        ``poses``: {body: (pos (3,), quat (4,) w x y z)} in the world frame; ``contacts``: (n, 3) contact
        points; ``forces``: (n, 3) force vectors at those points (N); ``scalars``: {name: float}, plotted as
        ``plots/<name>`` (use "/" in names to group plots, e.g. ``"gripper/force_N"``).
        """
        k = self.calls
        self.calls += 1
        if not self.enabled or k % self.every:
            return False
        rr, rec = self._rr, self._rec
        rec.set_time(bp.SIM_FRAME_TIMELINE, sequence=k)
        rec.set_time(bp.SIM_TIMELINE, duration=float(sim_time))
        for body, (pos, quat) in (poses or {}).items():
            rec.log(f"{bp.SIM_BODIES}/{_part(body)}",
                    rr.Transform3D(translation=np.asarray(pos, float), quaternion=rr.Quaternion(xyzw=_xyzw(quat)[0])))
        if contacts is not None:
            pts = np.asarray(contacts, float).reshape(-1, 3)
            rec.log(bp.SIM_CONTACTS, rr.Points3D(pts, radii=0.002, colors=[230, 60, 30]))
            f = np.zeros_like(pts) if forces is None else np.asarray(forces, float).reshape(-1, 3)
            if len(f) != len(pts):
                raise ParameterError(f"{len(f)} force vectors for {len(pts)} contact points")
            rec.log(bp.SIM_FORCES, rr.Arrows3D(origins=pts, vectors=f * self.force_scale, colors=[230, 160, 30]))
        if scalars:
            for name, v in scalars.items():
                entity = f"{bp.SIM_PLOTS}/" + "/".join(_part(p) for p in str(name).split("/"))
                if entity not in self._series_styled:
                    rec.log(entity, rr.SeriesLines(names=str(name)), static=True)
                    self._series_styled.add(entity)
                    group = entity.split("/")[1]
                    if group not in self._groups:
                        self._groups.append(group)
                rec.log(entity, rr.Scalars(float(v)))
        self.frames += 1
        return True

    def close(self):
        """Finish the file (atomic rename). Returns the path, or None for a disabled recorder."""
        if self._rec is None:
            return None
        if not self._rec.closed:
            self._rec.send_blueprint(bp.sim_blueprint(self._groups))
        return self._rec.close()

    def abort(self) -> None:
        if self._rec is not None:
            self._rec.abort()

    def __enter__(self):
        return self

    def __exit__(self, exc_type, exc, tb):
        if exc_type is None:
            self.close()
        else:
            self.abort()
        return False


# ---------------------------------------------------------------------------------------------- MuJoCo
_MJ_KINDS = {0: "plane", 2: "sphere", 3: "capsule", 4: "ellipsoid", 5: "cylinder", 6: "box"}  # mjtGeom


def mujoco_geoms(model) -> list[Geom]:
    """Geoms of a ``mujoco.MjModel`` (primitive types only; meshes, heightfields, SDFs are skipped)."""
    import mujoco

    out = []
    for i in range(model.ngeom):
        kind = _MJ_KINDS.get(int(model.geom_type[i]))
        if kind is None:
            continue
        b = int(model.geom_bodyid[i])
        mat = int(model.geom_matid[i])
        rgba = model.mat_rgba[mat] if mat >= 0 else model.geom_rgba[i]
        name = mujoco.mj_id2name(model, mujoco.mjtObj.mjOBJ_GEOM, i) or f"geom{i}"
        body = None if b == 0 else (mujoco.mj_id2name(model, mujoco.mjtObj.mjOBJ_BODY, b) or f"body{b}")
        fl = lambda a: tuple(float(v) for v in a)  # noqa: E731
        out.append(Geom(name, kind, fl(model.geom_size[i]), fl(rgba), body, fl(model.geom_pos[i]), fl(model.geom_quat[i])))
    return out


def mujoco_frame(model, data, scalars=None, geoms: bool = False) -> dict:
    """A ``sim_frame()`` dict (see :class:`RecordEpisode`) from MuJoCo ``model``/``data``.

    Contact forces: ``mj_contactForce`` (contact frame, normal first) rotated to the world frame: the force
    that geom 1 exerts on geom 2 (the contact normal points from geom 1 to geom 2), drawn at the contact point.
    ``geoms=True`` adds the ``geoms`` entry (:func:`mujoco_geoms`; do it at reset).
    """
    import mujoco

    bodies = {}
    for b in range(1, model.nbody):
        name = mujoco.mj_id2name(model, mujoco.mjtObj.mjOBJ_BODY, b) or f"body{b}"
        bodies[name] = (data.xpos[b].copy(), data.xquat[b].copy())
    n = int(data.ncon)
    pts = np.zeros((n, 3))
    forces = np.zeros((n, 3))
    f6 = np.zeros(6)
    for i in range(n):
        c = data.contact[i]
        pts[i] = c.pos
        mujoco.mj_contactForce(model, data, i, f6)
        forces[i] = np.asarray(c.frame, float).reshape(3, 3).T @ f6[:3]
    frame = {"time": float(data.time), "bodies": bodies, "contacts": pts, "forces": forces,
             "scalars": dict(scalars or {})}
    if geoms:
        frame["geoms"] = mujoco_geoms(model)
    return frame


# ---------------------------------------------------------------------------------------------- gymnasium
# RecordEpisode subclasses gymnasium.Wrapper; the class is built on first access (module __getattr__) so that
# importing this module imports neither gymnasium nor rerun.
_CACHE = {}


def __getattr__(name):
    if name == "RecordEpisode":
        if name not in _CACHE:
            _CACHE[name] = _make_record_episode()
        return _CACHE[name]
    raise AttributeError(f"module {__name__!r} has no attribute {name!r}")


def _make_record_episode():
    import gymnasium

    class RecordEpisode(_RecordEpisodeMixin, gymnasium.Wrapper):  # mixin first: its reset/step/close win
        __doc__ = _RecordEpisodeMixin.__doc__

        def __init__(self, env, path_pattern: str = "episode_{episode:04d}.rrd", every_n: int = 1,
                     every_k: int = 1, force_scale: float = 0.01):
            gymnasium.Wrapper.__init__(self, env)
            self._setup(path_pattern, every_n, every_k, force_scale)

    RecordEpisode.__module__ = __name__
    return RecordEpisode


class _RecordEpisodeMixin:
    """Gymnasium wrapper: record every ``every_n``-th episode to ``path_pattern.format(episode=i)``.

    The wrapped env must expose ``sim_frame() -> dict`` (found with ``get_wrapper_attr``)::

        {"time": float,                                   # simulation time, s
         "bodies": {name: (pos (3,), quat (4,) w x y z)}, # world poses (MuJoCo xpos, xquat)
         "contacts": array (n, 3),                        # optional: contact points, world frame
         "forces": array (n, 3),                          # optional: force at each contact point, N
         "scalars": {name: float},                        # optional: plotted as plots/<name>
         "geoms": [Geom | dict, ...]}                     # optional; read once, at reset, per episode

    :func:`mujoco_frame` builds it from ``model``/``data``. The reward is added to the scalars as
    ``reward``. ``every_k``: record every k-th step within a recorded episode (the reset frame always).
    Episodes are numbered from 0 at the first ``reset``; unrecorded episodes cost one modulo per step.
    An episode's file is finished when it terminates or is truncated, at the next ``reset`` or at ``close``.
    ``paths`` lists the files written.

    Cost of a recorded episode beyond its logging: rerun-sdk 0.41 never frees a ``RecordingStream`` before
    the process exits (rerun issue #2116: disconnected streams keep their threads), which here is about
    4 sleeping threads and 1–4 MB per recording. Choose ``every_n`` so that a training process records at
    most a few hundred episodes.
    """

    def _setup(self, path_pattern, every_n, every_k, force_scale):
        if int(every_n) != every_n or every_n < 1:
            raise ParameterError(f"every_n = {every_n!r}: must be a positive integer")
        try:
            path_pattern.format(episode=0)
        except (KeyError, IndexError, ValueError) as e:
            raise ParameterError(f"path_pattern {path_pattern!r} must use only {{episode}}: {e}") from None
        self.path_pattern = path_pattern
        self.every_n = int(every_n)
        if int(every_k) != every_k or every_k < 1:
            raise ParameterError(f"every_k = {every_k!r}: must be a positive integer")
        self.every_k = int(every_k)
        self.force_scale = force_scale
        self.episode = -1
        self.recorder: SimRecorder | None = None
        self.paths: list[Path] = []

    def _sim_frame(self) -> dict:
        try:
            get = self.env.get_wrapper_attr("sim_frame")
        except AttributeError:
            get = getattr(self.env, "sim_frame", None)
        if get is None:
            raise ParameterError("RecordEpisode needs an env with a sim_frame() method")
        return get()

    def _log(self, frame: dict, extra=None) -> None:
        scalars = dict(frame.get("scalars") or {})
        scalars.update(extra or {})
        self.recorder.log_frame(frame.get("time", 0.0), frame.get("bodies"), frame.get("contacts"),
                                frame.get("forces"), scalars)

    def _finish(self) -> None:
        if self.recorder is not None:
            p = self.recorder.close()
            if p is not None:
                self.paths.append(p)
            self.recorder = None

    def reset(self, **kwargs):
        self._finish()
        obs, info = self.env.reset(**kwargs)
        self.episode += 1
        if self.episode % self.every_n == 0:
            self.recorder = SimRecorder(self.path_pattern.format(episode=self.episode), every=self.every_k,
                                        force_scale=self.force_scale)
            frame = self._sim_frame()
            if frame.get("geoms"):
                self.recorder.log_geometry(frame["geoms"])
            self._log(frame)
        return obs, info

    def step(self, action):
        obs, reward, terminated, truncated, info = self.env.step(action)
        rec = self.recorder
        if rec is not None:
            if rec.due():
                self._log(self._sim_frame(), {"reward": float(reward)})
            else:
                rec.log_frame(0.0)  # not due: only advances the counter
            if terminated or truncated:
                self._finish()
        return obs, reward, terminated, truncated, info

    def close(self):
        self._finish()
        return self.env.close()
