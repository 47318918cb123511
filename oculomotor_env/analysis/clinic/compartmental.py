"""The seed paper's clinical question: do saccades and pursuit tell a compartmental LR palsy from a
partial whole-muscle LR palsy? ``oculomotor compartmental-palsy --out DIR``.

The seed's discussion (Wei, Mutawak & Demer) ends: the dynamics of saccades and smooth pursuit "might
someday allow clinicians to distinguish the relatively common compartmental palsy from partial
complete palsy". This asks it of the plant, in the ``lr_compartments`` variant (the LR split into a
superior and an inferior compartment, each with its GL and OL strand and its own innervation).

**The two palsies, matched.** In the right eye:

* *compartmental*: the superior compartment without drive (both layers; ``force_gain`` 0), the
  inferior intact: Clark & Demer 2014's superior compartment LR palsy;
* *whole-muscle partial*: every LR strand at active force x ``g``, with ``g`` solved
  (:func:`scipy.optimize.brentq`) so that its static esodeviation equals the compartmental palsy's at
  the matching position, the healthy left eye fixing (the primary deviation of the Hess chart).

Two matching positions: primary position, as the seed's question is put, and 15 deg into the LR's field
of action (abduction), where a clinician measures an abducens palsy. Both are reported.

**What is compared** (each palsy against the healthy plant of the same parameters):

* static: the 9-position Hess chart with the healthy eye fixing (eso, hyper, excyclo deg);
* saccades of the QP on the palsied plant (the controller adapted to the condition, as the clinic's
  dynamics page): abducting and adducting 5, 10 and 20 deg through primary position (peak velocity,
  duration, post-saccadic drift, the vertical excursion of a horizontal saccade), upward and downward;
* pursuit gain at 0.5 Hz, 10 deg (the QP).

**Parameter uncertainty.** The compartments' force split and the insertion width are estimates
(``[compartments.LR]``): the question is answered at the packaged values and at the ends of their
plausible ranges, one parameter at a time (:data:`UNCERTAINTY`). Each difference (compartmental minus
whole-muscle) is reported at the packaged values with the range over those plants: a range over
parameter uncertainty, not a statistical interval (the plant is deterministic).

**Separable**, stated before measuring: a measure tells the two apart if its difference has the same
sign on every plant of the range and exceeds what a clinic resolves: 1 deg of static deviation (the
Hess screen's and the cover test's resolution is about 1-2 PD, roughly 1 deg: Pihlblad & Demer 2014
report Hess hypertropias from 2 PD), 10% of peak velocity (the saccade main sequence's spread between
healthy subjects is of that order: Collewijn, Erkelens & Steinman 1988), 0.05 of pursuit gain.
"""

from __future__ import annotations

import json
import math
from pathlib import Path

import numpy as np

VARIANT = "lr_compartments"
MATCH_POSITIONS = {"primary": (0.0, 0.0), "abduction_15": (15.0, 0.0)}
#: The plants of the range: (label, parameter overrides); the first is the packaged one.
UNCERTAINTY = (
    ("packaged (superior 0.5, width 9.2 mm)", {}),
    ("superior fraction 0.4", {"compartments.LR.superior_fraction": 0.4}),
    ("superior fraction 0.6", {"compartments.LR.superior_fraction": 0.6}),
    ("insertion width 8.4 mm", {"compartments.LR.insertion_width": 8.4}),
    ("insertion width 10.5 mm", {"compartments.LR.insertion_width": 10.5}),
)
#: What a clinic resolves (module docstring), per kind of measure.
RESOLUTION = {"deg": 1.0, "velocity_ratio": 0.10, "gain": 0.05}
HESS_POSITIONS = tuple((h, v) for v in (15.0, 0.0, -15.0) for h in (-15.0, 0.0, 15.0))

__all__ = ["compartmental_question", "static_deviation", "matched_gain", "format_report", "UNCERTAINTY"]


def _compartment_palsy():
    """The named superior compartment LR palsy of ``conditions.toml`` (one place for its definition)."""
    from oculomotor_env.conditions import resolve_conditions

    return resolve_conditions("lr_superior_compartment_palsy")[0]


def _whole_palsy(g: float):
    from oculomotor_env.conditions import Condition

    return Condition(f"lr_palsy_x{g:.3f}", ("LR",), float(g), description="every LR strand at active force x g")


