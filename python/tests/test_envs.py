"""The built-in environments as Gymnasium envs: the checker, seeds against Rust, the vector env."""

import json

import gymnasium as gym
import numpy as np
import pytest
from gymnasium.utils.env_checker import check_env

import ooi
from ooi import _core

IDS = list(ooi.envs.ENV_IDS)


@pytest.mark.parametrize("env_id", IDS)
def test_check_env(env_id):
    env = gym.make(env_id)
    check_env(env.unwrapped, skip_render_check=True)
    assert isinstance(env.action_space, gym.spaces.Discrete)


def test_spaces():
    assert gym.make("ooi/TreeMaze-v0").observation_space == gym.spaces.Discrete(40)
    assert gym.make("ooi/TreeMaze-v0", corridor=2, height=2).observation_space == gym.spaces.Discrete(12)
    k = gym.make("ooi/Khepera-v0").observation_space
    assert isinstance(k, gym.spaces.Box) and k.shape == (19,) and k.dtype == np.float32
    assert gym.make("ooi/Pomdp-v0", file="abab", max_steps=10).observation_space.n >= 1


def play(env, seed, n):
    rng = np.random.default_rng(seed)
    actions = [int(a) for a in rng.integers(0, env.action_space.n, size=n)]
    obs, _ = env.reset(seed=seed)
    trace = [np.array(obs, copy=True)]
    used = []
    for a in actions:
        obs, r, term, trunc, _ = env.step(a)
        used.append(a)
        trace.append((np.array(obs, copy=True), r, term, trunc))
        if term or trunc:
            break
    return trace, used


@pytest.mark.parametrize("env_id,params", [("ooi/TreeMaze-v0", {}), ("ooi/ObjectGathering-v0", {}),
                                            ("ooi/DuplicatedInput-v0", {}), ("ooi/Khepera-v0", {"max_steps": 300}),
                                            ("ooi/Pomdp-v0", {"file": "tiger", "max_steps": 30})])
def test_same_seed_same_episode_as_rust(env_id, params):
    env = gym.make(env_id, **params).unwrapped
    for seed in (0, 1, 12345):
        trace, actions = play(env, seed, 400)
        features, indices, steps = _core.reference_episode(env.kind, json.dumps(env.params), seed, actions)
        assert len(steps) == len(trace) - 1
        discrete = isinstance(env.observation_space, gym.spaces.Discrete)
        first = trace[0]
        assert (int(first) == indices[0]) if discrete else np.array_equal(first, np.array(features[0], np.float32))
        for (obs, r, term, trunc), f, x, (rr, tt, uu) in zip(trace[1:], features[1:], indices[1:], steps):
            if discrete:
                assert int(obs) == x
            else:
                assert np.array_equal(obs, np.array(f, np.float32))
            assert (r, term, trunc) == (pytest.approx(rr), tt, uu)
        # And the same seed twice in Python.
        again, _ = play(env, seed, 400)
        assert all(np.array_equal(a[0] if isinstance(a, tuple) else a, b[0] if isinstance(b, tuple) else b)
                   for a, b in zip(trace, again))


def test_fresh_observation_arrays_and_khepera_in_space():
    env = gym.make("ooi/Khepera-v0")
    o1, _ = env.reset(seed=3)
    o2, *_ = env.step(0)
    assert o1 is not o2 and not np.shares_memory(o1, o2)
    for _ in range(200):
        o, _, term, trunc, _ = env.step(env.action_space.sample())
        assert o in env.observation_space
        if term or trunc:
            env.reset()


def test_unknown_parameter_and_bad_action():
    with pytest.raises(ValueError, match="coridor"):
        gym.make("ooi/TreeMaze-v0", coridor=3)
    env = gym.make("ooi/TreeMaze-v0").unwrapped
    env.reset(seed=0)
    with pytest.raises(ValueError, match="action"):
        env.step(7)


