"""Train stable-baselines3 agents on the oculomotor environments.

``oculomotor train --task saccade --algo ppo [--timesteps N] [--seed S] [--config FILE]
[--out DIR] [--resume DIR] [--env-kwargs key=value ...] [--n-envs N]``

Output folder layout (everything a later session or ``agents.load_policy`` needs):

* ``meta.json``: env id and kwargs, algorithm, seed, hyperparameters, the command, versions,
  timesteps done, wall time;
* ``checkpoints/ckpt_<steps>.zip`` + ``checkpoints/vecnormalize_<steps>.pkl`` (written to a
  temporary name, then renamed: an interrupted write never corrupts the last good one) and
  ``latest.json`` naming the newest pair;
* ``best/`` and ``final/`` (``model.zip`` + ``vecnormalize.pkl``), ``evaluations.json``,
  ``curve.png`` and TensorBoard logs in ``tb/``.

Ctrl-C or SIGTERM saves a checkpoint before exiting; ``--resume DIR`` continues from
``latest.json`` with the step count intact.
"""

from __future__ import annotations

import ast
import json
import os
import platform
import signal
import sys
import time
from pathlib import Path
from typing import Any

import numpy as np
import yaml

CONFIG_DIR = Path(__file__).resolve().parent / "configs"
TASKS = {"fixation": "Oculomotor/Fixation-v0", "saccade": "Oculomotor/Saccade-v0"}
ALGOS = ("ppo", "sac")


def load_hyperparams(algo: str, env_id: str, config: str | Path | None = None) -> dict:
    """RL Zoo-format hyperparameters for ``env_id`` (a copy, with string fields kept as strings)."""
    path = Path(config) if config else CONFIG_DIR / f"{algo}.yml"
    with open(path) as f:
        table = yaml.safe_load(f)
    if not isinstance(table, dict) or env_id not in table:
        raise ValueError(f"{path} has no hyperparameters for {env_id!r} (keys: {sorted(table or {})})")
    return dict(table[env_id])


def _literal(value: Any) -> Any:
    """RL Zoo stores dicts as strings like "dict(net_arch=[64])"; parse them without eval."""
    if not isinstance(value, str):
        return value
    text = value.strip()
    if text.startswith("dict(") and text.endswith(")"):
        call = ast.parse(text, mode="eval").body
        return {kw.arg: ast.literal_eval(kw.value) if not isinstance(kw.value, ast.Call) else _literal(ast.unparse(kw.value))
                for kw in call.keywords}
    try:
        return ast.literal_eval(text)
    except (ValueError, SyntaxError):
        return value


def split_hyperparams(hp: dict) -> tuple[dict, dict]:
    """(settings for the harness, keyword arguments for the SB3 algorithm)."""
    hp = dict(hp)
    harness = {
        "n_timesteps": int(float(hp.pop("n_timesteps", 1e6))),
        "policy": hp.pop("policy", "MlpPolicy"),
        "n_envs": int(hp.pop("n_envs", 1)),
        "normalize": _literal(hp.pop("normalize", False)),
        "env_kwargs": dict(hp.pop("env_kwargs", {}) or {}),
    }
    if "policy_kwargs" in hp:
        hp["policy_kwargs"] = _literal(hp["policy_kwargs"])
    return harness, {k: _literal(v) for k, v in hp.items()}


def parse_env_kwargs(items: list[str] | None) -> dict:
    out = {}
    for item in items or []:
        if "=" not in item:
            raise ValueError(f"--env-kwargs expects key=value, got {item!r}")
        k, v = item.split("=", 1)
        out[k] = _literal(v)
    return out


def _atomic_json(path: Path, data: dict) -> None:
    tmp = path.with_name(path.name + ".tmp")
    tmp.write_text(json.dumps(data, indent=1, default=str))
    tmp.replace(path)


def save_pair(model, venv, folder: Path, stem_model: str, stem_norm: str) -> tuple[Path, Path]:
    """Save model + VecNormalize atomically (write to a temporary name, then rename)."""
    folder.mkdir(parents=True, exist_ok=True)
    m_path, n_path = folder / f"{stem_model}.zip", folder / f"{stem_norm}.pkl"
    tmp_m, tmp_n = folder / f".{stem_model}.tmp.zip", folder / f".{stem_norm}.tmp.pkl"
    model.save(tmp_m)
    if venv is not None:
        venv.save(tmp_n)
    tmp_m.replace(m_path)
    if venv is not None:
        tmp_n.replace(n_path)
    return m_path, n_path


VEC_MODES = ("auto", "dummy", "subproc", "batched")


def make_envs(env_id: str, env_kwargs: dict, n_envs: int, seed: int, vec: str = "auto"):
    from stable_baselines3.common.env_util import make_vec_env
    from stable_baselines3.common.vec_env import DummyVecEnv, SubprocVecEnv

    if vec == "batched":  # the native batched env: all plants in one process, physics on threads
        import gymnasium as gym
        from stable_baselines3.common.vec_env import VecMonitor

        from oculomotor_env.envs.vector import SB3VecEnv

        venv = SB3VecEnv(gym.make_vec(env_id, num_envs=n_envs, vectorization_mode="vector_entry_point", **env_kwargs))
        venv.seed(seed)
        return VecMonitor(venv)
    if vec not in VEC_MODES:
        raise ValueError(f"vec = {vec!r}; allowed: {list(VEC_MODES)}")
    cls = SubprocVecEnv if (vec == "subproc" or (vec == "auto" and n_envs > 1)) else DummyVecEnv
    # "module:id": worker processes import the package and so register the ids
    return make_vec_env(f"oculomotor_env:{env_id}", n_envs=n_envs, seed=seed, env_kwargs=env_kwargs, vec_env_cls=cls)


