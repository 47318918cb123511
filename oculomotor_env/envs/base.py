"""Shared machinery of the oculomotor tasks: spaces, observation, reward terms, rendering.

The task subclasses decide the start state, the target and success; the plant does the physics.
"""

from __future__ import annotations

import math
import os
import sys
from collections import OrderedDict
from typing import Any

import gymnasium as gym
import mujoco
import numpy as np
from gymnasium import spaces

from oculomotor_env import kinematics as kin
from oculomotor_env.model import READOUT_SENSORS, STRANDS
from oculomotor_env.plant import Plant, PlantDivergenceError
from oculomotor_env.units import GF

_R2D = 180.0 / math.pi
_INV_GF = 1.0 / GF
_fwd_actuation = mujoco.mj_fwdActuation
_asin, _atan2, _acos, _sqrt = math.asin, math.atan2, math.acos, math.sqrt

def observation_layout(n_strands: int = 8, pulleys: tuple[str, ...] = ("LR", "MR")) -> tuple:
    """(name, size, scale (observation = value / scale), unit of the value, description) per entry,
    for a plant of ``n_strands`` strands and pulley tubes ``pulleys`` (the default plant: 8 and LR, MR;
    the four_recti variant: 10 and LR, MR, SR, IR)."""
    return (
        ("quaternion", 4, 1.0, "-", "eye orientation (w, x, y, z), eye -> head frame"),
        ("angular_velocity", 3, 1000.0, "deg/s", "eye angular velocity, head frame (x, y, z)"),
        ("gaze", 2, 50.0, "deg", "Fick (horizontal, vertical) gaze, abduction and elevation > 0"),
        ("target", 2, 50.0, "deg", "Fick (horizontal, vertical) of the target"),
        ("gaze_error", 2, 50.0, "deg", "target - gaze"),
        ("torsion", 1, 10.0, "deg", "torsion from Listing's plane, extorsion > 0"),
        ("activation", n_strands, 1.0, "-", "muscle activations, STRANDS order"),
        ("strand_length", n_strands, 1.0, "L0", "normalised fibre length (L - l_ts)/l_opt - 1"),
        ("strand_velocity", n_strands, 100.0, "mm/s", "strand lengthening rate"),
        ("pulley_shift", 3 * len(pulleys), 5.0, "mm", f"{' and '.join(pulleys)} pulley displacement (x, y, z) from rest"),
        ("phase", 1, 1.0, "-", "time since the episode start / episode duration"),
    )


OBSERVATION_LAYOUT = observation_layout()
OBS_BOUND = 10.0  # every scaled entry is clipped to [-10, 10] (documented)


def _layout(layout: tuple = OBSERVATION_LAYOUT):
    structure, start = {}, 0
    for name, size, scale, unit, desc in layout:
        structure[name] = {"slice": slice(start, start + size), "scale": scale, "unit": unit, "description": desc}
        start += size
    return structure, start


OBSERVATION_STRUCTURE, OBS_SIZE = _layout()
# slices of the hot path, from the layout (one source)
(_O_QUAT, _O_OMEGA, _O_GAZE, _O_TARGET, _O_ERR, _O_TORSION, _O_ACT, _O_LEN, _O_VEL, _O_PULLEY,
 _O_PHASE) = (OBSERVATION_STRUCTURE[name]["slice"] for name, *_ in OBSERVATION_LAYOUT)
# _observe writes entries 7:14 (gaze .. torsion) as one block and the phase at the end
assert (_O_GAZE.start, _O_TORSION.stop, _O_PHASE.start, OBS_SIZE) == (7, 14, 44, 45), "update _observe"

def _observation_table() -> str:
    rows = ["| slice | name | unit of value | scale | description |", "|---|---|---|---|---|"]
    for name, info in OBSERVATION_STRUCTURE.items():
        sl = info["slice"]
        rows.append(f"| {sl.start}:{sl.stop} | {name} | {info['unit']} | {info['scale']:g} | {info['description']} |")
    return "\n    ".join(rows)


