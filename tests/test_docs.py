"""The README and the documentation site match the code and the committed results: generated
blocks (in whichever file holds each), set-up commands, CI, the README's length and quickstart,
every ```python block of the README and of docs/ (run), and a strict build of the site.

Every ```python block of README.md and docs/**/*.md is run, each in a fresh interpreter from a
temporary working directory (so nothing is written into the checkout), with ``MUJOCO_GL=egl``
on Linux unless set. A block that cannot run here (it needs a display, hours of compute or the
network) starts with a marker comment that gives the reason, shown in the rendered page and in
pytest's skip summary::

    # skip in tests: opens MuJoCo's viewer, which needs a display

Every ```bash block is run the same way, by ``bash -e -u`` with the environment's ``oculomotor`` and
``python`` first on the PATH, unless its first line is the same marker: a block that finishes in
well under 30 s is run, so a new fast shell example is tested by default; a long one (training,
an install, a server, hours of evaluation) says why it is not. Its ``pip install`` lines are not run
(the suite runs in the installed environment); the extras they name must exist. Shell examples are
written as ```bash fences (another shell tag or an untagged fence fails a test), other text as
```text.
"""

import importlib.util
import json
import os
import re
import subprocess
import sys
import time
from pathlib import Path

import pytest

from oculomotor_env.analysis.readme import RESULTS, block_files, block_names, blocks, render

try:
    import mktestdocs
except ImportError:  # the dev extra has it
    mktestdocs = None

ROOT = Path(__file__).resolve().parents[1]
README = (ROOT / "README.md").read_text()
SKIP_MARKER = re.compile(r"^#\s*skip in tests:\s*(.*?)\s*$")
BLOCK_TIMEOUT_S = 120  # a block should take a few seconds; this only stops a runaway one


def doc_files(root: Path = ROOT) -> list[Path]:
    """README.md and every page under docs/ (subfolders included), in a fixed order."""
    return [root / "README.md"] + sorted((root / "docs").rglob("*.md"))


def python_blocks(text: str) -> list[tuple[str, str | None]]:
    """(code, skip reason or None) of each ```python block of a markdown text (mktestdocs parses them)."""
    out = []
    for code in mktestdocs.grab_code_blocks(text, lang="python"):
        first = code.lstrip("\n").split("\n", 1)[0]
        m = SKIP_MARKER.match(first)
        out.append((code, m.group(1) if m else None))
    return out


def shell_blocks(text: str) -> list[tuple[str, str | None]]:
    """(code, skip reason or None) of each ```bash block of a markdown text."""
    out = []
    for code in mktestdocs.grab_code_blocks(text, lang="bash"):
        first = code.lstrip("\n").split("\n", 1)[0]
        m = SKIP_MARKER.match(first)
        out.append((code, m.group(1) if m else None))
    return out


def _doc_block_params():
    if mktestdocs is None:
        return [pytest.param(None, None, id="mktestdocs-missing",
                             marks=pytest.mark.skip(reason="mktestdocs is not installed: pip install -e '.[dev]'"))]
    params = []
    for path in doc_files():
        for i, (code, reason) in enumerate(python_blocks(path.read_text())):
            name = f"{path.relative_to(ROOT).as_posix()}:{i + 1}"
            marks = [pytest.mark.skip(reason=f"{name}: {reason}")] if reason is not None else []
            params.append(pytest.param(name, code, id=name, marks=marks))
    return params
BLOCKS = {"params", "table1", "fails", "pretrained", "benchmark_saccade", "benchmark_fixation", "bench", "calibration",
          "headline", "curves", "olgl3", "variant"}


def test_generated_blocks_are_current_in_every_file():
    generated = blocks(json.loads(RESULTS.read_text()))
    assert set(generated) == BLOCKS
    assert not any(body.startswith("(missing") for body in generated.values())
    files = block_files()
    assert ROOT / "README.md" in files
    placed = {name for names in files.values() for name in names}
    assert BLOCKS <= placed, f"no file holds {sorted(BLOCKS - placed)}"
    for path in files:
        text = path.read_text()
        assert render(text, generated) == text, \
            f"{path.relative_to(ROOT)} is stale; regenerate with: python -m oculomotor_env.analysis.readme"


