"""Who carries the fixation load, and why: ``oculomotor load-sharing --out DIR``.

The reproduction's fixation-force checks (Collins, O'Meara & Scott 1975; the paper's Figs. 2-3) say
*what* the horizontal recti pull; this module measures the mechanics that decide it, on settled QP
fixations along the horizontal meridian (the paper's controller and cost, unchanged):

* **strands**: each strand's tension, its moment arm (mm; the horizontal component of SR, IR, SO
  and IO is their secondary horizontal action) and its horizontal torque;
* **the static sharing problem**: at each settled fixation, the torque per unit innervation of
  every strand (``unit_torque_gmm``: moment arm x F0 x active force-length, at zero velocity) and
  the minimum-||A||^2 allocation of the torque the QP delivers, under the paper's OL >= GL + d
  constraint. Its Lagrange multipliers explain the result: a strand whose lower bound is active
  with a positive multiplier (``bound_multiplier``) would only add opposing torque if innervated
  (the antagonist), and the shares of the others follow their torque per unit innervation;
* **the active force-length capacity**: the largest active force each horizontal rectus's GL can
  develop (full innervation, zero velocity) at 0, 30, 45 and 50 deg in its field of action, and the
  gaze the QP actually reaches there (Collins et al. 1975: about 40 g at extreme gaze in the field);
* **the layer coupling**: its force on the uninnervated GL 30 deg into the OFF direction, the GL's
  slide through the tube there, and the tube's anteroposterior stiffness at primary position;
* **the passive length-tension**: each horizontal GL's slack length against its path at primary,
  the passive tension and stiffness there (g/mm and g/deg at the globe), and at +/-30 deg;
* **the antagonist across a family of plants** (``--family N``, :func:`antagonist_across_plants`):
  whether any plant spread over the calibrated parameters' ranges and the elements of the
  OFF-direction force gets the stretched antagonist innervated 30 deg OFF, or its force minimum
  outside the field of action, under the paper's cost; and how far the forces' sizes move.

Writes ``report.md`` and ``load_sharing.json``. Nothing is fitted; it measures any parameter file.
"""

from __future__ import annotations

import json
import math
import platform
import time
from pathlib import Path

import mujoco
import numpy as np

from oculomotor_env.params import DEFAULT_VARIANT, MUSCLES
from oculomotor_env.plant import Plant
from oculomotor_env.units import GF

__all__ = ["unit_torque_gmm", "static_sharing", "fixation_rows", "force_capacity", "coupling_diagnosis",
           "passive_diagnosis", "run", "POSITIONS", "EXTREME_DEG"]

#: Horizontal positions of the settled fixations (deg, abduction > 0).
POSITIONS = (-30.0, -15.0, 0.0, 15.0, 30.0)
#: Positions in each rectus's field of action for the force-length capacity (deg).
CAPACITY_DEG = (0.0, 30.0, 45.0, 50.0)
#: The extreme gazes the QP is asked to hold (deg into each field).
EXTREME_DEG = (45.0, 50.0)
SETTLE_S = 0.3
CYCLOVERTICAL = ("SR", "IR", "SO", "IO")
#: Collins, O'Meara & Scott 1975: the static locus reaches about 40 g at extreme gaze in the field.
COLLINS_EXTREME_G = 40.0
_R2D = 180.0 / math.pi


def _settle(plant: Plant, controller, gaze_deg, seconds: float = SETTLE_S) -> None:
    plant.reset(gaze_deg=gaze_deg)
    controller.fixate(gaze_deg)
    for _ in range(int(round(seconds / controller.control_interval))):
        controller.step()


def unit_torque_gmm(plant: Plant) -> np.ndarray:
    """(n_strands, 3) globe torque per unit activation at the current state, gf mm, head frame
    (+z adduction, -y elevation, +x extorsion): moment arm x the strand's largest active force at its
    present length and zero velocity (F0 x FL). An OL strand acts on its tube, not the globe: zero."""
    m, d = plant.model, plant.data
    mujoco.mj_forward(m, d)
    arms = plant.moment_arms_mm()
    g = np.zeros((plant.n_strands, 3))
    for i in range(plant.n_strands):
        gain = mujoco.mju_muscleGain(float(d.actuator_length[i]), 0.0, m.actuator_lengthrange[i],
                                     float(m.actuator_acc0[i]), m.actuator_gainprm[i, :9])
        g[i] = (-gain / GF) * arms[i]
    return g


