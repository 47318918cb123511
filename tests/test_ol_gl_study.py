"""scripts/ol_gl_study.py on tiny synthetic metrics.json files with known values."""

import importlib.util
import json
import math
from pathlib import Path

import pytest

ROOT = Path(__file__).resolve().parents[1]
_spec = importlib.util.spec_from_file_location("ol_gl_study", ROOT / "scripts" / "ol_gl_study.py")
study = importlib.util.module_from_spec(_spec)
_spec.loader.exec_module(study)

HALF_3 = 4.303 * 0.1 / math.sqrt(3)  # t(0.975, 2) * s / sqrt(n) for per-seed means 0.1, 0.2, 0.3


def _bin(center, omg_lr, omg_mr, p2i_lr=20.0, p2i_mr=18.0, n=10):
    return {"center_deg": center, "n": n, "ol_minus_gl": {"LR": omg_lr, "MR": omg_mr},
            "pulley_to_insertion_mm": {"LR": p2i_lr, "MR": p2i_mr}}


def _episode(lr_fix, mr_fix, lr_sac, mr_sac, peak=None, amplitude=15.0):
    ant = None if peak is None else {"muscle": "MR", "GL": peak / 2, "OL": peak, "peak": peak}
    return {"amplitude_deg": amplitude, "antagonist_peak_innervation": ant,
            "ol_minus_gl": {"LR": {"fixation": lr_fix, "saccade": lr_sac}, "MR": {"fixation": mr_fix, "saccade": mr_sac}}}


def _write(path: Path, per_episode, curve, policy="agents/a", seed=0, agent=True):
    path.mkdir(parents=True)
    m = {"policy": policy, "task": "saccade", "episodes": len(per_episode), "seed": 100, "seeds": [100, 100 + len(per_episode) - 1],
         "agent": {"path": policy, "algo": "ppo", "seed": seed} if agent else None, "env_kwargs": {},
         "controller_kwargs": None, "diverged_episodes": 0, "per_episode": per_episode, "fixation_curve": curve}
    (path / "metrics.json").write_text(json.dumps(m))
    return str(path)


@pytest.fixture
def runs(tmp_path):
    """Group A: three seeds, LR fixation per-seed means 0.1/0.2/0.3 (each the mean of two episodes),
    MR 0.5/0.6/0.7. Group B: one run (4 episodes), OL < GL everywhere."""
    a = []
    for i, (lr, mr) in enumerate(((0.1, 0.5), (0.2, 0.6), (0.3, 0.7))):
        eps = [_episode(lr - 0.05, mr + 0.01, -0.1, -0.2, peak=0.01 if i else 0.2),
               _episode(lr + 0.05, mr - 0.01, -0.1, -0.2, peak=0.03, amplitude=12.0),
               _episode(None, None, None, None, peak=0.9, amplitude=8.0)]  # not a saccade > 10 deg: ignored
        curve = [_bin(-10.0, 0.1 + 0.1 * i, 0.6, p2i_lr=21.0 + i, p2i_mr=17.0),  # -> 0.2 [-0.048, 0.448]
                 _bin(0.0, 0.2 + 0.1 * i, 0.6, p2i_lr=20.0, p2i_mr=18.0),  # -> 0.3 [0.052, 0.548]
                 _bin(10.0, -0.3 + 0.1 * i, 0.6, p2i_lr=19.0, p2i_mr=19.5),  # seeds 1, 2 -> -0.15 [-0.785, 0.485]
                 {"center_deg": 20.0, "n": 0, "ol_minus_gl": {"LR": None, "MR": None},
                  "pulley_to_insertion_mm": {"LR": None, "MR": None}}]
        if i == 0:  # one seed without data at +10: that bin's interval is over the other two
            curve = curve[:2] + curve[3:]
        a.append(_write(tmp_path / f"a{i}", eps, curve, policy=f"agents/a{i}", seed=i))
    b_eps = [_episode(-0.02, -0.1, -0.05, -0.3, peak=0.2), _episode(-0.04, -0.1, -0.05, -0.3, peak=0.01),
             _episode(-0.06, -0.1, -0.05, -0.3, peak=0.02), _episode(-0.08, -0.1, -0.05, -0.3)]
    b = _write(tmp_path / "b", b_eps, [_bin(-10.0, -0.05, -0.1, 22.0, 16.0, n=40), _bin(0.0, -0.05, -0.1, 20.0, 18.0, n=25)],
               policy="qp-unconstrained", agent=False)
    return a, b, tmp_path


def _main(a, b, out, *extra):
    return study.main(["--group", f"PPO A={','.join(a)}", "--group", f"B={b}", "--out", str(out), *extra])


def test_t_quantiles():
    assert study.t975(2) == pytest.approx(4.303, abs=5e-4)
    assert study.t975(1) == pytest.approx(12.706, abs=5e-4)
    assert study.t975(10) == pytest.approx(2.228, abs=5e-4)
    assert study.t975(40) == pytest.approx(2.0211, abs=2e-4)
    assert study.t975(1000) == pytest.approx(1.9623, abs=2e-4)


