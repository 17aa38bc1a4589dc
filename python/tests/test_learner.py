"""The learner from Python: the published TreeMaze level, Python envs and options, errors, save/load."""

import json
import traceback

import gymnasium as gym
import numpy as np
import pytest

import ooi
from conftest import Alternate, EnvBroke


def test_treemaze_14_reaches_the_published_level():
    # As tests/learning.rs: 12 000 episodes from seed 5, the last 1 000 at ≥ 8.0 (optimum 8.2).
    env = gym.make("ooi/TreeMaze-v0")
    learner = ooi.Learner(ooi.OptionSet.builtin("treemaze-14"), env.observation_space, env.action_space, seed=5)
    returns = learner.learn(env, episodes=12_000, progress=False)
    assert returns.shape == (12_000,)
    assert returns[11_000:].mean() >= 8.0
    # Evaluation: the greedy policy reaches the goal.
    total = 0.0
    for seed in range(10):
        obs, _ = env.reset(seed=seed)
        learner.begin_episode()
        done = False
        while not done:
            obs, r, term, trunc, _ = env.step(learner.act(obs, greedy=True))
            total += r
            done = term or trunc
    assert total / 10 >= 8.0


def abab(oois: bool) -> ooi.OptionSet:
    options = [ooi.Option("A", policy=lambda obs: 0, ends="always"),
               ooi.Option("B", policy={"*": 1}, ends="always"),
               ooi.Option("either", policy="learned", ends=lambda obs: True)]
    if not oois:
        return ooi.OptionSet(options)
    return ooi.OptionSet(options, start=["A", "B", "either"], after={"A": ["B"], "B": ["A"], "either": ["A", "B"]})


def test_python_env_with_python_options_oois_beat_no_oois():
    # With OOIs every top-level decision after the first has one option left,
    # which trains the network as in the published code (single_option="train");
    # that learns this task more slowly than "skip": seeds 1-4 gave 8.70, 9.19,
    # 10.0, 8.56 after 1 500 episodes (9.78, 9.55, 9.87, 9.73 with "skip") and
    # 9.82, 9.96, 9.91, 8.74 after 3 000.
    env = Alternate()
    scores = {}
    for oois in (True, False):
        learner = ooi.Learner(abab(oois), env.observation_space, env.action_space, seed=1)
        returns = learner.learn(env, episodes=3000, progress=False)
        scores[oois] = returns[-200:].mean()
    assert scores[True] >= 9.0, scores
    assert scores[False] < 5.0, scores


def test_same_seed_same_returns():
    env = Alternate()
    runs = [ooi.Learner(abab(True), env.observation_space, env.action_space, seed=3).learn(env, 50, progress=False)
            for _ in range(2)]
    np.testing.assert_array_equal(*runs)


def test_exceptions_propagate_with_their_traceback():
    env = Alternate(fail_at=25)
    learner = ooi.Learner(abab(True), env.observation_space, env.action_space, seed=1)
    with pytest.raises(EnvBroke, match="the env broke") as info:
        learner.learn(env, episodes=100, progress=False)
    assert "raise_from_the_env" in "".join(traceback.format_tb(info.value.__traceback__))

    def probe(obs):
        raise KeyError("probe failed")

    options = ooi.OptionSet([ooi.Option("p", policy=probe, ends="always")])
    learner = ooi.Learner(options, env.observation_space, env.action_space, seed=1)
    with pytest.raises(KeyError, match="probe failed"):
        learner.learn(Alternate(), episodes=3, progress=False)
    options = ooi.OptionSet([ooi.Option("p", policy=lambda obs: 5, ends="always")])
    learner = ooi.Learner(options, env.observation_space, env.action_space, seed=1)
    with pytest.raises(ValueError, match="option `p`: policy returned action 5"):
        learner.learn(Alternate(), episodes=3, progress=False)


