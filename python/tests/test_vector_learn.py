"""``Learner.learn`` over vector envs: every sub-environment's episodes feed one learner (one lane each),
with Gymnasium's auto-reset modes, seeded, and learning."""

import gymnasium as gym
import numpy as np
import pytest
from gymnasium import spaces
from gymnasium.vector import AutoresetMode, SyncVectorEnv, VectorEnv
from gymnasium.vector.utils import batch_space

import ooi
from conftest import Alternate


class KnownLengths(VectorEnv):
    """Sub-environment ``i``'s episodes last ``lengths[i]`` steps with reward 1 each (terminated, or truncated
    for odd ``i``). Under ``NEXT_STEP``, the step after an episode's end is its reset: reward 100 (which no
    episode may count) and the action ignored."""

    def __init__(self, lengths, mode):
        self.lengths = np.array(lengths)
        self.num_envs = len(lengths)
        self.metadata = {"autoreset_mode": mode}
        self.single_observation_space = spaces.Discrete(1)
        self.single_action_space = spaces.Discrete(2)
        self.observation_space = batch_space(self.single_observation_space, self.num_envs)
        self.action_space = batch_space(self.single_action_space, self.num_envs)
        self.steps = 0

    def reset(self, *, seed=None, options=None):
        self.t = np.zeros(self.num_envs, dtype=np.int64)
        self.resetting = np.zeros(self.num_envs, dtype=bool)
        return np.zeros(self.num_envs, dtype=np.int64), {}

    def step(self, actions):
        assert len(actions) == self.num_envs
        self.steps += 1
        n = self.num_envs
        rewards, terminated, truncated = np.zeros(n), np.zeros(n, dtype=bool), np.zeros(n, dtype=bool)
        for i in range(n):
            if self.resetting[i]:
                self.t[i], self.resetting[i], rewards[i] = 0, False, 100.0
                continue
            self.t[i] += 1
            rewards[i] = 1.0
            if self.t[i] == self.lengths[i]:
                (truncated if i % 2 else terminated)[i] = True
                if self.metadata["autoreset_mode"] == AutoresetMode.NEXT_STEP:
                    self.resetting[i] = True
                else:
                    self.t[i] = 0
        return np.zeros(n, dtype=np.int64), rewards, terminated, truncated, {}


def two_letters() -> ooi.OptionSet:
    return ooi.OptionSet([ooi.Option("A", policy={"*": 0}, ends="always"),
                          ooi.Option("B", policy={"*": 1}, ends="always")])


@pytest.mark.parametrize("algorithm", ["reinforce", "ppo"])
@pytest.mark.parametrize("mode, expected, steps", [
    # Lengths 1, 2, 3. Next-step: environment i ends an episode every lengths[i] + 1 steps (its reset takes
    # one), at steps 1, 3, 5, 7, 9, 11 | 2, 5, 8, 11 | 3, 7, 11; in step order, then index order.
    (AutoresetMode.NEXT_STEP, [1, 2, 1, 3, 1, 2, 1, 3, 2, 1, 1, 2, 3], 11),
    # Same-step: every lengths[i] steps: 1, 2, ..., 6 | 2, 4, 6 | 3, 6.
    (AutoresetMode.SAME_STEP, [1, 1, 2, 1, 3, 1, 2, 1, 1, 2, 3], 6),
])
def test_episodes_of_known_lengths_are_counted_as_gymnasium_resets_them(algorithm, mode, expected, steps):
    env = KnownLengths([1, 2, 3], mode)
    config = {"algorithm": "ppo", "rollout": 8, "minibatch": 4} if algorithm == "ppo" else {}
    learner = ooi.Learner(two_letters(), env.single_observation_space, env.single_action_space, seed=0, **config)
    returns = learner.learn(env, episodes=len(expected), progress=False)
    np.testing.assert_array_equal(returns, np.array(expected, dtype=np.float32))
    assert env.steps == steps
    assert learner.episodes == len(expected)


def test_other_autoreset_modes_are_refused_naming_them():
    env = KnownLengths([1, 2], AutoresetMode.DISABLED)
    learner = ooi.Learner(two_letters(), env.single_observation_space, env.single_action_space)
    with pytest.raises(ValueError, match="^env: autoreset_mode AutoresetMode.DISABLED is not supported; .*NEXT_STEP.*SAME_STEP"):
        learner.learn(env, episodes=3, progress=False)