def test_report_numbers_and_findings(runs):
    a, b, tmp = runs
    out = tmp / "docs" / "study.md"
    r = _main(a, b, out, "--no-figures")
    res, text = r["results"], out.read_text()
    # (i) across-seed t interval
    lr = res["PPO A"]["phase"][("LR", "fixation")]
    assert lr["mean"] == pytest.approx(0.2)
    assert lr["hi"] - lr["mean"] == pytest.approx(HALF_3, rel=1e-3)
    assert lr["mean"] - lr["lo"] == pytest.approx(HALF_3, rel=1e-3)
    assert (lr["n"], lr["n_pos"], lr["n_ge_d"]) == (3, 3, 3)
    assert "| PPO A | LR | +0.200 [-0.048, +0.448] | 3/3 | 3/3 | -0.100 [-0.100, -0.100] | 0/3 | 3 seeds |" in text
    # single run: bootstrap over its 4 episodes (values -0.02..-0.08: the interval lies inside their range)
    blr = res["B"]["phase"][("LR", "fixation")]
    assert blr["method"] == "bootstrap" and blr["n"] == 4 and blr["mean"] == pytest.approx(-0.05)
    assert -0.08 <= blr["lo"] < -0.05 < blr["hi"] <= -0.02
    assert "| B¹ | LR |" in text and "bootstrap over its episodes" in text
    # (ii) per-bin table: rows only for bins with data (not +20), CI across the seeds with data
    assert "| -10 | +0.200 [-0.048, +0.448] (3) | -0.050 (n=40) |" in text
    assert "| 0 | +0.300 [+0.052, +0.548] (3) | -0.050 (n=25) |" in text
    assert "| +10 | -0.150 [-0.785, +0.485] (2) | — |" in text  # seeds 1, 2: -0.2, -0.1 -> t(0.975, 1)
    assert "| +20 |" not in text
    # (v) findings
    f = "\n".join(r["findings"])
    assert ("PPO A: OL > GL for LR during fixation in 3/3 seeds (mean +0.200 [-0.048, +0.448])" not in f)  # CI includes 0
    assert "PPO A: OL − GL indistinguishable from 0 for LR during fixation" in f
    assert "PPO A: OL > GL for MR during fixation in 3/3 seeds (mean +0.600 [+0.352, +0.848]); meets the paper's margin" in f
    assert "interval above 0 at 0 deg; below 0 at none; includes 0 at -10, +10 deg" in f
    assert "B: OL < GL for LR during fixation in 4/4 episodes" in f
    assert "B: OL < GL for MR during fixation in 4/4 episodes (mean -0.100 [-0.100, -0.100])." in f
    assert "By gaze (bin means of one run, no interval): > 0 at none; < 0 at -10, 0 deg" in f
    assert "OL > GL for both LR and MR during fixation (interval above 0): none." in f
    assert "OL < GL for LR or MR during fixation (interval below 0): B." in f
    # (iii) antagonist: saccades > 10 deg only; per-seed fraction silenced 1/2, 1, 1 -> mean 5/6
    ant = res["PPO A"]["antagonist"]
    assert (ant["n_saccades"], ant["n_silenced"]) == (6, 5)
    assert ant["fraction_silenced"]["mean"] == pytest.approx(5 / 6)
    assert ant["peak"]["mean"] == pytest.approx((0.115 + 0.02 + 0.02) / 3)
    assert "antagonist peak innervation < 0.05 (silenced) in 5/6 saccades > 10 deg (83%)" in f
    assert res["B"]["antagonist"]["n_saccades"] == 3 and res["B"]["antagonist"]["n_silenced"] == 2
    # (iv) pulley-to-insertion: bin means and range
    pl = res["PPO A"]["pulley"]["LR"]
    assert pl["by_bin"] == {-10.0: pytest.approx(22.0), 0.0: pytest.approx(20.0), 10.0: pytest.approx(19.0)}
    assert pl["range"] == pytest.approx(3.0)
    assert "| PPO A | -10 … +10 | 3 | 3.00 | 2.50 |" in text
    # inputs and the commands that produced them
    assert f"oculomotor evaluate --policy agents/a1 --task saccade --episodes 3 --seed 100 --out {a[1]}" in text
    assert f"oculomotor evaluate --policy qp-unconstrained --task saccade --episodes 4 --seed 100 --out {b}" in text
    # skeleton around the block
    assert text.startswith("# ") and "## Question" in text and "## Method" in text and "To be filled in" in text
    assert text.index("## Question") < text.index(study.BEGIN) < text.index(study.END) < text.index("## Conclusion")


def test_markers_keep_hand_written_sections(runs):
    a, b, tmp = runs
    out = tmp / "study.md"
    out.write_text(f"# Mine\n\nhand-written intro\n\n{study.BEGIN}\nold numbers\n{study.END}\n\n## Conclusion\nmine too\n")
    r = _main(a, b, out, "--figures", str(tmp / "figs"))
    text = out.read_text()
    assert text.startswith("# Mine\n\nhand-written intro\n\n" + study.BEGIN)
    assert text.endswith(study.END + "\n\n## Conclusion\nmine too\n")
    assert "old numbers" not in text and "### Findings" in text
    assert [p.name for p in r["figures"]] == list(study.FIGURES) and all(p.stat().st_size > 0 for p in r["figures"])
    assert "](figs/ol_minus_gl_vs_gaze.png)" in text
    _main(a, b, out, "--figures", str(tmp / "figs"))
    assert out.read_text() == text  # deterministic (seeded bootstrap): a rerun changes nothing


def test_file_without_markers_is_refused(runs):
    a, b, tmp = runs
    out = tmp / "study.md"
    out.write_text("# hand-written, no markers\n")
    with pytest.raises(SystemExit):
        _main(a, b, out, "--no-figures")
    assert out.read_text() == "# hand-written, no markers\n"


def test_bad_group_specs(runs, tmp_path):
    a, b, _ = runs
    for spec in ("no-equals-sign", "=dir", "label="):
        with pytest.raises(SystemExit):
            study.main(["--group", spec, "--out", str(tmp_path / "x.md"), "--no-figures"])
    with pytest.raises(SystemExit):
        study.main(["--group", f"A={b}", "--group", f"A={b}", "--out", str(tmp_path / "x.md"), "--no-figures"])
    with pytest.raises(SystemExit):
        study.main(["--group", f"A={tmp_path / 'missing'}", "--out", str(tmp_path / "x.md"), "--no-figures"])
