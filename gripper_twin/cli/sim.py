"""``gripper-twin grasp`` and ``gripper-twin sim validate|bench|model|render``."""
from __future__ import annotations

import json
import time
from pathlib import Path

from ..errors import ParameterError
from .common import (add_field_args, add_model_file_arg, add_rerun_sink_args, close_rerun_stream, field_from_args,
                     live_target, model_file_from_args, require_finger, rerun_sink, write_json)

GRASP_HELP = "MuJoCo gripper: program, close on an object with the field, report the grip force (N)"
SIM_HELP = "MuJoCo gripper: validate against the FE, bench, write the model, render"


def _design_args(p):
    from ..sim.design import STIFFNESS_MODES

    p.add_argument("--table", default=None, help="surrogate table (file or folder; default: the shipped paper finger)")
    add_field_args(p, "--H-program", None, "programming field, dimensionless (default 0.1 = 89 kA/m)",
                   "programming field in kA/m (with the design's G_MAE); instead of --H-program")
    p.add_argument("--retention", type=float, default=None, help="retained phase strain after heating (default 1)")
    p.add_argument("--segments", type=int, default=None, help="hinge segments per finger (default 8)")
    p.add_argument("--timestep", type=float, default=None, help="physics time step in s (default 0.001)")
    p.add_argument("--stiffness", default=None,
                   choices=STIFFNESS_MODES,
                   help="joint stiffness rule (default calibrated: C_yy, C_θθ = FE; tip-rotation: uniform k = N/C_θθ)")
    p.add_argument("--width-mm", type=float, default=None, help="finger width in mm (default: the model file's, else 10)")
    p.add_argument("--dimension", type=int, default=None, choices=(2, 3),
                   help="surrogate of the plane-strain finger × width (2, default) or of the 3-D finger at its width "
                        "(3; default table models/paper_finger_3d); overrides the model file's solver.dimension")
    add_model_file_arg(p, "the surrogate table")


def _object_args(p):
    p.add_argument("--object", default=None, choices=("box", "sphere", "cylinder"), help="object shape (default box)")
    p.add_argument("--object-size-mm", default=None,
                   help="box: x,y,z edges; sphere: diameter; cylinder: diameter,length (axis along the finger width)")
    p.add_argument("--object-mass-g", type=float, default=None, help="object mass in g (default 10)")
    p.add_argument("--friction", type=float, default=None, help="finger–object friction coefficient (default 0.8)")
    p.add_argument("--table-top", action="store_true", help="put the object on a table (lowered away after closing)")


def _design_from_args(args):
    from ..sim.design import FingerSpec, GripperDesign, ObjectSpec, load_design

    base = GripperDesign()
    scene_path = getattr(args, "scene", None)
    if scene_path and Path(scene_path).suffix.lower() == ".json":
        base = load_design(scene_path)
    kw = {}
    args.H_program = _H_program(args, base)
    for a, k in (("H_program", "H_program"), ("retention", "retention"), ("segments", "segments"),
                 ("timestep", "timestep"), ("stiffness", "stiffness"), ("table", "surrogate")):
        v = getattr(args, a, None)
        if v is not None:
            kw[k] = v
    fd = base.finger.__dict__.copy()
    if getattr(args, "model", None):
        # the finger of the model file (SI); its materials must be the surrogate table's (checked in _surrogate)
        mf = _model_file(args)
        h = mf.scales.h_m
        fd.update(length_m=mf.model.geometry.length * h, thickness_m=h, h_N=mf.model.geometry.h_N,
                  G_MAE_Pa=mf.scales.G_MAE_Pa)
        if mf.width_m is not None:
            fd["width_m"] = mf.width_m
    if getattr(args, "width_mm", None) is not None:
        fd["width_m"] = args.width_mm * 1e-3
    if fd != base.finger.__dict__:
        kw["finger"] = FingerSpec(**fd)
    if _dimension(args) == 3 and "surrogate" not in kw and base.surrogate is None:
        from ..surrogate import default_table_path

        kw["surrogate"] = str(default_table_path(3))     # the scene then names its (3-D) table
    if hasattr(args, "object") and base.object is not None:
        od = dict(base.object.__dict__)
        if args.object is not None:
            od["shape"] = args.object
            od["size_m"] = {"box": (0.02, 0.02, 0.02), "sphere": (0.02,), "cylinder": (0.02, 0.02)}[args.object]
        if args.object_size_mm:
            try:
                od["size_m"] = tuple(float(v) * 1e-3 for v in str(args.object_size_mm).split(","))
            except ValueError:
                raise ParameterError(f"--object-size-mm {args.object_size_mm!r}: expected comma-separated numbers") from None
        if args.object_mass_g is not None:
            od["mass_kg"] = args.object_mass_g * 1e-3
        if args.friction is not None:
            od["friction"] = args.friction
        kw["object"] = ObjectSpec(**od)
        if args.table_top:
            kw["table"] = True
    return base.replace(**kw)


