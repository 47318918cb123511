"""The README matches the code and the committed results: generated blocks, set-up commands, CI."""

import json
import re
from pathlib import Path

from oculomotor_env.analysis.readme import RESULTS, blocks, render

ROOT = Path(__file__).resolve().parents[1]
README = (ROOT / "README.md").read_text()


def test_readme_generated_blocks_are_current():
    generated = blocks(json.loads(RESULTS.read_text()))
    assert set(generated) == {"params", "table1", "fails", "pretrained", "benchmark_saccade", "benchmark_fixation", "bench",
                              "calibration"}
    assert not any(body.startswith("(missing") for body in generated.values())
    for name in generated:
        assert f"<!-- {name}:start -->" in README, name
    assert render(README, generated) == README, "regenerate with: python -m oculomotor_env.analysis.readme"


def test_committed_results_have_every_figure():
    r = json.loads(RESULTS.read_text())
    assert r["checks"]
    for f in ("figure1_paths.png", "figure2_innervation.png", "figure3_tensions.png", "figure4_saccade.png"):
        assert (RESULTS.parent / f).exists()
        assert f"docs/reproduction/{f}" in README


def test_ci_runs_the_readme_test_command():
    commands = re.findall(r"```bash\n(.*?)\n```", README, re.S)
    assert len(commands) >= 2
    test_command = commands[1].strip()
    assert "pytest" in test_command
    assert test_command in (ROOT / ".ci" / "run").read_text()
    assert commands[0].strip().endswith("oculomotor reproduce")
