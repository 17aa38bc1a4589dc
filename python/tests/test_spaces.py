"""Every Gymnasium space of the space table (docs/python.md): the features the learner sees (hand-computed),
a short seeded learn, OptionsEnv over the same space (Gymnasium's env checker), and the bad-input errors."""

import copy
from collections import OrderedDict

import gymnasium as gym
import numpy as np
import pytest
from gymnasium import spaces
from gymnasium.utils.env_checker import check_env

import ooi
from ooi.spaces import MAX_ACTIONS, Observations

# check_env warns that an OptionsEnv is a wrapper; checking the wrapper is the point.
pytestmark = pytest.mark.filterwarnings("ignore:.*different from the unwrapped version")


class Shown(gym.Env):
    """Shows ``observations`` in turn (3 steps an episode); +1 for action ``target`` (any other: 0)."""

    metadata = {"render_modes": []}

    def __init__(self, observation_space, observations, action_space=None, target=1):
        self.observation_space = observation_space
        self.action_space = action_space or spaces.Discrete(2)
        self.observations = observations
        self.target = target
        self.actions = []

    def reset(self, *, seed=None, options=None):
        super().reset(seed=seed)
        self.t = 0
        return copy.deepcopy(self.observations[0]), {}

    def step(self, action):
        self.actions.append(action)
        assert self.action_space.contains(action), action
        self.t += 1
        reward = float(np.array_equal(np.asarray(action), np.asarray(self.target)))
        return copy.deepcopy(self.observations[self.t % len(self.observations)]), reward, self.t >= 3, False, {}


U8 = spaces.Box(0, 255, (2, 2, 1), dtype=np.uint8)
ROWS = {
    # name: (space, observations, features of each (hand-computed), index of each or None)
    "discrete": (spaces.Discrete(3), [2, 0], None, [2, 0]),
    "box_float": (spaces.Box(-2.0, 2.0, (2,), dtype=np.float32),
                  [np.array([0.5, -1.0], np.float32), np.array([2.0, 0.0], np.float32)],
                  [[0.5, -1.0], [2.0, 0.0]], None),
    "box_uint8_image": (U8, [np.array([[[0], [255]], [[51], [102]]], np.uint8), np.zeros((2, 2, 1), np.uint8)],
                        [[0.0, 1.0, 0.2, 0.4], [0.0, 0.0, 0.0, 0.0]], None),
    # one-hot per component: (1, 2) of (2, 3) is [0 1 | 0 0 1], index 1*3 + 2 = 5.
    "multi_discrete": (spaces.MultiDiscrete([2, 3]), [np.array([1, 2]), np.array([0, 1])],
                       [[0, 1, 0, 0, 1], [1, 0, 0, 1, 0]], [5, 1]),
    "multi_discrete_start": (spaces.MultiDiscrete([2, 3], start=[1, -1]), [np.array([2, 1]), np.array([1, -1])],
                             [[0, 1, 0, 0, 1], [1, 0, 1, 0, 0]], [5, 0]),
    # bits; index 1*4 + 0*2 + 1 = 5.
    "multi_binary": (spaces.MultiBinary(3), [np.array([1, 0, 1], np.int8), np.array([0, 1, 1], np.int8)],
                     [[1, 0, 1], [0, 1, 1]], [5, 3]),
    # POPGym's Autoencode: (1, 3) is [0 1 | 0 0 0 1], index 1*4 + 3 = 7.
    "tuple": (spaces.Tuple((spaces.Discrete(2), spaces.Discrete(4))), [(1, 3), (0, 1)],
              [[0, 1, 0, 0, 0, 1], [1, 0, 0, 1, 0, 0]], [7, 1]),
    # spaces.Dict sorts its keys: "a" before "b".
    "dict": (spaces.Dict({"b": spaces.Discrete(2), "a": spaces.Box(0.0, 1.0, (2,))}),
             [{"b": 1, "a": np.array([0.25, 0.75], np.float32)}, {"b": 0, "a": np.array([0.0, 1.0], np.float32)}],
             [[0.25, 0.75, 0, 1], [0.0, 1.0, 1, 0]], None),
    # An OrderedDict keeps its order; nested parts in order, depth first.
    "nested": (spaces.Dict(OrderedDict(image=spaces.Box(0, 10, (2,), dtype=np.int64),
                                       inner=spaces.Tuple((spaces.MultiDiscrete([2, 2]), spaces.MultiBinary(1))))),
               [{"image": np.array([5, 10]), "inner": (np.array([1, 0]), np.array([1], np.int8))},
                {"image": np.array([0, 0]), "inner": (np.array([0, 1]), np.array([0], np.int8))}],
               [[0.5, 1.0, 0, 1, 1, 0, 1], [0.0, 0.0, 1, 0, 0, 1, 0]], None),
}


