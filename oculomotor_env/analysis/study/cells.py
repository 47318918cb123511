"""The OL/GL study of a designed sweep: ``oculomotor study CONFIG.yaml --out DIR [--qp]``.

A designed sweep (``training/sweeps/ol_gl_v2.yaml``) lists its cells, each with its own seeds and
budget, and keeps every finished trial in a store in the repository (:mod:`training.store`). This
module reads the store alone (no Tune folder, no retraining), so the study can be written on a
fresh clone at any point of a study that spans sessions, and writes ``DIR/study.json``,
``DIR/report.md`` and ``DIR/figures/``.

Analysis plan (the config's ``study:`` section; stated with the design, before any result):

* A trial counts when it is finished (in the store), reached its budget, and its final policy's
  success rate over the evaluation episodes is at least ``success_min`` (0.9). Others are listed,
  counted and left out of every estimate and contrast.
* Per cell and measure: the mean across the counted seeds (each seed one value: the mean over its
  evaluation episodes) and its 95% t interval (scipy.stats.t).
* OL - GL per layer pair (LR, MR) and phase (pre-saccadic, main course, post-saccadic fixation):
  a two-sided one-sample t-test against 0, Cohen's d.
* Contrasts (``contrasts``: pairs of cells): Welch's two-sided t-test, the difference of means,
  Hedges' g; when p >= 0.05, the smallest effect the design could have detected: the Cohen's d
  that a two-sided t-test of the two cells' seed counts detects with 80% power at the 5% level
  (noncentral t), and that d times the pooled SD, in the measure's unit.
* The QP (``--qp``): the paper's controller (constrained and not, and in the 2-D cells also with
  torsion left free) on each cell's env and evaluation seeds, beside the agents: deterministic,
  one value per cell.

Human references (``oculomotor_env/data/human_saccades.json``): the main sequence and Listing's
plane, each value with its source.
"""

from __future__ import annotations

import json
import math
import os
import sys
import time
from pathlib import Path

import numpy as np

from oculomotor_env.analysis.study.inputs import (MEASURES_VERSION, MUSCLES, PAPER_D, PHASE_NAMES, RULE_FIELD_DEG,
                                                 SILENT, STUDY_PHASES)
from oculomotor_env.analysis.study.stats import (_finite, hedges_g, minimal_detectable_effect, one_sample_two_sided,
                                                 t_interval, welch)

HUMAN_FILE = Path(__file__).resolve().parents[2] / "data" / "human_saccades.json"
CONCLUSION_FILE = "conclusion.md"  # hand-written, in the output folder; the report shows it at the top
DEFAULT_STUDY = {"success_min": 0.9, "alpha": 0.05, "power": 0.8, "contrasts": []}
OMG_KEYS = [f"omg_{mu}_{ph}" for mu in MUSCLES for ph in STUDY_PHASES]
FIELD_KEYS = [f"omg_{mu}_{k}" for mu in MUSCLES for k in ("on", "off", "on_minus_off")]
RULE_KEYS = [f"rule_{k}_{mu}" for k in ("omg", "on_minus_off", "share") for mu in MUSCLES]
CELL_KEYS = OMG_KEYS + FIELD_KEYS + RULE_KEYS + [
    "antagonist_peak", "antagonist_silenced", "antagonist_main_mean", "antagonist_pre_mean", "aph_slope_LR",
    "aph_slope_MR", "tertiary_torsion_deg", "torsion_sd_deg", "effort", "endpoint_error_deg", "success_rate",
    "peak_velocity_at_20deg", "duration_at_20deg", "main_sequence_slope", "skewness"]
CONTRAST_KEYS = ["omg_LR_fixation", "omg_MR_fixation", "omg_LR_saccade", "omg_MR_saccade", "omg_LR_pre", "omg_MR_pre",
                 "aph_slope_LR", "aph_slope_MR", "antagonist_silenced", "peak_velocity_at_20deg", "duration_at_20deg",
                 "skewness", "effort"]
LABELS = {
    "antagonist_peak": "antagonist peak innervation", "antagonist_silenced": "fraction of saccades with the antagonist silenced",
    "antagonist_main_mean": "antagonist mean innervation, main course", "antagonist_pre_mean":
    "antagonist mean innervation, before onset", "aph_slope_LR": "APH slope LR", "aph_slope_MR": "APH slope MR",
    "tertiary_torsion_deg": "mean |torsion| in tertiary gaze (deg)", "torsion_sd_deg": "torsion SD over fixations (deg)",
    "effort": "effort (sum of u^2 per episode)", "endpoint_error_deg": "endpoint error (deg)", "success_rate": "success rate",
    "peak_velocity_at_20deg": "peak velocity at 20 deg (deg/s)", "duration_at_20deg": "duration at 20 deg (ms)",
    "main_sequence_slope": "peak velocity slope (deg/s per deg)", "skewness": "skewness (acceleration / duration)"}
for _mu in MUSCLES:
    for _ph in STUDY_PHASES:
        LABELS[f"omg_{_mu}_{_ph}"] = f"OL − GL {_mu}, {PHASE_NAMES[_ph]}"
    LABELS.update({f"omg_{_mu}_on": f"OL − GL {_mu}, field of action", f"omg_{_mu}_off": f"OL − GL {_mu}, OFF side",
                   f"omg_{_mu}_on_minus_off": f"OL − GL {_mu}, field of action − OFF side"})
    LABELS.update({f"rule_omg_{_mu}": f"OL − GL {_mu} in its field, 5-30 deg (the paper's rule)",
                   f"rule_on_minus_off_{_mu}": f"OL − GL {_mu}, field minus OFF side, 5-30 deg",
                   f"rule_share_{_mu}": f"share of {_mu}'s field fixation samples with OL >= GL + 0.05"})
FIGURES = ("ol_minus_gl_by_phase.png", "ol_minus_gl_vs_gaze.png", "main_sequence.png", "listing.png",
           "antagonist.png", "aph_slope.png", "learning_curves.png")


# ------------------------------------------------------------------------------ inputs
def human_reference() -> dict:
    return json.loads(HUMAN_FILE.read_text())


def study_plan(spec: dict) -> dict:
    plan = {**DEFAULT_STUDY, **(spec.get("study") or {})}
    cells = list(spec.get("cells") or {})
    for a, b in plan["contrasts"]:
        if a not in cells or b not in cells:
            raise ValueError(f"study.contrasts: [{a}, {b}] names a cell that is not in cells ({', '.join(cells)})")
    if not 0 < float(plan["success_min"]) <= 1:
        raise ValueError(f"study.success_min = {plan['success_min']!r}; need (0, 1]")
    unknown = [k for k in plan.get("contrast_measures", []) if k not in CELL_KEYS]
    if unknown:
        raise ValueError(f"study.contrast_measures: unknown measure(s) {', '.join(unknown)}; allowed: {', '.join(CELL_KEYS)}")
    return plan


def fit_at(x, y, at: float) -> float | None:
    """A least-squares line through (x, y), read at ``at`` (None with < 2 distinct x)."""
    x, y = np.asarray([np.nan if v is None else v for v in x], float), np.asarray([np.nan if v is None else v for v in y], float)
    ok = np.isfinite(x) & np.isfinite(y)
    if ok.sum() < 2 or np.ptp(x[ok]) == 0:
        return None
    slope, icpt = np.polyfit(x[ok], y[ok], 1)
    return float(slope * at + icpt)


