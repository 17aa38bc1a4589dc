"""Box action spaces: parametric options with Python policies of (obs, θ), CACLA through ooi.Learner.

Figures measured for the docs (docs/python.md, "Box actions and parametric options").
"""

from __future__ import annotations

import numpy as np
import pytest
import gymnasium as gym
from gymnasium import spaces
from gymnasium.utils.env_checker import check_env

import ooi


def best_dial(x: int, y: int) -> float:
    """θ*(cue, knob) of the crate's Dial (src/envs/dial.rs): 1.0, 1.8, 2.5, 3.3, none at a bound."""
    return 1.0 + 1.5 * x + 0.8 * y


class Dial(gym.Env):
    """The crate's Dial task in Python: a cue x ∈ {0, 1} is shown (observation x), then hidden while a knob
    y ∈ {0, 1} is shown (observation 2 + y). Actions: one real in [0, 4]. Step 0: reward 0 if the action is on
    the cue's side of 2, −1 otherwise; step 1: reward −(a − θ*(x, y))², then the episode ends. The best
    return is 0; without memory of the cue, at best −0.5625."""

    observation_space = spaces.Discrete(4)
    action_space = spaces.Box(0.0, 4.0, (1,), dtype=np.float32)

    def reset(self, *, seed: int | None = None, options: dict | None = None):
        super().reset(seed=seed)
        self.cue, self.knob = (int(v) for v in self.np_random.integers(0, 2, size=2))
        self.phase = 0
        return self.cue, {}

    def step(self, action):
        assert self.action_space.contains(action), action
        a = float(action[0])
        if self.phase == 0:
            self.phase = 1
            right = (a >= 2.0) == (self.cue == 1)
            return 2 + self.knob, 0.0 if right else -1.0, False, False, {}
        return 2 + self.knob, -(a - best_dial(self.cue, self.knob)) ** 2, True, False, {}


def dial_options(oois: bool = True) -> ooi.OptionSet:
    """The crate's Dial options (src/option_sets/dial.rs): `report-k` acts 1 or 3 (no argument), `set-k` acts
    its argument θ ∈ [0, 4]; with OOIs an episode starts with a report and only `set-k` follows `report-k`."""
    def report(a: float):
        return lambda obs, theta: np.array([a], dtype=np.float32)

    def set_to(obs, theta):
        return theta

    box = spaces.Box(0.0, 4.0, (1,), dtype=np.float32)
    options = [ooi.Option("report-0", policy=report(1.0), ends="always"),
               ooi.Option("report-1", policy=report(3.0), ends="always"),
               ooi.Option("set-0", policy=set_to, argument=box, ends="always"),
               ooi.Option("set-1", policy=set_to, argument=box, ends="always")]
    if not oois:
        return ooi.OptionSet(options)
    reports = ["report-0", "report-1"]
    return ooi.OptionSet(options, start=reports,
                         after={"report-0": ["set-0"], "report-1": ["set-1"], "set-0": reports, "set-1": reports})


class Reach(gym.Env):
    """A point on [-1, 1] steered by a velocity in [-1, 1] (×0.2 per step) towards the target 0.5; reward
    −|p − 0.5| per step, 10 steps. Observation [p]."""

    observation_space = spaces.Box(-1.0, 1.0, (1,), dtype=np.float32)

    def __init__(self, action_space: spaces.Box | None = None) -> None:
        self.action_space = action_space or spaces.Box(-1.0, 1.0, (1,), dtype=np.float32)

    def reset(self, *, seed: int | None = None, options: dict | None = None):
        super().reset(seed=seed)
        self.p, self.t = float(self.np_random.uniform(-1, 1)), 0
        return np.array([self.p], dtype=np.float32), {}

    def step(self, action):
        assert self.action_space.contains(action), (action, self.action_space)
        self.p = float(np.clip(self.p + 0.2 * float(np.asarray(action).ravel()[0]), -1, 1))
        self.t += 1
        return np.array([self.p], dtype=np.float32), -abs(self.p - 0.5), False, self.t == 10, {}


