"""``oculomotor bench``: how fast the plant, the env, the QP controller, the vector envs, the binocular env
and PPO run.

Everything is measured in one run on the same model, each figure the median of ``repeats``
repeats, and every ratio from figures of this run (so a busy machine shifts the absolute numbers
more than the ratios). Definitions (also in bench.json under ``definitions``):

* ``raw_physics_steps_per_s``: ``mujoco.rollout`` of the plant with fixed innervations (no Python
  per step), from a settled fixation, one thread.
* ``env_steps_per_s``: ``gym.make("Oculomotor/Saccade-v0")`` stepped with pre-drawn uniform random
  actions (resets included when episodes end), single environment.
* ``raw_physics_env_actions_steps_per_s``: ``mujoco.rollout`` of exactly the physics the env runs
  below (its episodes' start states and random actions, each held for the env's 5 substeps).
* ``env_overhead_ratio``: env wall time / raw physics time for the same simulated time, i.e. over
  the rollout of the same episodes; ``env_overhead_ratio_vs_fixed_innervation`` divides by the
  fixed-innervation rate instead (cheaper physics: no random co-contraction).
* ``qp_decisions_per_s``, ``qp_cost_ratio``: the QP controller as the env baseline uses it
  (``QPPolicy`` defaults: 5 ms control interval, rollout-free linear prediction) deciding along a 20 deg
  saccade; one decision (linearisation + solve) over the raw physics time of one control interval
  (the env-actions rollout rate).
  ``qp_secant`` gives the same for the secant linearisation of the paper reproduction, and
  ``qp_structured`` for the structured one (one rollout per decision: the env baseline before 0.2.0).
* ``vector_steps_per_s``: total env steps per second of the batched vector env with 64 envs on 1
  and 2 threads, and of ``gym.make_vec(..., vectorization_mode="async")`` with 2 workers;
  ``batched_physics_only_*``: the batched env's one C call per step alone (``mujoco.batch``, 64
  plants, no Python per plant), the ceiling of the batched env on that many threads;
  ``vector_physics_share_1_thread``: the share of the batched env's step time spent in that call.
  The batched env on 1 and 2 threads, its C call alone and the single env (for
  ``vector_2_threads_over_single_env``: ``vector_single_env_steps_per_s``) are timed interleaved,
  repeat by repeat.
* ``binocular_step_ratio``: the per-step wall time of ``Oculomotor/BinocularSaccade-v0`` (both eyes,
  16 innervations) over that of ``Oculomotor/Saccade-v0``, the two single envs stepping the same
  pre-drawn uniform random innervations (the binocular env: the same 8 in each eye) through whole
  episodes, interleaved repeat by repeat (the median of the repeats' ratios); resets are not timed
  (the binocular episodes start from one start point, 1 m straight ahead, whose settled states are
  computed once and cached). ``binocular_env_steps_per_s`` and ``binocular_monocular_env_steps_per_s``
  are the two rates; ``binocular_physics_ratio`` the same ratio for the plants' physics alone
  (``plant.step`` of one control interval on the same innervations, in the same repeats), the part
  of the ratio that two eyes' physics cost. ``binocular_vector_steps_per_s``: total env steps per
  second of the batched vector env on ``Oculomotor/BinocularFixation-v0`` with
  ``binocular_vector_envs`` (64) envs on 1 and 2 threads (BinocularFixation-v0: its resets settle no
  start state); ``binocular_vector_physics_share_1_thread``: the share of its 1-thread step spent in
  its one C call.
* ``ppo_train_steps_per_s``: stable-baselines3 PPO (shipped config) learning on Saccade-v0, with
  the trainer's default vector env (``training.train.make_envs(vec="auto")``);
  ``ppo_train_steps_per_s_subproc`` / ``_batched``: the shipped config's ``n_envs`` in subprocesses
  / in the batched env; ``ppo_train_steps_per_s_batched_16``: the batched env with 16 envs
  (``n_steps`` scaled so that each update sees as many steps). ``ppo_time_split``: for each, the
  share of the wall time in the policy update (``train()``), in the env (the VecEnv's step, with
  VecNormalize), in the numpy -> torch transfer of observations, and the rest of the rollout
  (policy forward, buffer).
* ``peer`` (``--peer``, the ``[peer]`` extra: ``opensim``): the jEyeRL OpenSim eye
  (``oculomotor_env.peers.jeyerl``) stepped as its users step it (10 ms intervals, integrator
  accuracy 1e-3, constant excitation 0.1, accelerations realized and the eye coordinates read each
  step; ``integrate_only`` without that read) and Saccade-v0 with random actions, interleaved in
  the same run: real-time factors (simulated s per wall s) and ``rtf_ratio`` = ours / the peer's.
  ``ours_physics_only``: ``mujoco.rollout`` of exactly the physics of those Saccade-v0 episodes,
  timed in the same rounds; ``rtf_ratio_physics_only`` (its real-time factor over the peer's) is the
  ceiling of ``rtf_ratio``, what an env with no Python at all per step would reach.
  Without ``opensim`` the section is ``{"skipped": reason}``.
* ``time_to_success`` (``--time-to-success``, opt-in: minutes): the wall time for PPO to reach an
  evaluation success rate >= 0.9 on Saccade-v0 from scratch with the trainer's defaults
  (``oculomotor train --task saccade --algo ppo``: training/configs/ppo.yml, its vector env, seed 0,
  an evaluation of 20 deterministic episodes every 20,000 steps), stopped at the first evaluation that
  reaches it (``training.callbacks.SuccessStop``) or at a cap (``--time-to-success-cap``, default
  1,000,000 steps): ``reached``, ``steps`` (at that evaluation), ``wall_s`` (from the trainer's start,
  its evaluations included) and each evaluation's steps, success rate and wall seconds.
"""

