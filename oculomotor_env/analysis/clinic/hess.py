"""The Hess chart: the non-fixing eye's deviation in the diagnostic positions, under Hering's law.

``oculomotor hess --condition NAME --eye R|L --out DIR`` (report.md, hess.json, hess.png; the
checks against each condition's expected pattern: :mod:`.checks`).

**Procedure.** For every target direction (the 9 diagnostic positions at 15 deg, or a finer grid;
the target far away, so both eyes' target directions are the same) and each fixing eye:

1. *The fixing eye fixes.* The neural controller is the paper's QP fixation controller of a
   *healthy* eye: for a gaze command ``c`` it gives the innervation ``u_healthy(c)`` that holds a
   healthy eye at ``c`` (the QP run for ``HOLD_S``, so that the orbital tissue's slow element has
   relaxed). The fixing eye, with its condition, held at ``u_healthy(c)`` for ``HOLD_S``, ends at
   some direction; ``c`` is solved for (:func:`scipy.optimize.root`) so that it ends on the target
   (within ``FIX_TOL_DEG``). A healthy fixing eye needs ``c`` within the QP's static error (about
   0.05 deg) of the target; a paretic one a larger command.
2. *Hering's law.* The other eye receives the same command: the innervation ``u_healthy(c)`` of
   its own healthy controller, so its yoked muscles get the innervation that the command gives a
   healthy eye. It is held at it for ``HOLD_S`` and its direction read.
3. *The deviation* is the non-fixing eye's direction minus the target's (and its torsion minus the
   healthy eye's at the target), in degrees and prism dioptres (100 tan).

Why the command and not the same number on each yoked muscle: a healthy pair of eyes makes a
conjugate movement with innervations that differ between yoked muscles (MR and LR differ in size;
in upgaze each eye uses both its SR and its IO, which are not yoked to each other), so giving the
yoke partner the same number does not even keep a healthy pair aligned (the report measures how
far it drifts). Hering's law is read as equal central innervation: one command, the healthy
periphery's mapping, the condition in the periphery.

**Signs.** Horizontal deviation is reported as eso (+, the eye turned nasally) or exo (-), vertical
as hyper (+, the eye higher) or hypo (-), torsion as excyclo (+) or incyclo (-), each for the
non-fixing eye. The primary deviation is the palsied eye's with the healthy eye fixing; the
secondary deviation the healthy eye's with the palsied eye fixing.
"""

from __future__ import annotations

import math

import numpy as np

HOLD_S = 3.0  # s: about 4.5 slow time constants of the orbital tissue (0.66 s), so the eye is at rest
# the QP of the healthy controller: the env baseline's rollout-free linear prediction, deciding every
# 10 ms (a static hold: the same innervation as at 5 ms to 4 decimals, at half the cost)
QP_INTERVAL_S = 0.01
POSITIONS_9 = tuple((h, v) for v in (15.0, 0.0, -15.0) for h in (-15.0, 0.0, 15.0))
COMMAND_LIMIT_DEG = 45.0  # the fixing eye's command is searched within this
FIX_TOL_DEG = 0.05  # the fixing eye is on target when within this of it
EYES = ("R", "L")
SIDE = {"R": "right", "L": "left"}

__all__ = ["HessChart", "hess_chart", "prism_dioptres", "strict_hering_drift", "POSITIONS_9", "HOLD_S"]


def prism_dioptres(deg: float) -> float:
    """100 tan(angle): the prism dioptres of an angle in degrees."""
    return 100.0 * math.tan(math.radians(deg))


class _Eye:
    """One eye: a conditioned plant, its healthy twin, and the healthy controller's innervation for a command."""

    def __init__(self, eye: str, condition, params=None, variant: str = "horizontal", overrides=None):
        from oculomotor_env.plant import Plant

        self.eye, self.side = eye, SIDE[eye]
        self.plant = Plant(params, overrides, variant=variant, side=self.side, condition=condition)
        self.healthy = Plant(params, overrides, variant=variant, side=self.side)
        self._u: dict[tuple[float, float], tuple[np.ndarray, np.ndarray, float]] = {}
        self.evaluations = 0

    def healthy_command(self, c) -> tuple[np.ndarray, np.ndarray, float]:
        """(innervation, state, torsion deg) of the healthy eye held at command ``c`` (h, v deg)."""
        from agents.qp import QPController

        key = (round(float(c[0]), 6), round(float(c[1]), 6))
        if key not in self._u:
            p = self.healthy
            ctrl = QPController(p, control_interval=QP_INTERVAL_S, horizon=QP_INTERVAL_S, linearization="linear")
            p.reset(gaze_deg=key)
            ctrl.fixate(key)
            for _ in range(int(round(HOLD_S / ctrl.control_interval))):
                ctrl.step()
            self._u[key] = (p.innervation.copy(), p.get_state(), float(p.torsion_deg))
        return self._u[key]

    def hold(self, c) -> tuple[np.ndarray, float, float]:
        """(direction (h, v) deg, torsion deg, speed deg/s) of this eye, with its condition, held for
        HOLD_S at the healthy innervation of command ``c``, from the healthy state there."""
        u, state, _ = self.healthy_command(c)
        return self.hold_innervation(u, state)

    def hold_innervation(self, u, state) -> tuple[np.ndarray, float, float]:
        """(direction (h, v) deg, torsion deg, speed deg/s) of this eye, with its condition, held for
        HOLD_S at innervation ``u`` from ``state``."""
        p = self.plant
        p.set_state(state)
        p.set_innervation(u)
        p.step(int(round(HOLD_S / p.dt)))
        self.evaluations += 1
        f = p.fick_deg
        return np.array([f[0], f[1]]), float(p.torsion_deg), float(p.eye_speed_deg_s)


