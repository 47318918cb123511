"""The binocular plant: both eyes in one MuJoCo model. No RL in here.

Why a class of its own (:class:`BinocularPlant`) rather than ``Plant(eyes="both")``: every readout of
:class:`~oculomotor_env.plant.Plant` is one eye's (``fick_deg`` is 3 numbers, ``tension_g`` 8) and
its step and readouts are the single env's hot path; a flag would give each readout two shapes and
each hot path a branch. The binocular plant instead has the same methods and readouts, one row per
eye (``fick_deg`` is (2, 3)), and a monocular view of each eye (``plant.eye["R"]``, ``plant.eye["L"]``)
with the monocular plant's readouts, computed by the monocular plant's own code. The monocular
plant, its model and its hashes are unchanged.

The model (:func:`oculomotor_env.model.build_binocular_model`) is a composition: the monocular
plant's spec of the right eye and of its mirror image (``side="left"``: the parameter file's points
with y -> -y) attached to the head at ``(0, -/+ head.interocular_distance / 2, 0)`` under the
prefixes ``R_`` and ``L_``. Each eye keeps its own strands, tubes and suspensions; nothing couples
the eyes mechanically.

Frame: the head frame of the monocular plant with its origin midway between the globe centres
(x anterior, y the subject's left, z up). Angles are head-frame Fick angles for both eyes (as
``Plant(side="left")``): horizontal > 0 toward the subject's right (abduction of the right eye,
adduction of the left), vertical > 0 up, torsion > 0 a rotation about +x. A mirrored innervation
gives mirrored gaze: equal vertical angles, opposite horizontal and torsional ones. Vergence is
``horizontal(L) - horizontal(R)``, > 0 converging.

Units at this surface: degrees, deg/s, millimetres and grams-force, as the names say.
"""

from __future__ import annotations

import math
from pathlib import Path
from typing import Mapping, Sequence

import mujoco
import numpy as np

from oculomotor_env import kinematics as kin
from oculomotor_env.conditions import apply_palsies, resolve_conditions, surgery_overrides
from oculomotor_env.model import (BINOCULAR_STRANDS, EYES, BinocularPlantModel, binocular_strand_names,
                                  build_binocular_model, suspension_names)
from oculomotor_env.params import DEFAULT_VARIANT, MUSCLES, PlantParams, load_params
from oculomotor_env.plant import (_INSTABILITY_WARNINGS, Plant, PlantDivergenceError, _check_mujoco_version,
                                  _check_step_count, _index)
from oculomotor_env.units import GF

__all__ = ["BinocularPlant", "EyeView", "BINOCULAR_STRANDS", "EYES", "eye_target_deg", "vergence_deg"]

_M2MM = 1e3
_R2D = 180.0 / math.pi
_STATE = mujoco.mjtState.mjSTATE_INTEGRATION


def eye_target_deg(point_mm, eye_position_mm) -> np.ndarray:
    """Fick (horizontal, vertical) angles, deg, of the direction from an eye's centre to a point
    (both mm, head frame): the gaze that fixates the point. ValueError if the point is not ahead
    of the eye (x at least 1 mm in front of it) or not finite."""
    d = np.asarray(point_mm, dtype=float) - np.asarray(eye_position_mm, dtype=float)
    if d.shape != (3,) or not np.all(np.isfinite(d)) or d[0] < 1.0:
        raise ValueError(f"target point {point_mm!r} mm must be 3 finite numbers at least 1 mm ahead of the eye "
                         f"at {list(np.asarray(eye_position_mm, float))} mm (x anterior)")
    d /= np.linalg.norm(d)
    return np.array([-math.atan2(d[1], d[0]) * _R2D, math.asin(max(-1.0, min(1.0, d[2]))) * _R2D])


def vergence_deg(horizontal_r: float, horizontal_l: float) -> float:
    """Horizontal vergence, deg: ``horizontal(L) - horizontal(R)`` (head-frame Fick), > 0 converging."""
    return float(horizontal_l) - float(horizontal_r)


