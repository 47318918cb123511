"""The designed-sweep study (cells, a committed store) on a synthetic experiment: no training.

A store of fake trials (measures drawn from known distributions) stands in for a finished study, so
every table, figure and number of ``oculomotor study CONFIG.yaml`` is checked in seconds: the
intervals and tests against scipy.stats, the power computation against a published value and a
simulation, the success filter, the trial order and the store's git commits.
"""

import json
import subprocess
import zipfile
from pathlib import Path

import numpy as np
import pytest
from scipy import stats

pytest.importorskip("yaml", reason="needs the train extra")

from oculomotor_env.analysis.study import cells as study_cells  # noqa: E402
from oculomotor_env.analysis.study.inputs import MEASURES_VERSION  # noqa: E402
from oculomotor_env.analysis.study.stats import (hedges_g, minimal_detectable_effect,  # noqa: E402
                                                 one_sample_two_sided, t_test_power)
from training import store  # noqa: E402
from training.sweep import load_config, trial_configs, trial_name  # noqa: E402

CONFIG = """\
name: synth
algo: ppo
timesteps: 1000
store: store
env_kwargs: {task: saccade, w_torsion: 0.0}
cells:
  base: {seeds: [0, 1, 2, 3, 4, 5]}
  zero: {seeds: [0, 1, 2, 3, 4], env_kwargs: {plant_overrides: {layers.coupling_stiffness: 0.0}}}
  flat: {seeds: [0, 1, 2]}
  twod: {seeds: [0, 1, 2], timesteps: 2000, env_kwargs: {directions: 2d}}
evaluation: {episodes: 4, seed: 100}
study:
  success_min: 0.9
  contrasts: [[zero, base], [flat, base]]
"""


def _measures(rng, omg: float, success: float = 1.0, torsion_sd: float = 0.3) -> dict:
    m = {"task": "saccade", "episodes": 4, "seed": 100, "measures_version": MEASURES_VERSION}
    for mu in ("LR", "MR"):
        for ph in ("pre", "saccade", "fixation"):
            m[f"omg_{mu}_{ph}"] = float(omg + 0.02 * rng.standard_normal())
    m["omg_by_gaze"] = {f"{g:g}": {"LR": float(omg + 0.01 * g / 30), "MR": float(omg - 0.01 * g / 30)}
                        for g in (-10.0, 0.0, 10.0)}
    amp = rng.uniform(5, 30, 6)
    m["saccades"] = [{"amplitude_deg": float(a), "peak_velocity_deg_s": float(150 + 12 * a), "duration_ms":
                      float(25 + 2.5 * a + rng.standard_normal()), "skewness": float(0.5 - 0.005 * a), "success": True}
                     for a in amp]
    m["fixations_hvt_deg"] = [[float(h), float(v), float(torsion_sd * rng.standard_normal())]
                              for h, v in rng.uniform(-20, 20, (4, 2))]
    m.update(antagonist_n=4, antagonist_peak=0.03, antagonist_silenced=float(rng.uniform(0.5, 1.0)),
             antagonist_main_mean=0.01, antagonist_pre_mean=0.2, aph_slope_LR=float(0.6 + 0.05 * rng.standard_normal()),
             aph_slope_MR=0.7, tertiary_torsion_deg=0.4, tertiary_samples=10, torsion_sd_deg=torsion_sd,
             skewness=0.45, effort=float(30 + rng.standard_normal()), endpoint_error_deg=0.1, success_rate=success,
             diverged=0, peak_velocity_at_20deg=390.0, main_sequence_slope=12.0)
    return m


@pytest.fixture(scope="module")
def synthetic(tmp_path_factory):
    root = tmp_path_factory.mktemp("synth")
    (root / "study.yaml").write_text(CONFIG)
    spec = load_config(root / "study.yaml")
    rng = np.random.default_rng(7)
    shifts = {"base": 0.10, "zero": 0.02, "flat": 0.10, "twod": 0.05}
    for config in trial_configs(spec):
        name = trial_name(config)
        if name == "twod_seed2":  # not run yet
            continue
        success = 0.5 if name == "flat_seed1" else 1.0  # one run that did not learn its task
        steps = 2000 if config["cell"] == "twod" else 1000
        d = root / "store" / name
        d.mkdir(parents=True)
        rec = {"trial": {"name": name, "cell": config["cell"], "seed": config["seed"], "timesteps_done": steps,
                         "train_wall_s": 60.0, "evaluation_wall_s": 2.0, "weights_committed": False},
               "measures": _measures(rng, shifts[config["cell"]], success)}
        (d / "measures.json").write_text(json.dumps(rec))
        (d / "evaluations.json").write_text(json.dumps([{"timesteps": 500, "success_rate": 0.5, "endpoint_error_deg": 2.0},
                                                        {"timesteps": steps, "success_rate": success,
                                                         "endpoint_error_deg": 0.1}]))
    out = root / "report"
    r = study_cells.study_design(root / "study.yaml", out, progress=False)
    return {"root": root, "out": out, "r": r, "data": json.loads((out / "study.json").read_text()), "spec": spec}


