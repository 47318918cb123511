"""The paper's neural controller: a velocity-space quadratic program for the innervations (8; 10 for four_recti).

Each control interval it solves (Wei, Mutawak & Demer, Methods, "Neural controller", eq. 1)::

    minimise   w_a ||A||^2 + (v_eye(A) - v_target)^T W (v_eye(A) - v_target)
    subject to 0 <= A <= 1
               A_LR_OL - A_LR_GL >= d,  A_MR_OL - A_MR_GL >= d    (not during saccades)

``W = w_x I`` in the default Listing mode (3-D angular velocity, torsion from Listing's law);
``W = w_x (I - g g^T)`` in the free mode (only the line of sight ``g`` is controlled, the plant
chooses torsion). The differential innervation constraint (``d = 0.05``) is dropped while the
globe turns at >= 20 deg/s (saccade onset to offset, once per saccade), as in the paper;
``step`` reads the speed after every physics step of a saccade, so the switch is not delayed to
the next decision. ``effort_weights`` (an option, all 1 by default) turns ``||A||^2`` into
``sum_i k_i A_i^2`` for load-sharing studies.

**Prediction.** ``v_eye(A)`` is the head-frame eye angular velocity at the end of a short
*horizon* (default 10 ms = 2 activation time constants) with ``A`` held, predicted from the
MuJoCo plant itself: nine rollouts from the current state (the current innervation and one
perturbation per strand) give the affine map ``v_eye(A) = c + B A`` by secants. Activation
dynamics make the velocity response to an innervation change zero in the first instant; the
horizon lets the prediction see the force build up through the activation filter (the plant's
linear first-order activation is exactly affine in ``A``) and the mechanics' response to it. The
mechanics' response is concave in ``A`` (force-velocity), so after a first solve the model is
refined by Broyden secant updates at the solution (``refinements``, default 2, one extra rollout
each), which makes it exact along the step actually taken. The controller applies ``A`` for
one control interval (default 2 ms) and solves again (receding horizon).

**Target velocity.** Fixation: zero at the target, plus position feedback
``K_p * e`` toward it (``e`` the rotation vector from the current to the target orientation).
Saccade: a minimum-jerk gaze trajectory (Flash & Hogan 1985) from the start to the target, of
duration ``D = slope * amplitude + intercept`` (default 2.7 ms/deg + 37 ms, the main-sequence
duration of Baloh et al. 1975), tracked as feed-forward velocity plus the same feedback.

Pursuit (an option, :meth:`QPController.pursue`): a moving reference, the target's gaze and
gaze velocity at the decision extrapolated at constant velocity, ``gaze(t) = p + v (t - t0)``
with Listing's-law orientations, tracked as feed-forward angular velocity (its derivative, at the
end of the horizon) plus the same feedback. The velocity space of the QP takes it unchanged; a
fixation and a saccade do not use it. The differential constraint holds in pursuit as in
fixation (the paper lifts it only for saccades).

**Solver.** daqp (dense active-set), warm-started from the previous solution. A failed solve
or a non-finite prediction never yields NaN: the controller keeps the previous innervation
(the *safe action*, zero innervation before any success) and reports ``status != "optimal"``.
"""

from __future__ import annotations

import math
from dataclasses import dataclass, field

import daqp
import mujoco
import numpy as np
from scipy.linalg.lapack import dposv

from oculomotor_env import kinematics as kin
from oculomotor_env.model import STRANDS, layer_pairs
from oculomotor_env.plant import Plant

__all__ = ["QPController", "Goal", "minimum_jerk", "effort_weight_vector", "LINEARIZATIONS"]

#: How the controller predicts ``v_eye(A)``: "secant" (9 rollouts + Broyden refinements, the
#: paper reproduction), "structured" (one rollout for the free response, the step's structure
#: for the sensitivity), "linear" (no rollout: the first step's linearisation propagated over
#: the horizon for both, the env baseline's cheap mode).
LINEARIZATIONS = ("secant", "structured", "linear")

_R2D = 180.0 / math.pi
_STATE = mujoco.mjtState.mjSTATE_INTEGRATION
_LR_GL, _LR_OL, _MR_GL, _MR_OL = (STRANDS.index(n) for n in ("LR_GL", "LR_OL", "MR_GL", "MR_OL"))


def _solve_spd(H: np.ndarray, rhs: np.ndarray) -> np.ndarray:
    """``H^-1 rhs`` for a symmetric positive definite ``H`` (LAPACK's Cholesky solve, without
    ``np.linalg.solve``'s Python overhead); a general LU solve if the factorisation fails."""
    _, x, info = dposv(H, rhs)
    return x if info == 0 else np.linalg.solve(H, rhs)


def effort_weight_vector(weights, names: tuple[str, ...] = STRANDS) -> np.ndarray:
    """The per-strand effort multipliers (default all 1) of a plant with strands ``names`` (8 for the
    default plant), checked: names known, values in (0, 100]."""
    n = len(names)
    w = np.ones(n)
    if weights is None:
        return w
    if isinstance(weights, dict):
        unknown = sorted(set(weights) - set(names))
        if unknown:
            raise ValueError(f"effort_weights: unknown strand(s) {unknown}; allowed: {', '.join(names)}")
        for name, value in weights.items():
            w[names.index(name)] = float(value)
    else:
        values = np.asarray(weights, dtype=float)
        if values.shape != (n,):
            raise ValueError(f"effort_weights: {n} values in the order {', '.join(names)} or a mapping, got shape {values.shape}")
        w[:] = values
    for name, value in zip(names, w.tolist()):
        if not (math.isfinite(value) and 0.0 < value <= 100.0):
            raise ValueError(f"effort_weights[{name!r}] = {value!r} is outside (0, 100]")
    return w


