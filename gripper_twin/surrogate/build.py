"""Build a surrogate table by FE sweeps: one FE column per (H_program, retention), in parallel, resumable.

A column runs the paper's programming protocol at H_program, heats to the temperature of the retention
(eq. 4), then sweeps the operating field from 0 up through the positive grid values and, from the same
programmed state, down through the negative ones, recording at each grid value the tip kinematics, the
centreline and the tangent tip stiffness (:mod:`gripper_twin.fe.response`). At constant temperature nothing
transforms (κ = 0), so the sweep is path independent and its values are those of a direct run.

Finished columns are kept as ``<out>/parts/<column key>_P<H_program>_R<retention>.npz`` (written
atomically), so an interrupted build resumes without recomputing them, and a refined grid reuses them. Workers: local processes, or a dask.distributed
scheduler.
"""
from __future__ import annotations

import datetime
import json
import os
import platform
import time
from concurrent.futures import ProcessPoolExecutor, as_completed
from pathlib import Path

import numpy as np

from .. import __version__
from ..io import atomic_write_bytes
from .spec import SurrogateSpec, heating_temperature
from .table import SurrogateTable


def column_tasks(spec: SurrogateSpec) -> list[tuple[int, int]]:
    """(i_program, i_retention) columns to compute; retention 0 (full recovery) is the same for every
    programming field, so it is computed once (at i_program = 0) and copied."""
    tasks = []
    for j, r in enumerate(spec.retention):
        for i, _ in enumerate(spec.H_program):
            if r == 0.0 and i > 0:
                continue
            tasks.append((i, j))
    return tasks


def compute_column(spec_dict: dict, i: int, j: int, H_values=None) -> dict:
    """FE column at (H_program[i], retention[j]); H_values defaults to the spec's H grid."""
    from ..fe.program import LoadState, Program, Segment, paper_program
    from ..fe.finger3d import make_finger
    from ..fe.response import centreline, centreline_probe, tip_compliance

    spec = SurrogateSpec.from_dict(spec_dict)
    d = spec.design
    t0 = time.perf_counter()
    c = make_finger(d.model())
    # the FE compliance is per unit width (loads are forces per width, in 2-D and 3-D); a 3-D table stores the
    # stiffness of the whole finger: K_total = K_per_width · w (w in h), see FingerDesign.stiffness_basis
    k_factor = d.width if d.stiffness_basis == "total" else 1.0
    Hp, r = spec.H_program[i], spec.retention[j]
    prog = paper_program(H=Hp, steps=d.steps, field_steps=d.field_steps)
    if r < 1.0:
        prog = Program(prog.segments + (Segment("heated", d.steps, Theta=heating_temperature(d.niti, r)),), prog.initial)
    base = c.run(prog).final_state
    H = np.asarray(spec.H if H_values is None else H_values, dtype=float)
    xs, probe = centreline_probe(c, spec.n_centreline)
    out = {"tip": np.full((H.size, 3), np.nan), "stiffness": np.full((H.size, 3, 3), np.nan),
           "centreline": np.full((H.size, spec.n_centreline, 2), np.nan), "centreline_x": xs}
    order_pos = [k for k in np.argsort(H) if H[k] >= 0]
    order_neg = [k for k in np.argsort(H)[::-1] if H[k] < 0]
    for order in (order_pos, order_neg):
        state = base
        for k in order:
            if H[k] != state.load.H:
                res = c.run(Program((Segment(f"H{k}", 1, H=float(H[k])),), LoadState()), state=state)
                state = res.final_state
            ux, uy, rot = c.tip_kinematics(state.u)
            out["tip"][k] = (ux, uy, rot)
            out["stiffness"][k] = np.linalg.inv(tip_compliance(c, state)) * k_factor
            out["centreline"][k] = centreline(c, state, probe)
    out["wall_s"] = time.perf_counter() - t0
    out["newton_iterations"] = c.counters.newton
    out["dofs"] = c.ndof
    return out


def _part_path(out_dir: Path, spec: SurrogateSpec, i: int, j: int) -> Path:
    """A column's file: keyed by what determines its numbers (design, field grid, centreline points and the
    column's own H_program and retention), so that refining the other axes reuses finished columns."""
    return out_dir / "parts" / f"{spec.column_key()}_P{spec.H_program[i]:.6g}_R{spec.retention[j]:.6g}.npz"


def _save_part(path: Path, col: dict):
    import io

    buf = io.BytesIO()
    np.savez(buf, **{k: np.asarray(v) for k, v in col.items()})
    atomic_write_bytes(path, buf.getvalue())


