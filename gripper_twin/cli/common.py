"""The shared pieces of the command layer: model options, ``--json PATH|-``, SI options, rerun sinks, exit status.

The one public module of :mod:`gripper_twin.cli` that the per-stage adapters (``cli/fe.py``, ``cli/sim.py``, …)
import. Library modules never import it. Library code is imported inside the functions, so that building the
parser (``--help``) imports argparse and nothing heavy.

Exit status (:func:`exit_status`): 0 success; 2 usage errors (argparse) and :class:`~gripper_twin.errors.ParameterError`
(bad input, including an input file that does not exist); 1 runtime failures: a
:class:`~gripper_twin.errors.ConvergenceError`, any other ``RuntimeError`` of the package (simulation blow-up,
singular linear solve) and an ``OSError`` other than a missing input (disk full, permission denied while writing);
130 on Ctrl-C; a broken pipe on stdout (``gripper-twin ... | head -1``) ends quietly with 0. Any other exception
is a bug: one line naming it and exit status 1 (``GRIPPER_TWIN_DEBUG=1`` lets it through with its traceback).
"""
from __future__ import annotations

import argparse
import contextlib
import json
import os
import sys
from pathlib import Path

PROG = "gripper-twin"

# ------------------------------------------------------------------------------------------ parser


class Parser(argparse.ArgumentParser):
    """argparse with one-line usage errors (exit status 2), like the other user errors of the CLI."""

    def error(self, message):
        self.exit(2, f"{self.prog}: error: {message} (see {self.prog} --help)\n")


# ------------------------------------------------------------------------------------------ FE model options

BUILTIN_MODEL = "models/paper_finger/model.toml"  # what the built-in defaults equal (tests/test_cli_model.py)


def add_model_args(p) -> None:
    """The FE model and discretisation options: ``--model FILE`` (an SI model file), ``--width-mm``,
    ``--dimension`` and the dimensionless knobs ``--hN --length --accuracy --order --mesh --mae-law ...``.

    Precedence (:func:`model_file_from_args`): built-in defaults (the paper's finger, equal to
    ``models/paper_finger/model.toml``) < the model file < the options given on the command line. The
    dimensionless knobs are in units of the file's thickness h and stress unit G_MAE (``--hN 0.2`` with a
    10 mm thick finger: 2 mm of NiTi); ``--accuracy`` replaces the file's mesh, order and steps."""
    p.add_argument("--model", default=None, metavar="FILE",
                   help="SI model file (TOML, e.g. models/paper_finger/model.toml); default: the built-in paper's finger; "
                        "the options below override it")
    p.add_argument("--width-mm", type=float, default=None,
                   help="finger width in mm (overrides the file's geometry.width_mm; default: the file's, or plane strain)")
    p.add_argument("--dimension", type=int, default=None, choices=(2, 3),
                   help="2: plane strain, 3: finite-width 3-D finger (overrides the file's solver.dimension; default 2)")
    p.add_argument("--hN", type=float, default=None, help="NiTi thickness / h (0 <= hN < 1), default 0.1")
    p.add_argument("--length", type=float, default=None, help="length / h, default 10")
    p.add_argument("--accuracy", default=None, choices=("draft", "default", "fine"),
                   help="accuracy preset (mesh, order, steps) from the measured accuracy-vs-time front; explicit knobs override it")
    p.add_argument("--order", type=int, default=None, choices=(1, 2), help="element order (default from --accuracy: 2)")
    p.add_argument("--mesh", default=None, help="mesh level (coarse, draft, default, medium, fine, xfine, xxfine) or nx,nN,nM")
    p.add_argument("--mae-law", default=None, choices=("svk", "neohooke"), help="MAE elastic law (default svk, the paper's)")
    p.add_argument("--magnetization", default=None, choices=("linear", "zhao", "polar"),
                   help="magnetic term: the paper's linearised rotation (default), Zhao et al.'s -B.(F M_r) or the "
                        "polar rotation of F")
    p.add_argument("--lam-mae", type=float, default=None, help="MAE Lamé parameter / G_MAE (default 100)")
    p.add_argument("--kappa", type=float, default=None, help="eq. (2) stress dependence of the transformation temperatures")
    p.add_argument("--linear-solver", default=None, choices=("auto", "superlu", "pardiso"))