def static_deviation(condition, position, overrides=None) -> dict:
    """The right eye's deviation with ``condition`` at ``position`` ((h, v) deg), the healthy left eye fixing."""
    from oculomotor_env.analysis.clinic.hess import _deviation, _Eye, _solve_command

    fixing, other = _Eye("L", None, None, VARIANT, overrides), _Eye("R", condition, None, VARIANT, overrides)
    c, reached, _ = _solve_command(fixing, position)
    direction, torsion, _ = other.hold(c)
    return _deviation("R", direction, torsion, position, other.healthy_command(position)[2])


def matched_gain(eso_deg: float, position, overrides=None) -> float:
    """The whole-LR force gain whose static esodeviation at ``position`` is ``eso_deg`` (brentq on [0, 1]);
    NaN when no gain reaches it (a deviation beyond the complete palsy's)."""
    from scipy.optimize import brentq

    def miss(g):
        return static_deviation(_whole_palsy(g), position, overrides)["eso_deg"] - eso_deg

    lo, hi = miss(0.0), miss(1.0)
    if lo * hi > 0:
        return float("nan")
    return float(brentq(miss, 0.0, 1.0, xtol=1e-3, maxiter=30))


def _saccade_measures(condition, overrides) -> dict:
    from oculomotor_env.analysis.clinic.dynamics import saccade_dynamics

    return saccade_dynamics(condition, "qp", vertical=True,
                            env_kwargs={"variant": VARIANT, "plant_overrides": dict(overrides) or None})


def _pursuit_gain(condition, overrides) -> float:
    from oculomotor_env.analysis.pursuit import frequency_response

    kw = {"variant": VARIANT, "condition": condition, "plant_overrides": dict(overrides) or None}
    return float(frequency_response((0.5,), 10.0, policy="qp", env_kwargs=kw)[0]["gain"])


def _hess(condition, overrides) -> list[dict]:
    return [{"target_deg": list(p), **{k: v for k, v in static_deviation(condition, p, overrides).items()
                                       if k in ("eso_deg", "hyper_deg", "excyclo_deg")}} for p in HESS_POSITIONS]


def _profile(condition, overrides, healthy: dict | None) -> dict:
    """Every measure of one plant (``condition`` None: healthy); ratios against ``healthy``'s saccades."""
    sacc = _saccade_measures(condition, overrides)
    out = {"hess": _hess(condition, overrides) if condition is not None else None,
           "saccades": sacc, "pursuit_gain_0p5hz": _pursuit_gain(condition, overrides)}
    if healthy is not None:
        out["velocity_ratio"] = {k: [p["peak_velocity_deg_s"] / h["peak_velocity_deg_s"]
                                     for p, h in zip(sacc[k], healthy["saccades"][k])] for k in sacc}
    return out


def _measures(profile: dict) -> dict:
    """The compared numbers of one palsied profile: name -> (value, kind)."""
    hess = {tuple(r["target_deg"]): r for r in profile["hess"]}
    out = {}
    for pos, label in (((0.0, 0.0), "primary"), ((15.0, 0.0), "15 deg abduction"), ((15.0, 15.0), "15 deg up-abducted"),
                       ((15.0, -15.0), "15 deg down-abducted")):
        for k, name in (("eso_deg", "esodeviation"), ("hyper_deg", "hyperdeviation"), ("excyclo_deg", "excyclodeviation")):
            out[f"{name}, {label} (deg)"] = (hess[pos][k], "deg")
    s, vr = profile["saccades"], profile["velocity_ratio"]
    for i, a in enumerate(r["amplitude_deg"] for r in s["abducting"]):
        out[f"abducting {a:g} deg saccade: peak velocity / healthy"] = (vr["abducting"][i], "velocity_ratio")
    for k in ("adducting", "up", "down"):
        out[f"{k} 20 deg saccade: peak velocity / healthy"] = (vr[k][-1], "velocity_ratio")
    ab = s["abducting"][-1]
    out["abducting 20 deg saccade: duration (ms)"] = (ab["duration_ms"], "ms")
    out["abducting 20 deg saccade: post-saccadic drift (deg)"] = (ab["drift_deg"], "deg")
    out["abducting 20 deg saccade: vertical excursion (deg)"] = (ab["across_deviation_deg"], "deg")
    out["pursuit gain, 0.5 Hz 10 deg"] = (profile["pursuit_gain_0p5hz"], "gain")
    return out


