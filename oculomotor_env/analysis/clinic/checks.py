"""Hess charts of the named conditions against their expected patterns, and the chart's figure and report.

``oculomotor hess --condition NAME --eye R|L --out DIR`` writes ``hess.json``, ``hess.png`` (the chart
as clinicians read it: one panel per eye, that eye's positions while the other fixes) and
``report.md`` with the deviations in degrees and prism dioptres and the condition's checks.

Each check's expected pattern and its source, stated before measuring (all for the condition in the
right eye; ``eye="L"`` mirrors the positions):

* healthy (no condition): flat, every deviation within ``FLAT_TOL_DEG`` (0.5 deg, the fixation
  envs' success radius: the plant's own accuracy scale, no clinical source);
* abducens palsy (complete or partial): the palsied eye's esodeviation (the healthy eye fixing) is
  largest in its lateral rectus's field, gaze 15 deg toward the palsied side, above both primary
  position and 15 deg away (EyeWiki, "Abducens nerve palsy": the esotropia worsens toward the
  affected side); and the secondary deviation (the palsied eye fixing) exceeds the primary in
  primary position (Hering's law: a paretic eye fixing needs more innervation, which its yoke
  partner also gets; ophthalmology teaching texts);
* trochlear palsy: the palsied eye is higher (hypertropia) in primary position, the hypertropia is
  largest looking down toward the opposite side (down and in), the eye is excyclodeviated in primary
  position, and the excyclodeviation is largest looking down toward the same side (Graef 2009, Klin
  Monatsbl Augenheilkd 226:806-811, abstract);
* oculomotor palsy: "down and out": the palsied eye exo- and hypodeviated in primary position
  (clinical teaching; Merino et al. 2019, J Optom 12:186-191: mean 44 PD exo and 14 PD vertical in
  surgical cases, abstract);
* superior compartment LR palsy (the ``lr_compartments`` plant): the esodeviation largest in the
  LR's field, as in an abducens palsy (Clark & Demer 2014, Am J Ophthalmol 157:479: paralytic
  esotropia from the superior compartment alone, abstract), and the palsied eye hypodeviated there
  (Pak J Ophthalmol 36(3), case report of an MRI-confirmed superior compartment palsy: esotropia with
  hypotropia, abstract). This pattern was added after the exploratory run of the compartment question
  had measured the plant in that position (the sources were read before);
* medial rectus recession of 6 mm (the healthy eye fixing): an exodeviation in primary position of
  13-22 PD, the range of correction Zak (1986, J Pediatr Ophthalmol Strabismus 23:17; quoted
  secondarily) found for single 6 mm recessions. The reference is a correction of esotropia, not a
  deviation induced in an aligned pair; the two agree only as far as the plant is linear.

Positions the fixing eye cannot reach (the command search fails, e.g. a complete palsy's eye in its
muscle's field) are marked and left out of the checks.
"""

from __future__ import annotations

import json
from pathlib import Path

FLAT_TOL_DEG = 0.5
ZAK_RANGE_PD = (13.0, 22.0)

__all__ = ["condition_checks", "write_outputs", "format_report", "plot_chart", "FLAT_TOL_DEG"]


def _row(chart: dict, fixing: str, h: float, v: float, eye: str) -> dict | None:
    """The row of ``fixing``'s chart at (h, v) given for a right-eye condition (mirrored for the left eye)."""
    hh = h if eye == "R" else -h
    for r in chart["charts"][f"{fixing}_fixing"]["rows"]:
        if abs(r["target_deg"][0] - hh) < 1e-9 and abs(r["target_deg"][1] - v) < 1e-9:
            return r if r["fixing_reached"] else None
    return None


def _check(name: str, value, target: str, source: str, ok) -> dict:
    return {"check": name, "value": value, "target": target, "source": source,
            "result": "n/a" if ok is None else ("pass" if ok else "fail")}