def train(
    task: str | None = None,
    algo: str = "ppo",
    timesteps: int | None = None,
    seed: int = 0,
    config: str | None = None,
    out: str | Path | None = None,
    resume: str | Path | None = None,
    env_kwargs_override: dict | None = None,
    n_envs: int | None = None,
    eval_freq: int = 20_000,
    eval_episodes: int = 20,
    checkpoint_freq: int = 50_000,
    progress: bool = True,
    command: str | None = None,
    vec: str | None = None,
) -> Path:
    import torch
    from stable_baselines3 import PPO, SAC
    from stable_baselines3.common.vec_env import VecNormalize

    from training.callbacks import AtomicCheckpoint, PhysiologicalEval, Progress

    # small MLPs: one intra-op thread is fastest and leaves the other cores to the simulators
    torch.set_num_threads(int(os.environ.get("OCULOMOTOR_TORCH_THREADS", "1")))

    classes = {"ppo": PPO, "sac": SAC}
    t_start = time.time()
    if resume is not None:
        out = Path(resume)
        meta = json.loads((out / "meta.json").read_text())
        algo, env_id, seed = meta["algo"], meta["env_id"], meta["seed"]
        harness, algo_kwargs = meta["harness"], meta["algo_kwargs"]
        latest = json.loads((out / "latest.json").read_text())
        total = int(timesteps) if timesteps is not None else int(meta["total_timesteps"])
        meta["total_timesteps"] = total
        meta["finished"] = False  # until this continuation completes
        meta.setdefault("resumed", []).append({"from_timesteps": latest["timesteps"], "command": command or " ".join(sys.argv)})
    else:
        if task not in TASKS:
            raise ValueError(f"task = {task!r}; allowed: {sorted(TASKS)}")
        if algo not in ALGOS:
            raise ValueError(f"algo = {algo!r}; allowed: {list(ALGOS)}")
        env_id = TASKS[task]
        harness, algo_kwargs = split_hyperparams(load_hyperparams(algo, env_id, config))
        harness["env_kwargs"].update(env_kwargs_override or {})
        if n_envs is not None:
            harness["n_envs"] = int(n_envs)
        total = int(timesteps) if timesteps is not None else harness["n_timesteps"]
        out = Path(out or f"runs/{task}_{algo}_seed{seed}")
        out.mkdir(parents=True, exist_ok=True)
        meta = {
            "algo": algo, "env_id": env_id, "task": task, "seed": seed, "harness": harness, "algo_kwargs": algo_kwargs,
            "env_kwargs": harness["env_kwargs"], "total_timesteps": total, "timesteps_done": 0, "wall_s": 0.0,
            "command": command or " ".join(sys.argv), "config": str(config or CONFIG_DIR / f"{algo}.yml"),
            "versions": _versions(),
        }
        _atomic_json(out / "meta.json", meta)
        latest = None
    if total <= 0:
        raise ValueError(f"timesteps must be positive, got {total}")

    if vec is not None and resume is None:
        harness["vec"] = vec
    venv = make_envs(env_id, harness["env_kwargs"], harness["n_envs"], seed, harness.get("vec", "auto"))
    norm = harness["normalize"]
    if latest is not None:
        venv = VecNormalize.load(str(out / latest["vecnormalize"]), venv) if latest.get("vecnormalize") else venv
        model = classes[algo].load(str(out / latest["model"]), env=venv, tensorboard_log=str(out / "tb"))
        done_before = model.num_timesteps
    else:
        if norm:
            venv = VecNormalize(venv, **(norm if isinstance(norm, dict) else {}))
        model = classes[algo](harness["policy"], venv, seed=seed, verbose=0, tensorboard_log=str(out / "tb"), **algo_kwargs)
        done_before = 0
    remaining = total - done_before
    if remaining <= 0:
        print(f"{out}: already trained {done_before} of {total} steps")
        return out

    checkpoint = AtomicCheckpoint(out, checkpoint_freq, meta)
    evaluator = PhysiologicalEval(out, env_id, harness["env_kwargs"], eval_freq, eval_episodes, seed=10_000 + seed)
    callbacks = [checkpoint, evaluator]
    if progress:
        callbacks.append(Progress(total, done_before, evaluator))

    def on_term(signum, frame):
        raise KeyboardInterrupt

    previous = signal.signal(signal.SIGTERM, on_term)
    interrupted = completed = False
    try:
        model.learn(total_timesteps=remaining, callback=callbacks, reset_num_timesteps=latest is None,
                    tb_log_name="run", progress_bar=False)
        completed = True
    except KeyboardInterrupt:
        interrupted = True
    finally:
        signal.signal(signal.SIGTERM, previous)
        checkpoint.save_now(model)
        meta["wall_s"] = meta.get("wall_s", 0.0) + time.time() - t_start
        meta["timesteps_done"] = int(model.num_timesteps)
        if completed:
            save_pair(model, model.get_vec_normalize_env(), out / "final", "model", "vecnormalize")
            meta["finished"] = True
        _atomic_json(out / "meta.json", meta)
        evaluator.plot()
        venv.close()
    if interrupted:
        print(f"\ninterrupted at {model.num_timesteps} steps; checkpoint saved. Resume: oculomotor train --resume {out}")
        raise SystemExit(130)
    return out


def _versions() -> dict:
    import gymnasium
    import mujoco
    import stable_baselines3
    import torch

    return {"python": platform.python_version(), "mujoco": mujoco.__version__, "gymnasium": gymnasium.__version__,
            "stable_baselines3": stable_baselines3.__version__, "torch": torch.__version__, "numpy": np.__version__,
            "machine": platform.machine(), "cpu_count": os.cpu_count()}
