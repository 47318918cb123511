"""Keep the generated blocks of the README and the documentation pages equal to the code and the
committed results.

``python -m oculomotor_env.analysis.readme`` rewrites the blocks between ``<!-- name:start -->``
and ``<!-- name:end -->`` in every file that holds one (:data:`README`, :data:`DOCS`/``*.md``, see
:func:`block_files`); ``tests/test_docs.py`` fails when one is stale. It is the one way to refresh
them: after new results, run it and commit what it changed.
"""

from __future__ import annotations

import json
import re
from pathlib import Path

ROOT = Path(__file__).resolve().parents[2]
RESULTS = ROOT / "docs" / "reproduction" / "results.json"
README = ROOT / "README.md"
DOCS = ROOT / "docs"
_MARKER = re.compile(r"<!-- ([A-Za-z0-9_]+):start -->")


def blocks(results: dict | None = None) -> dict[str, str]:
    from oculomotor_env.cli import params_markdown
    from oculomotor_env.params import load_params

    out = {"params": params_markdown(load_params())}
    if results is None and RESULTS.exists():
        results = json.loads(RESULTS.read_text())
    if results is not None:
        t1, emp, paper = results["table1"], results["table1_empirical"], results["table1_paper"]
        keys = [(m, k) for m in ("LR", "MR") for k in ("supraduction_mm", "infraduction_mm")]

        def mad(tab):
            return sum(abs(tab[m][k] - emp[m][k]) for m, k in keys) / len(keys)

        rows = ["| | LR supra | LR infra | MR supra | MR infra | mean abs diff vs empirical |", "|---|---|---|---|---|---|"]
        for name, tab in (("empirical (Clark et al. 2000)", emp), ("paper's model", paper), ("this model", t1)):
            diff = "-" if tab is emp else f"{mad(tab):.2f}"
            rows.append(f"| {name} | " + " | ".join(f"{tab[m][k]:.2f}" for m, k in keys) + f" | {diff} |")
        out["table1"] = "\n".join(rows)
        checks = results["checks"]
        out["fails"] = f"{sum(1 for c in checks if c['pass'])} of {len(checks)}"
    out["pretrained"] = pretrained_table()
    out["curves"] = curves_table()
    for task in ("saccade", "fixation"):
        out[f"benchmark_{task}"] = _table_lines(BENCHMARK / f"comparison_{task}" / "comparison.md")
    out["bench"] = _table_lines(BENCHMARK / "bench" / "bench.md", keep_text=True)
    out["calibration"] = _first_table(ROOT / "docs" / "calibration" / "report.md")
    out["headline"] = headline_table(BENCHMARK / "comparison_saccade" / "comparison.md")
    out["olgl3"] = olgl_v3_table(ROOT / "docs" / "ol_gl_study_v3" / "study.json")
    out["variant"] = _first_table(ROOT / "docs" / "variant" / "report.md")
    return out


def olgl_v3_table(path: Path) -> str:
    """The third OL/GL study's answer: its primary tests (Holm-corrected) on the primary cell's counted
    (eligible) agents, then per cell the counted / stored / declared agents and the paper's rule measure
    (the contracting rectus's OL - GL in fixation in its field of action), from ``study.json``."""
    if not path.exists():
        return f"(missing: {path.relative_to(ROOT)})"
    data = json.loads(path.read_text())

    def ci(e):
        if not e or e.get("mean") is None:
            return "n/a"
        return f"{e['mean']:+.3f}" + (f" [{e['lo']:+.3f}, {e['hi']:+.3f}]" if e.get("lo") is not None else "")

    def p(x):
        return "n/a" if x is None else ("< 0.001" if x < 0.001 else f"{x:.3f}")

    pr = data.get("primary") or {}
    rows = [f"Primary tests, `{pr.get('cell')}`'s eligible agents ({pr.get('correction', 'holm').capitalize()}, "
            f"alpha {pr.get('alpha')}):", "",
            "| test | n | mean [95% t interval] | p | p (Holm) | significant |", "|---|---|---|---|---|---|"]
    for r in pr.get("rows", []):
        rows.append(f"| {r['test']} | {r['n']} | {ci(r['est'])} | {p(r['p'])} | {p(r['p_holm'])} | "
                    f"{'yes' if r['significant'] else 'no'} |")
    rows += ["", "| cell | eligible / run | LR, in its field | MR, in its field |", "|---|---|---|---|"]
    for name, c in data["cells"].items():
        rows.append(f"| {name} | {c['counted']} / {c['stored']} | {ci(c['est'].get('rule_omg_LR'))} | "
                    f"{ci(c['est'].get('rule_omg_MR'))} |")
    return "\n".join(rows)


