"""``gripper-twin calibrate``: fit model-file parameters to measured data (thin adapter over gripper_twin.calibrate)."""
from __future__ import annotations

from .common import add_json_arg, write_json

CALIBRATE_HELP = "fit model-file parameters to measurements (CSV), with 95-percent intervals and identifiability"


def add_calibrate_args(p) -> None:
    p.add_argument("--model", required=True, help="model file (TOML) to start from")
    p.add_argument("--data", required=True, action="append", metavar="CSV",
                   help="data file: header 'field_kA_m, tip_deflection_mm[, sigma]' etc.; repeat for more experiments")
    p.add_argument("--program", default=None, help="program file (TOML/JSON, SI keys): what was done to the finger; "
                                                    "default a quasi-static field sweep at 90 deg, 313 K")
    p.add_argument("--fit", required=True, metavar="NAME[,NAME...]", help="model-file keys to fit, e.g. "
                   "mae.shear_modulus_kPa,mae.remanent_magnetization_kA_m")
    p.add_argument("--dimension", type=int, default=None, choices=(2, 3),
                   help="2: plane strain, 3: the finite-width 3-D finger (overrides the file's solver.dimension)")
    p.add_argument("--loss", default="linear", choices=("linear", "soft_l1", "huber"), help="loss of the least squares (robust ones by reweighting)")
    p.add_argument("--method", default="gauss-newton", choices=("gauss-newton", "trf"),
                   help="optimiser: gauss-newton (identifiable subspace, FE-tangent Jacobian; default) or trf "
                        "(SciPy least_squares with finite differences)")
    p.add_argument("--forward", default="fe", choices=("fe", "surrogate"),
                   help="forward model: fe (default) or surrogate (the shipped table where it covers the parameters: "
                        "M_r of the table's design in a 313 K field sweep; the FE elsewhere)")
    p.add_argument("--out", default=None, metavar="CALIBRATED.toml", help="write the calibrated model file")
    p.add_argument("--plot", default=None, metavar="OUT.png", help="plot data, fit and the 95-percent band")
    add_json_arg(p)


def run_calibrate(args) -> int:
    from ..calibrate import calibrate
    from ..calibrate.output import plot, summary, write_calibrated

    from ..model_file import load_model_file

    keys = [k.strip() for k in args.fit.split(",") if k.strip()]
    model = args.model if args.dimension is None else load_model_file(args.model, {"solver.dimension": args.dimension})
    cal = calibrate(model, args.data, keys, program=args.program, loss=args.loss, method=args.method,
                    forward=args.forward)
    rep = cal.report
    print(f"calibrated {', '.join(keys)} against {sum(len(e.data) for e in cal.experiments)} points "
          f"({cal.fit.nfev} evaluations, {cal.fit.runs} FE runs, {cal.wall_s:.1f} s); weighted RMS residual "
          f"{rep.rms_weighted:.3g}")
    refused = getattr(cal.forward, "refusals", [])
    if refused:
        print(f"  the surrogate did not cover {len(refused)} evaluation(s), the FE ran them; the first: {refused[0]}")
    for p in cal.fit.params:
        ci = rep.intervals[p.key]
        print(f"  {p.key} = {cal.values[p.key]:.6g}" + (f"  (95 % {ci[0]:.6g} .. {ci[1]:.6g})" if ci else
                                                        "  (not identifiable alone: held at the start's direction)"))
    for c in rep.combinations:
        print(f"  identifiable: {c.name} = {c.value:.6g}  (95 % {c.lo:.6g} .. {c.hi:.6g})")
    for b in rep.unidentified_bounds:
        print(f"  not identifiable: {b['name']}  (95 % half-width {b['half_width_95']:.3g} in the fit coordinates, "
              f"the bounds span {b['box']:.3g} along it)")
    if args.out:
        print(f"wrote {write_calibrated(cal, args.out)}")
    if args.plot:
        print(f"wrote {plot(cal, args.plot)}")
    if args.json:
        write_json(args.json, summary(cal))
    return 0
