"""Shared machinery of the oculomotor tasks: spaces, observation, reward terms, rendering.

The task subclasses decide the start state, the target and success; the plant does the physics.
"""

from __future__ import annotations

import math
import os
from typing import Any

import gymnasium as gym
import mujoco
import numpy as np
from gymnasium import spaces

from oculomotor_env import kinematics as kin
from oculomotor_env.model import STRANDS
from oculomotor_env.plant import Plant, PlantDivergenceError

_R2D = 180.0 / math.pi

# name, size, scale (observation = value / scale), unit of the value, description
OBSERVATION_LAYOUT = (
    ("quaternion", 4, 1.0, "-", "eye orientation (w, x, y, z), eye -> head frame"),
    ("angular_velocity", 3, 1000.0, "deg/s", "eye angular velocity, head frame (x, y, z)"),
    ("gaze", 2, 50.0, "deg", "Fick (horizontal, vertical) gaze, abduction and elevation > 0"),
    ("target", 2, 50.0, "deg", "Fick (horizontal, vertical) of the target"),
    ("gaze_error", 2, 50.0, "deg", "target - gaze"),
    ("torsion", 1, 10.0, "deg", "torsion from Listing's plane, extorsion > 0"),
    ("activation", 8, 1.0, "-", "muscle activations, STRANDS order"),
    ("strand_length", 8, 1.0, "L0", "normalised fibre length (L - l_ts)/l_opt - 1"),
    ("strand_velocity", 8, 100.0, "mm/s", "strand lengthening rate"),
    ("pulley_shift", 6, 5.0, "mm", "LR and MR pulley displacement (x, y, z) from rest"),
    ("phase", 1, 1.0, "-", "time since the episode start / episode duration"),
)
OBS_BOUND = 10.0  # every scaled entry is clipped to [-10, 10] (documented)


def _layout():
    structure, start = {}, 0
    for name, size, scale, unit, desc in OBSERVATION_LAYOUT:
        structure[name] = {"slice": slice(start, start + size), "scale": scale, "unit": unit, "description": desc}
        start += size
    return structure, start


OBSERVATION_STRUCTURE, OBS_SIZE = _layout()

def _observation_table() -> str:
    rows = ["| slice | name | unit of value | scale | description |", "|---|---|---|---|---|"]
    for name, info in OBSERVATION_STRUCTURE.items():
        sl = info["slice"]
        rows.append(f"| {sl.start}:{sl.stop} | {name} | {info['unit']} | {info['scale']:g} | {info['description']} |")
    return "\n    ".join(rows)


# The spec sections both tasks share, formatted into their class docstrings (one source).
SPEC_SECTIONS = {
    "action": """**Action** (Box, float32, shape (8,)): innervations in the order below. ``action_mode="unit"``:
    [0, 1]; ``"symmetric"``: [-1, 1] mapped linearly to [0, 1] (for stable-baselines3). Values
    outside the box are clipped; a wrong shape or NaN/inf raises ``ValueError``.

    | index | strand | meaning |
    |---|---|---|
    | 0 | LR_GL | lateral rectus, global layer (rotates the globe, abducts) |
    | 1 | LR_OL | lateral rectus, orbital layer (pulls the LR pulley tube) |
    | 2 | MR_GL | medial rectus, global layer (adducts) |
    | 3 | MR_OL | medial rectus, orbital layer (pulls the MR pulley tube) |
    | 4 | SR | superior rectus |
    | 5 | IR | inferior rectus |
    | 6 | SO | superior oblique |
    | 7 | IO | inferior oblique |""",
    "observation": f"""**Observation** (Box, float32, shape ({OBS_SIZE},), each entry = value / scale, clipped to [-{OBS_BOUND:g}, {OBS_BOUND:g}];
    ``observation_mode="dict"`` returns the same entries as a Dict; ``env.unwrapped.observation_structure``
    gives the slices):

    {_observation_table()}""",
    "reward": """**Reward** (per control step; every term is in ``info`` and they sum exactly to the reward):
    ``reward_gaze = -w_gaze * gaze error (deg)``; ``reward_effort = -w_effort * sum(innervation^2)``
    (the QP's w_a term); ``reward_hold_velocity = -w_hold_velocity * eye speed (deg/s)`` while the
    gaze error is within ``hold_radius_deg``; ``reward_torsion = -w_torsion * |torsion from Listing's
    plane| (deg)``; ``reward_pulley = -w_pulley * sum over LR, MR of (pulley-insertion distance -
    its rest value)^2 (mm^2)`` (the APH invariant; off by default); ``reward_divergence =
    -w_divergence`` on the step the simulation diverges, else 0.""",
}