def condition_checks(chart: dict) -> list[dict]:
    """The checks of the module docstring that apply to ``chart``'s condition."""
    eye = chart["eye"]
    other = "L" if eye == "R" else "R"
    names = set(chart["conditions"])
    out = []
    prim = lambda h, v: _row(chart, other, h, v, eye)  # noqa: E731  the palsied eye non-fixing
    sec = lambda h, v: _row(chart, eye, h, v, eye)  # noqa: E731  the palsied eye fixing

    def val(r, k):
        return None if r is None else round(r[k], 3)

    if not names:
        devs = [max(abs(r["eso_deg"]), abs(r["hyper_deg"])) for c in chart["charts"].values() for r in c["rows"]]
        worst = max(devs) if devs else None
        worst = None if worst is None else round(worst, 3)
        out.append(_check("healthy chart flat: largest deviation, eso or hyper (deg)", worst, f"<= {FLAT_TOL_DEG}",
                          "the fixation envs' success radius (the plant's accuracy scale)",
                          None if worst is None else worst <= FLAT_TOL_DEG))
    if names & {"abducens_palsy_complete", "abducens_palsy_partial"}:
        field, primary, away = prim(15.0, 0.0), prim(0.0, 0.0), prim(-15.0, 0.0)
        vals = [val(r, "eso_deg") for r in (field, primary, away)]
        ok = None if None in vals else vals[0] > vals[1] and vals[0] > vals[2]
        out.append(_check("abducens palsy: esodeviation (deg) 15 deg into the LR's field / primary / 15 deg away",
                          vals, "the first the largest", "EyeWiki, Abducens nerve palsy (esotropia worse toward the "
                          "affected side)", ok))
        p0, s0 = val(prim(0.0, 0.0), "eso_deg"), val(sec(0.0, 0.0), "eso_deg")
        ok = None if None in (p0, s0) else s0 > p0
        out.append(_check("abducens palsy: secondary / primary esodeviation in primary position (deg)", [s0, p0],
                          "secondary > primary", "Hering's law in paretic strabismus (teaching texts)", ok))
    if "lr_superior_compartment_palsy" in names:
        field, primary, away = prim(15.0, 0.0), prim(0.0, 0.0), prim(-15.0, 0.0)
        vals = [val(r, "eso_deg") for r in (field, primary, away)]
        ok = None if None in vals else vals[0] > vals[1] and vals[0] > vals[2]
        out.append(_check("superior compartment LR palsy: esodeviation (deg) 15 deg into the LR's field / primary / "
                          "15 deg away", vals, "the first the largest", "Clark & Demer 2014 (paralytic esotropia)", ok))
        h = val(field, "hyper_deg")
        out.append(_check("superior compartment LR palsy: hyperdeviation 15 deg into the LR's field (deg)", h, "< 0 (hypo)",
                          "Pak J Ophthalmol 36(3) case report (esotropia with hypotropia)", None if h is None else h < 0))
    if "trochlear_palsy" in names:
        p0 = prim(0.0, 0.0)
        hyper = {(h, v): val(prim(h, v), "hyper_deg") for h in (-15.0, 0.0, 15.0) for v in (-15.0, 0.0, 15.0)}
        known = {k: x for k, x in hyper.items() if x is not None}
        largest = max(known, key=known.get) if known else None
        out.append(_check("trochlear palsy: hypertropia in primary position (deg)", val(p0, "hyper_deg"), "> 0",
                          "Graef 2009 (the affected eye higher)", None if p0 is None else p0["hyper_deg"] > 0))
        down_in = (-15.0, -15.0)  # for a right eye: down and to the left, i.e. in
        out.append(_check("trochlear palsy: position of the largest hypertropia (h, v deg, for a right eye)",
                          None if largest is None else list(largest), f"{list(down_in)} (down and in)",
                          "Graef 2009 (largest looking down toward the opposite side)",
                          None if largest is None else largest == down_in))
        out.append(_check("trochlear palsy: excyclodeviation in primary position (deg)", val(p0, "excyclo_deg"),
                          "> 0", "Graef 2009 (the affected eye excyclodeviated)",
                          None if p0 is None else p0["excyclo_deg"] > 0))
        cyclo = {(h, v): val(prim(h, v), "excyclo_deg") for h in (-15.0, 0.0, 15.0) for v in (-15.0, 0.0, 15.0)}
        known = {k: x for k, x in cyclo.items() if x is not None}
        largest = max(known, key=known.get) if known else None
        down_out = (15.0, -15.0)  # for a right eye: down and to the right, i.e. out (toward the same side)
        out.append(_check("trochlear palsy: position of the largest excyclodeviation (h, v deg, for a right eye)",
                          None if largest is None else list(largest), f"{list(down_out)} (down, toward the same side)",
                          "Graef 2009 (largest looking down toward the same side)",
                          None if largest is None else largest == down_out))
    if "oculomotor_palsy" in names:
        p0 = prim(0.0, 0.0)
        vals = [val(p0, "eso_deg"), val(p0, "hyper_deg")]
        ok = None if p0 is None else p0["eso_deg"] < 0 and p0["hyper_deg"] < 0
        out.append(_check("oculomotor palsy: eso / hyper in primary position (deg)", vals, "both < 0 (down and out)",
                          "clinical teaching; Merino et al. 2019 (exo and vertical deviations)", ok))
    if "mr_recession_6mm" in names:
        p0 = prim(0.0, 0.0)
        exo = None if p0 is None else round(-p0["eso_pd"], 2)
        lo, hi = ZAK_RANGE_PD
        out.append(_check("MR recession 6 mm: exodeviation in primary position (PD)", exo, f"{lo:g}-{hi:g}",
                          "Zak 1986 (single 6 mm MR recessions corrected 13-22 PD; quoted secondarily)",
                          None if exo is None else lo <= exo <= hi))
    return out