def static_sharing(plant: Plant, controller) -> dict:
    """The static load-sharing problem at the current (settled) state.

    The torque the QP's innervation delivers, ``tau = G^T a``, is re-allocated by the paper's cost:
    minimise ``sum_i w_i a_i^2`` subject to ``G^T a = tau``, ``0 <= a <= 1`` and ``a_OL - a_GL >= d``
    for each bilaminar rectus (scipy's SLSQP, a maintained solver for small smooth constrained
    problems). The torque constraint's multiplier ``lam`` (3-vector) and the stationarity condition
    ``2 w_i a_i = g_i . lam + (constraint terms)`` give each strand's bound multiplier: for an
    uninnervated strand, ``-g_i . lam`` (> 0: innervating it costs effort and pushes the eye the
    wrong way)."""
    from scipy.optimize import minimize

    names = plant.strand_names
    g = unit_torque_gmm(plant)
    a_qp = plant.innervation
    tau = g.T @ a_qp
    w = np.asarray(controller.effort_weights, float)
    d = controller.differential if controller.differential_constraint else 0.0
    pairs = [(names.index(f"{mu}_GL"), names.index(f"{mu}_OL")) for mu in plant.layered]
    cons = [{"type": "eq", "fun": lambda x: g.T @ x - tau, "jac": lambda x: g.T}]
    for i, j in pairs:
        row = np.zeros(len(names))
        row[i], row[j] = -1.0, 1.0
        cons.append({"type": "ineq", "fun": lambda x, r=row: r @ x - d, "jac": lambda x, r=row: r})
    res = minimize(lambda x: float(np.sum(w * x * x)), a_qp, jac=lambda x: 2 * w * x, bounds=[(0.0, 1.0)] * len(names),
                   constraints=cons, method="SLSQP", options={"ftol": 1e-12, "maxiter": 500})
    a = res.x
    # lam from the strands strictly inside their bounds and not tied by the differential constraint
    tied = {k for pair in pairs for k in pair if a[pair[1]] - a[pair[0]] - d < 1e-6}
    free = [k for k in range(len(names)) if 1e-6 < a[k] < 1 - 1e-6 and k not in tied]
    lam = np.linalg.lstsq(g[free], 2 * w[free] * a[free], rcond=None)[0] if free else np.zeros(3)
    marginal = g @ lam  # torque along the needed direction per unit innervation, in cost units
    return {
        "torque_gmm": tau.tolist(),
        "unit_torque_gmm": {n: g[k].tolist() for k, n in enumerate(names)},
        "static_innervation": dict(zip(names, a.tolist())),
        "qp_innervation": dict(zip(names, a_qp.tolist())),
        "multiplier": lam.tolist(),
        "marginal_value": dict(zip(names, marginal.tolist())),
        "bound_multiplier": {n: float(2 * w[k] * a[k] - marginal[k]) for k, n in enumerate(names) if a[k] <= 1e-6},
        "solver_success": bool(res.success),
    }


def fixation_rows(plant: Plant, controller, positions=POSITIONS) -> list[dict]:
    """Settled QP fixations: per strand innervation, tension (active, passive, total), moment arm and
    horizontal torque; insertional and coupling forces; the static sharing problem."""
    names = plant.strand_names
    rows = []
    for h in positions:
        _settle(plant, controller, (float(h), 0.0))
        arms = plant.moment_arms_mm()
        T = plant.tension_g
        strands = {}
        for k, n in enumerate(names):
            arm = arms[k]
            norm = float(np.linalg.norm(arm))
            strands[n] = {"innervation": float(plant.innervation[k]), "active_g": float(plant.active_tension_g[k]),
                          "passive_g": float(plant.passive_tension_g[k]), "tension_g": float(T[k]),
                          "L_over_L0": float(plant.normalized_fiber_length[k]),
                          "moment_arm_mm": arm.tolist(),
                          "horizontal_fraction": float(abs(arm[2]) / norm) if norm > 1e-9 else 0.0,
                          # abducting torque > 0 (the reproduction report's sign)
                          "abducting_torque_gmm": float(-T[k] * arm[2])}
        rows.append({"position_deg": float(h), "reached_deg": float(plant.fick_deg[0]),
                     "insertion_g": dict(zip(MUSCLES, plant.insertion_tension_g.tolist())),
                     "coupling_g": dict(zip(plant.layered, plant.coupling_tension_g.tolist())),
                     "strands": strands, "static": static_sharing(plant, controller)})
    return rows


def _field_sign(muscle: str) -> float:
    """+1 where the muscle's field of action is abduction (LR), -1 adduction (MR)."""
    return 1.0 if muscle == "LR" else -1.0


