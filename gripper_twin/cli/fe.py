"""``gripper-twin program`` (one load program of the FE model) and ``gripper-twin grip-force`` (paper §4; with
``--contact``, the grip force on a rigid object by FE contact)."""
from __future__ import annotations

from .common import (add_field_args, add_json_arg, add_model_args, add_scales_args, field_from_args, finger_solver,
                     model_file_from_args, model_from_args, steps_from_args, write_json)
from .replay import add_rerun_option, maybe_record, wants_recording

PROGRAM_HELP = "run one load program (default: the paper's Fig. 3) and print the stages"
GRIP_FORCE_HELP = "paper §4: blocked grip force of a programmed finger (N)"
DEFAULT_WIDTH_MM = 10.0   # grip-force without --model: the paper's finger as models/paper_finger/model.toml


def add_program_args(p) -> None:
    add_model_args(p)
    add_field_args(p, "--H", 0.1, "programming field (dimensionless, default 0.1 = 89 kA/m)",
                   "programming field in kA/m (converted with the model's scales; paper's finger: 89.2 kA/m = 0.1); instead of --H")
    p.add_argument("--steps", type=int, default=None,
                   help="load steps per stage (default from --accuracy: 10 for cooling/heating, 2 per field ramp)")
    p.add_argument("--heat", action="store_true", help="append a heating stage to 353 K (above Af)")
    p.add_argument("--spec", default=None, help="program file (.toml or .json) instead of the paper's program")
    add_json_arg(p)
    add_rerun_option(p)


def run_program(args) -> int:
    import math

    from ..fe import load_program, paper_program

    mf = model_file_from_args(args)
    model, sc, steps, field_steps = mf.model, mf.scales, mf.steps, mf.field_steps
    H = field_from_args(args, "--H", sc)
    program = load_program(args.spec, sc, mf.width_m) if args.spec else paper_program(H=H, steps=steps, heat=args.heat,
                                                                                    field_steps=field_steps)
    if args.spec and args.steps is not None:
        program = program.with_steps(args.steps)
    result = finger_solver(model).run(program, keep_states=wants_recording(args))
    print(f"gripper-twin program: {mf.summary()}")
    print(f"  h_N = {model.geometry.h_N}, l/h = {model.geometry.length}, P{model.solver.order}, "
          f"{result.dofs} dofs, {result.newton_iterations} Newton iterations, {result.wall_s:.2f} s")
    print(f"{'stage':<12}{'H':>8}{'Theta/K':>9}{'tip ux/h':>11}{'tip uy/h':>11}{'rot/deg':>9}{'uy/mm':>9}{'max e_ph,xx':>13}")
    for name, r in result.stages.items():
        print(f"{name:<12}{r.H:>8.4f}{r.Theta:>9.1f}{r.tip_ux:>11.4f}{r.tip_uy:>11.4f}{math.degrees(r.tip_rotation):>9.2f}"
              f"{sc.length_to_mm(r.tip_uy):>9.3f}{r.max_phase_strain_xx:>13.5f}")
    print(f"(dimensionless: lengths in h, field in sqrt(G_MAE/mu0); mm for h = {sc.h_m * 1e3:g} mm, "
          f"G_MAE = {sc.G_MAE_Pa / 1e6:g} MPa)")
    if args.json:
        write_json(args.json, {**result.to_dict(scales=sc), "model_summary": mf.summary(), "model_file": mf.path})
    maybe_record(args, result)
    return 0