def test_blocks_live_in_the_pages_of_their_content():
    files = {path.relative_to(ROOT).as_posix(): names for path, names in block_files().items()}
    where = {"params": "docs/plant.md", "table1": "docs/reproduction.md", "pretrained": "docs/training.md",
             "benchmark_saccade": "docs/evaluation.md", "benchmark_fixation": "docs/evaluation.md",
             "bench": "docs/performance.md", "calibration": "docs/physiology.md", "headline": "README.md",
             "curves": "docs/training.md", "variant": "docs/variant.md"}
    for name, page in where.items():
        assert name in files.get(page, []), (name, page)


def test_render_rewrites_every_occurrence_and_only_named_blocks(tmp_path):
    text = ("a <!-- x:start -->old<!-- x:end --> b\n<!-- x:start -->\nold\n<!-- x:end -->\n"
            "<!-- keep:start -->hand<!-- keep:end -->")
    out = render(text, {"x": "new"})
    assert out == "a <!-- x:start -->new<!-- x:end --> b\n<!-- x:start -->\nnew\n<!-- x:end -->\n" \
                  "<!-- keep:start -->hand<!-- keep:end -->"
    (tmp_path / "docs" / "sub").mkdir(parents=True)
    (tmp_path / "README.md").write_text("no blocks")
    (tmp_path / "docs" / "sub" / "page.md").write_text(text)
    assert block_files(tmp_path) == {tmp_path / "docs" / "sub" / "page.md": ["x", "x", "keep"]}
    assert block_names(README) and "headline" in block_names(README)


def test_committed_results_have_every_figure():
    r = json.loads(RESULTS.read_text())
    assert r["checks"]
    page = (ROOT / "docs" / "reproduction.md").read_text()
    for f in ("figure1_paths.png", "figure2_innervation.png", "figure3_tensions.png", "figure4_saccade.png"):
        assert (RESULTS.parent / f).exists()
        assert f"](reproduction/{f})" in page
    headline = re.findall(r"!\[[^\]]*\]\(([^)]+)\)", README)
    assert headline and all((ROOT / p).exists() for p in headline)


def test_ci_runs_the_readme_test_command():
    commands = [c.split("\n", 1)[1] if SKIP_MARKER.match(c.split("\n", 1)[0]) else c  # without a skip marker
                for c in re.findall(r"```bash\n(.*?)\n```", README, re.S)]
    assert len(commands) >= 2
    test_command = commands[1].strip()
    assert "pytest" in test_command
    assert test_command in (ROOT / ".ci" / "run").read_text()
    assert commands[0].strip().endswith("oculomotor reproduce")


def test_readme_is_short_and_links_into_the_site():
    assert len(README) <= 10_000, len(README)
    links = re.findall(r"\]\((docs/[^)#]+\.md)\)", README)
    assert len(links) >= 10
    for link in links:
        assert (ROOT / link).exists(), link
    assert "mkdocs serve" in README


def test_readme_quickstart_runs(tmp_path):
    code = re.findall(r"```python\n(.*?)\n```", README, re.S)[0]
    assert len(code.strip().splitlines()) <= 12
    out = subprocess.run([sys.executable, "-c", code], capture_output=True, text=True, timeout=300, cwd=tmp_path)
    assert out.returncode == 0, out.stderr[-2000:]
    success, error = out.stdout.split()[-2:]
    assert success == "True" and float(error) < 1.0


# untagged fences still to be tagged ```bash (with a skip marker): (page, first line) -> why not run
UNTAGGED_LONG_SHELL: dict = {}


def _shell_block_params():
    if mktestdocs is None:
        return [pytest.param(None, None, id="mktestdocs-missing",
                             marks=pytest.mark.skip(reason="mktestdocs is not installed: pip install -e '.[dev]'"))]
    params = []
    for path in doc_files():
        for i, (code, reason) in enumerate(shell_blocks(path.read_text())):
            name = f"{path.relative_to(ROOT).as_posix()}:bash{i + 1}"
            marks = [pytest.mark.skip(reason=f"{name}: {reason}")] if reason is not None else []
            params.append(pytest.param(name, code, id=name, marks=marks))
    for (page, first), reason in UNTAGGED_LONG_SHELL.items():
        name = f"{page}:{first.split()[0]} {first.split()[1]}"
        params.append(pytest.param(name, None, id=name, marks=[pytest.mark.skip(reason=f"{name}: {reason}")]))
    return params


