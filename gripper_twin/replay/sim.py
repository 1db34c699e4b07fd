"""Simulation replay helpers (MuJoCo grasp episodes): :class:`SimRecorder` and the :class:`RecordEpisode` wrapper.

Nothing here imports rerun (or mujoco, or gymnasium) at module import: a simulation package may import
this module unconditionally; rerun is imported when a :class:`SimRecorder` is opened with a path or a
stream. A recorder opened with ``None`` is disabled: every method returns at once.

Cost: frames are buffered (a few small array copies per frame) and sent with ``send_columns``, one chunk per
entity, at :meth:`SimRecorder.close` (or every ``flush_frames`` frames), so the number of rerun calls does
not grow with the number of frames; per-frame ``log`` calls cost ~10× the simulation of the main job. A live
stream (``--connect``, ``--spawn``, ``--serve``) gets the buffered frames every ``flush_s`` of wall time
(default 0.2 s) and whenever the caller calls :meth:`SimRecorder.flush` (the scene and grasp recorders do at
each phase's end), so a viewer follows the run. The static shapes go out as one-row columns built once per
shape kind (:func:`_static_columns`), not as one archetype object per geom.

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

import time
import weakref
from dataclasses import dataclass
from pathlib import Path

import numpy as np

from ..errors import ParameterError
from . import blueprint as bp
from .recording import CloseOnExit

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


class _Slice:
    """One row of a component column, as ``send_columns`` reads a column (descriptor + arrow array)."""

    __slots__ = ("descriptor", "array")

    def __init__(self, descriptor, array):
        self.descriptor, self.array = descriptor, array

    def component_descriptor(self):
        return self.descriptor

    def as_arrow_array(self):
        return self.array


def _static_columns(rr, geoms: list) -> list:
    """[(geom index, columns)]: each geom's archetype (its shape, pose in its body, colour, solid fill) as
    one-row component columns. The archetype columns are built once per shape kind for all geoms of that kind
    (numpy arguments: rerun's fast conversion path) and sliced per geom, which costs a fraction of one
    archetype object per geom."""
    groups: dict = {}
    for i, g in enumerate(geoms):
        groups.setdefault("box" if g.kind == "plane" else "ellipsoid" if g.kind == "sphere" else g.kind, []).append(i)
    out = []
    for kind, idx in groups.items():
        gs = [geoms[i] for i in idx]
        f32 = lambda rows: np.asarray(rows, np.float32).reshape(len(gs), -1)  # noqa: E731
        size = [np.atleast_1d(np.asarray(g.size, float)) for g in gs]
        pos = np.array([g.pos for g in gs], float).reshape(len(gs), 3)
        common = {"quaternions": f32(_xyzw([g.quat for g in gs])),
                  "colors": np.array([_rgba8(g.rgba) for g in gs], np.uint8),
                  "fill_mode": [rr.components.FillMode.Solid] * len(gs)}
        if kind == "box":   # a plane is a thin box (half sizes 0: 5 m)
            hs = [s[:3] if g.kind == "box" else [s[0] if s[0] > 0 else 5.0, s[1] if s[1] > 0 else 5.0, 0.0]
                  for g, s in zip(gs, size)]
            cols = rr.Boxes3D.columns(half_sizes=f32(hs), centers=f32(pos), **common)
        elif kind == "ellipsoid":
            hs = [[s[0]] * 3 if g.kind == "sphere" else s[:3] for g, s in zip(gs, size)]
            cols = rr.Ellipsoids3D.columns(half_sizes=f32(hs), centers=f32(pos), **common)
        elif kind == "cylinder":
            cols = rr.Cylinders3D.columns(lengths=f32([2 * s[1] for s in size]).ravel(),
                                          radii=f32([s[0] for s in size]).ravel(), centers=f32(pos), **common)
        else:   # capsule: rerun puts one end at the translation and the axis along local +z; MuJoCo centres it
            start = [p + _rotate(g.quat, [0.0, 0.0, -s[1]]) for g, s, p in zip(gs, size, pos)]
            cols = rr.Capsules3D.columns(lengths=f32([2 * s[1] for s in size]).ravel(),
                                         radii=f32([s[0] for s in size]).ravel(), translations=f32(start), **common)
        arrays = [(c.component_descriptor(), c.as_arrow_array()) for c in cols]
        out += [(i, [_Slice(d, a.slice(j, 1)) for d, a in arrays]) for j, i in enumerate(idx)]
    return sorted(out, key=lambda r: r[0])


def _part(name: str) -> str:
    from rerun import escape_entity_path_part

    return escape_entity_path_part(str(name))


class SimRecorder(CloseOnExit):
    """Records a simulation episode to ``target``: an .rrd path (written atomically at :meth:`close`) or an
    already configured ``rr.RecordingStream`` (e.g. from ``rr.script_setup``: live viewer, ``--connect``,
    ``--serve-web``; the caller keeps it open), or ``None`` (disabled: no rerun import, all methods are no-ops).

    Frames are buffered as columns and sent with ``send_columns`` (one chunk per entity) every
    ``flush_frames`` recorded frames and at :meth:`close`: logging a frame costs a few array copies, not a
    rerun call per entity. ``target`` may also be a pair (path, stream): the file and a live viewer. A live
    target also gets them every ``flush_s`` seconds of wall time (default ``LIVE_FLUSH_S``; a file: None, batched). ``every``: record every k-th :meth:`log_frame` call (see the module doc).
    ``force_scale``: arrow length per newton (m/N). Use as a context manager, or call :meth:`close`.
    """

    LIVE_FLUSH_S = 0.2

    def __init__(self, target, every: int = 1, force_scale: float = 0.01, app_id: str = "gripper_twin_sim",
                 scalar_groups=None, flush_frames: int = 2000, flush_s: float | None = None):
        if int(every) != every or every < 1:
            raise ParameterError(f"every = {every!r}: must be a positive integer")
        if int(flush_frames) != flush_frames or flush_frames < 1:
            raise ParameterError(f"flush_frames = {flush_frames!r}: must be a positive integer")
        if flush_s is not None and not flush_s > 0:
            raise ParameterError(f"flush_s = {flush_s!r}: must be a positive number of seconds (or None)")
        self.every = int(every)
        self.flush_frames = int(flush_frames)
        self.force_scale = float(force_scale)
        self.calls = 0
        self.frames = 0
        self._rec = None
        self._groups = list(scalar_groups or ())
        self._styled = set()
        self._clear_buffers()
        if target is not None:
            from .recording import open_recording

            # the layout is sent once, at close, when every scalar group is known
            self._rec = open_recording(target, app_id)
            self._rr = self._rec.rr
            self._rec.log(bp.SIM_WORLD, self._rr.ViewCoordinates.RIGHT_HAND_Z_UP, static=True)
        self.path = None if self._rec is None else self._rec.path
        #: a live stream (not a file): buffered frames go out every ``flush_s`` of wall time (default
        #: LIVE_FLUSH_S) so that a viewer follows the run; a file is written in batches (``flush_frames``)
        self.live = self._rec is not None and self._rec.live
        self.flush_s = flush_s if flush_s is not None else (self.LIVE_FLUSH_S if self.live else None)
        self._flushed_at = time.perf_counter()
        self._sent_groups = None

    def _clear_buffers(self):
        self._n_buffered = 0
        self._poses: list = []       # per frame: (frame, time, body names (tuple), pos (nb, 3), quat wxyz (nb, 4))
        self._contacts = ([], [], [], [])   # [frame], [time], [points (n, 3)], [forces (n, 3)]
        self._scalars: dict = {}     # entity -> ([frame], [time], [value])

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
        geoms = [Geom.coerce(g) for g in geoms]
        for i, cols in _static_columns(self._rr, geoms):
            g = geoms[i]
            if g.body in (None, "world", ""):
                entity = f"{bp.SIM_STATIC}/{_part(g.name)}"
            else:
                entity = f"{bp.SIM_BODIES}/{_part(g.body)}/{_part(g.name)}"
            self._rec.send_columns(entity, [], cols)    # no index column: static data

    def log_frame(self, sim_time: float, poses=None, contacts=None, forces=None, scalars=None) -> bool:
        """Record one frame if due (returns whether it was recorded); always advances the call counter.

        ``poses``: {body: (pos (3,), quat (4,) w x y z)} in the world frame; ``contacts``: (n, 3) contact
        points; ``forces``: (n, 3) force vectors at those points (N); ``scalars``: {name: float}, plotted as
        ``plots/<name>`` (use "/" in names to group plots, e.g. ``"gripper/force_N"``). The arrays are copied.
        """
        k = self.calls
        self.calls += 1
        if not self.enabled or k % self.every:
            return False
        names = P = Q = None
        if poses:
            names = tuple(poses)
            pq = list(poses.values())
            P = np.array([p for p, _ in pq], dtype=float).reshape(len(names), 3)   # one copy per frame
            Q = np.array([q for _, q in pq], dtype=float).reshape(len(names), 4)
        pts = f = None
        if contacts is not None:
            pts = np.array(contacts, dtype=float).reshape(-1, 3)
            f = np.zeros_like(pts) if forces is None else np.array(forces, dtype=float).reshape(-1, 3)
        self._append(k, float(sim_time), names, P, Q, pts, f, scalars)
        return True

    def log_bodies(self, sim_time: float, names: tuple, pos, quat, contacts=None, forces=None, scalars=None) -> bool:
        """:meth:`log_frame` with the poses as arrays: ``names`` (tuple of body names), ``pos`` (nb, 3), ``quat``
        (nb, 4) w x y z, rows in the order of ``names``. The caller passes arrays it will not change (e.g. fresh
        copies of MuJoCo's ``xpos``/``xquat``); they are kept, not copied."""
        k = self.calls
        self.calls += 1
        if not self.enabled or k % self.every:
            return False
        self._append(k, float(sim_time), names, pos, quat, contacts, forces, scalars)
        return True

    def log_mujoco(self, model, data, scalars=None) -> bool:
        """:meth:`log_frame` of MuJoCo ``model``/``data`` (bodies, contacts and contact forces as
        :func:`mujoco_frame` reads them), without building the frame dict."""
        if not self.due():
            self.calls += 1
            return False
        names, P, Q, pts, f = mujoco_state(model, data)
        return self.log_bodies(float(data.time), names, P, Q, pts, f, scalars)

    def _append(self, k, t, names, P, Q, pts, f, scalars) -> None:
        if names:
            self._poses.append((k, t, names, P, Q))
        if pts is not None:
            if len(f) != len(pts):
                raise ParameterError(f"{len(f)} force vectors for {len(pts)} contact points")
            c = self._contacts
            c[0].append(k)
            c[1].append(t)
            c[2].append(pts)
            c[3].append(f)
        if scalars:
            for name, v in scalars.items():
                sc = self._scalars.get(name)
                if sc is None:
                    sc = self._scalars[name] = ([], [], [])
                sc[0].append(k)
                sc[1].append(t)
                sc[2].append(float(v))
        self.frames += 1
        self._n_buffered += 1
        if self._n_buffered >= self.flush_frames or (
                self.flush_s is not None and time.perf_counter() - self._flushed_at >= self.flush_s):
            self.flush()

    def flush(self) -> None:
        """Send the buffered frames (one ``send_columns`` per entity); a live stream gets the layout as soon as
        its scalar groups are known (and again when a new group appears)."""
        self._flushed_at = time.perf_counter()
        if not self.enabled or not self._n_buffered:
            return
        rr, rec = self._rr, self._rec
        cache = {}

        def index(ks, ts):   # entities logged on the same frames share their index columns
            key = tuple(ks)
            if key not in cache:
                cache[key] = [rr.TimeColumn(bp.SIM_FRAME_TIMELINE, sequence=np.asarray(ks, dtype=np.int64)),
                              # whole nanoseconds, rounded as set_time(duration=seconds) does (not truncated)
                              rr.TimeColumn(bp.SIM_TIMELINE, duration=np.round(np.asarray(ts, dtype=float) * 1e9)
                                            .astype(np.int64).astype("timedelta64[ns]"))]
            return cache[key]

        # component columns built from their descriptors and batches: the same columns Transform3D.columns and
        # Scalars.columns make, at a third of their (Python) cost
        d_tr, d_q = rr.Transform3D.descriptor_translation(), rr.Transform3D.descriptor_quaternion()
        d_s = rr.Scalars.descriptor_scalars()
        for body, (ks, ts, pos, quat) in self._pose_columns().items():
            cols = [rr.ComponentColumn(d_tr, rr.components.Translation3DBatch(pos.astype(np.float32))),
                    rr.ComponentColumn(d_q, rr.components.RotationQuatBatch(_xyzw(quat).astype(np.float32)))]
            rec.send_columns(f"{bp.SIM_BODIES}/{_part(body)}", index(ks, ts), cols)
        ks, ts, pts, fs = self._contacts
        if ks:
            if bp.SIM_CONTACTS not in self._styled:   # the same look in every frame: static
                rec.log(bp.SIM_CONTACTS, rr.Points3D.from_fields(radii=0.002, colors=[230, 60, 30]), static=True)
                rec.log(bp.SIM_FORCES, rr.Arrows3D.from_fields(colors=[230, 160, 30]), static=True)
                self._styled.add(bp.SIM_CONTACTS)
            lengths = np.array([len(p) for p in pts], dtype=np.int64)
            P, F = np.concatenate(pts), np.concatenate(fs) * self.force_scale
            rec.send_columns(bp.SIM_CONTACTS, index(ks, ts), rr.Points3D.columns(positions=P).partition(lengths))
            rec.send_columns(bp.SIM_FORCES, index(ks, ts),
                             rr.Arrows3D.columns(origins=P, vectors=F).partition(lengths))
        for name, (ks, ts, vs) in self._scalars.items():
            entity = f"{bp.SIM_PLOTS}/" + "/".join(_part(p) for p in str(name).split("/"))
            if entity not in self._styled:
                rec.log(entity, rr.SeriesLines(names=str(name)), static=True)
                self._styled.add(entity)
                group = entity.split("/")[1]
                if group not in self._groups:
                    self._groups.append(group)
            rec.send_columns(entity, index(ks, ts),
                             [rr.ComponentColumn(d_s, rr.components.ScalarBatch(np.asarray(vs, dtype=np.float64)))])
        self._clear_buffers()
        if self.live:
            self._send_layout()

    def _send_layout(self) -> None:
        if self._sent_groups != self._groups:
            self._rec.send_blueprint(bp.sim_blueprint(self._groups))
            self._sent_groups = list(self._groups)

    def _pose_columns(self) -> dict:
        """{body: (frames, times, pos (n, 3), quat (n, 4))} from the buffered frames; frames that logged the
        same bodies (the usual case: all of them) are stacked at once."""
        runs, out = [], {}
        for k, t, names, P, Q in self._poses:
            if runs and runs[-1][0] == names:
                runs[-1][1].append((k, t, P, Q))
            else:
                runs.append((names, [(k, t, P, Q)]))
        for names, rows in runs:
            ks = [r[0] for r in rows]
            ts = [r[1] for r in rows]
            P = np.stack([r[2] for r in rows])
            Q = np.stack([r[3] for r in rows])
            for j, body in enumerate(names):
                if body in out:
                    o = out[body]
                    out[body] = (o[0] + ks, o[1] + ts, np.concatenate([o[2], P[:, j]]), np.concatenate([o[3], Q[:, j]]))
                else:
                    out[body] = (ks, ts, P[:, j], Q[:, j])
        return out

    def close(self):
        """Send what is buffered and the layout, finish the recording. Returns the path written (None for a
        disabled recorder or a caller's stream, which is flushed but stays open)."""
        if self._rec is None:
            return None
        if not self._rec.closed:
            try:
                self.flush()
                self._send_layout()
            except BaseException:
                self._rec.abort()
                raise
        return self._rec.close()

    def abort(self) -> None:
        self._clear_buffers()
        if self._rec is not None:
            self._rec.abort()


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


_BODY_NAMES = weakref.WeakKeyDictionary()   # model -> body names (index 0: the world)


def _body_names(model) -> tuple:
    import mujoco

    names = _BODY_NAMES.get(model)
    if names is None or len(names) != model.nbody:
        names = tuple(mujoco.mj_id2name(model, mujoco.mjtObj.mjOBJ_BODY, b) or f"body{b}" for b in range(model.nbody))
        _BODY_NAMES[model] = names
    return names


def mujoco_state(model, data) -> tuple:
    """(body names (world excluded), xpos (nb, 3), xquat (nb, 4) w x y z, contact points (n, 3), contact
    forces (n, 3)) of MuJoCo ``model``/``data``, all fresh copies (see :func:`mujoco_frame` for the forces)."""
    import mujoco

    names = _body_names(model)
    n = int(data.ncon)
    forces = np.zeros((n, 3))
    if n:
        con = data.contact
        pts = np.array(con.pos[:n], dtype=float)
        frames = np.asarray(con.frame[:n], dtype=float).reshape(n, 3, 3)
        f6 = np.zeros(6)
        for i in range(n):
            mujoco.mj_contactForce(model, data, i, f6)
            forces[i] = frames[i].T @ f6[:3]
    else:
        pts = np.zeros((0, 3))
    return names[1:], data.xpos[1:].copy(), data.xquat[1:].copy(), pts, forces


def mujoco_frame(model, data, scalars=None, geoms: bool = False) -> dict:
    """A ``sim_frame()`` dict (see :class:`RecordEpisode`) from MuJoCo ``model``/``data``.

    Contact forces: ``mj_contactForce`` (contact frame, normal first) rotated to the world frame: the force
    that geom 1 exerts on geom 2 (the contact normal points from geom 1 to geom 2), drawn at the contact point.
    ``geoms=True`` adds the ``geoms`` entry (:func:`mujoco_geoms`; do it at reset).
    """
    names, xpos, xquat, pts, forces = mujoco_state(model, data)
    bodies = {name: (xpos[b], xquat[b]) for b, name in enumerate(names)}   # rows: views of fresh copies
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