def model_from_args(args):
    """The :class:`~gripper_twin.fe.Model` of :func:`add_model_args`' options (see :func:`model_file_from_args`)."""
    return model_file_from_args(args).model


def _given(args, name):
    return getattr(args, name, None) is not None


def model_file_from_args(args):
    """A :class:`~gripper_twin.model_file.ModelFile` (model, scales, steps, field_steps, width) of the options.

    ``--model FILE`` first (its scales: h = thickness_mm, G = the MAE shear modulus), then ``--width-mm`` and
    ``--dimension`` (as the file's keys), then the dimensionless knobs given explicitly. Without ``--model``:
    today's built-in defaults (the paper's finger at ``--h-mm``/``--G-MPa`` where a command has them, else
    h = 5 mm, G = 1 MPa). ``--h-mm``/``--G-MPa`` together with ``--model`` are refused (the file sets the scales).
    Raises ParameterError (one line) for bad or contradictory input."""
    import dataclasses

    from ..errors import ParameterError, check_range
    from ..fe import Geometry
    from ..fe.presets import accuracy_preset
    from ..model_file import ModelFile, load_model_file

    width_mm = getattr(args, "width_mm", None)
    if width_mm is not None:
        check_range("--width-mm", width_mm, 0, 1e4, lo_open=True, unit="mm")
    dimension = getattr(args, "dimension", None)
    path = getattr(args, "model", None)
    if path:
        clash = [o for o, a in (("--h-mm", "h_mm"), ("--G-MPa", "G_MPa")) if _given(args, a)]
        if clash:
            raise ParameterError(f"{' and '.join(clash)} with --model {path}: the model file sets the scales "
                                 "(geometry.thickness_mm, mae.shear_modulus_kPa); give one or the other")
        over = {}
        if width_mm is not None:
            over["geometry.width_mm"] = width_mm
        if dimension is not None:
            over["solver.dimension"] = dimension
        mf = load_model_file(path, over)
        model, steps, field_steps = mf.model, mf.steps, mf.field_steps
        name = mf.name or path
    else:
        scales = scales_from_args(args)
        model = _builtin_model()
        mf = ModelFile(model=model, scales=scales, steps=0, field_steps=0,
                       name=f"built-in paper's finger (= {BUILTIN_MODEL} without its width)")
        geo_w = None if width_mm is None else width_mm * 1e-3 / scales.h_m
        dim = 2 if dimension is None else dimension
        if dim == 3 and geo_w is None:
            raise ParameterError("--dimension 3 needs --width-mm (or --model FILE with geometry.width_mm): "
                                 "a 3-D finger has a finite width")
        model = dataclasses.replace(model, geometry=dataclasses.replace(model.geometry, width=geo_w),
                                    solver=dataclasses.replace(model.solver, dimension=dim))
        preset = accuracy_preset("default")
        steps, field_steps = preset.steps, preset.field_steps
        name = mf.name
    # explicit dimensionless knobs over the file / defaults
    geo, mae, niti, solver = model.geometry, model.mae, model.niti, model.solver
    if _given(args, "length") or _given(args, "hN"):
        geo = Geometry(length=args.length if _given(args, "length") else geo.length,
                       h_N=args.hN if _given(args, "hN") else geo.h_N, width=geo.width)
    mae_kw = {f: getattr(args, a) for a, f in (("mae_law", "law"), ("magnetization", "magnetization"),
                                               ("lam_mae", "lam")) if _given(args, a)}
    if mae_kw:
        mae = dataclasses.replace(mae, **mae_kw)
    if _given(args, "kappa"):
        niti = dataclasses.replace(niti, kappa=args.kappa)
    sol_kw = {}
    if _given(args, "accuracy"):
        preset = accuracy_preset(args.accuracy)
        sol_kw.update(order=preset.order, mesh=preset.mesh)
        steps, field_steps = preset.steps, preset.field_steps
    if _given(args, "order"):
        sol_kw["order"] = args.order
    if _given(args, "mesh"):
        sol_kw["mesh"] = parse_mesh(args.mesh)
    if _given(args, "linear_solver"):
        sol_kw["linear_solver"] = args.linear_solver
    if sol_kw:
        solver = dataclasses.replace(solver, **sol_kw)
    if _given(args, "steps"):
        steps = field_steps = args.steps
    model = dataclasses.replace(model, geometry=geo, mae=mae, niti=niti, solver=solver)
    return dataclasses.replace(mf, model=model, steps=steps, field_steps=field_steps, name=name)


