"""The built-in expert top level (``top_level = "expert"``) and observation filters (``[agents.in]``) from
Python: the same runs as ``ooi run`` on an experiment file that uses them, episode for episode."""

import json

import gymnasium as gym
import numpy as np
import pandas as pd
import pytest

import ooi


def rust_run(tmp_path, toml: str, agent: str, episodes: int) -> tuple[int, np.ndarray]:
    """The run seed and the returns of run 0 of ``agent`` of the experiment ``toml``, run by ``ooi.run``."""
    path = tmp_path / "exp.toml"
    path.write_text(toml)
    out = tmp_path / "out"
    ooi.run(str(path), runs=1, episodes=episodes, out=out, jobs=1, progress=False)
    seed = json.loads((out / "runs" / agent / "run-0.json").read_text())["seed"]
    returns = pd.read_csv(out / "runs" / agent / "run-0.csv")["return"].to_numpy()
    return seed, returns


def test_khepera_expert_is_ooi_runs_expert(tmp_path):
    toml = """name = "k"
episodes = 10
[environment]
kind = "khepera"
[learner]
fixed_steps = "skip"
normalisation = "decision"
[[agents]]
name = "expert"
options = "khepera-12"
top_level = "expert"
"""
    seed, expected = rust_run(tmp_path, toml, "expert", 12)
    env = gym.make("ooi/Khepera-v0")
    options = ooi.OptionSet.builtin("khepera-12", expert=True)
    assert options.expert and not ooi.OptionSet.builtin("khepera-12").expert
    learner = ooi.Learner(options, env.observation_space, env.action_space, seed=seed,
                          fixed_steps="skip", normalisation="decision")
    returns = learner.learn(env, episodes=12, progress=False)
    np.testing.assert_allclose(returns, expected, rtol=1e-5)
    assert returns.mean() > 5, "the expert scores about 10"


def test_treemaze_observation_filters_are_ooi_runs_in(tmp_path):
    # The first option is the one the first bit asks for: 0-- where the bit is 0, 1-- where it is 1.
    toml = """name = "t"
episodes = 10
[environment]
kind = "treemaze"
[[agents]]
name = "filtered"
options = "treemaze-14"
[agents.in]
"0--" = ["d0 k4 b0"]
"1--" = ["d0 k4 b1"]
"""
    seed, expected = rust_run(tmp_path, toml, "filtered", 300)
    env = gym.make("ooi/TreeMaze-v0")
    labels = env.unwrapped.observation_labels
    # A label or an index, as in option tables.
    options = ooi.OptionSet.builtin("treemaze-14").only_in({"0--": ["d0 k4 b0"], "1--": [labels.index("d0 k4 b1")]})
    learner = ooi.Learner(options, env.observation_space, env.action_space, seed=seed)
    returns = learner.learn(env, episodes=300, progress=False)
    np.testing.assert_allclose(returns, expected, rtol=1e-5)
    unfiltered = ooi.Learner(ooi.OptionSet.builtin("treemaze-14"), env.observation_space, env.action_space, seed=seed)
    assert not np.array_equal(unfiltered.learn(env, episodes=300, progress=False), returns)


def test_object_gathering_expert_and_act():
    env = gym.make("ooi/ObjectGathering-v0")
    learner = ooi.Learner(ooi.OptionSet.builtin("object-gathering-12", expert=True), env.observation_space,
                          env.action_space, seed=1)
    returns = learner.learn(env, episodes=400, progress=False)
    assert 8.5 < returns.mean() < 11.5, "the expert scores 10 on average"
    # act follows the expert too: it starts with G1 (go to the green terminal), one step at a time.
    obs, _ = env.reset(seed=0)
    learner.begin_episode()
    assert learner.act(obs) == 1 and learner.previous_option == "G1"
    # Learned object gathering from Python (one-hot inputs of the Discrete(2) observation).
    learned = ooi.Learner(ooi.OptionSet.builtin("object-gathering-12"), env.observation_space, env.action_space, seed=1)
    assert learned.learn(env, episodes=50, progress=False).shape == (50,)


