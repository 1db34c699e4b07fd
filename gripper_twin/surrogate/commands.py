"""``gripper-twin surrogate build|query|check|bench``."""
from __future__ import annotations

import json
import time
from pathlib import Path

import numpy as np

from ..cli import register
from ..errors import ParameterError


def _add_args(p):
    sub = p.add_subparsers(dest="surrogate_command", required=True)
    b = sub.add_parser("build", help="FE sweep → table under models/ (parallel, resumable)")
    b.add_argument("--design", default=None, help="JSON file with a SurrogateSpec (design + grids); default: the paper's finger")
    b.add_argument("--out", default=None, help="output folder (default models/paper_finger)")
    b.add_argument("--workers", type=int, default=1, help="local worker processes (default 1)")
    b.add_argument("--scheduler", default=None, help="dask.distributed scheduler address (e.g. tcp://host:8786)")
    b.add_argument("--check-points", type=int, default=6, help="held-out (H_program, retention) points to verify (default 6)")
    b.add_argument("--no-progress", action="store_true")
    q = sub.add_parser("query", help="interpolate the finger response")
    q.add_argument("--table", default=None, help="table file or folder (default: the shipped paper finger)")
    q.add_argument("--H-program", type=float, default=0.1, help="programming field (dimensionless)")
    q.add_argument("--retention", type=float, default=1.0, help="retained fraction of the phase strain (1 = as programmed)")
    q.add_argument("--H", type=float, default=0.0, help="operating field (dimensionless)")
    q.add_argument("--clamp", action="store_true", help="clamp out-of-range inputs instead of refusing them")
    q.add_argument("--json", default=None)
    c = sub.add_parser("check", help="recompute held-out points with the FE solver and report the errors")
    c.add_argument("--table", default=None)
    c.add_argument("--points", type=int, default=4)
    c.add_argument("--json", default=None)
    be = sub.add_parser("bench", help="query speed (single, batch, slice) vs the FE solve time")
    be.add_argument("--table", default=None)
    be.add_argument("--json", default=None)


def cmd_surrogate(args):
    from . import Surrogate, SurrogateSpec, load
    from .table import default_table_path

    sc = args.surrogate_command
    if sc == "build":
        from .build import build

        spec = SurrogateSpec()
        if args.design:
            p = Path(args.design)
            if not p.is_file():
                raise ParameterError(f"--design {args.design!r} does not exist")
            spec = SurrogateSpec.from_dict(json.loads(p.read_text()))
        out = Path(args.out) if args.out else default_table_path().parent
        t0 = time.perf_counter()
        table = build(spec, out, workers=args.workers, scheduler=args.scheduler, progress=not args.no_progress,
                      check_points=args.check_points)
        print(f"wrote {out / 'surrogate.npz'} ({(out / 'surrogate.npz').stat().st_size / 1e6:.2f} MB) in "
              f"{time.perf_counter() - t0:.1f} s with {args.workers} worker(s); FE time summed over columns "
              f"{table.meta['fe_wall_s_total']:.1f} s")
        if "accuracy" in table.meta:
            a = table.meta["accuracy"]
            print(f"held-out accuracy ({a['points']} points): tip {a['max_tip_error']:.2e}, stiffness "
                  f"{a['max_stiffness_error']:.2e}, centreline {a['max_centreline_error_h']:.2e} h")
        return 0
    table = load(args.table)
    sur = Surrogate(table)
    if sc == "query":
        r = sur.query(args.H_program, args.retention, args.H, clamp=args.clamp)
        from ..units import PAPER_SCALES as S

        print(f"H_program = {args.H_program} ({S.field_to_kA_m(args.H_program):.1f} kA/m), retention = {args.retention}, "
              f"H = {args.H} ({S.field_to_kA_m(args.H):.1f} kA/m)")
        print(f"tip: u_x = {r.tip[0]:.5f} h, u_y = {r.tip[1]:.5f} h ({S.length_to_mm(r.tip[1]):.3f} mm), rotation = "
              f"{np.degrees(r.tip[2]):.3f} deg")
        print("tip stiffness (rows/cols: u_x, u_y, rotation; dimensionless G_MAE·h per unit width):")
        for row in r.stiffness:
            print("   " + "  ".join(f"{v:12.5g}" for v in row))
        if args.json:
            from ..cli import _write_json

            _write_json(args.json, {"inputs": {"H_program": args.H_program, "retention": args.retention, "H": args.H},
                                    "tip": r.tip, "stiffness": r.stiffness, "centreline": r.centreline,
                                    "centreline_x": r.centreline_x, "units": table.meta.get("units")})
        return 0
    if sc == "check":
        from .check import check

        a = check(table, n_points=args.points)
        print(f"{a['points']} held-out points: max tip error {a['max_tip_error']:.2e}, stiffness {a['max_stiffness_error']:.2e}, "
              f"centreline {a['max_centreline_error_h']:.2e} h")
        if args.json:
            from ..cli import _write_json

            _write_json(args.json, a)
        return 0
    if sc == "bench":
        from .bench import bench

        res = bench(sur)
        for k, v in res.items():
            print(f"{k:<36} {v:.4g}" if isinstance(v, float) else f"{k:<36} {v}")
        if args.json:
            from ..cli import _write_json

            _write_json(args.json, res)
        return 0
    raise ParameterError(f"unknown surrogate command {sc!r}")


cmd_surrogate.add_args = _add_args
register("surrogate", "field → deflection/stiffness surrogate: build, query, check, bench")(cmd_surrogate)