# The settings that learn Pendulum-v1 (docs/python.md): γ = 0.9 (at 0.99 the Monte-Carlo critic over 200 steps
# never learned in 2,000 episodes: −1,380 → −1,585, δ > 0 in 35% of steps), exploration σ = 0.3 of the half-width
# (0.6 N·m), the argument actor's Adam at 0.001 (at the default 0.0001: −1,322 → −1,052 in 2,000 episodes).
PENDULUM = dict(gamma=0.9, sigma=0.3, argument_learning_rate=0.001)


def test_pendulum_learns_with_a_gaussian_policy():
    """CACLA over primitive actions (options=None: one option acting its argument, a Gaussian policy) learns
    Gymnasium's Pendulum-v1 in 1,000 episodes (6–8 s). Measured over seeds 1–6 at 1,000 episodes, the mean return
    of the first 100 episodes → of the last 100: −1,331 → −317, −1,393 → −264, −1,306 → −299, −1,319 → −293,
    −1,329 → −325, −1,300 → −306 (margins 994 to 1,129; δ > 0 at 46–49% of the steps). The assertion takes
    800, under the smallest; with the actor frozen (argument_learning_rate=0) the margin is about 0."""
    env = gym.make("Pendulum-v1")
    learner = ooi.Learner(None, env.observation_space, env.action_space, seed=1, **PENDULUM)
    returns = learner.learn(env, 1000, progress=False)
    assert returns.shape == (1000,) and returns.dtype == np.float32
    first, last = returns[:100].mean(), returns[-100:].mean()
    assert last - first > 800, (first, last)
    # The greedy policy acts the actor's mean, inside the box, as Gymnasium's checker wants.
    obs, _ = env.reset(seed=0)
    learner.begin_episode()
    a = learner.act(obs, greedy=True)
    assert a.shape == (1,) and a.dtype == np.float32 and env.action_space.contains(a)
    np.testing.assert_array_equal(a, learner.argument_mean(obs, "gaussian"))


def test_arguments_as_outputs_of_the_top_level_learn_dial():
    """argument_rule="policy": θ is one more output of the learner's network (an argument head per parametric
    option, drawn with the top-level choice), learned by the learner's own rule. On Dial with the designed OOIs the
    greedy top level reports each cue and each setter's mean argument is within 10% of θ*(x, y) (the crate's test
    measures 0.4–1.8% at seed 1)."""
    env = Dial()
    learner = ooi.Learner(dial_options(), env.observation_space, env.action_space, seed=1, hidden=16,
                          learning_rate=0.003, argument_rule="policy")
    returns = learner.learn(env, 30_000, progress=False)
    assert returns[-3000:].mean() > -0.1, returns[-3000:].mean()
    for x in (0, 1):
        learner.begin_episode()
        learner.act(x, greedy=True)
        assert learner.previous_option == f"report-{x}"
        for y in (0, 1):
            theta = float(learner.argument_mean(2 + y, f"set-{x}")[0])
            assert abs(theta - best_dial(x, y)) < 0.1 * best_dial(x, y), (x, y, theta)


def test_pendulum_learns_with_two_learned_gaussian_options():
    """Two learned Gaussian options with learned terminations (their means, log σ and ends outputs of the one
    network, issue 33) learn Pendulum-v1 under PPO in 1,000 episodes (about 10 s). Measured at γ = 0.9, seeds 1–6,
    the mean return of the first 100 episodes → of the last 100: −1,180 → −263, −1,189 → −307, −1,187 → −206,
    −1,116 → −224, −1,196 → −195, −1,200 → −347 (margins 853 to 1,001). Under the paper's rule the same options
    gain 27 (seed 1: Monte-Carlo returns over 200 steps); with network="lstm" (PPO) 83."""
    env = gym.make("Pendulum-v1")
    options = ooi.OptionSet([ooi.Option("swing", policy="learned", ends="learned"),
                             ooi.Option("hold", policy="learned", ends="learned")])
    learner = ooi.Learner(options, env.observation_space, env.action_space, seed=1, algorithm="ppo", gamma=0.9)
    returns = learner.learn(env, 1000, progress=False)
    first, last = returns[:100].mean(), returns[-100:].mean()
    assert last - first > 800, (first, last)
    obs, _ = env.reset(seed=0)
    learner.begin_episode()
    a = learner.act(obs, greedy=True)
    assert a.shape == (1,) and a.dtype == np.float32 and env.action_space.contains(a)
    assert learner.current_option in ("swing", "hold", None)