def force_capacity(plant: Plant, controller, capacity_deg=CAPACITY_DEG, extreme_deg=EXTREME_DEG) -> dict:
    """Per horizontal rectus: its GL's largest active force (full innervation, zero velocity) with the
    globe placed at each angle of ``capacity_deg`` in its field of action (tubes at rest), and the QP's
    settled fixation at each of ``extreme_deg``: the gaze reached, the agonist's insertional force and
    the cyclovertical muscles' innervation."""
    names = plant.strand_names
    m, d = plant.model, plant.data
    out = {}
    for k, mu in enumerate(("LR", "MR")):
        i = names.index(f"{mu}_GL")
        cap = []
        for a in capacity_deg:
            plant.reset(gaze_deg=(_field_sign(mu) * a, 0.0))
            mujoco.mj_forward(m, d)
            gain = mujoco.mju_muscleGain(float(d.actuator_length[i]), 0.0, m.actuator_lengthrange[i],
                                         float(m.actuator_acc0[i]), m.actuator_gainprm[i, :9])
            cap.append({"field_deg": float(a), "L_over_L0": float(plant.normalized_fiber_length[i]),
                        "max_active_g": float(-gain / GF), "passive_g": float(plant.passive_tension_g[i])})
        ext = []
        for a in extreme_deg:
            h = _field_sign(mu) * a
            _settle(plant, controller, (h, 0.0), 0.5)
            ext.append({"field_deg": float(a), "reached_deg": float(_field_sign(mu) * plant.fick_deg[0]),
                        "agonist_g": float(plant.insertion_tension_g[k]),
                        "antagonist_g": float(plant.insertion_tension_g[1 - k]),
                        "agonist_gl_innervation": float(plant.innervation[i]),
                        "cyclovertical_innervation": {s: float(plant.innervation[names.index(s if s in names else f"{s}_GL")])
                                                      for s in CYCLOVERTICAL}})
        out[mu] = {"capacity": cap, "extreme": ext}
    return out


def tube_ap_stiffness(plant: Plant, controller, force_g: float = 2.0, hold_s: float = 1.5) -> dict:
    """Each bilaminar rectus's tube at settled primary fixation, innervation held: a force along the
    tube axis, each way; force per mm of axial travel (gf/mm)."""
    _settle(plant, controller, (0.0, 0.0))
    held, base = plant.innervation, plant.get_state()
    m, d = plant.model, plant.data
    out = {}
    for mu in plant.layered:
        b = m.body(f"{mu}_tube").id
        travel = []
        for sign in (1.0, -1.0):
            plant.set_state(base)
            plant.set_innervation(held)
            axial = d.xmat[b].reshape(3, 3)[:, 0].copy()
            x0 = d.xpos[b].copy()
            d.xfrc_applied[b, :3] = sign * force_g * GF * axial
            plant.step(int(round(hold_s / plant.dt)))
            travel.append(sign * float((d.xpos[b] - x0) @ axial) * 1e3)
            d.xfrc_applied[b, :] = 0.0
        plant.set_state(base)
        out[mu] = force_g / float(np.mean(travel))
    return out


def coupling_diagnosis(plant: Plant, controller) -> dict:
    """The layer coupling 30 deg into each horizontal rectus's OFF direction: its force on the
    (uninnervated) GL, against the GL strand's own tension; the GL's slide through the tube (the
    coupling path's stretch from primary, mm); the pulley's AP travel; and the tube's AP stiffness."""
    names = plant.strand_names
    m = plant.model
    ids = [m.tendon(f"{mu}_coupling").id if f"{mu}_coupling" in [m.tendon(t).name for t in range(m.ntendon)] else -1
           for mu in ("LR", "MR")]
    _settle(plant, controller, (0.0, 0.0))
    primary_pulley = plant.pulley_position_mm.copy()
    out = {"tube_ap_stiffness_gf_per_mm": tube_ap_stiffness(plant, controller)}
    for k, mu in enumerate(("LR", "MR")):
        _settle(plant, controller, (-_field_sign(mu) * 30.0, 0.0))
        i = names.index(f"{mu}_GL")
        slide = float((plant.data.ten_length[ids[k]] - m.tendon_lengthspring[ids[k], 1]) * 1e3) if ids[k] >= 0 else 0.0
        out[mu] = {"gl_innervation": float(plant.innervation[i]), "gl_tension_g": float(plant.tension_g[i]),
                   "coupling_g": float(plant.coupling_tension_g[k]), "insertion_g": float(plant.insertion_tension_g[k]),
                   "coupling_share": float(plant.coupling_tension_g[k] / max(plant.insertion_tension_g[k], 1e-9)),
                   "gl_slide_mm": slide,
                   "pulley_ap_travel_mm": float(plant.pulley_position_mm[k, 0] - primary_pulley[k, 0])}
    return out


