"""``gripper-twin bench accuracy|scaling|hardcases``: benchmarks of the FE solver.

These are benchmarks, not tests: the full runs take tens of minutes and their timings depend on the machine.
``bench accuracy --quick`` is small enough for the test suite.
"""
from __future__ import annotations

import sys

from .common import add_json_arg, parse_mesh, write_json

BENCH_HELP = "benchmarks of the FE solver: accuracy (error vs time, presets), scaling (time vs dofs)"


def add_bench_args(p) -> None:
    sub = p.add_subparsers(dest="bench_command", required=True)
    a = sub.add_parser("accuracy", help="tip-deflection error vs time over order, mesh, steps and linear solver; "
                                        "Pareto front, recommended default, presets")
    add_accuracy_args(a)
    s = sub.add_parser("scaling", help="time (assembly / solve) and memory per Newton iteration vs dofs, fitted exponent")
    add_scaling_args(s)
    h = sub.add_parser("hardcases", help="hard-case matrix: converge with the expected physics or refuse with a clear error")
    add_hardcases_args(h)


def run_bench(args) -> int:
    from ..errors import ParameterError

    run = {"accuracy": run_accuracy, "scaling": run_scaling, "hardcases": run_hardcases}.get(args.bench_command)
    if run is None:
        raise ParameterError(f"unknown bench command {args.bench_command!r}; allowed: accuracy, scaling, hardcases")
    return run(args)


# ------------------------------------------------------------------------------------------ bench accuracy
def _add_dim_arg(p) -> None:
    p.add_argument("--dim", type=int, default=2, choices=(2, 3),
                   help="2: the plane-strain model (default); 3: the 3-D finger at the paper finger's width (w = 2 h; "
                        "only --quick and --json apply)")


def _refuse_2d_options(args, names) -> None:
    """--dim 3 runs its own design: options of the 2-D design are refused, not ignored."""
    from ..errors import ParameterError

    given = [n for n in names if getattr(args, n.lstrip("-").replace("-", "_"), None) not in (None, False)]
    if given:
        raise ParameterError(f"{given[0]} applies to --dim 2 only; with --dim 3 use --quick and --json")


def add_accuracy_args(p) -> None:
    _add_dim_arg(p)
    p.add_argument("--quick", action="store_true", help="coarse levels, fewer configurations (< 2 min on 2 cores)")
    add_json_arg(p, help="write all results as JSON")
    p.add_argument("--plot", default=None, help="write error vs time (log-log) as PNG")
    p.add_argument("--linear-solver", default="superlu", choices=("superlu", "pardiso"),
                   help="linear solver of the main sweeps (the other one is compared on the P2 levels; default superlu)")
    p.add_argument("--timeout", type=float, default=None, help="per-configuration timeout in s (default 1800; quick 300)")
    p.add_argument("--time-metric", default="wall", choices=("wall", "cpu"),
                   help="time axis of the front: wall (default) or CPU time of each run (steadier on a loaded machine)")
    p.add_argument("--extra-p2", action="append", metavar="MESH",
                   help="append a P2 mesh (level or nx,nN,nM) to the P2 sweep, e.g. to probe where SVK fails (repeatable)")
    p.add_argument("--extra-p1", action="append", metavar="MESH", help="append a P1 mesh to the P1 sweep (repeatable)")
    p.add_argument("--from-json", default=None, metavar="JSON",
                   help="do not run: print the report (and --plot) from a JSON written earlier by --json")
    p.add_argument("--no-isolate", action="store_true", help="run configurations in this process (memory figures then meaningless)")


def run_accuracy(args) -> int:
    from ..bench.accuracy import format_report, make_design, plot, run_benchmark
    from ..errors import ParameterError
    from ..fe.linsolve import HAVE_PARDISO

    if getattr(args, "dim", 2) == 3:
        return _run_accuracy3d(args)
    if args.linear_solver == "pardiso" and not HAVE_PARDISO:
        raise ParameterError("--linear-solver pardiso needs pypardiso (pip install pypardiso)")
    if args.from_json:
        import json
        from pathlib import Path

        src = Path(args.from_json)
        if not src.is_file():
            raise ParameterError(f"--from-json {args.from_json!r} does not exist")
        res = json.loads(src.read_text())
        print(format_report(res))
        if args.plot:
            plot(res, args.plot)
            print(f"wrote {args.plot}")
        return 0
    design = make_design(args.quick, args.linear_solver, HAVE_PARDISO)
    for attr, opt in (("p2_levels", args.extra_p2), ("p1_levels", args.extra_p1)):
        for m in opt or ():
            getattr(design, attr).append(parse_mesh(m, "--extra-p1/--extra-p2"))
    if args.timeout:
        design.timeout_s = args.timeout
    res = run_benchmark(design, isolate=not args.no_isolate, time_metric=args.time_metric)
    print()
    print(format_report(res))
    if args.plot:
        plot(res, args.plot)
        print(f"wrote {args.plot}")
    if args.json:
        write_json(args.json, res)
    return 0