def test_bad_arguments_name_the_argument():
    env = gym.make("ooi/TreeMaze-v0")
    obs, act = env.observation_space, env.action_space
    with pytest.raises(ValueError, match=r"option `up`: policy: unknown action `7`"):
        ooi.Learner(ooi.OptionSet([ooi.Option("up", policy={"*": 7}, ends="always")]), obs, act)
    with pytest.raises(ValueError, match=r"after: unknown option 'down'"):
        ooi.OptionSet([ooi.Option("up")], after={"down": ["up"]})
    with pytest.raises(ValueError, match=r"after\['up'\]: unknown option 'dwn'"):
        ooi.OptionSet([ooi.Option("up")], after={"up": ["dwn"]})
    with pytest.raises(TypeError, match="observation_space"):
        ooi.Learner(ooi.OptionSet([ooi.Option("up")]), gym.spaces.Tuple([obs, gym.spaces.Text(5)]), act)
    with pytest.raises(TypeError, match="action_space"):
        ooi.Learner(ooi.OptionSet([ooi.Option("up")]), obs, gym.spaces.MultiBinary(2))
    # Over a Box action space a learned option is a learned Gaussian (test_continuous.py); a table is refused.
    box = gym.spaces.Box(0, 1, (2,))
    assert ooi.Learner(ooi.OptionSet([ooi.Option("up")]), obs, box).episodes == 0
    with pytest.raises(ValueError, match="options: option `up`: policy: over a Box action space"):
        ooi.Learner(ooi.OptionSet([ooi.Option("up", policy={"*": 0})]), obs, box)
    with pytest.raises(TypeError, match="hiden"):
        ooi.Learner(ooi.OptionSet([ooi.Option("up")]), obs, act, hiden=10)
    with pytest.raises(ValueError, match="learning_rate"):
        ooi.Learner(ooi.OptionSet([ooi.Option("up")]), obs, act, learning_rate=-1.0)
    with pytest.raises(ValueError, match="lstm_gate: unknown variant `hard`"):
        ooi.Learner(ooi.OptionSet([ooi.Option("up")]), obs, act, network="lstm", lstm_gate="hard")
    with pytest.raises(ValueError, match="hidden: invalid type: string"):
        ooi.Learner(ooi.OptionSet([ooi.Option("up")]), obs, act, hidden="wide")
    with pytest.raises(ValueError, match="ends: unknown value 'sometimes'"):
        ooi.Option("up", ends="sometimes")
    with pytest.raises(ValueError, match="name: unknown option set `treemaze-15`"):
        ooi.OptionSet.builtin("treemaze-15")
    with pytest.raises(ValueError, match="options: the option set is over 3 actions, the environment has 2"):
        ooi.Learner(ooi.OptionSet.builtin("treemaze-14"), gym.spaces.Discrete(40), gym.spaces.Discrete(2))
    with pytest.raises(ValueError, match="env: its observation_space"):
        ooi.Learner(ooi.OptionSet([ooi.Option("up")]), obs, act).learn(Alternate(), 1)


def test_labels_name_observations_and_actions():
    env = gym.make("ooi/Pomdp-v0", file="tiger", max_steps=5)
    labels = env.unwrapped.observation_labels, env.unwrapped.action_labels
    assert labels[1][0]  # the .pomdp file's action names
    listen = ooi.Option("listen", policy={"*": labels[1][0]}, ends=[labels[0][0]])
    learner = ooi.Learner(ooi.OptionSet([listen, ooi.Option("free")]), env.observation_space, env.action_space,
                          observation_labels=labels[0], action_labels=labels[1], seed=2)
    assert learner.learn(env, episodes=20, progress=False).shape == (20,)


def test_save_and_load(tmp_path):
    env = gym.make("ooi/TreeMaze-v0")
    for options in (ooi.OptionSet.builtin("treemaze-14"), ooi.OptionSet.random(4, 3, seed=2),
                    ooi.OptionSet([ooi.Option("up", policy={"*": 2, 3: 0}, ends=[3]), ooi.Option("x")],
                                  after={"up": ["x"], "x": ["up", "x"]})):
        learner = ooi.Learner(options, env.observation_space, env.action_space, seed=1, hidden=20)
        learner.learn(env, episodes=30, progress=False)
        learner.save(tmp_path / "w.json")
        again = ooi.Learner.load(tmp_path / "w.json")
        for seed in range(3):
            obs, _ = env.reset(seed=seed)
            learner.begin_episode(), again.begin_episode()
            for _ in range(30):
                a = learner.act(obs, greedy=True)
                assert a == again.act(obs, greedy=True)
                obs, _, term, trunc, _ = env.step(a)
                if term or trunc:
                    break