def test_every_table_and_figure(synthetic):
    text = (synthetic["out"] / "report.md").read_text()
    for heading in ("## Conclusion", "## Headline numbers", "## Design and status", "## OL − GL innervation by saccade phase",
                    "### By gaze", "## Contrasts", "## Antagonist use", "## Main sequence", "## Listing's law",
                    "## APH slope", "## Accuracy and effort", "## Trials"):
        assert heading in text, heading
    for f in study_cells.FIGURES:
        p = synthetic["out"] / "figures" / f
        assert p.is_file() and p.stat().st_size > 5000, f
        assert f"figures/{f}" in text
    assert "Compute used" in text and "--only base_seed3" in text


def test_statuses_success_filter_and_missing(synthetic):
    by = {t["name"]: t["status"] for t in synthetic["data"]["trials"]}
    assert by["flat_seed1"] == "failed" and by["twod_seed2"] == "missing" and by["base_seed0"] == "counted"
    cells = synthetic["data"]["cells"]
    assert cells["flat"]["counted"] == 2 and cells["flat"]["failed"] == ["flat_seed1"]
    assert cells["twod"]["counted"] == 2 and cells["twod"]["declared"] == 3
    assert 1 not in cells["flat"]["seeds"]  # the failed run is kept out of the estimates
    assert "flat_seed1 | failed" in (synthetic["out"] / "report.md").read_text()


def test_intervals_and_tests_match_scipy(synthetic):
    c = synthetic["data"]["cells"]["base"]
    v = np.array(c["values"]["omg_LR_fixation"], float)
    lo, hi = stats.t.interval(0.95, v.size - 1, loc=v.mean(), scale=stats.sem(v))
    est = c["est"]["omg_LR_fixation"]
    assert est["mean"] == pytest.approx(v.mean()) and est["lo"] == pytest.approx(lo) and est["hi"] == pytest.approx(hi)
    t = c["tests"]["omg_LR_fixation"]
    assert t["p"] == pytest.approx(stats.ttest_1samp(v, 0.0).pvalue)
    assert t["d"] == pytest.approx(v.mean() / v.std(ddof=1))
    row = next(r for r in synthetic["data"]["contrasts"] if r["a"] == "zero" and r["measure"] == "omg_LR_fixation")
    a = np.array(synthetic["data"]["cells"]["zero"]["values"]["omg_LR_fixation"], float)
    assert row["p"] == pytest.approx(stats.ttest_ind(a, v, equal_var=False).pvalue)
    assert row["diff"] == pytest.approx(a.mean() - v.mean()) and row["p"] < 0.05  # 0.02 vs 0.10, SD 0.02
    pooled = np.sqrt(((a.size - 1) * a.var(ddof=1) + (v.size - 1) * v.var(ddof=1)) / (a.size + v.size - 2))
    assert row["g"] == pytest.approx((a.mean() - v.mean()) / pooled * (1 - 3 / (4 * (a.size + v.size) - 9)))


def test_null_contrast_reports_its_power(synthetic):
    row = next(r for r in synthetic["data"]["contrasts"] if r["a"] == "flat" and r["measure"] == "omg_LR_fixation")
    assert row["n_a"] == 2 and row["n_b"] == 6
    assert row["mde_d"] == pytest.approx(minimal_detectable_effect(2, 6))
    assert row["mde"] > 0
    assert row["mde_d"] > minimal_detectable_effect(5, 5)  # fewer seeds: a larger detectable effect


