"""Saccades and pursuit under a condition: the palsied direction's main sequence, the post-saccadic
drift and the pursuit gain, for a controller on the conditioned plant.

``oculomotor clinic-dynamics --condition NAME --policy qp|AGENT --out DIR`` (dynamics.json, report.md).

* **Saccades** on Saccade-v0 with the condition (right eye): saccades of ``AMPLITUDES_DEG`` centred
  on primary position (``-A/2 -> +A/2``), abducting (rightward, the LR's) and adducting, and for the
  QP (or an agent trained on 2-D saccades) upward and downward; per saccade the peak velocity
  (the largest of the env's speed samples, one per 5 ms), the duration (speed >= 20 deg/s), the
  endpoint error at the end of the episode and the post-saccadic drift (the change of the
  horizontal gaze from the saccade's end to the episode's end, 0.4 s after the target step).
* **Pursuit** on Pursuit-v0 with the condition: the gain and phase of horizontal sinusoids
  (:func:`oculomotor_env.analysis.pursuit.frequency_response`) at 0.5 Hz, 10 deg.

The QP baseline of an env with a condition is built on the conditioned plant: it is a controller that
knows the palsy, the best case of adaptation. A learned agent trained on the healthy plant and run
on the conditioned one is the unadapted case; one fine-tuned on it (``oculomotor train --env-kwargs
condition=NAME --init-from AGENT``) the learned adaptation.

The check, stated before measuring (Metz, Scott, O'Meara & Stewart 1970, Arch Ophthalmol 84:453;
``shared/reference/physiology_targets.json``, clinical): in an abducens palsy the abducting saccades
are slower than the healthy plant's of the same amplitude under the same controller (peak-velocity
ratio below 1 at every amplitude). No numeric human ratio with a source was found.
"""

from __future__ import annotations

import json
from pathlib import Path

import numpy as np

AMPLITUDES_DEG = (5.0, 10.0, 20.0)
SPEED_DEG_S = 20.0

__all__ = ["saccade_dynamics", "clinic_dynamics", "format_report"]


def _policy(env, policy: str):
    if policy == "qp":
        from agents import QPPolicy

        return QPPolicy(env)
    from agents import load_policy

    return load_policy(policy)


def _one_saccade(env, pol, start, target) -> dict:
    """One saccade from ``start`` to ``target`` ((h, v) deg); errors and drift along the saccade's direction."""
    obs, info = env.reset(seed=0, options={"start_deg": tuple(start), "target_deg": tuple(target)})
    axis = 0 if start[0] != target[0] else 1
    goal = float(target[axis])
    gaze, speed, done = [float(info["gaze_deg"][axis])], [0.0], False
    across = [float(info["gaze_deg"][1 - axis])]  # the other component: a palsy of an oblique puller bends the path
    while not done:
        obs, _, term, trunc, info = env.step(pol.predict(obs, deterministic=True)[0])
        gaze.append(float(info["gaze_deg"][axis]))
        across.append(float(info["gaze_deg"][1 - axis]))
        speed.append(float(info["eye_speed_deg_s"]))
        done = term or trunc
    g, s, x = np.array(gaze), np.array(speed), np.array(across)
    fast = np.flatnonzero(s >= SPEED_DEG_S)
    dt = env.unwrapped.control_interval
    base = {"start_deg": list(start), "target_deg": list(target), "peak_velocity_deg_s": float(s.max()),
            "endpoint_error_deg": float(goal - g[-1]), "reached": bool(abs(goal - g[-1]) <= 1.0),
            "across_deviation_deg": float(x[np.argmax(np.abs(x - x[0]))] - x[0]),
            "trace": {"dt_s": float(dt), "along_deg": g.tolist(), "across_deg": x.tolist()}}
    if fast.size == 0:
        return {**base, "duration_ms": 0.0, "drift_deg": float("nan")}
    end = int(fast[-1]) + 1
    return {**base, "duration_ms": float((fast[-1] - fast[0] + 1) * dt * 1000.0),
            "drift_deg": float(g[-1] - g[min(end, len(g) - 1)])}


