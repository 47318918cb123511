"""Oculomotor/BinocularSaccade-v0 and Oculomotor/BinocularFixation-v0: both eyes, targets in 3-D.

A target is a point in the head frame (a direction from the head's origin, midway between the
eyes, and a distance): each eye's target direction is the direction from that eye's centre to the
point, so a change of target asks for version (both eyes turning together) and vergence (their
difference). The reward and the observation reuse the monocular envs' code (``envs/base.py``): each
eye's terms are the monocular env's terms of that eye, summed over the eyes, plus a vergence term.
"""

from __future__ import annotations

import math
from collections import OrderedDict

import gymnasium as gym
import mujoco
import numpy as np
from gymnasium import spaces

from oculomotor_env.binocular import BinocularPlant, vergence_deg
from oculomotor_env.envs.base import (ACTION_MODES, OBS_BOUND, REWARD_TERMS, _check_range, _layout, add_target_dot,
                                      check_real_action, color_strands, distance_mm, gaze_error_deg, observation_layout, physics_steps, reward_terms)
from oculomotor_env.envs.start_states import settled_states
from oculomotor_env.model import EYE_SIDES, EYES, READOUT_SENSORS
from oculomotor_env.plant import Plant, PlantDivergenceError
from oculomotor_env.units import GF

_R2D = 180.0 / math.pi
_D2R = math.pi / 180.0
_INV_GF = 1.0 / GF
_asin, _atan2, _sqrt = math.asin, math.atan2, math.sqrt

#: The reward terms of the binocular tasks, in the order they are summed: the monocular ones (each the
#: sum over both eyes of the monocular env's term), with the vergence term before the divergence penalty.
BINOCULAR_REWARD_TERMS = REWARD_TERMS[:-1] + ("reward_vergence", "reward_divergence")


def point_mm(direction_deg, distance_mm: float) -> np.ndarray:
    """The head-frame point (mm) at ``distance_mm`` from the head's origin along the Fick direction
    ``(horizontal, vertical)`` deg (horizontal > 0 toward the subject's right, vertical > 0 up)."""
    h, v = (float(x) * _D2R for x in direction_deg)
    return float(distance_mm) * np.array([math.cos(v) * math.cos(h), -math.cos(v) * math.sin(h), math.sin(v)])


def point_direction(p) -> tuple[np.ndarray, float]:
    """Inverse of :func:`point_mm`: (Fick direction deg, distance mm) of a head-frame point."""
    p = np.asarray(p, dtype=float)
    r = float(np.linalg.norm(p))
    return np.array([-math.atan2(p[1], p[0]) * _R2D, math.asin(max(-1.0, min(1.0, p[2] / r))) * _R2D]), r


def binocular_observation_layout(n_strands: int = 8, pulleys: tuple[str, ...] = ("LR", "MR")) -> tuple:
    """(name, size, scale, unit, description) per entry: each eye's entries of the monocular
    observation (:func:`~oculomotor_env.envs.base.observation_layout`, less the phase; the eye's own
    target direction and error), prefixed ``R_`` then ``L_``, then the target point, the vergence and
    the phase."""
    # both eyes' angles in the head frame (BinocularPlant's convention), so three descriptions change
    head_frame = {"gaze": "Fick (horizontal, vertical) gaze, head frame: toward the subject's right and up > 0",
                  "target": "Fick (horizontal, vertical) of this eye's direction of the target point",
                  "torsion": "torsion from Listing's plane, a rotation about +x > 0 (R: extorsion, L: intorsion)"}
    mono = [row for row in observation_layout(n_strands, pulleys) if row[0] != "phase"]
    eyes = tuple((f"{e}_{name}", size, scale, unit, f"{e} eye: {head_frame.get(name, desc)}")
                 for e in EYES for name, size, scale, unit, desc in mono)
    return eyes + (
        ("target_direction", 2, 50.0, "deg", "Fick (horizontal, vertical) of the target point from the head's origin"),
        ("target_distance", 1, 1000.0, "mm", "distance of the target point from the head's origin"),
        ("vergence", 1, 10.0, "deg", "horizontal vergence h(L) - h(R), > 0 converging"),
        ("target_vergence", 1, 10.0, "deg", "the vergence that fixates the target point"),
        ("vergence_error", 1, 10.0, "deg", "target_vergence - vergence"),
        ("phase", 1, 1.0, "-", "time since the episode start / episode duration"),
    )


BINOCULAR_OBSERVATION_LAYOUT = binocular_observation_layout()

