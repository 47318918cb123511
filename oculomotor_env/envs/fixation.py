"""Oculomotor/Fixation-v0: hold gaze on a target."""

from __future__ import annotations

import numpy as np

from oculomotor_env.envs.base import OculomotorEnv


class FixationEnv(OculomotorEnv):
    """Hold the gaze of the bilaminar active-pulley eye on a target.

    **Start state.** The eye is placed at a gaze drawn uniformly within +/-``gaze_range_deg``
    (horizontal and vertical, Fick degrees; or ``reset(options={"gaze_deg": (h, v)})``) with
    Listing's-law torsion, all velocities, activations and pulley displacements zero. The target
    is that gaze (or ``options["target_deg"]``). With no innervation the orbit pulls the eye back
    toward primary position: the agent must recruit the muscles and hold.

    **Action** (Box, float32, shape (8,)): innervations in the order below. ``action_mode="unit"``:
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
    | 7 | IO | inferior oblique |

    **Observation** (Box, float32, shape (45,), each entry = value / scale, clipped to [-10, 10];
    ``observation_mode="dict"`` returns the same entries as a Dict; ``env.unwrapped.observation_structure``
    gives the slices):

    | slice | name | unit of value | scale | description |
    |---|---|---|---|---|
    | 0:4 | quaternion | - | 1 | eye orientation (w, x, y, z), eye -> head frame |
    | 4:7 | angular_velocity | deg/s | 1000 | eye angular velocity, head frame (x anterior, y left, z up) |
    | 7:9 | gaze | deg | 50 | Fick (horizontal, vertical); abduction, elevation > 0 |
    | 9:11 | target | deg | 50 | Fick (horizontal, vertical) of the target |
    | 11:13 | gaze_error | deg | 50 | target - gaze |
    | 13:14 | torsion | deg | 10 | torsion from Listing's plane, extorsion > 0 |
    | 14:22 | activation | - | 1 | muscle activations, action order |
    | 22:30 | strand_length | L0 | 1 | normalised fibre length (L - l_ts)/l_opt - 1 |
    | 30:38 | strand_velocity | mm/s | 100 | strand lengthening rate |
    | 38:44 | pulley_shift | mm | 5 | LR then MR pulley displacement (x, y, z) from rest |
    | 44:45 | phase | - | 1 | elapsed steps / max steps |

    **Reward** (per control step; every term is in ``info`` and they sum exactly to the reward):
    ``reward_gaze = -w_gaze * gaze error (deg)``; ``reward_effort = -w_effort * sum(innervation^2)``
    (the QP's w_a term); ``reward_hold_velocity = -w_hold_velocity * eye speed (deg/s)`` while the
    gaze error is within ``hold_radius_deg``; ``reward_torsion = -w_torsion * |torsion from Listing's
    plane| (deg)``; ``reward_pulley = -w_pulley * sum over LR, MR of (pulley-insertion distance -
    its rest value)^2 (mm^2)`` (the APH invariant; off by default); ``reward_divergence =
    -w_divergence`` on the step the simulation diverges, else 0.

    **Episode end.** Truncation at ``episode_duration`` (``max_episode_steps`` = 100 at the defaults);
    termination only when the physics diverges (``info["diverged"]``). ``info["is_success"]``: the
    gaze stayed within ``success_radius_deg`` of the target over the last ``success_hold_s``.

    **Info**: the reward terms, ``gaze_error_deg``, ``eye_speed_deg_s``, ``torsion_deg``,
    ``gaze_deg``, ``target_deg``, ``innervation``, ``activation``, ``tension_g`` (per strand, gf),
    ``pulley_shift_mm``, ``pulley_to_insertion_mm``, ``time_s``, ``diverged``, ``is_success``.

    **Arguments**

    | argument | type | default | meaning |
    |---|---|---|---|
    | control_interval | float | 0.005 | s between actions (10 physics steps of 0.5 ms; equals the activation time constant, so finer control is filtered out) |
    | episode_duration | float | 0.5 | s per episode |
    | gaze_range_deg | float | 30.0 | start gazes are drawn within +/- this (deg) |
    | success_radius_deg | float | 0.5 | success window (deg) |
    | success_hold_s | float | 0.05 | time within the window needed for success (s) |
    | action_mode | str | "unit" | "unit" [0, 1] or "symmetric" [-1, 1] |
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
    | camera_name | str | "lateral" | "lateral" or "oblique" |

    **Version history**: v0 (this release).
    """

    def __init__(
        self,
        *,
        control_interval: float = 0.005,
        episode_duration: float = 0.5,
        gaze_range_deg: float = 30.0,
        success_radius_deg: float = 0.5,
        success_hold_s: float = 0.05,
        action_mode: str = "unit",
        observation_mode: str = "flat",
        w_gaze: float = 1.0,
        w_effort: float = 0.1,
        w_hold_velocity: float = 0.01,
        w_torsion: float = 0.1,
        w_pulley: float = 0.0,
        w_divergence: float = 100.0,
        hold_radius_deg: float = 1.0,
        params: str | None = None,
        render_mode: str | None = None,
        width: int = 480,
        height: int = 360,
        camera_name: str = "lateral",
    ):
        kwargs = {k: v for k, v in locals().items() if k not in ("self", "__class__")}
        task = {k: kwargs.pop(k) for k in ("gaze_range_deg", "success_radius_deg", "success_hold_s")}
        super().__init__(**kwargs)
        self._init_kwargs = {**kwargs, **task}
        if not 0 <= gaze_range_deg <= 45:
            raise ValueError(f"gaze_range_deg = {gaze_range_deg!r} is outside [0, 45]")
        if not 0 < success_radius_deg <= 10:
            raise ValueError(f"success_radius_deg = {success_radius_deg!r} is outside (0, 10]")
        if not 0 <= success_hold_s <= episode_duration:
            raise ValueError(f"success_hold_s = {success_hold_s!r} is outside [0, episode_duration]")
        self.gaze_range_deg = float(gaze_range_deg)
        self.success_radius_deg = float(success_radius_deg)
        self.success_hold_steps = max(1, int(round(success_hold_s / self.control_interval)))
        self._in_window = 0

    def _start(self, options: dict) -> None:
        unknown = set(options) - {"gaze_deg", "target_deg"}
        if unknown:
            raise ValueError(f"unknown reset option(s) {sorted(unknown)}; allowed: gaze_deg, target_deg")
        r = self.gaze_range_deg
        gaze = options.get("gaze_deg")
        gaze = self.np_random.uniform(-r, r, size=2) if gaze is None else _gaze(gaze, "gaze_deg")
        target = options.get("target_deg")
        self.target_deg = gaze.copy() if target is None else _gaze(target, "target_deg")
        self.plant.reset(gaze_deg=gaze)
        self._in_window = 0

    def _task_info(self, gaze_error: float, speed: float) -> dict:
        if self._steps:
            self._in_window = self._in_window + 1 if gaze_error <= self.success_radius_deg else 0
        return {"is_success": self._in_window >= self.success_hold_steps}

    def _task_state(self) -> dict:
        return {"in_window": self._in_window}

    def _set_task_state(self, state: dict) -> None:
        self._in_window = state["in_window"]


def _gaze(value, name: str) -> np.ndarray:
    g = np.asarray(value, dtype=float)
    if g.shape != (2,) or not np.all(np.isfinite(g)) or np.any(np.abs(g) > 45):
        raise ValueError(f"{name} must be 2 finite angles (horizontal, vertical) within +/-45 deg, got {value!r}")
    return g
