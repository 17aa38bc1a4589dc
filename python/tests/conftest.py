"""Shared helpers: a pure-Python ABAB env (the paper's Theorem 2 task)."""

import gymnasium as gym
import pytest
from gymnasium import spaces


class Alternate(gym.Env):
    """Emit A (0) or B (1) under a constant observation; +1 for each letter that differs from the
    previous one (the first always does), a repeated letter terminates; truncated after 10 letters.
    A memoryless policy over actions earns about 2 at best; alternating earns 10."""

    metadata = {"render_modes": []}

    def __init__(self, fail_at=None):
        self.observation_space = spaces.Discrete(1)
        self.action_space = spaces.Discrete(2)
        self.fail_at = fail_at
        self.steps = 0

    def reset(self, *, seed=None, options=None):
        super().reset(seed=seed)
        self.previous, self.t = None, 0
        return 0, {}

    def step(self, action):
        self.steps += 1
        if self.fail_at is not None and self.steps >= self.fail_at:
            raise_from_the_env()
        self.t += 1
        if self.previous == action:
            return 0, 0.0, True, False, {}
        self.previous = action
        return 0, 1.0, False, self.t >= 10, {}


class EnvBroke(RuntimeError):
    pass


def raise_from_the_env():
    raise EnvBroke("the env broke")


@pytest.fixture
def alternate():
    return Alternate()
