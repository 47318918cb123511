"""The README matches the code: parameter table, set-up commands, CI."""

import re
from pathlib import Path

from oculomotor_env.cli import params_markdown
from oculomotor_env.params import load_params

ROOT = Path(__file__).resolve().parents[1]
README = (ROOT / "README.md").read_text()


def test_readme_parameter_table_matches_file():
    block = re.search(r"<!-- params:start -->\n(.*)\n<!-- params:end -->", README, re.S)
    assert block, "parameter table markers missing"
    assert block.group(1) == params_markdown(load_params()), "regenerate with: oculomotor model info --markdown"


def test_ci_runs_the_readme_test_command():
    commands = re.findall(r"```bash\n(.*?)\n```", README, re.S)
    assert len(commands) >= 2
    test_command = commands[1].strip()
    assert "pytest" in test_command
    assert test_command in (ROOT / ".ci" / "run").read_text()
    assert "oculomotor simulate" in commands[0]
