"""Run one FE configuration in a fresh (forked) process and measure it.

Why a child process per configuration: a failing or hanging configuration cannot take the benchmark down,
every run starts from the same state, and the peak memory of the run is its own. Memory: the child first
runs a tiny warm-up solve (same order and linear solver: lazy imports and shared-library pages such as MKL's
are faulted in), then resets its peak-RSS mark (Linux ``/proc/self/clear_refs``), and reports
VmHWM(end) − VmRSS(reset): the peak resident memory the configuration added, including the C-level
SuperLU/PARDISO factor memory that ``tracemalloc`` cannot see. Elsewhere it falls back to the growth of
``ru_maxrss``.
"""
from __future__ import annotations

import multiprocessing as mp
import os
import resource
import sys
import time
import traceback

MEMORY_METHOD = ("peak RSS added by the configuration, in a fresh forked process per configuration after a tiny "
                 "warm-up solve: VmHWM(end) - VmRSS(start) with the peak mark reset through /proc/self/clear_refs "
                 "(Linux; fallback: ru_maxrss growth). Includes the C-level SuperLU/PARDISO factor memory that "
                 "tracemalloc misses; includes allocator-retained memory")


def _proc_status_kib(field: str):
    try:
        with open("/proc/self/status") as f:
            for line in f:
                if line.startswith(field + ":"):
                    return float(line.split()[1])
    except OSError:
        pass
    return None


class PeakMemory:
    """Peak RSS growth from construction to :meth:`peak_mib` (MiB)."""

    def __init__(self):
        self.reset_ok = False
        try:
            with open("/proc/self/clear_refs", "w") as f:
                f.write("5")          # reset the peak-RSS mark (Linux >= 4.0)
            self.reset_ok = _proc_status_kib("VmHWM") is not None
        except OSError:
            pass
        self.start = _proc_status_kib("VmRSS") / 1024.0 if self.reset_ok else _maxrss_mib()

    def peak_mib(self) -> float:
        end = _proc_status_kib("VmHWM") / 1024.0 if self.reset_ok else _maxrss_mib()
        return max(end - self.start, 0.0)


def _maxrss_mib() -> float:
    r = resource.getrusage(resource.RUSAGE_SELF).ru_maxrss
    return r / (1024.0 * 1024.0) if sys.platform == "darwin" else r / 1024.0   # bytes on macOS, KiB on Linux


def _cpu_s() -> float:
    r = resource.getrusage(resource.RUSAGE_SELF)
    return r.ru_utime + r.ru_stime


def fe_run(order=2, mesh="default", steps=10, field_steps=None, linear_solver="superlu",
           integrator="exp-trapezoid", H=0.1, h_N=0.1, warmup=True):
    """Run the paper's program for one configuration (in the current process). Returns a plain dict."""
    from ..errors import ConvergenceError
    from ..fe import Cantilever, Geometry, Model, SolverSettings, paper_program

    if warmup:
        _warmup(order, linear_solver)
    mem = PeakMemory()
    cpu0 = _cpu_s()
    t0 = time.perf_counter()
    out = {"status": "ok"}
    try:
        model = Model(geometry=Geometry(h_N=h_N),
                      solver=SolverSettings(order=order, mesh=tuple(mesh) if isinstance(mesh, list) else mesh,
                                            linear_solver=linear_solver, integrator=integrator))
        cant = Cantilever(model)
        t1 = time.perf_counter()
        out["setup_s"] = t1 - t0
        out["dofs"] = int(cant.ndof)
        prog = paper_program(H=H, steps=steps, field_steps=field_steps)
        res = cant.run(prog)
        out.update(run_s=res.wall_s, newton_iterations=int(res.newton_iterations), cuts=int(res.cuts),
                   assemblies=int(res.assemblies), timing={k: float(v) for k, v in cant.counters.timing.items()},
                   tip_uy={k: float(v.tip_uy) for k, v in res.stages.items()},
                   tip_ux={k: float(v.tip_ux) for k, v in res.stages.items()},
                   min_stretch_mae=float(min(r.min_stretch_mae for r in res.history)),
                   min_detF=float(min(r.min_detF for r in res.history)))
    except ConvergenceError as e:
        out.update(status="failed", reason=e.reason or "convergence", stage=e.stage, step=int(e.step),
                   where=list(e.where) if e.where else None, message=str(e).splitlines()[0][:400])
    except MemoryError:
        out.update(status="failed", reason="out of memory")
    out["wall_s"] = time.perf_counter() - t0
    out["cpu_s"] = _cpu_s() - cpu0
    out["peak_rss_mib"] = mem.peak_mib()
    out["memory_reset"] = mem.reset_ok
    return out