def _H_program(args, design):
    """The dimensionless programming field of ``--H-program`` or ``--H-program-kA-m`` (scales of ``design``), or None."""
    from ..units import Scales

    return field_from_args(args, "--H-program", Scales(G_MAE_Pa=design.finger.G_MAE_Pa, h_m=design.finger.thickness_m))


def _model_file(args):
    """The ``--model`` file with ``--width-mm`` / ``--dimension`` (the sim options such as ``--steps`` are physics
    steps, not FE knobs)."""
    import argparse

    return model_file_from_args(argparse.Namespace(model=args.model, width_mm=getattr(args, "width_mm", None),
                                                   dimension=getattr(args, "dimension", None)))


def _dimension(args) -> int | None:
    """The surrogate's dimension asked for: ``--dimension``, else the model file's ``solver.dimension``, else None."""
    if getattr(args, "dimension", None) is not None:
        return args.dimension
    if getattr(args, "model", None):
        return _model_file(args).model.solver.dimension
    return None


def _surrogate(args, design):
    """The surrogate table: ``--table``, else the design's, else the shipped one of the dimension asked for (3: the
    3-D finger at 10 mm, ``models/paper_finger_3d``). A model file must be the table's finger and dimension."""
    from ..surrogate import Surrogate, default_table_path, load

    dim = _dimension(args)
    path = getattr(args, "table", None) or design.surrogate or (default_table_path(dim) if dim == 3 else None)
    table = load(path)
    if getattr(args, "model", None):
        require_finger(_model_file(args), getattr(args, "command", "grasp"), design=table.spec.design)
    elif dim is not None and dim != table.spec.design.dimension:
        raise ParameterError(f"--dimension {dim} but the surrogate table {path} is {table.spec.design.dimension}-D")
    return Surrogate(table)


# ---------------------------------------------------------------------------------------------- grasp
def add_grasp_args(p) -> None:
    p.add_argument("--scene", default=None, help="scene: an MJCF written by gripper-twin (sim model / --write-scene) or a design JSON")
    p.add_argument("--field", type=float, default=90.0, help="grip field in kA/m (default 90, the paper's)")
    p.add_argument("--json", default=None, help="write the result as JSON")
    p.add_argument("--write-scene", default=None, help="also write the generated MJCF here")
    p.add_argument("--png", default=None, help="render the gripped state to this PNG (MUJOCO_GL=egl/osmesa)")
    p.add_argument("--rerun", "--rrd", dest="rrd", default=None, help="write a rerun recording (.rrd) of the grasp")
    p.add_argument("--ramp-s", type=float, default=0.2, help="field ramp duration in s (default 0.2)")
    p.add_argument("--hold-s", type=float, default=0.5, help="hold time after release in s (default 0.5)")
    p.add_argument("--quiet", action="store_true")
    _design_args(p)
    _object_args(p)
    add_rerun_sink_args(p)


