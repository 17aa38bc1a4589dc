"""Learned OOIs and the default agent (issue 31): ``ooi.OptionSet.learned(n)``, ``ooi.Learner(None, …)`` over
discrete actions, and their errors."""

import gymnasium as gym
import numpy as np
import pytest
from gymnasium import spaces

import ooi
from ooi import _core


class Abab(gym.Env):
    """``pomdps/abab.pomdp`` as a Gymnasium env: emit A (0) or B (1) under a constant observation, +1 for each
    letter that differs from the previous one (the first always does), 10 letters. A memoryless policy earns
    5.5 at best (letters at random); alternating earns 10."""

    metadata = {"render_modes": []}
    observation_space = spaces.Discrete(1)
    action_space = spaces.Discrete(2)

    def reset(self, *, seed=None, options=None):
        super().reset(seed=seed)
        self.previous, self.t = None, 0
        return 0, {}

    def step(self, action):
        self.t += 1
        reward = float(action != self.previous)
        self.previous = action
        return 0, reward, False, self.t >= 10, {}


def test_learned_oois_learn_memory_without_a_designer():
    env = Abab()
    learner = ooi.Learner(ooi.OptionSet.learned(4), env.observation_space, env.action_space, seed=1)
    assert learner.options.learned_oois
    returns = learner.learn(env, episodes=4000, progress=False)
    # Memoryless at best 5.5 (the same options without OOIs cannot exceed it).
    assert returns[-500:].mean() >= 9.0, returns[-500:].mean()
    # The greedy policy alternates, as the top level's choice after each option says.
    obs, _ = env.reset(seed=0)
    learner.begin_episode()
    letters = []
    for _ in range(10):
        a = int(learner.act(obs, greedy=True))
        letters.append(a)
        obs, *_ = env.step(a)
    assert all(x != y for x, y in zip(letters, letters[1:])), letters


def test_the_default_agent_is_the_experiment_files():
    env = Abab()
    learner = ooi.Learner(None, env.observation_space, env.action_space, seed=2)
    assert learner.options.names == ooi.default_options().names
    # Its learner settings are the files' default agent's, under the caller's.
    assert learner.config == dict(_core.DEFAULT_AGENT_LEARNER)
    assert ooi.Learner(None, env.observation_space, env.action_space, hidden=7).config["hidden"] == 7
    runs = [ooi.Learner(None, env.observation_space, env.action_space, seed=2).learn(env, 30, progress=False)
            for _ in range(2)]
    np.testing.assert_array_equal(*runs)


def test_learned_sets_are_one_step_options_that_see_the_previous_option():
    s = ooi.OptionSet.learned(3)
    assert s.names == ["ω1", "ω2", "ω3"]
    assert s.learned_oois and not s.without_oois().learned_oois
    # Every option may start after every option, in every observation.
    core = s._resolve(2, 1)
    assert core.learned_oois
    for previous in (None, 0, 1, 2):
        assert core.top_mask(0, previous) == [True] * 3
    # A description round trip keeps them learned (save/load).
    again = ooi.OptionSet._from_description(s._describe())
    assert again.learned_oois and again.names == s.names
    # A designed set takes learned OOIs too.
    assert ooi.OptionSet.builtin("treemaze-4").with_learned_oois().learned_oois


@pytest.mark.parametrize("n", [1, 0, -3, 1001, 2.5, True, "4"])
def test_learned_needs_a_whole_number_of_options(n):
    with pytest.raises(ValueError, match=r"^n: learned OOIs need a whole number of options from 2 to 1000, found"):
        ooi.OptionSet.learned(n)


def test_learned_oois_refuse_what_contradicts_them():
    with pytest.raises(ValueError, match="only_in: learned OOIs let every option start in every observation"):
        ooi.OptionSet.learned(2).only_in({"ω1": [0]})
    with pytest.raises(ValueError, match="with_learned_oois: learned OOIs let every option start"):
        ooi.OptionSet.builtin("treemaze-4").only_in({"000": ["0"]}).with_learned_oois()
    with pytest.raises(ValueError, match="with_learned_oois: the expert runs on the designed OOIs"):
        ooi.OptionSet.builtin("object-gathering-12", expert=True).with_learned_oois()
    with pytest.raises(ValueError, match="at least 2 options"):
        ooi.OptionSet([ooi.Option("a")]).with_learned_oois()
    box = spaces.Box(-1.0, 1.0, (1,), dtype=np.float32)
    with pytest.raises(ValueError, match="learned OOIs are for Discrete actions"):
        ooi.Learner(ooi.OptionSet.learned(2), spaces.Discrete(2), box)
