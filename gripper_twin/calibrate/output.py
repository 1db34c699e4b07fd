"""The results of a calibration: the calibrated model file (with provenance), a JSON summary, a plot."""
from __future__ import annotations

import datetime
import math
from pathlib import Path

import numpy as np

from ..model_file import write_model_file


def summary(cal) -> dict:
    """JSON-ready: fitted values with 95 % intervals, combinations, correlation, residuals per point."""
    rep, fr = cal.report, cal.fit
    sets = []
    for e, pred, sig in zip(cal.experiments, fr.predictions, fr.sigma):
        d = e.data
        sets.append({"path": d.path, "sha256": d.sha256, "experiment": e.kind, "input": d.input, "input_unit": d.x_unit,
                     "response": d.response, "x": d.x.tolist(), "measured": d.y.tolist(), "fitted": pred.tolist(),
                     "residual": (pred - d.y).tolist(), "sigma": sig.tolist()})
    return {
        "fitted": {k: {"value": cal.values[k], "start": p.start, "bounds": [p.lo, p.hi],
                       "ci95": list(rep.intervals[k]) if rep.intervals[k] is not None else None,
                       "identifiable": rep.intervals[k] is not None}
                   for p in fr.params for k in [p.key]},
        "identifiable": rep.identifiable,
        "combinations": [{"name": c.name, "exponents": c.exponents, "value": c.value, "ci95": [c.lo, c.hi]}
                         for c in rep.combinations],
        "unidentified_directions": rep.unidentified,
        "unidentified_bounds": [{k: (None if isinstance(v, float) and not math.isfinite(v) else v) for k, v in b.items()}
                                for b in rep.unidentified_bounds],
        "singular_values": rep.singular_values.tolist(),
        "correlation": [[None if not math.isfinite(v) else float(v) for v in row] for row in rep.correlation],
        "residual_variance": rep.residual_variance, "dof": rep.dof, "rms_weighted_residual": rep.rms_weighted,
        "loss": fr.loss, "evaluations": fr.nfev, "fe_runs": fr.runs, "wall_s": cal.wall_s,
        "table_evaluations": getattr(cal.forward, "table_evaluations", 0),
        "surrogate_refusals": list(getattr(cal.forward, "refusals", [])), "data": sets,
    }


def provenance(cal) -> dict:
    rep = cal.report
    p = {"calibrated": datetime.datetime.now(datetime.timezone.utc).isoformat(timespec="seconds"),
         "from_model": str(cal.model_file.path or cal.model_file.name),
         "data": {Path(e.data.path).name: e.data.sha256 for e in cal.experiments},
         "fitted": ", ".join(p.key for p in cal.fit.params), "loss": cal.fit.loss,
         "rms_weighted_residual": rep.rms_weighted, "residual_variance": rep.residual_variance}
    ci = {k: [float(v[0]), float(v[1])] for k, v in rep.intervals.items() if v is not None}
    if ci:
        p["ci95"] = {k.replace(".", "__"): v for k, v in ci.items()}
    if rep.combinations:
        p["identifiable_combinations"] = [f"{c.name} = {c.value:.6g} (95 % {c.lo:.6g} .. {c.hi:.6g})" for c in rep.combinations]
        p["note"] = "the data do not separate the fitted parameters; the unidentified direction is held at the start"
    return p


def write_calibrated(cal, path) -> Path:
    """Write the calibrated model file (every other command reads it) with its provenance."""
    mf = cal.forward.model_file(cal.values)
    return write_model_file(path, mf.model, mf.scales, steps=cal.model_file.steps, field_steps=cal.model_file.field_steps,
                            name=(cal.model_file.name or "model") + "_calibrated",
                            description=f"{cal.model_file.description} (calibrated)".strip(),
                            provenance=provenance(cal), bounds={p.key: (p.lo, p.hi) for p in cal.fit.params},
                            header="Calibrated by `gripper-twin calibrate`; see [provenance].", like=cal.model_file.si)


def plot(cal, path, samples: int = 30, seed: int = 0) -> Path:
    """Data (with sigma), fit and a 95 % band (parameter samples of the covariance) per data set."""
    import matplotlib

    matplotlib.use("Agg")
    import matplotlib.pyplot as plt

    from ..io import atomic_write_bytes

    fr, rep = cal.fit, cal.report
    J = fr.jacobian
    _, S, Vt = np.linalg.svd(J, full_matrices=False)
    from .report import RTOL

    keep = S > RTOL * S[0]
    rng = np.random.default_rng(seed)
    x_fit = np.array([p.to_x(cal.values[p.key]) for p in fr.params])
    draws = []
    for _ in range(samples):
        z = rng.standard_normal(keep.sum())
        dx = Vt[keep].T @ (z * math.sqrt(rep.residual_variance) / S[keep])
        draws.append(cal.forward.predict({p.key: p.from_x(xi) for p, xi in zip(fr.params, x_fit + dx)}))
    best = cal.forward.predict(cal.values)
    fig, axes = plt.subplots(1, len(cal.experiments), figsize=(5.5 * len(cal.experiments), 4), squeeze=False)
    for j, (ax, e) in enumerate(zip(axes[0], cal.experiments)):
        d, o = e.data, e.order
        arr = np.array([dr[j] for dr in draws])
        lo, hi = np.percentile(arr, [2.5, 97.5], axis=0)
        ax.fill_between(d.x[o], lo[o], hi[o], alpha=0.3, label="95 % band")
        ax.plot(d.x[o], best[j][o], "-", label="fit")
        ax.errorbar(d.x[o], d.y[o], yerr=fr.sigma[j][o], fmt="o", ms=4, label="data")
        ax.set_xlabel(f"{d.input} ({d.x_unit})")
        ax.set_ylabel(d.response)
        ax.set_title(Path(d.path).name)
        ax.legend()
    txt = "; ".join(f"{c.name} = {c.value:.4g}" for c in rep.combinations) or \
        "; ".join(f"{k} = {cal.values[k]:.4g}" for k in cal.values)
    fig.suptitle(txt, fontsize=8)
    fig.tight_layout()
    import io as _io

    buf = _io.BytesIO()
    fig.savefig(buf, format="png", dpi=110)
    plt.close(fig)
    atomic_write_bytes(Path(path), buf.getvalue())
    return Path(path)