# The spec sections both tasks share, formatted into their class docstrings (one source).
SPEC_SECTIONS = {
    "action": """**Action** (Box, float32, shape (8,)): innervations in the order below. ``action_mode="unit"``:
    [0, 1]; ``"symmetric"``: [-1, 1] mapped linearly to [0, 1] (a zero output commands 0.5);
    ``"rectified"``: [-1, 1], innervation max(x, 0) (a zero output, and every negative one, is silence:
    a Gaussian policy centred at 0 starts near zero effort). Values
    outside the box are clipped; a wrong shape or NaN/inf raises ``ValueError``. With
    ``variant="four_recti"`` the shape is (10,): SR and IR split like LR and MR (SR_GL, SR_OL,
    IR_GL, IR_OL in place of SR, IR; ``plant.strand_names`` gives the order); with
    ``variant="lr_compartments"`` it is (10,) too: the LR's superior and inferior compartments, each
    with its GL and OL (LR_GLS, LR_OLS, LR_GLI, LR_OLI in place of LR_GL, LR_OL).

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
    ``observation_mode="dict"`` returns the same entries as a Dict, in this order (``FlattenObservation``
    of it is the flat observation); ``env.unwrapped.observation_structure``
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
SPEC_SECTIONS["common_arguments"] = "\n    ".join("""| action_mode | str | "unit" | "unit" [0, 1], "symmetric" [-1, 1] (0 commands 0.5) or "rectified" [-1, 1] (max(x, 0): 0 commands silence) |
| observation_mode | str | "flat" | "flat" Box or "dict" |
| w_gaze | float | 1.0 | weight of the gaze error (per deg) |
| w_effort | float | 0.1 | weight of the summed squared innervation |
| w_hold_velocity | float | 0.01 | weight of the eye speed near the target (per deg/s) |
| w_torsion | float | 0.1 | weight of the torsion from Listing's plane (per deg) |
| w_pulley | float | 0.0 | weight of the APH invariant term (per mm^2) |
| w_divergence | float | 100.0 | penalty when the physics diverges |
| hold_radius_deg | float | 1.0 | gaze error below which the speed is penalised (deg) |
| motor_noise | float | 0.0 | signal-dependent noise on the innervation, in [0, 1]: the plant receives clip(u + motor_noise * u * N(0, 1), 0, 1) per strand and control step (standard deviation proportional to the innervation, Harris & Wolpert 1998), drawn from the env's ``np_random``; the reward's effort term and ``info["innervation"]`` are the commanded u, ``info["innervation_applied"]`` (present only when > 0) what reached the plant; 0: no draws, today's behaviour bit for bit |
| params | str or None | None | plant parameter TOML (None: the packaged default) |
| plant_overrides | dict or None | None | ``{"dotted.path": value}`` plant parameter replacements in the file's units, validated like the file (e.g. ``{"layers.coupling_stiffness": 0.0}``, range [0, 100] gf/mm) |
| variant | str | "horizontal" | the plant: "horizontal" (LR and MR bilaminar, 8 innervations), "four_recti" (SR and IR bilaminar too: 10 innervations LR_GL, LR_OL, MR_GL, MR_OL, SR_GL, SR_OL, IR_GL, IR_OL, SO, IO; the observation's activation, strand and pulley entries grow to 10, 10, 10 and 12) or "lr_compartments" (the LR in superior and inferior compartments: 10 innervations LR_GLS, LR_OLS, LR_GLI, LR_OLI, MR_GL, MR_OL, SR, IR, SO, IO; activation and strand entries grow to 10) |
| condition | str, list or None | None | a palsy or a surgery: a name from oculomotor_env/params/conditions.toml ("abducens_palsy_complete", "mr_recession_6mm", ...), a Condition or Surgery of oculomotor_env.conditions, or a list of them; None: healthy |
| render_mode | str or None | None | "rgb_array", or "human" where a display is available |
| width | int | 480 | frame width (px) |
| height | int | 360 | frame height (px) |
| camera_name | str | "lateral" | "lateral" or "oblique" |""".splitlines())


def with_spec_sections(doc: str) -> str:
    """Fill the ``{action}``, ``{observation}`` and ``{reward}`` slots of a task docstring."""
    for key, text in SPEC_SECTIONS.items():
        doc = doc.replace("{" + key + "}", text)
    return doc


MOTOR_NOISE_MAX = 1.0  # the coefficient of variation of the innervation noise (documented range [0, 1])

#: The action mappings: innervation = a (unit, on [0, 1]); (a + 1) / 2 (symmetric, on [-1, 1]); max(a, 0)
#: (rectified, on [-1, 1]); every one clipped to [0, 1].
ACTION_MODES = ("unit", "symmetric", "rectified")


def innervation_to_action(u: np.ndarray, mode: str) -> np.ndarray:
    """The action that commands innervation ``u`` (in [0, 1]) under ``mode``: the inverse of the mapping
    on [0, 1] (for the QP as a policy and for imitation datasets)."""
    return 2.0 * np.asarray(u, dtype=float) - 1.0 if mode == "symmetric" else np.asarray(u, dtype=float)


def action_to_innervation(a: np.ndarray, mode: str) -> np.ndarray:
    """The innervation an action commands under ``mode`` (the env's mapping, clipped to [0, 1])."""
    a = np.asarray(a, dtype=float)
    return np.clip((a + 1.0) * 0.5 if mode == "symmetric" else a, 0.0, 1.0)


REWARD_TERMS = ("reward_gaze", "reward_effort", "reward_hold_velocity", "reward_torsion", "reward_pulley", "reward_divergence")


# ---------------------------------------------------------------------- shared scalar math
# One implementation for the single env and the batched vector env (envs/vector.py), on plain
# Python floats, so that both compute bit-identical observations and rewards.

def gaze_error_deg(g, t) -> float:
    """Angle between the line of sight ``g`` and the target direction ``t`` (unit 3-vectors), deg."""
    return math.acos(max(-1.0, min(1.0, g[0] * t[0] + g[1] * t[1] + g[2] * t[2]))) * _R2D


def reward_terms(w: dict, hold_radius_deg: float, err, effort: float, pulley: float) -> tuple:
    """The six reward terms in REWARD_TERMS order (see the spec's Reward section)."""
    gaze_error, speed, torsion = err
    return (
        -w["gaze"] * gaze_error,
        -w["effort"] * effort,
        -w["hold_velocity"] * speed if gaze_error <= hold_radius_deg else 0.0,
        -w["torsion"] * abs(torsion),
        -w["pulley"] * pulley,
        0.0,
    )


def effort(a) -> float:
    """Sum of squared innervations, accumulated in STRANDS order (the batched env does the same)."""
    total = 0.0
    for x in a.tolist():
        total += x * x
    return total


def distance_mm(x, lo: int, hi: int) -> float:
    """Distance (mm) between the points x[lo:lo+3] and x[hi:hi+3] (metres), summed in x, y, z order."""
    dx, dy, dz = x[lo] - x[hi], x[lo + 1] - x[hi + 1], x[lo + 2] - x[hi + 2]
    return math.sqrt(dx * dx + dy * dy + dz * dz) * 1e3


def sum_terms(values) -> float:
    g, e, hv, t, p, d = values
    return g + e + hv + t + p + d


def has_display() -> bool:
    """Whether an on-screen window can open: not Linux, or Linux with DISPLAY or WAYLAND_DISPLAY set."""
    if not sys.platform.startswith("linux"):
        return True
    return bool(os.environ.get("DISPLAY") or os.environ.get("WAYLAND_DISPLAY"))


def color_strands(model: mujoco.MjModel, tendons, activation) -> None:
    """Colour each strand's tendon by its muscle's activation: grey-pink (0) to red (1)."""
    for t, a in zip(tendons, np.asarray(activation, dtype=float).tolist()):
        model.tendon_rgba[t] = [0.55 + 0.45 * a, 0.55 * (1 - a), 0.6 * (1 - a), 1.0]


def add_target_dot(scene, pos) -> None:
    """A small green sphere at ``pos`` (m, world frame) in a rendering scene, if it has room."""
    if scene.ngeom < scene.maxgeom:
        mujoco.mjv_initGeom(scene.geoms[scene.ngeom], mujoco.mjtGeom.mjGEOM_SPHERE, np.array([0.0015, 0, 0]),
                            np.asarray(pos, dtype=float), np.eye(3).ravel(), np.array([0.1, 0.9, 0.2, 1.0], dtype=np.float32))
        scene.ngeom += 1


def available_render_modes() -> list[str]:
    """The render modes that work here: "rgb_array" (offscreen, EGL on a headless Linux), and
    "human" where a display is (:func:`has_display`)."""
    return ["rgb_array"] + (["human"] if has_display() else [])


class OculomotorEnv(gym.Env):
    """Base class; see :class:`FixationEnv`, :class:`SaccadeEnv` and :class:`PursuitEnv` for the specs."""

    # Task hooks for a moving target (PursuitEnv): observation entries appended after the phase
    # (rows as in observation_layout), a method filling them in ``_observe`` (before scaling), and
    # whether the hold-velocity term penalises the eye's speed relative to the target
    # (``self._slip_speed``, set by that method) instead of its speed. None, (), False: the static tasks.
    _task_layout: tuple = ()
    _observe_task = None
    _hold_relative = False

    # Every mode the env implements: gym.make reads the class's, so "human" reaches __init__, which
    # refuses it in one line without a display (rather than Gymnasium swapping in its pygame
    # HumanRendering, which fails at the first step). An instance lists only the modes that work on
    # this machine, since Gymnasium's check_env makes the env again in each mode it lists.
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
        plant_overrides: dict | None = None,
        variant: str = "horizontal",
        condition=None,
        motor_noise: float = 0.0,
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
        if action_mode not in ACTION_MODES:
            raise ValueError(f"action_mode = {action_mode!r}; allowed: 'unit' ([0, 1]), 'symmetric' ([-1, 1] linearly "
                             "to [0, 1]) or 'rectified' ([-1, 1], innervation max(x, 0))")
        if observation_mode not in ("flat", "dict"):
            raise ValueError(f"observation_mode = {observation_mode!r}; allowed: 'flat' or 'dict'")
        self.metadata = {**type(self).metadata, "render_modes": available_render_modes()}
        if render_mode == "human" and not has_display():
            raise ValueError("render_mode = 'human' needs a display (DISPLAY or WAYLAND_DISPLAY); "
                             "use render_mode='rgb_array' on a headless machine")
        if render_mode is not None and render_mode not in self.metadata["render_modes"]:
            raise ValueError(f"render_mode = {render_mode!r}; allowed: {self.metadata['render_modes']} or None")
        for name, px in (("width", width), ("height", height)):
            if isinstance(px, bool) or not isinstance(px, (int, np.integer)) or not 1 <= px <= 8192:
                raise ValueError(f"{name} = {px!r}; need an integer number of pixels in [1, 8192]")
        _check_range("motor_noise", motor_noise, 0.0, MOTOR_NOISE_MAX)
        self.motor_noise = float(motor_noise)
        if plant_overrides is not None and not isinstance(plant_overrides, dict):
            raise ValueError(f"plant_overrides = {plant_overrides!r}; need a dict {{'dotted.path': value}} or None")
        self.plant = Plant(params, overrides=plant_overrides or None, variant=variant, condition=condition)
        self.variant = variant
        ns, pulleys = self.plant.n_strands, self.plant.layered
        self._n = ns  # strands (8; 10 for four_recti)
        self._action_shape = (ns,)
        layout = OBSERVATION_LAYOUT if self.plant.n_strands == 8 and len(pulleys) == 2 else observation_layout(ns, pulleys)
        layout = layout + self._task_layout if self._task_layout else layout
        structure, obs_size = (OBSERVATION_STRUCTURE, OBS_SIZE) if layout is OBSERVATION_LAYOUT else _layout(layout)
        self._o_act, self._o_pulley = structure["activation"]["slice"], structure["pulley_shift"]["slice"]
        self._o_gaze, self._o_phase = structure["gaze"]["slice"], structure["phase"]["slice"].start
        self._n_pulleys = len(pulleys)
        self.n_substeps = physics_steps("control_interval", control_interval, self.plant.dt)
        self.control_interval = self.n_substeps * self.plant.dt
        self.max_steps = int(round(episode_duration / self.control_interval))
        if self.max_steps < 1:
            raise ValueError(f"episode_duration = {episode_duration!r} s is shorter than one control interval "
                             f"({self.control_interval:g} s); need episode_duration >= control_interval")
        self.episode_duration = self.max_steps * self.control_interval
        self.action_mode, self.observation_mode = action_mode, observation_mode
        self.weights = dict(gaze=w_gaze, effort=w_effort, hold_velocity=w_hold_velocity, torsion=w_torsion,
                            pulley=w_pulley, divergence=w_divergence)
        self.hold_radius_deg = float(hold_radius_deg)
        self.render_mode, self.width, self.height, self.camera_name = render_mode, int(width), int(height), camera_name
        if camera_name not in ("lateral", "oblique"):
            raise ValueError(f"camera_name = {camera_name!r}; allowed: 'lateral', 'oblique'")

        low = 0.0 if action_mode == "unit" else -1.0
        self.action_space = spaces.Box(low, 1.0, shape=(ns,), dtype=np.float32)
        self.observation_structure = structure
        flat = spaces.Box(-OBS_BOUND, OBS_BOUND, shape=(obs_size,), dtype=np.float32)
        if observation_mode == "flat":
            self.observation_space = flat
        else:
            # an OrderedDict keeps the flat observation's order (a plain dict is sorted by name), so
            # that FlattenObservation of this space gives the flat observation back entry for entry
            self.observation_space = spaces.Dict(OrderedDict(
                (name, spaces.Box(-OBS_BOUND, OBS_BOUND, shape=(info["slice"].stop - info["slice"].start,),
                                  dtype=np.float32))
                for name, info in structure.items()
            ))
        self._scales = np.concatenate([np.full(size, scale) for _, size, scale, _, _ in layout])
        self._inv_scales = 1.0 / self._scales
        self._obs = np.zeros(obs_size)  # raw values (user units), filled in place each step
        self._symmetric = action_mode == "symmetric"
        self._flat = observation_mode == "flat"
        # index arrays into MjData for the hot path (the plant's own bookkeeping)
        pl = self.plant
        self._has_act = pl._has_act
        d = pl.data  # views into MjData, cached: attribute access costs as much as the arithmetic
        self._ctrl_n = d.ctrl[:ns]
        self._m, self._d = pl.model, d
        self._low = float(low)
        self._rectified = action_mode == "rectified"
        self._k2_gf, self._slack, self._visc_gf = pl._passive_k2_gf, pl._passive_slack, pl._damping_gf
        self._setup_gather()
        self._gaze_dir, self._speed, self._torsion = (1.0, 0.0, 0.0), 0.0, 0.0
        self.target_deg = np.zeros(2)
        self._steps = 0
        self._renderer = None
        self._viewer = None
        self.plant.reset()  # the APH invariant's reference: pulley-insertion distances at rest
        self._pulley_ref = self.plant.pulley_to_insertion_mm.copy()
        self._p2i, self._cat = self._pulley_ref.copy(), np.concatenate(self._views_single)
        self._last_obs = None
        self._init_kwargs = {}

    # ------------------------------------------------------------------ Gymnasium MuJoCo conventions
    @property
    def frame_skip(self) -> int:
        """Physics steps per ``step`` (``MujocoEnv.frame_skip``): ``control_interval / plant.dt``."""
        return self.n_substeps

    @property
    def dt(self) -> float:
        """Seconds of simulated time per ``step`` (``MujocoEnv.dt`` = ``model.opt.timestep * frame_skip``)."""
        return float(self.plant.model.opt.timestep) * self.n_substeps

    @property
    def model(self) -> mujoco.MjModel:
        """The plant's ``mujoco.MjModel`` (``MujocoEnv.model``); the same object as ``plant.model``."""
        return self.plant.model

    @property
    def data(self) -> mujoco.MjData:
        """The plant's ``mujoco.MjData`` (``MujocoEnv.data``); the same object as ``plant.data``."""
        return self.plant.data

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
        info = self._info(self._errors(), (0.0,) * len(REWARD_TERMS), diverged=False)
        return obs, info

    def step(self, action):
        # The hot path: index arrays and scale factors are precomputed in __init__; MuJoCo computes
        # the readouts as sensors, so the observation is one gather from MjData plus a few scalars
        # (each numpy call costs about a microsecond here, as much as the arithmetic on 8 floats).
        if self._last_obs is None:
            raise RuntimeError("step() before reset(): call env.reset() first")
        a = self._to_innervation(action)
        applied = a if not self.motor_noise else self._noisy(a)
        self._ctrl_n[:] = applied
        try:
            self.plant.step(self.n_substeps)
        except PlantDivergenceError:
            return self._diverged_step(a, applied)
        self._steps += 1
        obs = self._observe()
        g, t = self._gaze_dir, self._target_dir_list
        c = g[0] * t[0] + g[1] * t[1] + g[2] * t[2]  # gaze_error_deg, inline
        gaze_error = _acos(max(-1.0, min(1.0, c))) * _R2D
        speed, torsion = self._speed, self._torsion
        w = self.weights
        terms = (
            -w["gaze"] * gaze_error,
            -w["effort"] * effort(a),
            -w["hold_velocity"] * (self._slip_speed if self._hold_relative else speed)
            if gaze_error <= self.hold_radius_deg else 0.0,
            -w["torsion"] * abs(torsion),
            -w["pulley"] * self._pulley_term() if w["pulley"] else -w["pulley"] * 0.0,
            0.0,
        )
        tg, te, th, tt, tp, td = terms
        reward = tg + te + th + tt + tp + td  # sum_terms, in its order
        info = self._info((gaze_error, speed, torsion), terms, False, a)
        if applied is not a:
            info["innervation_applied"] = applied
        if self.render_mode == "human":
            self.render()
        return obs, reward, False, self._steps >= self.max_steps, info

    def _diverged_step(self, a: np.ndarray, applied: np.ndarray):
        """The step on which the physics diverged: the last good observation, the divergence penalty."""
        self._steps += 1
        terms = (0.0, 0.0, 0.0, 0.0, 0.0, -self.weights["divergence"])
        reward = sum_terms(terms)
        info = self._info((math.nan, math.nan, math.nan), terms, True, a)
        if applied is not a:
            info["innervation_applied"] = applied
        if self.render_mode == "human":
            self.render()
        return self._last_obs, reward, True, False, info

    # ------------------------------------------------------------------ pieces
    def _to_innervation(self, action) -> np.ndarray:
        if type(action) is np.ndarray and action.dtype.kind == "f" and action.shape == self._action_shape:
            a, x = None, action.tolist()  # the common case: plain floats, one array at the end
        else:
            if type(action) is not np.ndarray or action.dtype.kind != "f":
                check_real_action(action)
            a = np.array(action, dtype=float)  # a copy: the caller's array is never modified
            if a.shape != (self._n,):
                raise ValueError(f"action must have shape ({self._n},) in the order {list(self.plant.strand_names)}, "
                                 f"got shape {a.shape}")
            x = a.tolist()
        total = sum(x)  # NaN if any entry is NaN
        if self._low <= min(x) and max(x) <= 1.0 and total == total:
            # inside the box (so finite): the clip to [0, 1] below would change nothing but the rectified
            # mode's negative entries; the mappings in plain floats are the array forms' IEEE operations
            if self._symmetric:
                return np.array([(v + 1.0) * 0.5 for v in x])
            if self._rectified:
                return np.array([v if v >= 0.0 else 0.0 for v in x])  # np.maximum(a, 0.0), -0.0 kept
            return np.array(action, dtype=float) if a is None else a  # a copy: the caller's array is never modified
        if a is None:
            a = np.array(x)
        if not np.isfinite(a).all():  # (not a @ a: that overflows, with a warning, for huge finite values)
            names = self.plant.strand_names
            raise ValueError(f"action contains NaN or inf for {[names[i] for i in np.flatnonzero(~np.isfinite(a))]}")
        if self._symmetric:
            a += 1.0
            a *= 0.5
        np.maximum(a, 0.0, out=a)
        return np.minimum(a, 1.0, out=a)

    def _noisy(self, a: np.ndarray) -> np.ndarray:
        """Signal-dependent noise (Harris & Wolpert 1998): u + motor_noise * u * N(0, 1), clipped to [0, 1]."""
        noisy = a + self.motor_noise * a * self.np_random.standard_normal(a.shape)
        np.maximum(noisy, 0.0, out=noisy)
        return np.minimum(noisy, 1.0, out=noisy)

    @property
    def target_deg(self) -> np.ndarray:
        """Fick (horizontal, vertical) of the target, deg."""
        return self._target_deg

    @target_deg.setter
    def target_deg(self, value) -> None:
        self._target_deg = np.asarray(value, dtype=float)
        self._target_dir = kin.gaze_direction(kin.listing_quat(*self._target_deg))  # once per target
        self._target_list, self._target_dir_list = self._target_deg.tolist(), self._target_dir.tolist()

    def _errors(self) -> tuple[float, float, float]:
        """(gaze error deg, eye speed deg/s, torsion deg), from the readouts of the last _observe."""
        return gaze_error_deg(self._gaze_dir, self._target_dir_list), self._speed, self._torsion

    def _pulley_term(self) -> float:
        """The APH invariant term's sum over the bilaminar recti of (distance - rest)^2, mm^2."""
        return sum(d * d for d in (self._p2i - self._pulley_ref).tolist())

    def _reward_terms(self, a: np.ndarray, err) -> dict:
        pulley = self._pulley_term() if self.weights["pulley"] else 0.0
        return dict(zip(REWARD_TERMS, reward_terms(self.weights, self.hold_radius_deg, err, effort(a), pulley)))

    def _setup_gather(self) -> None:
        """Precompute one gather (index + affine map) from MjData to the observation's linear entries.

        MuJoCo computes the readouts as sensors (:data:`oculomotor_env.model.READOUT_SENSORS`:
        strand lengths and velocities, the head-frame angular velocity, the pulley and insertion
        sites, the line of sight, the eye-frame angular velocity), so the hot path concatenates
        ``sensordata`` with the three MjData arrays sensors do not give (the quaternion as stored:
        a sensor normalises it; the activations; the active forces, which the step's last half-step
        has not computed), gathers once and maps affinely. The nonlinear entries (Fick angles,
        errors, torsion) and the pulley-insertion distances are a handful of scalars in plain Python,
        read from one contiguous run of that concatenation.
        """
        pl, d = self.plant, self.plant.data
        rd = {name: pl.plant_model.readout(name) for name, _ in READOUT_SENSORS}
        sources = {"sensordata": d.sensordata, "quaternion": d.qpos[pl._ball_qpos : pl._ball_qpos + 4],
                   "act": d.act, "actuator_force": d.actuator_force[: self._n],
                   "warning": pl._warn_numbers[pl._warn_ids]}  # instability counters (the batched env's check)
        offset, starts = 0, {}
        for name, arr in sources.items():
            starts[name] = offset
            offset += arr.size
        self._views = tuple(sources.values())  # the batched env gathers all of them
        self._views_single = self._views[:-1]  # the single env does not need the warning counters
        size = self._obs.size
        idx, gain, bias = np.zeros(size, dtype=int), np.zeros(size), np.zeros(size)
        st = self.observation_structure

        def put(sl, src, ids, g=1.0, b=0.0):
            idx[sl] = starts[src] + np.asarray(ids)
            gain[sl], bias[sl] = g, b

        def sensor(name):
            return np.arange(rd[name].start, rd[name].stop)

        put(st["quaternion"]["slice"], "quaternion", np.arange(4))
        put(st["angular_velocity"]["slice"], "sensordata", sensor("eye_angular_velocity"), _R2D)
        if pl._has_act:
            act = np.arange(self._n)[pl._act_adr] if isinstance(pl._act_adr, slice) else pl._act_adr
            put(st["activation"]["slice"], "act", act)
        put(st["strand_length"]["slice"], "sensordata", sensor("strand_length"), 1.0 / pl._lopt,
            -(pl._lts + pl._lopt) / pl._lopt)
        put(st["strand_velocity"]["slice"], "sensordata", sensor("strand_velocity"), 1e3)
        put(st["pulley_shift"]["slice"], "sensordata", sensor("pulley_position"), 1e3, -pl._pulley_rest_mm.ravel())
        self._gather, self._gain, self._bias = idx, gain, bias
        # the scalars' run: pulley sites (3 per bilaminar rectus), their insertions, the line of sight,
        # the eye-frame angular velocity (the end of sensordata), then the quaternion
        n_p = self._n_pulleys
        run = [rd["pulley_position"], rd["insertion_position"], rd["gaze_direction"], rd["eye_angular_velocity_local"]]
        if any(a.stop != b.start for a, b in zip(run, run[1:])) or run[-1].stop != d.sensordata.size:
            raise RuntimeError("the readout sensors are out of the order _observe reads them in")
        self._run = slice(run[0].start, starts["quaternion"] + 4)
        self._run_gaze = 6 * n_p
        # for the batched env (and the tension): where each readout sits in ``cat``
        sd = starts["sensordata"]
        self._cat_gaze = sd + rd["gaze_direction"].start
        self._cat_w = sd + rd["eye_angular_velocity_local"].start
        self._cat_q = starts["quaternion"]
        self._cat_len = slice(sd + rd["strand_length"].start, sd + rd["strand_length"].stop)
        self._cat_vel = slice(sd + rd["strand_velocity"].start, sd + rd["strand_velocity"].stop)
        self._cat_force = slice(starts["actuator_force"], starts["actuator_force"] + self._n)
        self._cat_warning = slice(starts["warning"], starts["warning"] + sources["warning"].size)
        self._cat_p2i = slice(sd + run[0].start, sd + run[1].stop)  # pulleys at 3k, insertions at 3 (n_p + k)

    def _observe(self):
        """Fill the observation (user units in ``_obs``, scaled and clipped in the return value);
        also caches gaze direction, speed and torsion for the reward."""
        _fwd_actuation(self._m, self._d)  # fresh active forces for the info's tension
        cat = np.concatenate(self._views_single)
        self._cat = cat
        o = cat[self._gather]  # the linear entries; the others are overwritten below
        o *= self._gain
        o += self._bias
        x = cat[self._run].tolist()  # plain floats: numpy scalars are slow
        k = self._run_gaze
        gx, gy, gz, wx, wy, wz, qw, qx = x[k : k + 8]
        sign = 1.0 if qw >= 0 else -1.0
        torsion = 2.0 * _atan2(sign * qx, sign * qw) * _R2D
        h = -_atan2(gy, gx) * _R2D
        v = _asin(max(-1.0, min(1.0, gz))) * _R2D
        tx, ty = self._target_list
        o[7:14] = (h, v, tx, ty, tx - h, ty - v, torsion)
        self._gaze_dir, self._torsion = (gx, gy, gz), torsion
        self._speed = _sqrt(wx * wx + wy * wy + wz * wz) * _R2D
        if not self._has_act:
            o[self._o_act] = self._ctrl_n
        o[self._o_phase] = self._steps / self.max_steps
        if self._observe_task is not None:
            self._observe_task(o)
        self._obs = o
        if k == 12:  # two bilaminar recti: pulley k's position at 3k, its insertion's at 3 (2 + k); distance_mm inline
            d0, d1, d2, e0, e1, e2 = x[0] - x[6], x[1] - x[7], x[2] - x[8], x[3] - x[9], x[4] - x[10], x[5] - x[11]
            self._p2i = np.array((_sqrt(d0 * d0 + d1 * d1 + d2 * d2) * 1e3, _sqrt(e0 * e0 + e1 * e1 + e2 * e2) * 1e3))
        else:
            n_p = self._n_pulleys
            self._p2i = np.array([distance_mm(x, 3 * j, 3 * (n_p + j)) for j in range(n_p)])
        sc = o * self._inv_scales
        np.maximum(sc, -OBS_BOUND, out=sc)
        np.minimum(sc, OBS_BOUND, out=sc)
        flat = sc.astype(np.float32)
        self._last_obs = flat if self._flat else self._as_dict(flat)
        return self._last_obs

    def _tension(self) -> np.ndarray:
        """Strand tensions (gf) from the last observation's readouts: Plant._tension_from's formula,
        in numpy (the same operations in the same order, so the same numbers)."""
        cat = self._cat
        stretch = cat[self._cat_len] - self._slack
        np.maximum(stretch, 0.0, out=stretch)  # k (L - s)^2 (L > s): the passive element is one-sided
        t = self._k2_gf * stretch
        t *= stretch
        t -= cat[self._cat_force] * _INV_GF
        t += self._visc_gf * cat[self._cat_vel]
        return t

    def _as_dict(self, flat: np.ndarray) -> dict:
        return {name: flat[info["slice"]].copy() for name, info in self.observation_structure.items()}

    def _info(self, err, terms: tuple, diverged: bool, innervation: np.ndarray | None = None) -> dict:
        """A fresh dict per step: the reward terms (``REWARD_TERMS`` order), the readouts, the task's entries."""
        gaze_error, speed, torsion = err
        o = self._obs
        tg, te, th, tt, tp, td = terms
        info = {
            "reward_gaze": tg, "reward_effort": te, "reward_hold_velocity": th, "reward_torsion": tt,
            "reward_pulley": tp, "reward_divergence": td,
            "gaze_error_deg": gaze_error,
            "eye_speed_deg_s": speed,
            "torsion_deg": torsion,
            "gaze_deg": o[self._o_gaze],  # views of this step's own observation array (never written again)
            "target_deg": self._target_deg.copy(),
            "innervation": self._ctrl_n.copy() if innervation is None else innervation,
            "activation": o[self._o_act],
            "tension_g": self._tension(),
            "pulley_shift_mm": o[self._o_pulley].reshape(self._n_pulleys, 3),
            "pulley_to_insertion_mm": self._p2i,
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
        color_strands(self.plant.model, self.plant._strand_tendon, self.plant.activation)

    def _render_rgb(self) -> np.ndarray:
        if self._renderer is None:
            self._renderer = mujoco.Renderer(self.plant.model, self.height, self.width)
        self._color_strands()
        r = self._renderer
        r.update_scene(self.plant.data, camera=self.camera_name)
        add_target_dot(r.scene, self._target_dir * 0.04)  # 40 mm along the target's line of sight
        return r.render().copy()

    def _render_human(self):
        if not has_display():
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
        self._observe()  # the cached readouts of the restored state (for info and a divergence)
        self._last_obs = state["last_obs"]
        self._set_task_state(state["task"])

    def _task_state(self) -> dict:
        return {}

    def _set_task_state(self, state: dict) -> None:
        pass


def check_real_action(action) -> None:
    """ValueError unless ``action`` holds real numbers (bool, int or float; not complex, str, object)."""
    kind = np.asarray(action).dtype.kind if not isinstance(action, (str, bytes)) else "U"
    if kind not in "biuf":
        raise ValueError(f"action must be real numbers, got {type(action).__name__} of dtype kind {kind!r}: {action!r}")


STEP_TOLERANCE = 1e-6  # of a physics step: float division (0.003 / 0.001 = 2.9999999999999996) is not a mismatch


def physics_steps(name: str, interval: float, dt: float) -> int:
    """The whole number of physics steps of ``dt`` s in ``interval`` s; ValueError naming the nearest
    allowed intervals otherwise (rounding it would change the control rate and the episode's steps)."""
    ratio = float(interval) / dt
    n = round(ratio)
    if n >= 1 and abs(ratio - n) <= STEP_TOLERANCE:
        return int(n)
    allowed = [k for k in (math.floor(ratio), math.ceil(ratio)) if k >= 1] or [1]
    nearest = " or ".join(f"{round(k * dt, 12):g}" for k in dict.fromkeys(allowed))
    raise ValueError(f"{name} = {interval!r} s is not a whole number of physics steps of {dt:g} s; "
                     f"nearest allowed: {nearest} s")


def _check_range(name: str, value, lo: float, hi: float) -> None:
    try:
        ok = math.isfinite(float(value)) and lo <= float(value) <= hi
    except (TypeError, ValueError):
        ok = False
    if not ok:
        raise ValueError(f"{name} = {value!r} is outside [{lo:g}, {hi:g}]")