#: The field of action by gaze (deg, + abduction): LR's is abduction, MR's adduction; the OFF side is
#: the other. Bins at least FIELD_MIN_DEG into a side count.
FIELD_SIGN = {"LR": 1.0, "MR": -1.0}
FIELD_MIN_DEG = 10.0


def field_means(by_gaze: dict) -> dict:
    """From a trial's OL − GL per 5 deg gaze bin (``omg_by_gaze``): the unweighted mean over the bins
    at least :data:`FIELD_MIN_DEG` into each rectus's field of action (``omg_<mu>_on``) and into its
    OFF side (``omg_<mu>_off``), and their difference (``omg_<mu>_on_minus_off``)."""
    out = {}
    for mu, sign in FIELD_SIGN.items():
        on, off = [], []
        for g, vals in (by_gaze or {}).items():
            v = (vals or {}).get(mu)
            if v is None or not math.isfinite(v):
                continue
            x = sign * float(g)
            (on if x >= FIELD_MIN_DEG else off if x <= -FIELD_MIN_DEG else []).append(v)
        a = float(np.mean(on)) if on else None
        b = float(np.mean(off)) if off else None
        out[f"omg_{mu}_on"], out[f"omg_{mu}_off"] = a, b
        out[f"omg_{mu}_on_minus_off"] = a - b if a is not None and b is not None else None
    return out


def rule_means(by_gaze: dict, field=RULE_FIELD_DEG) -> dict:
    """The OL/GL study v3's primary measures from a trial's OL − GL per 5 deg gaze bin: the unweighted mean
    over the bins ``field`` deg into each rectus's field of action (``rule_omg_<mu>``: the contracting
    rectus's OL − GL, the paper's rule) and the same range on its OFF side, and their difference
    (``rule_on_minus_off_<mu>``)."""
    out = {}
    lo, hi = field
    for mu, sign in FIELD_SIGN.items():
        on, off = [], []
        for g, vals in (by_gaze or {}).items():
            v = (vals or {}).get(mu)
            if v is None or not math.isfinite(v):
                continue
            x = sign * float(g)
            if lo <= x <= hi:
                on.append(v)
            elif -hi <= x <= -lo:
                off.append(v)
        a = float(np.mean(on)) if on else None
        b = float(np.mean(off)) if off else None
        out[f"rule_omg_{mu}"] = a
        out[f"rule_on_minus_off_{mu}"] = a - b if a is not None and b is not None else None
    return out


def derived(measures: dict) -> dict:
    """Measures computed from the stored ones (no re-evaluation): the duration at 20 deg, OL − GL in each
    rectus's field of action and OFF side (:func:`field_means`) and the v3 primary measures (:func:`rule_means`)."""
    sacc = measures.get("saccades") or []
    return {"duration_at_20deg": fit_at([s["amplitude_deg"] for s in sacc], [s["duration_ms"] for s in sacc], 20.0),
            **field_means(measures.get("omg_by_gaze")), **rule_means(measures.get("omg_by_gaze"))}


def load_trials(spec: dict, episodes: int, seed: int, refresh: bool = False, progress: bool = True) -> list[dict]:
    """Every trial of the design: stored ones with their measures (re-measured from the stored weights
    when their measures are of another version or other evaluation episodes, or with ``refresh``)."""
    from training import store
    from training.sweep import resolve_trial, trial_configs, trial_name

    out = []
    for config in trial_configs(spec):
        name = trial_name(config)
        cell = resolve_trial(spec, config)
        t = {"name": name, "cell": config["cell"], "seed": config["seed"], "budget": cell["timesteps"],
             "task": cell["task"], "env_kwargs": cell["env_kwargs"], "stored": False}
        folder = Path(spec["store"]) / name
        if store.is_stored(spec["store"], name):
            rec = json.loads((folder / "measures.json").read_text())
            m, info = rec["measures"], rec["trial"]
            stale = (m.get("measures_version") != MEASURES_VERSION or m.get("episodes") != episodes
                     or m.get("seed") != seed)
            if (stale or refresh) and (folder / "model.zip").exists():
                if progress:
                    print(f"re-measuring {name} (stored measures: version {m.get('measures_version')}, "
                          f"{m.get('episodes')} episodes from seed {m.get('seed')})", file=sys.stderr)
                from oculomotor_env.analysis.study.inputs import evaluate_trial

                m = evaluate_trial(str(folder), episodes, seed)
                stale = False
            curve = json.loads((folder / "evaluations.json").read_text()) if (folder / "evaluations.json").exists() else []
            t.update(stored=True, folder=str(folder), measures={**m, **derived(m)}, stale=stale,
                     timesteps_done=info.get("timesteps_done"), stopped=info.get("stopped"),
                     train_wall_s=info.get("train_wall_s"),
                     evaluation_wall_s=info.get("evaluation_wall_s"), weights=info.get("weights_committed"),
                     code=info.get("code"), plant=info.get("plant"), curve=[{k: r.get(k) for k in ("timesteps", "success_rate",
                                                                           "endpoint_error_deg")} for r in curve])
        out.append(t)
    return out


def classify(trials: list[dict], success_min: float, eligibility: dict | None = None, qp: dict | None = None) -> None:
    """Each trial's status: missing (not yet run), stale (measures of another evaluation), short (below its
    budget, unless a plateau rule ended it), failed (success below success_min), ineligible (a declared
    eligibility bound missed: ``eligibility`` keys endpoint_max_deg, effort_max_qp_ratio against the
    constrained QP of ``qp`` on the trial's cell, antagonist_silenced_min; ``t["ineligible"]`` says which)
    or counted."""
    el = eligibility or {}
    for t in trials:
        if not t["stored"]:
            t["status"] = "missing"
        elif t.get("stale"):
            t["status"] = "stale"
        elif (t.get("timesteps_done") or 0) < t["budget"] and (t.get("stopped") or {}).get("reason") != "plateau":
            t["status"] = "short"
        elif (t["measures"].get("success_rate") or 0.0) < success_min:
            t["status"] = "failed"
        else:
            m, why = t["measures"], []
            if "endpoint_max_deg" in el and not (m.get("endpoint_error_deg") or math.inf) <= el["endpoint_max_deg"]:
                why.append(f"endpoint {m.get('endpoint_error_deg')} > {el['endpoint_max_deg']} deg")
            if "effort_max_qp_ratio" in el:
                q = ((qp or {}).get(t["cell"]) or {}).get("qp") or {}
                ratio = (m.get("effort") / q["effort"]) if m.get("effort") is not None and q.get("effort") else None
                t["effort_qp_ratio"] = ratio
                if ratio is None or ratio > el["effort_max_qp_ratio"]:
                    why.append(f"effort {ratio if ratio is None else round(ratio, 2)} x the QP's > {el['effort_max_qp_ratio']}")
            if "antagonist_silenced_min" in el and not (m.get("antagonist_silenced") or 0.0) >= el["antagonist_silenced_min"]:
                sil = m.get("antagonist_silenced")
                why.append(f"antagonist silenced in {sil if sil is None else round(sil, 2)} of saccades < "
                           f"{el['antagonist_silenced_min']}")
            t["ineligible"] = why
            t["status"] = "ineligible" if why else "counted"


def holm(pvalues: list[float | None]) -> list[float | None]:
    """Holm's step-down adjusted p values (family-wise error), None where a test has no p."""
    idx = [i for i, p in enumerate(pvalues) if p is not None and math.isfinite(p)]
    order = sorted(idx, key=lambda i: pvalues[i])
    adj: list[float | None] = [None] * len(pvalues)
    running, m = 0.0, len(idx)
    for rank, i in enumerate(order):
        running = max(running, min(1.0, (m - rank) * pvalues[i]))
        adj[i] = running
    return adj