PIP_INSTALL = re.compile(r"^\s*pip install (?:-e )?[\"']?\.(?:\[([\w,-]+)\])?[\"']?(?: -c constraints\.txt)?\s*(?:#.*)?$")


def _without_installs(code: str) -> tuple[str, set[str]]:
    """The block without its ``pip install`` lines, and the extras those lines name."""
    lines, extras = [], set()
    for line in code.splitlines():
        if line.lstrip().startswith("pip install"):
            m = PIP_INSTALL.match(line)
            assert m, f"an install line the shell-block test does not know: {line!r}"
            extras |= set(filter(None, (m.group(1) or "").split(",")))
        else:
            lines.append(line)
    return "\n".join(lines) + "\n", extras


@pytest.mark.parametrize("name, code", _shell_block_params())
def test_doc_shell_block_runs(name, code, tmp_path):
    import tomllib

    script, extras = _without_installs(code)
    declared = tomllib.loads((ROOT / "pyproject.toml").read_text())["project"]["optional-dependencies"]
    assert extras <= set(declared), f"{name}: no such extra {sorted(extras - set(declared))}"
    env = dict(os.environ, PATH=f"{Path(sys.executable).parent}{os.pathsep}{os.environ.get('PATH', '')}")
    env.pop("MINARI_DATASETS_PATH", None)  # the block's own paths, as on a new user's machine
    if sys.platform.startswith("linux"):
        env.setdefault("MUJOCO_GL", "egl")
    t0 = time.perf_counter()
    out = subprocess.run(["bash", "-e", "-u", "-o", "pipefail", "-c", script], capture_output=True, text=True,
                         timeout=BLOCK_TIMEOUT_S, cwd=tmp_path, env=env)
    assert out.returncode == 0, f"{name} failed after {time.perf_counter() - t0:.1f} s:\n{out.stderr[-3000:]}"


def test_shell_block_helpers():
    if mktestdocs is None:
        pytest.skip("mktestdocs is not installed: pip install -e '.[dev]'")
    text = ("```bash\n# skip in tests: trains for an hour\noculomotor train\n```\n\n"
            "```bash\npip install -e \".[train,data]\" -c constraints.txt\noculomotor --version\n```\n")
    (_, reason), (fast, none) = shell_blocks(text)
    assert reason == "trains for an hour" and none is None
    assert _without_installs(fast) == ("oculomotor --version\n", {"train", "data"})
    assert _without_installs("pip install -e . -c constraints.txt\n") == ("\n", set())
    with pytest.raises(AssertionError, match="install line"):
        _without_installs("pip install rl_zoo3\n")


@pytest.mark.parametrize("name, code", _doc_block_params())
def test_doc_python_block_runs(name, code, tmp_path):
    env = dict(os.environ)
    if sys.platform.startswith("linux"):
        env.setdefault("MUJOCO_GL", "egl")  # headless rendering
    t0 = time.perf_counter()
    out = subprocess.run([sys.executable, "-c", code], capture_output=True, text=True, timeout=BLOCK_TIMEOUT_S,
                         cwd=tmp_path, env=env)
    assert out.returncode == 0, f"{name} failed after {time.perf_counter() - t0:.1f} s:\n{out.stderr[-3000:]}"


