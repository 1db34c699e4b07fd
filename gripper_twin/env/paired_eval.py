"""Paired held-out evaluation of several policies on the same seeds, in chunks that survive an interruption.

``python -m gripper_twin.env.paired_eval --out DIR [--episodes 1000] [--sim-to-real]`` runs, per chunk of
``--chunk`` seeds from 10⁶, the oracle (with its three-class labels, :func:`gripper_twin.env.oracle.label_episode`),
the shipped grip controller (``shipped``, :mod:`.grip_control`), the CEM policy (``trained``), the scripted controller and the slip controller (``slip``) on the same seeds, writing one JSON per policy and
chunk (:meth:`EvalResult.per_episode`). :func:`combine` reads the chunks complete for every policy and reports
each policy's success ± binomial SE, its success on the planner-feasible episodes, its ratio to the oracle's
success (± the paired delta-method SE), and its paired difference to the oracle (:func:`gripper_twin.env.compare.paired_difference`), as the README's table.
"""
from __future__ import annotations

import argparse
import json
from pathlib import Path

import numpy as np

from ..io import atomic_write_text
from .compare import paired_difference

POLICIES = ("oracle", "shipped", "trained", "scripted", "slip")


def run_chunks(out, episodes: int = 1000, chunk: int = 100, sim_to_real: bool = False, seed: int = 1_000_000,
               policies=POLICIES) -> None:
    """Evaluate ``policies`` chunk by chunk (skipping chunks already written)."""
    from .baselines import evaluate, load_policy
    from .grasp import SIM_TO_REAL

    out = Path(out)
    out.mkdir(parents=True, exist_ok=True)
    kw = dict(randomization=SIM_TO_REAL) if sim_to_real else None
    for s0 in range(seed, seed + episodes, chunk):
        n = min(chunk, seed + episodes - s0)
        for name in policies:
            f = out / f"{name}_{s0}.json"
            if f.exists():
                continue
            res = evaluate(load_policy(name), episodes=n, seed=s0, env_kwargs=kw,
                           label="planner" if name == "oracle" else "coulomb")
            extra = {"reach_checked": True, "witness_checked": True} if name == "oracle" else {}
            atomic_write_text(f, json.dumps({**res.per_episode(), "wall_s": res.wall_s, "sim_to_real": sim_to_real,
                                             **extra}))


def relabel_witness(out, witnesses=("shipped", "scripted")) -> int:
    """Oracle chunks written before the planner's closed-loop witnesses (:class:`~.oracle.OracleController`
    ``witnesses``): their undecided episodes on which one of those policies succeeded in its own chunk become
    feasible, and the oracle's success there True. The same as a fresh run: the planner runs the witnesses from
    the reset state, where each sees the observation the evaluation's reset returned, so its run is the
    evaluated episode, and the oracle executes the first successful one. Needs the policies' chunks; returns
    the number of relabelled episodes."""
    out, n = Path(out), 0
    for f in sorted(out.glob("oracle_*.json")):
        d = json.loads(f.read_text())
        if d.get("witness_checked"):
            continue
        s0 = f.stem.split("_")[-1]
        wf = [out / f"{w}_{s0}.json" for w in witnesses]
        if not all(x.exists() for x in wf):
            continue
        ws = [json.loads(x.read_text()) for x in wf]
        for i, (s, lab) in enumerate(zip(d["seed"], d["label"])):
            if lab == "undecided" and any(w["seed"][i] == s and w["success"][i] for w in ws):
                d["label"][i], d["success"][i] = "feasible", True
                n += 1
        d["witness_checked"] = True
        atomic_write_text(f, json.dumps(d))
    return n


def relabel_reach(out, sim_to_real: bool = False) -> int:
    """Oracle chunks written before the reach condition (:func:`gripper_twin.env.oracle.reach_ok`) existed: its
    one rollout on their undecided episodes, relabelled infeasible where it fails. The result equals a fresh run
    (the condition is checked only where the planner found nothing, and an episode out of reach has no
    witness). Returns the number of relabelled episodes."""
    import gymnasium as gym

    from . import register_envs
    from .grasp import SIM_TO_REAL
    from .oracle import reach_ok

    register_envs()
    env = gym.make("GripperTwin/Grasp-v0", randomize=True, **(dict(randomization=SIM_TO_REAL) if sim_to_real else {}))
    n = 0
    for f in sorted(Path(out).glob("oracle_*.json")):
        d = json.loads(f.read_text())
        if d.get("reach_checked"):
            continue
        for i, (s, lab) in enumerate(zip(d["seed"], d["label"])):
            if lab == "undecided":
                env.reset(seed=s)
                if not reach_ok(env):
                    d["label"][i] = "infeasible"
                    n += 1
        d["reach_checked"] = True
        atomic_write_text(f, json.dumps(d))
    env.close()
    return n


