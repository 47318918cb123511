"""Why learned agents co-contract: ``oculomotor effort-diagnosis CONFIG --out DIR``.

A designed sweep's agents (its committed trial store) and the paper's QP are scored on the agents'
own reward, term by term, on the study's evaluation episodes, cell by cell:

* where the QP's return is **higher** than an agent's, the agent is short of the optimum of its own
  objective (a learning problem); where it is **lower**, the reward itself prefers what the agent does
  (an objective problem);
* the effort and OL - GL of every trial against env steps, from its in-training evaluations;
* the effort an untrained policy commands: a Gaussian policy of mean ``mu`` and log-std ``log_std``
  through the env's action mapping (``"symmetric"``: innervation = clip((x + 1) / 2, 0, 1); the
  evaluation is deterministic, so its effort is that of the mean), next to the QP's.

The agents ran on the plant they were trained on: ``params`` names its parameter file (the OL/GL
study v2 ran on the 0.3 plant, ``oculomotor_env/params/plant_v0_3_0.toml``). Writes ``report.md``,
``effort.json`` and ``learning_curves.png``.
"""

from __future__ import annotations

import json
import math
import sys
import time
from pathlib import Path

import numpy as np
from scipy import stats

from oculomotor_env.envs.base import REWARD_TERMS

__all__ = ["episode_returns", "untrained_effort", "learning_curves", "run"]


def episode_returns(policy: str, episodes: int, seed: int, task: str | None = None, env_kwargs: dict | None = None,
                    controller_kwargs: dict | None = None) -> dict:
    """Mean return and mean of each reward term over ``episodes`` seeded episodes (reset seeds
    ``seed + i``), with the effort (sum of squared innervation), endpoint error and success."""
    from oculomotor_env.analysis.evaluate import episode_metrics, make_policy, run_trajectory

    pol, env, task, _, kwargs, _ = make_policy(policy, task, seed, env_kwargs=env_kwargs,
                                               controller_kwargs=controller_kwargs, trust=True)
    rows = []
    try:
        for i in range(episodes):
            traj = run_trajectory(env, pol, seed + i)
            row, _ = episode_metrics(traj, task)
            rows.append(row)
    finally:
        env.close()
    returns = np.array([r["return"] for r in rows])
    out = {"episodes": episodes, "seed": seed, "return": float(returns.mean()), "returns": returns.tolist(),
           "terms": {k: float(np.mean([r["reward_terms"][k] for r in rows])) for k in REWARD_TERMS},
           "effort": float(np.mean([r["effort"] for r in rows])),
           "endpoint_error_deg": float(np.mean([r["endpoint_error_deg"] for r in rows])),
           "success_rate": float(np.mean([r["success"] for r in rows]))}
    return out


def untrained_effort(mu: float = 0.0, log_std: float = -1.0, steps: int = 80, n_strands: int = 8,
                     mode: str = "symmetric") -> dict:
    """The effort (sum over strands and steps of innervation^2) a policy commands whose every output is
    Gaussian with mean ``mu`` and log-std ``log_std`` (exact, by quadrature of the clipped mapping):
    deterministic (the mean only, as evaluations run) and stochastic (as it explores in training)."""
    from scipy import integrate

    sd = math.exp(log_std)

    def inn(x):
        a = (x + 1.0) / 2.0 if mode == "symmetric" else x
        return min(max(a, 0.0), 1.0)

    pdf = stats.norm(mu, sd).pdf
    second = integrate.quad(lambda x: inn(x) ** 2 * pdf(x), mu - 10 * sd, mu + 10 * sd, limit=200)[0]
    return {"mode": mode, "mu": mu, "log_std": log_std, "std": sd,
            "deterministic": steps * n_strands * inn(mu) ** 2, "stochastic": steps * n_strands * second}


def learning_curves(store: Path) -> dict:
    """Per trial of a sweep store: env steps, effort and OL - GL in fixation (LR, MR) of its
    in-training evaluations (``evaluations.json``)."""
    out = {}
    for trial in sorted(p for p in Path(store).iterdir() if (p / "evaluations.json").is_file()):
        ev = json.loads((trial / "evaluations.json").read_text())
        out[trial.name] = {"timesteps": [e["timesteps"] for e in ev], "effort": [e.get("effort") for e in ev],
                           "omg_LR": [((e.get("ol_minus_gl_fixation") or {}).get("LR")) for e in ev],
                           "omg_MR": [((e.get("ol_minus_gl_fixation") or {}).get("MR")) for e in ev],
                           "success_rate": [e.get("success_rate") for e in ev]}
    return out