class EyeView:
    """One eye of a :class:`BinocularPlant`, with the monocular :class:`Plant`'s readouts.

    The orientation, strand-length and pulley readouts are the monocular plant's own properties
    (the same code, on this eye's indices into the shared MjData); innervation, activation and
    tensions read this eye's actuators. Strand names are the monocular ones (``LR_GL`` ...), in
    :attr:`strand_names` order; positions are in the binocular head frame (mm)."""

    # the monocular plant's readouts that only index MjData by this eye's ids
    quaternion = Plant.quaternion
    rotation_matrix = Plant.rotation_matrix
    rotation_vector_deg = Plant.rotation_vector_deg
    fick_deg = Plant.fick_deg
    helmholtz_deg = Plant.helmholtz_deg
    gaze_direction = Plant.gaze_direction
    torsion_deg = Plant.torsion_deg
    angular_velocity_deg_s = Plant.angular_velocity_deg_s
    eye_speed_deg_s = Plant.eye_speed_deg_s
    strand_length_mm = Plant.strand_length_mm
    strand_velocity_mm_s = Plant.strand_velocity_mm_s
    normalized_fiber_length = Plant.normalized_fiber_length
    passive_tension_g = Plant.passive_tension_g
    viscous_tension_g = Plant.viscous_tension_g
    suspension_force_g = Plant.suspension_force_g
    pulley_position_mm = Plant.pulley_position_mm
    pulley_shift_mm = Plant.pulley_shift_mm
    insertion_position_mm = Plant.insertion_position_mm
    pulley_to_insertion_mm = Plant.pulley_to_insertion_mm

    def __init__(self, plant: "BinocularPlant", eye: str):
        pm = plant.plant_model
        mono = pm.eyes[eye]
        m = plant.model
        self.eye, self.side, self.model, self.data = eye, mono.side, m, plant.data
        self.layered = pm.layered
        self.strand_names = mono.strand_names
        self.suspension_names = suspension_names(self.layered)
        self.n_strands = len(self.strand_names)
        p = f"{eye}_"
        self.position_mm = pm.eye_position[eye] * _M2MM
        self._ball_qpos = int(m.jnt_qposadr[m.joint(p + "globe").id])
        self._ball_dof = int(m.jnt_dofadr[m.joint(p + "globe").id])
        self._globe_body = m.body(p + "globe").id
        self._strand_tendon = np.array([m.tendon(p + n).id for n in self.strand_names])
        act = [m.actuator(p + n).id for n in self.strand_names]
        if act != list(range(act[0], act[0] + len(act))):
            raise RuntimeError(f"eye {eye}'s strand actuators are not contiguous: {act}")
        self.actuators = slice(act[0], act[0] + len(act))
        adr = np.array([m.actuator_actadr[i] for i in act])
        self._has_act = bool(np.all(adr >= 0))
        self._act_adr = adr
        strands = mono.strands
        self._lopt = np.array([s.optimal_length for s in strands])
        self._lts = np.array([s.tendon_slack for s in strands])
        self._passive_slack = np.array([s.passive_slack_length for s in strands])
        self._passive_k2_gf = np.array([s.passive_k2 for s in strands]) / GF
        self._damping_gf = np.array([s.damping for s in strands]) / GF
        self._susp_tendon = np.array([m.tendon(p + n).id for n in self.suspension_names])
        self._susp_k = np.array([s.stiffness for s in mono.suspensions])
        self._susp_rest = np.array([s.rest_length for s in mono.suspensions])
        self._pulley_site = np.array([m.site(f"{p}{mu}_pulley").id for mu in self.layered])
        self._insertion_site = np.array([m.site(f"{p}{mu}_insertion").id for mu in MUSCLES])
        self._layered_insertion = [MUSCLES.index(mu) for mu in self.layered]
        self._pulley_rest_mm = np.zeros((len(self.layered), 3))  # set by the plant's first reset

    # ------------------------------------------------------------------ this eye <-> a monocular plant
    def _index(self, mono: mujoco.MjModel) -> dict:
        """Indices into the binocular MjData of a monocular model's qpos, qvel, act and ctrl, in its order
        (by name: the monocular plant of this eye's side has the same elements, unprefixed)."""
        if getattr(self, "_maps", None) is None or self._maps[0] is not mono:
            m, p = self.model, f"{self.eye}_"
            qpos, dof, act, ctrl = [], [], [], []
            for j in range(mono.njnt):
                b = m.joint(p + mono.joint(j).name).id
                nq = {0: 7, 1: 4}.get(int(mono.jnt_type[j]), 1)
                nv = {0: 6, 1: 3}.get(int(mono.jnt_type[j]), 1)
                qpos += range(m.jnt_qposadr[b], m.jnt_qposadr[b] + nq)
                dof += range(m.jnt_dofadr[b], m.jnt_dofadr[b] + nv)
            for i in range(mono.nu):
                b = m.actuator(p + mono.actuator(i).name).id
                ctrl.append(b)
                if mono.actuator_actnum[i]:
                    act += range(m.actuator_actadr[b], m.actuator_actadr[b] + m.actuator_actnum[b])
            self._maps = (mono, {k: np.array(v, dtype=int) for k, v in
                                 (("qpos", qpos), ("qvel", dof), ("act", act), ("ctrl", ctrl))})
        return self._maps[1]

    def copy_to(self, plant: Plant) -> None:
        """Write this eye's state (orientation, tubes, velocities, activations, innervation, time) into a
        monocular :class:`Plant` of the same side and parameters, and refresh its readouts: the
        monocular plant then is this eye (the per-eye QP controller predicts with it)."""
        ix, d, pd = self._index(plant.model), self.data, plant.data
        for k in ("qpos", "qvel", "act", "ctrl"):
            getattr(pd, k)[:] = getattr(d, k)[ix[k]]
        pd.qacc_warmstart[:] = d.qacc_warmstart[ix["qvel"]]
        pd.time = d.time
        plant.forward()

    def load_from(self, plant: Plant) -> None:
        """Set this eye's state from a monocular :class:`Plant` of the same side and parameters (time and
        the other eye are left alone); call the binocular plant's ``forward`` afterwards."""
        ix, d, pd = self._index(plant.model), self.data, plant.data
        for k in ("qpos", "qvel", "act", "ctrl"):
            getattr(d, k)[ix[k]] = getattr(pd, k)
        d.qacc_warmstart[ix["qvel"]] = pd.qacc_warmstart

    @property
    def innervation(self) -> np.ndarray:
        return self.data.ctrl[self.actuators].copy()

    @property
    def activation(self) -> np.ndarray:
        """Muscle activations in [0, 1] (= innervation when activation dynamics are off)."""
        return self.data.act[self._act_adr].copy() if self._has_act else self.innervation

    @property
    def active_tension_g(self) -> np.ndarray:
        """Contractile force of each strand, grams-force (>= 0), at the current state."""
        mujoco.mj_fwdActuation(self.model, self.data)
        return -self.data.actuator_force[self.actuators] / GF

    @property
    def tension_g(self) -> np.ndarray:
        """Total tension (active + passive elastic + viscous) of each strand, grams-force, :attr:`strand_names` order."""
        return self.active_tension_g + self.passive_tension_g + self.viscous_tension_g


