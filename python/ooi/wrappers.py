"""OOIs as action masks for any mask-aware learner: :class:`OptionsEnv`; the last K steps as the
observation, for a memoryless learner: :class:`History`."""

from __future__ import annotations

from collections.abc import Sequence
from typing import Any

import gymnasium as gym
import numpy as np
from gymnasium import spaces

from .options import OptionSet

__all__ = ["OptionsEnv", "History"]


class OptionsEnv(gym.Wrapper):
    """``env`` with options for actions: each executed to its end, its rewards summed.

    The action space is ``Discrete(len(options))``; :meth:`action_masks` is the
    OOI mask, ``mask[ω]`` true where ω's initiation set holds the current
    observation and the option that just ended (none at the start of an
    episode): what MaskablePPO (sb3-contrib) and similar learners read.

    Args:
        env: a Gymnasium env with ``Discrete`` or ``MultiDiscrete`` actions
            and any observation space the learner takes (``Discrete``,
            ``Box``, ``MultiDiscrete``, ``MultiBinary``, ``Tuple``, ``Dict``:
            see :mod:`ooi.spaces`); option tables name observations of the
            indexed ones (``Discrete``, ``MultiDiscrete``, ``MultiBinary`` and
            ``Tuple`` s of them) by index or tuple of values.
        options: an :class:`ooi.OptionSet` whose options all have a fixed
            policy (a table or a callable) and a fixed termination (not
            ``"learned"``).
        previous_in_observation: make the observation a ``Dict`` of
            ``"observation"`` and ``"previous"`` (``Discrete(len(options) + 1)``,
            ``len(options)`` meaning none), so that a memoryless learner sees
            the previous option as the OOIs do.
        observation_labels, action_labels: labels the option tables name
            (taken from an ooi env by default).
        max_option_steps: primitive steps after which a running option is cut
            (the step is then truncated); ``None`` for no limit.
        ignore: parts of the observation that callables' features leave out,
            by ``Dict`` key (dotted for nested ones), such as MiniGrid's
            ``"mission"``; the observation itself is passed on whole.

    ``info`` holds ``"previous_option"`` (an index or ``None``),
    ``"action_mask"``, and after a step ``"option_steps"``. An option not
    allowed by the mask may still be taken (the mask is advice to the
    learner); pass ``strict=True`` to raise ``ValueError`` instead.
    """

    def __init__(self, env: gym.Env, options: OptionSet, previous_in_observation: bool = False,
                 observation_labels: list[str] | None = None, action_labels: list[str] | None = None,
                 max_option_steps: int | None = None, strict: bool = False, ignore: Sequence[str] = ()) -> None:
        super().__init__(env)
        from .learner import _space_sizes

        if not isinstance(options, OptionSet):
            raise TypeError(f"options: expected an ooi.OptionSet, found {type(options).__name__}")
        self._observations, self._actions = _space_sizes(env.observation_space, env.action_space, ignore)
        n_actions, n_obs = self._actions.n, self._observations.n_observations
        base = env.unwrapped
        if observation_labels is None and n_obs is not None and getattr(base, "observation_labels", None):
            observation_labels = list(base.observation_labels)
        if action_labels is None and getattr(base, "action_labels", None):
            action_labels = list(base.action_labels)
        self._set = options._resolve(n_actions, n_obs, observation_labels, action_labels, self._observations,
                                     self._actions)
        learned = self._set.learned()
        if learned:
            raise ValueError(f"options: option {learned[0]!r} has a learned policy or termination; "
                             "OptionsEnv executes options with a fixed policy and termination only")
        self.options = options
        self._indexed = n_obs is not None
        self._n = len(self._set.names)
        self.action_space = spaces.Discrete(self._n)
        self.previous_in_observation = previous_in_observation
        if previous_in_observation:
            self.observation_space = spaces.Dict({"observation": env.observation_space,
                                                  "previous": spaces.Discrete(self._n + 1)})
        self.max_option_steps = max_option_steps
        self.strict = strict
        self._obs: Any = None
        self._index: int | None = None
        self._previous: int | None = None

    def _observe(self, obs: Any, info: dict) -> None:
        self._obs = obs
        self._features, index = self._observations.observe(obs)
        # A non-indexed env may give a coarse label (Khepera's QR reading).
        self._index = index if self._indexed else info.get("observation_index")

    def _out(self, info: dict) -> tuple[Any, dict]:
        info = dict(info)
        info["previous_option"] = self._previous
        info["action_mask"] = self.action_masks()
        obs = self._obs
        if self.previous_in_observation:
            obs = {"observation": obs, "previous": self._n if self._previous is None else self._previous}
        return obs, info

    def action_masks(self) -> np.ndarray:
        """``mask[ω]``: option ω may start now (the current observation, the option that just ended)."""
        return np.array(self._set.top_mask(self._index, self._previous), dtype=bool)

    @property
    def previous_option(self) -> int | None:
        """The option that ended last in this episode, or ``None`` at its start."""
        return self._previous

    def reset(self, *, seed: int | None = None, options: dict | None = None):
        obs, info = self.env.reset(seed=seed, options=options)
        self._previous = None
        self._observe(obs, info)
        return self._out(info)

    def step(self, action: Any):
        option = int(action)
        if not 0 <= option < self._n:
            raise ValueError(f"action: option {action!r} is out of range (there are {self._n} options)")
        if self.strict and not self.action_masks()[option]:
            raise ValueError(f"action: option {self._set.names[option]!r} may not start here (its OOI excludes it)")
        total, steps = 0.0, 0
        terminated = truncated = False
        info: dict = {}
        while True:
            a, ends = self._set.option_step(option, self._index, self._features)
            obs, reward, terminated, truncated, info = self.env.step(self._actions.to_env(a))
            total += float(reward)
            steps += 1
            self._observe(obs, info)
            if terminated or truncated or ends:
                break
            if self.max_option_steps is not None and steps >= self.max_option_steps:
                truncated = True
                break
        self._previous = option
        info = dict(info)
        info["option_steps"] = steps
        obs, info = self._out(info)
        return obs, total, terminated, truncated, info