# Argument-table rows of the base-class arguments; each task's own rows stay in its docstring.
SPEC_SECTIONS["common_arguments"] = "\n    ".join("""| action_mode | str | "unit" | "unit" [0, 1] or "symmetric" [-1, 1] |
| observation_mode | str | "flat" | "flat" Box or "dict" |
| w_gaze | float | 1.0 | weight of the gaze error (per deg) |
| w_effort | float | 0.1 | weight of the summed squared innervation |
| w_hold_velocity | float | 0.01 | weight of the eye speed near the target (per deg/s) |
| w_torsion | float | 0.1 | weight of the torsion from Listing's plane (per deg) |
| w_pulley | float | 0.0 | weight of the APH invariant term (per mm^2) |
| w_divergence | float | 100.0 | penalty when the physics diverges |
| hold_radius_deg | float | 1.0 | gaze error below which the speed is penalised (deg) |
| params | str or None | None | plant parameter TOML (None: the packaged default) |
| render_mode | str or None | None | "rgb_array" or "human" |
| width | int | 480 | frame width (px) |
| height | int | 360 | frame height (px) |
| camera_name | str | "lateral" | "lateral" or "oblique" |""".splitlines())


def with_spec_sections(doc: str) -> str:
    """Fill the ``{action}``, ``{observation}`` and ``{reward}`` slots of a task docstring."""
    for key, text in SPEC_SECTIONS.items():
        doc = doc.replace("{" + key + "}", text)
    return doc


REWARD_TERMS = ("reward_gaze", "reward_effort", "reward_hold_velocity", "reward_torsion", "reward_pulley", "reward_divergence")


