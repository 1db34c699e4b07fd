"""Subcommands registered with :func:`gripper_twin.cli.register` (imported lazily by the CLI)."""

from .cli import register


def _grip_args(p):
    from .cli import _add_model_args

    _add_model_args(p)
    p.add_argument("--H-program", type=float, default=None, help="programming field (dimensionless; default 0.1)")
    p.add_argument("--H-kA-m", type=float, default=90.0, help="grip field in kA/m (default 90, the paper's)")
    p.add_argument("--width-mm", type=float, default=10.0, help="finger width in mm (the paper does not say; default 10)")
    p.add_argument("--h-mm", type=float, default=5.0, help="finger thickness h in mm (default 5, the paper's)")
    p.add_argument("--G-MPa", type=float, default=1.0, help="MAE shear modulus in MPa (default 1, the paper's)")
    p.add_argument("--patch", default="tip", choices=("tip", "contact"), help="held patch: end face (default) or top surface")
    p.add_argument("--steps", type=int, default=None, help="load steps per stage (default from --accuracy)")
    p.add_argument("--json", default=None)


def cmd_grip_force(args):
    from .cli import _model_from_args, _write_json
    from .errors import check_range
    from .fe.grip import grip_force
    from .units import Scales

    sc = Scales(G_MAE_Pa=args.G_MPa * 1e6, h_m=args.h_mm * 1e-3)
    width_m = check_range("width_mm", args.width_mm, 0, 1e4, lo_open=True, unit="mm") * 1e-3
    H_grip = sc.field_from_kA_m(args.H_kA_m)
    H_prog = 0.1 if args.H_program is None else args.H_program
    from .cli import _steps_from_args

    g = grip_force(_model_from_args(args), H_program=H_prog, H_grip=H_grip, patch=args.patch,
                   steps=_steps_from_args(args)[0])
    F = g.newtons(width_m, sc)
    print(f"grip force: {F:.3f} N for a {args.width_mm:g} mm wide finger (h = {args.h_mm:g} mm, l_c = h, G_MAE = {args.G_MPa:g} MPa, "
          f"H = {args.H_kA_m:g} kA/m = {H_grip:.4f} dimensionless, programmed at H = {H_prog:.4f})")
    print(f"  per unit width: {g.per_width_N_per_m(sc):.2f} N/m (dimensionless {g.magnitude:.5f}); components "
          f"fx = {g.fx:.5f}, fy = {g.fy:.5f}; held patch: {g.patch}")
    print(f"  paper §4: 1.25 N (width not stated; it matches a width of {1.25 / g.per_width_N_per_m(sc) * 1e3:.1f} mm)")
    if args.json:
        _write_json(args.json, {"force_N": F, "width_mm": args.width_mm, "force_per_width_N_per_m": g.per_width_N_per_m(sc),
                                "force_dimensionless": g.magnitude, "fx": g.fx, "fy": g.fy, "H_kA_m": args.H_kA_m,
                                "H_program": H_prog, "patch": g.patch, "paper_N": 1.25})
    return 0


cmd_grip_force.add_args = _grip_args
register("grip-force", "paper §4: blocked grip force of a programmed finger (N)")(cmd_grip_force)
from . import paper  # noqa: F401  (gripper-twin paper)
from .surrogate import commands as _surrogate_commands  # noqa: F401,E402  (gripper-twin surrogate)
from .bench import _add_args as _bench_args  # noqa: F401,E402  (gripper-twin bench accuracy|scaling)
from .replay import commands as _replay_commands  # noqa: F401,E402  (gripper-twin replay)
from .design import command as _design_command  # noqa: F401,E402  (gripper-twin design)
from .sim import commands as _sim_commands  # noqa: F401,E402  (gripper-twin grasp, gripper-twin sim)
from .scenes import commands as _scene_commands  # noqa: F401,E402  (gripper-twin scene run|list)
from .env import commands as _env_commands  # noqa: F401,E402  (gripper-twin evaluate, train, env)