def test_lstm_over_continuous_actions_remembers_the_cue():
    """network="lstm" over a Box: one learned Gaussian option acting every step (no option can carry the cue) on
    Dial. The LSTM's state holds the cue over the knob's step; the memoryless network cannot do better than
    −0.5625 (the dial's mean over the cues)."""
    env = Dial()
    options = ooi.OptionSet([ooi.Option("g", policy="learned", ends="always")])
    levels = {}
    for network in ("mlp", "lstm"):
        learner = ooi.Learner(options, env.observation_space, env.action_space, seed=1, algorithm="ppo",
                              network=network, learning_rate=0.003)
        levels[network] = learner.learn(env, 6000, progress=False)[-600:].mean()
    assert levels["mlp"] < -0.5 and levels["lstm"] > -0.2, levels


def test_parametric_options_with_oois_learn_the_best_argument():
    """Dial through ooi.Learner, with callable policies of (obs, θ) and the OOIs: the greedy top level reports each
    cue right, and the learned argument of the setter it then starts is within 5% of θ*(x, y) for all four (x, y)
    (the crate's 20-run test, at its settings, for two seeds; measured worst errors in the docs). Before learning
    every mean is 2, the box's centre: off by 100%, 11%, 20% and 39%."""
    for seed in (1, 2):
        env = Dial()
        learner = ooi.Learner(dial_options(), env.observation_space, env.action_space, seed=seed, hidden=16,
                              learning_rate=0.003)
        returns = learner.learn(env, 30_000, progress=False)
        assert returns[-1000:].mean() > -0.1, returns[-1000:].mean()
        for x in (0, 1):
            learner.begin_episode()
            learner.act(x, greedy=True)
            assert learner.previous_option == f"report-{x}"
            for y in (0, 1):
                theta = learner.argument_mean(2 + y, f"set-{x}")
                assert theta.shape == (1,)
                assert abs(theta[0] - best_dial(x, y)) / best_dial(x, y) < 0.05, (seed, x, y, theta)
        stats = learner.cacla_stats
        # Every setter ends once per episode (the reports take no argument).
        assert stats["ended"] == 30_000 and 0 < stats["updates"] < stats["ended"]


def test_the_callables_see_the_observation_and_theta():
    """policy(obs, theta) gets the observation's index for a Discrete space (else its float32 features) and θ as
    a float32 array of the argument's shape, drawn once when the option starts and held while it runs; ends(obs,
    theta) the same. `argument` is the running option's θ."""
    seen = []

    def policy(obs, theta):
        seen.append((obs, theta.copy()))
        return np.array([theta[0, 0]], dtype=np.float32)

    def ends(obs, theta):
        return obs == 3

    box = spaces.Box(np.zeros((1, 2), np.float32), np.ones((1, 2), np.float32))
    options = ooi.OptionSet([ooi.Option("go", policy=policy, argument=box, ends=ends)])
    env = Dial()
    learner = ooi.Learner(options, env.observation_space, env.action_space, seed=3)
    learner.begin_episode()
    learner.act(0)
    theta = learner.argument
    assert theta.shape == (1, 2) and theta.dtype == np.float32 and box.contains(theta)
    learner.act(2)
    assert learner.current_option == "go"
    np.testing.assert_array_equal(learner.argument, theta)
    learner.act(3)
    assert learner.current_option is None and learner.argument is None
    assert [o for o, _ in seen] == [0, 2, 3] and all(isinstance(o, int) for o, _ in seen)
    for _, t in seen:
        np.testing.assert_array_equal(t, theta)
    # Box observations: the float32 features.
    seen.clear()
    learner = ooi.Learner(options, Reach.observation_space, Reach().action_space, seed=3)
    learner.act(np.array([0.25], dtype=np.float32))
    obs, _ = seen[0]
    assert obs.dtype == np.float32 and obs.tolist() == [0.25]