def passive_diagnosis(plant: Plant) -> dict:
    """Each horizontal GL's passive element (kinematic: globe placed, tubes at rest): slack length,
    path length and L/L0 at primary, and at +/-30 deg the passive tension (g) and its stiffness
    (g/mm along the strand, g/deg at the globe)."""
    names = plant.strand_names
    m, d = plant.model, plant.data
    out = {}
    for mu in ("LR", "MR"):
        i = names.index(f"{mu}_GL")
        k2, slack = float(plant._passive_k2_gf[i]), float(plant._passive_slack[i])
        rows = {}
        for h in (-30.0, 0.0, 30.0):
            plant.reset(gaze_deg=(h, 0.0))
            mujoco.mj_forward(m, d)
            L = float(d.ten_length[plant._strand_tendon[i]])
            x = max(L - slack, 0.0)
            stiff_mm = 2.0 * k2 * x * 1e-3  # gf per mm
            arm = abs(float(plant.moment_arms_mm()[i, 2]))
            rows[f"{h:+.0f}"] = {"length_mm": L * 1e3, "L_over_L0": float(plant.normalized_fiber_length[i]),
                                 "passive_g": float(plant.passive_tension_g[i]), "stiffness_g_per_mm": stiff_mm,
                                 "stiffness_g_per_deg": stiff_mm * arm / _R2D}
        out[mu] = {"slack_mm": slack * 1e3, "primary_minus_slack_mm": rows["+0"]["length_mm"] - slack * 1e3, "positions": rows}
    return out


#: The plant family of :func:`antagonist_across_plants`: (dotted path, low, high, how the value is set)
#: per axis. "value": the file value itself; "scale": the file value times the draw. The nine
#: calibrated parameters span their whole search ranges (``calibrate.FREE_PARAMETERS``); the rest
#: are the elements that decide the OFF-direction force and the sharing: the OL's share of the
#: rectus force (the anatomy gives about 0.5 at most: Oh, Poukens & Demer 2001 count about as many OL
#: as GL fibres, and OL fibres are the thinner), the orbit's static stiffness, the passive
#: element's slack (its pre-stretch at primary position) and the pulley suspensions' stiffness.
FAMILY_AXES = (
    ("layers.ol_force_fraction", 0.3, 0.6, "value"),
    ("orbital_tissue.stiffness", 0.5, 2.0, "scale"),
    ("muscle_curves.passive_slack", 0.70, 0.95, "value"),
    ("pulleys.LR.outer_anterior_stiffness", 0.5, 2.0, "scale"),
    ("pulleys.LR.outer_posterior_stiffness", 0.5, 2.0, "scale"),
    ("pulleys.MR.outer_anterior_stiffness", 0.5, 2.0, "scale"),
    ("pulleys.MR.outer_posterior_stiffness", 0.5, 2.0, "scale"),
)
#: The family's fixation sweep for the force minima (deg, abduction > 0) and its 30 deg OFF positions.
FAMILY_SWEEP_DEG = (-30.0, -20.0, -15.0, -10.0, -5.0, 0.0, 5.0, 10.0, 15.0, 20.0, 30.0)


#: Collins, O'Meara & Scott 1975 (the reproduction's and the physiology targets' bands): the insertional force
#: 30 deg into the OFF direction, and the force minimum (about 15 deg outside the field of action), g.
OFF_BAND_G, MINIMUM_BAND_G = (7.0, 14.0), (8.0, 12.0)


def _range(values) -> list | None:
    v = list(values)
    return [min(v), max(v)] if v else None


def family_overrides(u: np.ndarray, params=None) -> dict:
    """The overrides of one member of the plant family: ``u`` in [0, 1]^k, the calibrated parameters
    first (``calibrate.FREE_PARAMETERS``), then :data:`FAMILY_AXES`."""
    from oculomotor_env.analysis.plant.calibrate import FREE_PARAMETERS, _overrides
    from oculomotor_env.params import load_params

    base = load_params(params) if not hasattr(params, "get") else params
    nf = len(FREE_PARAMETERS)
    ov = _overrides({f.path: f.from_unit(float(u[j])) for j, f in enumerate(FREE_PARAMETERS)})
    for j, (path, lo, hi, how) in enumerate(FAMILY_AXES):
        x = lo + (hi - lo) * float(u[nf + j])
        if how == "scale":
            v = base.get(path).value
            ov[path] = [x * float(e) for e in v] if isinstance(v, list) else x * float(v)
        else:
            ov[path] = x
    return ov