def test_filters_on_masks_and_sets_of_options():
    env = gym.make("ooi/TreeMaze-v0")
    s = ooi.OptionSet.builtin("treemaze-14")
    f = s.only_in({"0--": [8]})
    full, masked = s._resolve(3, 40), f._resolve(3, 40)
    assert full.top_mask(8, None)[0] and masked.top_mask(8, None)[0]
    assert full.top_mask(9, None)[0] and not masked.top_mask(9, None)[0]
    assert masked.top_mask(9, None)[1:] == full.top_mask(9, None)[1:]
    # Filters stay through without_oois (an experiment's oois = "none" with `in`) and save/load.
    n = f.without_oois()._resolve(3, 40)
    assert all(n.top_mask(9, 2)[1:]) and not n.top_mask(9, 2)[0]
    assert ooi.OptionSet._from_description(f._describe())._resolve(3, 40).top_mask(9, None) == masked.top_mask(9, None)
    # A set of Options: the labels are the learner's.
    opts = ooi.OptionSet([ooi.Option("a", policy={"*": 0}, ends="always"), ooi.Option("b", policy={"*": 1}, ends="always")])
    space, actions = gym.spaces.Discrete(3), gym.spaces.Discrete(2)
    l = ooi.Learner(opts.only_in({"a": ["zero"]}), space, actions, observation_labels=["zero", "one", "two"])
    l.begin_episode()
    assert [l.act(1) for _ in range(5)] == [1] * 5, "only b may start outside `zero`"


def test_expert_and_filter_errors():
    with pytest.raises(ValueError, match="expert: option set `treemaze-14` has no built-in expert; the sets with one "
                                         "are: object-gathering-12, khepera-12"):
        ooi.OptionSet.builtin("treemaze-14", expert=True)
    with pytest.raises(TypeError, match="expert"):
        ooi.OptionSet.builtin("object-gathering-12", expert="yes")
    expert = ooi.OptionSet.builtin("object-gathering-12", expert=True)
    with pytest.raises(ValueError, match="without_oois: the expert runs on the designed OOIs"):
        expert.without_oois()
    with pytest.raises(ValueError, match="only_in: the expert runs on the designed OOIs"):
        expert.only_in({"G1": [0]})
    s = ooi.OptionSet.builtin("treemaze-14")
    with pytest.raises(ValueError, match="no option is named `up`"):
        s.only_in({"up": [0]})
    with pytest.raises(ValueError, match="unknown observation `nowhere`|nowhere"):
        s.only_in({"0--": ["nowhere"]})
    with pytest.raises(TypeError, match="expected a list of observations"):
        s.only_in({"0--": "d0 k4 b0"})
    with pytest.raises(ValueError, match="not discrete"):
        ooi.OptionSet.builtin("khepera-12").only_in({"G1": [0]})
    opts = ooi.OptionSet([ooi.Option("a", policy={"*": 0}, ends="always")]).only_in({"b": [0]})
    with pytest.raises(ValueError, match="no option is named `b`"):
        ooi.Learner(opts, gym.spaces.Discrete(3), gym.spaces.Discrete(2))
    # The expert reads the observation's index: a Khepera Box observation from Python has none.
    env = gym.make("ooi/Khepera-v0")
    learner = ooi.Learner(ooi.OptionSet.builtin("khepera-12", expert=True), env.observation_space, env.action_space)
    obs, _ = env.reset(seed=0)
    with pytest.raises(ValueError, match="Box observation"):
        learner.act(obs)


def test_expert_save_and_load(tmp_path):
    env = gym.make("ooi/ObjectGathering-v0")
    learner = ooi.Learner(ooi.OptionSet.builtin("object-gathering-12", expert=True), env.observation_space,
                          env.action_space, seed=1, hidden=10)
    learner.save(tmp_path / "w.json")
    again = ooi.Learner.load(tmp_path / "w.json")
    assert again.options.expert
