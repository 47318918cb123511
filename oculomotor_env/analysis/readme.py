"""Keep the README's generated blocks equal to the code and the committed results.

``python -m oculomotor_env.analysis.readme`` rewrites the blocks between ``<!-- name:start -->``
and ``<!-- name:end -->``; ``tests/test_docs.py`` fails when they are stale.
"""

from __future__ import annotations

import json
import re
from pathlib import Path

ROOT = Path(__file__).resolve().parents[2]
RESULTS = ROOT / "docs" / "reproduction" / "results.json"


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
    for task in ("saccade", "fixation"):
        out[f"benchmark_{task}"] = _table_lines(BENCHMARK / f"comparison_{task}" / "comparison.md")
    out["bench"] = _table_lines(BENCHMARK / "bench" / "bench.md", keep_text=True)
    out["calibration"] = _first_table(ROOT / "docs" / "calibration" / "report.md")
    return out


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


def pretrained_table() -> str:
    rows = ["| agent | steps (best checkpoint) | wall time of the run | success (100 seeds) | endpoint error (deg) | hold error, 2nd half (deg) | target |",
            "|---|---|---|---|---|---|---|"]
    targets = {"fixation": "hold error <= 0.5 deg", "saccade": "endpoint error <= 1.0 deg and success >= 90%"}
    for task in ("fixation", "saccade"):
        folder = ROOT / "agents" / "pretrained" / task
        if not (folder / "evaluation_100.json").exists():
            continue
        ev = json.loads((folder / "evaluation_100.json").read_text())
        meta = json.loads((folder / "meta.json").read_text())
        steps = meta.get("best_timesteps", "?")
        rows.append(f"| {task} ({meta['algo'].upper()}, seed {meta['seed']}) | {steps} | {meta['wall_s'] / 60:.0f} min "
                    f"for {meta['timesteps_done']} steps | {ev['success_rate']:.2f} | {ev['endpoint_error_deg_mean']:.2f} | "
                    f"{ev['hold_error_deg_mean']:.2f} | {targets[task]} |")
    return "\n".join(rows)


def render(text: str, generated: dict[str, str]) -> str:
    for name, body in generated.items():
        pattern = re.compile(rf"<!-- {name}:start -->(.*?)<!-- {name}:end -->", re.S)
        m = pattern.search(text)
        if m is None:
            continue
        multiline = "\n" in m.group(0) or "\n" in body
        repl = f"<!-- {name}:start -->\n{body}\n<!-- {name}:end -->" if multiline else f"<!-- {name}:start -->{body}<!-- {name}:end -->"
        text = text[: m.start()] + repl + text[m.end():]
    return text


def main() -> None:
    path = ROOT / "README.md"
    path.write_text(render(path.read_text(), blocks()))
    print(f"updated {path}")


if __name__ == "__main__":
    main()
