"""Command-line interface: ``gripper-twin COMMAND ...``.

User errors (bad parameters, files that cannot be read, non-converging runs) exit with status 2 and one
line on stderr, never a traceback.
"""
from __future__ import annotations

import argparse
import json
import sys
from pathlib import Path

from .errors import ConvergenceError, ParameterError


def _model_from_args(args):
    from .fe import Geometry, MAEParams, Model, NiTiParams, SolverSettings

    from .fe.presets import accuracy_preset

    preset = accuracy_preset(getattr(args, "accuracy", "default"))
    mesh = args.mesh
    if mesh and "," in mesh:
        try:
            mesh = tuple(int(v) for v in mesh.split(","))
        except ValueError:
            raise ParameterError(f"--mesh {args.mesh!r}: expected a level name or nx,nN,nM integers") from None
    return Model(geometry=Geometry(length=args.length, h_N=args.hN),
                 niti=NiTiParams(kappa=args.kappa),
                 mae=MAEParams(law=args.mae_law, magnetization=args.magnetization, lam=args.lam_mae),
                 solver=SolverSettings(order=args.order or preset.order, mesh=mesh or preset.mesh,
                                       linear_solver=args.linear_solver))


def _steps_from_args(args):
    """(steps, field_steps): explicit --steps wins over the accuracy preset."""
    from .fe.presets import accuracy_preset

    preset = accuracy_preset(getattr(args, "accuracy", "default"))
    if getattr(args, "steps", None) is not None:  # --steps 0 must fail validation, not fall back
        return args.steps, args.steps
    return preset.steps, preset.field_steps


def _add_model_args(p):
    p.add_argument("--hN", type=float, default=0.1, help="NiTi thickness / h (0 <= hN < 1), default 0.1")
    p.add_argument("--length", type=float, default=10.0, help="length / h, default 10")
    p.add_argument("--accuracy", default="default", choices=("draft", "default", "fine"),
                   help="accuracy preset (mesh, order, steps) from the measured accuracy-vs-time front; explicit knobs override it")
    p.add_argument("--order", type=int, default=None, choices=(1, 2), help="element order (default from --accuracy: 2)")
    p.add_argument("--mesh", default=None, help="mesh level (coarse, draft, default, medium, fine, xfine, xxfine) or nx,nN,nM")
    p.add_argument("--mae-law", default="svk", choices=("svk", "neohooke"), help="MAE elastic law (default svk, the paper's)")
    p.add_argument("--magnetization", default="linear", choices=("linear", "polar"),
                   help="magnetic term: the paper's linearised rotation (default) or the polar rotation of F")
    p.add_argument("--lam-mae", type=float, default=100.0, help="MAE Lamé parameter / G_MAE (default 100)")
    p.add_argument("--kappa", type=float, default=0.0, help="eq. (2) stress dependence of the transformation temperatures")
    p.add_argument("--linear-solver", default="auto", choices=("auto", "superlu", "pardiso"))


def cmd_program(args):
    from .fe import Cantilever, load_program, paper_program
    from .units import PAPER_SCALES

    model = _model_from_args(args)
    steps, field_steps = _steps_from_args(args)
    program = load_program(args.spec) if args.spec else paper_program(H=args.H, steps=steps, heat=args.heat,
                                                                      field_steps=field_steps)
    if args.spec and args.steps is not None:
        program = program.with_steps(args.steps)
    from .replay.commands import maybe_record, wants_recording

    result = Cantilever(model).run(program, keep_states=wants_recording(args))
    print(f"gripper-twin program: h_N = {model.geometry.h_N}, l/h = {model.geometry.length}, P{model.solver.order}, "
          f"{result.dofs} dofs, {result.newton_iterations} Newton iterations, {result.wall_s:.2f} s")
    print(f"{'stage':<12}{'H':>8}{'Theta/K':>9}{'tip ux/h':>11}{'tip uy/h':>11}{'rot/deg':>9}{'uy/mm':>9}{'max e_ph,xx':>13}")
    import math
    for name, r in result.stages.items():
        print(f"{name:<12}{r.H:>8.4f}{r.Theta:>9.1f}{r.tip_ux:>11.4f}{r.tip_uy:>11.4f}{math.degrees(r.tip_rotation):>9.2f}"
              f"{PAPER_SCALES.length_to_mm(r.tip_uy):>9.3f}{r.max_phase_strain_xx:>13.5f}")
    print("(dimensionless: lengths in h, field in sqrt(G_MAE/mu0); mm for h = 5 mm, G_MAE = 1 MPa)")
    if args.json:
        _write_json(args.json, result.to_dict())
    maybe_record(args, result)
    return 0


def _write_json(path, data):
    from .io import atomic_write_text

    atomic_write_text(Path(path), json.dumps(data, indent=2, default=_json_default))
    print(f"wrote {path}")


def _json_default(o):
    from .io import json_default

    return json_default(o)


COMMANDS = {}


class _Parser(argparse.ArgumentParser):
    """argparse with one-line usage errors (exit status 2), like the other user errors of the CLI."""

    def error(self, message):
        self.exit(2, f"{self.prog}: error: {message} (see {self.prog} --help)\n")


def build_parser() -> argparse.ArgumentParser:
    ap = _Parser(prog="gripper-twin", description=__doc__.splitlines()[0])
    sub = ap.add_subparsers(dest="command", required=True)

    p = sub.add_parser("program", help="run one load program (default: the paper's Fig. 3) and print the stages")
    _add_model_args(p)
    p.add_argument("--H", type=float, default=0.1, help="programming field (dimensionless, default 0.1 = 89 kA/m)")
    p.add_argument("--steps", type=int, default=None,
                   help="load steps per stage (default from --accuracy: 8 for cooling/heating, 2 per field ramp)")
    p.add_argument("--heat", action="store_true", help="append a heating stage to 353 K (above Af)")
    p.add_argument("--spec", default=None, help="program file (.toml or .json) instead of the paper's program")
    p.add_argument("--json", default=None, help="write the result as JSON")
    from .replay.commands import add_rerun_option

    add_rerun_option(p)
    p.set_defaults(func=cmd_program)

    for name, (helptext, func) in COMMANDS.items():
        q = sub.add_parser(name, help=helptext)
        getattr(func, "add_args", lambda parser: None)(q)  # looked up now, so it may be set after @register
        q.set_defaults(func=func)
    return ap


def register(name, helptext):
    """Decorator for other modules: ``@register("paper", "...")`` on ``def cmd(args)`` with ``cmd.add_args``."""

    def deco(func):
        COMMANDS[name] = (helptext, func)
        return func

    return deco


def _load_plugins():
    # modules that register subcommands
    from . import commands  # noqa: F401


def main(argv=None) -> int:
    _load_plugins()
    ap = build_parser()
    args = ap.parse_args(argv)
    try:
        return int(args.func(args) or 0)
    except (ParameterError, ConvergenceError, OSError) as e:
        msg = str(e).splitlines()[0] if str(e) else type(e).__name__
        print(f"gripper-twin {args.command}: error: {msg}", file=sys.stderr)
        return 2
    except KeyboardInterrupt:
        print("gripper-twin: interrupted", file=sys.stderr)
        return 130


if __name__ == "__main__":  # run the package's module, so that plugins register into the same COMMANDS
    from gripper_twin.cli import main as _main

    sys.exit(_main())
