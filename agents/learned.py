"""Load a trained agent as a policy with the same ``predict`` signature as :class:`QPPolicy`."""

from __future__ import annotations

import json
import pickle
from pathlib import Path

import numpy as np


class LearnedPolicy:
    """A stable-baselines3 model plus its normalisation statistics, env id and env kwargs.

    ``predict`` takes the *raw* observations of ``gym.make(policy.env_id, **policy.env_kwargs)``
    and normalises them with the saved VecNormalize statistics itself.
    """

    def __init__(self, model, obs_rms=None, clip_obs: float = 10.0, epsilon: float = 1e-8, env_id: str = "",
                 env_kwargs: dict | None = None, meta: dict | None = None):
        self.model, self.obs_rms, self.clip_obs, self.epsilon = model, obs_rms, clip_obs, epsilon
        self.env_id, self.env_kwargs, self.meta = env_id, dict(env_kwargs or {}), dict(meta or {})

    def normalize(self, obs: np.ndarray) -> np.ndarray:
        if self.obs_rms is None:
            return obs
        return np.clip((obs - self.obs_rms.mean) / np.sqrt(self.obs_rms.var + self.epsilon), -self.clip_obs, self.clip_obs)

    def predict(self, observation, state=None, episode_start=None, deterministic: bool = True):
        obs = np.asarray(observation, dtype=np.float32)
        single = obs.ndim == 1
        batch = self.normalize(obs[None] if single else obs).astype(np.float32)
        action, state = self.model.predict(batch, state=state, episode_start=episode_start, deterministic=deterministic)
        return (action[0] if single else action), state


def _resolve(path: Path) -> tuple[Path, Path | None, Path]:
    """(model.zip, vecnormalize.pkl or None, run folder with meta.json)."""
    if path.is_dir():
        run = path
        for sub in ("final", "best"):
            if (path / sub / "model.zip").exists():
                return path / sub / "model.zip", _maybe(path / sub / "vecnormalize.pkl"), run
        if (path / "model.zip").exists():  # a pretrained agent folder
            return path / "model.zip", _maybe(path / "vecnormalize.pkl"), run
        latest = path / "latest.json"
        if latest.exists():
            info = json.loads(latest.read_text())
            return path / info["model"], _maybe(path / info["vecnormalize"]) if info.get("vecnormalize") else None, run
        raise FileNotFoundError(f"{path}: no final/, best/, model.zip or latest.json")
    if path.suffix == ".zip" and path.exists():
        folder = path.parent
        run = folder if (folder / "meta.json").exists() else folder.parent
        norm = folder / "vecnormalize.pkl"
        if path.stem.startswith("ckpt_"):
            norm = folder / f"vecnormalize_{path.stem.split('_')[1]}.pkl"
        return path, _maybe(norm), run
    raise FileNotFoundError(f"{path}: not a trained agent (a run folder or a model .zip)")


def _maybe(p: Path) -> Path | None:
    return p if p.exists() else None


def load_policy(path: str | Path) -> LearnedPolicy:
    """Load a trained agent (run folder, pretrained folder, or model .zip) as a policy."""
    from stable_baselines3 import PPO, SAC

    model_path, norm_path, run = _resolve(Path(path))
    meta_path = run / "meta.json"
    if not meta_path.exists():
        raise FileNotFoundError(f"{meta_path} is missing: it carries the env id and kwargs of the agent")
    meta = json.loads(meta_path.read_text())
    cls = {"ppo": PPO, "sac": SAC}[meta["algo"]]
    model = cls.load(str(model_path), device="cpu")
    obs_rms, clip_obs, eps = None, 10.0, 1e-8
    if norm_path is not None:
        with open(norm_path, "rb") as f:
            vn = pickle.load(f)
        if getattr(vn, "norm_obs", True):
            obs_rms = vn.obs_rms
        clip_obs, eps = vn.clip_obs, vn.epsilon
    return LearnedPolicy(model, obs_rms, clip_obs, eps, meta["env_id"], meta.get("env_kwargs", {}), meta)
