"""Where recordings go: an .rrd file written atomically (:class:`AtomicRecording`, the one place a
``RecordingStream`` is opened here) or a stream the caller configured (:class:`StreamRecording`, e.g. from
``rr.script_setup`` for ``--connect`` / ``--spawn`` / ``--serve-web``), or both at once (:class:`TeeRecording`:
a file and a live viewer); :func:`open_recording` picks one. ``live`` is True when a viewer is fed: recorders
then send what they buffered while the run goes on (:class:`~gripper_twin.replay.sim.SimRecorder`).

The stream saves to a temporary file in the target's folder (``.NAME.XXXX.rrd.tmp``); :meth:`close`
flushes, disconnects (which writes the footer) and renames it over the target with ``os.replace``, so a
reader never sees a half-written recording and an interrupted run leaves the previous file in place.
:meth:`abort` (or an exception inside ``with``) deletes the temporary file.

rerun-sdk 0.41 keeps every ``RecordingStream`` (its threads and some buffers, ~4 threads and 1–4 MB with a
blueprint) until the process exits, even after ``disconnect`` (rerun issue #2116), so opening thousands of
recordings in one process is not free.

Only the timelines the caller sets are recorded (rerun's automatic ``log_time`` and ``log_tick`` are off),
so recordings are reproducible and their timelines are exactly the simulation's.
"""
from __future__ import annotations

import os
from pathlib import Path

from ..errors import ParameterError
from ..io import create_temp


def import_rerun():
    """Import rerun (lazily) with a one-line error if it is missing."""
    try:
        import rerun as rr
    except ImportError:  # pragma: no cover - depends on the environment
        raise ParameterError("recording needs rerun-sdk (pip install 'rerun-sdk>=0.41,<0.42')") from None
    return rr


class CloseOnExit:
    """Context manager of a recorder: ``close()`` on success, ``abort()`` on an exception."""

    def __enter__(self):
        return self

    def __exit__(self, exc_type, exc, tb):
        if exc_type is None:
            self.close()
        else:
            self.abort()
        return False


class _RecordingCalls(CloseOnExit):
    """The few stream calls the recorders use."""

    stream = None

    def log(self, entity_path, entity, *, static: bool = False):
        self.stream.log(entity_path, entity, static=static)

    def set_time(self, timeline: str, **kw):
        self.stream.set_time(timeline, **kw)

    def send_columns(self, entity_path, indexes, columns):
        self.stream.send_columns(entity_path, indexes=indexes, columns=columns)

    def send_blueprint(self, blueprint):
        self.stream.send_blueprint(blueprint, make_active=True, make_default=True)



class AtomicRecording(_RecordingCalls):
    """``RecordingStream(app_id)`` saving to ``path`` atomically, with an optional default blueprint."""

    live = False

    def __init__(self, path, app_id: str, blueprint=None, recording_id: str | None = None):
        rr = import_rerun()
        self.path = Path(path)
        if self.path.suffix != ".rrd":
            raise ParameterError(f"recording file {str(self.path)!r} must end in .rrd")
        fd, tmp = create_temp(self.path)   # the umask's mode (mkstemp would give 0600)
        os.close(fd)
        self.tmp = Path(tmp)
        self.rr = rr
        try:
            self.stream = rr.RecordingStream(app_id, recording_id=recording_id)
            self.stream.set_log_time_enabled(False)
            self.stream.set_log_tick_enabled(False)
            self.stream.save(self.tmp, default_blueprint=blueprint)
        except BaseException:
            self.tmp.unlink(missing_ok=True)
            raise
        self.closed = False

    def close(self) -> Path:
        """Finish the file and move it into place. Returns the final path."""
        if self.closed:
            return self.path
        self.closed = True
        try:
            self.stream.flush()
            self.stream.disconnect()
            with open(self.tmp, "rb+") as f:
                os.fsync(f.fileno())
            os.replace(self.tmp, self.path)
        except BaseException:
            self.tmp.unlink(missing_ok=True)
            raise
        return self.path

    def abort(self) -> None:
        if self.closed:
            return
        self.closed = True
        try:
            self.stream.disconnect()
        finally:
            self.tmp.unlink(missing_ok=True)