def test_every_python_block_is_collected():
    """No ```python block escapes the run: mktestdocs takes only fences whose info string is exactly
    `python`, so a `py` or `python title=...` fence would be skipped silently."""
    if mktestdocs is None:
        pytest.skip("mktestdocs is not installed: pip install -e '.[dev]'")
    total = 0
    for path in doc_files():
        text = path.read_text()
        fences = re.findall(r"^[ \t]*```[ \t]*(py|python)\b(.*)$", text, re.M)
        for lang, rest in fences:
            assert lang == "python" and not rest.strip(), \
                f"{path.relative_to(ROOT)}: ```{lang}{rest}: write a plain ```python fence (a skip: a marker comment)"
        found = python_blocks(text)
        assert len(found) == len(fences), path
        total += len(found)
        for code, reason in found:
            assert reason is None or len(reason) >= 10, f"{path.relative_to(ROOT)}: a skip marker must say why"
    pages = {p.relative_to(ROOT).as_posix() for p in doc_files() if python_blocks(p.read_text())}
    assert {"README.md", "docs/training.md", "docs/environments.md", "docs/controller.md"} <= pages
    assert total >= 6


def test_every_shell_block_is_collected():
    """No shell example escapes the run: shell is written ```bash (not sh, shell, console or an
    untagged fence, which mktestdocs would not collect); every fence says its language."""
    if mktestdocs is None:
        pytest.skip("mktestdocs is not installed: pip install -e '.[dev]'")
    total = run = 0
    for path in doc_files():
        text = path.read_text()
        page = path.relative_to(ROOT).as_posix()
        openings = [(m.group(1).strip(), m.group(2).split("\n", 1)[0].strip())
                    for m in re.finditer(r"^[ \t]*```(.*)\n((?:.*\n)*?)[ \t]*```[ \t]*$", text, re.M)]
        for info, first in openings:
            if not info:
                known = [k for k in UNTAGGED_LONG_SHELL if k[0] == page and first.startswith(k[1])]
                assert known, f"{page}: an untagged ``` fence ({first!r}): write ```bash for shell, ```text otherwise"
                continue
            assert info.split()[0] not in ("sh", "shell", "console", "zsh", "shell-session"), \
                f"{page}: ```{info}: write ```bash (with a skip marker if it is long) so the block is run"
        found = shell_blocks(text)
        assert len(found) == sum(info == "bash" for info, _ in openings), page
        for code, reason in found:
            assert reason is None or len(reason) >= 10, f"{page}: a skip marker must say why"
        total += len(found)
        run += sum(reason is None for _, reason in found)
    assert total >= 15 and run >= 2, (total, run)


def test_skip_marker_is_read_from_the_first_line(tmp_path):
    if mktestdocs is None:
        pytest.skip("mktestdocs is not installed: pip install -e '.[dev]'")
    text = ("intro\n\n```python\n# skip in tests: opens MuJoCo's viewer, which needs a display\nimport x\n```\n\n"
            "- item\n\n    ```python\n    print(1)\n    # skip in tests: not on the first line\n    ```\n\n"
            "```bash\necho no\n```\n")
    (code1, reason1), (code2, reason2) = python_blocks(text)
    assert reason1 == "opens MuJoCo's viewer, which needs a display" and "import x" in code1
    assert reason2 is None and code2.startswith("print(1)")
    (tmp_path / "docs" / "sub").mkdir(parents=True)
    (tmp_path / "README.md").write_text("")
    (tmp_path / "docs" / "sub" / "page.md").write_text(text)
    assert doc_files(tmp_path) == [tmp_path / "README.md", tmp_path / "docs" / "sub" / "page.md"]


def _cell(value) -> str:
    return f'`"{value}"`' if isinstance(value, str) else f"`{value!r}`"