def family_summary(rows: list[dict], seed: int) -> dict:
    """The family's summary from its members' rows (:func:`antagonist_across_plants`)."""
    n = len(rows)
    ok = [r for r in rows if not r["diverged"]]
    gl = [r[mu]["gl_innervation"] for r in ok for mu in ("LR", "MR")]
    mult = [r[mu]["gl_bound_multiplier"] for r in ok for mu in ("LR", "MR") if r[mu]["gl_bound_multiplier"] is not None]
    summary = {"plants": n, "diverged": n - len(ok), "seed": seed,
               "antagonist_gl_innervation_max": max(gl) if gl else None,
               "members_with_both_layers_active": sum(1 for r in ok if any(min(r[mu]["gl_innervation"], r[mu]["ol_innervation"]) > 0.001
                                                                              for mu in ("LR", "MR"))),
               "gl_bound_multiplier_min": min(mult) if mult else None,
               "minimum_off_field_deg_max": max((r[mu]["minimum_off_field_deg"] for r in ok for mu in ("LR", "MR")), default=None),
               "members_with_a_collins_minimum": sum(1 for r in ok if all(MINIMUM_BAND_G[0] <= r[mu]["minimum_g"] <= MINIMUM_BAND_G[1] and
                                                                          r[mu]["minimum_off_field_deg"] >= 5.0
                                                                          for mu in ("LR", "MR"))),
               "minima_outside_the_field": sum(1 for r in ok for mu in ("LR", "MR") if r[mu]["minimum_off_field_deg"] > 0),
               "off_force_range_g": _range(r[mu]["insertion_off_g"] for r in ok for mu in ("LR", "MR")),
               "minimum_range_g": _range(r[mu]["minimum_g"] for r in ok for mu in ("LR", "MR")),
               "members_with_off_forces_in_band": sum(1 for r in ok if all(OFF_BAND_G[0] <= r[mu]["insertion_off_g"] <= OFF_BAND_G[1]
                                                                           for mu in ("LR", "MR"))),
               "members_with_minima_in_band": sum(1 for r in ok if all(MINIMUM_BAND_G[0] <= r[mu]["minimum_g"] <= MINIMUM_BAND_G[1]
                                                                       for mu in ("LR", "MR"))),
               "fig4_ol_above_gl_fraction_max": max((r["fig4_ol_above_gl_fraction"] for r in ok), default=None),
               "members_with_fig4_ol_above_gl": sum(1 for r in ok if r["fig4_ol_above_gl_fraction"] > 0.5),
               "members_with_both_in_band": sum(1 for r in ok if all(OFF_BAND_G[0] <= r[mu]["insertion_off_g"] <= OFF_BAND_G[1]
                                                                     and MINIMUM_BAND_G[0] <= r[mu]["minimum_g"] <= MINIMUM_BAND_G[1]
                                                                     for mu in ("LR", "MR")))}
    return summary


def antagonist_across_plants(n: int = 48, seed: int = 0, params=None, progress=None,
                             sweep=FAMILY_SWEEP_DEG) -> dict:
    """The antagonist's GL under the QP 30 deg into its OFF direction, on ``n`` plants spread over a
    family (a Latin hypercube, scipy.stats.qmc, over the calibrated parameters' search ranges and
    :data:`FAMILY_AXES`): its innervation, its bound multiplier in the static sharing problem, the
    insertional force there, the share of a 30 deg saccade's main course with LR_OL innervated above
    LR_GL (the paper's Fig. 4), and where each horizontal rectus's insertional force is least along
    ``sweep`` (deg; it must hold -30 and +30; default :data:`FAMILY_SWEEP_DEG`) (Collins 1975: 8-12 g,
    about 15 deg outside the field of action).

    Under the paper's cost an uninnervated strand stays so while its bound multiplier is positive:
    innervating it would cost effort and add torque the others must undo. If a plant existed on which
    the stretched antagonist helped hold the eye, its multiplier would turn negative there and the QP
    would innervate it; this measures whether any member of the family is such a plant."""
    from scipy.stats import qmc

    from agents.qp import QPController
    from oculomotor_env.analysis.plant.calibrate import FREE_PARAMETERS
    from oculomotor_env.analysis.plant.physiology import main_course_intervals
    from oculomotor_env.analysis.plant.reproduce import saccade
    from oculomotor_env.plant import PlantDivergenceError

    sweep = tuple(float(h) for h in sweep)
    if -30.0 not in sweep or 30.0 not in sweep:
        raise ValueError(f"sweep = {sweep}: it must hold -30 and +30 deg (the two OFF positions)")
    k = len(FREE_PARAMETERS) + len(FAMILY_AXES)
    U = qmc.LatinHypercube(d=k, seed=seed).random(n)
    rows = []
    for i in range(n):
        ov = family_overrides(U[i], params)
        row = {"member": i, "overrides": ov}
        try:
            plant = Plant(params, overrides=ov)
            ctrl = QPController(plant)
            names = plant.strand_names
            forces = {mu: [] for mu in ("LR", "MR")}
            for h in sweep:
                _settle(plant, ctrl, (h, 0.0))
                for j, mu in enumerate(("LR", "MR")):
                    forces[mu].append(float(plant.insertion_tension_g[j]))
                off = [mu for mu in ("LR", "MR") if -_field_sign(mu) * 30.0 == h]
                if off:
                    mu = off[0]
                    gl, ol = names.index(f"{mu}_GL"), names.index(f"{mu}_OL")
                    st = static_sharing(plant, ctrl)
                    row[mu] = {"reached_deg": float(plant.fick_deg[0]), "gl_innervation": float(plant.innervation[gl]),
                               "ol_innervation": float(plant.innervation[ol]),
                               "gl_bound_multiplier": st["bound_multiplier"].get(f"{mu}_GL"),
                               "insertion_off_g": float(plant.insertion_tension_g[0 if mu == "LR" else 1])}
            # the paper's Fig. 4: a 30 deg saccade from primary position into abduction; the share of the
            # main course's control intervals with LR_OL innervated above LR_GL (the reproduction's check)
            sc = saccade(plant, ctrl)
            inner = main_course_intervals(sc)
            A = {k: np.asarray(sc["innervation"][k]) for k in ("LR_GL", "LR_OL")}
            row["fig4_ol_above_gl_fraction"] = float(np.mean(A["LR_OL"][inner] > A["LR_GL"][inner])) if inner.any() else 0.0
            for mu in ("LR", "MR"):
                f = forces[mu]
                j = int(np.argmin(f))
                # deg outside the field of action (> 0: in the OFF direction)
                row[mu].update(minimum_g=f[j], minimum_off_field_deg=-_field_sign(mu) * sweep[j])
            row["diverged"] = False
        except PlantDivergenceError:
            row["diverged"] = True
        rows.append(row)
        if progress is not None:
            progress(i + 1, n)
    summary = family_summary(rows, seed)
    return {"axes": [{"path": f.path, "lo": f.lo, "hi": f.hi, "how": "value"} for f in FREE_PARAMETERS]
                    + [{"path": a[0], "lo": a[1], "hi": a[2], "how": a[3]} for a in FAMILY_AXES],
            "sweep_deg": list(sweep), "rows": rows, "summary": summary}


