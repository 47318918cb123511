"""The eye plant: owns the MjModel/MjData and gives readouts in user units. No RL in here.

Every readout is consistent with the current state: :meth:`Plant.step` refreshes the derived
quantities (``mj_forward``) after integrating, so positions, tendon lengths and forces never lag
one step behind (shared/notes/ecosystem.md).

Units at this surface: degrees, deg/s, millimetres, mm/s and grams-force, as the names say.
Conventions (frame, Fick/Helmholtz, Listing torsion): :mod:`oculomotor_env.kinematics`.
"""

from __future__ import annotations

import math
from pathlib import Path
from typing import Mapping, Sequence

import mujoco
import numpy as np

from oculomotor_env import kinematics as kin
from oculomotor_env.model import STRANDS, SUSPENSIONS, PlantModel, build_plant_model, layer_pairs, suspension_names
from oculomotor_env.conditions import apply_palsies, resolve_conditions, surgery_overrides
from oculomotor_env.params import DEFAULT_VARIANT, MUSCLES, PlantParams, load_params
from oculomotor_env.units import GF

__all__ = ["Plant", "PlantDivergenceError", "UnvalidatedMuJoCoWarning", "STRANDS", "SUSPENSIONS", "VALIDATED_MUJOCO"]

VALIDATED_MUJOCO = ("4.0.1", "4.1.0", "4.2.0")
"""MuJoCo releases on which the packaged plant's physics fingerprint (tests/test_fingerprint.py)
was measured and matches its golden values; on any other, :class:`Plant` warns once."""

_M2MM = 1e3
_INV_GF = 1.0 / GF
_R2D = 180.0 / np.pi
_STATE = mujoco.mjtState.mjSTATE_INTEGRATION  # qpos, qvel, act, ctrl, time, ... : everything
_INSTABILITY_WARNINGS = (
    mujoco.mjtWarning.mjWARN_BADQACC,
    mujoco.mjtWarning.mjWARN_BADQVEL,
    mujoco.mjtWarning.mjWARN_BADQPOS,
    mujoco.mjtWarning.mjWARN_BADCTRL,
)


def _index(ids) -> slice | np.ndarray:
    """A slice for contiguous ascending ids (a view, cheaper than fancy indexing), else the array."""
    ids = np.asarray(ids, dtype=int)
    if len(ids) and np.array_equal(ids, np.arange(ids[0], ids[0] + len(ids))):
        return slice(int(ids[0]), int(ids[0]) + len(ids))
    return ids


def _concurrent_use():
    raise RuntimeError(
        "this Plant (or the env around it) is being stepped from two threads at once; a Plant and a "
        "single env are not thread-safe (concurrent MuJoCo steps on one MjData crash the process): "
        "give each thread its own env, or use the batched vector env (oculomotor_env.envs.vector), "
        "which runs its plants on threads safely"
    )


def _check_step_count(n) -> int:
    """``n`` as a Python int >= 1, or ``ValueError`` (0, negatives, 2.5, True, strings)."""
    if isinstance(n, (bool, np.bool_)) or not isinstance(n, (int, np.integer)):
        raise ValueError(f"n must be an integer number of steps >= 1, got {n!r} ({type(n).__name__})")
    if n < 1:
        raise ValueError(f"n must be an integer number of steps >= 1, got {n!r}")
    return int(n)


class PlantDivergenceError(RuntimeError):
    """The simulation became non-finite or MuJoCo reported an instability."""


class UnvalidatedMuJoCoWarning(UserWarning):
    """The installed MuJoCo is not one on which the plant's physics was validated."""


_version_checked = False


def _check_mujoco_version() -> None:
    """Warn once per process when the installed MuJoCo is not in :data:`VALIDATED_MUJOCO`."""
    global _version_checked
    if _version_checked:
        return
    _version_checked = True
    if mujoco.__version__ not in VALIDATED_MUJOCO:
        import warnings

        warnings.warn(
            f"MuJoCo {mujoco.__version__} is not one of the versions the plant's physics was validated on "
            f"({', '.join(VALIDATED_MUJOCO)}): its step may integrate the plant differently (MuJoCo 4.2.0 did, "
            "under the implicitfast integrator). Check it with `python -m pytest tests/test_fingerprint.py` in a "
            "checkout, or install a validated version: pip install -c constraints.txt ...",
            UnvalidatedMuJoCoWarning,
            stacklevel=3,
        )