def recording_options(seen):
    """One learned option that ends by a callable recording what it is given (the features, or a Discrete's index)."""
    def ends(x):
        seen.append(np.array(x, dtype=np.float32) if np.ndim(x) else int(x))
        return True
    return ooi.OptionSet([ooi.Option("o", policy="learned", ends=ends), ooi.Option("p", policy="learned")])


@pytest.mark.parametrize("row", sorted(ROWS))
def test_space_row_features_learning_and_options_env(row):
    space, observations, features, indices = ROWS[row]
    # The featuriser itself.
    obs = Observations(space)
    for k, o in enumerate(observations):
        f, index = obs.observe(o)
        want = np.eye(space.n, dtype=np.float32)[o] if features is None else np.array(features[k], np.float32)
        np.testing.assert_allclose(f, want, rtol=1e-6)
        assert index == (None if indices is None else indices[k])
    # The learner: what a callable sees during learn is the same, and a seed gives one run.
    seen = []
    env = Shown(space, observations)
    learner = ooi.Learner(recording_options(seen), space, env.action_space, seed=3, hidden=8)
    returns = learner.learn(env, episodes=20, progress=False)
    assert returns.shape == (20,) and returns.min() >= 0 and returns.max() <= 3
    assert seen, "the option's ends was called"
    for x in seen[:6]:
        if features is None:
            assert x in (0, 2)
        else:
            assert any(np.allclose(x, f) for f in features), x
    again = ooi.Learner(recording_options([]), space, env.action_space, seed=3, hidden=8)
    np.testing.assert_array_equal(again.learn(Shown(space, observations), episodes=20, progress=False), returns)
    assert learner.act(observations[0]) in (0, 1)
    # OptionsEnv over the same space passes Gymnasium's checker.
    zero = {"*": 0} if indices is not None else (lambda x: 0)  # a table needs an index
    options = ooi.OptionSet([ooi.Option("zero", policy=zero, ends="always"),
                             ooi.Option("one", policy=lambda x: 1, ends="always")],
                            after={"zero": ["one"], "one": ["zero", "one"]})
    wrapped = ooi.OptionsEnv(Shown(space, observations), options)
    check_env(wrapped, skip_render_check=True)
    _, info = wrapped.reset(seed=0)
    assert info["action_mask"].tolist() == [True, True]
    _, r, *_ = wrapped.step(0)
    assert r == 0.0 and wrapped.action_masks().tolist() == [False, True]
    _, r, *_ = wrapped.step(1)
    assert r == 1.0


def test_tables_name_indexed_observations_by_tuples():
    space = spaces.MultiDiscrete([2, 3])
    observations = [np.array([1, 2]), np.array([0, 1]), np.array([1, 0])]
    # (1, 2) -> 1, (0, 1) -> 0, index 3 = (1, 0) -> 1, every other -> 0; ends after acting in (1, 0).
    option = ooi.Option("t", policy={(1, 2): 1, (0, 1): 0, 3: 1, "*": 0}, ends=[(1, 0)])
    env = Shown(space, observations)
    wrapped = ooi.OptionsEnv(env, ooi.OptionSet([option]))
    wrapped.reset(seed=0)
    _, _, _, _, info = wrapped.step(0)
    assert env.actions == [1, 0, 1] and info["option_steps"] == 3
    # The same table trains.
    learner = ooi.Learner(ooi.OptionSet([option, ooi.Option("free")]), space, env.action_space, seed=1, hidden=8)
    assert learner.learn(Shown(space, observations), episodes=10, progress=False).shape == (10,)