def _run_accuracy3d(args) -> int:
    from ..bench.accuracy3d import format_report, run_accuracy3d

    _refuse_2d_options(args, ("--plot", "--from-json", "--extra-p2", "--extra-p1", "--timeout", "--no-isolate"))
    res = run_accuracy3d(quick=args.quick, log=lambda *a, **k: print(*a, file=sys.stderr, **k))
    print(format_report(res))
    if args.json:
        write_json(args.json, res)
    return 0


# ------------------------------------------------------------------------------------------ bench scaling
def add_scaling_args(p) -> None:
    _add_dim_arg(p)
    add_json_arg(p, help="write the results as JSON")
    p.add_argument("--quick", action="store_true", help="three meshes (s = 1, 2, 4: a 14x dof range) instead of six")
    p.add_argument("--scales", default=None, help="comma-separated mesh scale factors s (default 1,1.5,2,3,4,5)")
    p.add_argument("--linear-solver", default="all", choices=("all", "superlu", "pardiso"),
                   help="solver(s) to time (default all available)")
    p.add_argument("--timeout", type=float, default=1800.0, help="per-mesh timeout in s")


def _scales(args, default, lo: float, hi: float, context: str) -> tuple:
    """The ``--scales`` list (mesh factors in [lo, hi]), or ``default`` when it is not given."""
    from ..errors import ParameterError

    if not args.scales:
        return default
    try:
        scales = tuple(float(v) for v in args.scales.split(","))
    except ValueError:
        raise ParameterError(f"--scales {args.scales!r}: expected comma-separated numbers") from None
    if any(not lo <= s <= hi for s in scales):
        raise ParameterError(f"--scales {args.scales!r}: {context}each factor must be in [{lo:g}, {hi:g}]")
    return scales


def run_scaling(args) -> int:
    from ..bench.scaling import SCALES_FULL, SCALES_QUICK, format_report, run_scaling
    from ..errors import ParameterError
    from ..fe.linsolve import HAVE_PARDISO

    if getattr(args, "dim", 2) == 3:
        return _run_scaling3d(args)
    scales = _scales(args, SCALES_QUICK if args.quick else SCALES_FULL, 0.25, 20, "")
    if args.linear_solver == "all":
        solvers = ["superlu"] + (["pardiso"] if HAVE_PARDISO else [])
    else:
        if args.linear_solver == "pardiso" and not HAVE_PARDISO:
            raise ParameterError("--linear-solver pardiso needs pypardiso (pip install pypardiso)")
        solvers = [args.linear_solver]
    res = run_scaling(scales, solvers, timeout=args.timeout)
    print()
    print(format_report(res))
    if args.json:
        write_json(args.json, res)
    return 0


def _run_scaling3d(args) -> int:
    from ..bench.scaling3d import SCALES_FULL3, SCALES_QUICK3, format_report, run_scaling3d
    from ..errors import ParameterError

    scales = _scales(args, SCALES_QUICK3 if args.quick else SCALES_FULL3, 0.5, 8, "with --dim 3 ")
    linears = {"all": ("direct", "krylov"), "superlu": ("direct",), "pardiso": ("direct",)}[args.linear_solver]
    if args.linear_solver == "superlu":
        raise ParameterError("--linear-solver superlu: with --dim 3 the direct and Krylov paths use the default "
                             "direct solver; leave --linear-solver at all")
    res = run_scaling3d(scales, linears, log=lambda *a, **k: print(*a, file=sys.stderr, **k))
    print(format_report(res))
    if args.json:
        write_json(args.json, res)
    return 0


# ------------------------------------------------------------------------------------------ bench hardcases
def add_hardcases_args(p) -> None:
    p.add_argument("--quick", action="store_true", help="small meshes (seconds per case) instead of the paper's mesh level")
    add_json_arg(p, help="write the rows as JSON")
    p.add_argument("--only", nargs="+", default=None, metavar="CASE", help="run only these cases (see --list)")
    p.add_argument("--list", action="store_true", help="list the cases and exit")


def run_hardcases(args) -> int:
    """Print the hard-case table. Exit status 0 if every case behaves as expected, else 1."""
    from ..bench.hardcases import FULL, QUICK, hard_cases, markdown_table, run_cases, select

    res = QUICK if args.quick else FULL
    cases = select(hard_cases(res), args.only)
    if args.list:
        for c in cases:
            print(f"{c.name:<30} {c.expect:<9} {c.what}")
        return 0

    def progress(r):
        print(f"  {r.case}: {r.outcome}, {'pass' if r.passed else 'FAIL'} ({r.wall_s:.1f} s)", file=sys.stderr, flush=True)

    rows = run_cases(cases, progress=progress)
    print(f"## Hard cases ({res.name}: mesh {res.mesh}, {res.steps} steps per temperature stage, "
          f"{res.field_steps} per field ramp)\n")
    print(markdown_table(rows))
    n_ok = sum(r.passed for r in rows)
    print(f"\n{n_ok}/{len(rows)} cases behave as expected; total time {sum(r.wall_s for r in rows):.0f} s")
    if args.json:
        write_json(args.json, {"resolution": dict(res.__dict__), "rows": [r.to_dict() for r in rows]})
    return 0 if n_ok == len(rows) else 1