def test_power_against_a_known_case_and_a_simulation():
    # two-sided two-sample t-test, 5 per group, alpha 0.05, power 0.8: d = 2.024 (Cohen's tables; G*Power)
    assert minimal_detectable_effect(5, 5) == pytest.approx(2.0244, abs=5e-4)
    assert minimal_detectable_effect(10) == pytest.approx(0.9960, abs=5e-4)
    d = minimal_detectable_effect(5, 5)
    assert t_test_power(d, 5, 5) == pytest.approx(0.8, abs=1e-6)
    rng = np.random.default_rng(0)
    x = rng.standard_normal((20000, 5)) + d
    y = rng.standard_normal((20000, 5))
    assert (stats.ttest_ind(x, y, axis=1).pvalue < 0.05).mean() == pytest.approx(0.8, abs=0.015)
    assert t_test_power(0.0, 5, 5) == pytest.approx(0.05, abs=1e-9)
    assert minimal_detectable_effect(1) is None


def test_effect_sizes_and_one_sample_degenerate_cases():
    assert hedges_g([1.0], [2.0, 3.0]) is None and hedges_g([1.0, 1.0], [1.0, 1.0]) is None
    assert one_sample_two_sided([0.1, 0.1])["p"] is None
    r = one_sample_two_sided([0.1, 0.2, 0.3])
    assert r["p"] == pytest.approx(stats.ttest_1samp([0.1, 0.2, 0.3], 0).pvalue)


