"""Compare evaluations side by side: ``oculomotor compare DIR1 DIR2 ... --out DIR [--labels A B ...]``.

Reads each ``DIR/metrics.json`` written by ``oculomotor evaluate`` (:mod:`.evaluate`) and writes
``OUT/comparison.md``: one row per summary metric (nested ones dotted, e.g.
``ol_minus_gl.LR.fixation``), one column per evaluation, cells "mean [p2.5, p97.5]" of the
per-episode values ("n/a" where missing), plus main-sequence rows (peak velocity and duration
at 10 and 20 deg from a least-squares line through each evaluation's saccades); and overlay
figures: ``main_sequence.png``, ``innervation_vs_position.png``, ``velocity_profile_20deg.png``,
``effort_vs_accuracy.png``.
"""

from __future__ import annotations

import json
from pathlib import Path

import numpy as np

from oculomotor_env.analysis.evaluate import (
    MUSCLES,
    SPEED_THRESHOLD_DEG_S,
    _none_to_nan,
    _pyplot,
    flatten_summary,
    fmt,
    linear_fit_at,
    save_figure,
)

FIT_AMPLITUDES_DEG = (10.0, 20.0)


def load_metrics(dirs) -> list[dict]:
    """The metrics.json of each folder (clear errors for a missing or unreadable one)."""
    dirs = [Path(d) for d in dirs]
    if not dirs:
        raise ValueError("compare needs at least one evaluation folder")
    out = []
    for d in dirs:
        path = d / "metrics.json" if d.is_dir() or not d.suffix else d
        if not path.exists():
            raise FileNotFoundError(f"{path} does not exist (write it with: oculomotor evaluate ... --out {d})")
        try:
            m = json.loads(path.read_text())
        except json.JSONDecodeError as e:
            raise ValueError(f"{path} is not valid JSON: {e}") from None
        if not isinstance(m, dict) or "summary" not in m:
            raise ValueError(f"{path} has no 'summary': not a metrics.json of oculomotor evaluate")
        out.append(m)
    return out


def default_labels(metrics: list[dict], dirs) -> list[str]:
    """The policy names; repeated ones get their task appended, then (if still repeated) their folder name."""
    names = [str(m.get("policy", Path(d).name)) for m, d in zip(metrics, dirs)]
    names = [f"{n} ({m.get('task')})" if names.count(n) > 1 else n for n, m in zip(names, metrics)]
    return [f"{n} ({Path(d).name})" if names.count(n) > 1 else n for n, d in zip(names, dirs)]


def main_sequence_fit(saccades: dict | None, at=FIT_AMPLITUDES_DEG) -> dict:
    """{"peak_velocity_deg_s": [v(10), v(20)] or None, "duration_ms": [...] or None} by linear fits."""
    s = saccades or {}
    amp = _none_to_nan(s.get("amplitude_deg") or [])
    res = {}
    for key in ("peak_velocity_deg_s", "duration_ms"):
        y = _none_to_nan(s.get(key) or [])
        res[key] = linear_fit_at(amp, y, at) if y.size == amp.size and amp.size else None
    return res


def cell(stat: dict | None) -> str:
    if not stat or stat.get("mean") is None:
        return "n/a"
    lo, hi = (stat.get("interval95") or [None, None])[:2]
    if lo is None or hi is None:
        return fmt(stat["mean"])
    return f"{fmt(stat['mean'])} [{fmt(lo)}, {fmt(hi)}]"


def _esc(text) -> str:
    return str(text).replace("|", "\\|")