def run_grasp(args) -> int:
    from ..sim.contact import grasp as grasp_run
    from ..sim.mjcf import build_scene, load_scene
    from ..sim.simulator import GripperSim

    log = (lambda *a: None) if args.quiet else print
    t0 = time.perf_counter()
    if args.scene and Path(args.scene).suffix.lower() == ".xml":
        scene = load_scene(args.scene)
        design = scene.design
        if any(getattr(args, a) is not None for a in ("segments", "timestep", "stiffness", "object", "width_mm", "model")):
            raise ParameterError("--scene FILE.xml fixes the design; change it in the file or pass a design JSON")
        args.H_program = _H_program(args, design)
        sur = _surrogate(args, design)
        sim = GripperSim(scene, sur)
        if args.H_program is not None or args.retention is not None:
            sim.program(args.H_program if args.H_program is not None else design.H_program,
                        args.retention if args.retention is not None else design.retention)
    else:
        design = _design_from_args(args)
        sur = _surrogate(args, design)
        scene = build_scene(design, sur)
        sim = GripperSim(scene, sur)
    if args.write_scene:
        scene.write(args.write_scene)
        log(f"wrote {args.write_scene}")
    log(f"gripper-twin grasp: model ready in {time.perf_counter() - t0:.2f} s")
    recorder = None
    # a live viewer is fed while the grasp runs (every 0.2 s of wall time and at each phase's end)
    target, stream = live_target(args, args.rrd, "gripper_twin_grasp")
    try:
        if target:
            from ..sim.recording import make_recorder

            recorder = make_recorder(target)
        res = grasp_run(sim=sim, H_grip_kA_m=args.field, ramp_s=args.ramp_s, hold_s=args.hold_s, log=log,
                        recorder=recorder)
    except BaseException:
        close_rerun_stream(args, stream, wait=False)
        raise
    w = design.finger.width_m
    how = ("3-D surrogate: the finite-width finger" if sur.dimension == 3
           else "2-D surrogate: plane strain per unit width × width")
    print(f"grip force: {res.grip_force_N:.3f} N per finger ({how}; mean normal force; "
          + ", ".join(f"{F}: {fc.normal_N:.3f} N" for F, fc in res.fingers.items())
          + f") at {args.field:g} kA/m for {w * 1e3:g} mm wide fingers; object "
          + ("HELD" if res.held else "NOT HELD") + f" (slip {res.slip_m * 1e3:.3f} mm, weight {res.weight_N:.3f} N, "
          f"friction capacity {res.friction_capacity_N:.3f} N)")
    print(f"  paper §4 blocked estimate: 1.25 N (width not stated); {res.coupling['updates']} model updates from the "
          f"surrogate, {res.coupling['surrogate_evaluations']} surrogate evaluations (all when programmed)")
    if args.png:
        from ..sim.render import render, save_png

        save_png(render(sim.model, sim.data, camera="front"), args.png)
        log(f"wrote {args.png}")
    if args.json:
        write_json(args.json, {**res.to_dict(), "surrogate_dimension": sur.dimension,
                               "stiffness_basis": sur.stiffness_basis, "width_mm": w * 1e3})
    if stream is not None:
        print(f"streamed the replay to the rerun viewer ({rerun_sink(args)})")
    close_rerun_stream(args, stream)
    return 0


# ---------------------------------------------------------------------------------------------- sim ...
def add_sim_args(p) -> None:
    sub = p.add_subparsers(dest="sim_command", required=True)
    v = sub.add_parser("validate", help="MuJoCo vs FE: free tip, tip stiffness, blocked force (paper §4)")
    _design_args(v)
    v.add_argument("--fields", default=None, help="comma-separated dimensionless fields for (1) and (2) "
                                                  "(default -0.2,-0.1,0,0.05,0.1,0.15,0.2)")
    v.add_argument("--no-grip-force", action="store_true", help="skip the direct grip_force() FE run at 90 kA/m")
    v.add_argument("--json", default=None)
    vc = sub.add_parser("validate-contact", help="MuJoCo's per-finger normal force on an object vs FE contact (issue 18)")
    _design_args(vc)
    vc.add_argument("--sizes-mm", default="5,10,20,40", help="object sizes in mm (cylinder diameter, box edge)")
    vc.add_argument("--shapes", default="cylinder,box", help="comma-separated: cylinder, box")
    vc.add_argument("--places", default="tip,mid", help="comma-separated: tip (over the tip corner), mid (mid-finger)")
    vc.add_argument("--fields-kA-m", default="22,45,90,134,178", help="grip fields in kA/m, in the order ramped")
    vc.add_argument("--json", default=None)
    b = sub.add_parser("bench", help="physics steps/s on one core, surrogate update cost; --sweep: accuracy and speed vs N")
    _design_args(b)
    b.add_argument("--steps", type=int, default=20000, help="physics steps per timing (default 20000)")
    b.add_argument("--sweep", default=None, help="comma-separated N values to compare (e.g. 4,6,8,10,16)")
    b.add_argument("--json", default=None)
    mo = sub.add_parser("model", help="write the generated MJCF (and the design JSON next to it)")
    _design_args(mo)
    _object_args(mo)
    mo.add_argument("--out", default=None, help="output .xml (default: <temp>/gripper_twin/gripper_scene.xml)")
    r = sub.add_parser("render", help="render the programmed and the closed gripper to a PNG (offscreen)")
    _design_args(r)
    _object_args(r)
    r.add_argument("--out", default="docs/grasp.png")
    r.add_argument("--field", type=float, default=90.0, help="grip field in kA/m (default 90)")