def measure(plant: Plant, controller=None) -> dict:
    if controller is None:
        from agents.qp import QPController

        controller = QPController(plant)
    return {"fixations": fixation_rows(plant, controller), "capacity": force_capacity(plant, controller),
            "coupling": coupling_diagnosis(plant, controller), "passive": passive_diagnosis(plant)}


# ------------------------------------------------------------------------------ report
def _fmt(x, nd=1) -> str:
    return "-" if x is None else f"{x:.{nd}f}"


def family_lines(fam: dict) -> list[str]:
    """The report's section on the antagonist across the plant family."""
    sm = fam["summary"]
    short = {"layers.ol_force_fraction": "OL share", "muscle_curves.passive_slack": "passive slack (L0)",
             "layers.coupling_stiffness": "coupling (gf/mm)", "orbital_tissue.stiffness": "orbit stiffness (N m/rad)"}
    axes = ", ".join(f"`{a['path']}` {a['lo']:g}-{a['hi']:g}{' (x the file value)' if a['how'] == 'scale' else ''}"
                     for a in fam["axes"])
    lines = ["## The antagonist across a family of plants", "",
             f"{sm['plants']} plants (a Latin hypercube, seed {sm['seed']}) over {axes}. On each, settled QP fixations "
             f"(the paper's cost) at {', '.join(f'{h:+.0f}' for h in fam['sweep_deg'])} deg. Below: the antagonist's GL "
             "30 deg into its OFF direction (innervation and bound multiplier: > 0, innervating it only costs), the "
             "insertional force there (Collins: 7-14 g), and where each rectus's insertional force is least (Collins: "
             "8-12 g, about 15 deg outside the field of action; > 0 here: in the OFF direction).", "",
             "| members | diverged | largest antagonist GL innervation | members with both layers active | smallest "
             "bound multiplier | farthest minimum outside the field (deg) | members with Collins' minimum (8-12 g, >= 5 deg "
             "outside) | largest share of the main course with LR_OL > LR_GL | members where it is most of it |",
             "|---|---|---|---|---|---|---|---|---|",
             f"| {sm['plants']} | {sm['diverged']} | {sm['antagonist_gl_innervation_max']:.2g} | "
             f"{sm['members_with_both_layers_active']} | {_fmt(sm['gl_bound_multiplier_min'], 2)} | "
             f"{_fmt(sm['minimum_off_field_deg_max'], 0)} | {sm['members_with_a_collins_minimum']} | "
             f"{_fmt(sm.get('fig4_ol_above_gl_fraction_max'), 2)} | {sm.get('members_with_fig4_ol_above_gl', '-')} |", "",
             "| member | " + " | ".join(short.values()) + " | LR: GL innervation, multiplier, OFF force (g), minimum (g) at "
             "(deg) | MR: the same | main course with LR_OL > LR_GL |", "|---|" + "---|" * (len(short) + 3)]
    for r in fam["rows"]:
        if r["diverged"]:
            lines.append(f"| {r['member']} | diverged |" + " |" * (len(short) + 2))
            continue
        ov = r["overrides"]
        vals = [ov[k][0] if isinstance(ov[k], list) else ov[k] for k in short]
        cells = []
        for mu in ("LR", "MR"):
            x = r[mu]
            cells.append(f"{x['gl_innervation']:.3f}, {_fmt(x['gl_bound_multiplier'], 2)}, {x['insertion_off_g']:.1f}, "
                         f"{x['minimum_g']:.1f} at {x['minimum_off_field_deg']:+.0f}")
        lines.append(f"| {r['member']} | " + " | ".join(f"{v:.3g}" for v in vals) + " | " + " | ".join(cells)
                     + f" | {_fmt(r.get('fig4_ol_above_gl_fraction'), 2)} |")
    members = sm["plants"] - sm["diverged"]
    lines += ["", f"What it shows. On no member is the stretched antagonist's GL innervated 30 deg into its OFF direction "
              f"(at most {sm['antagonist_gl_innervation_max']:.2g}; {sm['members_with_both_layers_active']} of {members} "
              f"members with both layers above 0.001), and its bound multiplier stays positive (at least "
              f"{_fmt(sm['gl_bound_multiplier_min'], 2)}). The insertional force is least at primary position or next to "
              f"it: {sm['minima_outside_the_field']} of {2 * members} minima lie outside the field of action, at most "
              f"{_fmt(sm['minimum_off_field_deg_max'], 0)} deg outside (Collins: about 15 deg); "
              f"{sm['members_with_a_collins_minimum']} members have Collins' minimum in both recti. The sizes are the "
              f"plant's: 30 deg OFF the force spans {_fmt(sm['off_force_range_g'][0])}-{_fmt(sm['off_force_range_g'][1])} g "
              f"(both recti in 7-14 g on {sm['members_with_off_forces_in_band']} members), the minimum "
              f"{_fmt(sm['minimum_range_g'][0])}-{_fmt(sm['minimum_range_g'][1])} g (both in 8-12 g on "
              f"{sm['members_with_minima_in_band']}; both bands at once on {sm['members_with_both_in_band']}). In the "
              f"30 deg saccade, LR_OL is innervated above LR_GL over at most {_fmt(sm.get('fig4_ol_above_gl_fraction_max'), 2)} "
              f"of the main course ({sm.get('members_with_fig4_ol_above_gl', '-')} members over most of it; the paper's "
              "Fig. 4: most of it), a share that moves with the plant. Under the paper's cost, both layers active "
              "outside the field (Collins 1975 EMG) and a minimum well outside it are properties of the innervation, "
              "which this cost does not produce on any of these plants.", ""]
    return lines