class BinocularPlant:
    """Both eyes of the bilaminar active-pulley plant in one MuJoCo model (head fixed).

    Parameters
    ----------
    params, overrides, variant:
        As for :class:`~oculomotor_env.plant.Plant`; both eyes are built from the same parameters
        (the file's right eye, and its mirror image for the left). The parameter file needs
        ``[head] interocular_distance`` (the packaged default has it: 63 mm, Dodgson 2004).

    Innervations: 16 numbers in [0, 1] in :attr:`strand_names` order (:data:`BINOCULAR_STRANDS`:
    ``R_LR_GL`` ... ``R_IO`` then ``L_LR_GL`` ... ``L_IO``; 20 for ``four_recti``), or a mapping from
    those names. Values outside [0, 1] are clipped; a wrong shape, an unknown name or a NaN/inf
    raises ``ValueError``. Per-eye readouts have one row per eye, R then L; per-strand ones follow
    :attr:`strand_names`. ``plant.eye["R"]`` and ``plant.eye["L"]`` are monocular views
    (:class:`EyeView`) with the monocular plant's readouts. See the module docstring for the frame
    and the sign conventions.
    """

    eyes = EYES

    def __init__(
        self,
        params: PlantParams | str | Path | None = None,
        overrides: Mapping[str, object] | None = None,
        variant: str = DEFAULT_VARIANT,
        condition: Mapping[str, object] | None = None,
    ):
        _check_mujoco_version()
        if not isinstance(params, PlantParams):
            params = load_params(params)
        if overrides:
            params = params.with_overrides(overrides)
        self.params = params
        if condition is not None and not isinstance(condition, Mapping):
            raise ValueError(f"condition = {condition!r}; for two eyes name the eye: {{'R': ..., 'L': ...}} (each as "
                             "Plant's condition)")
        unknown = sorted(set(condition or {}) - set(EYES))
        if unknown:
            raise ValueError(f"condition: unknown eye(s) {unknown}; allowed: {list(EYES)}")
        self.conditions = {e: resolve_conditions((condition or {}).get(e)) for e in EYES}
        eye_params = {}
        for e in EYES:
            surgery = surgery_overrides(params, self.conditions[e])
            if surgery:
                eye_params[e] = params.with_overrides(surgery)
        self.plant_model: BinocularPlantModel = build_binocular_model(params, variant, eye_params)
        self.variant = variant
        self.layered = self.plant_model.layered
        self.strand_names = (BINOCULAR_STRANDS if self.layered == ("LR", "MR") and not self.plant_model.compartmented
                             else binocular_strand_names(self.layered, self.plant_model.compartmented))
        self.model = self.plant_model.model
        self.data = mujoco.MjData(self.model)
        self.n_strands = len(self.strand_names)
        self.dt = float(self.model.opt.timestep)
        self.eye = {e: EyeView(self, e) for e in EYES}
        for v in self.eye.values():  # model parameters: the MjData made above reads them at each step
            apply_palsies(self.model, self.plant_model.spec, v.strand_names, self.conditions[v.eye],
                          offset=v.actuators.start, prefix=f"{v.eye}_")
        self._views = tuple(self.eye[e] for e in EYES)
        # the strands' actuators, in strand_names order (each eye's are contiguous, the eyes' are not)
        self._ctrl_ids = np.concatenate([np.arange(v.actuators.start, v.actuators.stop) for v in self._views])
        self._act_adr = np.concatenate([v._act_adr for v in self._views])
        self._has_act = all(v._has_act for v in self._views)
        self.eye_position_mm = np.array([v.position_mm for v in self._views])
        self._warn_view = self.data.warning.number[_index(sorted(int(w) for w in _INSTABILITY_WARNINGS))]  # a live view
        self._half_dt = 0.5 * self.dt
        self.reset()
        for v in self._views:  # reference positions for the shift readouts: the rest configuration
            v._pulley_rest_mm = v.pulley_position_mm.copy()

    # ------------------------------------------------------------------ control and stepping
    def _as_innervation(self, values) -> np.ndarray:
        names = self.strand_names
        if isinstance(values, Mapping):
            unknown = sorted(set(values) - set(names))
            if unknown:
                raise ValueError(f"unknown strand name(s) {unknown}; strands are {list(names)}")
            a = self.data.ctrl[self._ctrl_ids].copy()
            for k, v in values.items():
                a[names.index(k)] = v
        else:
            a = np.asarray(values, dtype=float)
            if a.shape != (self.n_strands,):
                raise ValueError(f"innervation must have shape ({self.n_strands},) in the order {list(names)}, "
                                 f"got shape {a.shape}")
        if not np.all(np.isfinite(a)):
            raise ValueError(f"innervation contains NaN or inf for {[names[i] for i in np.flatnonzero(~np.isfinite(a))]}")
        return np.clip(a, 0.0, 1.0)

    def set_innervation(self, values: Sequence[float] | Mapping[str, float] | np.ndarray) -> np.ndarray:
        """Set the 16 innervations (array in ``strand_names`` order, or {name: value}); returns the clipped array."""
        a = self._as_innervation(values)
        self.data.ctrl[self._ctrl_ids] = a
        return a

    @property
    def innervation(self) -> np.ndarray:
        return self.data.ctrl[self._ctrl_ids].copy()

    @property
    def time(self) -> float:
        """Simulated time since reset, s."""
        return float(self.data.time)

    def step(self, n: int = 1) -> None:
        """Advance ``n`` physics steps with the current innervation; readouts are then fresh (as
        :meth:`Plant.step <oculomotor_env.plant.Plant.step>`: the first half of the next step is done
        at the end). Raises :class:`PlantDivergenceError` when the state becomes non-finite or MuJoCo
        reports an instability."""
        if type(n) is not int or n < 1:
            n = _check_step_count(n)
        m, d = self.model, self.data
        t_expected = d.time + n * self.dt
        mujoco.mj_step2(m, d)
        if n > 1:
            mujoco.mj_step(m, d, n - 1)
        mujoco.mj_step1(m, d)
        if abs(d.time - t_expected) > self._half_dt or self._warning_count() != self._warnings_at_reset:
            self.diverged = True
            raise PlantDivergenceError(f"simulation diverged at t = {d.time:.4f} s (non-finite state or MuJoCo "
                                       "instability warning); reset the plant or restore a saved state")

    def forward(self) -> None:
        """Recompute every derived quantity from the state (after writing ``plant.data`` directly)."""
        mujoco.mj_forward(self.model, self.data)

    def _warning_count(self) -> int:
        return sum(self._warn_view.tolist())

    # ------------------------------------------------------------------ reset and state
    def reset(self, gaze_deg=None, torsion_deg=0.0, innervation=None, activation=None) -> None:
        """Reset to primary position, or to gazes in head-frame Fick degrees: ``gaze_deg`` is one
        ``(horizontal, vertical)`` for both eyes or one row per eye (shape (2, 2), R then L).

        Each orientation obeys Listing's law plus ``torsion_deg`` (one number, or one per eye) about
        the line of sight; velocities, tube and follower displacements are zero; innervation
        (default 0, 16 values) and activation (default = innervation) are set as given."""
        m, d = self.model, self.data
        mujoco.mj_resetData(m, d)
        self.diverged = False
        gazes = np.zeros((2, 2)) if gaze_deg is None else np.asarray(gaze_deg, dtype=float)
        if gazes.shape == (2,):
            gazes = np.tile(gazes, (2, 1))
        if gazes.shape != (2, 2) or not np.all(np.isfinite(gazes)) or np.any(np.abs(gazes) > 60):
            raise ValueError(f"gaze_deg must be (horizontal, vertical) or one such row per eye (R, L), finite and "
                             f"within +/-60 deg, got {gaze_deg!r}")
        try:
            torsions = np.broadcast_to(np.asarray(torsion_deg, dtype=float), (2,))
        except (TypeError, ValueError):
            torsions = None
        if torsions is None or not np.all(np.isfinite(torsions)) or np.any(np.abs(torsions) > 60):
            raise ValueError(f"torsion_deg must be one number or one per eye (R, L), finite and within +/-60 deg, "
                             f"got {torsion_deg!r}")
        for v, g, t in zip(self._views, gazes, torsions):
            q = kin.listing_quat(g[0], g[1]) if np.any(g) else np.array([1.0, 0.0, 0.0, 0.0])
            if t:
                q = kin.quat_multiply(q, kin.axis_angle_quat([1, 0, 0], float(t)))
            d.qpos[v._ball_qpos : v._ball_qpos + 4] = q
        a = self._as_innervation(innervation) if innervation is not None else np.zeros(self.n_strands)
        d.ctrl[self._ctrl_ids] = a
        if self._has_act:
            d.act[self._act_adr] = a if activation is None else self._as_innervation(activation)
        mujoco.mj_forward(m, d)
        self._warnings_at_reset = self._warning_count()

    def set_eye_states(self, states: Mapping[str, np.ndarray], plants: Mapping[str, Plant]) -> None:
        """Set each eye from a monocular state (``Plant.get_state`` of ``plants[eye]``, a monocular plant of
        that eye's side: e.g. a settled fixation state); time restarts at 0 and readouts are refreshed."""
        for eye in EYES:
            mono = plants[eye]
            mono.set_state(states[eye])
            self.eye[eye].load_from(mono)
        self.data.time = 0.0
        mujoco.mj_forward(self.model, self.data)
        self.diverged = False
        self._warnings_at_reset = self._warning_count()

    def get_state(self) -> np.ndarray:
        """Full physics state of both eyes (time, qpos, qvel, activations, innervation, ...), a flat copy."""
        state = np.empty(mujoco.mj_stateSize(self.model, _STATE))
        mujoco.mj_getState(self.model, self.data, state, _STATE)
        return state

    def set_state(self, state: np.ndarray) -> None:
        """Restore a state from :meth:`get_state`; readouts are refreshed."""
        state = np.asarray(state, dtype=float)
        size = mujoco.mj_stateSize(self.model, _STATE)
        if state.shape != (size,):
            raise ValueError(f"state must have shape ({size},), got {state.shape}")
        if not np.all(np.isfinite(state)):
            raise ValueError("state contains NaN or inf")
        mujoco.mj_setState(self.model, self.data, state, _STATE)
        mujoco.mj_forward(self.model, self.data)
        self.diverged = False
        self._warnings_at_reset = self._warning_count()

    # ------------------------------------------------------------------ readouts, one row per eye
    @property
    def quaternion(self) -> np.ndarray:
        """(2, 4) eye orientations (w, x, y, z), eye frame -> head frame, R then L."""
        return np.array([v.quaternion for v in self._views])

    @property
    def fick_deg(self) -> np.ndarray:
        """(2, 3) head-frame Fick (horizontal, vertical, torsion) of each eye, deg (horizontal > 0: toward the subject's right)."""
        return np.array([v.fick_deg for v in self._views])

    @property
    def gaze_direction(self) -> np.ndarray:
        """(2, 3) unit lines of sight in the head frame, R then L."""
        return np.array([v.gaze_direction for v in self._views])

    @property
    def torsion_deg(self) -> np.ndarray:
        """(2,) torsion of each eye relative to Listing's plane, deg (a rotation about +x > 0)."""
        return np.array([v.torsion_deg for v in self._views])

    @property
    def vergence_deg(self) -> float:
        """Horizontal vergence ``horizontal(L) - horizontal(R)``, deg (> 0 converging)."""
        f = self.fick_deg
        return vergence_deg(f[0, 0], f[1, 0])

    @property
    def angular_velocity_deg_s(self) -> np.ndarray:
        """(2, 3) eye angular velocities in the head frame, deg/s."""
        return np.array([v.angular_velocity_deg_s for v in self._views])

    @property
    def eye_speed_deg_s(self) -> np.ndarray:
        """(2,) eye speeds, deg/s."""
        return np.array([v.eye_speed_deg_s for v in self._views])

    @property
    def activation(self) -> np.ndarray:
        """(16,) muscle activations, ``strand_names`` order."""
        return self.data.act[self._act_adr].copy() if self._has_act else self.innervation

    @property
    def tension_g(self) -> np.ndarray:
        """(16,) total strand tensions (active + passive + viscous), grams-force, ``strand_names`` order."""
        return np.concatenate([v.tension_g for v in self._views])

    @property
    def strand_length_mm(self) -> np.ndarray:
        """(16,) musculotendon path lengths, mm, ``strand_names`` order."""
        return np.concatenate([v.strand_length_mm for v in self._views])

    @property
    def pulley_position_mm(self) -> np.ndarray:
        """(2, n, 3) pulleys of each eye's bilaminar recti (``layered`` order), mm, head frame."""
        return np.array([v.pulley_position_mm for v in self._views])

    @property
    def pulley_shift_mm(self) -> np.ndarray:
        """(2, n, 3) pulley displacements from the rest configuration, mm."""
        return np.array([v.pulley_shift_mm for v in self._views])

    def target_gaze_deg(self, point_mm) -> np.ndarray:
        """(2, 2) head-frame Fick (horizontal, vertical) with which each eye fixates ``point_mm`` (head frame, mm)."""
        return np.array([eye_target_deg(point_mm, v.position_mm) for v in self._views])

    def summary(self) -> dict:
        """The main readouts as plain Python (for printing and logging)."""
        return {
            "time_s": self.time,
            "fick_deg": dict(zip(EYES, self.fick_deg.tolist())),
            "vergence_deg": self.vergence_deg,
            "eye_speed_deg_s": dict(zip(EYES, self.eye_speed_deg_s.tolist())),
            "innervation": dict(zip(self.strand_names, self.innervation.tolist())),
            "tension_g": dict(zip(self.strand_names, self.tension_g.tolist())),
        }