#: The v3 primary measures by test name (study.primary.tests).
PRIMARY_MEASURES = {"rule_LR": "rule_omg_LR", "rule_MR": "rule_omg_MR",
                    "field_minus_off_LR": "rule_on_minus_off_LR", "field_minus_off_MR": "rule_on_minus_off_MR"}


def primary_tests(cells: dict, plan: dict) -> dict | None:
    """The declared primary tests (``study.primary``: cell, tests, correction holm): a two-sided one-sample
    t-test of each measure against 0 over the cell's counted agents, Holm-adjusted over the family."""
    pr = plan.get("primary")
    if not pr:
        return None
    c = cells[pr["cell"]]
    rows = []
    for name in pr["tests"]:
        key = PRIMARY_MEASURES[name]
        vals = [m.get(key) for m in c["measures_list"]]
        test = one_sample_two_sided(vals)
        rows.append({"test": name, "measure": key, "est": t_interval(vals), "p": test.get("p"), "t": test.get("t"),
                     "n": len(_finite(vals))})
    for row, a in zip(rows, holm([r["p"] for r in rows])):
        row["p_holm"] = a
        row["significant"] = a is not None and a < plan["alpha"]
    return {"cell": pr["cell"], "correction": pr.get("correction", "holm"), "alpha": plan["alpha"], "rows": rows}


# ------------------------------------------------------------------------------ estimates
def analyse(spec: dict, trials: list[dict], plan: dict) -> dict:
    """Per cell: seeds, estimates, tests against 0, by-gaze curves; the contrasts with power."""
    cells = {}
    for name in spec["cells"]:
        ts = [t for t in trials if t["cell"] == name]
        ok = [t for t in ts if t["status"] == "counted"]
        ms = [t["measures"] for t in ok]
        c = {"cell": name, "declared": len(ts), "stored": sum(t["stored"] for t in ts), "counted": len(ok),
             "failed": [t["name"] for t in ts if t["status"] == "failed"],
             "seeds": [t["seed"] for t in ok], "task": ts[0]["task"], "env_kwargs": ts[0]["env_kwargs"],
             "budget": ts[0]["budget"], "values": {k: [m.get(k) for m in ms] for k in CELL_KEYS},
             "est": {k: t_interval([m.get(k) for m in ms]) for k in CELL_KEYS}, "tests": {}, "by_gaze": {},
             "ineligible": {t["name"]: t["ineligible"] for t in ts if t["status"] == "ineligible"},
             "measures_list": ms}
        for k in OMG_KEYS + FIELD_KEYS:
            test = one_sample_two_sided(c["values"][k])
            n = len(_finite(c["values"][k]))
            d = minimal_detectable_effect(n, None, plan["alpha"], plan["power"]) if n >= 2 else None
            sd = c["est"][k]["sd"]
            test.update(mde_d=d, mde=d * sd if d is not None and sd is not None else None)
            c["tests"][k] = test
        centers = sorted({float(g) for m in ms for g in (m.get("omg_by_gaze") or {})})
        for g in centers:
            key = f"{g:g}"
            c["by_gaze"][key] = {mu: t_interval([((m.get("omg_by_gaze") or {}).get(key) or {}).get(mu) for m in ms])
                                 for mu in MUSCLES}
        cells[name] = c
    contrasts = []
    for a, b in plan["contrasts"]:
        for k in plan.get("contrast_measures", CONTRAST_KEYS):  # the config's list, else the OL/GL study's
            va, vb = cells[a]["values"][k], cells[b]["values"][k]
            xa, xb = _finite(va), _finite(vb)
            if xa.size == 0 or xb.size == 0:
                continue
            w = welch(va, vb)
            row = {"a": a, "b": b, "measure": k, "mean_a": float(xa.mean()), "mean_b": float(xb.mean()),
                   "n_a": int(xa.size), "n_b": int(xb.size), **w, "g": hedges_g(va, vb), "mde_d": None, "mde": None}
            if xa.size >= 2 and xb.size >= 2:
                row["mde_d"] = minimal_detectable_effect(int(xa.size), int(xb.size), plan["alpha"], plan["power"])
                pooled = math.sqrt(((xa.size - 1) * xa.var(ddof=1) + (xb.size - 1) * xb.var(ddof=1))
                                   / (xa.size + xb.size - 2))
                row["mde"] = row["mde_d"] * pooled
            contrasts.append(row)
    return {"cells": cells, "contrasts": contrasts, "primary": primary_tests(cells, plan)}


def qp_rows(spec: dict, episodes: int, seed: int, previous: dict | None = None, progress: bool = True) -> dict:
    """The QP on each cell's env: {cell: {policy: measures}}; rows of ``previous`` (an earlier study.json's
    ``qp``) with the same env, episodes, seed and measures version are reused."""
    from oculomotor_env.analysis.study.inputs import evaluate_trial
    from training.sweep import resolve_trial

    out = {}
    for name, c in spec["cells"].items():
        cell = resolve_trial(spec, {"cell": name, "seed": 0})
        policies = {"qp": ("qp", None), "qp-unconstrained": ("qp-unconstrained", None)}
        if cell["env_kwargs"].get("directions") == "2d":
            policies["qp-torsion-free"] = ("qp", {"torsion": "free"})
        out[name] = {}
        for label, (pol, ckw) in policies.items():
            old = ((previous or {}).get(name) or {}).get(label)
            if (old and old.get("env_kwargs") == cell["env_kwargs"] and old.get("episodes") == episodes
                    and old.get("seed") == seed and old.get("measures_version") == MEASURES_VERSION):
                out[name][label] = {**old, **derived(old)}  # derived measures may be newer than the cache
                continue
            if progress:
                print(f"{label} on {name}", file=sys.stderr)
            m = evaluate_trial(pol, episodes, seed, task=cell["task"], env_kwargs=cell["env_kwargs"],
                               controller_kwargs=ckw)
            out[name][label] = {**m, **derived(m), "env_kwargs": cell["env_kwargs"]}
    return out


# ------------------------------------------------------------------------------ the report
def _n(x, fmt="{:.3f}") -> str:
    return "n/a" if x is None or (isinstance(x, float) and not math.isfinite(x)) else fmt.format(x)


def _ci(est: dict, fmt="{:+.3f}") -> str:
    if est.get("mean") is None:
        return "n/a"
    s = fmt.format(est["mean"])
    if est.get("lo") is not None:
        s += f" [{fmt.format(est['lo'])}, {fmt.format(est['hi'])}]"
    return s + f" (n={est['n']})"


def _p(p) -> str:
    return "n/a" if p is None else ("< 0.001" if p < 0.001 else f"{p:.3f}")


def _fmt_for(key: str) -> str:
    if key.startswith("omg_") or key.startswith("aph_"):
        return "{:+.3f}"
    if key in ("peak_velocity_at_20deg", "duration_at_20deg", "main_sequence_slope", "effort"):
        return "{:.1f}"
    return "{:.3f}"