def _warmup(order, linear_solver):
    """A tiny solve: loads lazily imported modules and shared libraries before the measured run."""
    from ..errors import ConvergenceError
    from ..fe import Cantilever, Model, SolverSettings, paper_program

    try:
        Cantilever(Model(solver=SolverSettings(order=order, mesh=(4, 1, 2), linear_solver=linear_solver))).run(
            paper_program(H=0.02, steps=1))
    except ConvergenceError:
        pass


def _child(conn, fn, kwargs):
    try:
        res = fn(**kwargs)
    except BaseException as e:  # report, never hang the parent
        res = {"status": "failed", "reason": f"{type(e).__name__}: {e}"[:300],
               "traceback": traceback.format_exc()[-2000:]}
    try:
        conn.send(res)
    finally:
        conn.close()


def run_isolated(fn, kwargs: dict, timeout: float | None = None, isolate: bool = True) -> dict:
    """``fn(**kwargs)`` in a forked child (result through a pipe); ``{"status": "failed", ...}`` on timeout/crash."""
    if not isolate or "fork" not in mp.get_all_start_methods():
        return fn(**kwargs)
    ctx = mp.get_context("fork")
    parent, child = ctx.Pipe(duplex=False)
    t0 = time.perf_counter()
    p = ctx.Process(target=_child, args=(child, fn, kwargs), daemon=True)
    p.start()
    child.close()
    try:
        if parent.poll(timeout):
            try:
                res = parent.recv()
            except EOFError:
                res = {"status": "failed", "reason": f"worker died (exit code {p.exitcode})"}
        else:
            res = {"status": "failed", "reason": f"timeout after {timeout:.0f} s"}
    finally:
        if p.is_alive():
            p.terminate()   # only our own child
        p.join(10)
        parent.close()
    if res.get("status") != "ok" and "wall_s" not in res:
        res["wall_s"] = time.perf_counter() - t0
    if p.exitcode not in (0, None) and res.get("status") == "ok":
        res["warning"] = f"worker exit code {p.exitcode}"
    return res


def code_version() -> dict:
    """git commit of the package and whether the FE sources differ from it (the solver is being optimised)."""
    import subprocess
    from pathlib import Path

    root = Path(__file__).resolve().parents[2]
    out = {}
    try:
        out["commit"] = subprocess.run(["git", "rev-parse", "--short", "HEAD"], cwd=root, capture_output=True,
                                       text=True, timeout=10).stdout.strip() or None
        st = subprocess.run(["git", "status", "--porcelain", "--", "gripper_twin/fe"], cwd=root, capture_output=True,
                            text=True, timeout=10).stdout
        out["fe_modified"] = [line[3:] for line in st.splitlines() if line.strip()]
    except (OSError, subprocess.SubprocessError):
        pass
    return out


def machine_info() -> dict:
    import platform

    info = {"python": platform.python_version(), "machine": platform.machine(), "cpus": os.cpu_count(),
            "code": code_version()}
    try:
        info["loadavg_start"] = list(os.getloadavg())
    except OSError:
        pass
    try:
        from ..fe.linsolve import HAVE_PARDISO

        info["have_pardiso"] = bool(HAVE_PARDISO)
    except Exception:  # pragma: no cover
        info["have_pardiso"] = False
    return info