def _builtin_model():
    """Today's defaults: ``Model()`` with the 'default' accuracy preset's order and mesh."""
    import dataclasses

    from ..fe import Model
    from ..fe.presets import accuracy_preset

    preset = accuracy_preset("default")
    m = Model()
    return dataclasses.replace(m, solver=dataclasses.replace(m.solver, order=preset.order, mesh=preset.mesh))


def check_dimension(model, what: str) -> None:
    """Refuse ``dimension = 3`` where ``what`` has only the 2-D plane-strain model (one line, exit status 2)."""
    from ..errors import ParameterError

    if model.solver.dimension == 3:
        raise ParameterError(f"{what}: dimension 3 is not wired into {what} yet (it uses the 2-D plane-strain model); "
                             "use --dimension 2 or solver.dimension = 2")


def finger_solver(model):
    """The solver of ``model``: :func:`gripper_twin.fe.make_finger` (2-D Cantilever or 3-D Finger3D by
    ``model.solver.dimension``); without the 3-D solver in the package, dimension 3 is refused."""
    from .. import fe
    from ..errors import ParameterError

    make = getattr(fe, "make_finger", None)
    if make is None:
        if model.solver.dimension == 3:
            raise ParameterError("dimension 3 needs the 3-D solver (gripper_twin.fe.make_finger), which this version "
                                 "does not have; use --dimension 2 (plane strain)")
        return fe.Cantilever(model)
    return make(model)


def add_model_file_arg(p, what: str) -> None:
    """``--model FILE`` alone, for the stages built on a table or design made for one finger (``what``)."""
    p.add_argument("--model", default=None, metavar="FILE",
                   help=f"SI model file (TOML); {what} must match it (refused, naming the key, if not)")


def table_mismatch(mf, design) -> str | None:
    """Where the model file ``mf`` differs from a surrogate table's finger ``design`` (a ``FingerDesign``), or None."""
    from ..model_file import finger_mismatch

    return finger_mismatch(mf.model, design.h_N, design.length, design.niti, design.mae)


def require_finger(mf, what: str, *, design=None, finger=None) -> None:
    """Refuse (one line, exit 2) a model file that is not the finger ``what`` was built for: the surrogate
    table's ``design`` (dimensionless: l/h, h_N, materials) and/or the SI ``finger`` (a ``sim.design.FingerSpec``:
    thickness, shear modulus, length, h_N, width)."""
    import math

    from ..errors import ParameterError

    if design is None:
        check_dimension(mf.model, what)
    else:
        require_table_dimension(mf, what, design)
    if finger is not None:
        h = mf.scales.h_m
        pairs = [("geometry.thickness_mm", h * 1e3, finger.thickness_m * 1e3),
                 ("mae.shear_modulus_kPa", mf.scales.G_MAE_Pa / 1e3, finger.G_MAE_Pa / 1e3),
                 ("geometry.length_mm", mf.model.geometry.length * h * 1e3, finger.length_m * 1e3),
                 ("geometry.niti_thickness_mm", mf.model.geometry.h_N * h * 1e3, finger.h_N * finger.thickness_m * 1e3)]
        if mf.width_m is not None:
            pairs.append(("geometry.width_mm", mf.width_m * 1e3, finger.width_m * 1e3))
        for key, a, b in pairs:
            if not math.isclose(a, b, rel_tol=1e-6):
                raise ParameterError(f"{what}: the model file's {key} = {a:.6g} differs from the finger it is built "
                                     f"for ({b:.6g}); {what} cannot use another finger yet")
    if design is not None:
        why = table_mismatch(mf, design)
        if why:
            raise ParameterError(f"{what}: the model file differs from the surrogate table's finger in {why}; "
                                 "build a table for it (gripper-twin surrogate build --model FILE --out DIR) and pass it")