class Corridor(gym.Env):
    """python/bench/vector_learn.py's env: a cue (0 or 1), 4 corridor cells (observation 2), a junction that
    shows the cue again (3 + cue) where action 0 or 1 ends the episode, +1 if it is the cue, -1 otherwise;
    action 2 moves on. Truncated after 30 steps."""

    metadata = {"render_modes": []}

    def __init__(self):
        self.observation_space = spaces.Discrete(5)
        self.action_space = spaces.Discrete(3)

    def reset(self, *, seed=None, options=None):
        super().reset(seed=seed)
        self.cue, self.position, self.t = int(self.np_random.integers(2)), 0, 0
        return self.cue, {}

    def step(self, action):
        self.t += 1
        if self.position == 4 and action != 2:
            return 3 + self.cue, (1.0 if action == self.cue else -1.0), True, False, {}
        if self.position < 4 and action == 2:
            self.position += 1
        return (3 + self.cue if self.position == 4 else 2), 0.0, False, self.t >= 30, {}


def corridor_options() -> ooi.OptionSet:
    go = ooi.Option("go", policy={"*": 2}, ends=[3, 4])
    up = ooi.Option("up", policy={"*": 0}, ends="always")
    down = ooi.Option("down", policy={"*": 1}, ends="always")
    return ooi.OptionSet([go, up, down], start=["go"], after={"go": ["up", "down"], "up": ["go"], "down": ["go"]})


@pytest.mark.parametrize("algorithm", ["reinforce", "ppo"])
def test_a_sync_vector_env_of_python_envs_learns_and_repeats_itself(algorithm):
    # 4 Python corridors side by side: the top level must turn the way the junction shows. Chance (learning
    # nothing): -0.04; optimum 1. Measured (last 200 of 1,500 episodes, seeds 1-3): reinforce 0.94, 0.93, 0.87;
    # PPO 0.99, 0.75, 0.99.
    config = {"algorithm": "ppo", "rollout": 256} if algorithm == "ppo" else {}
    make = lambda: SyncVectorEnv([Corridor for _ in range(4)])
    env = make()
    learn = lambda n: ooi.Learner(corridor_options(), env.single_observation_space, env.single_action_space,
                                  seed=1, **config).learn(make(), episodes=n, progress=False)
    returns = learn(1500)
    assert returns.shape == (1500,)
    np.testing.assert_array_equal(returns[:100], learn(100))
    assert returns[-200:].mean() >= 0.8, returns[-200:].mean()


def test_the_builtin_vector_env_learns_treemaze_as_envs_lanes():
    # make_vec's TreeMaze is trained on num_envs Rust TreeMazes side by side: the same episodes as a single
    # built-in env with envs=4. Measured (last 500 of 4,000 episodes, seeds 4, 5, 6): 7.76, 7.76, 7.14; one env
    # 6.66, 7.52 (seeds 4, 5, test_ppo.py); chance (learning nothing) -0.46; optimum 8.2.
    vec = gym.make_vec("ooi/TreeMaze-v0", num_envs=4, vectorization_mode="vector_entry_point")
    single = gym.make("ooi/TreeMaze-v0")
    config = {"algorithm": "ppo", "rollout": 512, "fixed_steps": "skip"}
    make = lambda **extra: ooi.Learner(ooi.OptionSet.builtin("treemaze-14"), single.observation_space,
                                       single.action_space, seed=4, **config, **extra)
    returns = make().learn(vec, episodes=4000, progress=False)
    np.testing.assert_array_equal(returns[:300], make(envs=4).learn(single, episodes=300, progress=False))
    assert returns[-500:].mean() >= 6.0, returns[-500:].mean()


def test_bad_vector_arguments_name_the_argument():
    env = SyncVectorEnv([Alternate for _ in range(3)])
    learner = ooi.Learner(two_letters(), env.single_observation_space, env.single_action_space, algorithm="ppo", envs=2)
    with pytest.raises(ValueError, match="^envs: the learner was made for 2 environments side by side, the vector env has 3"):
        learner.learn(env, episodes=3, progress=False)
    with pytest.raises(ValueError, match="^envs: 2 environments side by side need a vector env"):
        learner.learn(Alternate(), episodes=3, progress=False)
    other = ooi.Learner(two_letters(), spaces.Discrete(2), env.single_action_space)
    with pytest.raises(ValueError, match="^env: its single_observation_space is Discrete\\(1\\)"):
        other.learn(env, episodes=3, progress=False)