def test_trial_order_interleaves_cells_in_proportion(synthetic):
    names = [trial_name(c) for c in trial_configs(synthetic["spec"])]
    assert len(names) == 6 + 5 + 3 + 3 and len(set(names)) == len(names)
    first_half = names[: len(names) // 2]
    # stopped half way, every cell has about half its seeds
    assert sum(n.startswith("base_") for n in first_half) == 3 and sum(n.startswith("flat_") for n in first_half) >= 1


@pytest.mark.parametrize("text, match", [
    ("name: x\ntimesteps: 10\ncells: {a: {seeds: [0], bogus: 1}}\nenv_kwargs: {task: saccade}\n", "keys among"),
    ("name: x\ntimesteps: 10\nseeds: [0]\nfactors: {t: {a: {task: saccade}}}\ncells: {a: {seeds: [0]}}\n", "not both"),
    ("name: x\ntimesteps: 10\ncells: {a: {seeds: [0, 0]}}\nenv_kwargs: {task: saccade}\n", "distinct"),
    ("name: x\ntimesteps: 10\ncells: {a: {seeds: [0], timesteps: -5}}\nenv_kwargs: {task: saccade}\n", "timesteps"),
    ("name: x\ntimesteps: 10\ncells: {a: {seeds: [0]}}\n", "no task"),
])
def test_bad_cells_configs_name_the_problem(tmp_path, text, match):
    p = tmp_path / "bad.yaml"
    p.write_text(text)
    with pytest.raises(ValueError, match=match):
        load_config(p)


@pytest.mark.parametrize("study, match", [
    ("{contrasts: [[a, nope]]}", "nope"),
    ("{contrasts: [[a, b]], contrast_measures: [torsion_sd_deg, torsion_wobble]}", "torsion_wobble"),
])
def test_a_contrast_of_an_unknown_cell_or_measure_is_refused(tmp_path, study, match):
    p = tmp_path / "c.yaml"
    p.write_text("name: x\ntimesteps: 10\nstore: s\nenv_kwargs: {task: saccade}\ncells: {a: {seeds: [0]}, b: {seeds: [0]}}\n"
                 f"study: {study}\n")
    with pytest.raises(ValueError, match=match):
        study_cells.study_plan(load_config(p))


def test_the_listing_variant_config_pairs_the_variant_with_the_ol_gl_studys_cell():
    """Its saccade_2d cell is the OL/GL study's, trial for trial (the same names and settings), so the
    stored trials copied from that study are that cell; the variant cell differs only in the plant."""
    from training.sweep import resolve_trial, trial_configs, trial_name

    root = Path(__file__).resolve().parents[1] / "training" / "sweeps"
    spec, ol_gl = load_config(root / "listing_variant.yaml"), load_config(root / "ol_gl_v2.yaml")
    plan = study_cells.study_plan(spec)
    assert plan["contrasts"] == [["saccade_2d_four_recti", "saccade_2d"]] and plan["contrast_measures"][0] == "torsion_sd_deg"
    theirs = {trial_name(c): resolve_trial(ol_gl, c) for c in trial_configs(ol_gl) if c["cell"] == "saccade_2d"}
    ours = {trial_name(c): resolve_trial(spec, c) for c in trial_configs(spec)}
    for name, cell in theirs.items():
        assert ours[name] == cell
        variant = ours[name.replace("saccade_2d", "saccade_2d_four_recti")]
        assert variant["env_kwargs"] == {**cell["env_kwargs"], "variant": "four_recti"}
        assert {k: v for k, v in variant.items() if k != "env_kwargs"} == {k: v for k, v in cell.items() if k != "env_kwargs"}


def test_the_repositorys_study_config_is_the_stated_design():
    spec = load_config(Path(__file__).resolve().parents[1] / "training" / "sweeps" / "ol_gl_v2.yaml")
    seeds = {c: len(v.get("seeds", spec["seeds"])) for c, v in spec["cells"].items()}
    assert seeds == {"baseline": 10, "coupling_zero": 5, "coupling_strong": 5, "pulley_objective": 5, "noise": 5,
                     "saccade_2d": 5}
    assert spec["cells"]["coupling_strong"]["env_kwargs"]["plant_overrides"]["layers.coupling_stiffness"] == 10.0
    assert spec["cells"]["noise"]["env_kwargs"]["motor_noise"] == 0.1
    assert spec["cells"]["saccade_2d"]["env_kwargs"]["directions"] == "2d"
    assert Path(spec["store"]).parts[-3:] == ("docs", "ol_gl_study_v2", "trials")
    study_cells.study_plan(spec)


def test_store_strips_the_optimiser_and_commits_only_its_trials(tmp_path):
    src = tmp_path / "model.zip"
    with zipfile.ZipFile(src, "w") as z:
        for name in ("data", "policy.pth", "policy.optimizer.pth", "pytorch_variables.pth"):
            z.writestr(name, b"x" * 100)
    store.strip_optimizer(src, tmp_path / "small.zip")
    assert sorted(zipfile.ZipFile(tmp_path / "small.zip").namelist()) == ["data", "policy.pth", "pytorch_variables.pth"]

    repo = tmp_path / "repo"
    repo.mkdir()
    git = lambda *a: subprocess.run(["git", *a], cwd=repo, check=True, capture_output=True, text=True)  # noqa: E731
    git("init", "-q")
    git("-c", "user.name=t", "-c", "user.email=t@t", "commit", "-q", "--allow-empty", "-m", "init")
    git("config", "user.name", "t")
    git("config", "user.email", "t@t")
    (repo / "other.txt").write_text("staged, not the study's\n")
    git("add", "other.txt")
    st = repo / "store"
    (st / "a_seed0").mkdir(parents=True)
    (st / "a_seed0" / "measures.json").write_text("{}")
    (st / "half").mkdir()  # an export that never finished: no measures.json
    assert store.stored_trials(st) == [st / "a_seed0"] and not store.is_stored(st, "half")
    assert store.commit(st, ["a_seed0"], "trial a_seed0")
    assert not store.commit(st, ["a_seed0"], "again")  # nothing new
    files = git("show", "--name-only", "--format=", "HEAD").stdout.split()
    assert files == ["store/a_seed0/measures.json"]
    assert "other.txt" in git("diff", "--cached", "--name-only").stdout  # left staged, not committed


def test_field_of_action_means_split_the_gaze_bins_by_side():
    """LR's field of action is abduction (+), MR's adduction (-); bins within 10 deg of primary count for neither."""
    from oculomotor_env.analysis.study.cells import field_means

    by_gaze = {"-20": {"LR": 0.4, "MR": -0.3}, "-10": {"LR": 0.2, "MR": -0.1}, "0": {"LR": 9.0, "MR": 9.0},
               "5": {"LR": 9.0, "MR": 9.0}, "15": {"LR": -0.2, "MR": 0.5}, "25": {"LR": None, "MR": 0.7}}
    f = field_means(by_gaze)
    assert f["omg_LR_on"] == pytest.approx(-0.2) and f["omg_LR_off"] == pytest.approx(0.3)
    assert f["omg_MR_on"] == pytest.approx(-0.2) and f["omg_MR_off"] == pytest.approx(0.6)
    assert f["omg_LR_on_minus_off"] == pytest.approx(-0.5) and f["omg_MR_on_minus_off"] == pytest.approx(-0.8)
    assert field_means({})["omg_LR_on"] is None and field_means(None)["omg_MR_on_minus_off"] is None


def test_holm_adjusts_step_down_and_keeps_order():
    from oculomotor_env.analysis.study.cells import holm

    assert holm([0.01, 0.04, 0.03, None]) == pytest.approx([0.03, 0.06, 0.06, None], abs=1e-12)
    assert holm([0.5]) == [0.5] and holm([]) == []


def test_eligibility_and_a_plateau_stop_decide_which_trials_count():
    from oculomotor_env.analysis.study.cells import classify

    def t(name, **m):
        base = {"success_rate": 1.0, "endpoint_error_deg": 0.2, "effort": 30.0, "antagonist_silenced": 0.8}
        return {"name": name, "cell": "c", "stored": True, "budget": 1000, "timesteps_done": 1000, "measures": {**base, **m}}
    trials = [t("ok"), t("slow_effort", effort=60.0), t("loose", endpoint_error_deg=0.7), t("cocontracts", antagonist_silenced=0.2),
              {**t("plateau"), "timesteps_done": 400, "stopped": {"reason": "plateau"}}, {**t("short"), "timesteps_done": 400}]
    qp = {"c": {"qp": {"effort": 30.0}}}
    classify(trials, 0.9, {"endpoint_max_deg": 0.5, "effort_max_qp_ratio": 1.5, "antagonist_silenced_min": 0.5}, qp)
    status = {x["name"]: x["status"] for x in trials}
    assert status == {"ok": "counted", "slow_effort": "ineligible", "loose": "ineligible", "cocontracts": "ineligible",
                      "plateau": "counted", "short": "short"}
    assert "effort 2.0 x" in trials[1]["ineligible"][0] and trials[0]["effort_qp_ratio"] == pytest.approx(1.0)


def test_a_trial_records_its_plant_and_the_report_names_it():
    import hashlib

    from oculomotor_env.analysis.study.cells import plant_line
    from oculomotor_env.params import default_params_path

    rec = store.trial_plant({"env_id": "Oculomotor/Saccade-v0", "env_kwargs": {"action_mode": "rectified"}})
    assert rec["params_sha256"] == hashlib.sha256(default_params_path().read_bytes()).hexdigest()
    assert len(rec["plant_model_sha256"]) == 64
    assert "`plant_default.toml`" in plant_line([{"plant": rec}, {"plant": rec}])
    old = plant_line([{"plant": None, "code": {"commit": "0123456789abcdef"}}])
    assert "not recorded" in old and "0123456789ab" in old
    assert store.trial_plant({"env_id": "Oculomotor/NoSuchEnv-v0"}) is None


def test_the_report_shows_from_git_that_each_cells_plan_precedes_its_trials(tmp_path):
    import subprocess

    from oculomotor_env.analysis.study.cells import plan_precedence, precedence_section

    import os

    def git(*a, when="2026-01-02T00:00:00"):
        subprocess.run(["git", *a], cwd=tmp_path, check=True, capture_output=True,
                       env={**os.environ, "GIT_AUTHOR_NAME": "t", "GIT_AUTHOR_EMAIL": "t@t", "GIT_COMMITTER_NAME": "t",
                            "GIT_COMMITTER_EMAIL": "t@t", "GIT_COMMITTER_DATE": when, "GIT_AUTHOR_DATE": when})

    git("init", "-q")
    cfg = tmp_path / "study.yaml"
    cfg.write_text("cells:\n  a: {}\n")
    git("add", "study.yaml"), git("commit", "-qm", "plan", when="2026-01-01T00:00:00")
    (tmp_path / "store" / "a_seed0").mkdir(parents=True)
    (tmp_path / "store" / "a_seed0" / "meta.json").write_text("{}")
    (tmp_path / "store" / "b_seed0").mkdir(parents=True)
    (tmp_path / "store" / "b_seed0" / "meta.json").write_text("{}")
    git("add", "store"), git("commit", "-qm", "trials")
    cfg.write_text("cells:\n  a: {}\n  b: {}\n")  # b declared after its trial: the table says so
    git("add", "study.yaml"), git("commit", "-qm", "amend", when="2026-01-03T00:00:00")
    rows = plan_precedence(cfg, {"store": str(tmp_path / "store"), "cells": {"a": {}, "b": {}}})
    by = {r["cell"]: r for r in rows}
    assert by["a"]["precedes"] is True and by["b"]["precedes"] is False
    text = "\n".join(precedence_section(rows))
    assert "| a |" in text and "**no**" in text
    assert plan_precedence(cfg, {"store": None, "cells": {}}) is None