HEADLINE_ROWS = ("endpoint_error_deg", "success_rate", "peak_velocity_deg_s", "effort", "antagonist_peak_innervation",
                "antagonist_silenced")


def headline_table(path: Path) -> str:
    """The README's headline: a few rows of the Saccade-v0 comparison (mean [2.5, 97.5 percentile])."""
    table = _table_lines(path)
    if table.startswith("(missing"):
        return table
    lines = table.splitlines()
    keep = [ln for ln in lines[2:] if ln.split("|")[1].strip() in HEADLINE_ROWS]
    return "\n".join(lines[:2] + keep)


def _first_table(path: Path) -> str:
    """The first markdown table of a generated file."""
    if not path.exists():
        return f"(missing: {path.relative_to(ROOT)})"
    rows, started = [], False
    for ln in path.read_text().splitlines():
        if ln.startswith("|"):
            rows.append(ln)
            started = True
        elif started:
            break
    return "\n".join(rows)


BENCHMARK = ROOT / "docs" / "benchmark"


def _table_lines(path: Path, keep_text: bool = False) -> str:
    """The markdown table of a generated file (and, with ``keep_text``, the lines after it)."""
    if not path.exists():
        return f"(missing: {path.relative_to(ROOT)})"
    lines = path.read_text().splitlines()
    table = [ln for ln in lines if ln.startswith("|")]
    if keep_text:
        after = lines[lines.index(table[-1]) + 1:]
        table += [ln for ln in after if ln.strip()]
    return "\n".join(table)


def curves_table() -> str:
    """Mean evaluation endpoint error / success of each learning-curve group at 100k, 250k and
    500k env steps, from ``docs/warm_start/curves.json`` (written by ``oculomotor curves``)."""
    path = ROOT / "docs" / "warm_start" / "curves.json"
    if not path.exists():
        return f"(missing: {path.relative_to(ROOT)})"
    data = json.loads(path.read_text())
    marks = ("100000", "250000", "500000")
    rows = ["| task | group (runs) | " + " | ".join(f"{int(m) // 1000}k env steps" for m in marks) + " |",
            "|---|---|" + "---|" * len(marks)]
    for task, groups in data.items():
        for label, g in groups.items():
            cells = []
            for m in marks:
                v = g.get(m) or {}
                e, su = v.get("endpoint_error_deg"), v.get("success_rate")
                cells.append("not reached" if e is None else f"{e:.2f} deg / {su:.2f}")
            rows.append(f"| {task} | {label} ({len(g['runs'])}) | " + " | ".join(cells) + " |")
    return "\n".join(rows)


#: Each shipped agent's 100-episode evaluation in docs/benchmark/ and the QP's on the same episodes and env.
PRETRAINED_BENCHMARK = {
    "saccade": ("saccade_ppo_pretrained", "saccade_qp"),
    "saccade_sac": ("saccade_sac_pretrained", "saccade_qp"),
    "fixation": ("fixation_ppo_pretrained", "fixation_qp"),
    "fixation_sac": ("fixation_sac_pretrained", "fixation_qp"),
    "saccade_four_recti": ("saccade_four_recti_ppo_pretrained", "saccade_four_recti_qp"),
    "binocular_saccade": ("binocular_saccade_ppo_pretrained", "binocular_saccade_qp"),
    "pursuit": ("pursuit_ppo_pretrained", "pursuit_qp"),
    "saccade_abducens_partial": ("saccade_abducens_partial_ppo_pretrained", "saccade_abducens_partial_qp"),
}
#: The targets of the shipped agents: accuracy and effort against the QP on the same episodes; on
#: saccades the antagonist silenced in at least half the saccades above 10 deg (Scott & Collins 1973).
EFFORT_RATIO_MAX = 1.5
SILENCED_MIN = 0.5


def _benchmark_summary(name: str) -> dict | None:
    path = BENCHMARK / name / "metrics.json"
    return json.loads(path.read_text())["summary"] if path.exists() else None


def _mean(summary: dict | None, *keys) -> float | None:
    v = summary
    for k in keys:
        v = (v or {}).get(k)
    return v.get("mean") if isinstance(v, dict) else None