def compartmental_question(out=None, uncertainty=UNCERTAINTY, match_positions=MATCH_POSITIONS, progress=None) -> dict:
    """The answer (module docstring): per plant of ``uncertainty`` and per matching position, the matched
    gain and both palsies' measures; per measure, the difference at the packaged plant, its range and
    whether it separates. With ``out``: compartmental.json, report.md and the figures there."""
    from oculomotor_env.analysis.evaluate import jsonable

    plants = []
    for label, overrides in uncertainty:
        healthy = _profile(None, overrides, None)
        comp = _profile(_compartment_palsy(), overrides, healthy)
        if progress:
            progress(f"{label}: compartmental")
        matches = {}
        for where, pos in match_positions.items():
            hess = {tuple(r["target_deg"]): r for r in comp["hess"]}
            eso = hess[tuple(float(x) for x in pos)]["eso_deg"] if tuple(float(x) for x in pos) in hess else \
                static_deviation(_compartment_palsy(), pos, overrides)["eso_deg"]
            g = matched_gain(eso, pos, overrides)
            whole = _profile(_whole_palsy(g), overrides, healthy) if math.isfinite(g) else None
            matches[where] = {"position_deg": list(pos), "compartmental_eso_deg": eso, "matched_gain": g, "whole": whole}
            if progress:
                progress(f"{label}: whole-muscle matched at {where}")
        plants.append({"label": label, "overrides": dict(overrides), "healthy": healthy, "compartmental": comp,
                       "matches": matches})
    result = {"variant": VARIANT, "resolution": RESOLUTION, "plants": plants,
              "comparison": {w: _compare(plants, w) for w in match_positions}}
    result = jsonable(result)
    if out is not None:
        o = Path(out)
        o.mkdir(parents=True, exist_ok=True)
        (o / "compartmental.json").write_text(json.dumps(result, indent=1) + "\n")
        (o / "report.md").write_text(format_report(result))
        _figures(result, o)
    return result


def _compare(plants: list[dict], where: str) -> list[dict]:
    rows = {}
    for p in plants:
        whole = p["matches"][where]["whole"]
        if whole is None:
            continue
        mc, mw = _measures(p["compartmental"]), _measures(whole)
        for name, (vc, kind) in mc.items():
            rows.setdefault(name, {"measure": name, "kind": kind, "compartmental": [], "whole": [], "difference": []})
            rows[name]["compartmental"].append(vc)
            rows[name]["whole"].append(mw[name][0])
            rows[name]["difference"].append(vc - mw[name][0])
    out = []
    for r in rows.values():
        d = np.array(r["difference"], dtype=float)
        res = RESOLUTION.get(r["kind"])
        finite = d[np.isfinite(d)]
        same_sign = finite.size == d.size and (np.all(finite > 0) or np.all(finite < 0))
        separates = bool(res is not None and same_sign and np.all(np.abs(finite) >= res))
        out.append({**r, "difference_packaged": float(d[0]), "range": [float(np.nanmin(d)), float(np.nanmax(d))],
                    "resolution": res, "separates": separates})
    return out


def _fmt(x, nd=2) -> str:
    return "-" if x is None or (isinstance(x, float) and not math.isfinite(x)) else f"{x:.{nd}f}"


def format_report(r: dict) -> str:
    lines = ["# A compartmental LR palsy against a partial whole-muscle LR palsy", "",
             "Written by `oculomotor compartmental-palsy`; the procedure and the separability rule, stated before "
             "measuring, are in `oculomotor_env/analysis/clinic/compartmental.py`. Plant: the `lr_compartments` "
             "variant; controller: the paper's QP (adapted to each condition for saccades and pursuit; the healthy "
             "eye's QP for the static deviation, under Hering's law). Right eye palsied, left eye fixing.", ""]
    for where, rows in r["comparison"].items():
        gains = [p["matches"][where]["matched_gain"] for p in r["plants"]]
        pos = r["plants"][0]["matches"][where]["position_deg"]
        sep = [x["measure"] for x in rows if x["separates"]]
        lines += [f"## Matched at {where.replace('_', ' ')} ({pos[0]:g}, {pos[1]:g} deg)", "",
                  f"Matched whole-LR force gain: {_fmt(gains[0], 3)} on the packaged plant; "
                  f"{', '.join(_fmt(g, 3) for g in gains[1:])} on the others ({', '.join(p['label'] for p in r['plants'][1:])}).",
                  "", f"**Measures that separate them** (same sign on every plant, beyond the clinic's resolution): "
                  + (", ".join(sep) if sep else "none"), "",
                  "| measure | compartmental | whole-muscle | difference (packaged) | range over the plants | resolution | separates |",
                  "|---|---|---|---|---|---|---|"]
        for x in rows:
            lines.append(f"| {x['measure']} | {_fmt(x['compartmental'][0])} | {_fmt(x['whole'][0])} | "
                         f"{_fmt(x['difference_packaged'])} | [{_fmt(x['range'][0])}, {_fmt(x['range'][1])}] | "
                         f"{_fmt(x['resolution'])} | {'yes' if x['separates'] else 'no'} |")
        lines.append("")
    lines += ["## Figures", "", "![Hess charts](hess.png)", "", "![Abducting saccades](saccades.png)", ""]
    return "\n".join(lines)