class Cue(gym.Env):
    """A cue, then told apart by a MultiDiscrete action: the observation holds (cue c, t = 0), then (0, 1),
    the cue hidden; the action ``[a, b]`` pays +1 at t = 1 if ``a`` is the cue (``b`` is ignored), −1
    otherwise; the action at t = 0 is free. As a ``Dict`` or a ``Tuple``: a vector env batches either part
    by part, and the actions as rows. A memoryless policy earns 0; remembering the cue earns 1."""

    def __init__(self, kind="dict"):
        self.kind = kind
        parts = {"cue": spaces.Discrete(2), "t": spaces.Discrete(2)}
        self.observation_space = spaces.Dict(parts) if kind == "dict" else spaces.Tuple(tuple(parts.values()))
        self.action_space = spaces.MultiDiscrete([2, 3])

    def _obs(self, cue, t):
        return {"cue": cue, "t": t} if self.kind == "dict" else (cue, t)

    def reset(self, *, seed=None, options=None):
        super().reset(seed=seed)
        self.cue, self.t = int(self.np_random.integers(2)), 0
        return self._obs(self.cue, 0), {}

    def step(self, action):
        assert self.action_space.contains(np.asarray(action)), action
        self.t += 1
        if self.t == 1:
            return self._obs(0, 1), 0.0, False, False, {}
        return self._obs(0, 1), 1.0 if int(action[0]) == self.cue else -1.0, True, False, {}


def test_a_vector_env_of_dict_observations_and_multi_discrete_actions_is_stepped():
    env = SyncVectorEnv([Cue] * 4)
    options = ooi.OptionSet([ooi.Option("a", ends="never"), ooi.Option("b", ends="never")])
    learner = ooi.Learner(options, env.single_observation_space, env.single_action_space, seed=3)
    # Cue.step asserts that each action is a valid [a, b].
    returns = learner.learn(env, episodes=400, progress=False)
    assert len(returns) == 400 and set(np.unique(returns)) <= {-1.0, 1.0}


def test_a_vector_env_of_tuple_observations_learns_with_option_tables():
    env = SyncVectorEnv([lambda: Cue("tuple")] * 4)
    # Tuples of discretes are indexed, so options may be tables; the OOIs let each follow only itself.
    say = [ooi.Option(f"say-{c}", policy={"*": (c, 0)}, ends="always") for c in (0, 1)]
    options = ooi.OptionSet(say, after={"say-0": ["say-0"], "say-1": ["say-1"]})
    learner = ooi.Learner(options, env.single_observation_space, env.single_action_space, seed=3)
    returns = learner.learn(env, episodes=2500, progress=False)
    assert len(returns) == 2500
    # Chance 0: the choice at the cue must be learned. Seeds 1-4 measured 0.96-0.98 over
    # episodes 2000-2500.
    assert returns[-500:].mean() >= 0.9, returns[-500:].mean()


class KnownBoxLengths(KnownLengths):
    """:class:`KnownLengths` over ``Box(low, high, (2,))`` actions of ``dtype``: every batch of actions is
    recorded, to check its shape, dtype and bounds, and that a resetting sub-environment gets the box's centre."""

    def __init__(self, lengths, mode, dtype=np.float32):
        super().__init__(lengths, mode)
        self.single_action_space = spaces.Box(np.array([-1.0, 0.0], dtype=dtype), np.array([1.0, 4.0], dtype=dtype),
                                             (2,), dtype=dtype)
        self.action_space = batch_space(self.single_action_space, self.num_envs)
        self.batches = []

    def step(self, actions):
        self.batches.append((actions.copy(), self.resetting.copy()))
        return super().step(np.zeros(self.num_envs, dtype=np.int64))


@pytest.mark.parametrize("dtype", [np.float32, np.float64])
@pytest.mark.parametrize("mode, expected, steps", [
    (AutoresetMode.NEXT_STEP, [1, 2, 1, 3, 1, 2, 1, 3, 2, 1, 1, 2, 3], 11),
    (AutoresetMode.SAME_STEP, [1, 1, 2, 1, 3, 1, 2, 1, 1, 2, 3], 6),
])
def test_a_vector_env_over_a_box_is_stepped_as_gymnasium_resets_it(mode, expected, steps, dtype):
    # The discrete test's lengths and episodes, over a Box: a learned Gaussian option under PPO. Each round's
    # actions are one (3, 2) array of the action space's dtype inside its bounds; a resetting sub-environment's
    # row (ignored by it) is the box's centre, (0, 2).
    env = KnownBoxLengths([1, 2, 3], mode, dtype)
    options = ooi.OptionSet([ooi.Option("g", policy="learned", ends="always")])
    learner = ooi.Learner(options, env.single_observation_space, env.single_action_space, seed=0,
                          algorithm="ppo", rollout=8, minibatch=4)
    returns = learner.learn(env, episodes=len(expected), progress=False)
    np.testing.assert_array_equal(returns, np.array(expected, dtype=np.float32))
    assert env.steps == steps and learner.episodes == len(expected)
    resets = 0
    for actions, resetting in env.batches:
        assert actions.shape == (3, 2) and actions.dtype == dtype
        assert all(env.single_action_space.contains(a) for a in actions), actions
        for a, r in zip(actions, resetting):
            if r:
                resets += 1
                np.testing.assert_array_equal(a, np.array([0.0, 2.0], dtype=dtype))
    assert resets == (len(expected) - 3 if mode == AutoresetMode.NEXT_STEP else 0)
    # Learning: the Gaussian's draws differ from round to round.
    assert len({a.tobytes() for actions, r in env.batches for a, rr in zip(actions, r) if not rr}) > 10