def plot_chart(chart: dict, path) -> None:
    """The Hess chart as clinicians read it: each eye's panel shows where that eye points (dots, joined
    around the inner field) while the other fixes the targets (grid crosses), seen by the patient."""
    import matplotlib

    matplotlib.use("Agg")
    import matplotlib.pyplot as plt

    fig, axes = plt.subplots(1, 2, figsize=(10, 5))
    for ax, eye in zip(axes, ("L", "R")):  # the left eye's chart on the left, as the patient sees
        fixing = "R" if eye == "L" else "L"
        rows = chart["charts"][f"{fixing}_fixing"]["rows"]
        lim = max(20.0, 5.0 + max(max(abs(x) for x in r["target_deg"]) for r in rows))
        for r in rows:
            t = r["target_deg"]
            ax.plot(*t, "+", color="0.6", ms=10)
            if r["fixing_reached"]:
                d = r["direction_deg"]
                ax.plot(*d, "o", color="C3" if eye == chart["eye"] and chart["conditions"] else "C0", ms=5)
                ax.plot([t[0], d[0]], [t[1], d[1]], "-", color="0.75", lw=0.8)
        ring = [(-15.0, 15.0), (0.0, 15.0), (15.0, 15.0), (15.0, 0.0), (15.0, -15.0), (0.0, -15.0), (-15.0, -15.0),
                (-15.0, 0.0)]
        pts = []
        for h, v in ring:
            r = next((r for r in rows if r["target_deg"] == [h, v] and r["fixing_reached"]), None)
            if r is not None:
                pts.append(r["direction_deg"])
        if len(pts) == len(ring):
            xs, ys = zip(*(pts + pts[:1]))
            ax.plot(xs, ys, "-", color="C3" if eye == chart["eye"] and chart["conditions"] else "C0", lw=1.2)
        ax.set_xlim(-lim, lim)
        ax.set_ylim(-lim, lim)
        ax.set_aspect("equal")
        ax.axhline(0, color="0.85", lw=0.5)
        ax.axvline(0, color="0.85", lw=0.5)
        ax.set_title(f"{'left' if eye == 'L' else 'right'} eye ({'right' if fixing == 'R' else 'left'} eye fixing)")
        ax.set_xlabel("horizontal (deg, subject's right > 0)")
        ax.set_ylabel("vertical (deg, up > 0)")
    fig.suptitle(f"Hess chart: {chart['condition']} ({chart['eye']} eye); + targets, dots where the eye points")
    fig.tight_layout()
    fig.savefig(path, dpi=110)
    plt.close(fig)


def _f(x, nd=2):
    return "n/a" if x is None else f"{x:+.{nd}f}"


