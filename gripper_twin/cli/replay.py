"""``gripper-twin replay FILE.rrd [--summary]``, ``gripper-twin replay bench`` and the ``--rerun OUT.rrd`` option
of ``program``."""
from __future__ import annotations

import argparse
import sys

from .common import (add_json_arg, add_model_args, add_rerun_sink_args, deliver_recording, model_from_args,
                     recording_target, rerun_sink, steps_from_args, write_json)

REPLAY_HELP = "describe a rerun replay (FILE.rrd --summary) or measure the recording overhead (bench)"
COLOR_CHOICES = ("u_y", "stress_intensity", "phase_strain_xx")


# ------------------------------------------------------------------ program --rerun
def _rrd_path(text: str) -> str:
    if not text.endswith(".rrd"):
        raise argparse.ArgumentTypeError(f"{text!r}: a rerun recording file must end in .rrd")
    return text


def add_rerun_option(parser) -> None:
    """``--rerun OUT.rrd`` (checked at parse time), ``--rerun-color-by`` and the live-viewing options."""
    parser.add_argument("--rerun", default=None, metavar="OUT.rrd", type=_rrd_path,
                        help="write a rerun replay of the loading history (open it with: rerun OUT.rrd)")
    parser.add_argument("--rerun-color-by", default="u_y", choices=COLOR_CHOICES,
                        help="field that colours the mesh in the replay (default u_y)")
    add_rerun_sink_args(parser)


def wants_recording(args) -> bool:
    """True when ``--rerun`` or a live sink was given: run the program with ``keep_states=True``."""
    return bool(getattr(args, "rerun", None)) or rerun_sink(args) != "file"


def maybe_record(args, result, cantilever=None):
    """Write the replay if asked (and send it to a live viewer). Returns the path written, or None."""
    if not wants_recording(args):
        return None
    from ..replay.fe import record_program

    if not result.states:
        print("gripper-twin: warning: the run kept no states (keep_states=False); the replay has the scalar "
              "history but the mesh of the last step only", file=sys.stderr)
    color_by = getattr(args, "rerun_color_by", "u_y")
    path = record_program(result, recording_target(args, getattr(args, "rerun", None), "program"), color_by=color_by,
                          cantilever=cantilever)
    if getattr(args, "_rerun_tmp", None) is None:      # not a temporary file of a live sink
        print(f"wrote {path} ({len(result.history)} load steps, coloured by {color_by}; open with: rerun {path})")
    deliver_recording(args, path, "gripper_twin_fe")
    return path


# ------------------------------------------------------------------ replay
def add_replay_args(p) -> None:
    p.add_argument("target", metavar="FILE.rrd|bench",
                   help="a recording to describe, or 'bench' to measure the recording overhead of an FE program")
    p.add_argument("--summary", action="store_true", help="print entity paths and timeline lengths (the default action)")
    p.add_argument("--series", default=None, metavar="ENTITY",
                   help="also print the values of one scalar series (e.g. plots/tip/uy)")
    add_json_arg(p, help="write the summary (or the benchmark) as JSON")
    g = p.add_argument_group("bench options (gripper-twin replay bench)")
    add_model_args(g)
    g.add_argument("--H", type=float, default=0.1, help="programming field (default 0.1)")
    g.add_argument("--steps", type=int, default=None, help="load steps per stage (default from --accuracy)")
    g.add_argument("--heat", action="store_true", help="append the heating stage")
    g.add_argument("--repeat", type=int, default=3, help="repetitions; medians are reported (default 3)")
    g.add_argument("--color-by", default="u_y", choices=COLOR_CHOICES)


def run_replay(args) -> int:
    if args.target == "bench":
        return _bench(args)
    from ..replay.read import format_summary, scalar_series, summarize

    s = summarize(args.target)
    print(format_summary(s))
    out = s.to_dict()
    if args.series:
        tl = "step" if "step" in s.timelines else next(iter(s.timelines), "step")
        t, v = scalar_series(args.target, args.series, tl)
        print(f"{args.series} on {tl!r}:")
        for ti, vi in zip(t, v):
            print(f"  {ti:>10}  {vi:.10g}")
        out["series"] = {"entity": args.series, "timeline": tl, "times": t.tolist(), "values": v.tolist()}
    if args.json:
        write_json(args.json, out)
    return 0


def _bench(args) -> int:
    from ..errors import ParameterError
    from ..fe import paper_program
    from ..replay.bench import bench_overhead

    if args.repeat < 1:
        raise ParameterError(f"--repeat {args.repeat}: must be >= 1")
    model = model_from_args(args)
    steps, field_steps = steps_from_args(args)
    program = paper_program(H=args.H, steps=steps, heat=args.heat, field_steps=field_steps)
    r = bench_overhead(model, program, repeat=args.repeat, color_by=args.color_by)
    print(f"replay bench: {r['load_steps']} load steps, {r['dofs']} dofs, {r['repeat']} repetition(s), medians")
    print(f"  unrecorded run          {r['plain_s']:8.3f} s")
    print(f"  recorded run            {r['recorded_s']:8.3f} s  = run with keep_states {r['run_with_states_s']:.3f} s"
          f" + record {r['record_s']:.3f} s ({r['record_per_step_ms']:.1f} ms per load step)")
    print(f"  ratio recorded/unrecorded {r['ratio']:.3f} (of medians), {r['ratio_of_minima']:.3f} (of minima); "
          f"logging + writing alone {100 * r['record_over_plain']:.1f} % of the unrecorded run")
    print(f"  (file {r['file_bytes'] / 1e3:.1f} kB; one-off import of "
          f"rerun + matplotlib {r['import_rerun_matplotlib_s']:.2f} s, not in the ratio)")
    if not r["same_answer"]:
        print("  warning: recorded and unrecorded runs gave different tip deflections", file=sys.stderr)
    if args.json:
        write_json(args.json, r)
    return 0
