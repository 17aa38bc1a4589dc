"""The quickstart of docs/python.md and of the README runs as written."""

import pathlib
import re

import pytest

ROOT = pathlib.Path(__file__).resolve().parents[2]
DOC = ROOT / "docs" / "python.md"
README = ROOT / "README.md"


@pytest.mark.skipif(not README.exists(), reason="the README is not beside the package")
def test_the_readme_has_the_same_quickstart():
    quickstart = lambda path: re.search(r"```python\n(.*?)```", path.read_text(), re.S).group(1)
    assert quickstart(README) == quickstart(DOC)


@pytest.mark.skipif(not DOC.exists(), reason="docs/python.md is not beside the package")
def test_quickstart_runs_as_written(capsys):
    block = re.search(r"```python\n(.*?)```", DOC.read_text(), re.S).group(1)
    assert len(block.strip().splitlines()) <= 10
    exec(compile(block, str(DOC), "exec"), {})
    out = capsys.readouterr().out
    mean = float(re.search(r"last 1000 episodes: ([-\d.]+)", out).group(1))
    assert mean >= 8.0
