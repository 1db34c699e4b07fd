"""``gripper-twin scene run [FILE.toml] [--rerun OUT.rrd] [--json OUT]`` and ``gripper-twin scene list``."""
from __future__ import annotations

from pathlib import Path

from ..cli import register
from ..errors import ParameterError

DEFAULT_SCENE = "paper_gripper.toml"


def envs_dir() -> Path:
    """The scene folder: ./envs if it exists, else the repository's envs/ next to the package."""
    here = Path("envs")
    if here.is_dir():
        return here
    return Path(__file__).resolve().parents[2] / "envs"


def _args(p):
    sub = p.add_subparsers(dest="scene_command", required=True)
    r = sub.add_parser("run", help="run a scene file (default: envs/paper_gripper.toml, replay out/paper_gripper.rrd)")
    r.add_argument("path", nargs="?", default=None, help="scene .toml (default: envs/paper_gripper.toml)")
    r.add_argument("--rerun", default=None, help="write a rerun replay here (default: the scene's replay.rerun)")
    r.add_argument("--no-rerun", action="store_true", help="no replay, even if the scene asks for one")
    r.add_argument("--json", default=None, help="write the SceneResult as JSON")
    sub.add_parser("list", help="the scenes in envs/ with a one-line description each")


def cmd_scene(args):
    from .schema import load_scene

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
    from .run import run_scene

    path = Path(args.path) if args.path else envs_dir() / DEFAULT_SCENE
    rerun = False if args.no_rerun else args.rerun
    res = run_scene(path, rerun=rerun, log=print)
    print(res.summary())
    if args.json:
        from ..cli import _write_json

        _write_json(args.json, res.to_dict())
    return 0


cmd_scene.add_args = _args
register("scene", "scenes (envs/*.toml): run one with only the effects it calls for, or list them")(cmd_scene)