_SPEC = {
    "action": """**Action** (Box, float32, shape (16,)): the innervations of both eyes, the right eye's 8
    strands then the left eye's (``BINOCULAR_STRANDS``: R_LR_GL, R_LR_OL, R_MR_GL, R_MR_OL, R_SR, R_IR,
    R_SO, R_IO, L_LR_GL, ..., L_IO), each as in Saccade-v0 (``action_mode`` "unit" [0, 1], "symmetric"
    or "rectified" [-1, 1]); ``variant="four_recti"``: 20.""",
    "observation": """**Observation** (Box, float32, shape (95,), each entry = value / scale, clipped to [-10, 10];
    ``observation_mode="dict"`` gives the same entries as a Dict): per eye (R then L, prefixed ``R_``,
    ``L_``) the monocular observation's entries but the phase (quaternion, angular velocity, gaze,
    the eye's target direction, its gaze error, torsion, activations, normalised strand lengths,
    strand velocities, pulley shifts: 44 each), then ``target_direction`` (2, deg), ``target_distance``
    (mm), ``vergence``, ``target_vergence``, ``vergence_error`` (deg) and ``phase``.
    ``env.unwrapped.observation_structure`` gives each entry's slice, scale and unit.""",
    "reward": """**Reward** (per control step; every term is in ``info`` and they sum exactly to the reward):
    each of ``reward_gaze``, ``reward_effort``, ``reward_hold_velocity``, ``reward_torsion``,
    ``reward_pulley`` is the monocular env's term (Saccade-v0) summed over the two eyes, each eye
    against its own target direction (``-w_gaze * gaze error``, ``-w_effort * sum(innervation^2)``, ...);
    ``reward_vergence = -w_vergence * |vergence error| (deg)``; ``reward_divergence = -w_divergence``
    on the step the simulation diverges, else 0.""",
    "info": """**Info**: the reward terms; ``gaze_error_deg`` (2,: R, L), ``vergence_deg``,
    ``target_vergence_deg``, ``vergence_error_deg``, ``eye_speed_deg_s`` (2,), ``torsion_deg`` (2,),
    ``gaze_deg`` (2, 2: each eye's Fick horizontal, vertical), ``target_deg`` (2, 2: each eye's
    target direction), ``target_point_mm`` (3,), ``innervation``, ``activation``, ``tension_g`` (16,
    gf), ``pulley_shift_mm`` (2, 2, 3), ``time_s``, ``diverged``, ``is_success``.""",
    "common_arguments": "\n    ".join("""| distance_range_mm | tuple | (250.0, 2000.0) | target distances from the head's origin (mm), drawn uniformly in 1 / distance (in vergence demand) |
| action_mode | str | "unit" | "unit" [0, 1], "symmetric" [-1, 1] (0 commands 0.5) or "rectified" [-1, 1] (max(x, 0)) |
| observation_mode | str | "flat" | "flat" Box or "dict" |
| w_gaze | float | 1.0 | weight of each eye's gaze error (per deg) |
| w_vergence | float | 1.0 | weight of the vergence error (per deg) |
| w_effort | float | 0.1 | weight of the summed squared innervation |
| w_hold_velocity | float | 0.01 | weight of each eye's speed near its target (per deg/s) |
| w_torsion | float | 0.1 | weight of each eye's torsion from Listing's plane (per deg) |
| w_pulley | float | 0.0 | weight of the APH invariant term (per mm^2) |
| w_divergence | float | 100.0 | penalty when the physics diverges |
| hold_radius_deg | float | 1.0 | gaze error below which an eye's speed is penalised (deg) |
| params | str or None | None | plant parameter TOML (None: the packaged default; it needs [head] interocular_distance) |
| plant_overrides | dict or None | None | ``{"dotted.path": value}`` plant parameter replacements, e.g. ``{"head.interocular_distance": 60.0}`` (range [45, 80] mm) |
| variant | str | "horizontal" | "horizontal" (16 innervations), "four_recti" (20) or "lr_compartments" (20: each LR in two compartments) |
| condition | dict or None | None | a palsy or a surgery per eye, {"R": ..., "L": ...}, each as the monocular envs' condition; None: healthy |
| render_mode | str or None | None | "rgb_array" (offscreen; EGL on a headless Linux) or None |
| width | int | 640 | rendered image width (px) |
| height | int | 480 | rendered image height (px) |
| camera_name | str | "front" | "front" (the face, from ahead and a little above) or "above" |""".splitlines()),
}


def _with_spec(doc: str) -> str:
    for key, text in _SPEC.items():
        doc = doc.replace("{" + key + "}", text)
    return doc