def saccade_dynamics(condition=None, policy: str = "qp", amplitudes=AMPLITUDES_DEG, vertical: bool | None = None,
                     env_kwargs=None) -> dict:
    """Abducting and adducting saccades (module docstring) on Saccade-v0 with ``condition``; with
    ``vertical`` (default: for the QP, and for an agent trained with ``directions="2d"``) also upward and
    downward ones centred on primary position. ``env_kwargs``: more of the env's arguments (the QP's
    plant: ``variant``, ``plant_overrides``)."""
    import gymnasium as gym

    import oculomotor_env  # noqa: F401

    kwargs = {}
    if policy != "qp":
        from agents import load_policy

        kwargs = dict(load_policy(policy).env_kwargs)
        kwargs.pop("condition", None)  # an agent fine-tuned on a condition runs here on both plants, as the others
    kwargs.update(env_kwargs or {})
    if vertical is None:
        vertical = policy == "qp" or kwargs.get("directions") == "2d"
    env = gym.make("Oculomotor/Saccade-v0", **kwargs, condition=condition)
    pol = _policy(env, policy)
    rows = {"abducting": [], "adducting": []} | ({"up": [], "down": []} if vertical else {})
    try:
        for a in amplitudes:
            rows["abducting"].append({"amplitude_deg": float(a), **_one_saccade(env, pol, (-a / 2, 0.0), (a / 2, 0.0))})
            rows["adducting"].append({"amplitude_deg": float(a), **_one_saccade(env, pol, (a / 2, 0.0), (-a / 2, 0.0))})
            if vertical:
                rows["up"].append({"amplitude_deg": float(a), **_one_saccade(env, pol, (0.0, -a / 2), (0.0, a / 2))})
                rows["down"].append({"amplitude_deg": float(a), **_one_saccade(env, pol, (0.0, a / 2), (0.0, -a / 2))})
    finally:
        env.close()
    return rows


def clinic_dynamics(condition, policy: str = "qp", out=None, pursuit_policy: str | None = None) -> dict:
    """Saccades and pursuit with ``condition`` and on the healthy plant, the check of the module
    docstring; with ``out``, dynamics.json and report.md there. Pursuit runs for ``pursuit_policy``
    (a Pursuit-v0 agent's folder, or "qp"); by default for ``policy`` if it is the QP, else not."""
    from oculomotor_env.analysis.evaluate import jsonable
    from oculomotor_env.analysis.pursuit import frequency_response
    from oculomotor_env.conditions import describe, resolve_conditions

    items = resolve_conditions(condition)
    result = {"condition": describe(items), "conditions": [c.name for c in items], "policy": str(policy),
              "palsied": saccade_dynamics(items, policy), "healthy": saccade_dynamics(None, policy)}
    pursuer = pursuit_policy if pursuit_policy is not None else ("qp" if policy == "qp" else None)
    result["pursuit_policy"] = pursuer
    result["pursuit"] = None if pursuer is None else {
        "palsied": frequency_response((0.5,), 10.0, policy=pursuer, env_kwargs={"condition": items})[0],
        "healthy": frequency_response((0.5,), 10.0, policy=pursuer)[0]}
    result["velocity_ratio"] = {k: [p["peak_velocity_deg_s"] / h["peak_velocity_deg_s"]
                                    for p, h in zip(result["palsied"][k], result["healthy"][k])] for k in result["palsied"]}
    ratios = result["abducting_velocity_ratio"] = result["velocity_ratio"]["abducting"]
    if {"abducens_palsy_complete", "abducens_palsy_partial"} & set(result["conditions"]):
        result["check"] = {"check": "abducting peak velocity, palsied / healthy, at every amplitude", "value": ratios,
                           "target": "< 1", "source": "Metz, Scott, O'Meara & Stewart 1970 (abducting saccades of a paretic "
                           "LR are slowed)", "result": "pass" if all(r < 1 for r in ratios) else "fail"}
    result = jsonable(result)
    if out is not None:
        o = Path(out)
        o.mkdir(parents=True, exist_ok=True)
        (o / "dynamics.json").write_text(json.dumps(result, indent=1) + "\n")
        (o / "report.md").write_text(format_report(result))
    return result


def _n(x, fmt: str) -> str:
    return "n/a" if x is None or x != x else format(x, fmt)


