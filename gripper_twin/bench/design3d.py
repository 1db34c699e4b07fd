"""Design queries in 2-D (plane strain, force = per width × 10 mm) and 3-D (``Finger3D`` at 10 mm), back to back
(``python -m gripper_twin.bench.design3d [2] [3]``; README "Design tools"): the paper finger's residual, stroke and
grip-force targets and the Fig. 7 optima over h_N, one JSON line per query (design, FE value, FE runs, wall s).
About 3 min per dimension on a quiet 2-core machine."""
from __future__ import annotations

import json
import sys
import time

from ..design import design
from ..design.evaluate import clear_cache
from ..units import PAPER_SCALES


def queries(dim: int) -> list:
    H0 = PAPER_SCALES.field_to_kA_m(0.1)
    fig7 = dict(unknown="hN", H_program_kA_m=H0, max_field_kA_m=H0, mesh="default" if dim == 2 else "medium",
                steps=10, field_steps=10)
    return [
        ("residual 15 mm, surrogate", dict(target="residual", value=15.0, unknown="field", max_field_kA_m=150)),
        ("residual 15 mm, FE only", dict(target="residual", value=15.0, unknown="field", max_field_kA_m=150,
                                         use_surrogate=False)),
        ("stroke 5 mm, surrogate", dict(target="stroke", value=5.0, unknown="field", max_field_kA_m=150)),
        ("stroke 4 mm, surrogate", dict(target="stroke", value=4.0, unknown="field", max_field_kA_m=150)),
        ("grip force 1.25 N", dict(target="force", value=1.25, unknown="field", max_field_kA_m=150)),
        ("Fig. 7 in field (h_N)", dict(target="in_field", value=None, **fig7)),
        ("Fig. 7 residual (h_N)", dict(target="residual", value=None, **fig7)),
    ]


def run(dims=(2, 3), log=print) -> list:
    rows = []
    for dim in dims:
        clear_cache()
        for name, q in queries(dim):
            t = time.perf_counter()
            try:
                r = design(**q, dimension=dim, width_mm=10.0)
            except Exception as e:  # noqa: BLE001 - an unreachable target is a result here
                row = dict(dim=dim, query=name, error=str(e), wall_s=time.perf_counter() - t)
            else:
                row = dict(dim=dim, query=name, H_program_kA_m=r.H_program_kA_m, h_N=r.h_N, value_fe=r.value_fe,
                           error_rel=r.error_rel, fe_runs=r.timing["fe_runs"], cache_hits=r.timing["fe_cache_hits"],
                           wall_s=time.perf_counter() - t, path=r.path, dofs=r.timing["fe_settings"]["dofs"])
            log(json.dumps(row))
            rows.append(row)
    return rows


if __name__ == "__main__":
    run(tuple(int(a) for a in sys.argv[1:]) or (2, 3))