def comparison_table(metrics: list[dict], labels: list[str]) -> str:
    """The markdown table: rows = summary metrics (+ context and main-sequence rows), columns = labels."""
    flat = [dict(flatten_summary(m.get("summary") or {})) for m in metrics]
    names: list[str] = []
    for f in flat:
        names.extend(n for n in f if n not in names)
    lines = ["| metric | " + " | ".join(_esc(label) for label in labels) + " |",
             "|---|" + "---|" * len(labels)]

    def row(name, cells):
        lines.append(f"| {_esc(name)} | " + " | ".join(_esc(c) for c in cells) + " |")

    row("task", [m.get("task") or "n/a" for m in metrics])
    row("episodes (seeds)", [f"{m.get('episodes', 'n/a')} ({m['seeds'][0]}-{m['seeds'][1]})" if m.get("seeds")
                             else str(m.get("episodes", "n/a")) for m in metrics])
    for name in names:
        row(name, [cell(f.get(name)) for f in flat])
    fits = [main_sequence_fit(m.get("saccades")) for m in metrics]
    at = " / ".join(f"{a:g}" for a in FIT_AMPLITUDES_DEG)
    for key, label in (("peak_velocity_deg_s", f"main-sequence fit: peak velocity at {at} deg (deg/s)"),
                       ("duration_ms", f"main-sequence fit: duration at {at} deg (ms)")):
        row(label, ["n/a" if f[key] is None else " / ".join(fmt(v) for v in f[key]) for f in fits])
    return "\n".join(lines)


def compare(dirs, out, labels: list[str] | None = None, figures: bool = True) -> dict:
    """Write ``out/comparison.md`` and the overlay figures; return {"table", "labels", "files"}."""
    dirs = [Path(d) for d in dirs]
    metrics = load_metrics(dirs)
    if labels is None:
        labels = default_labels(metrics, dirs)
    labels = [str(x) for x in labels]
    if len(labels) != len(metrics):
        raise ValueError(f"{len(labels)} labels for {len(metrics)} evaluation folders; give one label per folder")
    out = Path(out)
    out.mkdir(parents=True, exist_ok=True)
    table = comparison_table(metrics, labels)
    files = plot_comparison(metrics, labels, out) if figures else []
    lines = ["# Policy comparison", "", "Written by `oculomotor compare` from:", ""]
    for label, d, m in zip(labels, dirs, metrics):
        lines.append(f"- **{label}**: `{d}` ({m.get('policy')} on {m.get('env_id')}{' ' + json.dumps(m['env_kwargs']) if m.get('env_kwargs') else ''}, "
                     f"{m.get('episodes')} episodes from seed {m.get('seed')}, created {m.get('created')})")
    lines += ["", "Cells: mean [2.5th, 97.5th percentile] of the per-episode values; n/a where there is no value.",
              "", table, ""]
    lines += [f"![{f}]({f})" for f in files]
    path = out / "comparison.md"
    tmp = path.with_name("comparison.md.tmp")
    tmp.write_text("\n".join(lines) + "\n")
    tmp.replace(path)
    return {"table": table, "labels": labels, "files": ["comparison.md"] + files}


