"""``gripper-twin design``: choose the programming field and/or NiTi thickness for a target (SI in, SI out)."""
from __future__ import annotations

from .common import add_json_arg, add_model_file_arg, write_json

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
    add_model_file_arg(p, "nothing (the FE designs any finger; the fast surrogate path only the shipped table's)")
    p.add_argument("--dimension", type=int, default=None, choices=(2, 3),
                   help="2: plane strain (force = per width × width), 3: every FE run is the finite-width 3-D "
                        "finger (needs a width: the model file's or --width-mm); default: the model file's, else 2")
    p.add_argument("--length-mm", type=float, default=None, help="finger length l (default: the model file's, else 50 mm)")
    p.add_argument("--thickness-mm", type=float, default=None, help="finger thickness h (default 5 mm; not with --model)")
    p.add_argument("--width-mm", type=float, default=None, help="finger width (force target; default: the model file's, else 10 mm)")
    p.add_argument("--G-MPa", type=float, default=None, help="MAE shear modulus (default 1 MPa, the paper's; not with --model)")
    p.add_argument("--hN", type=float, default=None,
                   help="NiTi thickness fraction when it is not the unknown (default: the model file's, else 0.1)")
    p.add_argument("--hN-min", type=float, default=0.02, help="lower end of the h_N search (default 0.02)")
    p.add_argument("--hN-max", type=float, default=0.4, help="upper end of the h_N search (default 0.4)")
    p.add_argument("--H-program-kA-m", type=float, default=None,
                   help="programming field when it is not the unknown (default: --max-field-kA-m)")
    p.add_argument("--H-op-kA-m", type=float, default=None,
                   help="operating field of the stroke and force targets (default: the programming field)")
    p.add_argument("--accuracy", default=None, choices=("draft", "default", "fine"),
                   help="FE accuracy preset (default: the model file's, else default)")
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
    finger = _finger(args)
    prob = DesignProblem(target=args.target, value=value, unknown=args.unknown, unit=args.unit,
                         max_field_kA_m=args.max_field_kA_m, field_min_kA_m=args.min_field_kA_m,
                         max_phase_strain=args.max_phase_strain, max_stress_MPa=args.max_stress_MPa,
                         hN_bounds=(args.hN_min, args.hN_max),
                         H_program_kA_m=args.H_program_kA_m, H_op_kA_m=args.H_op_kA_m,
                         use_surrogate=False if args.no_surrogate else "auto",
                         rtol=args.rtol, n_scan=args.n_scan, **finger)
    res = solve(prob)
    print(f"gripper-twin design: {res.summary()}")
    if args.plot:
        print(f"wrote {res.plot(args.plot)}")
    if args.json:
        write_json(args.json, res.to_dict())
    return 0


def _finger(args) -> dict:
    """The finger and FE keys of DesignProblem. Without ``--model``: today's defaults (the paper's finger).
    With it: the model file's finger and solver settings, the explicit options over them (``--accuracy``
    replaces the file's mesh, order and steps; ``--thickness-mm`` / ``--G-MPa`` are refused: the file sets the
    scales; ``solver.dimension = 3`` or ``--dimension 3`` designs with the 3-D finger at the file's width). A file
    whose finger equals the shipped surrogate table's (the paper's, to 1e-6) gets its exact parameters, so the
    fast surrogate path still applies (in 3-D at the 3-D table's 10 mm width); any other finger is designed with
    the FE solver."""
    import argparse

    from ..errors import ParameterError

    out = dict(length_mm=50.0, thickness_mm=5.0, width_mm=10.0, G_MAE_MPa=1.0, h_N=0.1, accuracy="default",
               mesh=None, order=None, steps=None, field_steps=None, dimension=2)
    if args.model:
        from ..fe.params import MAEParams, NiTiParams
        from ..model_file import finger_mismatch
        from .common import model_file_from_args

        clash = [o for o, a in (("--thickness-mm", "thickness_mm"), ("--G-MPa", "G_MPa")) if getattr(args, a) is not None]
        if clash:
            raise ParameterError(f"{' and '.join(clash)} with --model {args.model}: the model file sets them "
                                 "(geometry.thickness_mm, mae.shear_modulus_kPa); give one or the other")
        mf = model_file_from_args(argparse.Namespace(model=args.model, width_mm=args.width_mm,
                                                     dimension=args.dimension))
        m, h_mm = mf.model, mf.scales.h_m * 1e3
        out.update(dimension=m.solver.dimension)
        out.update(length_mm=m.geometry.length * h_mm, thickness_mm=h_mm, G_MAE_MPa=mf.scales.G_MAE_Pa / 1e6,
                   h_N=m.geometry.h_N, niti=m.niti, mae=m.mae)
        if args.accuracy is None:
            out.update(mesh=m.solver.mesh, order=m.solver.order, steps=mf.steps, field_steps=mf.field_steps)
        if mf.width_m is not None:
            out["width_mm"] = mf.width_m * 1e3
        if finger_mismatch(m, 0.1, 10.0, NiTiParams(), MAEParams()) is None:
            out.update(niti=NiTiParams(), mae=MAEParams())
    for a, k in (("length_mm", "length_mm"), ("width_mm", "width_mm"), ("hN", "h_N"), ("accuracy", "accuracy"),
                 ("thickness_mm", "thickness_mm"), ("G_MPa", "G_MAE_MPa"), ("mesh", "mesh"), ("steps", "steps"),
                 ("field_steps", "field_steps")):
        if getattr(args, a) is not None:
            out[k] = getattr(args, a)
    if args.dimension is not None:
        out["dimension"] = args.dimension
    if out["dimension"] == 3 and not args.model and args.width_mm is None:
        raise ParameterError("--dimension 3 needs --width-mm (or --model FILE with geometry.width_mm): a 3-D finger "
                             "has a finite width")
    if args.steps is not None and args.field_steps is None:
        out["field_steps"] = None   # --steps alone sets both (DesignProblem.fe_steps)
    return out
