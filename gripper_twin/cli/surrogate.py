"""``gripper-twin surrogate build|query|check|bench``."""
from __future__ import annotations

from .common import (add_field_args, add_json_arg, add_model_file_arg, add_scales_args, field_from_args,
                     model_file_from_args, require_finger, scales_from_args, write_json)

SURROGATE_HELP = "field → deflection/stiffness surrogate: build, query, check, bench"


def add_surrogate_args(p) -> None:
    sub = p.add_subparsers(dest="surrogate_command", required=True)
    b = sub.add_parser("build", help="FE sweep → table under models/ (parallel, resumable)")
    b.add_argument("--design", default=None, help="JSON file with a SurrogateSpec (design + grids); default: the paper's finger")
    b.add_argument("--model", default=None, metavar="FILE",
                   help="SI model file (TOML): build the table for this finger (its materials, l/h, h_N, mesh, steps); "
                        "instead of --design")
    b.add_argument("--width-mm", type=float, default=None,
                   help="with --model: finger width in mm (overrides the file's geometry.width_mm)")
    b.add_argument("--dimension", type=int, default=None, choices=(2, 3),
                   help="with --model: 2 = plane-strain table (stiffness per unit width), 3 = table of the 3-D finger "
                        "at its width (stiffness of the whole finger); overrides the file's solver.dimension")
    b.add_argument("--out", default=None, help="output folder (default models/paper_finger)")
    b.add_argument("--workers", type=int, default=1, help="local worker processes (default 1)")
    b.add_argument("--scheduler", default=None, help="dask.distributed scheduler address (e.g. tcp://host:8786)")
    b.add_argument("--check-points", type=int, default=6, help="held-out (H_program, retention) points to verify (default 6)")
    b.add_argument("--no-progress", action="store_true")
    q = sub.add_parser("query", help="interpolate the finger response")
    q.add_argument("--table", default=None, help="table file or folder (default: the shipped paper finger)")
    add_field_args(q, "--H-program", 0.1, "programming field (dimensionless)",
                   "programming field in kA/m (converted with --h-mm, --G-MPa); instead of --H-program")
    q.add_argument("--retention", type=float, default=1.0, help="retained fraction of the phase strain (1 = as programmed)")
    add_field_args(q, "--H", 0.0, "operating field (dimensionless)",
                   "operating field in kA/m (converted with --h-mm, --G-MPa); instead of --H")
    q.add_argument("--width-mm", type=float, default=None,
                   help="finger width for the stiffness in SI (N/m, N, N·m per rad; default: the model file's, else 10 mm)")
    add_scales_args(q)
    add_model_file_arg(q, "the table")
    q.add_argument("--clamp", action="store_true", help="clamp out-of-range inputs instead of refusing them")
    add_json_arg(q, help=None)
    c = sub.add_parser("check", help="recompute held-out points with the FE solver and report the errors")
    c.add_argument("--table", default=None)
    c.add_argument("--points", type=int, default=4)
    add_json_arg(c, help=None)
    be = sub.add_parser("bench", help="query speed (single, batch, slice) vs the FE solve time")
    be.add_argument("--table", default=None)
    add_json_arg(be, help=None)


def stiffness_si(K, scales, width_m: float | None, design=None):
    """The 3×3 tip stiffness (u_x, u_y, rotation) in SI for a finger of width ``width_m``: entry (i, j) times
    G_MAE·h^(1 + a_i + a_j)·W, a = (0, 0, 1) — N/m for forces per displacement, N/rad and N for the couplings,
    N·m/rad for moment per rotation. W = w/h for a table per unit width (2-D; the default without ``design``),
    W = 1 for a 3-D table's ``design`` (the whole finger at its width; another ``width_m`` is refused)."""
    import numpy as np

    W = design.width_factor(width_m, scales.h_m, "--width-mm") if design is not None else width_m / scales.h_m
    a = np.array([0, 0, 1])
    return np.asarray(K, float) * scales.G_MAE_Pa * W * scales.h_m ** (1 + a[:, None] + a[None, :])


