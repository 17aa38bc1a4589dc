"""ooi.History: an env seen through its last K steps, against a hand-worked episode."""

import gymnasium as gym
import numpy as np
import pytest
from gymnasium import spaces
from gymnasium.utils.env_checker import check_env

import ooi


class Count(gym.Env):
    """Observation t of an episode is t mod 3 (Discrete(3)); two actions; 5 steps."""

    observation_space = spaces.Discrete(3)
    action_space = spaces.Discrete(2)

    def reset(self, *, seed=None, options=None):
        super().reset(seed=seed)
        self.t = 0
        return 0, {}

    def step(self, action):
        self.t += 1
        return self.t % 3, float(action), False, self.t >= 5, {}


def slot(action, x):
    """[start, a0, a1, x0, x1, x2] by hand."""
    s = np.zeros(6, dtype=np.float32)
    if action is None:
        s[0] = 1.0
    else:
        s[1 + action] = 1.0
    s[3 + x] = 1.0
    return s


def test_the_window_holds_the_last_k_steps_newest_first():
    env = ooi.History(Count(), 3)
    assert env.observation_space.shape == (18,)
    zeros = np.zeros(6, dtype=np.float32)
    obs, _ = env.reset(seed=0)
    np.testing.assert_array_equal(obs, np.concatenate([slot(None, 0), zeros, zeros]))
    obs, r, *_ = env.step(1)
    np.testing.assert_array_equal(obs, np.concatenate([slot(1, 1), slot(None, 0), zeros]))
    assert r == 1.0
    env.step(0)
    obs, *_ = env.step(0)
    np.testing.assert_array_equal(obs, np.concatenate([slot(0, 0), slot(0, 2), slot(1, 1)]))
    obs, *_ = env.step(1)
    np.testing.assert_array_equal(obs, np.concatenate([slot(1, 1), slot(0, 0), slot(0, 2)]))
    obs, _ = env.reset()
    np.testing.assert_array_equal(obs, np.concatenate([slot(None, 0), zeros, zeros]))


@pytest.mark.filterwarnings("ignore:.*different from the unwrapped version")
def test_box_observations_are_kept_with_the_padding_inside_the_bounds():
    base = gym.make("ooi/Khepera-v0")
    env = ooi.History(base, 2)
    width = 1 + base.action_space.n + spaces.flatdim(base.observation_space)
    assert env.observation_space.shape == (2 * width,)
    obs, _ = env.reset(seed=1)
    assert env.observation_space.contains(obs)
    assert obs[0] == 1.0 and not obs[width:].any()
    check_env(ooi.History(Count(), 4), skip_render_check=True)


@pytest.mark.parametrize("k", [0, 65, 2.5, True, "8"])
def test_k_out_of_range_is_refused_naming_it(k):
    with pytest.raises(ValueError, match=r"^k: the steps seen must be an integer from 1 to 64"):
        ooi.History(Count(), k)


def test_a_memoryless_learner_over_the_window_learns_the_cue():
    """Shown a cue at the start, then blanks, the agent is paid for naming the cue at step 3: a
    memoryless policy cannot pass 0, one over a window of 4 can."""

    class Cue(gym.Env):
        observation_space = spaces.Discrete(3)
        action_space = spaces.Discrete(2)

        def reset(self, *, seed=None, options=None):
            super().reset(seed=seed)
            self.cue, self.t = int(self.np_random.integers(2)), 0
            return self.cue, {}

        def step(self, action):
            self.t += 1
            if self.t < 3:
                return 2, 0.0, False, False, {}
            return 2, 1.0 if action == self.cue else -1.0, True, False, {}

    env = ooi.History(Cue(), 4)
    act = ooi.OptionSet([ooi.Option("act", policy="learned", ends="always")])
    learner = ooi.Learner(act, env.observation_space, env.action_space, seed=1, algorithm="ppo", network="mlp")
    returns = learner.learn(env, episodes=20000, progress=False)
    assert np.mean(returns[-2000:]) > 0.8