def headline(res: dict, plan: dict) -> list[str]:
    """Sentences generated from the numbers: what emerged per cell, what the contrasts found."""
    out = []
    for name, c in res["cells"].items():
        if not c["counted"]:
            out.append(f"**{name}**: no counted trial yet ({c['stored']} of {c['declared']} stored).")
            continue
        parts = []
        for mu in MUSCLES:
            e, t = c["est"][f"omg_{mu}_fixation"], c["tests"][f"omg_{mu}_fixation"]
            if e["mean"] is None:
                continue
            if t["p"] is None:
                parts.append(f"{mu} OL − GL in fixation {_ci(e)}: too few seeds for a test")
                continue
            if t["p"] < plan["alpha"]:
                word = "OL > GL" if e["mean"] > 0 else "OL < GL"
                extra = (f"; the paper's margin {PAPER_D:g} {'reached' if e['lo'] >= PAPER_D else 'not reached'}"
                         if e["mean"] > 0 else "")
            else:
                word = "no OL/GL difference detected"
                extra = f"; smallest detectable |mean| {_n(t.get('mde'), '{:.3f}')}"
            parts.append(f"{mu} {word} in fixation ({_ci(e)}, p {_p(t['p'])}{extra})")
        out.append(f"**{name}** ({c['counted']} seed{'s' if c['counted'] != 1 else ''}): " + "; ".join(parts) + ".")
    sig = [r for r in res["contrasts"] if r["p"] is not None and r["p"] < plan["alpha"]
           and r["measure"] in ("omg_LR_fixation", "omg_MR_fixation", "aph_slope_LR", "aph_slope_MR")]
    for r in sig:
        out.append(f"{r['a']} vs {r['b']}: {LABELS[r['measure']]} differs by {_n(r['diff'], '{:+.3f}')} "
                   f"(Welch p {_p(r['p'])}, g {_n(r['g'], '{:+.2f}')}).")
    return out


def primary_section(primary: dict | None, cells: dict, plan: dict) -> list[str]:
    """The declared primary tests with their Holm-adjusted p values, and the eligibility's exclusions."""
    if not primary:
        return []
    L = ["## Primary tests", "",
         f"Declared in the config before the first trial: on `{primary['cell']}`'s counted agents, each one "
         f"observation, a two-sided one-sample t-test against 0, {primary['correction'].capitalize()}'s correction "
         f"over the {len(primary['rows'])} tests (family-wise alpha {primary['alpha']:g}).", "",
         "| test | measure | n | mean [95% CI] | p | p (Holm) | result |", "|---|---|---|---|---|---|---|"]
    for r in primary["rows"]:
        e = r["est"]
        result = ("—" if r["p_holm"] is None else
                  ("significant: " + ("above" if (e["mean"] or 0) > 0 else "below") + " 0") if r["significant"]
                  else "not significant")
        if r["test"].startswith("rule_") and r["significant"] and (e["mean"] or 0) > 0:
            result += f"; the paper's margin {PAPER_D:g} {'reached' if e['mean'] >= PAPER_D else 'not reached'} in the mean"
        L.append(f"| {r['test']} | {LABELS.get(r['measure'], r['measure'])} | {r['n']} | {_ci(e)} | {_p(r['p'])} | "
                 f"{_p(r['p_holm'])} | {result} |")
    excluded = {name: why for c in cells.values() for name, why in c.get("ineligible", {}).items()}
    if plan.get("eligibility"):
        L += ["", f"Eligibility (declared): `{json.dumps(plan['eligibility'])}`. "
              + (f"Not counted for it: " + "; ".join(f"{n} ({', '.join(w)})" for n, w in excluded.items()) + "."
                 if excluded else "Every finished trial that succeeded met it.")]
    return L + [""]


def plant_line(stored: list[dict]) -> str:
    """Which plant the trials trained on: the parameter files they record, named where one is a packaged
    file of this checkout (by SHA-256), else their code commits."""
    import hashlib

    from oculomotor_env.params import default_params_path

    params_dir = default_params_path().parent
    packaged = {hashlib.sha256(f.read_bytes()).hexdigest(): f.name for f in sorted(params_dir.glob("plant_*.toml"))}
    recorded = [t.get("plant") for t in stored]
    if stored and all(recorded):
        shas = sorted({p["params_sha256"] or "?" for p in recorded})
        names = [f"`{packaged[h]}`" if h in packaged else f"a parameter file with SHA-256 {h[:12]} (not packaged here)"
                 for h in shas]
        models = sorted({p["plant_model_sha256"][:12] for p in recorded})
        return (f"Plant: every trial records its parameter file and compiled model: {', '.join(names)} "
                f"(model SHA-256 {', '.join(models)}).")
    commits = sorted({(t.get("code") or {}).get("commit") or "?" for t in stored})
    return ("Plant: not recorded by these trials; they were trained by the code of commit(s) "
            + ", ".join(c[:12] for c in commits) + ", whose `oculomotor_env/params/plant_default.toml` is their plant.")


def _git_lines(cwd: Path, *args: str) -> list[str]:
    import subprocess

    try:
        r = subprocess.run(["git", *args], cwd=cwd, capture_output=True, text=True, timeout=60)
    except (OSError, subprocess.SubprocessError):
        return []
    return r.stdout.splitlines() if r.returncode == 0 else []


def plan_precedence(config_path: str | Path, spec: dict) -> list[dict] | None:
    """From git: per cell, the first commit of the config that declares it and the first commit of
    any of its trials (the store's ``meta.json`` files), and whether the plan came first. None outside
    a git checkout or without a store."""
    if not spec.get("store"):
        return None
    cfg = Path(config_path).resolve()
    root = cfg.parent
    if not _git_lines(root, "rev-parse", "--show-toplevel"):
        return None
    rows = []
    for cell in spec["cells"]:
        declared = _git_lines(root, "log", "--reverse", "--format=%h %cI", "-S", f"  {cell}:", "--", cfg.name)
        first_trial = None
        store = Path(spec["store"])
        for d in sorted(store.glob(f"{cell}_seed*")) if store.exists() else []:
            added = _git_lines(root, "log", "--diff-filter=A", "--format=%h %cI", "--", str((d / "meta.json").resolve()))
            if added:
                h, t = added[-1].split()
                if first_trial is None or t < first_trial[1]:
                    first_trial = (h, t)
        plan = tuple(declared[0].split()) if declared else None
        rows.append({"cell": cell, "plan": plan, "first_trial": first_trial,
                     "precedes": None if plan is None or first_trial is None else plan[1] < first_trial[1]})
    return rows


def precedence_section(rows: list[dict] | None) -> list[str]:
    if not rows:
        return []
    L = ["## The plan before the trials (from git)", "",
         "For each cell, the first commit of the config that declares it and the first commit of any of its trials "
         "(commit times, UTC offsets as recorded).", "",
         "| cell | declared in | first trial committed in | plan first |", "|---|---|---|---|"]
    for r in rows:
        plan = f"{r['plan'][0]} ({r['plan'][1]})" if r["plan"] else "—"
        first = f"{r['first_trial'][0]} ({r['first_trial'][1]})" if r["first_trial"] else "no trial yet"
        ok = "—" if r["precedes"] is None else ("yes" if r["precedes"] else "**no**")
        L.append(f"| {r['cell']} | {plan} | {first} | {ok} |")
    return L + [""]


