"""QPPolicy on Saccade-v0 (default settings): success rate and endpoint error over seeded episodes.

    python scripts/qp_policy_success.py [--episodes 100]
"""

import argparse
import time

import gymnasium as gym
import numpy as np

import oculomotor_env  # noqa: F401
from agents import QPPolicy


def main():
    ap = argparse.ArgumentParser()
    ap.add_argument("--episodes", type=int, default=100)
    ap.add_argument("--task", default="Oculomotor/Saccade-v0")
    args = ap.parse_args()
    env = gym.make(args.task)
    policy = QPPolicy(env)
    success, error, amplitude = [], [], []
    t0 = time.perf_counter()
    for seed in range(args.episodes):
        obs, info = env.reset(seed=seed)
        done = False
        while not done:
            action, _ = policy.predict(obs)
            obs, _, term, trunc, info = env.step(action)
            done = term or trunc
        success.append(info["is_success"])
        error.append(info["gaze_error_deg"])
        amplitude.append(info.get("amplitude_deg", 0.0))
    wall = time.perf_counter() - t0
    print(f"{args.task}: {args.episodes} seeded episodes (seeds 0-{args.episodes - 1}), QPPolicy defaults")
    print(f"success rate {np.mean(success):.3f}; endpoint error mean {np.mean(error):.3f} deg, "
          f"median {np.median(error):.3f}, max {np.max(error):.3f}; amplitudes {np.min(amplitude):.1f}-{np.max(amplitude):.1f} deg; "
          f"wall {wall:.0f} s")


if __name__ == "__main__":
    main()
