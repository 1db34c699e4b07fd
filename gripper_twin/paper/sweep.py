"""Running the study's FE cases: the plan (which cases, deduplicated), the worker pool, and the two Fig. 7
maxima searched while the other cases run."""
from __future__ import annotations

import os
import sys
import threading
from concurrent.futures import Future, ProcessPoolExecutor, ThreadPoolExecutor
from dataclasses import dataclass, field

from .case import case_key, run_case_task
from .config import PaperConfig
from .optimum import maximise_tip

_ONE_THREAD = {"OMP_NUM_THREADS": "1", "OPENBLAS_NUM_THREADS": "1", "MKL_NUM_THREADS": "1"}


class SerialExecutor:
    """Runs submissions at once in the calling thread (``jobs = 1``)."""

    def submit(self, fn, *a, **kw):
        f = Future()
        try:
            f.set_result(fn(*a, **kw))
        except BaseException as e:  # noqa: BLE001 - handed to the caller through the future
            f.set_exception(e)
        return f

    def shutdown(self, wait=True, cancel_futures=False):
        pass


def make_executor(jobs: int):
    """``jobs`` spawned worker processes, or the :class:`SerialExecutor` for one."""
    if jobs <= 1:
        return SerialExecutor()
    import multiprocessing as mp

    return ProcessPoolExecutor(max_workers=jobs, mp_context=mp.get_context("spawn"))


@dataclass
class Plan:
    """The cases of the study, keyed by :func:`~.case.case_key`, and which figure needs which."""

    sweep: list                      # h_N values of the Fig. 7 sweep (with those of Fig. 6 and the reference)
    cases: dict = field(default_factory=dict)    # key -> keep the fields (Figs. 4, 5)
    sweep_keys: list = field(default_factory=list)
    fig4_key: tuple = ()
    fig5_keys: list = field(default_factory=list)
    fig8_keys: list = field(default_factory=list)
    fig9_keys: list = field(default_factory=list)

    def want(self, cfg: PaperConfig, h_N, H, mesh, fields=False) -> tuple:
        k = case_key(h_N, H, mesh, cfg.steps)
        self.cases[k] = self.cases.get(k, False) or fields
        return k

    def order(self) -> list:
        """The h_N sweep first (it gates the Fig. 7 searches), then the rest, most expensive first."""
        from ..fe.mesh import MeshSpec

        def cost(k):  # rough: FE work grows with the number of cells
            s = MeshSpec.from_level(k[2])
            return s.nx * (s.nN + s.nM)

        rest = sorted((k for k in self.cases if k not in self.sweep_keys), key=cost, reverse=True)
        return list(dict.fromkeys(self.sweep_keys + rest))


def plan_study(cfg: PaperConfig) -> Plan:
    """Every FE case the figures need (deduplicated)."""
    p = Plan(sweep=sorted(set(cfg.sweep_h_N) | set(cfg.fig6_h_N) | {cfg.h_N}))
    p.sweep_keys = [p.want(cfg, h, cfg.H, cfg.mesh) for h in p.sweep]
    p.fig4_key = p.want(cfg, cfg.h_N, cfg.H, cfg.mesh, fields=True)
    p.fig9_keys = [p.want(cfg, cfg.h_N, cfg.H, m) for m in cfg.fig9_meshes]
    p.fig5_keys = [p.want(cfg, cfg.h_N, cfg.H, m) for m in cfg.fig5_meshes]
    p.fig8_keys = [p.want(cfg, cfg.h_N, H, cfg.mesh) for H in cfg.sweep_H]
    return p


class _Progress:
    """A tqdm bar shared by the pool's callbacks and the searches' threads."""

    def __init__(self, total: int, enabled: bool):
        from tqdm import tqdm

        self.bar = tqdm(total=total, desc="gripper-twin paper", unit="run", disable=not enabled, file=sys.stderr,
                        dynamic_ncols=True)
        self.lock = threading.Lock()

    def tick(self, _f=None):
        with self.lock:
            self.bar.update(1)

    def add(self):
        with self.lock:
            self.bar.total += 1
            self.bar.refresh()

    def close(self):
        self.bar.close()


def _one_blas_thread(jobs: int) -> dict:
    """One BLAS thread per worker process (inherited by the spawned workers); returns the saved environment."""
    saved = {k: os.environ.get(k) for k in _ONE_THREAD}
    if jobs > 1:
        for k, v in _ONE_THREAD.items():
            os.environ.setdefault(k, v)
    return saved


def _restore(saved: dict) -> None:
    for k, v in saved.items():
        if v is None:
            os.environ.pop(k, None)
        else:
            os.environ[k] = v


def run_plan(cfg: PaperConfig, plan: Plan, progress: bool = True) -> tuple[dict, dict, dict]:
    """Run every planned case in ``cfg.jobs`` workers and, once the h_N sweep is in, search the two Fig. 7
    maxima (in field after cooling, and after field removal) with the same pool.

    Returns (results by case key, maxima {"in_field", "field_off"}, the searches' own runs)."""
    order = plan.order()
    bar = _Progress(len(order), progress)
    saved = _one_blas_thread(cfg.jobs)
    pool = make_executor(cfg.jobs)
    results: dict = {}
    evaluations = {"in_field": [], "field_off": []}
    try:
        futures = {}
        for k in order:
            f = pool.submit(run_case_task, (k[0], k[1], k[2], k[3], plan.cases[k]))
            f.add_done_callback(bar.tick)
            futures[k] = f
        for k in plan.sweep_keys:
            results[k] = futures[k].result()

        def objective_factory(stage, tag):
            def obj(h):
                bar.add()
                f = pool.submit(run_case_task, (float(h), cfg.H, cfg.mesh, cfg.steps, False))
                f.add_done_callback(bar.tick)
                r = f.result()
                evaluations[tag].append(r)
                if not r["ok"]:
                    return 1e6  # a failed run is never the maximum
                return -r["stages"][stage]["tip_uy"]
            return obj

        def maximise(stage, tag):
            return maximise_tip(plan.sweep, [results[k] for k in plan.sweep_keys], stage,
                                objective_factory(stage, tag), cfg.xatol)

        if cfg.jobs > 1:
            with ThreadPoolExecutor(max_workers=2) as tp:
                fa = tp.submit(maximise, "cooled", "in_field")
                fb = tp.submit(maximise, "field_off", "field_off")
                maxima = {"in_field": fa.result(), "field_off": fb.result()}
        else:
            maxima = {"in_field": maximise("cooled", "in_field"), "field_off": maximise("field_off", "field_off")}
        for k, f in futures.items():
            results[k] = f.result()
    finally:
        pool.shutdown(wait=True, cancel_futures=True)
        _restore(saved)
        bar.close()
    return results, maxima, evaluations