def test_same_seed_same_run():
    def run(seed):
        env = Reach()
        return ooi.Learner(None, env.observation_space, env.action_space, seed=seed, gamma=0.9).learn(env, 30, False)

    np.testing.assert_array_equal(run(4), run(4))
    assert not np.array_equal(run(4), run(5))


def test_save_and_load_keep_the_argument_actor(tmp_path):
    """save/load keeps the top level, the critic and the argument actor (learned means identical), with the
    option set (without callables) and the CACLA settings rebuilt from the file."""
    env = Reach()
    learner = ooi.Learner(None, env.observation_space, env.action_space, seed=4, gamma=0.9, argument_hidden=7,
                          argument_learning_rate=0.01)
    learner.learn(env, 50, progress=False)
    path = tmp_path / "w.json"
    learner.save(path)
    loaded = ooi.Learner.load(path)
    # The file's network sizes are set explicitly on the loaded learner.
    assert loaded.config == {**learner.config, "hidden": 100} and loaded.options.names == ["gaussian"]
    for p in (-0.5, 0.0, 0.75):
        obs = np.array([p], dtype=np.float32)
        np.testing.assert_array_equal(loaded.argument_mean(obs, 0), learner.argument_mean(obs, 0))
        assert loaded.argument_mean(obs, 0)[0] != 0.0  # learned: the mean starts at the box's centre
    # A discrete learner's weights have no argument actor.
    discrete = ooi.Learner(ooi.OptionSet([ooi.Option("a")]), spaces.Discrete(2), spaces.Discrete(2))
    discrete.save(tmp_path / "d.json")
    with pytest.raises(ValueError) as e:
        ooi.Learner.load(tmp_path / "d.json", options=ooi.OptionSet.gaussian(), observation_space=spaces.Discrete(2),
                         action_space=spaces.Box(-1, 1, (1,)))
    assert str(e.value) == ("path: `arguments` is absent in the weights file, but the agent is built with an argument "
                            "actor (its options are parametric)")


def test_an_unbounded_env_trains_in_a_bounded_box_and_float64_actions():
    """An env whose action space is unbounded is trained by a learner given a bounded box inside it; a float64
    action space gets float64 actions within its bounds (the env asserts `action_space.contains`)."""
    unbounded = Reach(spaces.Box(-np.inf, np.inf, (1,), dtype=np.float32))
    learner = ooi.Learner(None, unbounded.observation_space, spaces.Box(-1.0, 1.0, (1,), dtype=np.float32), seed=1)
    assert learner.learn(unbounded, 5, progress=False).shape == (5,)
    wide = spaces.Box(-3.0, 3.0, (1,), dtype=np.float32)
    with pytest.raises(ValueError) as e:
        ooi.Learner(None, unbounded.observation_space, wide, seed=1).learn(Reach(), 1, progress=False)
    assert str(e.value) == ("env: its action_space is Box(-1.0, 1.0, (1,), float32), the learner was made for "
                            "Box(-3.0, 3.0, (1,), float32) (which must be the env's, or a box inside it of the same "
                            "shape and dtype)")
    f64 = Reach(spaces.Box(-0.1, 0.1, (1,), dtype=np.float64))
    learner = ooi.Learner(None, f64.observation_space, f64.action_space, seed=1, sigma=2.0)
    learner.learn(f64, 20, progress=False)
    a = learner.act(np.zeros(1, dtype=np.float32))
    assert a.dtype == np.float64 and f64.action_space.contains(a)


# Dial's box is [0, 4], as the crate's: the checker recommends [-1, 1] and says so.
@pytest.mark.filterwarnings("ignore:.*symmetric and normalized space")
def test_the_test_envs_pass_gymnasiums_checker():
    check_env(Dial(), skip_render_check=True)
    check_env(Reach(), skip_render_check=True)


