"""Files: atomic writes with the normal (umask) mode, TOML input files, figures, JSON of numpy values, and where the
shipped data lives.

Atomic writes go to a temporary file in the target's folder, then ``os.replace`` it over the target, so a
reader never sees a half-written file and an interrupted run leaves the previous file in place. The
temporary file is created with mode 0o666 filtered by the process umask, exactly like ``open(path, "w")``
creates a new file (``tempfile.mkstemp`` would give 0600).
"""
from __future__ import annotations

import io
import os
import secrets
from pathlib import Path

DATA_KINDS = ("models", "envs")


def data_path(kind: str, *parts: str) -> Path:
    """Path of shipped data: ``data_path("models", "paper_finger", "surrogate.npz")``, ``data_path("envs")``.

    ``kind``: ``"models"`` (surrogate tables, trained policies) or ``"envs"`` (scene files). The only place
    that knows where they live: an installed package (wheel, ``pip install .``) carries them as package data
    ``gripper_twin/data/models`` and ``gripper_twin/data/envs`` (``pyproject.toml`` maps the folders there),
    found through ``importlib.resources``; in a source checkout or an editable install they are the
    repository's top-level ``models/`` and ``envs/`` folders. The path is returned whether or not it exists.
    """
    if kind not in DATA_KINDS:
        from .errors import ParameterError

        raise ParameterError(f"data kind {kind!r}; allowed: {', '.join(DATA_KINDS)}")
    from importlib import resources

    packaged = resources.files("gripper_twin.data") / kind
    base = Path(str(packaged)) if packaged.is_dir() else Path(__file__).resolve().parents[1] / kind
    return base.joinpath(*parts)


def create_temp(path) -> tuple[int, Path]:
    """Create ``.NAME.XXXX.tmp`` beside ``path`` (the folder is made if needed) with the umask's mode.

    Returns (an open write-only file descriptor, the temporary path); the caller closes the descriptor and
    either renames the file over ``path`` or deletes it.
    """
    path = Path(path)
    path.parent.mkdir(parents=True, exist_ok=True)
    for _ in range(100):
        tmp = path.parent / f".{path.name}.{secrets.token_hex(6)}.tmp"
        try:
            return os.open(tmp, os.O_WRONLY | os.O_CREAT | os.O_EXCL | getattr(os, "O_BINARY", 0), 0o666), tmp
        except FileExistsError:
            continue
    raise FileExistsError(f"cannot create a temporary file beside {str(path)!r}")  # pragma: no cover


def atomic_write_bytes(path, data: bytes) -> None:
    """Write ``data`` to ``path`` atomically (see the module doc); the file gets the umask's mode."""
    path = Path(path)
    fd, tmp = create_temp(path)
    try:
        with os.fdopen(fd, "wb") as f:
            f.write(data)
            f.flush()
            os.fsync(f.fileno())
        os.replace(tmp, path)
    except BaseException:
        if os.path.exists(tmp):
            os.unlink(tmp)
        raise


def atomic_write_text(path, text: str) -> None:
    atomic_write_bytes(path, text.encode())


def read_toml(path, what: str) -> dict:
    """The tables of the TOML file ``path``; a missing, non-UTF-8 or malformed file is a one-line
    ``ParameterError`` that names it as ``what`` ("model file", "scene file", ...)."""
    import tomllib

    from .errors import ParameterError

    p = Path(path)
    if not p.is_file():
        raise ParameterError(f"{what} {str(p)!r} does not exist")
    try:
        return tomllib.loads(p.read_text())
    except tomllib.TOMLDecodeError as e:
        raise ParameterError(f"{what} {str(p)!r} is not valid TOML: {e}") from None
    except UnicodeDecodeError as e:
        raise ParameterError(f"{what} {str(p)!r}: not UTF-8 text ({e.reason})") from None


def save_figure(fig, path, dpi=None) -> Path:
    """Tight layout, write a matplotlib figure atomically (format from the suffix), close it; returns the path."""
    import matplotlib.pyplot as plt

    path = Path(path)
    buf = io.BytesIO()
    try:
        fig.tight_layout()
        fig.savefig(buf, dpi=dpi, format=path.suffix.lstrip(".").lower() or None)
    finally:
        plt.close(fig)
    atomic_write_bytes(path, buf.getvalue())
    return path


def json_default(o):
    """``json.dumps(default=...)`` for numpy scalars and arrays and tuples."""
    import numpy as np

    if isinstance(o, np.generic):
        return o.item()
    if isinstance(o, np.ndarray):
        return o.tolist()
    if isinstance(o, tuple):
        return list(o)
    raise TypeError(f"cannot serialise {type(o).__name__}")
