"""``gripper-twin design``: choose the programming field and/or NiTi thickness for a target (SI in, SI out)."""
from __future__ import annotations

from .common import add_json_arg, write_json

DESIGN_HELP = "choose the programming field and/or NiTi thickness for a target bend, stroke or grip force"


def add_design_args(p) -> None:
    p.add_argument("--target", required=True, choices=("residual", "stroke", "force", "in-field"),
                   help="residual: tip deflection after field removal; in-field: in the programming field after "
                        "cooling; stroke: tip(H_op) - tip(0); force: blocked grip force at H_op")
    p.add_argument("--value", default=None, help="requested value (mm, or N for force), or 'max'")
    p.add_argument("--maximize", "--maximise", action="store_true", help="maximise the target (same as --value max)")
    p.add_argument("--unit", default=None, choices=("mm", "N"), help="unit of --value (mm for deflections, N for force)")
    p.add_argument("--unknown", default="field", choices=("field", "hN", "both"),
                   help="programming field, NiTi thickness fraction, or both (default field)")
    p.add_argument("--max-field-kA-m", type=float, default=150.0, help="largest field available (default 150 kA/m)")
    p.add_argument("--min-field-kA-m", type=float, default=0.0, help="lower end of the field search (default 0)")
    p.add_argument("--max-phase-strain", type=float, default=None,
                   help="limit on the NiTi axial phase strain e_ph,xx (fraction: 0.016 = 1.6 %%)")
    p.add_argument("--max-stress-MPa", type=float, default=None, help="limit on the NiTi stress intensity (MPa)")
    p.add_argument("--length-mm", type=float, default=50.0, help="finger length l (default 50 mm)")
    p.add_argument("--thickness-mm", type=float, default=5.0, help="finger thickness h (default 5 mm)")
    p.add_argument("--width-mm", type=float, default=10.0, help="finger width (force target; default 10 mm)")
    p.add_argument("--G-MPa", type=float, default=1.0, help="MAE shear modulus (default 1 MPa, the paper's)")
    p.add_argument("--hN", type=float, default=0.1, help="NiTi thickness fraction when it is not the unknown (0.1)")
    p.add_argument("--hN-min", type=float, default=0.02, help="lower end of the h_N search (default 0.02)")
    p.add_argument("--hN-max", type=float, default=0.4, help="upper end of the h_N search (default 0.4)")
    p.add_argument("--H-program-kA-m", type=float, default=None,
                   help="programming field when it is not the unknown (default: --max-field-kA-m)")
    p.add_argument("--H-op-kA-m", type=float, default=None,
                   help="operating field of the stroke and force targets (default: the programming field)")
    p.add_argument("--accuracy", default="default", choices=("draft", "default", "fine"), help="FE accuracy preset")
    p.add_argument("--mesh", default=None, help="mesh level or nx,nN,nM (default from --accuracy)")
    p.add_argument("--steps", type=int, default=None, help="load steps of the temperature stages (default from --accuracy)")
    p.add_argument("--field-steps", type=int, default=None, help="load steps of each field ramp (default from --accuracy)")
    p.add_argument("--no-surrogate", action="store_true", help="FE-only search even when the surrogate applies")
    p.add_argument("--rtol", type=float, default=0.005, help="relative tolerance of the FE verification (default 0.005)")
    p.add_argument("--n-scan", type=int, default=None, help="points of the coarse scan (default 4 field, 9 h_N)")
    p.add_argument("--plot", default=None, help="write a PNG of the target against the unknown")
    add_json_arg(p, help="write the result as JSON")


def run_design(args) -> int:
    from ..design import DesignProblem, solve
    from ..errors import ParameterError

    value = args.value
    if args.maximize:
        if value not in (None, "max"):
            raise ParameterError(f"--maximize with --value {value}: give one or the other")
        value = None
    elif value is None:
        raise ParameterError("give --value X (mm or N) or --maximize / --value max")
    elif str(value).strip().lower() == "max":
        value = None
    else:
        try:
            value = float(value)
        except ValueError:
            raise ParameterError(f"--value {args.value!r}: expected a number or 'max'") from None
    prob = DesignProblem(target=args.target, value=value, unknown=args.unknown, unit=args.unit,
                         max_field_kA_m=args.max_field_kA_m, field_min_kA_m=args.min_field_kA_m,
                         max_phase_strain=args.max_phase_strain, max_stress_MPa=args.max_stress_MPa,
                         length_mm=args.length_mm, thickness_mm=args.thickness_mm, width_mm=args.width_mm,
                         G_MAE_MPa=args.G_MPa, h_N=args.hN, hN_bounds=(args.hN_min, args.hN_max),
                         H_program_kA_m=args.H_program_kA_m, H_op_kA_m=args.H_op_kA_m, accuracy=args.accuracy,
                         mesh=args.mesh, steps=args.steps, field_steps=args.field_steps,
                         use_surrogate=False if args.no_surrogate else "auto", rtol=args.rtol, n_scan=args.n_scan)
    res = solve(prob)
    print(f"gripper-twin design: {res.summary()}")
    if args.plot:
        print(f"wrote {res.plot(args.plot)}")
    if args.json:
        write_json(args.json, res.to_dict())
    return 0