def run_sim(args) -> int:
    sc = args.sim_command
    design = _design_from_args(args)
    sur = _surrogate(args, design)
    if sc == "validate":
        from ..sim.validate import DEFAULT_FIELDS, format_report, validate

        fields = DEFAULT_FIELDS
        if args.fields:
            try:
                fields = tuple(float(v) for v in args.fields.split(","))
            except ValueError:
                raise ParameterError(f"--fields {args.fields!r}: expected comma-separated numbers") from None
        print(f"gripper-twin sim validate: N = {design.segments}, dt = {design.timestep:g} s, stiffness = {design.stiffness}, "
              f"H_program = {design.H_program}, retention = {design.retention}")
        rep = validate(sur, design, fields, check_grip_force=not args.no_grip_force)
        print(format_report(rep))
        if args.json:
            write_json(args.json, rep.to_dict())
        return 0
    if sc == "validate-contact":
        from ..sim.contact_validation import cases_from_text, format_rows, surrogate_fields, validate_contact

        cases, fields = cases_from_text(args.shapes, args.places, args.sizes_mm, args.fields_kA_m)
        surrogate_fields(sur, design, fields)   # refuse a bad field before the FE work (3-D: minutes)
        if sur.dimension == 3:   # the FE reference on the 3-D finger (gripper_twin/sim/contact_validation3d.py)
            from ..sim.contact_validation3d import FEContactReference3D, validate_contact3d

            print("FE: programming the table's 3-D finger ...")
            fe = FEContactReference3D(sur.table, design.H_program, design.retention)
            print(f"  done in {fe.program_s:.1f} s")
            rows = validate_contact3d(sur, design, cases, fields, fe, log=print)
        else:
            rows = validate_contact(sur, design, cases, fields, log=print)
        print(format_rows(rows))
        if args.json:
            write_json(args.json, {"rows": rows, "design": design.to_dict()})
        return 0
    if sc == "bench":
        from ..sim.bench import bench_speed, sweep_segments

        res = bench_speed(sur, design, n_steps=args.steps)
        print(f"gripper-twin sim bench: two fingers + object gripped at 90 kA/m ({res['contacts']} contacts), "
              f"N = {res['segments_per_finger']}, dt = {res['timestep_s'] * 1e3:g} ms, {res['integrator']}, one core")
        for k, v in res.items():
            print(f"  {k:<40} {v:,.4g}" if isinstance(v, float) else f"  {k:<40} {v}")
        out = {"speed": res}
        if args.sweep:
            Ns = [int(v) for v in args.sweep.split(",")]
            print("accuracy and speed vs N (free tip over H = 0, 0.1, 0.2; blocked force at 90 kA/m):")
            out["sweep"] = sweep_segments(sur, Ns, design, log=print)
        if args.json:
            write_json(args.json, out)
        return 0
    if sc == "model":
        from ..sim.mjcf import build_scene

        scene = build_scene(design, sur)
        path = scene.write(args.out)
        from ..io import atomic_write_text

        atomic_write_text(path.with_suffix(".design.json"), json.dumps(design.to_dict(), indent=2))
        print(f"wrote {path} (gap {scene.gap_m * 1e3:.2f} mm, N = {design.segments}) and {path.with_suffix('.design.json')}")
        return 0
    if sc == "render":
        from ..sim.render import render_grasp_figure

        path = render_grasp_figure(design, sur, args.out, H_grip_kA_m=args.field)
        print(f"wrote {path}")
        return 0
    raise ParameterError(f"unknown sim command {sc!r}")