def _cell_of(trial: str, cells) -> str:
    return next(c for c in sorted(cells, key=len, reverse=True) if trial.startswith(c + "_seed"))


def run(config: str | Path, out_dir: str | Path, params: str | Path | None = None, episodes: int | None = None,
        seed: int | None = None, progress: bool = True) -> dict:
    """Score every committed trial of the sweep ``config`` and the QP (constrained, unconstrained) on
    each cell's env, with the plant ``params``; the learning curves; the untrained policy's effort."""
    from training.sweep import load_config, resolve_trial

    t0 = time.perf_counter()
    spec = load_config(config)
    ev = spec.get("evaluation") or {}
    episodes = int(episodes or ev.get("episodes", 50))
    seed = int(seed if seed is not None else ev.get("seed", 100000))
    store = Path(spec["store"])
    out = Path(out_dir)
    out.mkdir(parents=True, exist_ok=True)
    plant = {"params": str(params)} if params else {}
    cells = {}
    for name in spec["cells"]:
        cell = resolve_trial(spec, {"cell": name, "seed": 0})
        env_kwargs = {**cell["env_kwargs"], **plant}
        row = {"env_kwargs": env_kwargs, "qp": {}, "agents": {}}
        for label, ckw in (("qp", None), ("qp-unconstrained", {"differential_constraint": False})):
            if progress:
                print(f"effort-diagnosis: {label} on {name}", file=sys.stderr, flush=True)
            row["qp"][label] = episode_returns("qp", episodes, seed, task=cell["task"], env_kwargs=env_kwargs,
                                               controller_kwargs=ckw)
        cells[name] = row
    trials = sorted(p for p in store.iterdir() if (p / "model.zip").is_file())
    for t in trials:
        name = _cell_of(t.name, spec["cells"])
        if progress:
            print(f"effort-diagnosis: {t.name}", file=sys.stderr, flush=True)
        cells[name]["agents"][t.name] = episode_returns(str(t), episodes, seed, env_kwargs=plant or None)
    for name, row in cells.items():
        ag = row["agents"]
        if ag:
            r = np.array([a["return"] for a in ag.values()])
            for label, q in row["qp"].items():
                row[f"{label}_minus_agents"] = {"mean": float(q["return"] - r.mean()),
                                                "agents_below_qp": int(np.sum(r < q["return"])), "agents": len(r)}
    meta = json.loads((trials[0] / "meta.json").read_text()) if trials else {}
    pk = (meta.get("algo_kwargs") or {}).get("policy_kwargs") or {}
    steps = {"saccade": 80, "fixation": 100}
    untrained = {
        "log_std_init": pk.get("log_std_init"),
        "symmetric_mean_0": untrained_effort(0.0, float(pk.get("log_std_init", -1.0)), steps=steps["saccade"]),
        "by_log_std": [untrained_effort(0.0, s, steps=steps["saccade"]) for s in (-3.0, -2.0, -1.0, -0.5, 0.0)],
    }
    result = {"config": str(config), "params": str(params) if params else None, "episodes": episodes, "seed": seed,
              "cells": cells, "learning_curves": learning_curves(store), "untrained": untrained,
              "wall_s": time.perf_counter() - t0}
    tmp = out / "effort.json.tmp"
    tmp.write_text(json.dumps(result, indent=1))
    tmp.replace(out / "effort.json")
    result["figure"] = _figure(result, out)
    result["report"] = str(write_report(result, out))
    return result