def minimum_jerk(s: float) -> tuple[float, float]:
    """Normalised minimum-jerk position and velocity (d/ds) at phase s in [0, 1]."""
    s = min(max(s, 0.0), 1.0)
    return s**3 * (10 - 15 * s + 6 * s * s), 30 * s * s * (1 - s) ** 2


@dataclass
class Goal:
    """What the controller is doing: holding a gaze, or a saccade from ``start`` to ``target``."""

    kind: str  # "fixation" | "saccade" | "pursuit"
    target_deg: np.ndarray  # Fick (horizontal, vertical), deg (a pursuit: the target's gaze at t0)
    start_deg: np.ndarray = field(default_factory=lambda: np.zeros(2))
    t0: float = 0.0
    duration: float = 0.0  # s
    moving: bool = False  # a saccade goal: its movement has begun (the globe reached saccade_speed)
    ended: bool = False  # ... and has ended (back below it): the fixation constraint holds again
    velocity_deg_s: np.ndarray = field(default_factory=lambda: np.zeros(2))  # a pursuit: Fick rates, deg/s

    @property
    def amplitude_deg(self) -> float:
        g0 = kin.gaze_direction(kin.listing_quat(*self.start_deg))
        g1 = kin.gaze_direction(kin.listing_quat(*self.target_deg))
        return math.degrees(math.acos(max(-1.0, min(1.0, float(g0 @ g1)))))