def test_environments_page_matches_the_env_code():
    """The hand-written environments page (Gymnasium's layout) states what the code does: the
    spaces, the action and observation tables, every argument with its default, the reward terms."""
    import inspect

    import gymnasium as gym

    import oculomotor_env  # noqa: F401
    from oculomotor_env.envs import REWARD_TERMS, FixationEnv, SaccadeEnv
    from oculomotor_env.envs.base import SPEC_SECTIONS, _observation_table

    page = (ROOT / "docs" / "environments.md").read_text()
    headings = re.findall(r"^## (.+)$", page, re.M)
    core = ["Description", "Action Space", "Observation Space", "Rewards", "Starting State", "Episode End",
            "Arguments", "Version History"]
    assert headings[:len(core)] == core and {"Interactive view", "The specs"} <= set(headings)
    summary = page.split("## Description")[0]
    for env_id in ("Oculomotor/Saccade-v0", "Oculomotor/Fixation-v0"):
        env = gym.make(env_id)
        assert f"`{env.action_space}`" in summary and f"`{env.observation_space}`" in summary
        assert f'gymnasium.make("{env_id}")' in summary
        assert f"{env.spec.max_episode_steps} steps" in summary
        env.close()
    images = re.findall(r"!\[[^\]]*\]\(([^)]+)\)", summary)
    assert images and all((ROOT / "docs" / i).exists() for i in images)
    for row in _observation_table().split("\n    ") + SPEC_SECTIONS["action"].split("\n    ")[-8:]:
        if row.startswith("| "):
            assert row in page, row
    rewards = page.split("## Rewards")[1].split("\n## ")[0]
    formula = re.findall(r"```text\n(.*?)\n```", rewards, re.S)
    assert formula and all(term in formula[0] for term in REWARD_TERMS)
    args = page.split("## Arguments")[1].split("\n## ")[0]
    rows = {r.split("|")[1].strip().strip("`"): [c.strip() for c in r.split("|")[3:5]]
            for r in args.splitlines() if r.startswith("| `")}
    sac, fix = (inspect.signature(c.__init__).parameters for c in (SaccadeEnv, FixationEnv))
    assert set(rows) == set(sac) - {"self"} and set(fix) - {"self"} <= set(rows)
    for name, (s_default, f_default) in rows.items():
        assert s_default == _cell(sac[name].default), name
        assert f_default == (_cell(fix[name].default) if name in fix else "-"), name


@pytest.mark.slow
def test_site_builds_strict(tmp_path):
    missing = [m for m in ("mkdocs", "material", "mkdocstrings", "mkdocstrings_handlers.python")
               if importlib.util.find_spec(m.split(".")[0]) is None]
    if missing:
        pytest.skip(f"the docs extra is not installed (no {', '.join(missing)}): pip install -e '.[docs]'")
    site = tmp_path / "site"
    out = subprocess.run([sys.executable, "-m", "mkdocs", "build", "--strict", "-f", str(ROOT / "mkdocs.yml"),
                          "-d", str(site)], capture_output=True, text=True, timeout=600, cwd=ROOT,
                         env={**__import__("os").environ, "NO_MKDOCS_2_WARNING": "1"})
    assert out.returncode == 0, out.stderr[-4000:]
    nav = re.findall(r"^\s+- (?:[^:]+: )?(\S+\.md)$", (ROOT / "mkdocs.yml").read_text(), re.M)
    assert len(nav) >= 20
    for page in nav:
        html = site / (page[:-3].removesuffix("README").removesuffix("index")) / "index.html"
        assert html.exists(), page
    api = (site / "api" / "plant" / "index.html").read_text()
    assert "set_innervation" in api and "fick_deg" in api  # generated from the docstrings
    specs = (site / "environments" / "index.html").read_text()
    assert "reward_gaze" in specs and "{action}" not in specs and ":class:" not in specs
    rewards = specs.split('id="rewards"')[1].split("<h2")[0]
    formula = re.search(r"<pre[^>]*>(.*?)</pre>", rewards, re.S)  # a code block, not a (nested) list
    assert formula and "w_torsion" in formula.group(1) and "reward_pulley" in formula.group(1)
    assert not any("w_torsion" in li and "reward_gaze" in li for li in re.findall(r"<li>(.*?)</li>", rewards, re.S))
    assert 'src="../figures/saccade_env.png"' in specs and (site / "figures" / "saccade_env.png").exists()


def test_pages_describe_the_studies_as_they_stand():
    """Statements that went stale once: the OL/GL study v2 completed (no longer "a pilot that needs a
    cluster"), and the README's learning curves are of the 0.2 calibration, which it must say."""
    limitations = (ROOT / "docs" / "limitations.md").read_text()
    assert "](ol_gl_study_v2/report.md)" in limitations and (ROOT / "docs" / "ol_gl_study_v2" / "report.md").exists()
    assert "only a 4-trial pilot ran" not in limitations
    before_curves = README.split("<!-- curves:start -->")[0].rsplit("\n## ", 1)[-1]
    assert "0.2 calibration" in before_curves.split("Learning from the QP")[-1]