def require_table_dimension(mf, what: str, design) -> None:
    """Refuse (one line, exit 2) a model file whose ``solver.dimension`` is not the surrogate table's, or a 3-D
    table for another width: a 2-D table is per unit width, a 3-D one is the whole finger at its own width."""
    import math

    from ..errors import ParameterError

    dim, tdim = mf.model.solver.dimension, getattr(design, "dimension", 2)
    if dim != tdim:
        hint = ("the 3-D table models/paper_finger_3d (or build one: gripper-twin surrogate build --model FILE "
                "--dimension 3)" if dim == 3 else "a 2-D table (default models/paper_finger) or --dimension 3")
        raise ParameterError(f"{what}: the model file has solver.dimension = {dim} but the surrogate table is "
                             f"{tdim}-D (stiffness {design.stiffness_basis.replace('_', ' ')}); use {hint}")
    if tdim == 3:
        w_file = mf.model.geometry.width
        if w_file is None or not math.isclose(w_file, design.width, rel_tol=1e-6):
            h_mm = mf.scales.h_m * 1e3
            raise ParameterError(f"{what}: the model file's geometry.width_mm = "
                                 f"{'none' if w_file is None else f'{w_file * h_mm:.6g}'} but the 3-D surrogate table is "
                                 f"for {design.width * h_mm:.6g} mm; build a 3-D table for that width")


def parse_mesh(text: str | None, option: str = "--mesh"):
    """A mesh option: a level name, or ``nx,nN,nM`` cell counts returned as a tuple of ints; checked by
    :meth:`gripper_twin.fe.mesh.MeshSpec.from_level` (the one parser), its message prefixed with ``option``."""
    if not text:
        return text
    from ..errors import ParameterError
    from ..fe.mesh import MeshSpec

    try:
        spec = MeshSpec.from_level(text)
    except ParameterError as e:
        raise ParameterError(f"{option}: {e}") from None
    return text if "," not in text else (spec.nx, spec.nN, spec.nM)


def steps_from_args(args) -> tuple[int, int]:
    """(steps, field_steps): an explicit ``--steps`` wins over ``--accuracy``, which wins over the model file
    (``--steps 0`` fails validation)."""
    mf = model_file_from_args(args)
    return mf.steps, mf.field_steps


# ------------------------------------------------------------------------------------------ SI options


def add_field_args(p, flag: str, default: float | None, help_dimensionless: str, help_si: str | None = None) -> None:
    """A field option in two spellings, mutually exclusive: ``--FLAG`` (dimensionless, in sqrt(G_MAE/mu0)) and
    ``--FLAG-kA-m`` (SI). Read it back with :func:`field_from_args`."""
    dest = flag.lstrip("-").replace("-", "_")
    g = p.add_mutually_exclusive_group()
    g.add_argument(flag, type=float, default=default, dest=dest, help=help_dimensionless)
    g.add_argument(f"{flag}-kA-m", type=float, default=None, dest=f"{dest}_kA_m", metavar="KA_M",
                   help=help_si or f"the same field in kA/m (h = 5 mm, G_MAE = 1 MPa unless stated); instead of {flag}")


def field_from_args(args, flag: str, scales=None) -> float | None:
    """The dimensionless field of :func:`add_field_args`' options (the kA/m one converted with ``scales``,
    default :data:`gripper_twin.units.PAPER_SCALES`)."""
    from ..errors import check_range

    dest = flag.lstrip("-").replace("-", "_")
    si = getattr(args, f"{dest}_kA_m", None)
    if si is None:
        return getattr(args, dest)
    if scales is None:
        from ..units import PAPER_SCALES as scales
    return scales.field_from_kA_m(check_range(f"{flag}-kA-m", si, -1e5, 1e5, unit="kA/m"))