class QPController:
    """The velocity-space QP controller of the paper, driving a :class:`Plant`.

    Parameters (defaults reproduce the paper's set-up; the paper gives no numeric weights)
    ----------
    w_a, w_x:
        Weights of the innervation term (per unit innervation squared) and of the velocity
        error (per (deg/s)^2).
    position_gain:
        Feedback gain K_p from orientation error (deg) to target velocity (deg/s), 1/s.
    differential:
        Required a_OL - a_GL for LR and MR during fixation (0.05 in the paper); ``None`` or
        ``differential_constraint=False`` removes the constraint (a control condition).
    saccade_speed:
        Globe speed (deg/s) at and above which the differential constraint is off (20).
    torsion:
        ``"listing"`` tracks 3-D angular velocity with Listing's-law torsion; ``"free"`` tracks
        the line of sight only and leaves torsion to the plant.
    control_interval, horizon:
        Seconds between decisions, and the prediction horizon (s).
    duration_slope_ms_per_deg, duration_intercept_ms:
        Saccade duration D = slope * amplitude + intercept (Baloh et al. 1975 main sequence).
    perturbation, refinements:
        Secant step of the linearisation (innervation units) and the number of Broyden
        refinements at the solution (0 = the plain secant model).
    effort_weights:
        Per-strand multipliers of ``w_a`` (a mapping from strand name, others 1, or 8 values in
        ``STRANDS`` order), each in (0, 100]. ``None`` (default) is the paper's cost, all 1: this
        is an option for load-sharing studies, not a fitted or sourced part of the controller.
    """

    def __init__(
        self,
        plant: Plant,
        *,
        w_a: float = 1.0,
        w_x: float = 1e-3,
        position_gain: float = 40.0,
        differential: float = 0.05,
        differential_constraint: bool = True,
        saccade_speed: float = 20.0,
        torsion: str = "listing",
        control_interval: float = 0.002,
        horizon: float = 0.010,
        duration_slope_ms_per_deg: float = 2.7,
        duration_intercept_ms: float = 37.0,
        perturbation: float = 0.05,
        refinements: int | None = None,
        linearization: str = "secant",
        effort_weights=None,
    ):
        checks = {
            "w_a": (w_a, 0.0, math.inf, True),
            "w_x": (w_x, 0.0, math.inf, False),
            "position_gain": (position_gain, 0.0, 1e4, True),
            "differential": (differential, 0.0, 0.5, True),
            "saccade_speed": (saccade_speed, 0.0, 1e4, False),
            "control_interval": (control_interval, plant.dt, 1.0, True),
            "horizon": (horizon, plant.dt, 1.0, True),
            "duration_slope_ms_per_deg": (duration_slope_ms_per_deg, 0.0, 100.0, True),
            "duration_intercept_ms": (duration_intercept_ms, 0.0, 1000.0, True),
            "perturbation": (perturbation, 0.0, 0.5, False),
        }
        for name, (value, lo, hi, closed) in checks.items():
            ok = math.isfinite(value) and (lo <= value if closed else lo < value) and value <= hi
            if not ok:
                raise ValueError(f"{name} = {value!r} is outside {'[' if closed else '('}{lo:g}, {hi:g}]")
        if linearization not in LINEARIZATIONS:
            raise ValueError(f"linearization = {linearization!r}; allowed: {', '.join(map(repr, LINEARIZATIONS))}")
        if torsion not in ("listing", "free"):
            raise ValueError(f"torsion = {torsion!r}; allowed: 'listing', 'free'")
        if horizon < control_interval:
            raise ValueError(f"horizon ({horizon} s) must be >= control_interval ({control_interval} s)")
        self.plant = plant
        self.w_a, self.w_x = float(w_a), float(w_x)
        self.position_gain = float(position_gain)
        self.differential = float(differential)
        self.differential_constraint = bool(differential_constraint) and differential is not None
        self.saccade_speed = float(saccade_speed)
        self.torsion = torsion
        self.n_interval = max(1, int(round(control_interval / plant.dt)))
        self.n_horizon = max(self.n_interval, int(round(horizon / plant.dt)))
        self.control_interval = self.n_interval * plant.dt
        self.horizon = self.n_horizon * plant.dt
        self.duration_slope = duration_slope_ms_per_deg * 1e-3
        self.duration_intercept = duration_intercept_ms * 1e-3
        self.perturbation = float(perturbation)
        if refinements is None:  # the secant model needs Broyden refinements; the others are exact in A
            refinements = 2 if linearization == "secant" else 0
        if not (isinstance(refinements, int) and 0 <= refinements <= 5):
            raise ValueError(f"refinements = {refinements!r} must be an integer in [0, 5]")
        self.refinements = refinements
        self.linearization = linearization
        names = plant.strand_names
        ns = self.n_strands = len(names)
        self.effort_weights = effort_weight_vector(effort_weights, names)
        self._scratch = mujoco.MjData(plant.model)
        m = plant.model
        self._lengthrange = [m.actuator_lengthrange[i].copy() for i in range(ns)]
        self._acc0 = [float(m.actuator_acc0[i]) for i in range(ns)]
        self._gainprm = [m.actuator_gainprm[i, :9].copy() for i in range(ns)]
        tau = float(m.actuator_dynprm[0, 0])
        self._eps = math.exp(-plant.dt / tau) if m.actuator_dyntype[0] != mujoco.mjtDyn.mjDYN_NONE else 0.0
        self._M = np.zeros((m.nv, m.nv))
        # the Jacobians of every element the discrete step's metric sums over (effective_metric),
        # stacked so that their weighted Gram matrix is one product: the tendons', then the actuators'
        # (and an identity block for the dofs' own damping, a constant)
        nt = m.ntendon
        self._jac = np.zeros((nt + m.nu + m.nv, m.nv))
        self._tendon_J, self._moment = self._jac[:nt], self._jac[nt : nt + m.nu]  # views, filled in place
        self._jac[nt + m.nu :] = np.eye(m.nv)
        self._jac_w = np.zeros(nt + m.nu + m.nv)  # each row's weight: dt b + dt^2 k
        self._jac_w[nt + m.nu :] = plant.dt * m.dof_damping
        self._P = np.zeros((m.nv, m.nv))
        self._Q = np.zeros((ns, m.nv))
        self._rhs = np.zeros((m.nv, m.nv + ns), order="F")
        # constant pieces of the discrete step's metric (effective_metric)
        self._discrete = m.opt.integrator == mujoco.mjtIntegrator.mjINT_DISCRETE
        self._dt = plant.dt
        self._ten_J_sparsity = (m.ten_J_rownnz, m.ten_J_rowadr, m.ten_J_colind)
        self._tendon_b_dt = plant.dt * np.asarray(m.tendon_damping, float).reshape(m.ntendon, -1)[:, 0]
        self._dof_b_dt = plant.dt * m.dof_damping
        band = m.tendon_lengthspring
        self._spring_hi = band[:, 1].copy()  # no tendon is ever shorter than its band's lower end
        self._spring_two_sided = band[:, 1] <= band[:, 0]
        self._spring_k1 = np.asarray(m.tendon_stiffness, float).reshape(m.ntendon, -1)[:, 0].copy()
        poly = np.asarray(m.tendon_stiffnesspoly, float).reshape(m.ntendon, -1)
        if np.any(poly[:, 1:] != 0.0):
            raise NotImplementedError("effective_metric handles linear and quadratic tendon springs only")
        self._spring_2k2 = 2.0 * poly[:, 0]
        # dt^2 k of a tendon spring: dt^2 k1 where it is stretched beyond its band (or two-sided), plus
        # dt^2 2 k2 (L - L_hi) beyond it; the two-sided ones' k1 always acts
        self._k1_dt2 = plant.dt**2 * self._spring_k1
        self._k1_dt2_two_sided = self._k1_dt2 * self._spring_two_sided
        self._k2_dt2 = plant.dt**2 * self._spring_2k2
        bias = m.actuator_biasprm
        affine = m.actuator_biastype == mujoco.mjtBias.mjBIAS_AFFINE
        self._act_w = np.where(affine, plant.dt * np.maximum(-bias[:, 2], 0.0) + plant.dt**2 * np.maximum(-bias[:, 1], 0.0), 0.0)
        self._act_w_list = self._act_w.tolist()
        # muscles: V = velocity / (L0 vmax), L0 = lengthrange width / range width (MuJoCo's muscle model)
        gp, lr = m.actuator_gainprm[:ns], m.actuator_lengthrange[:ns]
        self._fv_scale = (gp[:, 1] - gp[:, 0]) / ((lr[:, 1] - lr[:, 0]) * gp[:, 6])
        self._fv_scale_list, self._fvmax_list = self._fv_scale.tolist(), gp[:, 8].tolist()
        self._metric_per_act = np.zeros(ns)  # effective_metric's force-velocity term per unit activation
        self._state_buf = np.zeros(mujoco.mj_stateSize(m, _STATE))
        self._act_weights = 1.0 - self._eps ** np.arange(1, self.n_horizon + 1)
        self._act_weights_rev = self._act_weights[::-1].copy()  # weight of E P^j is w_(n-j)
        # the horizon sums of E P^j the linear prediction needs, as one product with the stacked rows:
        # sum w_(n-j) E P^j (the activation filter's), sum eps^(n-j) E P^j (act_0's), sum E P^j (the residual's)
        self._horizon_sums = np.stack([self._act_weights_rev, 1.0 - self._act_weights_rev, np.ones(self.n_horizon)])
        self._rows = np.zeros((self.n_horizon, 3, m.nv))
        self._row_views, self._rows_flat = list(self._rows), self._rows.reshape(self.n_horizon, -1)
        self._ball_qpos, self._ball_dof = plant._ball_qpos, plant._ball_dof
        self._globe_body = plant._globe_body
        self._eye3 = np.eye(3)
        self._rows[0, :, self._ball_dof : self._ball_dof + 3] = self._eye3
        # constraint rows: OL - GL >= d for every bilaminar rectus (LR and MR; all four in four_recti),
        # per compartment in a compartmented one (each compartment's OL and GL)
        pairs = [pair for mu in plant.layered for pair in layer_pairs(mu, plant.plant_model.compartmented)]
        self._A_con = np.zeros((len(pairs), ns))
        for r, (gl, ol) in enumerate(pairs):
            self._A_con[r, [names.index(gl), names.index(ol)]] = [-1.0, 1.0]
        nc = len(pairs)
        self._last = np.zeros(ns)
        self._last_ok = False
        # the QP's constant pieces (built once): bounds, constraint rows, weights
        self._wa_eye2, self._wx_eye = 2.0 * self.w_a * np.diag(self.effort_weights), self.w_x * np.eye(3)
        self._qp_box = (np.zeros((0, ns)), np.ones(ns), np.zeros(ns), np.zeros(ns, dtype=np.int32))
        self._qp_con = (self._A_con, np.concatenate([np.ones(ns), np.full(nc, np.inf)]),
                        np.concatenate([np.zeros(ns), np.full(nc, self.differential)]), np.zeros(ns + nc, dtype=np.int32))
        self.goal = Goal("fixation", np.zeros(2))
        self.last_info: dict = {}

    # ------------------------------------------------------------------ goals
    def fixate(self, gaze_deg) -> None:
        """Hold the gaze (horizontal, vertical) in Fick degrees (abduction, elevation > 0)."""
        self.goal = Goal("fixation", self._check_gaze(gaze_deg))

    def saccade(self, target_deg, start_deg=None) -> Goal:
        """Start a saccade now, from the current gaze (or ``start_deg``) to ``target_deg``."""
        start = self._check_gaze(self.plant.fick_deg[:2] if start_deg is None else start_deg)
        goal = Goal("saccade", self._check_gaze(target_deg), start, self.plant.time)
        goal.duration = self.duration_slope * goal.amplitude_deg + self.duration_intercept
        self.goal = goal
        return goal

    def pursue(self, target_deg, velocity_deg_s, t0: float | None = None) -> Goal:
        """Track a moving target (smooth pursuit): at time ``t`` the reference gaze is ``target_deg +
        velocity_deg_s * (t - t0)`` (Fick horizontal, vertical in deg; their rates in deg/s; ``t0``
        the plant time the target state refers to, default now), with Listing's-law torsion.

        Call it at every decision with the target's current position and velocity (what
        :class:`~agents.qp_policy.QPPolicy` does on Pursuit-v0): the QP then tracks the target's
        velocity as feed-forward plus the position feedback. With zero velocity it is
        :meth:`fixate`. Rates within +/-1000 deg/s."""
        vel = np.asarray(velocity_deg_s, dtype=float)
        if vel.shape != (2,) or not np.all(np.isfinite(vel)) or np.any(np.abs(vel) > 1000.0):
            raise ValueError(f"velocity_deg_s must be 2 finite rates (horizontal, vertical) within +/-1000 deg/s, "
                             f"got {velocity_deg_s!r}")
        t0 = self.plant.time if t0 is None else float(t0)
        if not math.isfinite(t0):
            raise ValueError(f"t0 = {t0!r} must be a finite time (s)")
        self.goal = Goal("pursuit", self._check_gaze(target_deg), t0=t0, velocity_deg_s=vel)
        return self.goal

    @staticmethod
    def _check_gaze(g) -> np.ndarray:
        g = np.asarray(g, dtype=float)
        if g.shape != (2,) or not np.all(np.isfinite(g)) or np.any(np.abs(g) > 50):
            raise ValueError(f"gaze must be 2 finite angles (horizontal, vertical) within +/-50 deg, got {g!r}")
        return g

    def desired(self, t: float) -> tuple[np.ndarray, np.ndarray]:
        """Desired orientation (quaternion) and angular velocity (deg/s, head frame) at time t."""
        q, omega = self._desired(t)
        return np.array(q), np.array(omega)

    def _desired(self, t: float, velocity: bool = True) -> tuple[tuple, tuple | None]:
        # plain floats: this runs twice per decision (kinematics.*_fast, same results as the numpy forms);
        # velocity=False skips the angular velocity (None then), which the orientation does not need
        g = self.goal
        if g.kind == "fixation":
            return kin.listing_quat_fast(*g.target_deg.tolist()), (0.0, 0.0, 0.0)
        if g.kind == "pursuit":
            return self._desired_pursuit(g, t, velocity)
        (h0, v0), (h1, v1) = g.start_deg.tolist(), g.target_deg.tolist()
        dh, dv = h1 - h0, v1 - v0
        s = (t - g.t0) / g.duration
        pos, vel = minimum_jerk(s)
        q = kin.listing_quat_fast(h0 + pos * dh, v0 + pos * dv)
        if vel == 0.0:
            return q, (0.0, 0.0, 0.0)
        if not velocity:
            return q, None
        ds = 1e-4
        p2, p1 = minimum_jerk(min(s + ds, 1.0))[0], minimum_jerk(max(s - ds, 0.0))[0]
        q2 = kin.listing_quat_fast(h0 + p2 * dh, v0 + p2 * dv)
        w1, x1, y1, z1 = kin.listing_quat_fast(h0 + p1 * dh, v0 + p1 * dv)
        dt = (min(s + ds, 1.0) - max(s - ds, 0.0)) * g.duration
        r = kin.quat_to_rotvec_fast(kin.quat_multiply_fast(q2, (w1, -x1, -y1, -z1)))
        return q, (r[0] / dt, r[1] / dt, r[2] / dt)

    @staticmethod
    def _desired_pursuit(g: Goal, t: float, velocity: bool) -> tuple[tuple, tuple | None]:
        """The pursuit reference at ``t``: the Listing orientation of ``p + v (t - t0)`` and its angular
        velocity (deg/s, head frame), by a central difference of the orientations (+/-0.1 ms)."""
        (h0, v0), (dh, dv) = g.target_deg.tolist(), g.velocity_deg_s.tolist()
        s = t - g.t0
        q = kin.listing_quat_fast(h0 + dh * s, v0 + dv * s)
        if dh == 0.0 and dv == 0.0:
            return q, (0.0, 0.0, 0.0)
        if not velocity:
            return q, None
        ds = 1e-4
        q2 = kin.listing_quat_fast(h0 + dh * (s + ds), v0 + dv * (s + ds))
        w1, x1, y1, z1 = kin.listing_quat_fast(h0 + dh * (s - ds), v0 + dv * (s - ds))
        r = kin.quat_to_rotvec_fast(kin.quat_multiply_fast(q2, (w1, -x1, -y1, -z1)))
        return q, (r[0] / (2 * ds), r[1] / (2 * ds), r[2] / (2 * ds))

    # ------------------------------------------------------------------ prediction
    def _head_velocity(self, d: mujoco.MjData) -> np.ndarray:
        q = d.qpos[self._ball_qpos : self._ball_qpos + 4]
        return kin.quat_to_matrix(q) @ d.qvel[self._ball_dof : self._ball_dof + 3] * _R2D

    def _rollout(self, state: np.ndarray, innervation: np.ndarray) -> np.ndarray:
        """Head-frame eye velocity (deg/s) after the horizon with ``innervation`` held."""
        m, d = self.plant.model, self._scratch
        mujoco.mj_setState(m, d, state, _STATE)
        d.ctrl[: self.n_strands] = innervation
        for _ in range(self.n_horizon):
            mujoco.mj_step(m, d)
        return self._head_velocity(d)

    def linearize(self) -> tuple[np.ndarray, np.ndarray, np.ndarray]:
        """``(c, B, base)`` with ``v_eye(A) = c + B @ A`` (deg/s, head frame) at the horizon end.

        Secants from the current innervation ``base``: one rollout with ``base`` and one per
        strand with that strand's innervation moved by ``perturbation``.
        """
        state = self.plant.get_state()
        base = self.plant.innervation
        deltas = np.where(base + self.perturbation <= 1.0, self.perturbation, -self.perturbation)
        v0 = self._rollout(state, base)
        B = np.empty((3, self.n_strands))
        for i in range(self.n_strands):
            a = base.copy()
            a[i] += deltas[i]
            B[:, i] = (self._rollout(state, a) - v0) / deltas[i]
        self._state, self._v_base = state, v0
        return v0 - B @ base, B, base

    def step_matrices(self, d: mujoco.MjData, qvel_before: np.ndarray | None = None) -> tuple[np.ndarray, np.ndarray]:
        """(P, Q) of one physics step linearised in velocity and activation at the state of
        ``d``, on which ``mj_step1`` and then ``mj_step2`` have just run (so the mass matrix and
        the actuator moments and forces are that state's).

        ``v' = v + dt H^-1 f`` with ``H`` the step's implicit metric. Under the ``discrete``
        integrator (the packaged one) ``H = M + dt D + dt^2 K``, D and K the damping and stiffness
        of every element (:meth:`effective_metric`); under ``implicitfast``/``implicit`` it is
        MuJoCo's own factor ``qH`` of ``M - dt df/dv``. Muscle force is affine in activation,
        ``F_i = gain_i(L, V) act_i``, acting through the actuator moments; so
        ``dv'/dv = H^-1 M = P`` and ``dv'/d act' = dt H^-1 moment^T diag(gain) = Q`` (nv x 8).

        ``qvel_before`` (the velocity the step started from; ``discrete`` only) adds the metric's own
        dependence on activation: a strand's force-velocity damping grows with its activation, so
        ``dH/d act_i = moment_i^T w'_i moment_i`` and ``dv'/d act_i`` gains ``-H^-1 moment_i^T w'_i
        (moment_i . (v' - v))`` (first order in the step's velocity change).
        """
        m, dt = self.plant.model, self.plant.dt
        M, J = self._M, self._moment
        mujoco.mj_fullM(m, d, M)
        mujoco.mju_sparse2dense(J, d.actuator_moment, d.moment_rownnz, d.moment_rowadr, d.moment_colind)
        ns = self.n_strands
        act, force = d.act[:ns], d.actuator_force[:ns]  # after mj_step2, act is the act' the force used
        act_l = act.tolist()
        if min(act_l) > 1e-9:
            gain = force / act
        else:  # zero activation somewhere: ask MuJoCo's muscle model for those strands (plain floats:
            # the same divisions as force / act, without the masked array operations)
            gain = np.array([f / a if a > 1e-9 else self._muscle_gain(d, i, d.actuator_velocity[i])
                             for i, (f, a) in enumerate(zip(force.tolist(), act_l))])
        P, Q = self._P, self._Q
        Js = J[:ns]
        np.multiply(Js, gain[:, None], out=Q)
        Q *= dt
        if self._discrete:
            H = self.effective_metric(d, M, J, force)
            rhs = self._rhs  # [M | Q^T], column-major as LAPACK takes it: one solve, both
            rhs[:, : m.nv] = M
            if qvel_before is not None:
                dv = Js @ (d.qvel - qvel_before)  # each strand's velocity change over the step
                np.subtract(Q.T, Js.T * (self._metric_per_act * dv), out=rhs[:, m.nv :])
            else:
                rhs[:, m.nv :] = Q.T
            X = _solve_spd(H.T, rhs)  # H.T: the same metric, column-major
            return X[:, : m.nv], X[:, m.nv :]
        d.qLD[:] = d.qH  # solve with the integrator's own factor of H (same sparse layout as M's)
        d.qLDiagInv[:] = d.qHDiagInv
        mujoco.mj_solveM(m, d, P, M)  # row i: H^-1 M[:, i] (M symmetric), so P.T = H^-1 M
        mujoco.mj_solveM(m, d, Q, Q)  # row i: dt H^-1 (moment_i gain_i)
        return P.T, Q.T

    def _muscle_gain(self, d: mujoco.MjData, i: int, velocity: float) -> float:
        return mujoco.mju_muscleGain(d.actuator_length[i], velocity, self._lengthrange[i], self._acc0[i], self._gainprm[i])

    def effective_metric(self, d: mujoco.MjData, M: np.ndarray, moment: np.ndarray, force: np.ndarray) -> np.ndarray:
        """``M + dt D + dt^2 K`` of the ``discrete`` step at the state of ``d`` (dense, nv x nv).

        D and K are the positive damping and stiffness of the plant's elements, each through its
        own Jacobian: dof damping; tendon damping and the slope of each tendon spring beyond its
        dead band; the orbital-tissue actuators' affine damping and stiffness; the muscles'
        force-velocity slope, ``-F FV'(V) / FV(V)`` per unit of the strand's ``L0 vmax`` (MuJoCo's
        piecewise-quadratic FV curve; never negative). ``force`` holds the 8 strands' forces.
        Checked against MuJoCo's finite-differenced step in tests/test_qp.py.
        """
        dt = self._dt
        A, w = self._jac, self._jac_w  # the tendon Jacobian, the actuator moments, the dofs; their weights
        nt = self._tendon_b_dt.size
        mujoco.mju_sparse2dense(self._tendon_J, d.ten_J, *self._ten_J_sparsity)
        if moment is not self._moment:
            self._moment[:] = moment
        beyond = d.ten_length - self._spring_hi
        np.maximum(beyond, 0.0, out=beyond)
        wt = w[:nt]  # dt b + dt^2 k of each tendon
        np.multiply(self._k2_dt2, beyond, out=wt)
        wt += np.where(beyond > 0.0, self._k1_dt2, self._k1_dt2_two_sided)
        wt += self._tendon_b_dt
        wa = list(self._act_w_list)  # the tissue actuators' dt b + dt^2 k; the strands' below
        per_act = [0.0] * self.n_strands  # the strands' term per unit activation (it is linear in it)
        speeds = (d.actuator_velocity[: self.n_strands] * self._fv_scale).tolist()  # plain floats: numpy scalars are slow
        act = d.act[: self.n_strands].tolist() if d.act.size else [1.0] * self.n_strands
        for i, (v, f, fvmax, scale, a) in enumerate(zip(speeds, force.tolist(), self._fvmax_list, self._fv_scale_list, act)):
            y = fvmax - 1.0
            if -1.0 < v <= 0.0:
                wi = dt * (-f) * 2.0 / (v + 1.0) * scale  # FV = (v+1)^2
            elif 0.0 < v < y:
                fv = fvmax - (y - v) ** 2 / y
                wi = dt * (-f) * (2.0 * (y - v) / y) / fv * scale
            else:
                continue
            wa[i] = wi
            if a > 1e-9:
                per_act[i] = wi / a
        w[nt : nt + len(wa)] = wa
        self._metric_per_act = np.array(per_act)
        H = A.T @ (w[:, None] * A)  # every element's dt D + dt^2 K through its Jacobian, one product
        H += M
        return H

    def linearize_structured(self, free_response: bool = True) -> tuple[np.ndarray, np.ndarray, np.ndarray]:
        """``(c, B, base)`` like :meth:`linearize`, from at most one rollout plus the plant's structure.

        The sensitivity ``B`` to the innervation comes from the linearised step of
        :meth:`step_matrices`, frozen at the current state and propagated over the horizon
        through the exact activation filter (``act_k = eps^k act_0 + (1 - eps^k) A``). Position
        effects within the horizon (passive stiffness) are left out of ``B``: cheap, and the
        receding horizon corrects them. Verified against ``mjd_transitionFD`` and against
        secants of whole rollouts in tests/test_qp.py.

        The free response ``v_eye(base)``: with ``free_response`` ("structured"), a rollout of the
        horizon with the current innervation held, exact. Without it ("linear"), the same frozen
        step propagated over the horizon, ``v_(k+1) = P v_k + Q act_(k+1) + r`` with the residual
        ``r`` (passive and coupling forces) fixed by the one step actually taken: no rollout, so a
        decision costs about one physics step plus the QP, exact for a one-step horizon.
        """
        m, d = self.plant.model, self._scratch
        pd = self.plant.data
        if self.refinements:  # the secant refinements restart rollouts from this state
            mujoco.mj_getState(m, pd, self._state_buf, _STATE)
        base = pd.ctrl[: self.n_strands].copy()
        # the plant's data is fresh through stage 1 (Plant keeps it so): copy it, state and
        # kinematics, which is cheaper than setting the state and recomputing the first half-step
        mujoco.mj_copyData(d, m, pd)
        mujoco.mj_step2(m, d)
        P, Q = self.step_matrices(d, pd.qvel)
        b, n = self._ball_dof, self.n_horizon
        # eye rows of S_n = sum_k w_k P^(n-k) Q, w_k = 1 - eps^k (the activation filter): iterate
        # the 3 rows E P^j (cheaper than the full nv x 8 recursion), weight them, then apply Q
        Y, rows = self._rows, self._row_views
        if free_response:
            Y[0, :, b : b + 3] = self._eye3
        else:  # the head frame's rows (deg/s) from the start: R E P^j = (R E) P^j
            R = pd.xmat[self._globe_body].reshape(3, 3) * _R2D
            Y[0, :, b : b + 3] = R
        for j in range(1, n):
            np.matmul(rows[j - 1], P, out=rows[j])
        flat = self._rows_flat
        if free_response:
            T = (self._act_weights_rev @ flat).reshape(3, -1)
            if n > 1:
                mujoco.mj_step(m, d, n - 1)
            R = kin.quat_to_matrix_fast(d.qpos[self._ball_qpos : self._ball_qpos + 4].tolist())
            R *= _R2D  # head frame, deg/s
            v_free = R @ d.qvel[b : b + 3]
            B = R @ (T @ Q)
            c = v_free - B @ base
        else:
            # the filter's, act_0's (weights eps^(n-j)) and the residual's sums of R E P^j, in one product:
            # v_n = R E [P^n v + sum_j P^j r + sum_j eps^(n-j) P^j Q act_0 + ...] with the residual
            # r = v' - P v - Q act' of the step taken; since sum_(j<n) P^(j+1) = sum_(j<n) P^j - I + P^n,
            # c = S_res (v' - v) + R E v - S_res Q act' + S_start Q act_0, and B = S_filter Q
            S = (self._horizon_sums @ flat).reshape(3 * 3, -1)
            SQ = S @ Q
            v_start = pd.qvel
            c = S[6:] @ (d.qvel - v_start)
            c += Y[0] @ v_start
            c -= SQ[6:] @ d.act[: self.n_strands]
            c += SQ[3:6] @ pd.act[: self.n_strands]
            B = SQ[:3]
            v_free = c + B @ base if self.refinements else None
        self._state, self._v_base = (self._state_buf.copy() if self.refinements else self._state_buf), v_free
        return c, B, base

    def refine(self, c: np.ndarray, B: np.ndarray, base: np.ndarray, x: np.ndarray):
        """Broyden update of the affine model so it is exact at ``base`` and at ``x`` too.

        The plant's response is concave in innervation (force-velocity): one extra rollout at
        the first solution removes most of the secant error along the step actually taken.
        """
        step = x - base
        n2 = float(step @ step)
        # A step much smaller than the secants' own perturbation is in their linear range already,
        # and the update would divide rounding noise in the rollout by |step|^2: skip it. (With a
        # 1e-10 floor here, settled fixations near primary position, whose steps are ~1e-5,
        # chattered between updating and not, and the settled state depended on the BLAS kernel.)
        if n2 < (0.1 * self.perturbation) ** 2:
            return c, B
        v_x = self._rollout(self._state, x)
        B = B + np.outer(v_x - (c + B @ x), step) / n2
        return self._v_base - B @ base, B

    # ------------------------------------------------------------------ decision
    def target_velocity(self) -> np.ndarray:
        """v_target (deg/s, head frame) for the current state and goal."""
        plant = self.plant
        b = self._ball_qpos
        q = plant.data.qpos[b : b + 4].tolist()
        t = plant.data.time
        q_now, _ = self._desired(t, velocity=False)
        _, omega_ahead = self._desired(t + self.horizon)
        if self.torsion == "listing":
            e0, e1, e2 = kin.quat_to_rotvec_fast(kin.quat_multiply_fast(q_now, (q[0], -q[1], -q[2], -q[3])))
            k = self.position_gain  # omega_ahead + K_p err, in plain floats (the same operations as on arrays)
            return np.array((omega_ahead[0] + k * e0, omega_ahead[1] + k * e1, omega_ahead[2] + k * e2))
        else:  # rotate the line of sight onto the desired one; torsion is not an error
            g, gd = kin.gaze_direction(np.array(q)), kin.gaze_direction(np.array(q_now))
            axis = np.cross(g, gd)
            s = np.linalg.norm(axis)
            err = np.zeros(3) if s < 1e-12 else axis / s * math.degrees(math.atan2(s, float(g @ gd)))
        return np.array(omega_ahead) + self.position_gain * err

    def weight_matrix(self) -> np.ndarray:
        if self.torsion == "listing":
            return self._wx_eye
        g = self.plant.gaze_direction
        return self.w_x * (np.eye(3) - np.outer(g, g))

    def in_saccade(self) -> bool:
        """From saccade onset (globe speed >= ``saccade_speed``) to offset (back below it), once per
        saccade goal. A fixation, or the hold after the saccade, keeps the differential
        constraint even when a correction crosses the threshold: switching the constraint at
        every crossing made the QP chatter at 20-25 deg/s around the target (a 15 ms limit
        cycle) on the calibrated plant."""
        g = self.goal
        if g.kind != "saccade" or g.ended:
            return False
        b = self._ball_dof
        wx, wy, wz = self.plant.data.qvel[b : b + 3].tolist()
        fast = math.sqrt(wx * wx + wy * wy + wz * wz) * _R2D >= self.saccade_speed
        if fast:
            g.moving = True
        elif g.moving:
            g.ended = True
        return fast

    def compute(self) -> np.ndarray:
        """Solve the QP at the current plant state; returns the innervations (8, or 10 for four_recti; never NaN)."""
        if self.linearization == "secant":
            c, B, base = self.linearize()
        else:
            c, B, base = self.linearize_structured(free_response=self.linearization == "structured")
        v_t = self.target_velocity()
        W = self.weight_matrix()
        constrained = self.differential_constraint and not self.in_saccade()
        info = {"constrained": constrained, "v_target_deg_s": v_t}
        x = self._solve(c, B, v_t, W, constrained, info)
        if x is None:
            return self._fallback(info)
        for _ in range(self.refinements):
            c, B = self.refine(c, B, base, x)
            x_new = self._solve(c, B, v_t, W, constrained, info)
            if x_new is None:
                return self._fallback(info)
            x = x_new
        self._last, self._last_ok = x, True
        info.update(status="optimal", v_pred_deg_s=c + B @ x)
        self.last_info = info
        return x

    def _solve(self, c, B, v_t, W, constrained, info) -> np.ndarray | None:
        if W is self._wx_eye:  # Listing mode: W = w_x I, two matrix products fewer
            H = B.T @ B
            H *= 2.0 * self.w_x
            f = (c - v_t) @ B
            f *= 2.0 * self.w_x
        else:
            WB = W @ B
            H = B.T @ WB
            H *= 2.0
            f = 2.0 * ((c - v_t) @ WB)
        H += self._wa_eye2
        # one finiteness test: a NaN or inf in B, c or v_t reaches f (and B's reach H through f's rows)
        if not (math.isfinite(float(f @ f)) and math.isfinite(float(H.trace()))):
            info["reason"] = "non-finite prediction"
            return None
        A, bupper, blower, sense = self._qp_con if constrained else self._qp_box
        try:
            x, _, exitflag, _ = daqp.solve(H, f, A, bupper, blower, sense, primal_start=self._last.copy())
        except Exception as e:  # the solver raising is a failed solve, not a crash
            info["reason"] = f"solver error: {e}"
            return None
        xl = x.tolist() if isinstance(x, np.ndarray) else list(x)
        if exitflag != 1 or not math.isfinite(sum(xl)):
            info["reason"] = f"daqp exitflag {exitflag}"
            return None
        x = np.asarray(x, dtype=float)
        if min(xl) < 0.0 or max(xl) > 1.0:  # the solver's tolerance can step just outside the box
            np.maximum(x, 0.0, out=x)
            np.minimum(x, 1.0, out=x)
        return x

    def _fallback(self, info: dict) -> np.ndarray:
        info.update(status=f"fallback: {info.get('reason', 'unknown')}", v_pred_deg_s=None)
        self.last_info = info
        return self._last.copy()

    def step(self) -> np.ndarray:
        """Decide, apply for one control interval, advance the plant; returns the innervation.

        While a saccade goal is active the globe speed is read after every physics step: where
        it crosses ``saccade_speed`` (onset or offset) the differential constraint switches there,
        and the QP is solved again for the rest of the interval. The paper defines onset and
        offset by the globe speed itself, so a decision taken just below the threshold must not
        hold the constraint for up to one interval after it (it held MR_OL at 0.05 for the
        first 2 ms of the main course). The returned innervation is the last one applied.
        """
        a = self.compute()
        plant = self.plant
        plant.set_innervation(a)
        g = self.goal
        if not self.differential_constraint or g.kind != "saccade" or g.ended:
            plant.step(self.n_interval)
            return a
        constrained = self.last_info.get("constrained")
        for left in range(self.n_interval - 1, -1, -1):
            plant.step(1)
            if left and (not self.in_saccade()) != constrained:
                a = self.compute()
                plant.set_innervation(a)
                constrained = self.last_info.get("constrained")
        return a
