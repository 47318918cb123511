"""The oculomotor command line: model info, export and the demonstration simulation."""

import json
import subprocess
import sys

import mujoco

from oculomotor_env.cli import main
from oculomotor_env.model import STRANDS, SUSPENSIONS


def test_model_info_lists_strands_suspensions_and_units(capsys):
    assert main(["model", "info"]) == 0
    out = capsys.readouterr().out
    for name in STRANDS + SUSPENSIONS:
        assert name in out
    for unit in ("gf", "mm", "gf/mm", "N m/rad", "L0/s"):
        assert unit in out
    assert "nq=22 nv=20 nu=14 (8 strands + 6 orbital-tissue)" in out and "+ 2 layer couplings" in out


def test_model_info_json(capsys):
    assert main(["model", "info", "--json"]) == 0
    info = json.loads(capsys.readouterr().out)
    assert [s["name"] for s in info["strands"]] == list(STRANDS)
    assert len(info["suspensions"]) == 16
    assert info["mujoco_version"] == mujoco.__version__
    assert info["parameters"]["globe.radius"] == {"value": 12.0, "unit": "mm", "status": "read",
                                                   "source": info["parameters"]["globe.radius"]["source"]}


def test_model_export(tmp_path, capsys):
    path = tmp_path / "sub" / "eye.xml"
    assert main(["model", "export", str(path)]) == 0
    m = mujoco.MjModel.from_xml_path(str(path))
    assert m.nu == 14 and m.ntendon == 26


def test_simulate_prints_what_it_did(capsys):
    assert main(["simulate", "--pulse-ms", "40"]) == 0
    out = capsys.readouterr().out
    assert "Tonic fixation" in out and "peak speed" in out and "Passive release" in out


def test_bad_arguments_give_clear_errors(tmp_path, capsys):
    assert main(["simulate", "--tonic", "1.5"]) == 2
    assert "--tonic 1.5 is outside [0, 1]" in capsys.readouterr().err
    bad = tmp_path / "p.toml"
    bad.write_text("[globe]\n")
    assert main(["model", "info", "--params", str(bad)]) == 2
    assert "error:" in capsys.readouterr().err
    assert main(["model", "info", "--params", str(tmp_path / "missing.toml")]) == 2


def test_console_script_installed():
    r = subprocess.run([sys.executable, "-m", "oculomotor_env.cli", "model", "info", "--json"], capture_output=True, text=True)
    assert r.returncode == 0, r.stderr
    assert json.loads(r.stdout)["nv"] == 20


def test_bench_quick_writes_every_figure(tmp_path):
    """``oculomotor bench --quick``: the schema and sane values, not the speeds (no timing assertions)."""
    import json

    from oculomotor_env.bench import main

    main(out=tmp_path, quick=True, quiet=True)
    r = json.loads((tmp_path / "bench.json").read_text())
    for key in ("raw_physics_steps_per_s", "raw_physics_env_actions_steps_per_s", "env_steps_per_s",
                "qp_decisions_per_s", "ppo_train_steps_per_s"):
        assert r[key] > 0, key
    for key in ("env_overhead_ratio", "qp_cost_ratio"):
        assert 0.5 < r[key] < 1000, key
    assert set(r["vector_steps_per_s"]) == {"batched_1_thread", "batched_2_threads", "async_2_workers"}
    assert all(v > 0 for v in r["vector_steps_per_s"].values())
    assert {"mujoco", "python", "numpy", "torch", "cpu"} <= set(r["machine"])
    assert set(r["targets"]) == {"env_overhead_ratio", "qp_cost_ratio", "vector_2_threads_over_1_thread",
                                 "vector_2_threads_over_single_env"}
    assert "| env overhead ratio" in (tmp_path / "bench.md").read_text()