def plot_comparison(metrics: list[dict], labels: list[str], out: Path) -> list[str]:
    plt = _pyplot()
    colors = plt.rcParams["axes.prop_cycle"].by_key()["color"]
    col = [colors[i % len(colors)] for i in range(len(metrics))]
    files = []

    fig, (a1, a2) = plt.subplots(1, 2, figsize=(10, 4))
    for m, label, c in zip(metrics, labels, col):
        s = m.get("saccades") or {}
        amp = _none_to_nan(s.get("amplitude_deg") or [])
        if not amp.size:
            continue
        grid = np.linspace(np.nanmin(amp), np.nanmax(amp), 2)
        for ax, key in ((a1, "peak_velocity_deg_s"), (a2, "duration_ms")):
            y = _none_to_nan(s.get(key) or [])
            ax.plot(amp, y, "o", color=c, ms=4, alpha=0.7, label=label)
            fit = linear_fit_at(amp, y, grid)
            if fit is not None:
                ax.plot(grid, fit, "-", color=c, lw=1)
    a1.set(xlabel="amplitude (deg)", ylabel="peak velocity (deg/s)", title="peak velocity")
    a2.set(xlabel="amplitude (deg)", ylabel=f"duration at {SPEED_THRESHOLD_DEG_S:g} deg/s (ms)", title="duration")
    for ax in (a1, a2):
        if ax.get_legend_handles_labels()[0]:
            ax.legend(fontsize=8)
    fig.suptitle("Main sequence (lines: least-squares fits)")
    fig.tight_layout()
    files.append(save_figure(fig, out / "main_sequence.png"))
    plt.close(fig)

    fig, axes = plt.subplots(1, 2, figsize=(10, 4), sharey=True)
    for ax, mu in zip(axes, MUSCLES):
        for m, label, c in zip(metrics, labels, col):
            curve = m.get("fixation_curve") or []
            x = np.array([b["center_deg"] for b in curve], dtype=float)
            for layer, ls in (("OL", "-"), ("GL", "--")):
                y = _none_to_nan([b["innervation"].get(f"{mu}_{layer}") for b in curve])
                ok = np.isfinite(y)
                if ok.any():
                    ax.plot(x[ok], y[ok], ls, color=c, marker="o", ms=3, label=f"{label} {layer}")
        ax.set(xlabel="horizontal gaze (deg, + abduction)", title=f"{mu} (OL solid, GL dashed)")
        if ax.get_legend_handles_labels()[0]:
            ax.legend(fontsize=7)
    axes[0].set_ylabel("innervation at fixation")
    fig.tight_layout()
    files.append(save_figure(fig, out / "innervation_vs_position.png"))
    plt.close(fig)

    fig, ax = plt.subplots(figsize=(6, 4))
    for m, label, c in zip(metrics, labels, col):
        p = m.get("velocity_profile_20deg")
        if p:
            ax.plot(p["time_ms"], _none_to_nan(p["speed_deg_s"]), color=c, label=f"{label} ({fmt(p['amplitude_deg'])} deg)")
    ax.axhline(SPEED_THRESHOLD_DEG_S, color="0.6", ls=":", lw=0.8)
    ax.set(xlabel="time from target jump (ms)", ylabel="eye speed (deg/s)", title="Velocity profile, ~20 deg saccade")
    if ax.get_legend_handles_labels()[0]:
        ax.legend(fontsize=8)
    fig.tight_layout()
    files.append(save_figure(fig, out / "velocity_profile_20deg.png"))
    plt.close(fig)

    fig, ax = plt.subplots(figsize=(6, 4))
    xs, ys = [], []
    for m, label, c in zip(metrics, labels, col):
        s = m.get("summary") or {}
        e, f = s.get("endpoint_error_deg") or {}, s.get("effort") or {}
        if e.get("mean") is None or f.get("mean") is None:
            continue
        xerr = np.array([[e["mean"] - e["interval95"][0]], [e["interval95"][1] - e["mean"]]])
        yerr = np.array([[f["mean"] - f["interval95"][0]], [f["interval95"][1] - f["mean"]]])
        ax.errorbar([e["mean"]], [f["mean"]], xerr=np.clip(xerr, 0, None), yerr=np.clip(yerr, 0, None), fmt="o",
                    color=c, capsize=3, label=label)
        xs.append(e["mean"])
        ys.append(f["mean"])
    for axis, values in (("x", xs), ("y", ys)):
        if values and min(values) > 0 and max(values) / min(values) > 100:  # policies orders of magnitude apart
            getattr(ax, f"set_{axis}scale")("log")
    ax.set(xlabel="endpoint error (deg)", ylabel="effort (sum of squared innervations)",
           title="Effort vs accuracy (mean, 95% interval)")
    if ax.get_legend_handles_labels()[0]:
        ax.legend(fontsize=8)
    fig.tight_layout()
    files.append(save_figure(fig, out / "effort_vs_accuracy.png"))
    plt.close(fig)
    return files
