"""ooi.run: an experiment from Python, its files read with pandas."""

import pytest

import ooi


def test_run_returns_the_summary_and_pandas_reads_the_runs(tmp_path):
    pd = pytest.importorskip("pandas")
    s = ooi.run("treemaze", runs=2, episodes=200, out=tmp_path / "out", agents=["ooi-14", "no-ooi-14"], progress=False)
    assert s["runs"] == 2 and [a["name"] for a in s["agents"]] == ["ooi-14", "no-ooi-14"]
    df = pd.read_csv(tmp_path / "out" / "runs" / "ooi-14" / "run-0.csv")
    assert len(df) == 200
    with pytest.raises(FileExistsError):
        ooi.run("treemaze", runs=2, episodes=200, out=tmp_path / "out", progress=False)
    with pytest.raises(ValueError, match="agents"):
        ooi.run("treemaze", runs=1, episodes=10, out=tmp_path / "o2", agents=["nobody"], progress=False)
    with pytest.raises(ValueError, match="experiment"):
        ooi.run("no-such-experiment", out=tmp_path / "o3")