from __future__ import annotations

import json
import os
import platform
import sys
import time
from pathlib import Path
from types import SimpleNamespace

import numpy as np

# performance targets (reported in bench.json, never asserted); ratios from one run
TARGETS = {
    "env_overhead_ratio": ("<=", 1.25),
    "qp_cost_ratio": ("<=", 1.5),
    "vector_2_threads_over_1_thread": (">=", 1.8),
    "vector_2_threads_over_single_env": (">=", 3.0),
    "binocular_step_ratio": ("<=", 2.2),
}
PEER_TARGET = ("peer_rtf_ratio", ">=", 25.0)  # in the targets when the peer ran (--peer)


def _target(key: str) -> str:
    op, v = TARGETS[key]
    return f"{op} {v}"


def _median_rate(fn, repeats: int) -> float:
    rates = []
    for _ in range(repeats):
        t = time.perf_counter()
        n = fn()
        rates.append(n / (time.perf_counter() - t))
    return float(np.median(rates))


def _cpu_name() -> str:
    try:
        for line in Path("/proc/cpuinfo").read_text().splitlines():
            if line.startswith("model name"):
                return line.split(":", 1)[1].strip()
    except OSError:
        pass
    return platform.processor() or platform.machine()


def _log(msg: str, quiet: bool) -> None:
    if not quiet:
        print(msg, file=sys.stderr, flush=True)


def _sizes(quick: bool) -> dict:
    """The run's sizes: repeats per figure, and the steps, decisions or batches of one repeat."""
    return {"repeats": 3 if quick else 5, "n_phys": 2_000 if quick else 20_000, "n_env": 400 if quick else 3_000,
            "n_qp": 40 if quick else 200, "n_vec": 10 if quick else 60, "n_ppo": 1_024 if quick else 8_192,
            "n_vec_envs": 64}