class Plant:
    """The bilaminar active-pulley eye plant (right eye, head fixed).

    Parameters
    ----------
    params:
        A :class:`PlantParams`, a path to a parameter TOML file, or None for the packaged
        default (``oculomotor_env/params/plant_default.toml``).
    overrides:
        ``{"dotted.path": value}`` replacements in the file's units, e.g.
        ``{"pulleys.LR.outer_prestrain": 0.3}``; validated like the file.
    variant:
        ``"horizontal"`` (default): LR and MR bilaminar on moving pulley tubes, SR and IR on fixed
        pulleys. ``"four_recti"``: SR and IR bilaminar too, each with its own tube (12 strands).
        ``"lr_compartments"``: the default plant with the LR split into a superior and an inferior
        compartment, each with its own GL and OL strand and innervation (10 strands: LR_GLS, LR_OLS,
        LR_GLI, LR_OLI, MR_GL, ...); a compartmental palsy is a :class:`~oculomotor_env.conditions.Condition`
        with ``compartment="superior"`` (or ``"inferior"``).
    side:
        ``"right"`` (default): the parameter file's eye. ``"left"``: its mirror image across the head's
        mid-sagittal plane (nasal and temporal swapped), at the same origin. Angles stay in the head
        frame for either eye: horizontal > 0 is a turn toward the subject's right (abduction of a right
        eye, adduction of a left one), torsion > 0 a rotation about +x (extorsion of a right eye,
        intorsion of a left one). Both eyes in one model: :class:`oculomotor_env.binocular.BinocularPlant`.
    condition:
        None (healthy), a named palsy or surgery of ``oculomotor_env/params/conditions.toml``
        (``"abducens_palsy_complete"``, ``"mr_recession_6mm"``, ...), a
        :class:`~oculomotor_env.conditions.Condition` or :class:`~oculomotor_env.conditions.Surgery`,
        or a list of them (see :mod:`oculomotor_env.conditions`). A surgery changes the parameters
        before the model is built; a palsy scales its muscles' active force in the built model.

    Innervations are numbers in [0, 1] in the order :attr:`strand_names`: 8 for the default plant
    (:data:`STRANDS`: LR_GL, LR_OL, MR_GL, MR_OL, SR, IR, SO, IO), 12 for ``four_recti`` (LR_GL,
    LR_OL, MR_GL, MR_OL, SR_GL, SR_OL, IR_GL, IR_OL, SO, IO). Values outside [0, 1] are clipped to
    it; a wrong shape, an unknown name or a NaN/inf raises ``ValueError``. The pulley readouts
    (``pulley_position_mm``, ...) have one row per bilaminar rectus, in :attr:`layered` order.
    """

    strand_names = STRANDS
    suspension_names = SUSPENSIONS

    def __init__(
        self,
        params: PlantParams | str | Path | None = None,
        overrides: Mapping[str, object] | None = None,
        variant: str = DEFAULT_VARIANT,
        side: str = "right",
        condition=None,
    ):
        _check_mujoco_version()
        if not isinstance(params, PlantParams):
            params = load_params(params)
        if overrides:
            params = params.with_overrides(overrides)
        self.conditions = resolve_conditions(condition)
        surgery = surgery_overrides(params, self.conditions)
        if surgery:
            params = params.with_overrides(surgery)
        self.params = params
        self._busy = False  # set while MuJoCo steps (cheap detection of concurrent use)
        self.plant_model: PlantModel = build_plant_model(params, variant, side)
        self.variant, self.side = variant, side
        self.layered = self.plant_model.layered  # the bilaminar recti (rows of the pulley readouts)
        if variant != DEFAULT_VARIANT:  # instance names; the default plant keeps the class constants
            self.strand_names = self.plant_model.strand_names
            self.suspension_names = suspension_names(self.layered)
        self.model = self.plant_model.model
        apply_palsies(self.model, self.plant_model.spec, self.strand_names, self.conditions)
        self.data = mujoco.MjData(self.model)
        m = self.model

        self.n_strands = len(self.strand_names)
        self.dt = float(m.opt.timestep)
        self._ball_qpos = int(m.jnt_qposadr[m.joint("globe").id])
        self._ball_dof = int(m.jnt_dofadr[m.joint("globe").id])
        self._strand_tendon = np.array([m.actuator_trnid[i, 0] for i in range(self.n_strands)])
        strands = self.plant_model.strands
        self._passive_slack = np.array([s.passive_slack_length for s in strands])
        self._passive_k2 = np.array([s.passive_k2 for s in strands])
        self._passive_k2_gf = self._passive_k2 / GF
        self._passive_k2_gf_list, self._passive_slack_list = self._passive_k2_gf.tolist(), self._passive_slack.tolist()
        self._damping_gf = np.array([s.damping for s in strands]) / GF
        self._damping_gf_list = self._damping_gf.tolist()
        self._lopt = np.array([s.optimal_length for s in strands])
        self._lts = np.array([s.tendon_slack for s in strands])
        self._susp_tendon = np.array([m.tendon(n).id for n in self.suspension_names])
        names = [m.tendon(i).name for i in range(m.ntendon)]
        coupling = [names.index(f"{mu}_coupling") if f"{mu}_coupling" in names else -1 for mu in self.layered]
        self._coupling_tendon = np.array([max(c, 0) for c in coupling])
        self._coupling_on = np.array([c >= 0 for c in coupling], dtype=float)
        ids = self._coupling_tendon
        self._coupling_k_gf = m.tendon_stiffness[ids] / GF * self._coupling_on
        self._coupling_c_gf = m.tendon_damping[ids] / GF * self._coupling_on
        band = m.tendon_lengthspring[ids]
        self._coupling_rest = band[:, 1].copy()  # the rest length (a two-sided spring's band is [L0, L0])
        self._coupling_pulls_only = bool(np.any(band[:, 1] > band[:, 0]))  # a dead band below L0: it only pulls
        self._susp_k = np.array([s.stiffness for s in self.plant_model.suspensions])
        self._susp_rest = np.array([s.rest_length for s in self.plant_model.suspensions])
        self._pulley_site = np.array([m.site(f"{mu}_pulley").id for mu in self.layered])
        self._insertion_site = np.array([m.site(f"{mu}_insertion").id for mu in MUSCLES])
        self._layered_insertion = [MUSCLES.index(mu) for mu in self.layered]
        self._tube_body = np.array([m.body(f"{mu}_tube").id for mu in self.layered])
        # insertion_tension_g: each muscle's strand at the sclera (a bilaminar one's GL; a compartmented
        # one's first GL, the other compartments' GLs added as (row, strand) pairs)
        comp = self.plant_model.compartmented
        gls = {mu: [self.strand_names.index(gl) for gl, _ in layer_pairs(mu, comp)] for mu in self.layered}
        self._insertion_strand = [gls[mu][0] if mu in gls else self.strand_names.index(mu) for mu in MUSCLES]
        self._insertion_extra = [(MUSCLES.index(mu), j) for mu, ids in gls.items() for j in ids[1:]]
        self._coupled_rows = [MUSCLES.index(mu) for mu in self.layered]
        self._globe_body = m.body("globe").id
        act_adr = np.array([m.actuator_actadr[i] for i in range(self.n_strands)])
        self._has_act = bool(np.all(act_adr >= 0))
        self._act_adr = _index(act_adr) if self._has_act else act_adr
        self._warn_ids = _index(sorted(int(w) for w in _INSTABILITY_WARNINGS))
        self._warn_numbers = self.data.warning.number  # a live view of MjData's warning counters
        self._warn_view = self._warn_numbers[self._warn_ids]  # the instability counters (a live view too)
        self._half_dt = 0.5 * self.dt
        self.reset()
        # reference positions for the shift readouts: the model's rest configuration
        self._pulley_rest_mm = self.data.site_xpos[self._pulley_site].copy() * _M2MM

    # ------------------------------------------------------------------ control and stepping
    def _as_innervation(self, values: Sequence[float] | Mapping[str, float] | np.ndarray) -> np.ndarray:
        names = self.strand_names
        if isinstance(values, Mapping):
            unknown = sorted(set(values) - set(names))
            if unknown:
                raise ValueError(f"unknown strand name(s) {unknown}; strands are {list(names)}")
            a = self.data.ctrl[: self.n_strands].copy()
            for k, v in values.items():
                a[names.index(k)] = v
        else:
            a = np.asarray(values, dtype=float)
            if a.shape != (self.n_strands,):
                raise ValueError(
                    f"innervation must have shape ({self.n_strands},) in the order {list(names)}, got shape {a.shape}"
                )
        if not np.all(np.isfinite(a)):
            bad = [names[i] for i in np.flatnonzero(~np.isfinite(a))]
            raise ValueError(f"innervation contains NaN or inf for {bad}")
        return np.clip(a, 0.0, 1.0)

    def set_innervation(self, values: Sequence[float] | Mapping[str, float] | np.ndarray) -> np.ndarray:
        """Set the innervations (array in ``strand_names`` order, or {name: value}); returns the clipped array."""
        a = self._as_innervation(values)
        self.data.ctrl[: self.n_strands] = a
        return a

    @property
    def innervation(self) -> np.ndarray:
        return self.data.ctrl[: self.n_strands].copy()

    @property
    def time(self) -> float:
        """Simulated time since reset, s."""
        return float(self.data.time)

    def step(self, n: int = 1) -> None:
        """Advance ``n`` physics steps with the current innervation; readouts are then fresh.

        Bit-identical to ``n`` calls of ``mj_step``, at the cost of exactly ``n`` steps: MuJoCo's
        step is split in two halves (``mj_step1``: positions and velocities; ``mj_step2``:
        actuation, acceleration, integration). The first half of the next step is done here, at
        the end, so the kinematic readouts (orientation, tendon lengths and velocities, pulley
        positions) are those of the new state, and the next call starts with the second half.
        This relies on stage 1 being fresh when ``step`` is called, which :meth:`reset`,
        :meth:`set_state` and :meth:`forward` guarantee; call :meth:`forward` after writing
        ``plant.data`` directly.

        Raises ``ValueError`` if ``n`` is not an integer >= 1 (nothing is stepped then), and
        :class:`PlantDivergenceError` if the state becomes non-finite or MuJoCo reports
        an instability (MuJoCo would otherwise reset the state silently: its clock then restarts
        at 0, which is what the cheap check here looks for).
        """
        if type(n) is not int or n < 1:
            n = _check_step_count(n)
        if self._busy:
            _concurrent_use()
        self._busy = True  # MuJoCo releases the GIL while it steps: a second thread sees the flag
        m, d = self.model, self.data
        t_expected = d.time + n * self.dt
        try:
            mujoco.mj_step2(m, d)
            if n > 1:
                mujoco.mj_step(m, d, n - 1)
            mujoco.mj_step1(m, d)
        finally:
            self._busy = False
        # MuJoCo checks qpos, qvel and qacc every step (non-finite or huge -> warning + reset)
        if abs(d.time - t_expected) > self._half_dt or sum(self._warn_view.tolist()) != self._warnings_at_reset:
            self._raise_divergence()

    def refresh_actuation(self) -> None:
        """Recompute the actuation stage (actuator forces) at the current state and innervation."""
        mujoco.mj_fwdActuation(self.model, self.data)

    def forward(self) -> None:
        """Recompute every derived quantity from the state (after writing ``plant.data`` directly)."""
        mujoco.mj_forward(self.model, self.data)

    def _warning_count(self) -> int:
        return sum(self._warn_view.tolist())  # tolist + sum: 5x cheaper than ndarray.sum

    def _raise_divergence(self) -> None:
        self.diverged = True
        raise PlantDivergenceError(
            f"simulation diverged at t = {self.data.time:.4f} s (non-finite state or MuJoCo instability warning: "
            f"{self._warning_count() - self._warnings_at_reset} new); reset the plant or restore a saved state"
        )

    # ------------------------------------------------------------------ reset and state
    def reset(
        self,
        gaze_deg: Sequence[float] | None = None,
        torsion_deg: float = 0.0,
        innervation: Sequence[float] | Mapping[str, float] | None = None,
        activation: Sequence[float] | None = None,
    ) -> None:
        """Reset to primary position, or to a gaze ``(horizontal, vertical)`` in Fick degrees.

        The orientation obeys Listing's law plus ``torsion_deg`` about the line of sight; all
        velocities, tube and follower displacements are zero; innervation (default 0) and
        activation (default = innervation) are set as given.
        """
        if self._busy:
            _concurrent_use()
        m, d = self.model, self.data
        mujoco.mj_resetData(m, d)
        self.diverged = False
        q = np.array([1.0, 0.0, 0.0, 0.0])
        if gaze_deg is not None:
            g = np.asarray(gaze_deg, dtype=float)
            if g.shape != (2,) or not np.all(np.isfinite(g)) or np.any(np.abs(g) > 60):
                raise ValueError(f"gaze_deg must be 2 finite angles (horizontal, vertical) within +/-60 deg, got {gaze_deg!r}")
            q = kin.listing_quat(g[0], g[1])
        if torsion_deg:
            if not np.isfinite(torsion_deg) or abs(torsion_deg) > 60:
                raise ValueError(f"torsion_deg must be finite and within +/-60 deg, got {torsion_deg!r}")
            q = kin.quat_multiply(q, kin.axis_angle_quat([1, 0, 0], torsion_deg))
        d.qpos[self._ball_qpos : self._ball_qpos + 4] = q
        a = self._as_innervation(innervation) if innervation is not None else np.zeros(self.n_strands)
        d.ctrl[: self.n_strands] = a
        if self._has_act:
            act = a if activation is None else self._as_innervation(activation)
            d.act[self._act_adr] = act
        mujoco.mj_forward(m, d)
        self._warnings_at_reset = self._warning_count()

    def get_state(self) -> np.ndarray:
        """Full physics state (time, qpos, qvel, activations, innervation, ...) as a flat copy."""
        state = np.empty(mujoco.mj_stateSize(self.model, _STATE))
        mujoco.mj_getState(self.model, self.data, state, _STATE)
        return state

    def set_state(self, state: np.ndarray) -> None:
        """Restore a state from :meth:`get_state`; readouts are refreshed."""
        if self._busy:
            _concurrent_use()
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

    # ------------------------------------------------------------------ eye orientation
    @property
    def quaternion(self) -> np.ndarray:
        """Eye orientation (w, x, y, z), eye frame -> head frame."""
        return self.data.qpos[self._ball_qpos : self._ball_qpos + 4].copy()

    @property
    def rotation_matrix(self) -> np.ndarray:
        """Eye orientation as a rotation matrix (columns: eye axes in the head frame), a copy."""
        return self.data.xmat[self._globe_body].reshape(3, 3).copy()

    @property
    def rotation_vector_deg(self) -> np.ndarray:
        return kin.quat_to_rotvec(self.quaternion)

    @property
    def fick_deg(self) -> np.ndarray:
        """(horizontal, vertical, torsion), deg: abduction, elevation, extorsion > 0."""
        return kin.fick_from_matrix(self.data.xmat[self._globe_body].reshape(3, 3))

    @property
    def helmholtz_deg(self) -> np.ndarray:
        return kin.helmholtz_angles(self.quaternion)

    @property
    def gaze_direction(self) -> np.ndarray:
        """Unit line of sight in the head frame."""
        return self.data.xmat[self._globe_body][[0, 3, 6]].copy()

    @property
    def torsion_deg(self) -> float:
        """Torsion relative to Listing's plane, deg (extorsion > 0)."""
        q = self.data.qpos[self._ball_qpos : self._ball_qpos + 4]
        sign = 1.0 if q[0] >= 0 else -1.0
        return 2.0 * math.atan2(sign * q[1], sign * q[0]) * _R2D

    @property
    def angular_velocity_deg_s(self) -> np.ndarray:
        """Eye angular velocity in the head frame (MuJoCo axes x, y, z), deg/s."""
        w_local = self.data.qvel[self._ball_dof : self._ball_dof + 3]
        return self.data.xmat[self._globe_body].reshape(3, 3) @ w_local * _R2D

    @property
    def eye_speed_deg_s(self) -> float:
        return float(np.linalg.norm(self.data.qvel[self._ball_dof : self._ball_dof + 3]) * _R2D)

    # ------------------------------------------------------------------ strands
    @property
    def activation(self) -> np.ndarray:
        """Muscle activations in [0, 1] (= innervation when activation dynamics are off)."""
        if self._has_act:
            return self.data.act[self._act_adr].copy()
        return self.innervation

    @property
    def strand_length_mm(self) -> np.ndarray:
        """Musculotendon path length of each strand, mm."""
        return self.data.ten_length[self._strand_tendon] * _M2MM

    @property
    def strand_velocity_mm_s(self) -> np.ndarray:
        """Lengthening rate of each strand, mm/s (> 0 lengthening)."""
        return self.data.ten_velocity[self._strand_tendon] * _M2MM

    @property
    def normalized_fiber_length(self) -> np.ndarray:
        """(L - tendon slack) / optimal length: the Hill muscle's L/L0."""
        return (self.data.ten_length[self._strand_tendon] - self._lts) / self._lopt

    @property
    def active_tension_g(self) -> np.ndarray:
        """Contractile force a*FL*FV*F0 of each strand, grams-force (>= 0), at the current state."""
        mujoco.mj_fwdActuation(self.model, self.data)  # the actuation stage is one substep behind after step()
        return -self.data.actuator_force[: self.n_strands] / GF

    @property
    def passive_tension_g(self) -> np.ndarray:
        """Passive elastic force of each strand, grams-force (>= 0)."""
        stretch = self.data.ten_length[self._strand_tendon] - self._passive_slack
        np.maximum(stretch, 0.0, out=stretch)
        stretch *= stretch
        stretch *= self._passive_k2_gf
        return stretch

    @property
    def viscous_tension_g(self) -> np.ndarray:
        """Viscous force of each strand (muscle viscosity x lengthening rate), grams-force (< 0 shortening)."""
        return self._damping_gf * self.data.ten_velocity[self._strand_tendon]

    @property
    def tension_g(self) -> np.ndarray:
        """Total tension of each strand (active + passive elastic + viscous), grams-force, in STRANDS order."""
        d = self.data
        mujoco.mj_fwdActuation(self.model, d)  # the actuation stage is one substep behind after step()
        ids = self._strand_tendon
        return self._tension_from(d.ten_length[ids].tolist(), d.actuator_force[: self.n_strands].tolist(),
                                  d.ten_velocity[ids].tolist())

    def _tension_from(self, length: list, active_force: list, velocity: list) -> np.ndarray:
        """Total tension (gf) from strand path lengths (m), actuator forces (N, <= 0) and lengthening
        rates (m/s), as lists.

        Plain Python on 8 numbers: cheaper than a chain of tiny numpy calls (the env's step uses it).
        """
        return np.array([k * (x - s) * (x - s) * (x > s) - f * _INV_GF + b * v
                         for k, x, s, f, b, v in zip(self._passive_k2_gf_list, length, self._passive_slack_list,
                                                     active_force, self._damping_gf_list, velocity)])

    @property
    def coupling_tension_g(self) -> np.ndarray:
        """Layer-coupling force of each bilaminar rectus (extra GL tension anterior of the tube), grams-force."""
        d, ids = self.data, self._coupling_tendon
        stretch = d.ten_length[ids] - self._coupling_rest
        if self._coupling_pulls_only:
            stretch = np.maximum(stretch, 0.0)
        return self._coupling_k_gf * stretch + self._coupling_c_gf * d.ten_velocity[ids]

    @property
    def insertion_tension_g(self) -> np.ndarray:
        """Tension at the scleral insertion of LR, MR, SR, IR, SO, IO, grams-force: the GL's tension
        plus the layer coupling's for the bilaminar recti (rigid tendons), the strand's for the others."""
        tension = self.tension_g
        out = tension[self._insertion_strand]
        for row, j in self._insertion_extra:  # a compartmented rectus: its other compartments' GLs
            out[row] += tension[j]
        out[self._coupled_rows] += self.coupling_tension_g
        return out

    # ------------------------------------------------------------------ pulleys and suspensions
    @property
    def suspension_force_g(self) -> np.ndarray:
        """Tension of the suspensions (``suspension_names`` order: 16, 8 per tube; 32 for four_recti), grams-force (>= 0)."""
        stretch = np.maximum(self.data.ten_length[self._susp_tendon] - self._susp_rest, 0.0)
        return self._susp_k * stretch / GF

    @property
    def pulley_position_mm(self) -> np.ndarray:
        """(n, 3) positions of the pulleys of the bilaminar recti (``layered``: LR and MR, 2 rows; four_recti
        4 rows) at the OL insertion on the tube, mm, head frame."""
        return self.data.site_xpos[self._pulley_site] * _M2MM

    @property
    def pulley_shift_mm(self) -> np.ndarray:
        """(n, 3) pulley displacement of the bilaminar recti from the model's rest configuration, mm."""
        return self.pulley_position_mm - self._pulley_rest_mm

    @property
    def insertion_position_mm(self) -> np.ndarray:
        """(6, 3) scleral insertions of LR, MR, SR, IR, SO, IO, mm, head frame."""
        return self.data.site_xpos[self._insertion_site] * _M2MM

    @property
    def pulley_to_insertion_mm(self) -> np.ndarray:
        """Distance from each bilaminar rectus's pulley to its scleral insertion (the APH invariant), mm."""
        return np.linalg.norm(self.pulley_position_mm - self.insertion_position_mm[self._layered_insertion], axis=1)

    # ------------------------------------------------------------------ mechanics
    def tendon_jacobian(self) -> np.ndarray:
        """Dense (ntendon, nv) Jacobian of tendon lengths w.r.t. generalized velocities."""
        m, d = self.model, self.data
        J = np.zeros((m.ntendon, m.nv))
        mujoco.mju_sparse2dense(J, d.ten_J, m.ten_J_rownnz, m.ten_J_rowadr, m.ten_J_colind)
        return J

    def moment_arms_mm(self) -> np.ndarray:
        """(n_strands, 3) torque on the globe per unit strand tension, head frame, mm.

        Row i is the globe torque (N m) per newton of tension in strand i, times 1000. Signs:
        +z adduction, -y elevation, +x extorsion (right eye).
        """
        J = self.tendon_jacobian()[self._strand_tendon, self._ball_dof : self._ball_dof + 3]
        R = self.data.xmat[self._globe_body].reshape(3, 3)
        return -(J @ R.T) * _M2MM

    def summary(self) -> dict:
        """The main readouts as plain Python (for printing and logging)."""
        return {
            "time_s": self.time,
            "fick_deg": self.fick_deg.tolist(),
            "torsion_deg": self.torsion_deg,
            "eye_speed_deg_s": self.eye_speed_deg_s,
            "innervation": dict(zip(self.strand_names, self.innervation.tolist())),
            "tension_g": dict(zip(self.strand_names, self.tension_g.tolist())),
            "pulley_shift_mm": dict(zip(self.layered, self.pulley_shift_mm.tolist())),
            "pulley_to_insertion_mm": dict(zip(self.layered, self.pulley_to_insertion_mm.tolist())),
        }
