"""A gripper design for an SI model file: its finger, and its surrogate table (3-D file → the shipped 3-D table).

The library twin of what ``gripper-twin grasp --model FILE`` does on the command line, for code that builds a
gripper without the CLI (the gymnasium env: ``gym.make("GripperTwin/Grasp-v0", model=FILE)``):

* the design's finger (length, thickness, NiTi fraction, G_MAE, width) becomes the model file's;
* a file with ``solver.dimension = 3`` on a design without a table of its own selects the shipped 3-D table
  (``models/paper_finger_3d``, the finite-width finger at 10 mm), a 2-D file the shipped plane-strain one;
* the file must be the table's finger: the same dimension, l/h, h_N and materials (to 1e-6), and for a 3-D table
  the same width; otherwise one ``ParameterError`` line names the first differing quantity.
"""
from __future__ import annotations

import math

from ..errors import ParameterError


def _mismatch(model, table_design) -> str | None:
    """The first quantity where ``model`` is not the table's finger ``table_design`` (its dimension, the width of a
    3-D table, then :func:`gripper_twin.model_file.finger_mismatch`), or None."""
    from ..model_file import finger_mismatch

    d = table_design
    if model.solver.dimension != d.dimension:
        return f"solver.dimension (model file {model.solver.dimension!r}, table {d.dimension!r})"
    if d.dimension == 3 and not math.isclose(model.geometry.width, d.width, rel_tol=1e-6, abs_tol=1e-12):
        return f"geometry.width (w/h) (model file {model.geometry.width!r}, table {d.width!r})"
    return finger_mismatch(model, d.h_N, d.length, d.niti, d.mae)


def design_for_model_file(design, model_file):
    """``design`` (a :class:`~.design.GripperDesign`) with the finger of ``model_file`` (a path or a
    :class:`gripper_twin.model_file.ModelFile`) and the surrogate table of its dimension (see the module doc).
    ``model_file=None`` returns ``design`` unchanged."""
    if model_file is None:
        return design
    from ..model_file import ModelFile, load_model_file
    from ..surrogate import default_table_path, load
    from .design import FingerSpec

    mf = model_file if isinstance(model_file, ModelFile) else load_model_file(model_file)
    m, h = mf.model, mf.scales.h_m
    finger = dict(design.finger.__dict__, length_m=m.geometry.length * h, thickness_m=h, h_N=m.geometry.h_N,
                  G_MAE_Pa=mf.scales.G_MAE_Pa)
    if mf.width_m is not None:
        finger["width_m"] = mf.width_m
    path = design.surrogate
    if path is None and m.solver.dimension == 3:
        path = str(default_table_path(3))
    table = load(path)
    why = _mismatch(m, table.spec.design)
    if why:
        raise ParameterError(f"model file {mf.path or mf.name!r} is not the surrogate table's finger: {why}; build a "
                             "table for it (gripper-twin surrogate build --model FILE [--dimension 3] --out DIR)")
    return design.replace(finger=FingerSpec(**finger), surrogate=path)
