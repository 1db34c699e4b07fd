"""The surrogate table on disk: arrays in ``surrogate.npz``, provenance in ``surrogate.json``.

The JSON holds the spec (design, materials, solver settings, grids), package version, date, FE cost, the
accuracy report of ``gripper-twin surrogate check`` and a SHA-256 of the arrays' contents; :func:`load`
verifies it and says how to rebuild when it does not match.
"""
from __future__ import annotations

import hashlib
import io
import json
from dataclasses import dataclass, field
from pathlib import Path

import numpy as np

from ..errors import ParameterError
from ..io import atomic_write_bytes, atomic_write_text, data_path, json_default as _json_default
from .spec import SurrogateSpec

ARRAYS = ("tip", "stiffness", "centreline", "centreline_x")


def default_table_path(dimension: int = 2) -> Path:
    """The shipped surrogate of the paper's finger (h_N = 0.1, l = 10 h): plane strain (2-D, per unit width) or
    the 3-D finger at the model file's 10 mm width (``models/paper_finger_3d``)."""
    if dimension not in (2, 3):
        raise ParameterError(f"dimension = {dimension!r}; allowed: 2, 3")
    return data_path("models", "paper_finger" if dimension == 2 else "paper_finger_3d", "surrogate.npz")


class SurrogateFileError(ParameterError):
    pass


@dataclass
class SurrogateTable:
    """tip (nP, nR, nH, 3): u_x, u_y, rotation; stiffness (nP, nR, nH, 3, 3); centreline (nP, nR, nH, nC, 2)
    displacements of the mid-thickness line at x = centreline_x (nC,). Dimensionless."""

    spec: SurrogateSpec
    tip: np.ndarray
    stiffness: np.ndarray
    centreline: np.ndarray
    centreline_x: np.ndarray
    meta: dict = field(default_factory=dict)

    def content_hash(self, spec_dict: dict | None = None) -> str:
        """SHA-256 of the arrays and of the spec as a dict (default ``spec.to_dict()``; :func:`load` passes the
        spec as stored in the file, so that a parameter added to the code later, read with its default, does
        not invalidate a table; the stored spec must still be readable by :meth:`SurrogateSpec.from_dict`)."""
        h = hashlib.sha256()
        for name in ARRAYS:
            a = np.ascontiguousarray(getattr(self, name), dtype=np.float64)
            h.update(name.encode())
            h.update(str(a.shape).encode())
            h.update(a.tobytes())
        spec = self.spec.to_dict() if spec_dict is None else spec_dict
        h.update(json.dumps(spec, sort_keys=True).encode())
        return h.hexdigest()

    def save(self, path) -> Path:
        path = Path(path)
        buf = io.BytesIO()
        np.savez_compressed(buf, **{n: getattr(self, n) for n in ARRAYS})
        meta = dict(self.meta)
        meta["spec"] = self.spec.to_dict()
        meta["sha256"] = self.content_hash()
        atomic_write_bytes(path, buf.getvalue())
        atomic_write_text(path.with_suffix(".json"), json.dumps(meta, indent=2, default=_json_default))
        return path


def rebuild_hint(path: Path, meta: dict | None = None) -> str:
    return (f"rebuild it with: gripper-twin surrogate build --out {path.parent}"
            + (" --design DESIGN.json (the design in the file's metadata)" if meta else ""))


def load(path=None, verify: bool = True) -> SurrogateTable:
    """Read a table; with ``verify`` check the SHA-256 of its contents against its metadata."""
    path = Path(path) if path is not None else default_table_path()
    if path.is_dir():
        path = path / "surrogate.npz"
    meta_path = path.with_suffix(".json")
    if not path.is_file() or not meta_path.is_file():
        raise SurrogateFileError(f"surrogate table {str(path)!r} (or its {meta_path.name}) does not exist; "
                                 + rebuild_hint(path))
    try:
        meta = json.loads(meta_path.read_text())
        spec = SurrogateSpec.from_dict(meta["spec"])
        with np.load(path) as z:
            arrays = {n: z[n] for n in ARRAYS}
    except Exception as e:  # noqa: BLE001 - any corruption is reported the same way
        raise SurrogateFileError(f"surrogate table {str(path)!r} cannot be read ({type(e).__name__}: {e}); "
                                 + rebuild_hint(path)) from None
    table = SurrogateTable(spec=spec, meta=meta, **arrays)
    basis = meta.get("stiffness_basis", "per_width")   # tables from before 3-D designs are per unit width
    if basis != spec.design.stiffness_basis:
        raise SurrogateFileError(f"surrogate table {str(path)!r} says stiffness_basis = {basis!r} but its design is "
                                 f"{spec.design.dimension}-D ({spec.design.stiffness_basis!r}): the metadata mixes a "
                                 "per-width and a whole-finger table; " + rebuild_hint(path, meta))
    if verify:
        h = table.content_hash(meta["spec"])
        if h != meta.get("sha256"):
            raise SurrogateFileError(f"surrogate table {str(path)!r} does not match its metadata hash "
                                     f"(file {h[:12]}…, metadata {str(meta.get('sha256'))[:12]}…): corrupted or "
                                     "edited; " + rebuild_hint(path, meta))
    return table