def combine(out, policies=POLICIES, from_seed: int = 0) -> dict:
    """The table from the chunks present for every policy (module doc), those starting at ``from_seed`` or later."""
    out = Path(out)
    starts = sorted({int(p.stem.split("_")[-1]) for p in out.glob("oracle_*.json")})
    starts = [s for s in starts if s >= from_seed]
    starts = [s for s in starts if all((out / f"{n}_{s}.json").exists() for n in policies)]
    per = {n: {"seed": [], "success": [], "label": []} for n in policies}
    for s in starts:
        for n in policies:
            d = json.loads((out / f"{n}_{s}.json").read_text())
            for k in ("seed", "success"):
                per[n][k] += d[k]
            if n == "oracle":
                per[n]["label"] += d["label"]
    if not starts:
        return {"episodes": 0}
    lab = np.array(per["oracle"]["label"])
    feas = lab == "feasible"
    # a quantity without data (no feasible episode, an oracle without successes) is None (JSON null), not NaN
    se = lambda p, n: float(np.sqrt(p * (1 - p) / n)) if n and p is not None else None  # noqa: E731
    N = lab.size
    res = {"episodes": N, "first_seed": starts[0], "labels": {}}
    for c in ("feasible", "infeasible", "undecided"):
        p = float(np.mean(lab == c))
        res["labels"][c] = {"count": int(np.sum(lab == c)), "fraction": p, "se": se(p, N)}
    o = np.array(per["oracle"]["success"], bool)
    for n in policies:
        assert per[n]["seed"] == per["oracle"]["seed"], "chunks of different seeds"
        a = np.array(per[n]["success"], bool)
        p, pf = float(a.mean()), float(a[feas].mean()) if feas.any() else None
        d = paired_difference(a, o)
        po = float(o.mean())
        ratio = p / po if po > 0 else None
        # delta method, paired: R − R̂ ≈ mean(a_i − R̂ o_i) / p_o, so SE(R̂) = std(a_i − R̂ o_i) / (√N p_o)
        ratio_se = float(np.std(a - ratio * o) / (np.sqrt(N) * po)) if po > 0 else None
        res[n] = {"success": p, "se": se(p, N), "success_feasible": pf, "se_feasible": se(pf, int(feas.sum())),
                  "ratio_to_oracle": ratio, "ratio_se": ratio_se,
                  "paired_minus_oracle": d.difference, "paired_se": d.standard_error}
    return res


def main(argv=None) -> int:
    ap = argparse.ArgumentParser(prog="python -m gripper_twin.env.paired_eval", description=__doc__.splitlines()[0])
    ap.add_argument("--out", required=True)
    ap.add_argument("--episodes", type=int, default=1000)
    ap.add_argument("--chunk", type=int, default=100)
    ap.add_argument("--sim-to-real", action="store_true")
    ap.add_argument("--seed", type=int, default=1_000_000,
                    help="first seed (default 10⁶: the held-out seeds; training seeds are < 10⁶)")
    ap.add_argument("--combine-only", action="store_true")
    ap.add_argument("--relabel-witness", action="store_true",
                    help="apply the closed-loop witnesses to oracle chunks written before them (needs the "
                         "shipped and scripted chunks)")
    ap.add_argument("--relabel-reach", action="store_true",
                    help="apply the reach condition to oracle chunks written before it (their undecided episodes)")
    ap.add_argument("--from-seed", type=int, default=0, help="combine only the chunks from this seed on")
    ap.add_argument("--policies", default=",".join(POLICIES), help="comma-separated, oracle among them (default: all of them)")
    a = ap.parse_args(argv)
    pol = tuple(p.strip() for p in a.policies.split(","))
    bad = [p for p in pol if p not in POLICIES]
    if bad or "oracle" not in pol:
        ap.error(f"--policies {a.policies!r}: allowed: a subset of {', '.join(POLICIES)} that includes oracle")
    if a.seed < 0 or a.episodes < 1 or a.chunk < 1:
        ap.error(f"--seed {a.seed}, --episodes {a.episodes}, --chunk {a.chunk}: allowed: seed >= 0, episodes and "
                 "chunk >= 1")
    if a.relabel_reach:
        print(f"relabelled {relabel_reach(a.out, a.sim_to_real)} undecided episodes infeasible (out of reach)")
    if a.relabel_witness:
        print(f"relabelled {relabel_witness(a.out)} undecided episodes feasible (a controller's run is a witness)")
    if not a.combine_only:
        run_chunks(a.out, a.episodes, a.chunk, a.sim_to_real, seed=a.seed, policies=pol)
    print(json.dumps(combine(a.out, pol, a.from_seed), indent=1))
    return 0


if __name__ == "__main__":
    raise SystemExit(main())
