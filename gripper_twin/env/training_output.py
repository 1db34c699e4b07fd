"""What training writes: the log (``train_log.json``) and the learning curve (PNG)."""
from __future__ import annotations

import json
from pathlib import Path

from ..io import save_figure


def write_train_log(out: Path, logd: dict) -> None:
    """``out/train_log.json``: the training log without the policy object."""
    from ..io import atomic_write_text

    out.mkdir(parents=True, exist_ok=True)
    atomic_write_text(out / "train_log.json", json.dumps({k: v for k, v in logd.items() if k != "policy"}, indent=2))


def plot_curve(hist, path, title: str, reference: dict | None = None) -> Path:
    """Return vs env steps (the policy's mean, and the CEM elite/population means when present)."""
    import matplotlib

    matplotlib.use("Agg", force=False)
    import matplotlib.pyplot as plt

    x = [h["env_steps"] for h in hist]
    fig, ax = plt.subplots(figsize=(6.4, 4.0), dpi=120)
    for key, label in (("policy_mean_return", "policy (mean)"), ("elite_mean_return", "elite mean"),
                       ("population_mean_return", "population mean")):
        if hist and key in hist[0]:
            ax.plot(x, [h[key] for h in hist], label=label)
    for name, value in (reference or {}).items():
        ax.axhline(value, ls="--", lw=0.8, color="gray")
        ax.text(x[0] if x else 0, value, f" {name}", va="bottom", fontsize=8, color="gray")
    ax.set_xlabel("env steps")
    ax.set_ylabel("episode return")
    ax.set_title(title, fontsize=10)
    ax.grid(alpha=0.3)
    ax.legend(fontsize=8)
    return save_figure(fig, path)