class BinocularEnv(gym.Env):
    """Base class of the binocular tasks; see :class:`BinocularSaccadeEnv` and :class:`BinocularFixationEnv`."""

    metadata = {"render_modes": ["rgb_array"], "render_fps": 50}

    # Task hooks for a moving target (BinocularPursuitEnv), as on the monocular base class: entries
    # appended after the phase, a method filling them (it may add "slip" to each eye's readouts), and
    # whether the hold-velocity term takes each eye's slip instead of its speed.
    _task_layout: tuple = ()
    _observe_task = None
    _hold_relative = False

    def __init__(
        self,
        *,
        control_interval: float = 0.005,
        episode_duration: float = 0.5,
        gaze_range_deg: float = 20.0,
        distance_range_mm: tuple = (250.0, 2000.0),
        success_radius_deg: float = 0.5,
        success_hold_s: float = 0.05,
        action_mode: str = "unit",
        observation_mode: str = "flat",
        w_gaze: float = 1.0,
        w_vergence: float = 1.0,
        w_effort: float = 0.1,
        w_hold_velocity: float = 0.01,
        w_torsion: float = 0.1,
        w_pulley: float = 0.0,
        w_divergence: float = 100.0,
        hold_radius_deg: float = 1.0,
        params=None,
        plant_overrides: dict | None = None,
        variant: str = "horizontal",
        condition=None,
        render_mode: str | None = None,
        width: int = 640,
        height: int = 480,
        camera_name: str = "front",
    ):
        _check_range("control_interval", control_interval, 0.0005, 0.1)
        _check_range("episode_duration", episode_duration, 0.01, 60.0)
        for name, w in (("w_gaze", w_gaze), ("w_vergence", w_vergence), ("w_effort", w_effort),
                        ("w_hold_velocity", w_hold_velocity), ("w_torsion", w_torsion), ("w_pulley", w_pulley),
                        ("w_divergence", w_divergence)):
            _check_range(name, w, 0.0, 1e6)
        _check_range("hold_radius_deg", hold_radius_deg, 0.0, 90.0)
        _check_range("gaze_range_deg", gaze_range_deg, 0.0, 30.0)
        _check_range("success_radius_deg", success_radius_deg, 1e-6, 10.0)
        _check_range("success_hold_s", success_hold_s, 0.0, episode_duration)
        lo, hi = (float(x) for x in distance_range_mm)
        if not (100.0 <= lo <= hi <= 1e5):
            raise ValueError(f"distance_range_mm = {distance_range_mm!r}; need 100 <= near <= far <= 100000 mm")
        if action_mode not in ACTION_MODES:
            raise ValueError(f"action_mode = {action_mode!r}; allowed: {', '.join(map(repr, ACTION_MODES))}")
        if observation_mode not in ("flat", "dict"):
            raise ValueError(f"observation_mode = {observation_mode!r}; allowed: 'flat' or 'dict'")
        if plant_overrides is not None and not isinstance(plant_overrides, dict):
            raise ValueError(f"plant_overrides = {plant_overrides!r}; need a dict {{'dotted.path': value}} or None")
        self.plant = BinocularPlant(params, overrides=plant_overrides or None, variant=variant, condition=condition)
        self.variant = variant
        pl = self.plant
        self._n, self._n_eye = pl.n_strands, pl.n_strands // 2
        self.n_substeps = physics_steps("control_interval", control_interval, pl.dt)
        self.control_interval = self.n_substeps * pl.dt
        self.max_steps = int(round(episode_duration / self.control_interval))
        if self.max_steps < 1:
            raise ValueError(f"episode_duration = {episode_duration!r} s is shorter than one control interval")
        self.episode_duration = self.max_steps * self.control_interval
        self.gaze_range_deg = float(gaze_range_deg)
        self.distance_range_mm = (lo, hi)
        self.success_radius_deg = float(success_radius_deg)
        self.success_hold_steps = max(1, int(round(success_hold_s / self.control_interval)))
        self.action_mode, self.observation_mode = action_mode, observation_mode
        self.weights = dict(gaze=w_gaze, effort=w_effort, hold_velocity=w_hold_velocity, torsion=w_torsion,
                            pulley=w_pulley, divergence=w_divergence, vergence=w_vergence)
        self.hold_radius_deg = float(hold_radius_deg)
        if render_mode is not None and render_mode not in self.metadata["render_modes"]:
            raise ValueError(f"render_mode = {render_mode!r}; allowed: {self.metadata['render_modes']} or None "
                             "(the binocular envs render offscreen only)")
        if camera_name not in ("front", "above"):
            raise ValueError(f"camera_name = {camera_name!r}; allowed: 'front', 'above'")
        for name, px in (("width", width), ("height", height)):
            if not (isinstance(px, (int, np.integer)) and 16 <= px <= 4096):
                raise ValueError(f"{name} = {px!r}; need a whole number of pixels in [16, 4096]")
        self.render_mode, self.width, self.height, self.camera_name = render_mode, int(width), int(height), camera_name
        self._renderer = None
        low = 0.0 if action_mode == "unit" else -1.0
        self._low = low
        self.action_space = spaces.Box(low, 1.0, shape=(self._n,), dtype=np.float32)
        layout = binocular_observation_layout(self._n_eye, pl.layered) + self._task_layout
        self.observation_structure, obs_size = _layout(layout)
        flat = spaces.Box(-OBS_BOUND, OBS_BOUND, shape=(obs_size,), dtype=np.float32)
        self.observation_space = flat if observation_mode == "flat" else spaces.Dict(OrderedDict(
            (name, spaces.Box(-OBS_BOUND, OBS_BOUND, shape=(info["slice"].stop - info["slice"].start,), dtype=np.float32))
            for name, info in self.observation_structure.items()))
        self._inv_scales = 1.0 / np.concatenate([np.full(size, scale) for _, size, scale, _, _ in layout])
        self._obs = np.zeros(obs_size)
        self._setup_gather()
        self._pulley_ref = [pl.eye[e].pulley_to_insertion_mm.copy() for e in EYES]
        self.target_point_mm = np.array([1e3, 0.0, 0.0])
        self._steps, self._last_obs, self._in_window = 0, None, 0
        self._init_kwargs: dict = {}

    # ------------------------------------------------------------------ Gymnasium MuJoCo conventions
    @property
    def frame_skip(self) -> int:
        return self.n_substeps

    @property
    def dt(self) -> float:
        """Seconds of simulated time per ``step`` (``model.opt.timestep * frame_skip``)."""
        return float(self.plant.model.opt.timestep) * self.n_substeps

    @property
    def model(self) -> mujoco.MjModel:
        """The binocular plant's ``mujoco.MjModel`` (both eyes)."""
        return self.plant.model

    @property
    def data(self) -> mujoco.MjData:
        return self.plant.data

    # ------------------------------------------------------------------ targets
    @property
    def target_point_mm(self) -> np.ndarray:
        """The target point, mm, head frame (origin midway between the globe centres)."""
        return self._target_point

    @target_point_mm.setter
    def target_point_mm(self, p) -> None:
        self._target_point = np.asarray(p, dtype=float).copy()
        self.target_deg = self.plant.target_gaze_deg(self._target_point)  # (2, 2): each eye's direction
        self._target_dirs = [point_mm(t, 1.0).tolist() for t in self.target_deg]
        self.target_vergence_deg = vergence_deg(self.target_deg[0, 0], self.target_deg[1, 0])
        self._target_direction, self._target_distance = point_direction(self._target_point)

    def _draw_distance(self, rng) -> float:
        """A target distance, mm: uniform in 1 / distance (in vergence demand) over ``distance_range_mm``."""
        near, far = self.distance_range_mm
        return 1.0 / rng.uniform(1.0 / far, 1.0 / near)

    @staticmethod
    def _point_option(value, name: str) -> np.ndarray:
        p = np.asarray(value, dtype=float)
        if p.shape != (3,) or not np.all(np.isfinite(p)) or p[0] < 100.0:
            raise ValueError(f"{name} must be a head-frame point (x, y, z) in mm, finite, at least 100 mm ahead "
                             f"(x >= 100), got {value!r}")
        direction, _ = point_direction(p)
        if np.any(np.abs(direction) > 40.0):
            raise ValueError(f"{name} = {value!r} is {direction.round(1).tolist()} deg from straight ahead; "
                             "allowed: within +/-40 deg")
        return p

    # ------------------------------------------------------------------ observation
    def _setup_gather(self) -> None:
        """One gather (index + affine map) from MjData to the observation's linear entries, as the
        monocular env's ``_setup_gather``: the readout sensors' ``sensordata`` concatenated with each
        eye's quaternion as stored, the activations and each eye's active forces (``_views``, views of
        MjData; the batched env gathers the same views from its batch). The nonlinear entries come
        from one run of plain floats (``_scalar_idx``: per eye the line of sight, the eye-frame angular
        velocity, the quaternion's w and x, then the pulley and the insertion sites)."""
        pl, d, m = self.plant, self.plant.data, self.plant.model
        views = [pl.eye[e] for e in EYES]
        sources = {"sensordata": d.sensordata}
        sources.update({f"{e}_quaternion": d.qpos[v._ball_qpos : v._ball_qpos + 4] for e, v in zip(EYES, views)})
        sources["act"] = d.act
        sources.update({f"{e}_force": d.actuator_force[v.actuators] for e, v in zip(EYES, views)})
        offset, starts = 0, {}
        for name, arr in sources.items():
            starts[name], offset = offset, offset + arr.size
        self._views = tuple(sources.values())
        st = self.observation_structure
        size = self._obs.size
        idx, gain, bias = np.zeros(size, dtype=int), np.zeros(size), np.zeros(size)

        def put(sl, src, ids, g=1.0, b=0.0):
            idx[sl] = starts[src] + np.asarray(ids)
            gain[sl], bias[sl] = g, b

        def block(*names):  # the observation indices of these entries, in this order
            return np.concatenate([np.arange(st[n]["slice"].start, st[n]["slice"].stop) for n in names])

        sd = starts["sensordata"]
        scalars, nonlinear, length, velocity, act, pulley = [], [], [], [], [], []
        for e, v in zip(EYES, views):
            def sensor(name, e=e):
                ids = [i for i in range(m.nsensor) if m.sensor(i).name.startswith(f"{e}_{name}:")]
                return np.concatenate([np.arange(m.sensor_adr[i], m.sensor_adr[i] + m.sensor_dim[i]) for i in ids])

            put(st[f"{e}_quaternion"]["slice"], f"{e}_quaternion", np.arange(4))
            put(st[f"{e}_angular_velocity"]["slice"], "sensordata", sensor("eye_angular_velocity"), _R2D)
            if v._has_act:
                put(st[f"{e}_activation"]["slice"], "act", v._act_adr)
            put(st[f"{e}_strand_length"]["slice"], "sensordata", sensor("strand_length"), 1.0 / v._lopt,
                -(v._lts + v._lopt) / v._lopt)
            put(st[f"{e}_strand_velocity"]["slice"], "sensordata", sensor("strand_velocity"), 1e3)
            put(st[f"{e}_pulley_shift"]["slice"], "sensordata", sensor("pulley_position"), 1e3, -v._pulley_rest_mm.ravel())
            scalars += [sd + sensor("gaze_direction"), sd + sensor("eye_angular_velocity_local"),
                        starts[f"{e}_quaternion"] + np.arange(2), sd + sensor("pulley_position"),
                        sd + sensor("insertion_position")]
            nonlinear.append(block(*(f"{e}_{k}" for k in ("gaze", "target", "gaze_error", "torsion"))))
            length.append(sd + sensor("strand_length"))
            velocity.append(sd + sensor("strand_velocity"))
            act.append(block(f"{e}_activation"))
            pulley.append(block(f"{e}_pulley_shift"))
        nonlinear.append(block("target_direction", "target_distance", "vergence", "target_vergence", "vergence_error",
                               "phase"))
        self._gather, self._gain, self._bias = idx, gain, bias
        self._scalar_idx = np.concatenate(scalars)
        self._n_pulleys = len(pl.layered)
        self._scalar_stride = self._scalar_idx.size // len(EYES)  # 8 + 6 per bilaminar rectus
        self._nl_idx = np.concatenate(nonlinear)
        self._o_act, self._o_pulley = np.concatenate(act), np.concatenate(pulley)
        self._k2_gf = np.concatenate([v._passive_k2_gf for v in views])
        self._slack = np.concatenate([v._passive_slack for v in views])
        self._visc_gf = np.concatenate([v._damping_gf for v in views])
        self._cat_len, self._cat_vel = np.concatenate(length), np.concatenate(velocity)
        force = starts[f"{EYES[0]}_force"]  # both eyes' forces are the end of the concatenation
        self._cat_force = slice(force, force + self._n)
        self._cat_tension = np.stack([self._cat_len, self._cat_vel, np.arange(force, force + self._n)])
        self._m, self._d = m, d

    def _observe(self):
        """Fill the observation; cache each eye's gaze, speed, torsion and pulley term for the reward."""
        mujoco.mj_fwdActuation(self._m, self._d)  # fresh active forces for the info's tension
        cat = np.concatenate(self._views)
        self._cat = cat
        o = cat[self._gather]
        o *= self._gain
        o += self._bias
        self._fill(o, cat[self._scalar_idx].tolist())
        sc = o * self._inv_scales
        np.maximum(sc, -OBS_BOUND, out=sc)
        np.minimum(sc, OBS_BOUND, out=sc)
        flat = sc.astype(np.float32)
        self._last_obs = flat if self.observation_mode == "flat" else OrderedDict(
            (name, flat[info["slice"]].copy()) for name, info in self.observation_structure.items())
        return self._last_obs

    def _fill(self, o: np.ndarray, x: list) -> None:
        """Write the observation's nonlinear entries into ``o`` (user units: each eye's gaze, target,
        gaze error and torsion; the target point, the vergence, the phase) from the run of plain floats
        ``x`` (``_scalar_idx`` order), and cache each eye's readouts for the reward and the info
        (``_eye``, ``_vergence``). The batched env calls it on its rows, so both compute the same numbers."""
        stride, n_p = self._scalar_stride, self._n_pulleys
        targets = self.target_deg.tolist()
        with_pulley = self.weights["pulley"]
        vals, eyes = [], []
        for k in range(len(EYES)):
            b = k * stride
            gx, gy, gz, wx, wy, wz, qw, qx = x[b : b + 8]
            sign = 1.0 if qw >= 0 else -1.0
            torsion = 2.0 * _atan2(sign * qx, sign * qw) * _R2D
            h, v = -_atan2(gy, gx) * _R2D, _asin(max(-1.0, min(1.0, gz))) * _R2D
            tx, ty = targets[k]
            vals += (h, v, tx, ty, tx - h, ty - v, torsion)
            p2i = None  # pulley-insertion distances (mm): only the APH term needs them
            if with_pulley:
                p0 = b + 8
                p2i = np.array([distance_mm(x, p0 + 3 * j, p0 + 3 * (n_p + j)) for j in range(n_p)])
            eyes.append({"gaze_dir": (gx, gy, gz), "gaze_deg": (h, v), "torsion": torsion,
                         "speed": _sqrt(wx * wx + wy * wy + wz * wz) * _R2D, "p2i": p2i})
        self._eye = eyes
        self._vergence = verg = vergence_deg(eyes[0]["gaze_deg"][0], eyes[1]["gaze_deg"][0])
        t_verg = self.target_vergence_deg
        vals += (*self._target_direction.tolist(), self._target_distance, verg, t_verg, t_verg - verg,
                 self._steps / self.max_steps)
        o[self._nl_idx] = vals
        if self._observe_task is not None:  # a task's own entries (pursuit: the target's velocity, the slip)
            self._observe_task(o)
        self._obs = o

    def _tension(self) -> np.ndarray:
        """Strand tensions (gf), the monocular env's formula on the last observation's readouts
        (lengths, velocities and active forces of the same state)."""
        length, velocity, force = self._cat[self._cat_tension]  # one gather
        stretch = length - self._slack
        np.maximum(stretch, 0.0, out=stretch)
        t = self._k2_gf * stretch
        t *= stretch
        t -= force * _INV_GF
        t += self._visc_gf * velocity
        return t

    # ------------------------------------------------------------------ reward and info
    def _terms(self, a: np.ndarray) -> tuple[tuple, list]:
        """The reward terms (BINOCULAR_REWARD_TERMS order) and each eye's (gaze error, speed, torsion)."""
        w, ne, hold = self.weights, self._n_eye, self.hold_radius_deg
        u = a.tolist()
        totals, errs = [0.0] * (len(REWARD_TERMS) - 1), []
        for k, eye in enumerate(self._eye):
            err = (gaze_error_deg(eye["gaze_dir"], self._target_dirs[k]), eye["speed"], eye["torsion"])
            pulley = float(np.sum((eye["p2i"] - self._pulley_ref[k]) ** 2)) if w["pulley"] else 0.0
            eff = 0.0  # effort(), in STRANDS order
            for c in u[k * ne : (k + 1) * ne]:
                eff += c * c
            held = (err[0], eye["slip"], err[2]) if self._hold_relative else err  # slip: the target moves
            terms = reward_terms(w, hold, held, eff, pulley)
            totals = [x + y for x, y in zip(totals, terms[:-1])]
            errs.append(err)
        return (*totals, -w["vergence"] * abs(self.target_vergence_deg - self._vergence), 0.0), errs

    def _info(self, terms: tuple, errs, diverged: bool, innervation) -> dict:
        info = dict(zip(BINOCULAR_REWARD_TERMS, terms))
        o, eyes, verg, t_verg = self._obs, self._eye, self._vergence, self.target_vergence_deg
        gaze_error, speed, torsion = np.array(tuple(zip(*errs)))  # one array, a row per entry
        info.update({
            "gaze_error_deg": gaze_error,
            "vergence_deg": verg,
            "target_vergence_deg": t_verg,
            "vergence_error_deg": t_verg - verg,
            "eye_speed_deg_s": speed,
            "torsion_deg": torsion,
            "gaze_deg": np.array([eye["gaze_deg"] for eye in eyes]),
            "target_deg": self.target_deg.copy(),
            "target_point_mm": self.target_point_mm.copy(),
            "innervation": np.array(innervation, dtype=float),
            "activation": o[self._o_act],
            "tension_g": self._tension(),
            "pulley_shift_mm": o[self._o_pulley].reshape(len(EYES), self._n_pulleys, 3),
            "time_s": self._steps * self.control_interval,
            "diverged": diverged,
        })
        info.update(self._task_info(errs))
        return info

    def _near(self, errs, speed_limit: float = math.inf) -> bool:
        return all(e[0] <= self.success_radius_deg and e[1] < speed_limit for e in errs)

    # ------------------------------------------------------------------ gymnasium API
    def reset(self, *, seed: int | None = None, options: dict | None = None):
        super().reset(seed=seed)
        self._steps = 0
        self._start(dict(options or {}))
        self._observe()
        terms, errs = self._terms(self.plant.innervation)
        info = self._info((0.0,) * len(BINOCULAR_REWARD_TERMS), errs, False, self.plant.innervation)
        return self._last_obs, info

    def _to_innervation(self, action) -> np.ndarray:
        if type(action) is not np.ndarray or action.dtype.kind != "f":
            check_real_action(action)
        a = np.array(action, dtype=float)
        if a.shape != (self._n,):
            raise ValueError(f"action must have shape ({self._n},) in the order {list(self.plant.strand_names)}, "
                             f"got shape {a.shape}")
        x = a.tolist()
        total = sum(x)  # NaN if any entry is NaN
        if self._low <= min(x) and max(x) <= 1.0 and total == total:
            # inside the box (so finite): np.clip below would change nothing but the rectified mode's
            # negative entries (to 0; it keeps a -0.0, as the mask here does)
            if self.action_mode == "symmetric":
                a += 1.0
                a *= 0.5
            elif min(x) < 0.0:
                a[a < 0.0] = 0.0
            return a
        if not np.all(np.isfinite(a)):
            names = self.plant.strand_names
            raise ValueError(f"action contains NaN or inf for {[names[i] for i in np.flatnonzero(~np.isfinite(a))]}")
        if self.action_mode == "symmetric":
            a = (a + 1.0) * 0.5
        return np.clip(a, 0.0, 1.0)

    def step(self, action):
        if self._last_obs is None:
            raise RuntimeError("step() before reset(): call env.reset() first")
        a = self._to_innervation(action)
        pl = self.plant
        pl.data.ctrl[pl._ctrl_ids] = a
        try:
            pl.step(self.n_substeps)
        except PlantDivergenceError:
            self._steps += 1
            terms = (0.0,) * (len(BINOCULAR_REWARD_TERMS) - 1) + (-self.weights["divergence"],)
            nan = (math.nan, math.nan, math.nan)
            return self._last_obs, sum(terms), True, False, self._info(terms, [nan, nan], True, a)
        self._steps += 1
        obs = self._observe()
        terms, errs = self._terms(a)
        reward = sum(terms)
        return obs, reward, False, self._steps >= self.max_steps, self._info(terms, errs, False, a)

    # ------------------------------------------------------------------ rendering
    def render(self):
        """An RGB image (height, width, 3) of both eyes from ``camera_name``: strands coloured by
        activation (grey-pink to red), and each eye's target direction as a green dot 40 mm along it."""
        if self.render_mode is None:
            gym.logger.warn("render() called without a render_mode; pass render_mode='rgb_array'")
            return None
        pl = self.plant
        if self._renderer is None:
            self._renderer = mujoco.Renderer(pl.model, self.height, self.width)
            self._tendons = np.concatenate([pl.eye[e]._strand_tendon for e in EYES])
        color_strands(pl.model, self._tendons, pl.activation)
        r = self._renderer
        r.update_scene(pl.data, camera=self.camera_name)
        for centre, direction in zip(pl.eye_position_mm, self._target_dirs):
            add_target_dot(r.scene, centre * 1e-3 + 0.04 * np.asarray(direction))
        return r.render().copy()

    def close(self):
        if self._renderer is not None:
            self._renderer.close()
            self._renderer = None

    # ------------------------------------------------------------------ task hooks
    def _start(self, options: dict) -> None:  # pragma: no cover - abstract
        raise NotImplementedError

    def _task_info(self, errs) -> dict:  # pragma: no cover - abstract
        raise NotImplementedError