def error(f) -> str:
    with pytest.raises(ValueError) as e:
        f()
    return str(e.value)


def test_bad_arguments_and_spaces_are_value_errors_naming_the_field():
    box = spaces.Box(0.0, 1.0, (1,), dtype=np.float32)
    # Gymnasium's Box refuses low > high itself; a (low, high) pair reaches the crate's BoundsError.
    assert error(lambda: ooi.Option("set", policy=lambda o, t: t, argument=([0.0, 3.0], [1.0, 1.0]))) == \
        "Option 'set': argument: low[1] = 3 is above high[1] = 1"
    assert error(lambda: ooi.Option("set", policy=lambda o, t: t, argument=(0.0, np.inf))) == \
        "Option 'set': argument: low[0] = 0 and high[0] = inf must be finite"
    assert error(lambda: ooi.Option("set", policy={0: 1}, argument=box)) == \
        "Option 'set': argument: a parametric option's policy is a callable policy(obs, theta) or \"argument\"; " \
        "{0: 1} cannot take θ"
    # A parametric option over Discrete actions.
    parametric = ooi.OptionSet([ooi.Option("set", policy=lambda o, t: 0, argument=box, ends="always")])
    assert error(lambda: ooi.Learner(parametric, spaces.Discrete(2), spaces.Discrete(3))) == \
        "options: option `set`: argument: a parametric option needs a Box action space; the action space is Discrete(3)"
    assert error(lambda: ooi.Learner(ooi.OptionSet.gaussian(), spaces.Discrete(2), spaces.Discrete(3))) == \
        "options: option `gaussian`: policy: \"argument\" acts the option's argument, for a Box action space; the " \
        "action space is Discrete(3)"
    # A table policy, a learned termination over Box actions.
    obs, actions = spaces.Discrete(2), spaces.Box(-1.0, 1.0, (1,), dtype=np.float32)
    assert error(lambda: ooi.Learner(ooi.OptionSet([ooi.Option("a", policy={0: 1})]), obs, actions)) == \
        "options: option `a`: policy: over a Box action space an option's policy is \"learned\" (a Gaussian over " \
        "the box, its mean and log σ learned), a callable policy(obs, theta) or \"argument\" (it acts its " \
        "argument), found {0: 1}"
    assert error(lambda: ooi.Learner(ooi.OptionSet([ooi.Option("a", policy=lambda o, t: t)]), obs, actions)) == \
        "options: option `a`: ends: \"learned\" needs policy=\"learned\" (a learned Gaussian option); a " \
        "controller's option ends \"always\", \"never\" or by a callable ends(obs, theta)"
    # A learned Gaussian option: no argument; "gaussian" over Discrete actions; σ ≤ 0.
    assert error(lambda: ooi.Learner(ooi.OptionSet([ooi.Option("g", policy="gaussian", argument=box)]), obs,
                                     actions)) == \
        "Option 'g': argument: a parametric option's policy is a callable policy(obs, theta) or \"argument\"; " \
        "'gaussian' cannot take θ"
    assert error(lambda: ooi.Learner(ooi.OptionSet([ooi.Option("g", policy="gaussian")]), obs,
                                     spaces.Discrete(3))) == \
        "options: option `g`: policy: \"gaussian\" is a learned Gaussian over a Box action space; the action space " \
        "is Discrete(3) (use \"learned\" for a learned policy over its actions)"
    gaussian = ooi.OptionSet([ooi.Option("g", policy="learned", ends="learned")])
    for sigma in (0, -0.5):
        assert error(lambda: ooi.Learner(gaussian, obs, actions, gaussian_sigma=sigma)) == \
            f"Learner: gaussian_sigma must be a positive number, found {sigma:g}"
    assert error(lambda: ooi.Learner(gaussian, obs, actions, gaussian_sigma=float("nan"))) == \
        "Learner: gaussian_sigma must be a finite number, found nan"
    # Gymnasium's default unbounded Box.
    assert error(lambda: ooi.Learner(None, obs, spaces.Box(-np.inf, np.inf, (1,), dtype=np.float32))) == \
        "action_space: low[0] = -inf and high[0] = inf must be finite; CACLA explores in units of the box, so give " \
        "the Learner a bounded action_space=gymnasium.spaces.Box(low, high, shape) inside the env's (the actions it " \
        "may take)"
    # CACLA's settings, and the learner's it cannot run with.
    assert error(lambda: ooi.Learner(None, obs, actions, sigma=0)) == "sigma: must be a positive number, found 0"
    assert error(lambda: ooi.Learner(None, obs, actions, argument_hidden=0)) == \
        "argument_hidden: must be at least 1, found 0"
    assert error(lambda: ooi.Learner(None, obs, actions, argument_learning_rate=-1)) == \
        "argument_learning_rate: must be a number ≥ 0, found -1"
    assert error(lambda: ooi.Learner(None, obs, actions, argument_rule="sgd")) == \
        "argument_rule: expected \"cacla\", \"gradient\" or \"policy\", found \"sgd\""
    assert ooi.CACLA_CONFIG["argument_rule"] == "cacla"
    ooi.Learner(None, obs, actions, argument_rule="gradient")
    assert error(lambda: ooi.Learner(None, obs, actions, network="lstm")) == \
        "Learner: network: parametric options need network = \"mlp\" (the critic reads V(x, ω) at the option's start)"
    assert error(lambda: ooi.Learner(None, obs, actions, fixed_steps="skip")).startswith("Learner: fixed_steps: ")
    with pytest.raises(TypeError) as e:
        ooi.Learner(ooi.OptionSet([ooi.Option("a")]), obs, spaces.Discrete(2), sigma=0.2)
    assert str(e.value) == "sigma: a CACLA setting, for a Box action space only; the action space is Discrete(2)"
    # CACLA's argument actor follows one env at a time (a vector env over a Box: test_vector_learn.py).
    with pytest.raises(ValueError, match="^env: CACLA's argument actor learns from one environment at a time: .*"
                                         "argument_rule=\"policy\""):
        ooi.Learner(None, Reach.observation_space, actions).learn(gym.vector.SyncVectorEnv([Reach, Reach]), 1)