def report(spec: dict, trials: list[dict], res: dict, plan: dict, qp: dict, episodes: int, seed: int,
           config_path: str, links: dict, conclusion: str | None, human: dict) -> str:
    cells = res["cells"]
    counted = [t for t in trials if t["status"] == "counted"]
    stored = [t for t in trials if t["stored"]]
    train_s = sum(t.get("train_wall_s") or 0.0 for t in stored)
    eval_s = sum(t.get("evaluation_wall_s") or 0.0 for t in stored)
    steps = sum(t.get("timesteps_done") or 0 for t in stored)
    L = [f"# {plan.get('title', 'The OL/GL emergence study, version two')}", "",
         f"Generated by `oculomotor study {config_path} --out DIR` from the committed trials of "
         f"`{spec['store'] and Path(os.path.relpath(spec['store'])).as_posix()}` (design and analysis plan in the config's header). "
         f"Every trial's final policy was evaluated deterministically on reset seeds {seed}–{seed + episodes - 1} "
         f"({episodes} episodes, the trial's own env).", "", plant_line(stored), ""]
    L += ["## Conclusion", ""]
    L += [conclusion.strip() if conclusion else
          f"_No conclusion written yet: `{CONCLUSION_FILE}` beside this report holds it once the study is complete._", ""]
    L += ["## Headline numbers", ""] + [f"- {s}" for s in headline(res, plan)] + [""]
    L += primary_section(res.get("primary"), cells, plan)
    L += precedence_section(plan_precedence(config_path, spec))
    status = {s: sum(t["status"] == s for t in trials) for s in ("counted", "failed", "short", "stale", "missing",
                                                                 "ineligible")}
    L += ["## Design and status", "",
          f"{len(trials)} trials declared; {len(stored)} finished and committed; {status['counted']} counted "
          f"(budget reached and success ≥ {plan['success_min']:g}); {status['failed']} failed the success criterion; "
          + (f"{status['ineligible']} missed a declared eligibility bound; " if plan.get("eligibility") else "")
          + f"{status['missing']} not run yet."
          + (f" The study continues from the committed trials, on any clone: `oculomotor sweep {config_path} "
             "--num-cpus 2 --max-concurrent 2 --commit --resume`." if status["missing"] else ""), "",
          "| cell | what varies (env kwargs) | budget (steps) | seeds declared | finished | counted | failed |",
          "|---|---|---|---|---|---|---|"]
    for name, c in cells.items():
        kw = {k: v for k, v in c["env_kwargs"].items() if k not in (spec.get("env_kwargs") or {})
              or spec["env_kwargs"][k] != v}
        L.append(f"| {name} | `{json.dumps(kw) if kw else 'the common kwargs'}` | {c['budget']:,} | {c['declared']} | "
                 f"{c['stored']} | {c['counted']} | {', '.join(c['failed']) or '—'} |")
    L += ["", f"Common env kwargs: `{json.dumps({k: v for k, v in (spec.get('env_kwargs') or {}).items()})}`; "
          f"trainer `{json.dumps(spec.get('trainer'))}` (cells may override); algorithm {spec['algo']}, "
          f"hyperparameters `{Path(spec['hyperparams']).name if spec.get('hyperparams') else 'default'}`.", "",
          f"**Compute used**: {steps:,} env steps in {train_s / 3600:.2f} h of trainer wall time summed over the "
          f"trials (with k trials at a time on the machine, its wall time is about 1/k of that), plus "
          f"{eval_s / 60:.1f} min of final evaluations" + (f"; {steps / train_s:,.0f} env steps/s per trial" if train_s else "")
          + ".", ""]
    if links.get("learning_curves.png"):
        L += [f"![learning curves]({links['learning_curves.png']})", ""]
    # OL - GL by phase
    L += ["## OL − GL innervation by saccade phase", "",
          "Per seed the mean over its episodes, then across the counted seeds: mean [95% t interval] (n). Test: two-sided "
          "one-sample t-test against 0; d: Cohen's d; when p ≥ 0.05, MDE: the smallest |mean| the cell's seeds detect "
          f"with {plan['power']:.0%} power at the {plan['alpha']:g} level. Phases: pre-saccadic (steps decided before "
          "the onset), main course (decided at ≥ 20 deg/s between onset and offset), fixation after the offset.", "",
          "| cell | pair | phase | OL − GL | p | d | MDE | QP | QP unconstrained |", "|---|---|---|---|---|---|---|---|---|"]
    for name, c in cells.items():
        for mu in MUSCLES:
            for ph in STUDY_PHASES:
                k = f"omg_{mu}_{ph}"
                t = c["tests"][k]
                mde = _n(t.get("mde"), "{:.3f}") if t["p"] is not None and t["p"] >= plan["alpha"] else ""
                q = qp.get(name) or {}
                L.append(f"| {name} | {mu} | {PHASE_NAMES[ph]} | {_ci(c['est'][k])} | {_p(t['p'])} | "
                         f"{_n(t.get('d'), '{:+.2f}')} | {mde} | {_n((q.get('qp') or {}).get(k), '{:+.3f}')} | "
                         f"{_n((q.get('qp-unconstrained') or {}).get(k), '{:+.3f}')} |")
    if links.get("ol_minus_gl_by_phase.png"):
        L += ["", f"![OL − GL by phase]({links['ol_minus_gl_by_phase.png']})"]
    L += ["", "### By gaze (fixation after the saccade)", "",
          "Fixation samples in 5 deg bins of horizontal gaze (+ abduction of the right eye); per seed the bin mean, "
          "then across seeds.", ""]
    if links.get("ol_minus_gl_vs_gaze.png"):
        L += [f"![OL − GL by gaze]({links['ol_minus_gl_vs_gaze.png']})", ""]
    for name, c in cells.items():
        if not c["by_gaze"]:
            continue
        L += [f"**{name}**", "", "| gaze (deg) | LR | MR |", "|---|---|---|"]
        for g, b in sorted(c["by_gaze"].items(), key=lambda kv: float(kv[0])):
            L.append(f"| {g} | {_ci(b['LR'])} | {_ci(b['MR'])} |")
        L += [""]
    L += ["### Field of action against the OFF side (exploratory)", "",
          "Not in the analysis plan: added after the by-gaze tables above showed the sign of OL − GL turning with "
          "gaze. Per seed, the unweighted mean of OL − GL over the 5 deg fixation bins at least "
          f"{FIELD_MIN_DEG:g} deg into the rectus's field of action (LR: abduction; MR: adduction), over those at "
          f"least {FIELD_MIN_DEG:g} deg into its OFF side, and the difference; then across seeds, each tested "
          "against 0 (two-sided one-sample t, no correction for the added tests). The paper's controller holds "
          f"OL − GL at +{PAPER_D:g} on both sides (the QP column); the QP without that constraint minimises "
          "effort alone.", "",
          "| cell | pair | field of action | p | OFF side | p | field − OFF | p | QP field / OFF | QP unconstrained field / OFF |",
          "|---|---|---|---|---|---|---|---|---|---|"]
    for name, c in cells.items():
        q = (qp.get(name) or {}).get("qp") or {}
        qu = (qp.get(name) or {}).get("qp-unconstrained") or {}
        for mu in FIELD_SIGN:
            cols = []
            for k in ("on", "off", "on_minus_off"):
                key = f"omg_{mu}_{k}"
                cols += [_ci(c["est"][key]), _p(c["tests"][key]["p"])]
            L.append(f"| {name} | {mu} | " + " | ".join(cols) + f" | {_n(q.get(f'omg_{mu}_on'), '{:+.3f}')} / "
                     f"{_n(q.get(f'omg_{mu}_off'), '{:+.3f}')} | {_n(qu.get(f'omg_{mu}_on'), '{:+.3f}')} / "
                     f"{_n(qu.get(f'omg_{mu}_off'), '{:+.3f}')} |")
    L += [""]
    # contrasts
    L += ["## Contrasts", "",
          "Welch's two-sided t-test between two cells' counted seeds; diff = mean(a) − mean(b); g: Hedges' g. When "
          f"p ≥ {plan['alpha']:g}, MDE: the smallest difference the two cells' seed counts detect with "
          f"{plan['power']:.0%} power (Cohen's d, and d × pooled SD in the measure's unit).", "",
          "| a | b | measure | mean a | mean b | diff | p | g | MDE (d) | MDE |", "|---|---|---|---|---|---|---|---|---|---|"]
    for r in res["contrasts"]:
        f = _fmt_for(r["measure"])
        ns = r["p"] is not None and r["p"] >= plan["alpha"]
        label = LABELS[r["measure"]].replace("|", "\\|")  # a "|" in a label would split the table cell
        L.append(f"| {r['a']} ({r['n_a']}) | {r['b']} ({r['n_b']}) | {label} | {_n(r['mean_a'], f)} | "
                 f"{_n(r['mean_b'], f)} | {_n(r['diff'], f)} | {_p(r['p'])} | {_n(r['g'], '{:+.2f}')} | "
                 f"{_n(r['mde_d'], '{:.2f}') if ns else ''} | {_n(r['mde'], f.replace('+', '')) if ns else ''} |")
    if not res["contrasts"]:
        L.append("| — | — | no contrast has values yet | | | | | | | |")
    # antagonist
    L += ["", "## Antagonist use: reciprocal innervation or co-contraction", "",
          f"Saccades > 10 deg with a horizontal component; the antagonist is MR when abducting, LR when adducting. "
          f"Silenced: its peak innervation (GL or OL) in the main course below {SILENT:g}. Main / pre: its mean "
          "innervation (GL and OL averaged) in the main course and before the onset; a ratio well below 1 is reciprocal "
          "inhibition, near or above 1 co-contraction.", "",
          "| cell | fraction silenced | peak | mean, main course | mean, before onset | QP silenced | QP main / pre |",
          "|---|---|---|---|---|---|---|"]
    for name, c in cells.items():
        q = (qp.get(name) or {}).get("qp") or {}
        L.append(f"| {name} | {_ci(c['est']['antagonist_silenced'], '{:.2f}')} | {_ci(c['est']['antagonist_peak'], '{:.3f}')} | "
                 f"{_ci(c['est']['antagonist_main_mean'], '{:.3f}')} | {_ci(c['est']['antagonist_pre_mean'], '{:.3f}')} | "
                 f"{_n(q.get('antagonist_silenced'), '{:.2f}')} | {_n(q.get('antagonist_main_mean'), '{:.3f}')} / "
                 f"{_n(q.get('antagonist_pre_mean'), '{:.3f}')} |")
    if links.get("antagonist.png"):
        L += ["", f"![antagonist]({links['antagonist.png']})"]
    # main sequence
    ms = human.get("main_sequence", {})
    L += ["", "## Main sequence and velocity-profile skewness", "",
          "Per seed: lines through (amplitude, peak velocity) and (amplitude, duration) of its saccades, read at 20 deg; "
          "skewness: (time of peak speed − onset) / duration, averaged over its saccades. Human references in the figure: "
          + "; ".join(f"{v['label']} ({v['source']})" for v in [*ms.values(), *human.get("skewness", {}).values()])
          + ". No human duration-amplitude fit with numbers was found in the sources at hand, so the duration panel has "
          "no human reference.", "",
          "| cell | peak velocity at 20 deg (deg/s) | duration at 20 deg (ms) | skewness | QP: peak / duration / skewness |",
          "|---|---|---|---|---|"]
    for name, c in cells.items():
        q = (qp.get(name) or {}).get("qp") or {}
        L.append(f"| {name} | {_ci(c['est']['peak_velocity_at_20deg'], '{:.0f}')} | {_ci(c['est']['duration_at_20deg'], '{:.1f}')} | "
                 f"{_ci(c['est']['skewness'], '{:.3f}')} | {_n(q.get('peak_velocity_at_20deg'), '{:.0f}')} / "
                 f"{_n(q.get('duration_at_20deg'), '{:.1f}')} / {_n(q.get('skewness'), '{:.3f}')} |")
    noise = [r for r in res["contrasts"] if r["measure"] in ("peak_velocity_at_20deg", "duration_at_20deg", "skewness")
             and "noise" in (r["a"], r["b"])]
    if noise:
        L += ["", "Signal-dependent noise hypothesis (Harris & Wolpert 1998: noise proportional to the command favours "
              "the saccade shapes humans make): the noise cell against the baseline, "
              + "; ".join(f"{LABELS[r['measure']]} {_n(r['diff'], _fmt_for(r['measure']))} (p {_p(r['p'])})" for r in noise) + "."]
    if links.get("main_sequence.png"):
        L += ["", f"![main sequence]({links['main_sequence.png']})"]
    # Listing
    lp = human.get("listing_plane", {})
    L += ["", "## Listing's law in 2-D saccades (torsion left free)", "",
          "Torsion of the held eye positions: one mean per episode's post-saccadic fixation; per seed the SD over its "
          "episodes; and the mean |torsion| over fixation samples in tertiary gaze (|horizontal| and |vertical| ≥ 10 deg). "
          "Beside: the QP in Listing mode (it tracks Listing's-law torsion) and with torsion left free"
          + (f"; human Listing's plane thickness: {lp.get('label')} ({lp.get('source')})" if lp else "") + ".", "",
          "| cell | torsion SD (deg) | mean abs torsion, tertiary (deg) | QP Listing: SD / tertiary | QP torsion free: SD / tertiary |",
          "|---|---|---|---|---|"]
    for name, c in cells.items():
        if c["env_kwargs"].get("directions") != "2d":
            continue
        q = qp.get(name) or {}
        ql, qf = q.get("qp") or {}, q.get("qp-torsion-free") or {}
        L.append(f"| {name} | {_ci(c['est']['torsion_sd_deg'], '{:.3f}')} | {_ci(c['est']['tertiary_torsion_deg'], '{:.3f}')} | "
                 f"{_n(ql.get('torsion_sd_deg'))} / {_n(ql.get('tertiary_torsion_deg'))} | "
                 f"{_n(qf.get('torsion_sd_deg'))} / {_n(qf.get('tertiary_torsion_deg'))} |")
    if links.get("listing.png"):
        L += ["", f"![Listing]({links['listing.png']})"]
    # APH
    L += ["", "## APH slope", "",
          "Per seed: the least-squares slope of the pulley's anteroposterior position against its insertion's over the "
          "fixation samples (the coordinated-control postulate, Demer 2003: near 1; the physiology target ≥ 0.5).", "",
          "| cell | LR | MR | QP LR / MR |", "|---|---|---|---|"]
    for name, c in cells.items():
        q = (qp.get(name) or {}).get("qp") or {}
        L.append(f"| {name} | {_ci(c['est']['aph_slope_LR'])} | {_ci(c['est']['aph_slope_MR'])} | "
                 f"{_n(q.get('aph_slope_LR'), '{:+.3f}')} / {_n(q.get('aph_slope_MR'), '{:+.3f}')} |")
    if links.get("aph_slope.png"):
        L += ["", f"![APH slope]({links['aph_slope.png']})"]
    # accuracy
    L += ["", "## Accuracy and effort", "", "| cell | success rate | endpoint error (deg) | effort | QP: success / endpoint / effort |",
          "|---|---|---|---|---|"]
    for name, c in cells.items():
        q = (qp.get(name) or {}).get("qp") or {}
        L.append(f"| {name} | {_ci(c['est']['success_rate'], '{:.2f}')} | {_ci(c['est']['endpoint_error_deg'], '{:.3f}')} | "
                 f"{_ci(c['est']['effort'], '{:.1f}')} | {_n(q.get('success_rate'), '{:.2f}')} / "
                 f"{_n(q.get('endpoint_error_deg'))} / {_n(q.get('effort'), '{:.1f}')} |")
    # trials
    L += ["", "## Trials", "", "Every trial, counted or not (the ones not counted are reported here, with the paper's rule measure: "
          "the contracting rectus's OL − GL in fixation in its field of action, 5-30 deg).", "",
          "| trial | status | steps (stopped at) | success | endpoint (deg) | effort | antagonist silenced | OL − GL LR / MR in its field | "
          "trainer wall (min) | reproduce |", "|---|---|---|---|---|---|---|---|---|---|"]
    for t in trials:
        m = t.get("measures") or {}
        why = (t.get("stopped") or {}).get("reason")
        steps = _n(t.get("timesteps_done"), "{:,}") + (f" ({why})" if why else "")
        L.append(f"| {t['name']} | {t['status']} | {steps} | {_n(m.get('success_rate'), '{:.2f}')} | "
                 f"{_n(m.get('endpoint_error_deg'))} | {_n(m.get('effort'), '{:.1f}')} | {_n(m.get('antagonist_silenced'), '{:.2f}')} | "
                 f"{_n(m.get('rule_omg_LR'), '{:+.3f}')} / {_n(m.get('rule_omg_MR'), '{:+.3f}')} | "
                 f"{_n((t.get('train_wall_s') or 0) / 60 if t['stored'] else None, '{:.1f}')} | "
                 f"`oculomotor sweep {config_path} --only {t['name']} --out runs/reproduce` |")
    L += ["", "Stopped at: the trainer's convergence rule (plateau) or the step cap (cap), where the trial had a rule. "
          "Statuses: counted; failed (success below the criterion: reported, left out of every estimate); short "
          "(below its budget); stale (stored measures of another evaluation, no weights to re-measure); missing (not run yet).", ""]
    return "\n".join(L)