def flush_stream(stream, timeout_s: float) -> None:
    """``stream.flush`` with a timeout; a viewer that went away (rerun's RuntimeError "gRPC connection
    severed", e.g. a spawned viewer that found no display) is a ``ConnectionError`` with one line."""
    try:
        stream.flush(timeout_sec=timeout_s)
    except RuntimeError as e:
        raise ConnectionError(f"the live rerun viewer stopped receiving: {str(e).splitlines()[0]}") from None


class StreamRecording(_RecordingCalls):
    """A caller's ``rr.RecordingStream`` behind the same calls as :class:`AtomicRecording`.

    The caller owns the stream: :meth:`close` flushes it but neither disconnects nor closes it, and
    :attr:`path` is None. ``blueprint`` is sent as the default layout (``make_active=False``).
    """

    live = True

    def __init__(self, stream, blueprint=None):
        self.rr = import_rerun()
        self.stream = stream
        self.path = None
        self.closed = False
        if blueprint is not None:
            stream.send_blueprint(blueprint, make_active=False, make_default=True)

    FLUSH_TIMEOUT_S = 60.0    # rerun's default waits for ever (e.g. for a viewer that never connects)

    def close(self):
        if not self.closed:
            self.closed = True
            flush_stream(self.stream, self.FLUSH_TIMEOUT_S)
        return None

    def abort(self) -> None:
        self.closed = True



class TeeRecording(CloseOnExit):
    """Every call to a file (:class:`AtomicRecording`) and to a caller's stream (:class:`StreamRecording`):
    ``--rerun FILE`` together with ``--connect``. :attr:`path` is the file's."""

    live = True

    def __init__(self, file: AtomicRecording, stream: StreamRecording):
        self.parts = (file, stream)
        self.rr, self.path = file.rr, file.path

    @property
    def closed(self) -> bool:
        return self.parts[0].closed

    def log(self, entity_path, entity, *, static: bool = False):
        for r in self.parts:
            r.log(entity_path, entity, static=static)

    def set_time(self, timeline: str, **kw):
        for r in self.parts:
            r.set_time(timeline, **kw)

    def send_columns(self, entity_path, indexes, columns):
        for r in self.parts:
            r.send_columns(entity_path, indexes, columns)

    def send_blueprint(self, blueprint):
        for r in self.parts:
            r.send_blueprint(blueprint)

    def close(self):
        self.parts[1].close()
        return self.parts[0].close()

    def abort(self) -> None:
        for r in self.parts:
            r.abort()


def open_recording(target, app_id: str, blueprint=None, recording_id: str | None = None):
    """``target``: an .rrd path (→ :class:`AtomicRecording`), an ``rr.RecordingStream`` (→
    :class:`StreamRecording`; ``app_id`` and ``recording_id`` are then the stream's own), or a pair (path,
    stream) (→ :class:`TeeRecording`: the file and the stream)."""
    if isinstance(target, tuple) and len(target) == 2:
        file = open_recording(target[0], app_id, blueprint=blueprint, recording_id=recording_id)
        stream = open_recording(target[1], app_id, blueprint=blueprint)
        if not isinstance(file, AtomicRecording) or not isinstance(stream, StreamRecording):
            raise ParameterError("a (file, stream) recording target needs an .rrd path and an rr.RecordingStream")
        return TeeRecording(file, stream)
    if isinstance(target, (str, os.PathLike)):
        return AtomicRecording(target, app_id, blueprint=blueprint, recording_id=recording_id)
    rr = import_rerun()
    if isinstance(target, rr.RecordingStream):
        return StreamRecording(target, blueprint=blueprint)
    raise ParameterError(f"a recording target must be an .rrd path or an rr.RecordingStream, got {type(target).__name__}")
