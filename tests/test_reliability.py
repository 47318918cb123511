"""Issue 13: reliability and security (no hang, no silent wrong result, no code from agent files)."""

from __future__ import annotations

import numpy as np
import pytest

from oculomotor_env import ParameterError, Plant
from oculomotor_env.params import load_params


# ------------------------------------------------------------------ item 1: degenerate geometry
@pytest.mark.parametrize(
    "overrides, names",
    [
        ({"muscles.LR.pulley": [-34.0, 13.0, 0.6]}, ["muscles.LR.origin", "muscles.LR.pulley"]),  # pulley on origin
        ({"muscles.LR.insertion": [-34.0, 13.0, 0.6]}, ["muscles.LR.origin", "muscles.LR.insertion"]),
        ({"muscles.SR.pulley": [7.6, 0.0, 10.4]}, ["muscles.SR.pulley", "muscles.SR.insertion"]),
        ({"muscles.SR.pulley": [1.0, 1.0, 1.0]}, ["muscles.SR.pulley", "globe.radius"]),  # inside the globe
        ({"muscles.MR.pulley": [-5.0, 12.0, 0.1]}, ["muscles.MR.pulley", "pulleys.MR.radius"]),  # tube wall in the globe
        ({"muscles.IO.insertion": [-14.0, -14.0, 0.0]}, ["muscles.IO.insertion", "globe.radius"]),  # off the sphere
        ({"globe.radius": 6.0}, ["insertion", "globe.radius"]),
        ({"muscles.MR.pulley": [-20.0, 0.0, 0.1]}, ["muscles.MR.pulley", "visual (x) axis"]),
        ({"muscles.SR.origin": [20.0, 3.0, 14.0]}, ["muscles.SR.origin", "turns by"]),  # path folds back
    ],
)
def test_degenerate_geometry_is_a_named_parameter_error(overrides, names):
    with pytest.raises(ParameterError) as err:
        Plant(overrides=overrides)
    for n in names:
        assert n in str(err.value)


def test_default_geometry_passes_and_builds():
    plant = Plant(overrides={"muscles.LR.insertion": [6.5, -10.1, 0.5]})  # small, plausible change
    plant.step(10)
    assert np.isfinite(plant.get_state()).all()


def test_numpy_scalars_are_accepted_as_parameter_values():
    p = load_params(overrides={"globe.mass": np.float32(7.5), "pulleys.LR.outer_prestrain": np.float64(0.3)})
    assert p.get("globe.mass").value == pytest.approx(7.5)
    assert type(p.raw["globe"]["mass"]["value"]) is float


def test_unreadable_parameter_files_are_named_errors(tmp_path):
    bad = tmp_path / "latin1.toml"
    bad.write_bytes("# caf\xe9\n".encode("latin-1"))
    with pytest.raises(ParameterError, match="latin1.toml: not a UTF-8 text file"):
        load_params(bad)
    with pytest.raises(ParameterError, match="is a directory"):
        load_params(tmp_path)
    with pytest.raises(ParameterError, match="cannot read"):
        load_params(tmp_path / "missing.toml")


# ------------------------------------------------------------------ item 9: Plant.step(n)
@pytest.mark.parametrize("n", [0, -5, 2.5, True, "3", None, np.float64(2.0)])
def test_plant_step_rejects_bad_counts_without_stepping(n):
    plant = Plant()
    state = plant.get_state()
    with pytest.raises(ValueError, match="n must be an integer number of steps >= 1"):
        plant.step(n)
    assert np.array_equal(plant.get_state(), state)
    plant.step(np.int64(3))  # numpy integers are fine
    assert plant.time == pytest.approx(3 * plant.dt)


# ------------------------------------------------------------------ item 2: the time limit follows the env
def _episode_length(env, seed=0):
    env.reset(seed=seed)
    n = 0
    while True:
        n += 1
        _, _, terminated, truncated, _ = env.step(np.zeros(env.action_space.shape, dtype=env.action_space.dtype))
        if terminated or truncated:
            assert truncated and not terminated
            return n


@pytest.mark.parametrize("env_id, default_steps", [("Oculomotor/Fixation-v0", 100), ("Oculomotor/Saccade-v0", 80)])
@pytest.mark.parametrize("kwargs, steps", [({}, None), ({"episode_duration": 1.0}, 200),
                                           ({"episode_duration": 0.3, "control_interval": 0.01}, 30)])
def test_gym_make_time_limit_follows_episode_duration(env_id, default_steps, kwargs, steps):
    import gymnasium as gym

    steps = steps or default_steps
    env = gym.make(env_id, **kwargs)
    assert env.spec.max_episode_steps == steps
    assert _episode_length(env) == steps
    # an explicit, shorter max_episode_steps still wins
    assert _episode_length(gym.make(env_id, max_episode_steps=7, **kwargs)) == 7


@pytest.mark.parametrize("mode", ["vector_entry_point", "sync"])
def test_make_vec_time_limit_follows_episode_duration(mode):
    import gymnasium as gym

    venv = gym.make_vec("Oculomotor/Saccade-v0", num_envs=2, vectorization_mode=mode, episode_duration=0.6)
    venv.reset(seed=0)
    zeros = np.zeros(venv.action_space.shape, dtype=venv.action_space.dtype)
    for n in range(1, 200):
        _, _, term, trunc, _ = venv.step(zeros)
        if trunc.any() or term.any():
            break
    assert n == 120 and trunc.all() and not term.any()
    venv.close()


@pytest.mark.parametrize("vec", ["dummy", "batched"])
def test_train_env_kwargs_time_limit(vec):
    pytest.importorskip("stable_baselines3")
    from training.train import make_envs, parse_env_kwargs

    kwargs = parse_env_kwargs(["episode_duration=0.6"])
    venv = make_envs("Oculomotor/Saccade-v0", kwargs, 2, seed=0, vec=vec)
    venv.reset()
    zeros = np.zeros((2, *venv.action_space.shape), dtype=venv.action_space.dtype)
    for n in range(1, 200):
        _, _, dones, infos = venv.step(zeros)
        if dones.any():
            break
    assert n == 120 and dones.all() and all(i.get("TimeLimit.truncated") for i in infos)
    venv.close()


def test_evaluate_time_limit_follows_episode_duration():
    from oculomotor_env.analysis.evaluate import make_policy, run_trajectory

    pol, env, *_ = make_policy("random", "saccade", 0, {"episode_duration": 1.0})
    traj = run_trajectory(env, pol, 0, None)
    assert traj["time_ms"][-1] == pytest.approx(1000.0)