def pretrained_table() -> str:
    """One row per shipped agent (``agents/pretrained/<name>/``, with its 100-episode evaluation), its
    effort and antagonist against the QP's on the same episodes (``docs/benchmark/``)."""
    rows = ["| agent | env steps: demonstrations + RL (best checkpoint) | wall time of the run | success (100 seeds) | "
            "endpoint error (deg) | hold error, 2nd half (deg) | effort (QP) | antagonist silenced, saccades > 10 deg (QP) "
            "| targets met |",
            "|---|---|---|---|---|---|---|---|---|"]
    root = ROOT / "agents" / "pretrained"
    for folder in sorted(p for p in root.iterdir() if (p / "evaluation_100.json").exists()):
        ev = json.loads((folder / "evaluation_100.json").read_text())
        meta = json.loads((folder / "meta.json").read_text())
        task = meta.get("task") or ("saccade" if "Saccade" in meta["env_id"] else "fixation")
        bc = meta.get("bc") or {}
        demo = int(bc.get("demonstration_steps", 0)) + int((bc.get("dagger") or {}).get("env_steps", 0))
        rl = meta.get("best_timesteps", "?")
        steps = f"{demo:,} + {rl:,}" if isinstance(rl, int) else f"{demo:,} + {rl}"
        how = f"{meta['algo'].upper()}" + (", BC + DAgger warm start" if bc.get("dagger") else ", BC warm start" if bc else "")
        agent_bench, qp_bench = (_benchmark_summary(n) for n in PRETRAINED_BENCHMARK.get(folder.name, ("", "")))
        eff, eff_qp = _mean(agent_bench, "effort"), _mean(qp_bench, "effort")
        sil, sil_qp = _mean(agent_bench, "antagonist_silenced"), _mean(qp_bench, "antagonist_silenced")
        met = [ev["success_rate"] >= 0.9, ev["endpoint_error_deg_mean"] <= 0.5]
        if eff is not None and eff_qp:
            met.append(eff <= EFFORT_RATIO_MAX * eff_qp)
        effort_cell = "n/a" if eff is None else f"{eff:.1f} ({eff_qp:.1f}; {eff / eff_qp:.2f}x)" if eff_qp else f"{eff:.1f}"
        if task.endswith("saccade"):  # the binocular saccade task too
            if sil is not None:
                met.append(sil >= SILENCED_MIN)
            sil_cell = "n/a" if sil is None else f"{sil:.2f}" + ("" if sil_qp is None else f" ({sil_qp:.2f})")
        else:
            sil_cell = "no saccades"
        complete = eff is not None and (not task.endswith("saccade") or sil is not None)
        verdict = ("yes" if all(met) else "no") if complete else "not measured"
        rows.append(f"| `{folder.name}` ({how}, seed {meta['seed']}) | {steps} | {meta['wall_s'] / 60:.0f} min "
                    f"for {meta['timesteps_done']:,} RL steps | {ev['success_rate']:.2f} | {ev['endpoint_error_deg_mean']:.2f} | "
                    f"{ev['hold_error_deg_mean']:.2f} | {effort_cell} | {sil_cell} | {verdict} |")
    return "\n".join(rows)


def render(text: str, generated: dict[str, str]) -> str:
    """``text`` with every block named in ``generated`` (each occurrence) replaced by its body;
    blocks of other names are left as they are."""
    for name, body in generated.items():
        pattern = re.compile(rf"<!-- {name}:start -->(.*?)<!-- {name}:end -->", re.S)

        def repl(m, body=body, name=name):
            multiline = "\n" in m.group(0) or "\n" in body
            if multiline:
                return f"<!-- {name}:start -->\n{body}\n<!-- {name}:end -->"
            return f"<!-- {name}:start -->{body}<!-- {name}:end -->"

        text = pattern.sub(repl, text)
    return text


def block_names(text: str) -> list[str]:
    """The names of the generated blocks a text holds, in order."""
    return _MARKER.findall(text)


def block_files(root: Path = ROOT) -> dict[Path, list[str]]:
    """Every file that holds a generated block (the README and the pages under ``docs/``), with the
    names of its blocks."""
    candidates = [root / "README.md"] + sorted((root / "docs").rglob("*.md"))
    out = {}
    for path in candidates:
        if path.exists():
            names = block_names(path.read_text())
            if names:
                out[path] = names
    return out


def main() -> None:
    generated = blocks()
    files = block_files()
    for path in files:
        text = path.read_text()
        new = render(text, generated)
        if new != text:
            path.write_text(new)
            print(f"updated {path.relative_to(ROOT)}")
        else:
            print(f"current {path.relative_to(ROOT)}")
    placed = {name for names in files.values() for name in names}
    missing = sorted(set(generated) - placed)
    if missing:
        print(f"warning: no file holds the block(s) {', '.join(missing)}")


if __name__ == "__main__":
    main()