def _solve_command(eye: _Eye, target) -> tuple[np.ndarray, bool, float]:
    """The command that brings ``eye`` (with its condition) onto ``target``: (command, reached, error deg)."""
    from scipy.optimize import root

    t = np.asarray(target, dtype=float)

    def miss(c):
        c = np.clip(c, -COMMAND_LIMIT_DEG, COMMAND_LIMIT_DEG)
        return eye.hold(c)[0] - t

    sol = root(miss, t.copy(), method="hybr", options={"xtol": 1e-4, "maxfev": 40, "eps": 1e-2})
    c = np.clip(sol.x, -COMMAND_LIMIT_DEG, COMMAND_LIMIT_DEG)
    err = float(np.linalg.norm(miss(c)))
    return c, err <= FIX_TOL_DEG, err


def _deviation(eye: str, direction, torsion: float, target, torsion_ref: float) -> dict:
    """The non-fixing eye's deviation in clinical terms (module docstring: signs)."""
    dh, dv = float(direction[0] - target[0]), float(direction[1] - target[1])
    nasal = -1.0 if eye == "R" else 1.0  # head-frame +h is temporal for R, nasal for L
    eso = nasal * dh
    tors = float(torsion - torsion_ref)
    excyclo = tors if eye == "R" else -tors  # torsion > 0 about +x: extorsion of R, intorsion of L
    return {"eso_deg": eso, "hyper_deg": dv, "excyclo_deg": excyclo,
            "eso_pd": prism_dioptres(eso), "hyper_pd": prism_dioptres(dv),
            "direction_deg": [float(direction[0]), float(direction[1])], "torsion_deg": float(torsion)}


class HessChart(dict):
    """The result of :func:`hess_chart` (a dict: JSON-ready)."""


def hess_chart(condition=None, eye: str = "R", positions=POSITIONS_9, params=None, progress=None,
               variant: str = "horizontal", overrides=None, fixing_eyes=EYES) -> HessChart:
    """Both eyes' deviations (module docstring) with ``condition`` applied to ``eye`` ("R" or "L"),
    each eye of ``fixing_eyes`` fixing in turn, at ``positions`` ((h, v) deg), on plant ``variant``
    (``overrides``: the plant's parameter overrides, both eyes)."""
    from oculomotor_env.conditions import describe, resolve_conditions

    if eye not in EYES:
        raise ValueError(f"eye = {eye!r}; allowed: 'R', 'L'")
    items = resolve_conditions(condition)
    pos = [tuple(float(x) for x in p) for p in positions]
    bad = [p for p in pos if max(abs(p[0]), abs(p[1])) > 30.0]
    if not pos or bad:
        raise ValueError(f"positions {bad or pos!r}; need one or more (h, v) within +/-30 deg")
    eyes = {e: _Eye(e, items if e == eye else None, params, variant, overrides) for e in EYES}
    charts = {}
    for fixing in fixing_eyes:
        other = "L" if fixing == "R" else "R"
        rows = []
        for t in pos:
            c, reached, err = _solve_command(eyes[fixing], t)
            direction, torsion, speed = eyes[other].hold(c)
            ref = eyes[other].healthy_command(t)[2]
            row = {"target_deg": list(t), "command_deg": c.tolist(), "fixing_reached": reached,
                   "fixing_error_deg": err, "end_speed_deg_s": speed, **_deviation(other, direction, torsion, t, ref)}
            rows.append(row)
            if progress is not None:
                progress(f"{fixing} fixing {t}")
        charts[f"{fixing}_fixing"] = {"non_fixing_eye": other, "rows": rows}
    return HessChart({"condition": describe(items), "eye": eye, "conditions": [c.name for c in items], "variant": variant,
                      "hold_s": HOLD_S, "positions_deg": [list(p) for p in pos], "charts": charts})


def strict_hering_drift(positions=POSITIONS_9, params=None) -> list[dict]:
    """The healthy pair under a *strict* Hering's law: the right eye's healthy innervation at each
    target given, muscle by muscle, to the left eye's yoke partners (LR<->MR per layer, SR<->IO,
    IR<->SO). Rows: target, the left eye's direction and its deviation (deg). Shows why the chart
    yokes the command instead (module docstring)."""
    from oculomotor_env.analysis.binocular_checks import YOKE_PAIRS

    right, left = _Eye("R", None, params), _Eye("L", None, params)
    names = list(right.plant.strand_names)
    pairs = {a[2:]: b[2:] for a, b in YOKE_PAIRS}
    rows = []
    for t in positions:
        u, _, _ = right.healthy_command(t)
        u_left = np.zeros_like(u)
        for i, n in enumerate(names):
            u_left[names.index(pairs[n])] = u[i]
        f, _, _ = left.hold_innervation(u_left, left.healthy_command(t)[1])
        rows.append({"target_deg": list(t), "left_direction_deg": [float(f[0]), float(f[1])],
                     "deviation_deg": float(math.hypot(f[0] - t[0], f[1] - t[1]))})
    return rows


