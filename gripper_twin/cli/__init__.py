"""Command-line interface: ``gripper-twin COMMAND ...``.

Also ``python -m gripper_twin`` and ``python -m gripper_twin.cli``. The command layer sits on top of the library: every subcommand is a thin adapter in one module per stage
(:mod:`.fe`, :mod:`.paper`, :mod:`.surrogate`, :mod:`.sim`, :mod:`.env`, :mod:`.replay`, :mod:`.scenes`,
:mod:`.design`, :mod:`.bench`), listed in :data:`COMMANDS` below; shared options, ``--json PATH|-``, SI options,
rerun sinks and the exit-status mapping are in :mod:`.common`. No library module imports this package.

Bad input (ParameterError, usage errors) exits with status 2 and one line on stderr, runtime failures
(ConvergenceError, a simulation blow-up, an OSError while writing) with 1, Ctrl-C with 130; never a traceback.
"""
from __future__ import annotations

from dataclasses import dataclass
from typing import Callable

from . import bench, calibrate, common, design, env, fe, paper, replay, scenes, sim, surrogate


@dataclass(frozen=True)
class Command:
    """One subcommand: its name, its one-line help, the function adding its options, the function running it."""

    name: str
    help: str
    add_args: Callable
    run: Callable


# every subcommand, in the order of ``gripper-twin --help``
COMMANDS = (
    Command("program", fe.PROGRAM_HELP, fe.add_program_args, fe.run_program),
    Command("grip-force", fe.GRIP_FORCE_HELP, fe.add_grip_force_args, fe.run_grip_force),
    Command("paper", paper.PAPER_HELP, paper.add_paper_args, paper.run_paper),
    Command("surrogate", surrogate.SURROGATE_HELP, surrogate.add_surrogate_args, surrogate.run_surrogate),
    Command("bench", bench.BENCH_HELP, bench.add_bench_args, bench.run_bench),
    Command("replay", replay.REPLAY_HELP, replay.add_replay_args, replay.run_replay),
    Command("design", design.DESIGN_HELP, design.add_design_args, design.run_design),
    Command("grasp", sim.GRASP_HELP, sim.add_grasp_args, sim.run_grasp),
    Command("sim", sim.SIM_HELP, sim.add_sim_args, sim.run_sim),
    Command("scene", scenes.SCENE_HELP, scenes.add_scene_args, scenes.run_scene),
    Command("evaluate", env.EVALUATE_HELP, env.add_evaluate_args, env.run_evaluate),
    Command("train", env.TRAIN_HELP, env.add_train_args, env.run_train),
    Command("env", env.ENV_HELP, env.add_env_args, env.run_env),
    Command("calibrate", calibrate.CALIBRATE_HELP, calibrate.add_calibrate_args, calibrate.run_calibrate),
)


def _version() -> str:
    from .. import __version__

    return f"{common.PROG} {__version__}"


def build_parser() -> common.Parser:
    ap = common.Parser(prog=common.PROG, description=__doc__.splitlines()[0],
                       epilog="--json - writes the JSON to standard output (the other lines then go to stderr). "
                              "Exit status: 0 ok, 1 runtime failure, 2 bad input, 130 interrupted.")
    ap.add_argument("--version", action="version", version=_version())
    sub = ap.add_subparsers(dest="command", required=True)
    for c in COMMANDS:
        p = sub.add_parser(c.name, help=c.help)
        c.add_args(p)
        p.set_defaults(func=c.run)
    return ap


def main(argv=None) -> int:
    """Parse ``argv`` (default ``sys.argv[1:]``), run the subcommand, return its exit status."""
    try:
        args = build_parser().parse_args(argv)
    except SystemExit:   # --help, --version, usage errors: their text may meet a closed pipe too
        common.flush_stdout()
        raise
    except BrokenPipeError:
        common.flush_stdout()
        return 0
    return common.run_command(args.func, args)


__all__ = ["COMMANDS", "Command", "build_parser", "main"]