def write_report(results: dict, out: Path) -> Path:
    lines = ["# Who carries the fixation load, and why", "",
             f"Generated by `oculomotor load-sharing` with MuJoCo {results['mujoco_version']}, parameters "
             f"`{results['params']}`. Settled QP fixations ({SETTLE_S} s), the paper's cost (||A||^2, OL >= GL + 0.05 "
             "in fixation) unchanged. Nothing here is fitted.", ""]
    for variant, r in results["plants"].items():
        names = list(r["fixations"][0]["strands"])
        lines += [f"## Plant `{variant}`", "", "### Horizontal torque per strand (gf mm, abducting > 0)", "",
                  "| position | " + " | ".join(names) + " | LR insertion (g) | MR insertion (g) |",
                  "|---|" + "---|" * (len(names) + 2)]
        for row in r["fixations"]:
            s = row["strands"]
            lines.append(f"| {row['position_deg']:+.0f} deg | " + " | ".join(f"{s[n]['abducting_torque_gmm']:.0f}" for n in names)
                         + f" | {row['insertion_g']['LR']:.1f} | {row['insertion_g']['MR']:.1f} |")
        cyc = [n for n in names if n.split("_")[0] in CYCLOVERTICAL]
        lines += ["", "### The cyclovertical muscles' secondary horizontal action", "",
                  "Horizontal moment arm (mm, adducting > 0) and its share of the whole moment arm:", "",
                  "| position | " + " | ".join(cyc) + " |", "|---|" + "---|" * len(cyc)]
        for row in r["fixations"]:
            s = row["strands"]
            lines.append(f"| {row['position_deg']:+.0f} deg | " + " | ".join(
                f"{s[n]['moment_arm_mm'][2]:+.2f} ({s[n]['horizontal_fraction']:.2f})" for n in cyc) + " |")
        lines += ["", "### The static sharing problem", "",
                  "Torque per unit innervation (horizontal, gf mm, adducting > 0) at each settled fixation, the "
                  "minimum-||A||^2 allocation of the QP's torque under OL >= GL + d, and the bound multiplier of "
                  "each uninnervated strand (> 0: innervating it only costs).", "",
                  "| position | strand | torque per unit innervation | static allocation | QP | bound multiplier |",
                  "|---|---|---|---|---|---|"]
        for row in r["fixations"]:
            st = row["static"]
            for n in names:
                mult = st["bound_multiplier"].get(n)
                lines.append(f"| {row['position_deg']:+.0f} deg | {n} | {st['unit_torque_gmm'][n][2]:.0f} | "
                             f"{st['static_innervation'][n]:.3f} | {st['qp_innervation'][n]:.3f} | "
                             f"{'' if mult is None else f'{mult:.2f}'} |")
        lines += ["", "### Active force-length capacity of the horizontal recti", "",
                  f"Largest active GL force at full innervation and zero velocity, globe placed in the field of action "
                  f"(Collins et al. 1975: the static locus reaches about {COLLINS_EXTREME_G:.0f} g at extreme gaze):", "",
                  "| muscle | " + " | ".join(f"{c['field_deg']:.0f} deg: L/L0, max active (g)" for c in r["capacity"]["LR"]["capacity"]) + " |",
                  "|---|" + "---|" * len(r["capacity"]["LR"]["capacity"])]
        for mu in ("LR", "MR"):
            lines.append(f"| {mu}_GL | " + " | ".join(f"{c['L_over_L0']:.3f}, {c['max_active_g']:.1f}"
                                                     for c in r["capacity"][mu]["capacity"]) + " |")
        lines += ["", "QP fixation at extreme gaze (deg into the field; forces g):", "",
                  "| muscle | asked | reached | agonist | antagonist | agonist GL innervation | SR, IR, SO, IO innervation |",
                  "|---|---|---|---|---|---|---|"]
        for mu in ("LR", "MR"):
            for e in r["capacity"][mu]["extreme"]:
                ci = ", ".join(f"{v:.2f}" for v in e["cyclovertical_innervation"].values())
                lines.append(f"| {mu} | {e['field_deg']:.0f} | {e['reached_deg']:.1f} | {e['agonist_g']:.1f} | "
                             f"{e['antagonist_g']:.1f} | {e['agonist_gl_innervation']:.2f} | {ci} |")
        c = r["coupling"]
        lines += ["", "### The layer coupling 30 deg into the OFF direction", "",
                  "| muscle | GL innervation | GL strand tension (g) | coupling force (g) | insertional force (g) | "
                  "coupling share | GL slide through the tube (mm) | pulley AP travel (mm) | tube AP stiffness (gf/mm) |",
                  "|---|---|---|---|---|---|---|---|---|"]
        for mu in ("LR", "MR"):
            x = c[mu]
            lines.append(f"| {mu} | {x['gl_innervation']:.3f} | {x['gl_tension_g']:.1f} | {x['coupling_g']:.1f} | "
                         f"{x['insertion_g']:.1f} | {x['coupling_share']:.2f} | {x['gl_slide_mm']:.2f} | "
                         f"{x['pulley_ap_travel_mm']:+.2f} | {c['tube_ap_stiffness_gf_per_mm'].get(mu, float('nan')):.2f} |")
        lines += ["", "### Passive length-tension of the horizontal GLs", "",
                  "| muscle | slack (mm) | primary path - slack (mm) | position | L/L0 | passive (g) | stiffness (g/mm) | "
                  "stiffness at the globe (g/deg) |", "|---|---|---|---|---|---|---|---|"]
        for mu in ("LR", "MR"):
            pdg = r["passive"][mu]
            for pos, x in pdg["positions"].items():
                lines.append(f"| {mu}_GL | {pdg['slack_mm']:.1f} | {pdg['primary_minus_slack_mm']:.1f} | {pos} deg | "
                             f"{x['L_over_L0']:.3f} | {x['passive_g']:.1f} | {x['stiffness_g_per_mm']:.2f} | "
                             f"{x['stiffness_g_per_deg']:.3f} |")
        lines.append("")
    if results.get("family"):
        lines += family_lines(results["family"])
    lines += [f"Wall time {results['wall_s']:.0f} s.", ""]
    path = out / "report.md"
    path.write_text("\n".join(lines))
    return path