def test_tuple_observation_tables_and_save_load(tmp_path):
    space = spaces.Tuple((spaces.Discrete(2), spaces.Discrete(4)))
    options = ooi.OptionSet([ooi.Option("t", policy={(1, 3): 1, "*": 0}, ends=[(0, 1)]), ooi.Option("free")],
                            after={"t": ["free"], "free": ["t", "free"]})
    env = Shown(space, [(1, 3), (0, 1)])
    learner = ooi.Learner(options, space, env.action_space, seed=2, hidden=8)
    learner.learn(env, episodes=10, progress=False)
    learner.save(tmp_path / "w.json")
    again = ooi.Learner.load(tmp_path / "w.json")
    assert again.observation_space == space
    for _ in range(5):
        assert learner.act((1, 3), greedy=True) == again.act((1, 3), greedy=True)


MISSION = spaces.Dict({"direction": spaces.Discrete(4), "image": spaces.Box(0, 255, (3,), dtype=np.uint8),
                       "mission": spaces.Text(max_length=20, charset="abcdefghijklmnopqrstuvwxyz ")})


def test_text_is_refused_naming_its_key_and_dropped_with_ignore(tmp_path):
    with pytest.raises(TypeError, match=r"observation_space: part 'mission' is Text\(.*cannot be a feature.*"
                                        r"ignore=\['mission'\]"):
        ooi.Learner(recording_options([]), MISSION, spaces.Discrete(2))
    seen = []
    observations = [{"direction": 2, "image": np.array([0, 255, 51], np.uint8), "mission": "go to the door"}]
    env = Shown(MISSION, observations)
    learner = ooi.Learner(recording_options(seen), MISSION, env.action_space, seed=1, hidden=8, ignore=["mission"])
    learner.learn(env, episodes=5, progress=False)
    # direction one-hot, then image scaled, in the Dict's sorted key order.
    np.testing.assert_allclose(seen[0], [0, 0, 1, 0, 0.0, 1.0, 0.2], rtol=1e-6)
    plain = ooi.Learner(ooi.OptionSet([ooi.Option("o")]), MISSION, env.action_space, ignore=["mission"])
    plain.save(tmp_path / "w.json")
    assert ooi.Learner.load(tmp_path / "w.json").ignore == ["mission"]
    options = ooi.OptionSet([ooi.Option("one", policy=lambda x: 1, ends="always")])
    check_env(ooi.OptionsEnv(Shown(MISSION, observations), options, ignore=["mission"]), skip_render_check=True)
    # Nested, by dotted path.
    nested = spaces.Dict({"obs": MISSION, "t": spaces.Discrete(2)})
    with pytest.raises(TypeError, match=r"part 'obs.mission' is Text.*ignore=\['obs.mission'\]"):
        ooi.Learner(recording_options([]), nested, spaces.Discrete(2))
    assert ooi.Learner(recording_options([]), nested, spaces.Discrete(2), ignore=["obs.mission"])


@pytest.mark.parametrize("space, part", [
    (spaces.Graph(node_space=spaces.Discrete(2), edge_space=None), "the space is Graph"),
    (spaces.Tuple((spaces.Discrete(2), spaces.Sequence(spaces.Discrete(2)))), "part '1' is Sequence"),
])
def test_spaces_that_cannot_be_features_are_refused(space, part):
    with pytest.raises(TypeError, match=f"observation_space: {part}"):
        ooi.Learner(recording_options([]), space, spaces.Discrete(2))


