"""Experiments from Python: :func:`run` is ``ooi run``."""

from __future__ import annotations

import json
import os
from collections.abc import Sequence
from typing import Any

from . import _core

__all__ = ["run"]


def run(experiment: str, out: str | os.PathLike, runs: int | None = None, episodes: int | None = None,
        seed: int | None = None, agents: Sequence[str] | None = None, jobs: int = 0, resume: bool = False,
        progress: bool = True) -> dict[str, Any]:
    """Runs an experiment as ``ooi run`` does and returns its summary (``summary.json``) as a dict.

    Args:
        experiment: a built-in experiment (``treemaze``, ``object-gathering``,
            ``duplicated-input``, ``abab``, ``khepera``) or the path of a TOML file.
        out: the results directory (``runs/<agent>/<k>.csv`` and friends, which
            ``pandas.read_csv`` reads; ``curves.csv``; ``summary.json``).
        runs, episodes, seed: instead of the file's.
        agents: only these agents, by name.
        jobs: threads (0: one per core).
        resume: continue an interrupted experiment in ``out``; without it an
            ``out`` that holds results raises ``FileExistsError``.
        progress: draw a progress bar on stderr.

    The summary has ``experiment``, ``runs``, ``episodes``, ``seed`` and
    ``agents``: one dict per agent with ``name``, ``final_mean`` (mean over runs
    of the mean return of the last 10% of episodes), ``final_std`` and
    ``episodes_per_second``.
    """
    if agents is not None and isinstance(agents, str):
        raise TypeError("agents: expected a list of agent names, found a str")
    text = _core.run_experiment(str(experiment), os.fspath(out), runs, episodes, seed,
                                None if agents is None else list(agents), int(jobs), bool(resume), bool(progress))
    return json.loads(text)
