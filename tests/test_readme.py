"""Every Python snippet of the README runs as written (in a scratch folder)."""

import re
from pathlib import Path

import pytest

README = (Path(__file__).resolve().parents[1] / "README.md").read_text()
SNIPPETS = re.findall(r"```python\n(.*?)```", README, re.S)


@pytest.mark.parametrize("code", SNIPPETS, ids=[f"snippet{i}" for i in range(len(SNIPPETS))])
def test_readme_snippet_runs(code, tmp_path, monkeypatch):
    if code.startswith("# not run:"):
        pytest.skip(code.splitlines()[0][2:])
    monkeypatch.chdir(tmp_path)
    exec(compile(code, "README.md", "exec"), {"__name__": "readme"})  # noqa: S102 - the README's own code


def test_readme_scenario_files_are_valid():
    """Every TOML snippet of the README is a scenario that validates, goal check included."""
    import tomllib

    from tenseg_sim.config.scenario import Scenario

    snippets = re.findall(r"```toml\n(.*?)```", README, re.S)
    assert snippets
    for text in snippets:
        Scenario.from_dict(tomllib.loads(text)).check_reachable()


def test_readme_commands_parse():
    """Every ``tenseg-sim`` command line of the README parses with the CLI's own parser."""
    import shlex

    from tenseg_sim import cli

    lines = [line.split("#")[0] for block in re.findall(r"```sh\n(.*?)```", README, re.S)
             for line in block.splitlines() if line.startswith(".venv/bin/tenseg-sim ")]
    assert len(lines) >= 8
    for line in lines:
        args = cli.parser().parse_args(shlex.split(line)[1:])
        assert callable(args.func), line