def add_scales_args(p, h_mm: float = 5.0, G_MPa: float = 1.0) -> None:
    """``--h-mm`` and ``--G-MPa``: the scales of SI inputs and outputs (defaults: the paper's 5 mm, 1 MPa)."""
    p.add_argument("--h-mm", type=float, default=None, help=f"finger thickness h in mm (default {h_mm:g}, the paper's; "
                   "with --model: the file's)")
    p.add_argument("--G-MPa", type=float, default=None, help=f"MAE shear modulus in MPa (default {G_MPa:g}, the paper's; "
                   "with --model: the file's)")


def scales_from_args(args):
    """:class:`~gripper_twin.units.Scales` of ``--h-mm`` / ``--G-MPa`` (checked, finite and positive)."""
    from ..errors import check_range
    from ..units import Scales

    h = getattr(args, "h_mm", None)
    G = getattr(args, "G_MPa", None)
    h = check_range("--h-mm", 5.0 if h is None else h, 0, 1e4, lo_open=True, unit="mm")
    G = check_range("--G-MPa", 1.0 if G is None else G, 0, 1e6, lo_open=True, unit="MPa")
    return Scales(G_MAE_Pa=G * 1e6, h_m=h * 1e-3)


# ------------------------------------------------------------------------------------------ --json PATH|-

_json_stdout: list = []   # the real stdout while human-readable lines are redirected (see human_output)


def add_json_arg(p, help: str | None = "write the result as JSON (- for standard output)") -> None:
    """``--json PATH|-``; ``-`` writes the JSON to standard output and moves the other lines to stderr."""
    p.add_argument("--json", default=None, metavar="PATH|-", help=help)


def json_to_stdout(args) -> bool:
    return getattr(args, "json", None) == "-"


@contextlib.contextmanager
def human_output(args):
    """While a command runs with ``--json -``: its ``print`` lines go to stderr, the JSON alone to stdout."""
    if not json_to_stdout(args):
        yield
        return
    _json_stdout.append(sys.stdout)
    try:
        with contextlib.redirect_stdout(sys.stderr):
            yield
    finally:
        _json_stdout.pop()


def write_json(path, data) -> None:
    """Write ``data`` as indented JSON (numpy values converted): atomically to ``path``, or to stdout for ``-``."""
    from ..io import atomic_write_text, json_default

    text = json.dumps(data, indent=2, default=json_default)
    if str(path) == "-":
        out = _json_stdout[-1] if _json_stdout else sys.stdout
        out.write(text + "\n")
        out.flush()
        return
    atomic_write_text(Path(path), text)
    print(f"wrote {path}")


# ------------------------------------------------------------------------------------------ rerun sinks


def add_rerun_sink_args(p) -> None:
    """rerun's live-viewing options (the names of ``rr.script_add_args``, mutually exclusive): instead of the
    command's ``.rrd`` file, ``--connect [--url URL]`` sends the recording to a running viewer, ``--spawn`` starts
    one, ``--serve`` (alias ``--serve-web``) serves a web viewer until Ctrl-C. Read them with :func:`rerun_sink`."""
    g = p.add_argument_group("live viewing (instead of the .rrd file)")
    x = g.add_mutually_exclusive_group()
    x.add_argument("--connect", dest="rerun_sink", action="store_const", const="connect",
                   help="send the recording to a running rerun viewer (see --url)")
    x.add_argument("--spawn", dest="rerun_sink", action="store_const", const="spawn",
                   help="start a rerun viewer and send the recording to it")
    x.add_argument("--serve", "--serve-web", dest="rerun_sink", action="store_const", const="serve",
                   help="serve the recording to a web viewer (opens a browser; Ctrl-C ends)")
    g.add_argument("--url", default=None, help="viewer address for --connect (default: rerun's, rerun+http://127.0.0.1:9876/proxy)")


def rerun_sink(args) -> str:
    """``"file"`` (default), ``"connect"``, ``"spawn"`` or ``"serve"``."""
    return getattr(args, "rerun_sink", None) or "file"