class History(gym.Wrapper):
    """``env`` seen through its last ``k`` steps: each observation is the window of the last ``k``
    (action, observation) pairs, the newest first, flattened into one ``Box``.

    The Python side of an experiment file's ``[environment] history = K`` (frame stacking, as
    Gymnasium's ``FrameStackObservation``, with the actions kept): a memoryless policy over the
    window is memory without recurrence. On Tiger, PPO over a window of 8 learns to open the right
    door where recurrent PPO does not (docs/defaults.md)::

        env = ooi.History(gym.make("ooi/Pomdp-v0", file="tiger", max_steps=59), 8)
        act = ooi.OptionSet([ooi.Option("act", policy="learned", ends="always")])
        learner = ooi.Learner(act, env.observation_space, env.action_space, algorithm="ppo", gamma=0.95,
                              minibatch=512)

    Each slot is ``[start, action, observation]``: ``start`` is 1 in the slot of the episode's first
    observation (which no action led to) and 0 elsewhere, ``action`` and ``observation`` are
    ``gymnasium.spaces.flatten`` of the action that led to the observation (zeros at the start) and
    of the observation (a ``Discrete`` one-hot; a ``Box`` its values). Slots before the episode's
    start are zeros.

    Args:
        env: a Gymnasium env whose observation and action spaces ``gymnasium.spaces.flatten``
            takes (``Discrete``, ``Box``, ``MultiDiscrete``, ``MultiBinary``, ``Tuple``, ``Dict``).
        k: the steps seen, from 1 to 64 (the observation has ``k`` slots).

    Raises:
        ValueError: ``k`` outside 1 to 64, naming it.
    """

    MAX_K = 64

    def __init__(self, env: gym.Env, k: int) -> None:
        super().__init__(env)
        if isinstance(k, bool) or not isinstance(k, (int, np.integer)) or not 1 <= k <= self.MAX_K:
            raise ValueError(f"k: the steps seen must be an integer from 1 to {self.MAX_K}, found {k!r}")
        self.k = int(k)
        obs = spaces.flatten_space(env.observation_space)
        act = spaces.flatten_space(env.action_space)
        # Slot bounds hold the zeros of the padding too.
        low = np.concatenate([[0.0], np.minimum(act.low, 0.0), np.minimum(obs.low, 0.0)])
        high = np.concatenate([[1.0], np.maximum(act.high, 0.0), np.maximum(obs.high, 0.0)])
        self._width, self._n_act = low.size, act.shape[0]
        self.observation_space = spaces.Box(np.tile(low, self.k).astype(np.float32),
                                            np.tile(high, self.k).astype(np.float32), dtype=np.float32)
        self._window = np.zeros(self.k * self._width, dtype=np.float32)

    def _push(self, action: Any, obs: Any) -> np.ndarray:
        w = self._width
        self._window[w:] = self._window[:-w]  # one slot older (NumPy copies overlapping slices safely)
        slot = self._window[:w]
        slot[0] = action is None
        slot[1:1 + self._n_act] = 0.0 if action is None else spaces.flatten(self.env.action_space, action)
        slot[1 + self._n_act:] = spaces.flatten(self.env.observation_space, obs)
        return self._window.copy()  # the caller's, not the next step's

    def reset(self, *, seed: int | None = None, options: dict[str, Any] | None = None):
        obs, info = self.env.reset(seed=seed, options=options)
        self._window[:] = 0.0
        return self._push(None, obs), info

    def step(self, action: Any):
        obs, reward, terminated, truncated, info = self.env.step(action)
        return self._push(action, obs), reward, terminated, truncated, info