@pytest.mark.parametrize("env_id", IDS)
def test_vector_env_matches_single_envs(env_id):
    n, steps = 4, 300
    params = {"max_steps": 50} if env_id == "ooi/Khepera-v0" else {}
    vec = gym.make_vec(env_id, num_envs=n, vectorization_mode="vector_entry_point", **params)
    assert isinstance(vec, ooi.OoiVectorEnv)
    sync = gym.vector.SyncVectorEnv([lambda: gym.make(env_id, **params) for _ in range(n)])
    assert vec.single_observation_space == sync.single_observation_space
    o1, _ = vec.reset(seed=7)
    o2, _ = sync.reset(seed=7)
    np.testing.assert_array_equal(o1, o2)
    rng = np.random.default_rng(0)
    ends = 0
    for _ in range(steps):
        a = rng.integers(0, vec.single_action_space.n, size=n)
        r1 = vec.step(a)
        r2 = sync.step(a)
        for x, y in zip(r1[:4], r2[:4]):
            np.testing.assert_allclose(x, y, rtol=1e-6)
        ends += int(np.sum(r1[2] | r1[3]))
    assert ends > 0, "some episode ended (auto-reset was exercised)"
    assert r1[0] in vec.observation_space


@pytest.mark.parametrize("env_id", ["ooi/TreeMaze-v0", "ooi/Khepera-v0"])
def test_vector_env_arrays_fresh_or_own(env_id):
    n = 3
    fresh = gym.make_vec(env_id, num_envs=n, vectorization_mode="vector_entry_point")
    o0, info = fresh.reset(seed=1)
    assert info == {}
    a = np.zeros(n, dtype=np.int64)
    r1 = fresh.step(a)
    r2 = fresh.step(a)
    for x, y in zip((o0,) + r1[1:4], r2[:4]):
        assert x is not y and not np.shares_memory(x, y), "every step gives fresh arrays"
    assert r1[4] == {} and r1[4] is not r2[4]
    assert r1[1].dtype == np.float64 and r1[2].dtype == np.bool_ and r1[3].dtype == np.bool_
    assert r1[0].shape == ((n,) if env_id == "ooi/TreeMaze-v0" else (n, 19))

    own = gym.make_vec(env_id, num_envs=n, vectorization_mode="vector_entry_point", copy=False)
    p0, _ = own.reset(seed=1)
    np.testing.assert_array_equal(p0, o0)
    q1, q2 = own.step(a), own.step(a)
    for x, y in zip(q1[:4], q2[:4]):
        assert x is y, "copy=False gives the core's own buffers"
    for x, y in zip(r2[:4], q2[:4]):
        np.testing.assert_array_equal(x, y)


def test_vector_env_actions():
    n = 4
    vecs = [gym.make_vec("ooi/TreeMaze-v0", num_envs=n, vectorization_mode="vector_entry_point") for _ in range(4)]
    for v in vecs:
        v.reset(seed=3)
    rng = np.random.default_rng(1)
    for _ in range(100):
        a = rng.integers(0, 3, size=n)
        out = [vecs[0].step(a), vecs[1].step(a.astype(np.int32)), vecs[2].step(a.tolist()), vecs[3].step(np.repeat(a, 2)[::2])]
        for o in out[1:]:
            for x, y in zip(out[0][:4], o[:4]):
                np.testing.assert_array_equal(x, y)
    v = vecs[0]
    with pytest.raises(ValueError, match="actions: 3 is out of range"):
        v.step(np.array([0, 1, 2, 3]))
    with pytest.raises(ValueError, match="actions: -1 is out of range"):
        v.step([0, -1, 0, 0])
    with pytest.raises(ValueError, match="actions: 3 actions for 4 environments"):
        v.step(np.zeros(3, dtype=np.int64))
    with pytest.raises(ValueError, match="actions"):
        v.step(np.zeros((2, 2), dtype=np.int64))
    v.step(np.zeros(n, dtype=np.int64))  # a refused step changed nothing


def test_vector_env_autoreset_next_step():
    """The step after an episode ends resets that environment: action ignored, reward 0."""
    vec = gym.make_vec("ooi/TreeMaze-v0", num_envs=2, vectorization_mode="vector_entry_point", max_steps=3)
    vec.reset(seed=0)
    for t in range(3):
        _, r, term, trunc, _ = vec.step(np.array([0, 1]))
        assert list(trunc) == [t == 2, t == 2]
    obs, r, term, trunc, _ = vec.step(np.array([2, 2]))
    assert list(r) == [0.0, 0.0] and not term.any() and not trunc.any()
    first, _ = gym.make_vec("ooi/TreeMaze-v0", num_envs=2, vectorization_mode="vector_entry_point").reset(seed=0)
    assert obs.shape == first.shape