def build(spec: SurrogateSpec, out_dir, workers: int = 1, scheduler: str | None = None, progress: bool = True,
          check_points: int = 0, log=print, extra_meta: dict | None = None) -> SurrogateTable:
    """Compute all columns (skipping finished parts), assemble and save ``<out_dir>/surrogate.npz``.

    ``extra_meta``: provenance added to the table's JSON (e.g. the model file and its SHA-256)."""
    out_dir = Path(out_dir)
    tasks = column_tasks(spec)
    todo = [(i, j) for i, j in tasks if not _part_path(out_dir, spec, i, j).is_file()]
    if len(todo) < len(tasks):
        log(f"resuming: {len(tasks) - len(todo)} of {len(tasks)} FE columns already computed in {out_dir / 'parts'}")
    t0 = time.perf_counter()
    bar = _bar(len(todo), progress)
    sd = spec.to_dict()
    if todo and scheduler:
        from dask.distributed import Client, as_completed as dask_completed

        with Client(scheduler) as client:
            futs = {client.submit(compute_column, sd, i, j, pure=False): (i, j) for i, j in todo}
            for fut in dask_completed(futs):
                i, j = futs[fut]
                _save_part(_part_path(out_dir, spec, i, j), fut.result())
                bar.update(1)
    elif todo and workers > 1:
        with ProcessPoolExecutor(max_workers=workers) as ex:
            futs = {ex.submit(compute_column, sd, i, j): (i, j) for i, j in todo}
            for fut in as_completed(futs):
                i, j = futs[fut]
                _save_part(_part_path(out_dir, spec, i, j), fut.result())
                bar.update(1)
    else:
        for i, j in todo:
            _save_part(_part_path(out_dir, spec, i, j), compute_column(sd, i, j))
            bar.update(1)
    bar.close()
    wall = time.perf_counter() - t0
    table = assemble(spec, out_dir)
    table.meta.update({
        "gripper_twin_version": __version__, "created": datetime.datetime.now(datetime.timezone.utc).isoformat(),
        "python": platform.python_version(), "build_wall_s": wall, "workers": workers if not scheduler else f"dask:{scheduler}",
        "columns": len(tasks), "units": units_text(spec), "stiffness_basis": spec.design.stiffness_basis,
        "how_to_rebuild": f"gripper-twin surrogate build --out {_display(out_dir)} --design {_display(out_dir / 'design.json')}",
    })
    table.meta.update(extra_meta or {})
    atomic_write_bytes(out_dir / "design.json", json.dumps(spec.to_dict(), indent=2).encode())
    if check_points:
        from .check import check

        table.meta["accuracy"] = check(table, n_points=check_points, progress=progress, log=log)
    table.save(out_dir / "surrogate.npz")
    return table


def units_text(spec: SurrogateSpec) -> str:
    """The table's units, as stated in its provenance."""
    base = "dimensionless (h = 1, G_MAE = 1, H in sqrt(G_MAE/mu0))"
    d = spec.design
    if d.stiffness_basis == "total":
        return (base + f"; 3-D finger of width w = {d.width:g} h: stiffness of the whole finger, K = K_per_width·w "
                "(force/displacement in G_MAE·h, force/rotation in G_MAE·h², moment/rotation in G_MAE·h³; "
                "SI: K·G_MAE·h^(1+a_i+a_j), no width factor)")
    return base + "; plane strain: stiffness per unit width (SI: K·G_MAE·w·h^(a_i+a_j))"


def _display(p: Path) -> str:
    """Path relative to the working directory when inside it (provenance must not name this machine's folders)."""
    try:
        return str(Path(p).resolve().relative_to(Path.cwd().resolve()))
    except ValueError:
        return str(p)


def assemble(spec: SurrogateSpec, out_dir: Path) -> SurrogateTable:
    nP, nR, nH, nC = len(spec.H_program), len(spec.retention), len(spec.H), spec.n_centreline
    tip = np.empty((nP, nR, nH, 3))
    K = np.empty((nP, nR, nH, 3, 3))
    cl = np.empty((nP, nR, nH, nC, 2))
    fe_wall, newton, dofs, xs = 0.0, 0, 0, None
    for i in range(nP):
        for j, r in enumerate(spec.retention):
            src = (0, j) if r == 0.0 else (i, j)
            with np.load(_part_path(out_dir, spec, *src)) as z:
                tip[i, j], K[i, j], cl[i, j], xs = z["tip"], z["stiffness"], z["centreline"], z["centreline_x"]
                if src == (i, j):
                    fe_wall += float(z["wall_s"])
                    newton += int(z["newton_iterations"])
                    dofs = int(z["dofs"])
    bad = ~np.isfinite(tip).all(axis=-1)
    if bad.any():
        idx = np.argwhere(bad)[0]
        raise RuntimeError(f"FE column failed at H_program = {spec.H_program[idx[0]]}, retention = "
                           f"{spec.retention[idx[1]]}, H = {spec.H[idx[2]]}")
    return SurrogateTable(spec=spec, tip=tip, stiffness=K, centreline=cl, centreline_x=xs,
                          meta={"fe_wall_s_total": fe_wall, "fe_newton_iterations": newton, "fe_dofs": dofs,
                                "cpu_count": os.cpu_count()})


class _NoBar:
    def update(self, n):
        pass

    def close(self):
        pass


def _bar(total, progress):
    if not progress or total == 0:
        return _NoBar()
    from tqdm import tqdm

    return tqdm(total=total, desc="FE columns", unit="col")