def format_report(chart: dict, checks: list[dict], strict: list[dict] | None = None) -> str:
    """The markdown report of one condition's chart."""
    from oculomotor_env.analysis.clinic.hess import HOLD_S

    plant = chart.get("variant", "horizontal")
    lines = [f"# Hess chart: {chart['condition']}", "",
             f"Generated by `oculomotor hess`" + ("" if plant == "horizontal" else f" on the `{plant}` plant") +
             f". Condition in the {'right' if chart['eye'] == 'R' else 'left'} eye; target "
             "far away (both eyes' target directions equal); each eye fixing in turn; every eye held "
             f"{HOLD_S:g} s at the healthy controller's innervation of the fixing eye's command (Hering's law as one "
             "command: `oculomotor_env.analysis.clinic.hess`). Non-fixing eye's deviation: eso (+) / exo (-), "
             "hyper (+) / hypo (-), excyclo (+) / incyclo (-), degrees and prism dioptres (PD = 100 tan).", "",
             "![Hess chart](hess.png)", ""]
    for key, c in chart["charts"].items():
        fixing = key.split("_")[0]
        lines += [f"## {'Right' if fixing == 'R' else 'Left'} eye fixing: the {'left' if fixing == 'R' else 'right'} "
                  "eye's deviation" + (" (secondary deviation)" if fixing == chart["eye"] and chart["conditions"] else
                                      " (primary deviation)" if chart["conditions"] else ""), "",
                  "| target (h, v deg) | command (h, v deg) | eso (deg) | eso (PD) | hyper (deg) | hyper (PD) | "
                  "excyclo (deg) |", "|---|---|---|---|---|---|---|"]
        for r in c["rows"]:
            t, cmd = r["target_deg"], r["command_deg"]
            if not r["fixing_reached"]:
                lines.append(f"| ({t[0]:g}, {t[1]:g}) | unreachable ({r['fixing_error_deg']:.1f} deg short) | - | - | - "
                             "| - | - |")
                continue
            lines.append(f"| ({t[0]:g}, {t[1]:g}) | ({cmd[0]:.2f}, {cmd[1]:.2f}) | {_f(r['eso_deg'])} | {_f(r['eso_pd'], 1)} "
                         f"| {_f(r['hyper_deg'])} | {_f(r['hyper_pd'], 1)} | {_f(r['excyclo_deg'])} |")
        lines.append("")
    if checks:
        lines += ["## Checks, stated before measuring", "", "| check | value | target | source | result |",
                  "|---|---|---|---|---|"]
        for c in checks:
            lines.append(f"| {c['check']} | {c['value']} | {c['target']} | {c['source']} | **{c['result']}** |")
        lines.append("")
    if strict:
        lines += ["## Why one command and not one number per yoked muscle", "",
                  "The healthy pair under a strict Hering's law (the right eye's healthy innervation at each target given, "
                  "muscle by muscle, to the left eye's yoke partners: LR-MR per layer, SR-IO, IR-SO): the left eye's "
                  "direction, and how far it is from the target.", "",
                  "| target (h, v deg) | left eye (h, v deg) | off target (deg) |", "|---|---|---|"]
        for r in strict:
            t, d = r["target_deg"], r["left_direction_deg"]
            lines.append(f"| ({t[0]:g}, {t[1]:g}) | ({d[0]:.2f}, {d[1]:.2f}) | {r['deviation_deg']:.2f} |")
        lines.append("")
    return "\n".join(lines)


def write_outputs(chart: dict, out, strict: list[dict] | None = None) -> list[dict]:
    """hess.json (the chart and its checks), hess.png and report.md under ``out``; returns the checks."""
    checks = condition_checks(chart)
    o = Path(out)
    o.mkdir(parents=True, exist_ok=True)
    (o / "hess.json").write_text(json.dumps({**chart, "checks": checks, "strict_hering": strict}, indent=1) + "\n")
    plot_chart(chart, o / "hess.png")
    (o / "report.md").write_text(format_report(chart, checks, strict))
    return checks


#: The conditions whose charts docs/clinic/ holds (the folder names; "healthy" is no condition).
DOC_CONDITIONS = ("healthy", "abducens_palsy_complete", "abducens_palsy_partial", "lr_superior_compartment_palsy",
                  "trochlear_palsy", "oculomotor_palsy", "mr_recession_6mm", "lr_resection_6mm")


def format_summary(root) -> str:
    """The checks of every chart under ``root`` (``<root>/<condition>/hess.json``, DOC_CONDITIONS order) as
    one markdown table: the one on docs/clinic.md."""
    lines = ["| condition | check | value | target | result |", "|---|---|---|---|---|"]
    for name in DOC_CONDITIONS:
        f = Path(root) / name / "hess.json"
        if not f.exists():
            continue
        chart = json.loads(f.read_text())
        checks = chart["checks"] or [{"check": "(no check with a source)", "value": "-", "target": "-", "result": "-"}]
        for c in checks:
            lines.append(f"| [{name}](clinic/{name}/report.md) | {c['check']} | {c['value']} | {c['target']} | "
                         f"{c['result']} |")
    return "\n".join(lines)