def add_grip_force_args(p) -> None:
    add_model_args(p)
    add_field_args(p, "--H-program", None, "programming field (dimensionless; default 0.1)",
                   "programming field in kA/m (converted with the model's scales); instead of --H-program")
    p.add_argument("--H-kA-m", type=float, default=90.0, help="grip field in kA/m (default 90, the paper's)")
    add_scales_args(p)
    p.add_argument("--patch", default="tip", choices=("tip", "contact"), help="held patch: end face (default) or top surface")
    p.add_argument("--steps", type=int, default=None, help="load steps per stage (default from --accuracy)")
    c = p.add_argument_group("contact with a rigid object (FE contact instead of a held patch)")
    c.add_argument("--contact", action="store_true", help="grip a rigid object by FE contact (top face and end face)")
    c.add_argument("--object", default="cylinder", choices=("cylinder", "box", "sphere"),
                   help="object shape (default cylinder; sphere: --dimension 3 only, centred on mid-width)")
    c.add_argument("--object-size-mm", default="10", help="D[,L]: cylinder diameter or box side, and its length "
                                                           "along the finger's width (default 10; 3-D: no L = it spans "
                                                           "the width, L = centred on mid-width)")
    c.add_argument("--object-at-mm", default=None, help="X,Y: object centre in the finger frame (x along the finger "
                                                        "from the clamp, y toward the MAE side); required with --contact")
    c.add_argument("--friction", type=float, default=0.0, help="Coulomb friction coefficient (default 0)")
    c.add_argument("--object-gap-mm", type=float, default=None, help="move the object along y until its smallest gap "
                                                                     "to the programmed finger is this (0: touching)")
    add_json_arg(p, help=None)


def _floats(name: str, text: str, n: tuple[int, ...]) -> list[float]:
    from ..errors import ParameterError

    try:
        v = [float(x) for x in str(text).split(",")]
    except ValueError:
        v = []
    if len(v) not in n:
        raise ParameterError(f"{name} = {text!r}: expected {' or '.join(str(k) for k in n)} comma-separated numbers (mm)")
    return v


def run_contact_grip(args, sc, width_m: float, H_grip: float, H_prog: float) -> int:
    """``grip-force --contact``: thin adapter over :func:`gripper_twin.fe.grip_contact.contact_grip`."""
    from ..errors import ParameterError, check_range
    from ..fe.contact import ContactSettings
    from ..fe.grip_contact import contact_grip
    from ..fe.obstacles import obstacle_from_spec

    if args.object_at_mm is None:
        raise ParameterError("--object-at-mm X,Y is required with --contact")
    size = _floats("--object-size-mm", args.object_size_mm, (1, 2))
    at = _floats("--object-at-mm", args.object_at_mm, (2,))
    mu = check_range("friction", args.friction, 0.0, 100.0)
    steps = steps_from_args(args)[0]
    gap = None
    if args.object_gap_mm is not None:
        gap = sc.length_from_mm(check_range("object_gap_mm", args.object_gap_mm, -1.0, 1e4, unit="mm"))
    model = model_from_args(args)
    if model.solver.dimension == 3:
        return _run_contact_grip3d(args, sc, model, size, at, mu, steps, gap, H_grip, H_prog)
    ob, length_mm = obstacle_from_spec(args.object, size, at, sc)
    w = width_m if length_mm is None else min(width_m, length_mm * 1e-3)
    r = contact_grip(model, ob, H_grip=H_grip, H_program=H_prog, steps=steps, grip_steps=steps,
                     settings=ContactSettings(mu=mu), gap=gap, width_m=w, scales=sc)
    patch = "none" if r.patch_mm is None else f"{r.patch_mm[0]:.2f}-{r.patch_mm[1]:.2f} mm along the face"
    print(f"contact grip force: {r.force_N:.3f} N normal, {r.tangential_N:.3f} N tangential on the {r.obstacle} "
          f"for a contact width of {w * 1e3:g} mm (H = {args.H_kA_m:g} kA/m, programmed at H = {H_prog:.4f}); "
          f"patch {patch}; {r.newton_iterations} Newton iterations, {r.cuts} step cuts, {r.wall_s:.1f} s")
    if args.json:
        write_json(args.json, dict(r.to_dict(), H_kA_m=args.H_kA_m, H_program=H_prog, friction=mu))
    return 0