def test_load_refuses_a_header_that_contradicts_the_learner(tmp_path):
    # Issue 34: each header field is checked against the learner load builds; the field and both values are named.
    env = gym.make("ooi/TreeMaze-v0")
    learner = ooi.Learner(ooi.OptionSet.builtin("treemaze-14"), env.observation_space, env.action_space, seed=1, hidden=20)
    good = tmp_path / "w.json"
    learner.save(good)
    weights = json.loads(good.read_text())
    built = "in the weights file, but the agent is built with"
    cases = [
        ("inputs", 99, f"path: `inputs` is 99 {built} {weights['inputs']}"),
        ("outputs", 3, f"path: `outputs` is 3 {built} {weights['outputs']}"),
        ("format", "ooi-weights-0", f"path: `format` is `ooi-weights-0` {built} `ooi-weights-1`"),
    ]
    for key, value, message in cases:
        hostile = tmp_path / f"{key}.json"
        hostile.write_text(json.dumps({**weights, key: value}))
        with pytest.raises(ValueError) as e:
            ooi.Learner.load(hostile)
        assert str(e.value) == message
    # The file's own sizes against the ones asked for.
    with pytest.raises(ValueError) as e:
        ooi.Learner.load(good, hidden=16)
    assert str(e.value) == f"path: `hidden` is 20 {built} 16"
    with pytest.raises(ValueError) as e:
        ooi.Learner.load(good, network="lstm")
    assert str(e.value) == f'path: `network` is "mlp" {built} "lstm"'
    # A hidden layer past the learner's limit is refused before anything is built.
    huge = tmp_path / "huge.json"
    huge.write_text(json.dumps({**weights, "hidden": 10**12}))
    with pytest.raises(ValueError, match="hidden"):
        ooi.Learner.load(huge)
    assert ooi.Learner.load(good).act(env.reset(seed=0)[0], greedy=True) in range(env.action_space.n)


def test_the_issue_example_runs():
    env = gym.make("ooi/TreeMaze-v0", corridor=2, height=2)

    def my_callable(obs):
        return 2

    def my_other_callable(obs):
        return obs % 3 == 0

    options = ooi.OptionSet(
        [ooi.Option("up", policy={"*": 0, 3: 2}, ends=[3]),
         ooi.Option("explore", policy="learned", ends="learned"),
         ooi.Option("probe", policy=my_callable, ends=my_other_callable)],
        start=["explore"], after={"up": ["explore"], "explore": ["up", "explore", "probe"], "probe": ["up"]})
    learner = ooi.Learner(options, env.observation_space, env.action_space, seed=1, hidden=100)
    returns = learner.learn(env, episodes=30, progress=False)
    assert returns.dtype == np.float32 and len(returns) == 30
    obs, _ = env.reset(seed=0)
    assert learner.act(obs) in range(3)


def test_wrappers_of_a_builtin_env_are_honoured():
    env = gym.wrappers.TimeLimit(gym.make("ooi/TreeMaze-v0"), max_episode_steps=5)
    learner = ooi.Learner(ooi.OptionSet.builtin("treemaze-14"), env.observation_space, env.action_space, seed=1)
    # Through Python, the time limit cuts every episode at 5 steps of −0.1.
    assert np.allclose(learner.learn(env, episodes=20, progress=False), -0.5)


def test_lstm_act_carries_its_state_and_begin_episode_resets_it():
    # An LSTM learner acts from its state: the same greedy episode twice
    # after begin_episode, from the same env seed.
    env = gym.make("ooi/TreeMaze-v0")
    options = ooi.OptionSet.builtin("treemaze-14").without_oois()
    learner = ooi.Learner(options, env.observation_space, env.action_space, seed=3, network="lstm", lstm_units=8)
    learner.learn(env, episodes=50, progress=False)

    def episode():
        obs, _ = env.reset(seed=11)
        learner.begin_episode()
        actions = []
        for _ in range(40):
            a = learner.act(obs, greedy=True)
            actions.append(a)
            obs, _, term, trunc, _ = env.step(a)
            if term or trunc:
                break
        return actions

    assert episode() == episode()