class BinocularFixationEnv(BinocularEnv):
    """Hold both eyes of the bilaminar active-pulley plant on a target point in 3-D.

    **Start state.** A target point is drawn: a direction (Fick, from the head's origin midway between
    the eyes) uniform within +/-``gaze_range_deg`` and a distance in ``distance_range_mm``, uniform in
    1 / distance (or ``reset(options={"target_point_mm": (x, y, z)})``). Each eye is placed on its
    direction of the point (Listing's-law torsion) with all velocities, activations and pulley
    displacements zero: the agent must recruit both eyes' muscles and hold version and vergence.

    {action}

    {observation}

    {reward}

    **Episode end.** Truncation at ``episode_duration`` (100 steps of 5 ms at the defaults); termination
    only when the physics diverges (``info["diverged"]``). ``info["is_success"]``: both eyes stayed
    within ``success_radius_deg`` of their target directions over the last ``success_hold_s``.

    {info}

    **Arguments**

    | argument | type | default | meaning |
    |---|---|---|---|
    | control_interval | float | 0.005 | s between actions, a whole number of physics steps |
    | episode_duration | float | 0.5 | s per episode |
    | gaze_range_deg | float | 20.0 | target directions are drawn within +/- this (deg), in [0, 30] |
    | success_radius_deg | float | 0.5 | success window of each eye (deg) |
    | success_hold_s | float | 0.05 | time within the window needed for success (s) |
    {common_arguments}

    **Version history**: v0 (this release).
    """

    def __init__(
        self,
        *,
        control_interval: float = 0.005,
        episode_duration: float = 0.5,
        gaze_range_deg: float = 20.0,
        distance_range_mm: tuple = (250.0, 2000.0),
        success_radius_deg: float = 0.5,
        success_hold_s: float = 0.05,
        action_mode: str = "unit",
        observation_mode: str = "flat",
        w_gaze: float = 1.0,
        w_vergence: float = 1.0,
        w_effort: float = 0.1,
        w_hold_velocity: float = 0.01,
        w_torsion: float = 0.1,
        w_pulley: float = 0.0,
        w_divergence: float = 100.0,
        hold_radius_deg: float = 1.0,
        params: str | None = None,
        plant_overrides: dict | None = None,
        variant: str = "horizontal",
        condition=None,
        render_mode: str | None = None,
        width: int = 640,
        height: int = 480,
        camera_name: str = "front",
    ):
        kwargs = {k: v for k, v in locals().items() if k not in ("self", "__class__")}
        super().__init__(**kwargs)
        self._init_kwargs = kwargs

    def _start(self, options: dict) -> None:
        unknown = set(options) - {"target_point_mm"}
        if unknown:
            raise ValueError(f"unknown reset option(s) {sorted(unknown)}; allowed: target_point_mm")
        p = options.get("target_point_mm")
        if p is None:
            r = self.gaze_range_deg
            p = point_mm(self.np_random.uniform(-r, r, size=2), self._draw_distance(self.np_random))
        self.target_point_mm = self._point_option(p, "target_point_mm")
        self.plant.reset(gaze_deg=self.target_deg)
        self._in_window = 0

    def _task_info(self, errs) -> dict:
        if self._steps:
            self._in_window = self._in_window + 1 if self._near(errs) else 0
        return {"is_success": self._in_window >= self.success_hold_steps}