def test_multi_discrete_actions_are_the_product_of_their_components(tmp_path):
    action_space = spaces.MultiDiscrete([2, 3])
    target = np.array([1, 2])
    env = Shown(spaces.Discrete(1), [0], action_space, target=target)
    # A table entry is a tuple of components; flat action (1, 2) is 1*3 + 2 = 5.
    options = ooi.OptionSet([ooi.Option("right", policy={"*": (1, 2)}, ends="always"),
                             ooi.Option("flat", policy={0: 4}, ends="always"),
                             ooi.Option("call", policy=lambda x: (0, 1), ends="always")])
    wrapped = ooi.OptionsEnv(env, options)
    check_env(wrapped, skip_render_check=True)
    wrapped.reset(seed=0)
    env.actions.clear()
    assert wrapped.step(0)[1] == 1.0
    wrapped.step(1), wrapped.step(2)
    assert [a.tolist() for a in env.actions] == [[1, 2], [1, 1], [0, 1]]
    # The learner: 6 flat actions, its act returns the components; 1 in 6 random actions earn +1 (chance 0.5 a
    # 3-step episode); one learned option over all 6 reaches 2.9 (of 3) after 600 episodes here.
    learner = ooi.Learner(ooi.OptionSet([ooi.Option("o", ends="always")]), env.observation_space, action_space,
                          seed=1, hidden=16, learning_rate=0.01)
    returns = learner.learn(env, episodes=600, progress=False)
    assert returns[:30].mean() < 1.5 and returns[-50:].mean() >= 2.5, (returns[:30].mean(), returns[-50:].mean())
    a = learner.act(0, greedy=True)
    assert isinstance(a, np.ndarray) and action_space.contains(a)
    learner.save(tmp_path / "w.json")
    again = ooi.Learner.load(tmp_path / "w.json")
    assert again.action_space == action_space and again.act(0, greedy=True).tolist() == a.tolist()
    # An option learned over some actions, named by their components.
    free = ooi.OptionSet([ooi.Option("free", policy={"learned": [(0, 0), (1, 2)]}, ends="always")])
    learner = ooi.Learner(free, env.observation_space, action_space, seed=1, hidden=16)
    for _ in range(10):
        assert learner.act(0).tolist() in ([0, 0], [1, 2])
    with pytest.raises(ValueError, match=r"options: option `x`: policy: action \(1, 2, 0\) has 3 values"):
        ooi.Learner(ooi.OptionSet([ooi.Option("x", policy={"*": (1, 2, 0)})]), env.observation_space, action_space)
    with pytest.raises(ValueError, match=r"action_space: MultiDiscrete\(\[100 100\]\) has 10000 actions.*"
                                         f"{MAX_ACTIONS}"):
        ooi.Learner(options, env.observation_space, spaces.MultiDiscrete([100, 100]))


class CueRecall(gym.Env):
    """A memory task over ``MultiDiscrete([3, 2])`` observations: a cue (0 or 1) is shown at the first step as
    (cue, 0), then (2, 0) for ``gap`` steps, then the query (2, 1); at the query, naming the cue earns +1 and the
    other action -1 (the episode ends). Any memoryless policy names the cue half the time: chance is 0."""

    metadata = {"render_modes": []}
    observation_space = spaces.MultiDiscrete([3, 2])
    action_space = spaces.Discrete(2)

    def __init__(self, gap=3):
        self.gap = gap

    def reset(self, *, seed=None, options=None):
        super().reset(seed=seed)
        self.cue, self.t = int(self.np_random.integers(2)), 0
        return np.array([self.cue, 0]), {}

    def step(self, action):
        self.t += 1
        if self.t <= self.gap:
            return np.array([2, 1 if self.t == self.gap else 0]), 0.0, False, False, {}
        return np.array([2, 1]), 1.0 if action == self.cue else -1.0, True, False, {}