def _figure(result: dict, out: Path) -> str:
    import matplotlib

    matplotlib.use("Agg")
    import matplotlib.pyplot as plt

    from oculomotor_env.analysis.figures import save_figure

    fig, axes = plt.subplots(1, 3, figsize=(14, 4))
    qp = {name: row["qp"]["qp"]["effort"] for name, row in result["cells"].items()}
    for name, c in result["learning_curves"].items():
        x = np.asarray(c["timesteps"], float) / 1e3
        for ax, key in zip(axes, ("effort", "omg_LR", "omg_MR")):
            y = np.asarray([np.nan if v is None else v for v in c[key]], float)
            ax.plot(x, y, lw=0.7, alpha=0.6)
    for v in set(round(x, 1) for x in qp.values()):
        axes[0].axhline(v, color="k", ls="--", lw=1)
    axes[0].axhline(result["untrained"]["symmetric_mean_0"]["deterministic"], color="r", ls=":", lw=1.5)
    axes[0].set(title="effort per episode (dashed: the QP; dotted: zero-mean policy)", xlabel="env steps (thousands)")
    axes[1].set(title="OL - GL in fixation, LR", xlabel="env steps (thousands)")
    axes[2].set(title="OL - GL in fixation, MR", xlabel="env steps (thousands)")
    for ax in axes[1:]:
        ax.axhline(0.05, color="k", ls="--", lw=1)
        ax.axhline(0.0, color="0.6", lw=0.8)
    fig.tight_layout()
    return save_figure(fig, out / "learning_curves.png")


def write_report(result: dict, out: Path) -> Path:
    L = ["# The learned agents and the QP on the agents' own reward", "",
         f"`oculomotor effort-diagnosis {result['config']}` on the plant `{result['params'] or 'packaged default'}`, "
         f"{result['episodes']} evaluation episodes (seeds {result['seed']}-{result['seed'] + result['episodes'] - 1}), "
         "deterministic policies, the agents' own reward (every term as in `info`).", "",
         "## The QP on the agents' reward", "",
         "| cell | policy | return | " + " | ".join(t.removeprefix("reward_") for t in REWARD_TERMS)
         + " | effort | endpoint (deg) | success |", "|---|---|---|" + "---|" * len(REWARD_TERMS) + "---|---|---|"]
    for name, row in result["cells"].items():
        entries = list(row["qp"].items())
        ag = list(row["agents"].values())
        if ag:
            mean = {"return": float(np.mean([a["return"] for a in ag])),
                    "terms": {k: float(np.mean([a["terms"][k] for a in ag])) for k in REWARD_TERMS},
                    "effort": float(np.mean([a["effort"] for a in ag])),
                    "endpoint_error_deg": float(np.mean([a["endpoint_error_deg"] for a in ag])),
                    "success_rate": float(np.mean([a["success_rate"] for a in ag]))}
            entries.append((f"agents (mean of {len(ag)})", mean))
        for label, r in entries:
            L.append(f"| {name} | {label} | {r['return']:.1f} | " + " | ".join(f"{r['terms'][k]:.1f}" for k in REWARD_TERMS)
                     + f" | {r['effort']:.1f} | {r['endpoint_error_deg']:.3f} | {r['success_rate']:.2f} |")
    L += ["", "QP return minus the agents' (mean), and how many agents return less than the QP "
          "(a positive difference: the agents are short of their own optimum, a learning problem):", "",
          "| cell | QP - agents | agents below the QP | QP unconstrained - agents | agents below it |", "|---|---|---|---|---|"]
    for name, row in result["cells"].items():
        a, b = row.get("qp_minus_agents"), row.get("qp-unconstrained_minus_agents")
        if a:
            L.append(f"| {name} | {a['mean']:+.1f} | {a['agents_below_qp']} of {a['agents']} | {b['mean']:+.1f} | "
                     f"{b['agents_below_qp']} of {b['agents']} |")
    u = result["untrained"]
    L += ["", "## What a zero-mean policy commands", "",
          f"The trials' policies start with log-std {u['log_std_init']} under `action_mode=\"symmetric\"` "
          "(innervation = clip((x + 1) / 2, 0, 1)): a zero output commands 0.5 in every strand. Effort of an 80-step "
          "saccade episode, 8 strands:", "", "| log-std | deterministic (the mean) | stochastic (exploring) |", "|---|---|---|"]
    for r in u["by_log_std"]:
        L.append(f"| {r['log_std']:g} | {r['deterministic']:.1f} | {r['stochastic']:.1f} |")
    L += ["", "## Effort and OL - GL against env steps", "", "![learning curves](learning_curves.png)", "",
          f"Wall time {result['wall_s']:.0f} s.", ""]
    path = out / "report.md"
    path.write_text("\n".join(L))
    return path