def _spec_for_model(mf):
    """The default grids for the finger of a model file: 2-D, a plane-strain table per unit width; 3-D, a table of
    the finite-width finger (``FingerDesign.dimension = 3``, its width in h; stiffness of the whole finger)."""
    from ..surrogate import SurrogateSpec
    from ..surrogate.spec import FingerDesign

    m = mf.model
    mesh = m.solver.mesh
    if not isinstance(mesh, str):
        mesh = tuple(int(v) for v in mesh) if m.solver.dimension == 3 else ",".join(str(int(v)) for v in mesh)
    three = m.solver.dimension == 3
    return SurrogateSpec(design=FingerDesign(h_N=m.geometry.h_N, length=m.geometry.length, niti=m.niti, mae=m.mae,
                                             order=m.solver.order, mesh=mesh, steps=mf.steps,
                                             field_steps=mf.field_steps, dimension=m.solver.dimension,
                                             width=m.geometry.width if three else None))


def _model_provenance(path, mf) -> dict:
    """What a table built from a model file records about it: path, SHA-256 of its bytes, name, width."""
    import hashlib
    from pathlib import Path

    data = Path(path).read_bytes()
    return {"model_file": str(path), "model_file_sha256": hashlib.sha256(data).hexdigest(), "model_name": mf.name,
            "width_mm": None if mf.width_m is None else mf.width_m * 1e3,
            "thickness_mm": mf.scales.h_m * 1e3, "G_MAE_kPa": mf.scales.G_MAE_Pa / 1e3}