def recording_target(args, path: str | None, name: str) -> str | None:
    """The ``.rrd`` file a command records into: ``path`` for the file sink; for a live sink ``path`` or, without
    one, a temporary file (:func:`deliver_recording` sends it, then deletes the temporary one)."""
    if rerun_sink(args) == "connect":
        check_viewer(getattr(args, "url", None))    # before the run, not after it
    if rerun_sink(args) == "file" or path:
        return path
    import tempfile

    d = Path(tempfile.mkdtemp(prefix="gripper_twin_rerun_"))
    args._rerun_tmp = d
    return str(d / f"{name}.rrd")


def rerun_stream(args, app_id: str = "gripper_twin"):
    """A ``rerun.RecordingStream`` connected to the live sink of :func:`add_rerun_sink_args` (``--connect``:
    ``connect_grpc(--url)``, ``--spawn``: ``spawn()``, ``--serve``: ``serve_grpc()`` + a web viewer), or None for the
    file sink. End it with :func:`close_rerun_stream`."""
    sink = rerun_sink(args)
    if sink == "file":
        return None
    from ..errors import ParameterError

    try:
        import rerun as rr
    except ImportError:  # pragma: no cover - rerun-sdk is a dependency
        raise ParameterError("live viewing needs rerun-sdk (pip install 'rerun-sdk>=0.41,<0.42')") from None
    if sink == "connect":
        check_viewer(getattr(args, "url", None))
    rec = rr.RecordingStream(app_id)
    rec.set_log_time_enabled(False)
    rec.set_log_tick_enabled(False)
    if sink == "connect":
        rec.connect_grpc(getattr(args, "url", None))
    elif sink == "spawn":
        # the viewer of this environment's rerun-sdk (its bin folder need not be on PATH)
        import shutil

        exe = shutil.which("rerun", path=str(Path(sys.executable).parent)) or shutil.which("rerun")
        if exe is None:
            raise OSError("--spawn: no rerun viewer executable next to this Python or on PATH (rerun-sdk installs one)")
        try:
            rr.spawn(executable_path=exe, recording=rec)
        except RuntimeError as e:
            raise OSError(f"--spawn: the rerun viewer did not start ({str(e).splitlines()[0]})") from None
    else:
        rr.serve_web_viewer(open_browser=True, connect_to=rec.serve_grpc())
    return rec


def live_target(args, path: str | None, app_id: str):
    """(target, stream) of a command that records while it runs (scene run, grasp): for the file sink
    (``path``, None); for a live sink the stream of :func:`rerun_stream`, which the recorder feeds during the
    run, and with ``path`` as well the pair ``(path, stream)`` (file and viewer). End the stream with
    :func:`close_rerun_stream`."""
    if rerun_sink(args) == "file":
        return path, None
    stream = rerun_stream(args, app_id)
    return ((path, stream) if path else stream), stream


DEFAULT_VIEWER_URL = "rerun+http://127.0.0.1:9876/proxy"
FLUSH_TIMEOUT_S = 60.0     # a live stream's flush gives up after this (rerun's default waits forever)


def check_viewer(url: str | None, timeout_s: float = 5.0) -> None:
    """Refuse ``--connect`` in one line when nothing listens at the viewer's address (rerun itself would keep
    the data queued and a flush would wait for a viewer for ever)."""
    import socket
    from urllib.parse import urlsplit

    u = urlsplit((url or DEFAULT_VIEWER_URL).removeprefix("rerun+"))
    host, port = u.hostname or "127.0.0.1", u.port or 9876
    try:
        with socket.create_connection((host, port), timeout=timeout_s):
            pass
    except OSError:
        raise ConnectionError(f"no rerun viewer is listening at {url or DEFAULT_VIEWER_URL} (start one with "
                              "`rerun`, or use --spawn / --serve)") from None