def _episodes(n_env: int, n_phys: int) -> SimpleNamespace:
    """Saccade-v0 and the episodes the single env and the raw physics run: start states and pre-drawn
    random actions, the same physics as ``mujoco.rollout`` controls (each action held for the env's
    substeps), and the fixed innervations from a settled fixation (``raw_physics_steps_per_s``)."""
    import gymnasium as gym
    import mujoco

    from oculomotor_env.envs.start_states import settled_states

    env = gym.make("Oculomotor/Saccade-v0")
    plant = env.unwrapped.plant
    m = plant.model
    n_sub = env.unwrapped.n_substeps
    ep_len = env.unwrapped.max_steps
    n_episodes = max(1, n_env // ep_len)
    rng = np.random.default_rng(1)
    actions = rng.uniform(0.0, 1.0, (n_episodes, ep_len, 8)).astype(np.float32)
    spec = mujoco.mjtState.mjSTATE_FULLPHYSICS
    starts = np.empty((n_episodes, mujoco.mj_stateSize(m, spec)))
    for e in range(n_episodes):
        env.reset(seed=e)
        mujoco.mj_getState(m, plant.data, starts[e], spec)
    # the env's own physics: each episode's start state and action sequence (held for n_sub steps)
    ctrl_env = np.zeros((n_episodes, ep_len * n_sub, m.nu))
    ctrl_env[..., :8] = np.repeat(actions.astype(float), n_sub, axis=1)
    # fixed innervations (the definition of raw_physics_steps_per_s), from a settled fixation
    settled = settled_states(plant, [(0.0, 0.0)])[(0.0, 0.0)]
    plant.set_state(settled)
    x0 = np.empty(mujoco.mj_stateSize(m, spec))
    mujoco.mj_getState(m, plant.data, x0, spec)
    ctrl_fixed = np.zeros((1, n_phys, m.nu))
    ctrl_fixed[..., :8] = np.random.default_rng(0).uniform(0.0, 1.0, 8)
    return SimpleNamespace(env=env, model=m, data=mujoco.MjData(m), n_sub=n_sub, ep_len=ep_len, n_episodes=n_episodes,
                           n_phys=n_phys, actions=actions, starts=starts, ctrl_env=ctrl_env, x0=x0,
                           ctrl_fixed=ctrl_fixed)


def _episode_runs(s: SimpleNamespace) -> tuple:
    """(fixed-innervation rollout, rollout of the env's episodes, the single env stepping them): each
    runs once per call and returns the steps it took."""
    from mujoco import rollout

    env, m, data, n_sub, ep_len, n_episodes, n_phys = s.env, s.model, s.data, s.n_sub, s.ep_len, s.n_episodes, s.n_phys
    actions, starts, ctrl_env, x0, ctrl_fixed = s.actions, s.starts, s.ctrl_env, s.x0, s.ctrl_fixed

    def physics_fixed():
        rollout.rollout(m, data, x0[None], ctrl_fixed, nstep=n_phys)
        return n_phys

    def physics_env():
        rollout.rollout(m, data, starts, ctrl_env, nstep=ep_len * n_sub)
        return n_episodes * ep_len * n_sub

    def env_run():
        for e in range(n_episodes):
            env.reset(seed=e)
            for a in actions[e]:
                env.step(a)
        return n_episodes * ep_len

    return physics_fixed, physics_env, env_run


def bench_physics_and_env(physics_fixed, physics_env, env_run, n_sub: int, repeats: int, quiet: bool) -> dict:
    """Raw physics (``mujoco.rollout``) and the single env, on the same episodes (``_episode_runs``)."""
    _log("raw physics (mujoco.rollout) and the single env ...", quiet)
    physics_fixed(), physics_env(), env_run()  # warm-up
    raw_fixed = _median_rate(physics_fixed, repeats)
    raw_env = _median_rate(physics_env, repeats)
    env_rate = _median_rate(env_run, repeats)
    return {
        "raw_physics_steps_per_s": raw_fixed,
        "raw_physics_env_actions_steps_per_s": raw_env,
        "env_steps_per_s": env_rate,
        # the same simulated time: the env's episodes against a rollout of exactly their physics
        "env_overhead_ratio": (1.0 / env_rate) / (n_sub / raw_env),
        "env_overhead_ratio_vs_fixed_innervation": (1.0 / env_rate) / (n_sub / raw_fixed),
    }


def _qp_rate(repeats: int, n_qp: int, **kwargs) -> tuple[float, float, int]:
    """(decisions per s, control interval, substeps per interval) of ``QPPolicy(env, **kwargs)``'s
    controller deciding along a 20 deg saccade: the median of ``repeats`` runs of ``n_qp`` decisions."""
    import gymnasium as gym

    from agents import QPPolicy

    e = gym.make("Oculomotor/Saccade-v0")
    policy = QPPolicy(e, **kwargs)
    ctl = policy.controller
    times = []
    for r in range(repeats):
        e.reset(seed=0, options={"start_deg": [-10.0, 0.0], "target_deg": [10.0, 0.0]})
        policy.predict(None)  # starts the saccade
        n = 0
        t_sum = 0.0
        while n < n_qp:
            t = time.perf_counter()
            a = ctl.compute()
            t_sum += time.perf_counter() - t
            n += 1
            _, _, term, trunc, _ = e.step(2.0 * a - 1.0 if e.unwrapped.action_mode == "symmetric" else a)
            if term or trunc:
                e.reset(seed=r, options={"start_deg": [-10.0, 0.0], "target_deg": [10.0, 0.0]})
                policy.predict(None)
        times.append(n / t_sum)
    return float(np.median(times)), ctl.control_interval, ctl.n_interval


def bench_qp(raw: float, repeats: int, n_qp: int, quiet: bool) -> dict:
    """The QP controller (linear, secant and structured linearisations); ``raw``: the raw physics
    rate of the env's episodes, against which the cost ratios are taken."""
    _log("QP controller ...", quiet)
    qp_dps, qp_interval, qp_nsub = _qp_rate(repeats, n_qp)
    results = {"qp_decisions_per_s": qp_dps, "qp_cost_ratio": (1.0 / qp_dps) / (qp_nsub / raw)}
    sec_dps, _, sec_nsub = _qp_rate(repeats, n_qp, linearization="secant", horizon=0.010)
    results["qp_secant"] = {"decisions_per_s": sec_dps, "cost_ratio": (1.0 / sec_dps) / (sec_nsub / raw),
                            "horizon_s": 0.010}
    st_dps, _, st_nsub = _qp_rate(repeats, n_qp, linearization="structured")
    results["qp_structured"] = {"decisions_per_s": st_dps, "cost_ratio": (1.0 / st_dps) / (st_nsub / raw)}
    results["qp_control_interval_s"] = qp_interval
    return results


def _physics_share(venv, vrun) -> float:
    """The share of one ``vrun()`` of the batched env spent in its C call (``mujoco.batch``'s step)."""
    batch, c_time = venv.unwrapped._batch, [0.0]
    c_step = batch.step

    def timed_step(*args, **kwargs):
        t = time.perf_counter()
        c_step(*args, **kwargs)
        c_time[0] += time.perf_counter() - t

    batch.step = timed_step
    t = time.perf_counter()
    vrun()
    share = c_time[0] / (time.perf_counter() - t)
    del batch.step
    return share


def _batched_runs(acts: np.ndarray, n_vec: int) -> tuple[dict, list, float]:
    """The batched vector env, 64 envs, on 1 and 2 threads: ({name: run} of its step and of its C call
    alone, each warmed up; the envs, to close; the 1-thread physics share)."""
    import gymnasium as gym
    import mujoco

    runs, share, venvs = {}, None, []
    for threads in (1, 2):
        venv = gym.make_vec("Oculomotor/Saccade-v0", num_envs=64, vectorization_mode="vector_entry_point",
                            num_threads=threads)
        venv.reset(seed=0)
        venvs.append(venv)
        sfx = f"{threads}_thread" + ("s" if threads > 1 else "")

        def vrun(venv=venv):
            for a in acts:
                venv.step(a)
            return acts.shape[0] * acts.shape[1]

        def prun(batch=venv.unwrapped._batch, nsub=venv.unwrapped._n_substeps):  # the C call alone, as the env makes it
            for _ in range(n_vec):
                batch.step(None, nstep=nsub, stage=mujoco.mjtStage.mjSTAGE_ACC)
            return n_vec * 64

        runs[f"batched_{sfx}"], runs[f"batched_physics_only_{sfx}"] = vrun, prun
        vrun()
        if threads == 1:  # the share of the step in the C call
            share = _physics_share(venv, vrun)
    return runs, venvs, share


def _interleaved_rates(runs: dict, repeats: int) -> dict:
    """{name: [rate per repeat]}: every run once per repeat, in turn, so that all see the same machine."""
    rates = {k: [] for k in runs}
    for _ in range(repeats):
        for k, fn in runs.items():
            t = time.perf_counter()
            n = fn()
            rates[k].append(n / (time.perf_counter() - t))
    return rates


def _async_rate(n_env: int, repeats: int) -> float:
    """Steps per second of ``gym.make_vec(..., vectorization_mode="async")`` with 2 workers."""
    import gymnasium as gym

    aenv = gym.make_vec("oculomotor_env:Oculomotor/Saccade-v0", num_envs=2, vectorization_mode="async")
    aenv.reset(seed=0)
    aacts = np.random.default_rng(3).uniform(0.0, 1.0, (n_env // 2, 2, 8)).astype(np.float32)

    def arun():
        for a in aacts:
            aenv.step(a)
        return aacts.shape[0] * 2

    arun()
    rate = _median_rate(arun, repeats)
    aenv.close()
    return rate


def bench_vector(env_run, n_vec: int, n_env: int, repeats: int, quiet: bool) -> dict:
    """The batched vector env on 1 and 2 threads, its C call alone and the single env (``env_run``),
    interleaved repeat by repeat; then the async vector env."""
    # 1 and 2 threads and the single env, interleaved repeat by repeat: their ratios see one machine
    _log("batched vector env, 64 envs, 1 and 2 threads, beside the single env ...", quiet)
    acts = np.random.default_rng(2).uniform(0.0, 1.0, (n_vec, 64, 8)).astype(np.float32)
    runs, venvs, share = _batched_runs(acts, n_vec)
    runs["single_env"] = env_run
    rates = _interleaved_rates(runs, repeats)
    for venv in venvs:
        venv.close()
    vec = {k: float(np.median(v)) for k, v in rates.items() if k != "single_env"}
    env_rate_beside = float(np.median(rates["single_env"]))
    _log("async vector env, 2 workers ...", quiet)
    vec["async_2_workers"] = _async_rate(n_env, repeats)
    return {
        "vector_steps_per_s": vec,
        "vector_2_threads_over_1_thread": vec["batched_2_threads"] / vec["batched_1_thread"],
        "vector_single_env_steps_per_s": env_rate_beside,  # measured beside the batched env
        "vector_2_threads_over_single_env": vec["batched_2_threads"] / env_rate_beside,
        "vector_physics_share_1_thread": share,
        "vector_physics_only_2_threads_over_1_thread": (vec["batched_physics_only_2_threads"]
                                                        / vec["batched_physics_only_1_thread"]),
    }


BINOCULAR_BENCH_START_MM = (1000.0, 0.0, 0.0)  # the binocular episodes' start point: 1 m straight ahead


def _binocular_runs(n_env: int) -> tuple[dict, list]:
    """Saccade-v0 and BinocularSaccade-v0 stepping the same pre-drawn random innervations (the
    binocular env: the same 8 in each eye) through whole episodes, and each plant's physics alone on
    the same actions: ({name: run}, the envs to close). A run returns (steps, seconds in the steps):
    resets are not timed (a binocular start state is settled once, then cached)."""
    import gymnasium as gym

    mono = gym.make("Oculomotor/Saccade-v0")
    bino = gym.make("Oculomotor/BinocularSaccade-v0")
    ep_len = min(mono.unwrapped.max_steps, bino.unwrapped.max_steps)
    n_episodes = max(1, n_env // ep_len)
    acts = np.random.default_rng(5).uniform(0.0, 1.0, (n_episodes, ep_len, 8)).astype(np.float32)
    acts2 = np.concatenate([acts, acts], axis=2)
    start = {"start_point_mm": BINOCULAR_BENCH_START_MM}  # one start point: two settled states

    def reset(env, e):
        env.reset(seed=e, options=start if env is bino else None)

    def env_run(env, actions):
        def run():
            spent = 0.0
            for e in range(n_episodes):
                reset(env, e)
                t = time.perf_counter()
                for a in actions[e]:
                    env.step(a)
                spent += time.perf_counter() - t
            return n_episodes * ep_len, spent
        return run

    def physics_run(env, actions):
        u = env.unwrapped
        pl, n_sub = u.plant, u.n_substeps
        ctrl = pl.data.ctrl
        ids = getattr(pl, "_ctrl_ids", slice(0, actions.shape[2]))

        def run():
            spent = 0.0
            for e in range(n_episodes):
                reset(env, e)
                t = time.perf_counter()
                for a in actions[e]:
                    ctrl[ids] = a
                    pl.step(n_sub)
                spent += time.perf_counter() - t
            return n_episodes * ep_len, spent
        return run

    runs = {"monocular": env_run(mono, acts), "binocular": env_run(bino, acts2),
            "monocular_physics": physics_run(mono, acts), "binocular_physics": physics_run(bino, acts2)}
    return runs, [mono, bino]


def bench_binocular(n_env: int, n_vec: int, repeats: int, quiet: bool, n_vec_envs: int = 64) -> dict:
    """The binocular env's step against the monocular one's (interleaved repeat by repeat), each
    plant's physics alone, and the batched binocular env (``n_vec_envs`` envs, 1 and 2 threads)."""
    import gymnasium as gym

    _log("binocular env beside the monocular one ...", quiet)
    runs, envs = _binocular_runs(n_env)
    for fn in runs.values():  # warm-up (and the binocular start's settled states, once)
        fn()
    rates = {k: [] for k in runs}
    for _ in range(repeats):
        for k, fn in runs.items():
            n, spent = fn()
            rates[k].append(n / spent)
    for env in envs:
        env.close()
    med = {k: float(np.median(v)) for k, v in rates.items()}
    ratio = float(np.median([m / b for m, b in zip(rates["monocular"], rates["binocular"])]))
    physics_ratio = float(np.median([m / b for m, b in zip(rates["monocular_physics"], rates["binocular_physics"])]))
    _log(f"batched binocular env, {n_vec_envs} envs, 1 and 2 threads ...", quiet)
    acts = np.random.default_rng(6).uniform(0.0, 1.0, (n_vec, n_vec_envs, 16)).astype(np.float32)
    vruns, venvs, share = {}, [], None
    for threads in (1, 2):
        venv = gym.make_vec("Oculomotor/BinocularFixation-v0", num_envs=n_vec_envs, vectorization_mode="vector_entry_point",
                            num_threads=threads)
        venv.reset(seed=0)
        venvs.append(venv)

        def vrun(venv=venv):
            for a in acts:
                venv.step(a)
            return acts.shape[0] * acts.shape[1]

        vrun()
        if threads == 1:  # the share of its step in the C call
            share = _physics_share(venv, vrun)
        vruns[f"batched_{threads}_thread" + ("s" if threads > 1 else "")] = vrun
    vrates = _interleaved_rates(vruns, repeats)
    for venv in venvs:
        venv.close()
    return {
        "binocular_env_steps_per_s": med["binocular"],
        "binocular_monocular_env_steps_per_s": med["monocular"],  # Saccade-v0, timed beside it
        "binocular_step_ratio": ratio,  # per-step time, binocular / monocular (the median of the repeats' ratios)
        "binocular_physics_steps_per_s": med["binocular_physics"],
        "binocular_monocular_physics_steps_per_s": med["monocular_physics"],
        "binocular_physics_ratio": physics_ratio,
        "binocular_vector_steps_per_s": {k: float(np.median(v)) for k, v in vrates.items()},
        "binocular_vector_envs": n_vec_envs,
        "binocular_vector_physics_share_1_thread": share,
    }


def _ppo_rates(harness: dict, algo_kwargs: dict, n_ppo: int, out: dict) -> None:
    """PPO's training rates into ``out``: the shipped config's ``n_envs`` in subprocesses and in the
    batched env, the batched env with 16 envs, the trainer's default; its config and time splits."""
    from stable_baselines3 import PPO
    from stable_baselines3.common.vec_env import VecNormalize

    from training.train import default_vec, make_envs

    n_envs = harness["n_envs"]
    norm = harness["normalize"] if isinstance(harness["normalize"], dict) else {}
    per_update = algo_kwargs.get("n_steps", 512) * n_envs  # steps per update of the shipped config
    split = {}

    def ppo_rate(vec_mode: str, envs: int) -> float:
        kw = dict(algo_kwargs)
        kw["n_steps"] = max(8, per_update // envs)  # each update sees as many steps
        venv = make_envs("Oculomotor/Saccade-v0", harness["env_kwargs"], envs, seed=0, vec=vec_mode)
        venv = VecNormalize(venv, **norm)
        model = PPO(harness["policy"], venv, seed=0, verbose=0, **kw)
        rate, split[f"{vec_mode}_{envs}"] = _ppo_timed_learn(model, max(n_ppo, kw["n_steps"] * envs))
        venv.close()
        return rate

    out["ppo_train_steps_per_s_subproc"] = ppo_rate("subproc", n_envs)
    out["ppo_train_steps_per_s_batched"] = ppo_rate("batched", n_envs)
    out["ppo_train_steps_per_s_batched_16"] = ppo_rate("batched", 16)
    auto = default_vec(n_envs)
    out["ppo_train_steps_per_s"] = out[f"ppo_train_steps_per_s_{auto}"] if auto in ("subproc", "batched") \
        else ppo_rate(auto, n_envs)
    out["ppo_config"] = {"n_envs": n_envs, "vec": f"auto ({auto})", "steps_per_update": per_update,
                         "timesteps": max(n_ppo, per_update), "torch_threads": 1}
    out["ppo_time_split"] = split


def bench_ppo(n_ppo: int, quiet: bool) -> tuple[dict, str | None]:
    """PPO training throughput (``_ppo_rates``) with one torch thread: (results, torch version);
    without the train extra, the reason it was skipped and no version."""
    results: dict = {}
    try:
        import torch

        from training.train import load_hyperparams, split_hyperparams

        _log("PPO training throughput ...", quiet)
        torch.set_num_threads(1)
        harness, algo_kwargs = split_hyperparams(load_hyperparams("ppo", "Oculomotor/Saccade-v0"))
        _ppo_rates(harness, algo_kwargs, n_ppo, results)
        return results, torch.__version__
    except ImportError as e:  # the train extra is not installed
        results["ppo_train_steps_per_s"] = None
        results["ppo_skipped"] = f"needs the train extra: {e}"
        return results, None


def bench_peer(peer: bool, quick: bool, repeats: int, quiet: bool) -> dict:
    """The OpenSim peer section (``peer_section``) when asked for, else why it is missing."""
    if not peer:
        return {"peer": {"skipped": "not requested (oculomotor bench --peer)"}}
    _log("the OpenSim peer (jEyeRL) beside Saccade-v0 ...", quiet)
    section = peer_section(quick=quick, repeats=repeats)
    return {"peer": section, "peer_rtf_ratio": section.get("rtf_ratio")}


TIME_TO_SUCCESS = {"threshold": 0.9, "cap_steps": 1_000_000}


def bench_time_to_success(cap_steps: int = TIME_TO_SUCCESS["cap_steps"], threshold: float = TIME_TO_SUCCESS["threshold"],
                          quiet: bool = False, **train_kwargs) -> dict:
    """``time_to_success`` (see the definitions): PPO from scratch on Saccade-v0 with the trainer's
    defaults until an evaluation's success rate reaches ``threshold`` or ``cap_steps``; ``train_kwargs``
    go to ``training.train.train`` (the tests make the evaluations small). Without the train extra,
    ``{"skipped": reason}``."""
    import tempfile

    try:
        from training.train import train
    except ImportError as e:
        return {"skipped": f"needs the train extra: {e}"}
    _log(f"time to success: PPO on Saccade-v0 until an evaluation reaches success {threshold:g} "
         f"(cap {cap_steps:,} steps) ...", quiet)
    with tempfile.TemporaryDirectory() as tmp:
        t0 = time.time()
        out = train(task="saccade", algo="ppo", timesteps=int(cap_steps), seed=0, out=Path(tmp) / "run", progress=False,
                    command="oculomotor bench --time-to-success", stop_at_success=threshold, **train_kwargs)
        end = time.time()
        meta = json.loads((out / "meta.json").read_text())
        evals = json.loads((out / "evaluations.json").read_text()) if (out / "evaluations.json").exists() else []
    stopped = meta["stopped"]
    reached = stopped["reason"] == "success"
    hit = next((e for e in evals if e["timesteps"] == stopped["timesteps"]), None) if reached else None
    return {
        "reached": reached, "threshold": threshold, "cap_steps": int(cap_steps),
        "steps": int(stopped["timesteps"]),
        "wall_s": (hit["wall_time"] - t0) if hit is not None else end - t0,
        "success_rate": float(hit["success_rate"]) if hit is not None else (float(evals[-1]["success_rate"]) if evals else None),
        "evaluations": [{"steps": int(e["timesteps"]), "success_rate": float(e["success_rate"]),
                         "wall_s": float(e["wall_time"] - t0)} for e in evals],
        "settings": {"command": "oculomotor train --task saccade --algo ppo", "config": "training/configs/ppo.yml",
                     "seed": 0, **meta["settings"], "n_envs": meta["harness"]["n_envs"],
                     "vec": meta["harness"].get("vec", "auto")},
    }


def _targets(results: dict) -> dict:
    """{key: {target, value, met}} for TARGETS (and PEER_TARGET when the peer ran)."""
    targets = dict(TARGETS)
    if results.get("peer_rtf_ratio") is not None:
        targets[PEER_TARGET[0]] = PEER_TARGET[1:]
    return {k: {"target": f"{op} {v}", "value": results[k],
                "met": bool(results[k] <= v if op == "<=" else results[k] >= v)}
            for k, (op, v) in targets.items()}


def _machine(torch_version: str | None) -> dict:
    import gymnasium as gym
    import mujoco

    return {
        "cpu": _cpu_name(), "cpu_count": os.cpu_count(), "python": platform.python_version(),
        "mujoco": mujoco.__version__, "numpy": np.__version__, "torch": torch_version,
        "gymnasium": gym.__version__, "platform": platform.platform(),
    }


def run_bench(quick: bool = False, quiet: bool = False, peer: bool = False, time_to_success: bool = False,
              time_to_success_cap: int = TIME_TO_SUCCESS["cap_steps"]) -> dict:
    """Every section, in this order, on one machine in one run: the dict that bench.json holds (the
    definitions are the module's docstring)."""
    import oculomotor_env  # noqa: F401  (registers the ids)

    size = _sizes(quick)
    repeats = size["repeats"]
    episodes = _episodes(size["n_env"], size["n_phys"])
    physics_fixed, physics_env, env_run = _episode_runs(episodes)
    results = bench_physics_and_env(physics_fixed, physics_env, env_run, episodes.n_sub, repeats, quiet)
    results.update(bench_qp(results["raw_physics_env_actions_steps_per_s"], repeats, size["n_qp"], quiet))
    results.update(bench_vector(env_run, size["n_vec"], size["n_env"], repeats, quiet))
    results.update(bench_binocular(size["n_env"], size["n_vec"], repeats, quiet, n_vec_envs=size["n_vec_envs"]))
    ppo, torch_version = bench_ppo(size["n_ppo"], quiet)
    results.update(ppo)
    episodes.env.close()
    results.update(bench_peer(peer, quick, repeats, quiet))
    results["time_to_success"] = (bench_time_to_success(time_to_success_cap, quiet=quiet) if time_to_success
                                  else {"skipped": "not requested (oculomotor bench --time-to-success)"})
    results["targets"] = _targets(results)
    results["machine"] = _machine(torch_version)
    results["settings"] = {"quick": quick, "peer": peer, "time_to_success": time_to_success,
                           "repeats": repeats, "raw_steps": size["n_phys"],
                           "env_steps": size["n_env"], "qp_decisions": size["n_qp"], "vector_batches": size["n_vec"],
                           "ppo_steps": size["n_ppo"], "binocular_vector_envs": size["n_vec_envs"]}
    results["definitions"] = __doc__.split("\n\n", 1)[1].strip()
    results["created"] = time.strftime("%Y-%m-%dT%H:%M:%S%z")
    return results


def _ppo_timed_learn(model, steps: int) -> tuple[float, dict]:
    """``model.learn(steps)``, timed: steps/s and the shares of the wall time in the policy update,
    the env (the VecEnv's step, VecNormalize included), the observations' numpy -> torch transfer
    and the rest of the rollout (policy forward, buffer, callbacks)."""
    import stable_baselines3.common.on_policy_algorithm as opa

    spent = {"update": 0.0, "env": 0.0, "transfer": 0.0, "rollout": 0.0}

    def timed(fn, key):
        def wrapper(*args, **kwargs):
            t = time.perf_counter()
            try:
                return fn(*args, **kwargs)
            finally:
                spent[key] += time.perf_counter() - t
        return wrapper

    venv = model.env
    saved = (model.train, model.collect_rollouts, venv.step, opa.obs_as_tensor)
    model.train, model.collect_rollouts = timed(model.train, "update"), timed(model.collect_rollouts, "rollout")
    venv.step = timed(venv.step, "env")
    opa.obs_as_tensor = timed(opa.obs_as_tensor, "transfer")
    try:
        t = time.perf_counter()
        model.learn(steps)
        wall = time.perf_counter() - t
    finally:
        model.train, model.collect_rollouts, venv.step, opa.obs_as_tensor = saved
    rest = spent["rollout"] - spent["env"] - spent["transfer"]
    shares = {"update": spent["update"] / wall, "env": spent["env"] / wall, "transfer": spent["transfer"] / wall,
              "rollout_other": rest / wall}
    return model.num_timesteps / wall, shares


def peer_section(quick: bool = False, repeats: int = 3) -> dict:
    """The jEyeRL OpenSim eye against Saccade-v0 in the same run (see ``peer`` in the definitions);
    ``{"skipped": reason}`` when ``opensim`` is not installed or the peer cannot load."""
    try:
        from oculomotor_env.peers.jeyerl import JEyeRLPeer

        peer = JEyeRLPeer()
    except ImportError as e:
        return {"skipped": str(e)}
    except Exception as e:  # noqa: BLE001  (a broken opensim install must not sink the bench)
        return {"skipped": f"the OpenSim peer failed to load: {type(e).__name__}: {e}"}
    import gymnasium as gym

    import oculomotor_env  # noqa: F401

    n_peer = 20 if quick else 100  # 10 ms steps: 0.2 / 1 simulated s per repeat
    n_ours = 400 if quick else 2_000
    # Saccade-v0's episodes (random actions) and a mujoco.rollout of exactly their physics: the env's
    # real-time factor, and its ceiling (no Python at all per step) on the same machine in the same rounds
    s = _episodes(n_ours, 1)
    _, physics, ours = _episode_runs(s)
    interval, dt = s.env.unwrapped.control_interval, float(s.model.opt.timestep)

    peer.run(2), ours(), physics()  # warm-up
    rates = {"peer": [], "peer_integrate_only": [], "ours": [], "ours_physics_only": []}
    for _ in range(repeats):  # interleaved, so that all see the same machine
        for key, fn in (("peer", lambda: peer.run(n_peer)), ("peer_integrate_only", lambda: peer.run(n_peer, observe=False)),
                        ("ours", ours), ("ours_physics_only", physics)):
            t = time.perf_counter()
            n = fn()
            rates[key].append(n / (time.perf_counter() - t))
    s.env.close()
    med = {k: float(np.median(v)) for k, v in rates.items()}
    peer_rtf, peer_rtf_int, ours_rtf = med["peer"] * peer.step_s, med["peer_integrate_only"] * peer.step_s, med["ours"] * interval
    physics_rtf = med["ours_physics_only"] * dt  # physics steps per s, each dt of simulated time
    return {
        "model": "jEyeRL EyeSkullModel.osim (Iskander & Hossny, J Biomech 2022; MIT): 2 eyes, 12 Millard muscles",
        "opensim": str(peer.version), "step_s": peer.step_s, "integrator_accuracy": peer.accuracy,
        "excitation": peer.excitation, "peer_steps": n_peer, "ours_steps": s.n_episodes * s.ep_len,
        "ours_control_interval_s": interval,
        "peer_steps_per_s": med["peer"], "peer_real_time_factor": peer_rtf,
        "peer_integrate_only_steps_per_s": med["peer_integrate_only"], "peer_integrate_only_real_time_factor": peer_rtf_int,
        "ours_env_steps_per_s": med["ours"], "ours_real_time_factor": ours_rtf,
        "ours_physics_only_steps_per_s": med["ours_physics_only"], "ours_physics_only_real_time_factor": physics_rtf,
        "rtf_ratio": ours_rtf / peer_rtf, "rtf_ratio_integrate_only": ours_rtf / peer_rtf_int,
        "rtf_ratio_physics_only": physics_rtf / peer_rtf,
    }


def format_table(r: dict) -> str:
    v = r["vector_steps_per_s"]
    ppo = r.get("ppo_train_steps_per_s")
    rows = [
        ("raw physics, fixed innervation (rollout)", f"{r['raw_physics_steps_per_s']:,.0f} steps/s", ""),
        ("Saccade-v0, single env", f"{r['env_steps_per_s']:,.0f} steps/s", ""),
        ("raw physics, the env's episodes (rollout)", f"{r['raw_physics_env_actions_steps_per_s']:,.0f} steps/s", ""),
        ("env overhead ratio (same episodes)", f"{r['env_overhead_ratio']:.2f}", _target("env_overhead_ratio")),
        ("env overhead ratio (vs fixed innervation)", f"{r['env_overhead_ratio_vs_fixed_innervation']:.2f}", ""),
        ("QP decisions (linear, 5 ms)", f"{r['qp_decisions_per_s']:,.0f} /s", ""),
        ("QP cost ratio", f"{r['qp_cost_ratio']:.2f}", _target("qp_cost_ratio")),
        ("QP cost ratio, structured (one rollout)", f"{r['qp_structured']['cost_ratio']:.2f}", ""),
        ("QP cost ratio, secant (10 ms horizon)", f"{r['qp_secant']['cost_ratio']:.2f}", ""),
        ("batched vector env, 64 envs, 1 thread", f"{v['batched_1_thread']:,.0f} steps/s", ""),
        ("batched vector env, 64 envs, 2 threads", f"{v['batched_2_threads']:,.0f} steps/s", ""),
        ("  2 threads / 1 thread", f"{r['vector_2_threads_over_1_thread']:.2f}", _target("vector_2_threads_over_1_thread")),
        ("  2 threads / single env (timed beside it)", f"{r['vector_2_threads_over_single_env']:.2f}", _target("vector_2_threads_over_single_env")),
        ("  single env, timed beside it", f"{r['vector_single_env_steps_per_s']:,.0f} steps/s", ""),
        ("  physics only (the one C call), 1 thread", f"{v['batched_physics_only_1_thread']:,.0f} steps/s", ""),
        ("  physics only (the one C call), 2 threads", f"{v['batched_physics_only_2_threads']:,.0f} steps/s", ""),
        ("  physics only, 2 threads / 1 thread",
         f"{r['vector_physics_only_2_threads_over_1_thread']:.2f}", ""),
        ("  physics share of the step, 1 thread", f"{r['vector_physics_share_1_thread']:.0%}", ""),
        ("async vector env, 2 workers", f"{v['async_2_workers']:,.0f} steps/s", ""),
    ]
    if "binocular_step_ratio" in r:  # (bench.json files written before the binocular rows lack them)
        bv = r["binocular_vector_steps_per_s"]
        rows += [
            ("BinocularSaccade-v0, single env", f"{r['binocular_env_steps_per_s']:,.0f} steps/s", ""),
            ("  Saccade-v0 beside it", f"{r['binocular_monocular_env_steps_per_s']:,.0f} steps/s", ""),
            ("  binocular env step / monocular env step", f"{r['binocular_step_ratio']:.2f}",
             _target("binocular_step_ratio")),
            ("  physics alone, binocular / monocular", f"{r['binocular_physics_ratio']:.2f}", ""),
            (f"batched binocular env (BinocularFixation-v0), {r['binocular_vector_envs']} envs, 1 thread",
             f"{bv['batched_1_thread']:,.0f} steps/s", ""),
            (f"batched binocular env (BinocularFixation-v0), {r['binocular_vector_envs']} envs, 2 threads",
             f"{bv['batched_2_threads']:,.0f} steps/s", ""),
            ("  physics share of the batched binocular step, 1 thread",
             f"{r['binocular_vector_physics_share_1_thread']:.0%}", ""),
        ]
    if ppo is None:
        rows.append(("PPO training", "n/a", ""))
    else:
        n_envs = r["ppo_config"]["n_envs"]
        rows += [
            (f"PPO training (shipped config, {r['ppo_config']['vec']})", f"{ppo:,.0f} steps/s", ""),
            (f"PPO training, {n_envs} envs in subprocesses", f"{r['ppo_train_steps_per_s_subproc']:,.0f} steps/s", ""),
            (f"PPO training, batched env, {n_envs} envs", f"{r['ppo_train_steps_per_s_batched']:,.0f} steps/s", ""),
            ("PPO training, batched env, 16 envs", f"{r['ppo_train_steps_per_s_batched_16']:,.0f} steps/s", ""),
        ]
        for key, sp in r["ppo_time_split"].items():
            rows.append((f"  PPO time split, {key.replace('_', ' ')} envs",
                         f"update {sp['update']:.0%}, env {sp['env']:.0%}, transfer {sp['transfer']:.0%}, "
                         f"other {sp['rollout_other']:.0%}", ""))
    peer = r.get("peer", {})
    if "rtf_ratio" in peer:
        rows += [
            ("OpenSim peer (jEyeRL), 10 ms steps", f"{peer['peer_steps_per_s']:,.0f} steps/s = "
             f"{peer['peer_real_time_factor']:.2f}x real time", ""),
            ("Saccade-v0 beside it", f"{peer['ours_real_time_factor']:.1f}x real time", ""),
            ("  real-time factor ratio, ours / peer", f"{peer['rtf_ratio']:.1f}", ">= 25"),
            ("  the same, peer without its observation read", f"{peer['rtf_ratio_integrate_only']:.1f}", ""),
        ]
        if "rtf_ratio_physics_only" in peer:  # runs from before the ceiling was measured lack it
            rows.append(("  our physics alone (rollout, no Python) / peer: the ratio's ceiling",
                         f"{peer['rtf_ratio_physics_only']:.1f}", ""))
    elif r.get("settings", {}).get("peer"):
        rows.append(("OpenSim peer (jEyeRL)", "skipped: " + peer.get("skipped", "?"), ""))
    tts = r.get("time_to_success", {})
    if "reached" in tts:
        what = (f"{tts['wall_s']:,.0f} s, {tts['steps']:,} steps" if tts["reached"]
                else f"not reached in {tts['steps']:,} steps ({tts['wall_s']:,.0f} s)")
        rows.append((f"PPO time to success >= {tts['threshold']:g}, Saccade-v0 from scratch (trainer defaults)", what, ""))
    elif r.get("settings", {}).get("time_to_success"):
        rows.append(("PPO time to success", "skipped: " + tts.get("skipped", "?"), ""))
    lines = ["| measure | value | target |", "|---|---|---|"]
    lines += [f"| {a} | {b} | {c} |" for a, b, c in rows]
    mach = r["machine"]
    lines.append("")
    lines.append(f"Machine: {mach['cpu']} ({mach['cpu_count']} cores), Python {mach['python']}, MuJoCo {mach['mujoco']}, "
                 f"numpy {mach['numpy']}, torch {mach['torch']}; {'quick' if r['settings']['quick'] else 'full'} run, "
                 f"median of {r['settings']['repeats']}.")
    return "\n".join(lines)


def main(out: str | Path | None = None, quick: bool = False, quiet: bool = False, peer: bool = False,
         time_to_success: bool = False, time_to_success_cap: int = TIME_TO_SUCCESS["cap_steps"]) -> dict:
    results = run_bench(quick=quick, quiet=quiet, peer=peer, time_to_success=time_to_success,
                        time_to_success_cap=time_to_success_cap)
    table = format_table(results)
    print(table)
    if out is not None:
        out = Path(out)
        out.mkdir(parents=True, exist_ok=True)
        tmp = out / "bench.json.tmp"
        tmp.write_text(json.dumps(results, indent=1))
        tmp.replace(out / "bench.json")
        (out / "bench.md").write_text(table + "\n")
        print(f"wrote {out / 'bench.json'}")
    return results
