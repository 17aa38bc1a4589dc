"""The paper's environments as Gymnasium envs, each a thin wrapper of its Rust core.

Registered on ``import ooi``:

============================  ============================================  =====================
id                            parameters (keywords of ``gymnasium.make``)   observation space
============================  ============================================  =====================
``ooi/TreeMaze-v0``           ``corridor=5, height=3, max_steps=1000``      ``Discrete(48)``
``ooi/ObjectGathering-v0``    ``fill="same", max_steps=200``                ``Discrete``
``ooi/DuplicatedInput-v0``    ``length="curriculum", start_length=2``       ``Discrete``
``ooi/Khepera-v0``            ``fill, max_steps, observation_noise, …``     ``Box(19,)`` float32
``ooi/Pomdp-v0``              ``file="tiger"`` (or a path), ``max_steps``   ``Discrete``
============================  ============================================  =====================

Actions are ``Discrete``. Every random number is drawn from the crate's PCG
generator, seeded by ``reset(seed=s)`` as ``Rng::seed_from_u64(s)``, so a seed
gives the episode the Rust environment gives. A first ``reset()`` without a
seed seeds it from ``self.np_random``. The parameters and the dynamics are
documented in the crate (``cargo doc``, module ``ooi::envs``), and each
environment's observation and action labels are ``env.unwrapped.observation_labels``
and ``env.unwrapped.action_labels`` (what :class:`ooi.Option` tables may name).
"""

from __future__ import annotations

import json
from typing import Any

import gymnasium as gym
import numpy as np
from gymnasium import spaces

from . import _core

__all__ = ["OoiEnv", "ENV_IDS", "register_envs"]

#: Gymnasium id -> crate kind.
ENV_IDS = {
    "ooi/TreeMaze-v0": "treemaze",
    "ooi/ObjectGathering-v0": "object-gathering",
    "ooi/DuplicatedInput-v0": "duplicated-input",
    "ooi/Khepera-v0": "khepera",
    "ooi/Pomdp-v0": "pomdp",
}


#: Bounds of a continuous kind's features (Khepera's are clamped to [0, 1]).
_BOUNDS = {"khepera": (0.0, 1.0)}


class OoiEnv(gym.Env):
    """A built-in ooi environment (its ``kind``, as in experiment files) as a ``gymnasium.Env``.

    Args:
        kind: ``"treemaze"``, ``"object-gathering"``, ``"duplicated-input"``,
            ``"khepera"`` or ``"pomdp"``.
        render_mode: only ``None`` (render with ``ooi render`` on the command line).
        **params: the environment's parameters, as in an experiment file's
            ``[environment]`` table; an unknown one raises ``ValueError``.

    Observation space: ``Discrete(n)`` for a discrete environment (the
    observation's index), else ``Box(n_features,)`` of float32 (a fresh array
    each step). ``info["observation_index"]`` holds the index (or, for
    Khepera, the QR code read, else ``None``).
    """

    metadata = {"render_modes": []}

    def __init__(self, kind: str, render_mode: str | None = None, **params: Any) -> None:
        if render_mode is not None:
            raise ValueError(f"render_mode: {render_mode!r} is not supported; use `ooi render` on the command line")
        self.kind = kind
        self.params = dict(params)
        self._core = _core.EnvCore(kind, json.dumps(self.params))
        self.action_space = spaces.Discrete(self._core.n_actions)
        n = self._core.n_observations
        if n is not None:
            self.observation_space = spaces.Discrete(n)
        else:
            f = self._core.n_features
            low, high = _BOUNDS.get(kind, (-np.inf, np.inf))
            self.observation_space = spaces.Box(low, high, shape=(f,), dtype=np.float32)
        self._seeded = False
        self.render_mode = render_mode

    @property
    def observation_labels(self) -> list[str]:
        """The observations' labels (empty for a continuous environment)."""
        return self._core.observation_labels

    @property
    def action_labels(self) -> list[str]:
        """The actions' labels."""
        return self._core.action_labels

    @property
    def option_sets(self) -> list[str]:
        """Names of this environment's built-in option sets (for :meth:`ooi.OptionSet.builtin`)."""
        return self._core.option_sets

    def reset(self, *, seed: int | None = None, options: dict | None = None):
        super().reset(seed=seed)
        if seed is not None:
            rust_seed = int(seed)
        elif not self._seeded:
            rust_seed = int(self.np_random.integers(0, 2**63))
        else:
            rust_seed = None
        self._seeded = True
        obs = self._core.reset(rust_seed)
        return obs, {"observation_index": self._core.observation_index}

    def step(self, action):
        if not self.action_space.contains(action):
            raise ValueError(f"action: {action!r} is not in {self.action_space}")
        obs, reward, terminated, truncated = self._core.step(int(action))
        return obs, reward, terminated, truncated, {"observation_index": self._core.observation_index}


#: Gymnasium id -> default keyword arguments (the crate's defaults apply to the rest).
_DEFAULTS: dict[str, dict[str, Any]] = {
    "ooi/Pomdp-v0": {"file": "tiger", "max_steps": 100},
}


def register_envs() -> None:
    """Registers every ``ooi/<Name>-v0`` id with Gymnasium (done on ``import ooi``).

    Each has ``entry_point`` :class:`OoiEnv` and ``vector_entry_point``
    :class:`ooi.vector.OoiVectorEnv`, so ``gymnasium.make_vec(id, n,
    vectorization_mode="vector_entry_point")`` steps ``n`` Rust environments
    in one call.
    """
    for env_id, kind in ENV_IDS.items():
        if env_id in gym.registry:
            continue
        gym.register(
            id=env_id,
            entry_point="ooi.envs:OoiEnv",
            vector_entry_point="ooi.vector:OoiVectorEnv",
            kwargs={"kind": kind, **_DEFAULTS.get(env_id, {})},
        )