def close_rerun_stream(args, rec, wait: bool = True) -> None:
    """Flush and disconnect; with ``--serve`` keep serving until Ctrl-C (what ``rr.script_teardown`` does),
    unless ``wait`` is False (a failed run)."""
    if rec is None:
        return
    from ..replay.recording import flush_stream

    if wait:
        flush_stream(rec, FLUSH_TIMEOUT_S)
    else:                   # a failed run: its own error is the one to report
        with contextlib.suppress(OSError):
            flush_stream(rec, FLUSH_TIMEOUT_S)
    if wait and rerun_sink(args) == "serve":
        import time

        print("serving the web viewer; Ctrl-C to stop", file=sys.stderr)
        try:
            while True:
                time.sleep(1)
        except KeyboardInterrupt:
            pass
    rec.disconnect()


def deliver_recording(args, path, app_id: str = "gripper_twin") -> None:
    """Send a written ``.rrd`` to the live sink (no-op for the file sink), then remove it if it was a temporary
    file of :func:`recording_target`.

    The recording is made in full first, then its chunks are streamed (``rr.send_chunks``); the runs take seconds,
    so the viewer shows the replay as the command ends. The file's blueprint is not sent (the viewer lays the
    entities out itself)."""
    if rerun_sink(args) == "file" or path is None:
        return
    import rerun as rr
    from rerun.chunk import RrdReader

    rec = rerun_stream(args, app_id)
    try:
        rr.send_chunks(RrdReader(path).stream(), recording=rec)
        print(f"sent {path} to the rerun viewer ({rerun_sink(args)})")
    finally:
        close_rerun_stream(args, rec)
        tmp = getattr(args, "_rerun_tmp", None)
        if tmp is not None:
            import shutil

            shutil.rmtree(tmp, ignore_errors=True)


# ------------------------------------------------------------------------------------------ errors → exit status


def exit_status(exc: BaseException) -> int:
    """2 for bad input (ParameterError, a missing input file), 1 for runtime failures, 130 for Ctrl-C."""
    from ..errors import ParameterError

    if isinstance(exc, KeyboardInterrupt):
        return 130
    if isinstance(exc, ParameterError):
        return 2
    if isinstance(exc, (FileNotFoundError, NotADirectoryError, IsADirectoryError)):
        return 2
    return 1


def is_reported_error(exc: BaseException) -> bool:
    """True for the errors the CLI reports in one line (the rest are bugs: their traceback is kept)."""
    from ..errors import ConvergenceError, ParameterError

    if isinstance(exc, (ParameterError, ConvergenceError, OSError)):
        return True
    return isinstance(exc, RuntimeError) and type(exc).__module__.startswith("gripper_twin.")


def error_line(command: str, exc: BaseException) -> str:
    msg = str(exc).splitlines()[0] if str(exc) else type(exc).__name__
    return f"{PROG} {command}: error: {msg}"


def _silence_stdout() -> None:
    """After a broken pipe: point stdout at /dev/null so the interpreter's final flush does not fail again."""
    try:
        devnull = os.open(os.devnull, os.O_WRONLY)
        os.dup2(devnull, sys.stdout.fileno())
    except (OSError, ValueError, AttributeError):  # pragma: no cover - stdout without a file descriptor
        pass


def flush_stdout() -> bool:
    """Flush stdout; after a broken pipe silence it (the reader has gone: not an error). True if it was broken."""
    try:
        sys.stdout.flush()
        return False
    except BrokenPipeError:
        _silence_stdout()
        return True


def run_command(func, args) -> int:
    """Run ``func(args)`` with the exit-status mapping of :func:`exit_status` and one-line error messages."""
    command = getattr(args, "command", "") or ""
    try:
        with human_output(args):
            rc = int(func(args) or 0)
        sys.stdout.flush()
        return rc
    except BrokenPipeError:
        _silence_stdout()
        return 0
    except KeyboardInterrupt:
        print(f"{PROG}: interrupted", file=sys.stderr)
        return 130
    except Exception as e:
        if is_reported_error(e):
            print(error_line(command, e), file=sys.stderr)
            return exit_status(e)
        if os.environ.get("GRIPPER_TWIN_DEBUG"):
            raise
        print(f"{PROG} {command}: internal error: {type(e).__name__}: {str(e).splitlines()[0] if str(e) else ''} "
              f"(a bug; GRIPPER_TWIN_DEBUG=1 shows the traceback)", file=sys.stderr)
        return 1