def test_a_callables_error_is_raised_as_itself():
    """A policy returning the wrong shape is a ValueError naming the option; an exception raised by a callable
    propagates as itself from learn and act (not a Rust panic); the env is not stepped after it."""
    env = Reach()
    obs_space = env.observation_space

    def learner(**kw):
        return ooi.Learner(ooi.OptionSet([ooi.Option("a", **kw)]), obs_space, env.action_space, seed=0)

    assert error(lambda: learner(policy=lambda o, t: np.zeros(2), ends="always").learn(env, 3, progress=False)) == \
        "option `a`: policy returned an action of shape (2,), the action space's shape is (1,)"
    assert error(lambda: learner(policy=lambda o, t: [np.nan], ends="always").learn(env, 3, progress=False)) == \
        "option `a`: policy returned a non-finite action [nan]"
    with pytest.raises(TypeError, match="^option `a`: policy must return an array of floats, found 'x'$"):
        learner(policy=lambda o, t: "x", ends="always").learn(env, 3, progress=False)

    def boom(obs, theta):
        raise KeyError("boom")

    steps = []

    class Counting(Reach):
        def step(self, action):
            steps.append(action)
            return super().step(action)

    with pytest.raises(KeyError, match="boom"):
        learner(policy=boom, ends="always").learn(Counting(), 3, progress=False)
    assert steps == []
    with pytest.raises(KeyError, match="boom"):
        learner(policy=lambda o, t: 0.5, ends=boom).act(np.zeros(1, dtype=np.float32))
    # A float stands for a box of one value; the learner goes on after an error.
    ok = learner(policy=lambda o, t: 0.5, ends="always")
    assert ok.learn(Counting(), 2, progress=False).shape == (2,)
    assert len(steps) == 20 and all(s.tolist() == [0.5] for s in steps)
