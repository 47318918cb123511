"""The oculomotor command line: model info, export, the demonstration simulation, the command registry
and where commands write by default."""

import json
import subprocess
import sys

import mujoco
import pytest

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


def test_argument_errors_are_one_line_with_status_2(capsys):
    """argparse's own errors (a bad value, an unknown or missing argument) in every registered
    command are one line with status 2, as the documentation says of every error."""
    from oculomotor_env.cli import COMMANDS

    cases = [[], ["nope"], ["model"], ["dataset", "--episodes", "x"], ["model", "info", "--json", "--markdown"]]
    cases += [name.split() + ["--no-such-option"] for name in COMMANDS]
    for argv in cases:
        with pytest.raises(SystemExit) as e:
            main(argv)
        assert e.value.code == 2, argv
        err = capsys.readouterr().err
        assert err.count("\n") == 1 and err.startswith("error: oculomotor") and "usage:" not in err, (argv, err)
    with pytest.raises(SystemExit) as e:
        main(["dataset", "--help"])
    assert e.value.code == 0 and capsys.readouterr().out.startswith("usage: oculomotor dataset")  # help keeps the usage


def test_only_soak_and_sweep_exit_with_status_1():
    """The documentation's exception to "every error is status 2": status 1 is a failing result."""
    import ast
    import inspect

    from oculomotor_env import cli

    tree = ast.parse(inspect.getsource(cli))
    ones = {f.name for f in ast.walk(tree) if isinstance(f, ast.FunctionDef)
            for ret in ast.walk(f) if isinstance(ret, ast.Return) and ret.value is not None
            for c in ast.walk(ret.value) if isinstance(c, ast.Constant) and type(c.value) is int and c.value == 1}
    assert ones == {"cmd_soak", "cmd_sweep"}, ones


def test_console_script_installed():
    r = subprocess.run([sys.executable, "-m", "oculomotor_env.cli", "model", "info", "--json"], capture_output=True, text=True)
    assert r.returncode == 0, r.stderr
    assert json.loads(r.stdout)["nv"] == 20


@pytest.mark.slow
def test_bench_quick_writes_every_figure(tmp_path):
    """``oculomotor bench --quick --peer``: the schema and sane values, not the speeds (no timing
    assertions); the peer section has its figures with opensim installed, else a recorded reason."""
    import json

    from oculomotor_env.bench import main

    main(out=tmp_path, quick=True, quiet=True, peer=True)
    r = json.loads((tmp_path / "bench.json").read_text())
    for key in ("raw_physics_steps_per_s", "raw_physics_env_actions_steps_per_s", "env_steps_per_s",
                "qp_decisions_per_s", "ppo_train_steps_per_s", "ppo_train_steps_per_s_subproc",
                "ppo_train_steps_per_s_batched", "ppo_train_steps_per_s_batched_16"):
        assert r[key] > 0, key
    for key in ("env_overhead_ratio", "qp_cost_ratio"):
        assert 0.5 < r[key] < 1000, key
    assert set(r["vector_steps_per_s"]) == {"batched_1_thread", "batched_2_threads", "batched_physics_only_1_thread",
                                            "batched_physics_only_2_threads", "async_2_workers"}
    assert all(v > 0 for v in r["vector_steps_per_s"].values())
    assert 0 < r["vector_physics_share_1_thread"] <= 1 and r["vector_physics_only_2_threads_over_1_thread"] > 0
    for split in r["ppo_time_split"].values():
        assert set(split) == {"update", "env", "transfer", "rollout_other"}
        assert all(0 <= v <= 1 for v in split.values()) and 0.5 < sum(split.values()) <= 1.0001
    assert {"mujoco", "python", "numpy", "torch", "cpu"} <= set(r["machine"])
    for key in ("binocular_env_steps_per_s", "binocular_monocular_env_steps_per_s", "binocular_step_ratio",
                "binocular_physics_ratio"):
        assert r[key] > 0, key
    assert set(r["binocular_vector_steps_per_s"]) == {"batched_1_thread", "batched_2_threads"}
    targets = {"env_overhead_ratio", "qp_cost_ratio", "vector_2_threads_over_1_thread", "vector_2_threads_over_single_env",
               "binocular_step_ratio"}
    peer = r["peer"]
    if "skipped" in peer:
        assert "opensim" in peer["skipped"] and r["peer_rtf_ratio"] is None
    else:
        assert peer["step_s"] == 0.01 and peer["integrator_accuracy"] == 1e-3 and peer["excitation"] == 0.1
        for key in ("peer_real_time_factor", "peer_integrate_only_real_time_factor", "ours_real_time_factor", "rtf_ratio",
                    "ours_physics_only_real_time_factor", "rtf_ratio_physics_only"):
            assert peer[key] > 0, key
        # the ceiling is the same episodes' physics alone, timed in the same rounds
        assert peer["rtf_ratio_physics_only"] == peer["ours_physics_only_real_time_factor"] / peer["peer_real_time_factor"]
        assert r["peer_rtf_ratio"] == peer["rtf_ratio"]
        targets.add("peer_rtf_ratio")
    assert set(r["targets"]) == targets
    assert r["time_to_success"] == {"skipped": "not requested (oculomotor bench --time-to-success)"}  # opt-in
    md = (tmp_path / "bench.md").read_text()
    assert "| env overhead ratio" in md and "PPO time split" in md and "binocular env step / monocular env step" in md