# ------------------------------------------------------------------------------ figures
def _bars(est: list[dict]) -> tuple[list, list]:
    """Bar heights (NaN without a mean) and asymmetric error bars (0 without an interval) of estimates."""
    y = [e["mean"] if e["mean"] is not None else np.nan for e in est]
    err = [[e["mean"] - e["lo"] if e["lo"] is not None else 0 for e in est],
           [e["hi"] - e["mean"] if e["hi"] is not None else 0 for e in est]]
    return y, err


def figures(spec: dict, trials: list[dict], res: dict, qp: dict, human: dict, out_dir: Path) -> dict:
    from oculomotor_env.analysis.study.report import _pyplot_agg, _save

    plt = _pyplot_agg()
    out_dir.mkdir(parents=True, exist_ok=True)
    cells = res["cells"]
    names = list(cells)
    paths = {}
    colors = {n: f"C{i}" for i, n in enumerate(names)}

    # OL - GL by phase
    fig, axes = plt.subplots(1, 2, figsize=(11, 3.8), sharey=True)
    width = 0.8 / max(1, len(names))
    for ax, mu in zip(axes, MUSCLES):
        for i, n in enumerate(names):
            est = [cells[n]["est"][f"omg_{mu}_{ph}"] for ph in STUDY_PHASES]
            x = np.arange(len(STUDY_PHASES)) + (i - (len(names) - 1) / 2) * width
            y, err = _bars(est)
            ax.bar(x, y, width=width, yerr=err, capsize=2, color=colors[n], label=n)
            q = (qp.get(n) or {}).get("qp") or {}
            qy = [q.get(f"omg_{mu}_{ph}") for ph in STUDY_PHASES]
            ax.plot(x, [np.nan if v is None else v for v in qy], "k_", ms=8, mew=2)
        ax.axhline(0, color="0.4", lw=0.8)
        ax.axhline(PAPER_D, color="0.4", lw=0.8, ls=":")
        ax.set_xticks(np.arange(len(STUDY_PHASES)), [PHASE_NAMES[p] for p in STUDY_PHASES])
        ax.set(title=f"{mu}: OL − GL (bars: agents, 95% CI; black: QP; dotted: 0.05)")
    axes[0].set_ylabel("OL − GL innervation")
    axes[0].legend(fontsize=7)
    fig.tight_layout()
    paths["ol_minus_gl_by_phase.png"] = _save(fig, out_dir / "ol_minus_gl_by_phase.png")
    plt.close(fig)

    # by gaze
    fig, axes = plt.subplots(1, 2, figsize=(11, 3.8), sharey=True)
    for ax, mu in zip(axes, MUSCLES):
        for n in names:
            bg = cells[n]["by_gaze"]
            xs = sorted((float(k) for k in bg if bg[k][mu]["mean"] is not None))
            if not xs:
                continue
            ax.plot(xs, [bg[f"{v:g}"][mu]["mean"] for v in xs], "-o", ms=3, color=colors[n], label=n)
            lo = [bg[f"{v:g}"][mu]["lo"] for v in xs]
            if all(v is not None for v in lo):
                ax.fill_between(xs, lo, [bg[f"{v:g}"][mu]["hi"] for v in xs], color=colors[n], alpha=0.15, lw=0)
        ax.axhline(0, color="0.4", lw=0.8)
        ax.set(xlabel="horizontal gaze (deg, + abduction)", title=f"{mu}: OL − GL at fixation")
    axes[0].set_ylabel("OL − GL innervation")
    axes[0].legend(fontsize=7)
    fig.tight_layout()
    paths["ol_minus_gl_vs_gaze.png"] = _save(fig, out_dir / "ol_minus_gl_vs_gaze.png")
    plt.close(fig)

    # main sequence
    fig, axes = plt.subplots(1, 3, figsize=(13, 3.8))
    for n in names:
        sacc = [s for t in trials if t["cell"] == n and t["status"] == "counted" for s in t["measures"].get("saccades") or []]
        if not sacc:
            continue
        a = np.array([s["amplitude_deg"] for s in sacc], float)
        for ax, key in zip(axes, ("peak_velocity_deg_s", "duration_ms", "skewness")):
            y = np.array([np.nan if s.get(key) is None else s[key] for s in sacc], float)
            ax.plot(a, y, ".", ms=3, alpha=0.4, color=colors[n], label=n)
    for ref in [*human.get("main_sequence", {}).values(), *human.get("skewness", {}).values()]:
        ax = axes[{"peak_velocity_deg_s": 0, "duration_ms": 1, "skewness": 2}[ref["measure"]]]
        pts = ref["points"]
        ax.errorbar([p[0] for p in pts], [p[1] for p in pts], yerr=[p[2] for p in pts], fmt="ks", ms=4, capsize=3,
                    label=ref["short"])
    axes[0].set(xlabel="amplitude (deg)", ylabel="peak velocity (deg/s)", title="peak velocity")
    axes[1].set(xlabel="amplitude (deg)", ylabel="duration (ms)", title="duration (20 deg/s threshold)")
    axes[2].set(xlabel="amplitude (deg)", ylabel="(t_peak − onset) / duration", title="skewness", ylim=(0, 1))
    axes[2].axhline(0.5, color="0.5", lw=0.8, ls=":")
    axes[0].legend(fontsize=6)
    fig.tight_layout()
    paths["main_sequence.png"] = _save(fig, out_dir / "main_sequence.png")
    plt.close(fig)

    # Listing: torsion of held positions, learned vs QP, in the 2-D cells
    two_d = [n for n in names if cells[n]["env_kwargs"].get("directions") == "2d"]
    if two_d:
        n = two_d[0]
        panels = [("agents (counted seeds)", [p for t in trials if t["cell"] == n and t["status"] == "counted"
                                             for p in t["measures"].get("fixations_hvt_deg") or [] if p])]
        for label in ("qp", "qp-torsion-free"):
            q = (qp.get(n) or {}).get(label)
            if q:
                panels.append((label, [p for p in q.get("fixations_hvt_deg") or [] if p]))
        fig, axes = plt.subplots(1, len(panels), figsize=(4.2 * len(panels), 3.8), squeeze=False)
        vals = [abs(p[2]) for _, pts in panels for p in pts]
        vmax = max(vals) if vals else 1.0
        for ax, (label, pts) in zip(axes[0], panels):
            if pts:
                sc = ax.scatter([p[0] for p in pts], [p[1] for p in pts], c=[p[2] for p in pts], cmap="coolwarm",
                                vmin=-vmax, vmax=vmax, s=12)
            ax.set(xlabel="horizontal (deg)", ylabel="vertical (deg)", title=f"{n}: {label}", aspect="equal")
        if vals:
            fig.colorbar(sc, ax=axes[0].tolist(), label="torsion (deg)")
        paths["listing.png"] = _save(fig, out_dir / "listing.png")
        plt.close(fig)

    # antagonist
    fig, axes = plt.subplots(1, 2, figsize=(10, 3.6))
    for ax, key in zip(axes, ("antagonist_silenced", "antagonist_main_mean")):
        est = [cells[n]["est"][key] for n in names]
        y, err = _bars(est)
        ax.bar(np.arange(len(names)), y, yerr=err, capsize=3, color=[colors[n] for n in names])
        qy = [((qp.get(n) or {}).get("qp") or {}).get(key) for n in names]
        ax.plot(np.arange(len(names)), [np.nan if v is None else v for v in qy], "k_", ms=14, mew=2)
        if key == "antagonist_main_mean":
            pre = [cells[n]["est"]["antagonist_pre_mean"]["mean"] for n in names]
            ax.plot(np.arange(len(names)), [np.nan if v is None else v for v in pre], "v", color="0.3",
                    label="before onset")
            ax.legend(fontsize=7)
        ax.set_xticks(np.arange(len(names)), names, rotation=25, ha="right", fontsize=7)
        ax.set(title=LABELS[key] + " (black: QP)")
    fig.tight_layout()
    paths["antagonist.png"] = _save(fig, out_dir / "antagonist.png")
    plt.close(fig)

    # APH slope
    fig, ax = plt.subplots(figsize=(max(5, 1.1 * len(names) + 2), 3.6))
    for k, mu in enumerate(MUSCLES):
        est = [cells[n]["est"][f"aph_slope_{mu}"] for n in names]
        x = np.arange(len(names)) + (k - 0.5) * 0.35
        y, err = _bars(est)
        ax.bar(x, y, width=0.35, yerr=err, capsize=3, label=mu)
    ax.axhline(1.0, color="0.4", lw=0.8, ls="--")
    ax.axhline(0.5, color="0.4", lw=0.8, ls=":")
    ax.set_xticks(np.arange(len(names)), names, rotation=25, ha="right", fontsize=7)
    ax.set(ylabel="pulley AP / insertion AP slope", title="APH slope (dashed: 1; dotted: target 0.5)")
    ax.legend(fontsize=7)
    fig.tight_layout()
    paths["aph_slope.png"] = _save(fig, out_dir / "aph_slope.png")
    plt.close(fig)

    # learning curves
    fig, axes = plt.subplots(1, 2, figsize=(11, 3.6))
    for t in trials:
        if not t.get("curve"):
            continue
        x = [r["timesteps"] for r in t["curve"]]
        axes[0].plot(x, [r["success_rate"] for r in t["curve"]], color=colors[t["cell"]], lw=0.8, alpha=0.7)
        axes[1].semilogy(x, [r["endpoint_error_deg"] for r in t["curve"]], color=colors[t["cell"]], lw=0.8, alpha=0.7)
    for n in names:
        axes[0].plot([], [], color=colors[n], label=n)
    axes[0].axhline(res.get("success_min", 0.9), color="0.4", lw=0.8, ls=":")
    axes[0].set(xlabel="env steps", ylabel="success (20 episodes)", title="learning curves: success")
    axes[1].set(xlabel="env steps", ylabel="endpoint error (deg)", title="learning curves: endpoint error")
    axes[0].legend(fontsize=7)
    fig.tight_layout()
    paths["learning_curves.png"] = _save(fig, out_dir / "learning_curves.png")
    plt.close(fig)
    return paths


