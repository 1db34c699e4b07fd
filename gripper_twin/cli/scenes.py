"""``gripper-twin scene run [FILE.toml] [--rerun OUT.rrd] [--json OUT]`` and ``gripper-twin scene list``."""
from __future__ import annotations

from pathlib import Path

from .common import (add_json_arg, add_model_file_arg, add_rerun_sink_args, close_rerun_stream, live_target, rerun_sink,
                     write_json)

SCENE_HELP = "scenes (envs/*.toml): run one with only the effects it calls for, or list them"
DEFAULT_SCENE = "paper_gripper.toml"


def envs_dir() -> Path:
    """The scene folder of ``scene list`` and ``scene run``: ./envs if it exists, else the shipped scenes
    (:func:`gripper_twin.io.data_path`)."""
    here = Path("envs")
    if here.is_dir():
        return here
    from ..io import data_path

    return data_path("envs")


def add_scene_args(p) -> None:
    sub = p.add_subparsers(dest="scene_command", required=True)
    r = sub.add_parser("run", help="run a scene file (default: envs/paper_gripper.toml, replay out/paper_gripper.rrd)")
    r.add_argument("path", nargs="?", default=None, help="scene .toml (default: envs/paper_gripper.toml)")
    r.add_argument("--rerun", default=None, help="write a rerun replay here (default: the scene's replay.rerun)")
    r.add_argument("--no-rerun", action="store_true", help="no replay, even if the scene asks for one")
    add_json_arg(r, help="write the SceneResult as JSON")
    add_model_file_arg(r, "the scene's finger (the paper's) and its surrogate table")
    add_rerun_sink_args(r)
    sub.add_parser("list", help="the scenes in envs/ with a one-line description each")


def run_scene(args) -> int:
    from ..errors import ParameterError
    from ..scenes.schema import load_scene

    if args.scene_command == "list":
        d = envs_dir()
        files = sorted(d.glob("*.toml"))
        if not files:
            raise ParameterError(f"no scene files in {d}")
        for f in files:
            try:
                s = load_scene(f)
                print(f"{f.stem:<18} {s.description}  [effects: {', '.join(s.effects.on())}]")
            except ParameterError as e:
                print(f"{f.stem:<18} INVALID: {e}")
        return 0
    from ..scenes.run import run_scene as run

    path = Path(args.path) if args.path else envs_dir() / DEFAULT_SCENE
    surrogate = None
    if args.model:
        surrogate = _check_model(args, path)
    live = rerun_sink(args) != "file"
    stream = None
    if args.no_rerun:
        if live:
            raise ParameterError(f"--no-rerun with --{rerun_sink(args)}: give one or the other")
        rerun = False
    else:
        # a live viewer is fed while the scene runs (every 0.2 s of wall time and at each phase's end)
        rerun, stream = live_target(args, args.rerun, "gripper_twin_scene")
    try:
        res = run(path, rerun=rerun, log=print, surrogate=surrogate)
    except BaseException:
        close_rerun_stream(args, stream, wait=False)
        raise
    print(res.summary())
    if args.json:
        write_json(args.json, res.to_dict())
    if stream is not None:
        print(f"streamed the replay to the rerun viewer ({rerun_sink(args)})")
    close_rerun_stream(args, stream)
    return 0


def _check_model(args, path):
    """Scenes build the paper's finger (at the scene's width) on their surrogate table: refuse a model file that
    is another finger, naming the first differing key (never run the paper's finger in its place). A 3-D model
    file on a scene without its own table runs on the shipped 3-D table (returned; None: the scene's own), and
    its FE programming (``programming.method = "fe"``) is then the 3-D finger's."""
    from ..scenes.run import scene_design
    from ..scenes.schema import load_scene
    from ..surrogate import load
    from .common import model_file_from_args, require_finger

    import argparse

    from ..surrogate import Surrogate, default_table_path

    spec = load_scene(path)
    design = scene_design(spec)
    mf = model_file_from_args(argparse.Namespace(model=args.model))
    three = mf.model.solver.dimension == 3 and design.surrogate is None
    table = load(default_table_path(3) if three else design.surrogate)   # a 3-D model file: the shipped 3-D table
    require_finger(mf, "scene run", design=table.spec.design, finger=design.finger)
    return Surrogate(table) if three else None