def test_bench_peer_skipped_cleanly_without_opensim(monkeypatch):
    """No opensim: the peer section records why (with the install hint) instead of failing."""
    import sys

    from oculomotor_env.bench import peer_section

    monkeypatch.setitem(sys.modules, "opensim", None)  # makes ``import opensim`` raise ImportError
    section = peer_section(quick=True, repeats=1)
    assert set(section) == {"skipped"}
    assert "opensim is not installed" in section["skipped"] and "[peer]" in section["skipped"]


def test_peer_model_and_licence_are_shipped():
    from oculomotor_env.peers import jeyerl

    assert jeyerl.MODEL_FILE.exists() and "<Millard2012EquilibriumMuscle" in jeyerl.MODEL_FILE.read_text()
    assert "MIT License" in jeyerl.LICENSE_FILE.read_text()


def test_help_lists_every_registered_command(capsys):
    import pytest

    from oculomotor_env.cli import COMMANDS

    with pytest.raises(SystemExit) as e:
        main(["--help"])
    assert e.value.code == 0
    out = capsys.readouterr().out
    names = {name.split()[0] for name in COMMANDS}
    assert {"model", "reproduce", "tune-pulleys", "calibrate", "physiology", "record", "view", "cache-start-states",
            "train", "sweep", "study", "curves", "evaluate", "dataset", "compare", "bench", "soak", "simulate",
            "listing", "variant", "capacity", "load-sharing", "effort-diagnosis"} <= names
    assert {"model info", "model export"} <= set(COMMANDS)
    for name in names:
        assert f"    {name}" in out, name


def test_default_outputs_are_under_oculomotor_output_not_docs():
    """Every output with a default goes to ./oculomotor-output/<name>/, never into docs/ or the package."""
    import argparse
    from pathlib import Path

    from oculomotor_env.cli import COMMANDS, OUTPUT_ROOT

    defaults = {}
    for cmd in COMMANDS.values():
        parser = argparse.ArgumentParser()
        cmd.arguments(parser)
        values = {a.dest: a.default for a in parser._actions}
        for attr, _, _ in () if callable(cmd.outputs) else cmd.outputs:
            if values.get(attr) is not None:
                defaults[cmd.name] = values[attr]
    assert defaults == {"reproduce": "oculomotor-output/reproduction", "tune-pulleys": "oculomotor-output/tuning",
                        "calibrate": "oculomotor-output/calibration", "curves": "oculomotor-output/curves",
                        "record": "oculomotor-output/record/saccade_qp.mp4",
                        "listing": "oculomotor-output/listing", "variant": "oculomotor-output/variant",
                        "capacity": "oculomotor-output/capacity", "load-sharing": "oculomotor-output/load_sharing",
                        "effort-diagnosis": "oculomotor-output/effort_diagnosis",
                        "sweep": "runs/sweeps"}  # training runs and sweeps: runs/ (train: runs/<task>_<algo>_seed<k>)
    for name, path in defaults.items():
        assert Path(path).parts[0] == ("runs" if name == "sweep" else OUTPUT_ROOT) and "docs" not in Path(path).parts


def test_default_output_is_written_in_the_current_directory(tmp_path, monkeypatch, capsys):
    """``oculomotor curves`` with its default --out, run in an empty folder: it writes under
    oculomotor-output/curves/ there, says so, and leaves the package's docs alone."""
    from pathlib import Path

    root = Path(__file__).resolve().parents[1]
    committed = {p: p.read_bytes() for p in (root / "docs" / "warm_start").iterdir()}
    for seed, error in ((0, 6.0), (1, 4.0)):
        run = tmp_path / "runs" / f"fixation_ppo_scratch_seed{seed}"
        run.mkdir(parents=True)
        (run / "meta.json").write_text("{}")
        (run / "evaluations.json").write_text(json.dumps(
            [{"timesteps": t, "endpoint_error_deg": error * k, "success_rate": 0.5} for t, k in ((50_000, 2), (150_000, 1))]))
    monkeypatch.chdir(tmp_path)
    assert main(["curves", "--name", "fixation", "--group", "PPO=runs/fixation_ppo_scratch_seed*",
                 "--max-steps", "200000"]) == 0
    out = capsys.readouterr().out
    written = tmp_path / "oculomotor-output" / "curves"
    assert (written / "fixation.png").exists() and (written / "curves.json").exists()
    assert "wrote oculomotor-output/curves/fixation.png" in out
    assert json.loads((written / "curves.json").read_text())["fixation"]["PPO"]["reached_steps"] == [150_000, 150_000]
    assert sorted(p.name for p in tmp_path.iterdir()) == ["oculomotor-output", "runs"]  # no docs/ here
    assert {p: p.read_bytes() for p in (root / "docs" / "warm_start").iterdir()} == committed
