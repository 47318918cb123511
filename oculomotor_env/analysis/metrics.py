"""Episode metrics shared by evaluation and training callbacks (user units)."""

from __future__ import annotations

from typing import Callable

import numpy as np

from oculomotor_env.model import STRANDS

_LR_GL, _LR_OL, _MR_GL, _MR_OL = (STRANDS.index(n) for n in ("LR_GL", "LR_OL", "MR_GL", "MR_OL"))


def run_episode(env, act: Callable, seed: int, still_speed: float = 20.0) -> dict:
    """One episode with ``act(obs) -> action``; per-episode metrics."""
    obs, info = env.reset(seed=seed)
    done = False
    speed, inn = [], []
    while not done:
        obs, _, term, trunc, info = env.step(act(obs))
        done = term or trunc
        speed.append(info["eye_speed_deg_s"])
        inn.append(info["innervation"])
    speed, inn = np.asarray(speed), np.asarray(inn)
    still = speed < still_speed
    ol_gl = {m: float(np.mean(inn[still, ol] - inn[still, gl])) if still.any() else float("nan")
             for m, gl, ol in (("LR", _LR_GL, _LR_OL), ("MR", _MR_GL, _MR_OL))}
    return {
        "endpoint_error_deg": float(info["gaze_error_deg"]),
        "success": bool(info.get("is_success", False)),
        "peak_velocity_deg_s": float(np.nanmax(speed)),
        "effort": float(np.sum(inn * inn)),
        "ol_minus_gl_fixation": ol_gl,
        "diverged": bool(info.get("diverged", False)),
        "amplitude_deg": float(info.get("amplitude_deg", 0.0)),
    }


def _nanmean(values) -> float:
    v = np.asarray(values, dtype=float)
    v = v[np.isfinite(v)]
    return float(v.mean()) if v.size else float("nan")


def summarize(episodes: list[dict]) -> dict:
    def mean(key):
        return float(np.mean([e[key] for e in episodes]))

    return {
        "episodes": len(episodes),
        "endpoint_error_deg": mean("endpoint_error_deg"),
        "success_rate": mean("success"),
        "peak_velocity_deg_s": mean("peak_velocity_deg_s"),
        "effort": mean("effort"),
        "ol_minus_gl_fixation": {m: _nanmean([e["ol_minus_gl_fixation"][m] for e in episodes]) for m in ("LR", "MR")},
        "diverged": int(sum(e["diverged"] for e in episodes)),
    }