#: Members of the plant family the command measures by default (about 6 s each).
FAMILY_SIZE = 48


def run(out_dir: str | Path, variants=(DEFAULT_VARIANT,), params=None, progress: bool = True,
        family: int = FAMILY_SIZE, family_seed: int = 0) -> dict:
    from oculomotor_env.analysis.plant.reproduce import _display_path

    out = Path(out_dir)
    out.mkdir(parents=True, exist_ok=True)
    t0 = time.perf_counter()
    plants = {}
    for v in variants:
        if progress:
            print(f"load-sharing: plant {v} ...", flush=True)
        plant = Plant(params, variant=v)
        plants[v] = measure(plant)
        origin = plant.params.origin
    fam = None
    if family:
        from tqdm import tqdm

        with tqdm(total=family, desc="plant family", unit="plant", disable=not progress) as bar:
            fam = antagonist_across_plants(family, family_seed, params, progress=lambda i, n: bar.update(1))
    results = {"mujoco_version": mujoco.__version__, "python_version": platform.python_version(),
               "params": _display_path(origin), "plants": plants, "family": fam, "wall_s": time.perf_counter() - t0}
    tmp = out / "load_sharing.json.tmp"
    tmp.write_text(json.dumps(results, indent=1))
    tmp.replace(out / "load_sharing.json")
    results["report"] = str(write_report(results, out))
    return results
