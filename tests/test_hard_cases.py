"""The hard-case matrix (gripper_twin.bench.hardcases) on small meshes, one test per case.

Each case must behave as its data says: converge with the expected physics (symmetry, monotone trends,
analytic limits, recovery on heating; no NaN/Inf anywhere in the result) or refuse with a ConvergenceError
whose stage, step, load and residual history are populated. Companion runs are shared between the tests
through one cache, so the whole file costs about what ``gripper-twin bench hardcases --quick`` costs.
"""
from __future__ import annotations

import json
import math

import pytest

from gripper_twin.bench import hardcases as hc
from gripper_twin.errors import ConvergenceError

CASES = hc.hard_cases(hc.QUICK)
CACHE: dict = {}


@pytest.mark.parametrize("case", CASES, ids=[c.name for c in CASES])
def test_hard_case(case):
    row = hc.run_case(case, CACHE)
    assert row.passed, f"{case.name}: {row.outcome}: {row.reason}"
    assert math.isfinite(row.tip_uy) and row.newton > 0
    if row.outcome == "refused":
        err = CACHE[(case.model, case.program, case.keep_states)].error
        assert err.stage and err.step >= 0 and err.load and err.residual_history and err.reason


def test_matrix_covers_the_issue():
    names = {c.name for c in CASES}
    for needed in ("niti_thin_0.005", "niti_thick_0.9", "niti_zero", "roll_past_90_neohooke", "roll_past_180_neohooke", "roll_to_270_neohooke",
                   "reversed_field_mirror", "incompressible_lam1e3", "incompressible_lam1e4", "one_step_per_stage",
                   "heat_cycles_20", "kappa_0.1", "field_up_while_cooling", "svk_fine_corner", "neohooke_fine_corner"):
        assert needed in names
    assert {c.expect for c in CASES} == {"converge", "refuse", "either"}


def test_refusal_problems_flags_an_unpopulated_error():
    prog = hc.paper_program(steps=1)
    bare = ConvergenceError("non-finite tip_uy in segment 'cooled', step 3", stage="cooled", step=2, reason="non-finite tip_uy")
    probs = hc.refusal_problems(bare, prog)
    assert any("load" in p for p in probs) and any("residual_history" in p for p in probs)
    full = ConvergenceError("Newton failed in segment 'cooled' ...", stage="cooled", step=2, load={"H": 0.1, "Theta": 300.0},
                            residual_history=[1.0, 0.5], reason="max iterations")
    assert hc.refusal_problems(full, prog) == []
    unknown_stage = ConvergenceError("in 'nope'", stage="nope", step=0, load={"H": 0.0, "Theta": 300.0},
                                     residual_history=[1.0], reason="x")
    assert hc.refusal_problems(unknown_stage, prog)


def test_bench_hardcases_cli_quick(tmp_path, capsys):
    from gripper_twin.cli import main

    out = tmp_path / "hc.json"
    rc = main(["bench", "hardcases", "--quick", "--only", "niti_thick_0.9", "--json", str(out)])
    text = capsys.readouterr().out
    assert rc == 0
    assert "| case | expected | outcome | pass | Newton it. | cuts | time / s |" in text
    assert "| niti_thick_0.9 | converge | converged | yes |" in text
    rows = json.loads(out.read_text())["rows"]
    assert [r["case"] for r in rows] == ["niti_thick_0.9"] and rows[0]["passed"]
    assert main(["bench", "hardcases", "--quick", "--list"]) == 0
    assert "svk_fine_corner" in capsys.readouterr().out


def test_markdown_table_escapes_pipes():
    row = hc.Row(case="c", expected="converge", outcome="converged", passed=True, newton=3, cuts=0, wall_s=0.1,
                 tip_uy=1.0, dofs=10, reason="|tip| = 0")
    line = hc.markdown_table([row]).splitlines()[-1]
    assert line.count(" | ") == 9 and "\\|tip\\|" in line


def test_bench_hardcases_cli_unknown_case(capsys):
    from gripper_twin.cli import main

    rc = main(["bench", "hardcases", "--quick", "--only", "no_such_case"])
    err = capsys.readouterr().err
    assert rc == 2 and len(err.strip().splitlines()) == 1
    assert "no_such_case" in err and "allowed" in err and "niti_zero" in err
