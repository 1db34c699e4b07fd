"""Rerun replays of FE loading histories and simulation episodes.

Nothing here imports :mod:`rerun` at import time: the solver and the simulation never import it, and the
recorders import it lazily when a recording is opened. Layout of the package:

* :mod:`.recording` — where a recording goes (:func:`~.recording.open_recording`): an .rrd file written
  atomically (:class:`~.recording.AtomicRecording`: temporary file in the target folder, then ``os.replace``)
  or a caller's configured ``rr.RecordingStream`` (:class:`~.recording.StreamRecording`, e.g. from
  ``rr.script_setup`` for a live viewer); every recorder takes either;
* :mod:`.blueprint` — every viewer layout (FE and simulation);
* :mod:`.fe` — FE records (:class:`~gripper_twin.fe.results.StepRecord` + ``NodalFields``) → log calls:
  :func:`~.fe.record_program`;
* :mod:`.sim` — :class:`~.sim.SimRecorder` (geometry once, frames every k-th step, buffered and sent as
  columns) and the gymnasium wrapper
  :class:`~.sim.RecordEpisode`;
* :mod:`.read` — reading recordings back (:func:`~.read.summarize`, :func:`~.read.scalar_series`);
* :mod:`.commands` — ``gripper-twin replay FILE.rrd --summary``, ``gripper-twin replay bench`` and the
  ``program --rerun OUT.rrd`` option.
"""

__all__ = ["record_program", "frames_from_result", "SimRecorder", "Geom", "RecordEpisode", "summarize",
           "scalar_series"]

_WHERE = {"record_program": "fe", "frames_from_result": "fe", "SimRecorder": "sim", "Geom": "sim",
          "RecordEpisode": "sim", "summarize": "read", "scalar_series": "read"}


def __getattr__(name):  # lazy: importing the package costs nothing
    if name in _WHERE:
        import importlib

        return getattr(importlib.import_module(f".{_WHERE[name]}", __name__), name)
    raise AttributeError(f"module {__name__!r} has no attribute {name!r}")
