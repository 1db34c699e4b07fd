"""Benchmarks of the FE solver: ``gripper-twin bench accuracy`` and ``gripper-twin bench scaling``.

These are benchmarks, not tests: the full runs take tens of minutes and their timings depend on the machine.
``bench accuracy --quick`` is small enough for the test suite.
"""
from ..cli import register


def _add_args(p):
    from . import accuracy, scaling

    sub = p.add_subparsers(dest="bench_command", required=True)
    a = sub.add_parser("accuracy", help="tip-deflection error vs time over order, mesh, steps and linear solver; "
                                        "Pareto front, recommended default, presets")
    accuracy.add_args(a)
    s = sub.add_parser("scaling", help="time (assembly / solve) and memory per Newton iteration vs dofs, fitted exponent")
    scaling.add_args(s)
    from . import hardcases_cmd

    h = sub.add_parser("hardcases", help="hard-case matrix: converge with the expected physics or refuse with a clear error")
    hardcases_cmd.add_args(h)


def cmd_bench(args):
    if args.bench_command == "accuracy":
        from .accuracy import cmd_accuracy

        return cmd_accuracy(args)
    if args.bench_command == "scaling":
        from .scaling import cmd_scaling

        return cmd_scaling(args)
    if args.bench_command == "hardcases":
        from .hardcases_cmd import cmd_hardcases

        return cmd_hardcases(args)
    from ..errors import ParameterError

    raise ParameterError(f"unknown bench command {args.bench_command!r}; allowed: accuracy, scaling, hardcases")


cmd_bench.add_args = _add_args
register("bench", "benchmarks of the FE solver: accuracy (error vs time, presets), scaling (time vs dofs)")(cmd_bench)