def format_report(r: dict) -> str:
    lines = [f"# Saccades and pursuit: {r['condition']}, policy {r['policy']}", "",
             "Saccade-v0 with the condition in the right eye, saccades centred on primary position (abducting: "
             "rightward, the LR's direction; up and down for the QP); the same controller on the healthy plant beside it. Peak "
             "velocity: the largest of the env's 5 ms speed samples; drift: the gaze change from the saccade's end to "
             "0.4 s after the target step.", "",
             "| saccade | amplitude (deg) | peak velocity palsied / healthy (deg/s) | duration palsied / healthy (ms) | "
             "endpoint error palsied (deg) | drift palsied / healthy (deg) |", "|---|---|---|---|---|---|"]
    for kind in r["palsied"]:
        for p, h in zip(r["palsied"][kind], r["healthy"][kind]):
            lines.append(f"| {kind} | {p['amplitude_deg']:g} | {_n(p['peak_velocity_deg_s'], '.0f')} / "
                         f"{_n(h['peak_velocity_deg_s'], '.0f')} | {_n(p['duration_ms'], '.0f')} / {_n(h['duration_ms'], '.0f')} "
                         f"| {_n(p['endpoint_error_deg'], '+.2f')}{'' if p['reached'] else ' (not reached)'} | "
                         f"{_n(p['drift_deg'], '+.2f')} / {_n(h['drift_deg'], '+.2f')} |")
    if r["pursuit"] is not None:
        pp, ph = r["pursuit"]["palsied"], r["pursuit"]["healthy"]
        lines += ["", f"Pursuit at 0.5 Hz, 10 deg ({r['pursuit_policy']}): gain {_n(pp['gain'], '.3f')} (healthy "
                  f"{_n(ph['gain'], '.3f')}), phase {_n(pp['phase_deg'], '+.2f')} deg (healthy {_n(ph['phase_deg'], '+.2f')}), catch-up saccades "
                  f"{pp['catch_up_saccades']} (healthy {ph['catch_up_saccades']}).", ""]
    else:
        lines.append("")
    if "check" in r:
        c = r["check"]
        lines += ["Check, stated before measuring: " + c["check"] + f" {c['target']} ({c['source']}): "
                  f"{[round(x, 3) for x in c['value']]}, **{c['result']}**.", ""]
    return "\n".join(lines)


#: The conditions whose dynamics docs/clinic/ holds (``<condition>/dynamics_qp``, ``dynamics_ppo``).
DOC_CONDITIONS = ("abducens_palsy_complete", "abducens_palsy_partial", "trochlear_palsy", "oculomotor_palsy",
                  "mr_recession_6mm", "lr_resection_6mm")
DOC_CONTROLLERS = (("qp", "QP (adapted)"), ("ppo", "PPO (unadapted)"), ("ppo_finetuned", "PPO fine-tuned on the palsy"))


def format_summary(root) -> str:
    """Peak-velocity ratios (palsied / healthy at 5 / 10 / 20 deg) per direction and the pursuit gain of every
    ``<root>/<condition>/dynamics_<controller>/dynamics.json``, as the table on docs/clinic.md."""
    rows = ["| condition | controller | abducting | adducting | up | down | pursuit gain, 0.5 Hz | abducting check (Metz 1970) |",
            "|---|---|---|---|---|---|---|---|"]
    for c in DOC_CONDITIONS:
        for w, label in DOC_CONTROLLERS:
            f = Path(root) / c / f"dynamics_{w}" / "dynamics.json"
            if not f.exists():
                continue
            d = json.loads(f.read_text())
            cells = []
            for k in ("abducting", "adducting", "up", "down"):
                if k not in d["velocity_ratio"]:
                    cells.append("-")
                    continue
                miss = "" if all(r["reached"] for r in d["palsied"][k]) else " (not reached)"
                cells.append(" / ".join(_n(x, ".2f") for x in d["velocity_ratio"][k]) + miss)
            gain = _n(d["pursuit"]["palsied"]["gain"], ".3f") if d["pursuit"] else "-"
            rows.append(f"| [{c}](clinic/{c}/dynamics_{w}/report.md) | {label} | " + " | ".join(cells) +
                        f" | {gain} | {d.get('check', {}).get('result', '-')} |")
    return "\n".join(rows)
