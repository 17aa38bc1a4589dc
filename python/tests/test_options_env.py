"""OOIs as action masks: OptionsEnv against the Rust OptionSet's masks."""

import gymnasium as gym
import numpy as np
import pytest
from gymnasium.utils.env_checker import check_env

import ooi
from conftest import Alternate


def test_treemaze_masks_follow_the_designed_oois():
    env = ooi.OptionsEnv(gym.make("ooi/TreeMaze-v0"), ooi.OptionSet.builtin("treemaze-14"))
    names = env.options.names
    obs, info = env.reset(seed=0)
    assert env.action_masks().all() and info["previous_option"] is None
    obs, r, term, trunc, info = env.step(names.index("0--"))
    allowed = {names[i] for i in np.flatnonzero(env.action_masks())}
    assert allowed == {"00-", "01-"} and info["previous_option"] == names.index("0--")
    assert info["option_steps"] == 1 and r == pytest.approx(-0.1)


def test_masks_equal_the_rust_sets_over_random_masked_episodes():
    base = gym.make("ooi/TreeMaze-v0")
    options = ooi.OptionSet.builtin("treemaze-14")
    rust = options._resolve(3, 40)
    env = ooi.OptionsEnv(base, options, previous_in_observation=True)
    rng = np.random.default_rng(0)
    for seed in range(20):
        obs, info = env.reset(seed=seed)
        done = False
        while not done:
            prev = obs["previous"]
            expected = rust.top_mask(int(obs["observation"]), None if prev == len(options) else int(prev))
            np.testing.assert_array_equal(env.action_masks(), expected)
            np.testing.assert_array_equal(info["action_mask"], expected)
            option = rng.choice(np.flatnonzero(env.action_masks()))
            obs, r, term, trunc, info = env.step(option)
            done = term or trunc
        assert term, "OOIs lead every masked random episode to a leaf"


# OptionsEnv is a wrapper, and the wrapper is what is checked here: the
# checker's advice to check `env.unwrapped` instead does not apply.
@pytest.mark.filterwarnings("ignore:.*is different from the unwrapped version:UserWarning")
def test_python_options_on_a_python_env_and_the_checker():
    options = ooi.OptionSet([ooi.Option("A", policy=lambda obs: 0, ends="always"),
                             ooi.Option("B", policy={"*": 1}, ends="always")],
                            after={"A": ["B"], "B": ["A"]})
    env = ooi.OptionsEnv(Alternate(), options)
    obs, info = env.reset(seed=0)
    total, done = 0.0, False
    while not done:
        mask = env.action_masks()
        obs, r, term, trunc, info = env.step(int(np.flatnonzero(mask)[0]))
        total += r
        done = term or trunc
    assert total == 10.0
    check_env(ooi.OptionsEnv(Alternate(), options), skip_render_check=True)


def test_learned_options_are_refused():
    with pytest.raises(ValueError, match="option 'x' has a learned policy"):
        ooi.OptionsEnv(Alternate(), ooi.OptionSet([ooi.Option("x")]))