class BinocularSaccadeEnv(BinocularEnv):
    """Make a saccade and a vergence change with both eyes: a target jump in direction and distance.

    **Start state.** Both eyes hold a start point in *settled fixation*: each eye in the state the
    paper's QP fixation controller reaches after 0.3 s on its direction of the point (the monocular
    start states of Saccade-v0, computed for each eye's plant and cached, see
    ``oculomotor_env/envs/start_states.py``). Start points have a direction on a ``start_grid_deg``
    grid within +/-``gaze_range_deg`` (horizontal only with ``directions="horizontal"``) and a
    distance from ``start_distances_mm``. At t = 0 the target jumps to a new point: its direction
    moves by an amplitude drawn uniformly from ``amplitude_range_deg`` (left or right, or any
    direction with ``"2d"``), staying within +/-``gaze_range_deg``, and its distance is drawn anew
    from ``distance_range_mm`` (uniform in 1 / distance), so each eye has its own amplitude and the
    vergence changes. ``reset(options={"start_point_mm": (x, y, z), "target_point_mm": (x, y, z)})``
    fixes both (a start off the grid is computed and cached).

    **Success**: both eyes within ``success_radius_deg`` of their target directions, each slower than
    ``success_speed_deg_s``, for at least ``success_hold_s``; ``info["is_success"]`` stays True once reached.

    {action}

    {observation}

    {reward}

    **Episode end.** Truncation at ``episode_duration`` (80 steps of 5 ms at the defaults); termination
    only when the physics diverges (``info["diverged"]``).

    {info} Also ``start_point_mm``, ``amplitude_deg`` (the direction's change seen from the head's origin)
    and ``vergence_change_deg``.

    **Arguments**

    | argument | type | default | meaning |
    |---|---|---|---|
    | control_interval | float | 0.005 | s between actions, a whole number of physics steps |
    | episode_duration | float | 0.4 | s per episode |
    | amplitude_range_deg | tuple | (5.0, 20.0) | amplitudes of the target direction's jump, uniform (deg) |
    | directions | str | "horizontal" | "horizontal" (left or right) or "2d" (any direction) |
    | gaze_range_deg | float | 20.0 | start and target directions stay within +/- this (deg), in [0, 30] |
    | start_grid_deg | float | 5.0 | spacing of the start directions (deg) |
    | start_distances_mm | tuple | (400.0, 1000.0) | distances of the start points (mm) |
    | success_radius_deg | float | 0.5 | success window of each eye (deg) |
    | success_speed_deg_s | float | 20.0 | speed below which an eye counts as still (deg/s) |
    | success_hold_s | float | 0.05 | time within the window needed for success (s) |
    {common_arguments}

    **Version history**: v0 (this release).
    """

    def __init__(
        self,
        *,
        control_interval: float = 0.005,
        episode_duration: float = 0.4,
        amplitude_range_deg: tuple = (5.0, 20.0),
        directions: str = "horizontal",
        gaze_range_deg: float = 20.0,
        start_grid_deg: float = 5.0,
        start_distances_mm: tuple = (400.0, 1000.0),
        distance_range_mm: tuple = (250.0, 2000.0),
        success_radius_deg: float = 0.5,
        success_speed_deg_s: float = 20.0,
        success_hold_s: float = 0.05,
        action_mode: str = "unit",
        observation_mode: str = "flat",
        w_gaze: float = 1.0,
        w_vergence: float = 1.0,
        w_effort: float = 0.1,
        w_hold_velocity: float = 0.01,
        w_torsion: float = 0.1,
        w_pulley: float = 0.0,
        w_divergence: float = 100.0,
        hold_radius_deg: float = 1.0,
        params: str | None = None,
        plant_overrides: dict | None = None,
        variant: str = "horizontal",
        condition=None,
        render_mode: str | None = None,
        width: int = 640,
        height: int = 480,
        camera_name: str = "front",
    ):
        kwargs = {k: v for k, v in locals().items() if k not in ("self", "__class__")}
        task_keys = ("amplitude_range_deg", "directions", "start_grid_deg", "start_distances_mm", "success_speed_deg_s")
        task = {k: kwargs.pop(k) for k in task_keys}
        super().__init__(**kwargs)
        self._init_kwargs = {**kwargs, **task}
        lo, hi = (float(x) for x in amplitude_range_deg)
        if not (0 < lo <= hi <= 2 * self.gaze_range_deg and math.isfinite(hi)):
            raise ValueError(f"amplitude_range_deg = {amplitude_range_deg!r}; need 0 < low <= high <= 2 x gaze_range_deg")
        if directions not in ("horizontal", "2d"):
            raise ValueError(f"directions = {directions!r}; allowed: 'horizontal', '2d'")
        _check_range("start_grid_deg", start_grid_deg, 0.5, max(0.5, self.gaze_range_deg))
        dists = tuple(float(x) for x in start_distances_mm)
        if not dists or not all(100.0 <= x <= 1e5 for x in dists):
            raise ValueError(f"start_distances_mm = {start_distances_mm!r}; need one or more distances in [100, 100000] mm")
        _check_range("success_speed_deg_s", success_speed_deg_s, 1e-6, 1000.0)
        self.amplitude_range_deg, self.directions = (lo, hi), directions
        self.start_distances_mm = dists
        n = int(math.floor(self.gaze_range_deg / start_grid_deg + 1e-9))
        axis = np.arange(-n, n + 1) * float(start_grid_deg)
        vertical = axis if directions == "2d" else np.zeros(1)
        self.start_directions = np.array([(h, v) for h in axis for v in vertical])
        self.success_speed_deg_s = float(success_speed_deg_s)
        # each eye's settled states come from a monocular plant of its side (Saccade-v0's start states)
        self._eye_plants = {e: Plant(self.plant.params, variant=variant, side=EYE_SIDES[e],
                                     condition=self.plant.conditions[e]) for e in EYES}
        self.start_point_mm = point_mm((0.0, 0.0), dists[0])
        self._still, self._success, self._amplitude, self._vergence_change = 0, False, 0.0, 0.0

    def _start(self, options: dict) -> None:
        unknown = set(options) - {"start_point_mm", "target_point_mm"}
        if unknown:
            raise ValueError(f"unknown reset option(s) {sorted(unknown)}; allowed: start_point_mm, target_point_mm")
        rng = self.np_random
        start_dir, target_dir = self._draw_directions(rng)
        start = point_mm(start_dir, self.start_distances_mm[rng.integers(len(self.start_distances_mm))])
        target = point_mm(target_dir, self._draw_distance(rng))
        if "start_point_mm" in options:
            start = self._point_option(options["start_point_mm"], "start_point_mm")
        if "target_point_mm" in options:
            target = self._point_option(options["target_point_mm"], "target_point_mm")
        gazes = self.plant.target_gaze_deg(start)
        states = {e: settled_states(self._eye_plants[e], [(float(g[0]), float(g[1]))])[(float(g[0]), float(g[1]))]
                  for e, g in zip(EYES, gazes)}
        self.plant.set_eye_states(states, self._eye_plants)
        self.start_point_mm = start
        self.target_point_mm = target
        d0, _ = point_direction(start)
        self._amplitude = float(np.linalg.norm(self._target_direction - d0))
        self._vergence_change = self.target_vergence_deg - vergence_deg(gazes[0, 0], gazes[1, 0])
        self._still, self._success = 0, False

    def _draw_directions(self, rng) -> tuple[np.ndarray, np.ndarray]:
        """A start direction on the grid and a target direction an amplitude from it, both within range
        (Saccade-v0's draw: the amplitude and the jump's direction first, then a start that admits them)."""
        r = self.gaze_range_deg
        for _ in range(1000):
            amp = rng.uniform(*self.amplitude_range_deg)
            if self.directions == "horizontal":
                step = np.array([1.0 if rng.random() < 0.5 else -1.0, 0.0])
            else:
                theta = rng.uniform(0, 2 * math.pi)
                step = np.array([math.cos(theta), math.sin(theta)])
            targets = self.start_directions + amp * step
            ok = np.flatnonzero(np.all(np.abs(targets) <= r + 1e-9, axis=1))
            if len(ok):
                i = ok[rng.integers(len(ok))]
                return self.start_directions[i].copy(), targets[i]
        raise RuntimeError("no start direction admits the drawn amplitudes; widen gaze_range_deg")  # pragma: no cover

    def _task_info(self, errs) -> dict:
        if self._steps:
            self._still = self._still + 1 if self._near(errs, self.success_speed_deg_s) else 0
            self._success = self._success or self._still >= self.success_hold_steps
        return {"is_success": self._success, "start_point_mm": self.start_point_mm.copy(),
                "amplitude_deg": self._amplitude, "vergence_change_deg": self._vergence_change}


BinocularFixationEnv.__doc__ = _with_spec(BinocularFixationEnv.__doc__)
BinocularSaccadeEnv.__doc__ = _with_spec(BinocularSaccadeEnv.__doc__)