def _figures(r: dict, out: Path) -> None:
    import matplotlib

    matplotlib.use("Agg")
    import matplotlib.pyplot as plt

    p0 = r["plants"][0]
    profiles = [("compartmental", p0["compartmental"])] + [
        (f"whole-muscle, matched at {w.replace('_', ' ')} (g {m['matched_gain']:.2f})", m["whole"])
        for w, m in p0["matches"].items() if m["whole"] is not None]
    fig, axes = plt.subplots(1, len(profiles), figsize=(4.2 * len(profiles), 4.2), squeeze=False)
    for ax, (title, prof) in zip(axes[0], profiles):
        for row in prof["hess"]:
            h, v = row["target_deg"]
            # the right eye's position on the chart: the target plus its deviation (eso is nasal: -h for R)
            x, y = h - row["eso_deg"], v + row["hyper_deg"]
            ax.plot([h], [v], "o", color="0.7")
            ax.annotate("", xy=(x, y), xytext=(h, v), arrowprops=dict(arrowstyle="->", color="C3"))
            ax.text(x, y - 2.2, f"{row['excyclo_deg']:+.1f}", fontsize=7, ha="center", color="C0")
        ax.set(xlim=(-25, 25), ylim=(-25, 25), title=title, xlabel="target, horizontal (deg; + = right)",
               ylabel="vertical (deg)")
        ax.set_title(title, fontsize=9)
        ax.set_aspect("equal")
        ax.grid(alpha=0.3)
    fig.suptitle("Right eye, left eye fixing (arrows: the right eye's deviation; blue: excyclo, deg)", fontsize=10)
    fig.tight_layout()
    fig.savefig(out / "hess.png", dpi=110)
    plt.close(fig)
    fig, axes = plt.subplots(1, 2, figsize=(10, 3.8))
    for (title, prof), color in zip([("healthy", p0["healthy"])] + profiles, ["k", "C3", "C0", "C2"]):
        tr = prof["saccades"]["abducting"][-1]["trace"]
        t = np.arange(len(tr["along_deg"])) * tr["dt_s"] * 1000.0
        axes[0].plot(t, tr["along_deg"], color=color, label=title)
        axes[1].plot(t, tr["across_deg"], color=color, label=title)
    axes[0].set(xlabel="time (ms)", ylabel="horizontal (deg)", title="20 deg abducting saccade, right eye")
    axes[1].set(xlabel="time (ms)", ylabel="vertical (deg)", title="its vertical component")
    axes[0].legend(fontsize=7)
    fig.tight_layout()
    fig.savefig(out / "saccades.png", dpi=110)
    plt.close(fig)


def format_summary(path) -> str:
    """The clinic page's block: the answer from a committed compartmental.json (``path``: its folder)."""
    r = json.loads((Path(path) / "compartmental.json").read_text())
    lines = ["| matched at | whole-LR gain (packaged; range) | separating measures (difference on the packaged plant; "
             "range over the plants) | dynamic measures that separate |", "|---|---|---|---|"]
    for where, rows in r["comparison"].items():
        gains = [p["matches"][where]["matched_gain"] for p in r["plants"]]
        sep = [x for x in rows if x["separates"]]
        dynamic = [x["measure"] for x in sep if "saccade" in x["measure"] or "pursuit" in x["measure"]]
        text = "; ".join(f"{x['measure']}: {x['difference_packaged']:+.2f} [{x['range'][0]:+.2f}, {x['range'][1]:+.2f}]"
                         for x in sep) or "none"
        lines.append(f"| {where.replace('_', ' ')} | {gains[0]:.3f} ({min(gains):.3f}-{max(gains):.3f}) | {text} | "
                     f"{', '.join(dynamic) if dynamic else 'none'} |")
    return "\n".join(lines)
