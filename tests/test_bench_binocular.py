"""``oculomotor bench --quick`` writes the binocular figures (the fields and the table rows, never their
values: timing is no pass/fail criterion). The other sections are replaced by the committed run's
figures, so that the test takes seconds; the binocular section runs for real, at quick sizes with
fewer batched envs."""

import json
from pathlib import Path
from types import SimpleNamespace

import pytest

from oculomotor_env import bench

COMMITTED = Path(__file__).resolve().parents[1] / "docs" / "benchmark" / "bench" / "bench.json"
BEFORE_CEILINGS = COMMITTED.with_name("bench_before_ceilings.json")
NEW_FIELDS = ("binocular_env_steps_per_s", "binocular_monocular_env_steps_per_s", "binocular_step_ratio",
              "binocular_physics_steps_per_s", "binocular_monocular_physics_steps_per_s", "binocular_physics_ratio")


@pytest.fixture
def other_sections_stubbed(monkeypatch):
    """Every section but the binocular one returns the committed run's figures for its keys."""
    old = json.loads(COMMITTED.read_text())

    def picked(*prefixes):
        return {k: v for k, v in old.items() if k.startswith(prefixes)}

    monkeypatch.setattr(bench, "_episodes", lambda n_env, n_phys: SimpleNamespace(env=SimpleNamespace(close=lambda: None),
                                                                                 n_sub=5))
    monkeypatch.setattr(bench, "_episode_runs", lambda s: (None, None, None))
    monkeypatch.setattr(bench, "bench_physics_and_env", lambda *a, **k: picked("raw_physics", "env_"))
    monkeypatch.setattr(bench, "bench_qp", lambda *a, **k: picked("qp_"))
    monkeypatch.setattr(bench, "bench_vector", lambda *a, **k: picked("vector_"))
    monkeypatch.setattr(bench, "bench_ppo", lambda *a, **k: (picked("ppo_"), old["machine"]["torch"]))
    sizes = bench._sizes
    monkeypatch.setattr(bench, "_sizes", lambda quick: {**sizes(quick), "n_vec_envs": 3})
    return old


def test_quick_bench_writes_the_binocular_fields(tmp_path, other_sections_stubbed):
    bench.main(out=tmp_path, quick=True, quiet=True)
    r = json.loads((tmp_path / "bench.json").read_text())
    assert r["settings"]["quick"] is True and r["settings"]["binocular_vector_envs"] == 3
    for key in NEW_FIELDS:
        assert isinstance(r[key], float) and r[key] > 0, key
    assert set(r["binocular_vector_steps_per_s"]) == {"batched_1_thread", "batched_2_threads"}
    assert all(v > 0 for v in r["binocular_vector_steps_per_s"].values())
    assert r["binocular_vector_envs"] == 3
    assert 0 < r["binocular_vector_physics_share_1_thread"] <= 1
    t = r["targets"]["binocular_step_ratio"]
    assert t["target"] == "<= 2.2" and t["value"] == r["binocular_step_ratio"] and isinstance(t["met"], bool)
    assert "binocular_step_ratio" in r["definitions"] and "binocular_vector_steps_per_s" in r["definitions"]
    md = (tmp_path / "bench.md").read_text()
    for row in ("| BinocularSaccade-v0, single env |", "|   binocular env step / monocular env step |",
                "|   physics alone, binocular / monocular |",
                "| batched binocular env (BinocularFixation-v0), 3 envs, 2 threads |",
                "|   physics share of the batched binocular step, 1 thread |"):
        assert row in md, row
    assert f"| {r['binocular_step_ratio']:.2f} | <= 2.2 |" in md


def test_the_table_of_a_run_without_binocular_figures_is_unchanged():
    """A bench.json written before the binocular section and the peer's ceiling (the run committed before
    them) renders as its committed bench.md, row for row: new rows are added only where their figures are."""
    old = json.loads(BEFORE_CEILINGS.read_text())
    assert "binocular_step_ratio" not in old and "rtf_ratio_physics_only" not in old["peer"]
    assert bench.format_table(old) + "\n" == BEFORE_CEILINGS.with_suffix(".md").read_text()


def test_the_committed_run_renders_as_its_table():
    """The committed run (docs/performance.md shows its table) has every section, and bench.md is its table."""
    run = json.loads(COMMITTED.read_text())
    assert "binocular_step_ratio" in run and "rtf_ratio_physics_only" in run["peer"]
    assert bench.format_table(run) + "\n" == (COMMITTED.parent / "bench.md").read_text()