def test_a_multi_discrete_memory_task_is_learned_above_chance():
    # Options say-k act k for one step; the OOIs let say-k follow only itself: the first decision, on seeing
    # the cue, is the memory. Chance (a memoryless policy) is 0; measured (seeds 4, 5, 6): 0.90, 0.91, 0.93 over
    # the last 300 with OOIs, 0.01, 0.07, 0.04 without.
    env = CueRecall()
    options = ooi.OptionSet([ooi.Option("say0", policy={"*": 0}, ends="always"),
                             ooi.Option("say1", policy={"*": 1}, ends="always")],
                            after={"say0": ["say0"], "say1": ["say1"]})
    learner = ooi.Learner(options, env.observation_space, env.action_space, seed=4)
    returns = learner.learn(env, episodes=1500, progress=False)
    assert abs(returns[:200].mean()) < 0.3, returns[:200].mean()
    assert returns[-300:].mean() >= 0.8, returns[-300:].mean()
    # PPO reads the same observations.
    ppo = ooi.Learner(options, env.observation_space, env.action_space, seed=4, algorithm="ppo", rollout=64,
                      minibatch=32)
    assert ppo.learn(env, episodes=20, progress=False).shape == (20,)
    # Without OOIs the same options cannot remember: at most chance.
    learner = ooi.Learner(options.without_oois(), env.observation_space, env.action_space, seed=4)
    assert learner.learn(env, episodes=1500, progress=False)[-300:].mean() < 0.3


def test_bad_input_names_the_argument_and_the_part():
    box = spaces.Box(0.0, 1.0, (3,))
    with pytest.raises(ValueError, match=r"options: option `up`: policy: observation 3: the observation space "
                                         r"Box\(.*has no index"):
        ooi.Learner(ooi.OptionSet([ooi.Option("up", policy={3: 1, "*": 0})]), box, spaces.Discrete(2))
    with pytest.raises(ValueError, match=r"options: option `up`: ends: observation \(1, 0\): the observation space"):
        ooi.Learner(ooi.OptionSet([ooi.Option("up", ends=[(1, 0)])]), box, spaces.Discrete(2))
    with pytest.raises(ValueError, match=r"options: option `up`: policy: a table policy needs .* discrete observations"):
        ooi.Learner(ooi.OptionSet([ooi.Option("up", policy={"*": 1})]), box, spaces.Discrete(2))
    md = spaces.MultiDiscrete([2, 3])
    with pytest.raises(ValueError, match=r"options: option `up`: policy: observation \(1, 0, 1\) has 3 values, the "
                                         r"observation space MultiDiscrete\(\[2 3\]\) has 2 components"):
        ooi.Learner(ooi.OptionSet([ooi.Option("up", policy={(1, 0, 1): 1})]), md, spaces.Discrete(2))
    with pytest.raises(ValueError, match=r"options: option `up`: policy: observation \(1, 5\): component 1 is 5, "
                                         r"outside 0..=2"):
        ooi.OptionsEnv(Shown(md, [np.array([0, 0])]), ooi.OptionSet([ooi.Option("up", policy={(1, 5): 1, "*": 0},
                                                                                ends="always")]))
    with pytest.raises(ValueError, match=r"options: option `up`: ends: observation \(1,\): a Discrete observation is "
                                         r"named by an int"):
        ooi.Learner(ooi.OptionSet([ooi.Option("up", ends=[(1,)])]), spaces.Discrete(3), spaces.Discrete(2))
    with pytest.raises(ValueError, match=r"ignore: no part 'goal'"):
        ooi.Learner(recording_options([]), MISSION, spaces.Discrete(2), ignore=["mission", "goal"])
    with pytest.raises(TypeError, match=r"action_space: the learner needs a Discrete or MultiDiscrete action space "
                                        r"\(or a float Box, for parametric options\), found MultiBinary"):
        ooi.Learner(recording_options([]), md, spaces.MultiBinary(2))
    with pytest.raises(TypeError, match=r"action_space: a Box of int64 actions; the learner takes a float Box"):
        ooi.Learner(recording_options([]), md, spaces.Box(0, 1, (2,), dtype=np.int64))
    # An observation outside its space, from the env, names the part.
    env = Shown(spaces.Dict({"grid": md}), [{"grid": np.array([0, 3])}])
    with pytest.raises(ValueError, match=r"env: observation part `grid\[1\]`: value 3 is outside 0..=2"):
        ooi.Learner(recording_options([]), env.observation_space, env.action_space).learn(env, 1, progress=False)
    env = Shown(spaces.Dict({"grid": md}), [{"cell": np.array([0, 1])}])
    with pytest.raises(ValueError, match=r"env: the observation has no key 'grid'"):
        ooi.Learner(recording_options([]), env.observation_space, env.action_space).learn(env, 1, progress=False)