# ------------------------------------------------------------------------------ the command
def study_design(config: str | Path, out: str | Path, episodes: int | None = None, seed: int | None = None,
                 qp: bool = False, refresh: bool = False, progress: bool = True, make_figures: bool = True) -> dict:
    """Write the study of a designed sweep (``cells:`` and ``store:``) from its store alone."""
    from oculomotor_env.analysis.evaluate import jsonable
    from oculomotor_env.analysis.study.report import write_text
    from training.sweep import load_config

    spec = load_config(config)
    if "cells" not in spec or not spec.get("store"):
        raise ValueError(f"{config}: not a designed sweep (needs cells: and store:); for a sweep's Tune folder "
                         "pass the folder instead")
    plan = study_plan(spec)
    ev = spec.get("evaluation") or {}
    episodes = int(episodes if episodes is not None else ev.get("episodes", 50))
    seed = int(seed if seed is not None else ev.get("seed", 100_000))
    out = Path(out)
    out.mkdir(parents=True, exist_ok=True)
    t0 = time.time()
    trials = load_trials(spec, episodes, seed, refresh=refresh, progress=progress)
    previous = None
    if (out / "study.json").exists():
        try:
            previous = json.loads((out / "study.json").read_text()).get("qp")
        except (OSError, ValueError):
            previous = None
    qp_res = qp_rows(spec, episodes, seed, previous, progress) if qp else (previous or {})
    if plan.get("eligibility") and not qp_res:
        raise ValueError(f"{config}: its eligibility compares each agent's effort with the QP's; run with --qp")
    classify(trials, float(plan["success_min"]), plan.get("eligibility"), qp_res)
    res = analyse(spec, trials, plan)
    res["success_min"] = float(plan["success_min"])
    human = human_reference()
    paths = figures(spec, trials, res, qp_res, human, out / "figures") if make_figures else {}
    links = {k: Path(os.path.relpath(p, out)).as_posix() for k, p in paths.items()}
    conclusion = (out / CONCLUSION_FILE).read_text() if (out / CONCLUSION_FILE).exists() else None
    text = report(spec, trials, res, plan, qp_res, episodes, seed, str(config), links, conclusion, human)
    write_text(out / "report.md", text)
    data = {"config": str(config), "design": {k: spec[k] for k in ("name", "algo", "timesteps", "cells", "env_kwargs",
                                                                    "trainer", "evaluation") if k in spec},
            "plan": plan, "episodes": episodes, "seed": seed,
            "trials": [{k: v for k, v in t.items() if k != "folder"} for t in trials],
            "cells": {k: {kk: vv for kk, vv in c.items() if kk != "measures_list"} for k, c in res["cells"].items()},
            "contrasts": res["contrasts"], "primary": res.get("primary"), "qp": qp_res, "study_wall_s": time.time() - t0}
    write_text(out / "study.json", json.dumps(jsonable(data), indent=1))
    return {"report": out / "report.md", "figures": list(paths.values()), "cells": res["cells"],
            "contrasts": res["contrasts"], "trials": trials}