class OculomotorEnv(gym.Env):
    """Base class; see :class:`FixationEnv` and :class:`SaccadeEnv` for the specs."""

    metadata = {"render_modes": ["rgb_array", "human"], "render_fps": 50}

    def __init__(
        self,
        *,
        control_interval: float = 0.005,
        episode_duration: float = 0.5,
        action_mode: str = "unit",
        observation_mode: str = "flat",
        w_gaze: float = 1.0,
        w_effort: float = 0.1,
        w_hold_velocity: float = 0.01,
        w_torsion: float = 0.1,
        w_pulley: float = 0.0,
        w_divergence: float = 100.0,
        hold_radius_deg: float = 1.0,
        params: Any = None,
        render_mode: str | None = None,
        width: int = 480,
        height: int = 360,
        camera_name: str = "lateral",
    ):
        _check_range("control_interval", control_interval, 0.0005, 0.1)
        _check_range("episode_duration", episode_duration, 0.01, 60.0)
        for name, w in (("w_gaze", w_gaze), ("w_effort", w_effort), ("w_hold_velocity", w_hold_velocity),
                        ("w_torsion", w_torsion), ("w_pulley", w_pulley), ("w_divergence", w_divergence)):
            _check_range(name, w, 0.0, 1e6)
        _check_range("hold_radius_deg", hold_radius_deg, 0.0, 90.0)
        if action_mode not in ("unit", "symmetric"):
            raise ValueError(f"action_mode = {action_mode!r}; allowed: 'unit' ([0, 1]) or 'symmetric' ([-1, 1])")
        if observation_mode not in ("flat", "dict"):
            raise ValueError(f"observation_mode = {observation_mode!r}; allowed: 'flat' or 'dict'")
        if render_mode is not None and render_mode not in self.metadata["render_modes"]:
            raise ValueError(f"render_mode = {render_mode!r}; allowed: {self.metadata['render_modes']} or None")
        self.plant = Plant(params)
        self.n_substeps = max(1, int(round(control_interval / self.plant.dt)))
        self.control_interval = self.n_substeps * self.plant.dt
        self.max_steps = int(round(episode_duration / self.control_interval))
        self.episode_duration = self.max_steps * self.control_interval
        self.action_mode, self.observation_mode = action_mode, observation_mode
        self.weights = dict(gaze=w_gaze, effort=w_effort, hold_velocity=w_hold_velocity, torsion=w_torsion,
                            pulley=w_pulley, divergence=w_divergence)
        self.hold_radius_deg = float(hold_radius_deg)
        self.render_mode, self.width, self.height, self.camera_name = render_mode, int(width), int(height), camera_name
        if camera_name not in ("lateral", "oblique"):
            raise ValueError(f"camera_name = {camera_name!r}; allowed: 'lateral', 'oblique'")

        low = 0.0 if action_mode == "unit" else -1.0
        self.action_space = spaces.Box(low, 1.0, shape=(8,), dtype=np.float32)
        self.observation_structure = OBSERVATION_STRUCTURE
        flat = spaces.Box(-OBS_BOUND, OBS_BOUND, shape=(OBS_SIZE,), dtype=np.float32)
        if observation_mode == "flat":
            self.observation_space = flat
        else:
            self.observation_space = spaces.Dict({
                name: spaces.Box(-OBS_BOUND, OBS_BOUND, shape=(info["slice"].stop - info["slice"].start,), dtype=np.float32)
                for name, info in OBSERVATION_STRUCTURE.items()
            })
        self._scales = np.concatenate([np.full(size, scale) for _, size, scale, _, _ in OBSERVATION_LAYOUT])
        self._obs = np.zeros(OBS_SIZE)
        self.target_deg = np.zeros(2)
        self._steps = 0
        self._renderer = None
        self._viewer = None
        self.plant.reset()  # the APH invariant's reference: pulley-insertion distances at rest
        self._pulley_ref = self.plant.pulley_to_insertion_mm.copy()
        self._last_obs = None
        self._init_kwargs = {}

    # ------------------------------------------------------------------ task hooks
    def _start(self, options: dict) -> None:  # pragma: no cover - abstract
        raise NotImplementedError

    def _task_info(self, gaze_error: float, speed: float) -> dict:
        return {}

    # ------------------------------------------------------------------ gymnasium API
    def reset(self, *, seed: int | None = None, options: dict | None = None):
        super().reset(seed=seed)
        options = dict(options or {})
        self._steps = 0
        self._start(options)
        obs = self._observe()
        info = self._info(self._errors(), {k: 0.0 for k in REWARD_TERMS}, diverged=False)
        return obs, info

    def step(self, action):
        a = self._to_innervation(action)
        self.plant.set_innervation(a)
        diverged = False
        try:
            self.plant.step(self.n_substeps)
        except PlantDivergenceError:
            diverged = True
        self._steps += 1
        if diverged:
            terms = {k: 0.0 for k in REWARD_TERMS}
            terms["reward_divergence"] = -self.weights["divergence"]
            obs = self._last_obs
            err = (math.nan, math.nan, math.nan)
        else:
            obs = self._observe()
            err = self._errors()
            terms = self._reward_terms(a, err)
        reward = float(sum(terms.values()))
        truncated = (not diverged) and self._steps >= self.max_steps
        info = self._info(err, terms, diverged)
        if self.render_mode == "human":
            self.render()
        return obs, reward, diverged, truncated, info

    # ------------------------------------------------------------------ pieces
    def _to_innervation(self, action) -> np.ndarray:
        a = np.asarray(action, dtype=float)
        if a.shape != (8,):
            raise ValueError(f"action must have shape (8,) in the order {list(STRANDS)}, got shape {a.shape}")
        if not np.all(np.isfinite(a)):
            raise ValueError(f"action contains NaN or inf for {[STRANDS[i] for i in np.flatnonzero(~np.isfinite(a))]}")
        if self.action_mode == "symmetric":
            a = 0.5 * (a + 1.0)
        return np.clip(a, 0.0, 1.0)

    @property
    def target_deg(self) -> np.ndarray:
        """Fick (horizontal, vertical) of the target, deg."""
        return self._target_deg

    @target_deg.setter
    def target_deg(self, value) -> None:
        self._target_deg = np.asarray(value, dtype=float)
        self._target_dir = kin.gaze_direction(kin.listing_quat(*self._target_deg))  # once per target

    def _errors(self) -> tuple[float, float, float]:
        """(gaze error deg, eye speed deg/s, torsion deg)."""
        p = self.plant
        err = math.degrees(math.acos(max(-1.0, min(1.0, float(p.gaze_direction @ self._target_dir)))))
        return err, p.eye_speed_deg_s, p.torsion_deg

    def _reward_terms(self, a: np.ndarray, err) -> dict:
        gaze_error, speed, torsion = err
        w = self.weights
        hold = gaze_error <= self.hold_radius_deg
        pulley = float(np.sum((self.plant.pulley_to_insertion_mm - self._pulley_ref) ** 2)) if w["pulley"] else 0.0
        return {
            "reward_gaze": -w["gaze"] * gaze_error,
            "reward_effort": -w["effort"] * float(a @ a),
            "reward_hold_velocity": -w["hold_velocity"] * speed if hold else 0.0,
            "reward_torsion": -w["torsion"] * abs(torsion),
            "reward_pulley": -w["pulley"] * pulley,
            "reward_divergence": 0.0,
        }

    def _observe(self):
        p, o = self.plant, self._obs
        S = OBSERVATION_STRUCTURE
        fick = p.fick_deg
        o[S["quaternion"]["slice"]] = p.quaternion
        o[S["angular_velocity"]["slice"]] = p.angular_velocity_deg_s
        o[S["gaze"]["slice"]] = fick[:2]
        o[S["target"]["slice"]] = self.target_deg
        o[S["gaze_error"]["slice"]] = self.target_deg - fick[:2]
        o[S["torsion"]["slice"]] = p.torsion_deg
        o[S["activation"]["slice"]] = p.activation
        o[S["strand_length"]["slice"]] = p.normalized_fiber_length - 1.0
        o[S["strand_velocity"]["slice"]] = p.strand_velocity_mm_s
        o[S["pulley_shift"]["slice"]] = p.pulley_shift_mm.ravel()
        o[S["phase"]["slice"]] = self._steps / self.max_steps
        flat = np.clip(o / self._scales, -OBS_BOUND, OBS_BOUND).astype(np.float32)
        self._last_obs = flat if self.observation_mode == "flat" else self._as_dict(flat)
        return self._last_obs

    @staticmethod
    def _as_dict(flat: np.ndarray) -> dict:
        return {name: flat[info["slice"]].copy() for name, info in OBSERVATION_STRUCTURE.items()}

    def _info(self, err, terms: dict, diverged: bool) -> dict:
        gaze_error, speed, torsion = err
        p = self.plant
        info = {
            **terms,
            "gaze_error_deg": gaze_error,
            "eye_speed_deg_s": speed,
            "torsion_deg": torsion,
            "gaze_deg": p.fick_deg[:2],
            "target_deg": self.target_deg.copy(),
            "innervation": p.innervation,
            "activation": p.activation,
            "tension_g": p.tension_g,
            "pulley_shift_mm": p.pulley_shift_mm,
            "pulley_to_insertion_mm": p.pulley_to_insertion_mm,
            "time_s": self._steps * self.control_interval,
            "diverged": diverged,
        }
        info.update(self._task_info(gaze_error, speed))
        return info

    # ------------------------------------------------------------------ rendering
    def render(self):
        if self.render_mode is None:
            gym.logger.warn("render() called without a render_mode; pass render_mode='rgb_array' or 'human'")
            return None
        if self.render_mode == "human":
            return self._render_human()
        return self._render_rgb()

    def _color_strands(self) -> None:
        m, act = self.plant.model, self.plant.activation
        for i, t in enumerate(self.plant._strand_tendon):
            a = float(act[i])
            m.tendon_rgba[t] = [0.55 + 0.45 * a, 0.55 * (1 - a), 0.6 * (1 - a), 1.0]  # grey-pink -> red

    def _render_rgb(self) -> np.ndarray:
        if self._renderer is None:
            self._renderer = mujoco.Renderer(self.plant.model, self.height, self.width)
        self._color_strands()
        r = self._renderer
        r.update_scene(self.plant.data, camera=self.camera_name)
        scn = r.scene
        if scn.ngeom < scn.maxgeom:  # the target: a small sphere 40 mm along the target's line of sight
            pos = self._target_dir * 0.04
            mujoco.mjv_initGeom(scn.geoms[scn.ngeom], mujoco.mjtGeom.mjGEOM_SPHERE, np.array([0.0015, 0, 0]),
                                pos, np.eye(3).ravel(), np.array([0.1, 0.9, 0.2, 1.0], dtype=np.float32))
            scn.ngeom += 1
        return r.render().copy()

    def _render_human(self):
        if not (os.environ.get("DISPLAY") or os.environ.get("WAYLAND_DISPLAY")):
            raise RuntimeError("render_mode='human' needs a display (DISPLAY or WAYLAND_DISPLAY); "
                               "use render_mode='rgb_array' on a headless machine")
        if self._viewer is None:
            import mujoco.viewer

            self._viewer = mujoco.viewer.launch_passive(self.plant.model, self.plant.data)
        self._color_strands()
        self._viewer.sync()
        return None

    def close(self):
        if self._renderer is not None:
            self._renderer.close()
            self._renderer = None
        if self._viewer is not None:
            self._viewer.close()
            self._viewer = None

    # ------------------------------------------------------------------ pickling: state included
    def __getstate__(self):
        return {
            "kwargs": self._init_kwargs,
            "plant_state": self.plant.get_state(),
            "rng": self.np_random.bit_generator.state if self._np_random is not None else None,
            "task": self._task_state(),
            "steps": self._steps,
            "target": self.target_deg.copy(),
            "last_obs": self._last_obs,
        }

    def __setstate__(self, state):
        self.__init__(**state["kwargs"])
        self.plant.set_state(state["plant_state"])
        if state["rng"] is not None:
            self.np_random  # creates the generator
            self._np_random.bit_generator.state = state["rng"]
        self._steps = state["steps"]
        self.target_deg = state["target"]
        self._last_obs = state["last_obs"]
        self._set_task_state(state["task"])

    def _task_state(self) -> dict:
        return {}

    def _set_task_state(self, state: dict) -> None:
        pass


def _check_range(name: str, value, lo: float, hi: float) -> None:
    try:
        ok = math.isfinite(float(value)) and lo <= float(value) <= hi
    except (TypeError, ValueError):
        ok = False
    if not ok:
        raise ValueError(f"{name} = {value!r} is outside [{lo:g}, {hi:g}]")