def pendulum_options() -> ooi.OptionSet:
    return ooi.OptionSet([ooi.Option("swing", policy="learned", ends="learned"),
                          ooi.Option("hold", policy="learned", ends="learned")])


def test_a_sync_vector_env_of_pendulums_learns_and_repeats_itself():
    """Four Pendulum-v1 side by side (issue 33): two learned Gaussian options with learned terminations under
    PPO at γ = 0.9, as the single-env test in test_continuous.py. Measured, the mean return of the first 100 of
    1,000 episodes → of the last 100 (about 10 s): seed 1 −1,128 → −207, seed 2 −1,233 → −242, seed 3
    −1,191 → −240 (margins 921–991); the single env's margins were 853–1,001."""
    make = lambda: SyncVectorEnv([lambda: gym.make("Pendulum-v1") for _ in range(4)])
    env = make()
    learn = lambda n: ooi.Learner(pendulum_options(), env.single_observation_space, env.single_action_space,
                                  seed=1, algorithm="ppo", gamma=0.9).learn(make(), episodes=n, progress=False)
    returns = learn(1000)
    assert returns.shape == (1000,) and returns.dtype == np.float32
    assert returns[-100:].mean() - returns[:100].mean() > 800, (returns[:100].mean(), returns[-100:].mean())
    np.testing.assert_array_equal(returns[:60], learn(60))


def test_bad_vector_arguments_over_a_box_name_the_argument():
    env = SyncVectorEnv([lambda: gym.make("Pendulum-v1") for _ in range(2)])
    obs, actions = env.single_observation_space, env.single_action_space

    def error(f) -> str:
        with pytest.raises(ValueError) as e:
            f()
        return str(e.value)

    # CACLA's argument actor (options=None: one option acting its argument θ, learned by CACLA).
    assert error(lambda: ooi.Learner(None, obs, actions).learn(env, 2, progress=False)) == \
        "env: CACLA's argument actor learns from one environment at a time: train on one env, or learn θ with " \
        "the network (argument_rule=\"policy\")"
    # ... which argument_rule="policy" lifts.
    assert ooi.Learner(None, obs, actions, argument_rule="policy").learn(env, 2, progress=False).shape == (2,)
    assert error(lambda: ooi.Learner(pendulum_options(), obs, actions, algorithm="ppo", envs=3).learn(env, 2, progress=False)) == \
        "envs: the learner was made for 3 environments side by side, the vector env has 2"
    wide = spaces.Box(-1.0, 1.0, (2,), dtype=np.float32)
    assert error(lambda: ooi.Learner(pendulum_options(), obs, wide).learn(env, 2, progress=False)).startswith(
        "env: its single_action_space is Box(-2.0, 2.0, (1,), float32), the learner was made for Box(-1.0, 1.0, "
        "(2,), float32)")
    assert error(lambda: ooi.Learner(pendulum_options(), obs, actions, algorithm="ppo", envs=2).learn(gym.make("Pendulum-v1"), 2,
                                                                                     progress=False)) == \
        "envs: 2 environments side by side need a vector env (gymnasium.vector.SyncVectorEnv or gymnasium.make_vec); " \
        "this is a single env"
    disabled = KnownBoxLengths([1, 2], AutoresetMode.DISABLED)
    with pytest.raises(ValueError, match="^env: autoreset_mode AutoresetMode.DISABLED is not supported"):
        ooi.Learner(pendulum_options(), disabled.single_observation_space, disabled.single_action_space,
                    algorithm="ppo").learn(disabled, 3, progress=False)
