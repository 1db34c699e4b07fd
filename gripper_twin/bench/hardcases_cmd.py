"""``gripper-twin bench hardcases``: run the hard-case matrix (:mod:`.hardcases`) and print a markdown table.

Kept apart from :mod:`.hardcases` so that building the CLI parser does not import the FE code.
"""
from __future__ import annotations

import sys


def add_args(p):
    p.add_argument("--quick", action="store_true", help="small meshes (seconds per case) instead of the paper's mesh level")
    p.add_argument("--json", default=None, help="write the rows as JSON")
    p.add_argument("--only", nargs="+", default=None, metavar="CASE", help="run only these cases (see --list)")
    p.add_argument("--list", action="store_true", help="list the cases and exit")


def cmd_hardcases(args) -> int:
    """Print the hard-case table. Exit status 0 if every case behaves as expected, else 1."""
    from .hardcases import FULL, QUICK, hard_cases, markdown_table, run_cases, select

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
        from ..cli import _write_json

        _write_json(args.json, {"resolution": dict(res.__dict__), "rows": [r.to_dict() for r in rows]})
    return 0 if n_ok == len(rows) else 1
