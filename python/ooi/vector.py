"""N built-in environments stepped in one call: the ``vector_entry_point`` of every ``ooi/…-v0`` id.

``gymnasium.make_vec("ooi/TreeMaze-v0", num_envs=64, vectorization_mode="vector_entry_point")``
gives an :class:`OoiVectorEnv`. One ``step`` is one call into Rust for all
``num_envs`` environments (no Python frame: an instance's ``step`` is the
Rust core's), with the GIL released from 256 environments on. It returns
fresh arrays, which Rust allocates and writes in place, or with
``copy=False`` arrays allocated once and overwritten by every call. The
observations of TreeMaze, DuplicatedInput and ``.pomdp`` files are their
indices only: the one-hot features are never written. Auto-reset is Gymnasium's default next-step mode (as
``SyncVectorEnv``): the step after an environment's episode ends resets it,
ignores its action and gives reward 0. ``reset(seed=s)`` seeds environment
``i`` with ``s + i``, as ``SyncVectorEnv`` does, so both give the same
episodes.
"""

from __future__ import annotations

import json
from typing import Any

import numpy as np
from gymnasium import spaces
from gymnasium.vector import AutoresetMode, VectorEnv
from gymnasium.vector.utils import batch_space

from . import _core
from .envs import _BOUNDS

__all__ = ["OoiVectorEnv"]


class OoiVectorEnv(VectorEnv):
    """``num_envs`` Rust environments of one ``kind`` as a ``gymnasium.vector.VectorEnv``.

    Args:
        num_envs: number of environments.
        kind: the crate's environment kind (set by the registered id).
        copy: return fresh arrays from ``reset`` and ``step`` (default) rather than
            the core's preallocated buffers themselves, which the next call overwrites.
        **params: the environment's parameters, as for :class:`ooi.envs.OoiEnv`.
    """

    metadata = {"render_modes": [], "autoreset_mode": AutoresetMode.NEXT_STEP}

    def __init__(self, num_envs: int = 1, kind: str = "treemaze", copy: bool = True,
                 render_mode: str | None = None, max_episode_steps: int | None = None, **params: Any) -> None:
        if render_mode is not None:
            raise ValueError(f"render_mode: {render_mode!r} is not supported")
        if max_episode_steps is not None:
            raise ValueError("max_episode_steps: use the environment's own max_steps parameter")
        self.num_envs = int(num_envs)
        self.kind = kind
        self.params = dict(params)
        self.copy = copy
        probe = _core.EnvCore(kind, json.dumps(self.params))
        self._core = _core.VecEnvCore(kind, json.dumps(self.params), self.num_envs, copy=bool(copy))
        self.single_action_space = spaces.Discrete(probe.n_actions)
        n_obs = probe.n_observations
        self._discrete = n_obs is not None
        if self._discrete:
            self.single_observation_space = spaces.Discrete(n_obs)
        else:
            low, high = _BOUNDS.get(kind, (-np.inf, np.inf))
            self.single_observation_space = spaces.Box(low, high, shape=(probe.n_features,), dtype=np.float32)
        self.observation_space = batch_space(self.single_observation_space, self.num_envs)
        self.action_space = batch_space(self.single_action_space, self.num_envs)
        self._seeded = False
        self.render_mode = None
        # The Rust core's own step, bound on the instance: a call of
        # ``env.step`` goes straight to Rust, with no Python frame in between.
        self.step = self._core.step

    def reset(self, *, seed: int | list[int | None] | None = None, options: dict | None = None):
        super().reset(seed=seed if isinstance(seed, int) or seed is None else None)
        n = self.num_envs
        if seed is None:
            if self._seeded:
                seeds = [None] * n
            else:
                base = int(self.np_random.integers(0, 2**62))
                seeds = [base + i for i in range(n)]
        elif isinstance(seed, int):
            seeds = [seed + i for i in range(n)]
        else:
            if len(seed) != n:
                raise ValueError(f"seed: {len(seed)} seeds for {n} environments")
            seeds = list(seed)
        self._seeded = True
        return self._core.reset(seeds)

    def step(self, actions):  # type: ignore[override]
        """Steps every environment: ``(observations, rewards, terminated, truncated, {})``.

        ``actions`` is one integer action per environment (an int64 array is
        used as it is; anything else goes through ``np.asarray(...).astype(np.int64)``).
        An instance's ``step`` is the Rust core's own (bound in ``__init__``);
        this method documents it and serves calls through the class.
        """
        return self._core.step(actions)
