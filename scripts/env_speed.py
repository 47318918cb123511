"""Env steps per second with random actions next to the raw physics rate of the same simulated time.

    python scripts/env_speed.py
"""

import time

import gymnasium as gym
import mujoco
import numpy as np

import oculomotor_env  # noqa: F401


def median_rate(fn, repeats=5):
    rates = []
    for _ in range(repeats):
        t = time.perf_counter()
        n = fn()
        rates.append(n / (time.perf_counter() - t))
    return float(np.median(rates))


def main():
    for env_id in ("Oculomotor/Saccade-v0", "Oculomotor/Fixation-v0"):
        env = gym.make(env_id)
        env.reset(seed=0)
        rng = np.random.default_rng(0)
        actions = rng.uniform(0, 1, (2000, 8)).astype(np.float32)

        def run_env():
            for a in actions:
                _, _, term, trunc, _ = env.step(a)
                if term or trunc:
                    env.reset()
            return len(actions)

        plant = env.unwrapped.plant
        m, d = plant.model, mujoco.MjData(plant.model)
        n_sub = env.unwrapped.n_substeps

        def run_physics():
            for a in actions:
                d.ctrl[:8] = a
                for _ in range(n_sub):
                    mujoco.mj_step(m, d)
            return len(actions)

        env_rate = median_rate(run_env)
        phys_rate = median_rate(run_physics)
        print(f"{env_id}: {env_rate:.0f} env steps/s (random actions, 5 ms each); raw mj_step loop for the same "
              f"simulated time: {phys_rate:.0f} control intervals/s ({phys_rate * n_sub:.0f} physics steps/s); "
              f"env overhead ratio {phys_rate / env_rate:.2f}")


if __name__ == "__main__":
    main()
