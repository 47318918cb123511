"""``oculomotor soak``: many steps with random or extreme actions, counting everything that goes wrong.

Counts NaN/inf observations or rewards, divergences (``PlantDivergenceError`` inside the env:
``terminated`` with ``info["diverged"]``), exceptions (by type) and observations outside the
observation space, over ``steps`` env steps, and writes a JSON summary. Action modes:

* ``random``: uniform over the action space;
* ``extreme``: every action a corner of the box, one step in ten with components far outside
  it (+/-10, +/-1e300: the env clips them, as documented);
* ``bang-bang``: one corner held for 1-40 steps, then the opposite corner (antagonists swap).
"""

from __future__ import annotations

import datetime as _dt
import json
import math
import platform
import time
from pathlib import Path

import numpy as np

TASK_IDS = {"fixation": "Oculomotor/Fixation-v0", "saccade": "Oculomotor/Saccade-v0"}
ACTION_MODES = ("random", "extreme", "bang-bang")


class _Actions:
    def __init__(self, mode: str, space, rng: np.random.Generator):
        self.mode, self.low, self.high, self.rng = mode, space.low.astype(float), space.high.astype(float), rng
        self._corner, self._left = None, 0

    def _random_corner(self):
        return np.where(self.rng.random(8) < 0.5, self.low, self.high)

    def __call__(self) -> np.ndarray:
        if self.mode == "random":
            return self.rng.uniform(self.low, self.high)
        if self.mode == "extreme":
            a = self._random_corner()
            if self.rng.random() < 0.1:
                a = a * self.rng.choice([10.0, 1e300])
                a = np.where(a == 0.0, self.rng.choice([-10.0, -1e300]), a)
            return a
        if self._left <= 0:  # bang-bang
            self._corner = self._random_corner() if self._corner is None else self.low + self.high - self._corner
            self._left = int(self.rng.integers(1, 41))
        self._left -= 1
        return self._corner


def soak(steps: int, task: str = "both", actions: str = "random", seed: int = 0, out: str | Path | None = None,
         progress: bool = True, env_kwargs: dict | None = None, write_every_s: float = 60.0) -> dict:
    """Run ``steps`` env steps and return (and with ``out``, write) the summary; with ``out``, a
    partial summary (``"complete": false``) is written every ``write_every_s`` seconds."""
    import gymnasium as gym
    import mujoco

    import oculomotor_env  # noqa: F401  (registers the ids)

    if isinstance(steps, bool) or not isinstance(steps, (int, np.integer)) or steps < 1:
        raise ValueError(f"steps = {steps!r}; need an integer >= 1")
    if task not in (*TASK_IDS, "both"):
        raise ValueError(f"task = {task!r}; allowed: fixation, saccade, both")
    if actions not in ACTION_MODES:
        raise ValueError(f"actions = {actions!r}; allowed: {', '.join(ACTION_MODES)}")
    tasks = list(TASK_IDS) if task == "both" else [task]
    envs = {t: gym.make(TASK_IDS[t], **(env_kwargs or {})) for t in tasks}
    rng = np.random.default_rng(seed)
    counts = {"nan": 0, "divergences": 0, "out_of_space": 0, "exceptions": {}}
    per_task = {t: {"steps": 0, "episodes": 0} for t in tasks}
    bar = None
    if progress:
        try:
            from tqdm import tqdm

            bar = tqdm(total=int(steps), unit="step", smoothing=0.05, desc=f"soak {task} {actions}")
        except ImportError:
            bar = None
    t0 = time.perf_counter()
    done, episode = 0, 0

    def summary_now(complete: bool) -> dict:
        wall = time.perf_counter() - t0
        return {
            "steps": int(done), "steps_requested": int(steps), "complete": complete, "episodes": int(episode),
            "task": task, "actions": actions, "seed": int(seed), "env_kwargs": dict(env_kwargs or {}),
            "per_task": per_task, "nan": counts["nan"], "divergences": counts["divergences"],
            "out_of_space": counts["out_of_space"], "exceptions": counts["exceptions"],
            "first_exceptions": counts.get("first_exceptions", []),
            "ok": counts["nan"] == 0 and counts["divergences"] == 0 and counts["out_of_space"] == 0
            and not counts["exceptions"],
            "wall_s": wall, "steps_per_s": done / wall if wall > 0 else None,
            "mujoco_version": mujoco.__version__, "python_version": platform.python_version(),
            "machine": platform.machine(),
            "created": _dt.datetime.now(_dt.timezone.utc).isoformat(timespec="seconds"),
        }

    def write(summary: dict) -> None:
        if out is None:
            return
        path = Path(out)
        path.parent.mkdir(parents=True, exist_ok=True)
        tmp = path.with_name(path.name + ".tmp")
        tmp.write_text(json.dumps(summary, indent=1) + "\n")
        tmp.replace(path)

    next_write = time.perf_counter() + write_every_s

    def exception(e: BaseException) -> None:
        name = type(e).__name__
        counts["exceptions"][name] = counts["exceptions"].get(name, 0) + 1
        counts.setdefault("first_exceptions", [])
        if len(counts["first_exceptions"]) < 5:
            counts["first_exceptions"].append(f"{name}: {e}")

    try:
        while done < steps:
            t = tasks[episode % len(tasks)]
            env = envs[t]
            try:
                obs, _ = env.reset(seed=seed + episode)
            except Exception as e:  # noqa: BLE001  (counted)
                exception(e)
                episode += 1
                done += 1  # a failed reset counts as a step so that a broken env cannot loop forever
                continue
            episode += 1
            per_task[t]["episodes"] += 1
            policy = _Actions(actions, env.action_space, rng)
            while done < steps:
                try:
                    obs, reward, terminated, truncated, info = env.step(policy())
                except Exception as e:  # noqa: BLE001  (counted)
                    exception(e)
                    done += 1
                    per_task[t]["steps"] += 1
                    break
                done += 1
                per_task[t]["steps"] += 1
                if done % 1000 == 0:
                    if bar is not None:
                        bar.update(1000)
                    if out is not None and time.perf_counter() >= next_write:  # a partial summary survives a kill
                        write(summary_now(complete=False))
                        next_write = time.perf_counter() + write_every_s
                flat = np.asarray(obs, dtype=float)
                if not (np.isfinite(flat).all() and math.isfinite(reward)):
                    counts["nan"] += 1
                if not env.observation_space.contains(obs):
                    counts["out_of_space"] += 1
                if info.get("diverged"):
                    counts["divergences"] += 1
                if terminated or truncated:
                    break
    finally:
        if bar is not None:
            bar.update(done - bar.n)
            bar.close()
        for env in envs.values():
            env.close()
    summary = summary_now(complete=done >= steps)
    write(summary)
    return summary