def _run_contact_grip3d(args, sc, model, size, at, mu, steps, gap, H_grip, H_prog) -> int:
    """``grip-force --contact --dimension 3``: thin adapter over :func:`gripper_twin.fe.grip_contact3d.contact_grip3d`
    (the whole finger's force, half model; ``gap`` in h, parsed by :func:`run_contact_grip`)."""
    from ..fe.contact import ContactSettings
    from ..fe.grip_contact3d import contact_grip3d
    from ..fe.obstacles3d import obstacle3d_from_spec

    ob = obstacle3d_from_spec(args.object, size if len(size) > 1 else size[0], at, sc)
    r = contact_grip3d(model, ob, H_grip=H_grip, H_program=H_prog, steps=steps, grip_steps=steps,
                       settings=ContactSettings(mu=mu), gap=gap, scales=sc)
    patch = "none" if r.patch_mm is None else (f"{r.patch_mm[0]:.2f}-{r.patch_mm[1]:.2f} mm along the face, "
                                              f"z = {r.patch_z_mm[0]:.2f}-{r.patch_z_mm[1]:.2f} mm from mid-width")
    print(f"contact grip force (3-D): {r.force_N:.3f} N normal, {r.tangential_N:.3f} N tangential on the {r.obstacle} "
          f"for the whole {r.width_mm:g} mm wide finger (H = {args.H_kA_m:g} kA/m, programmed at H = {H_prog:.4f}); "
          f"patch {patch}; {r.dofs} dofs, {r.newton_iterations} Newton iterations, {r.cuts} step cuts, {r.wall_s:.1f} s")
    if args.json:
        write_json(args.json, dict(r.to_dict(), H_kA_m=args.H_kA_m, H_program=H_prog, friction=mu))
    return 0


def run_grip_force(args) -> int:
    from ..errors import ParameterError
    from ..fe.grip import grip_force

    mf = model_file_from_args(args)
    sc, model = mf.scales, mf.model
    if model.solver.dimension == 3:   # grip_force runs the 3-D finger (make_finger); refuse if there is none
        finger_solver(model)
    if mf.width_m is not None:
        width_m = mf.width_m
    elif args.model:
        raise ParameterError(f"grip-force: a force in N needs the finger's width; {args.model} has no "
                             "geometry.width_mm (plane strain): give --width-mm")
    else:
        width_m = DEFAULT_WIDTH_MM * 1e-3   # the built-in paper's finger: 10 mm, as models/paper_finger/model.toml
    width_mm = width_m * 1e3
    H_grip = sc.field_from_kA_m(args.H_kA_m)
    H_prog = field_from_args(args, "--H-program", sc)
    H_prog = 0.1 if H_prog is None else H_prog
    print(f"grip-force: {mf.summary()}")
    if args.contact:
        return run_contact_grip(args, sc, width_m, H_grip, H_prog)
    g = grip_force(model, H_program=H_prog, H_grip=H_grip, patch=args.patch, steps=mf.steps)
    F = g.newtons(width_m, sc)
    how = "3-D finite width" if model.solver.dimension == 3 else "plane strain x width"
    print(f"grip force: {F:.3f} N for a {width_mm:g} mm wide finger ({how}; h = {sc.h_m * 1e3:g} mm, "
          f"l_c = h, G_MAE = {sc.G_MAE_Pa / 1e6:g} MPa, H = {args.H_kA_m:g} kA/m = {H_grip:.4f} dimensionless, "
          f"programmed at H = {H_prog:.4f})")
    print(f"  per unit width: {g.per_width_N_per_m(sc):.2f} N/m (dimensionless {g.magnitude:.5f}); components "
          f"fx = {g.fx:.5f}, fy = {g.fy:.5f}; held patch: {g.patch}")
    print(f"  paper §4: 1.25 N (width not stated; it matches a width of {1.25 / g.per_width_N_per_m(sc) * 1e3:.1f} mm)")
    if args.json:
        write_json(args.json, {"force_N": F, "width_mm": width_mm, "model_summary": mf.summary(), "model_file": mf.path, "force_per_width_N_per_m": g.per_width_N_per_m(sc),
                               "force_dimensionless": g.magnitude, "fx": g.fx, "fy": g.fy, "H_kA_m": args.H_kA_m,
                               "H_program": H_prog, "patch": g.patch, "paper_N": 1.25})
    return 0