def run_surrogate(args) -> int:
    import json
    import time
    from pathlib import Path

    import numpy as np

    from ..errors import ParameterError
    from ..surrogate import Surrogate, SurrogateSpec, load
    from ..surrogate.table import default_table_path

    sc = args.surrogate_command
    if sc == "build":
        from ..surrogate.build import build

        spec = SurrogateSpec()
        extra = {}
        if args.design and args.model:
            raise ParameterError(f"--design {args.design} with --model {args.model}: give one or the other")
        if not args.model and (args.width_mm is not None or args.dimension is not None):
            raise ParameterError("--width-mm / --dimension need --model FILE (a --design file states its own)")
        if args.model:
            mf = model_file_from_args(args)
            spec = _spec_for_model(mf)
            extra = _model_provenance(args.model, mf)
        if args.design:
            p = Path(args.design)
            if not p.is_file():
                raise ParameterError(f"--design {args.design!r} does not exist")
            spec = SurrogateSpec.from_dict(json.loads(p.read_text()))
        out = Path(args.out) if args.out else default_table_path().parent
        t0 = time.perf_counter()
        table = build(spec, out, workers=args.workers, scheduler=args.scheduler, progress=not args.no_progress,
                      check_points=args.check_points, extra_meta=extra)
        print(f"wrote {out / 'surrogate.npz'} ({(out / 'surrogate.npz').stat().st_size / 1e6:.2f} MB) in "
              f"{time.perf_counter() - t0:.1f} s with {args.workers} worker(s); FE time summed over columns "
              f"{table.meta['fe_wall_s_total']:.1f} s")
        if "accuracy" in table.meta:
            a = table.meta["accuracy"]
            print(f"held-out accuracy ({a['points']} points): tip {a['max_tip_error']:.2e}, stiffness "
                  f"{a['max_stiffness_error']:.2e}, centreline {a['max_centreline_error_h']:.2e} h")
        return 0
    table_path = args.table
    if sc == "query" and args.model:
        mf = model_file_from_args(args)     # refuses --h-mm / --G-MPa with --model
        if table_path is None and mf.model.solver.dimension == 3:
            table_path = default_table_path(3)      # a 3-D model file: the shipped 3-D table (checked below)
    table = load(table_path)
    if sc == "query":
        from ..errors import check_range

        three = table.spec.design.dimension == 3
        if args.model:
            S = mf.scales
            width_m = mf.width_m if args.width_mm is None else args.width_mm * 1e-3
        else:
            S = scales_from_args(args)
            width_m = None if args.width_mm is None else args.width_mm * 1e-3
        if width_m is None:      # a 3-D table is for its own width; a 2-D one is per width, shown for 10 mm
            width_m = table.spec.design.width * S.h_m if three else 0.010
        width_m = check_range("--width-mm", width_m * 1e3, 0, 1e4, lo_open=True, unit="mm") * 1e-3
        h_mm, G_MPa, width_mm = S.h_m * 1e3, S.G_MAE_Pa / 1e6, width_m * 1e3
        H_program = field_from_args(args, "--H-program", S)
        H = field_from_args(args, "--H", S)
    if sc == "query" and args.model:
        require_finger(mf, "surrogate query", design=table.spec.design)
    sur = Surrogate(table)
    if sc == "query":
        r = sur.query(H_program, args.retention, H, clamp=args.clamp)
        print(f"H_program = {H_program:.6g} ({S.field_to_kA_m(H_program):.1f} kA/m), retention = {args.retention}, "
              f"H = {H:.6g} ({S.field_to_kA_m(H):.1f} kA/m)")
        print(f"tip: u_x = {r.tip[0]:.5f} h, u_y = {r.tip[1]:.5f} h ({S.length_to_mm(r.tip[1]):.3f} mm), rotation = "
              f"{np.degrees(r.tip[2]):.3f} deg")
        basis = (f"whole finger of width {table.spec.design.width:g} h (3-D table), in G_MAE·h" if three
                 else "G_MAE·h per unit width (2-D table)")
        print(f"tip stiffness (rows/cols: u_x, u_y, rotation; dimensionless {basis}):")
        for row in r.stiffness:
            print("   " + "  ".join(f"{v:12.5g}" for v in row))
        K = stiffness_si(r.stiffness, S, width_m, table.spec.design)
        print(f"tip stiffness in SI for a {width_mm:g} mm wide finger (h = {h_mm:g} mm, G_MAE = {G_MPa:g} MPa): "
              f"k_xx = {K[0, 0]:.5g} N/m, k_yy = {K[1, 1]:.5g} N/m, k_θθ = {K[2, 2]:.5g} N·m/rad")
        for row in K:
            print("   " + "  ".join(f"{v:12.5g}" for v in row))
        if args.json:
            write_json(args.json, {"inputs": {"H_program": H_program, "retention": args.retention, "H": H,
                                              "H_program_kA_m": S.field_to_kA_m(H_program), "H_kA_m": S.field_to_kA_m(H),
                                              "width_mm": width_mm, "h_mm": h_mm, "G_MPa": G_MPa,
                                              "model_file": args.model},
                                   "tip": r.tip, "stiffness": r.stiffness, "centreline": r.centreline,
                                   "centreline_x": r.centreline_x, "units": table.meta.get("units"),
                                   "stiffness_basis": table.spec.design.stiffness_basis,
                                   "tip_mm": [S.length_to_mm(r.tip[0]), S.length_to_mm(r.tip[1])],
                                   "stiffness_SI": K,
                                   "stiffness_SI_units": [["N/m", "N/m", "N/rad"], ["N/m", "N/m", "N/rad"],
                                                          ["N", "N", "N·m/rad"]]})
        return 0
    if sc == "check":
        from ..surrogate.check import check

        a = check(table, n_points=args.points)
        print(f"{a['points']} held-out points: max tip error {a['max_tip_error']:.2e}, stiffness {a['max_stiffness_error']:.2e}, "
              f"centreline {a['max_centreline_error_h']:.2e} h")
        if args.json:
            write_json(args.json, a)
        return 0
    if sc == "bench":
        from ..surrogate.bench import bench

        res = bench(sur)
        for k, v in res.items():
            print(f"{k:<36} {v:.4g}" if isinstance(v, float) else f"{k:<36} {v}")
        if args.json:
            write_json(args.json, res)
        return 0
    raise ParameterError(f"unknown surrogate command {sc!r}")
