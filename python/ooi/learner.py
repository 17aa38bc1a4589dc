"""The learner over options with OOI masks for Python: the paper's policy gradient with a value baseline and Adam
(``algorithm="reinforce"``, the default) or PPO (``algorithm="ppo"``), on the same network and masks."""

from __future__ import annotations

import json
import os
from collections.abc import Sequence
from typing import Any

import gymnasium as gym
import numpy as np
from gymnasium import spaces
from gymnasium.vector import AutoresetMode, VectorEnv

from . import _core
from .options import Option, OptionSet
from .spaces import Actions, Observations, space_from_json, space_to_json

__all__ = ["Learner", "LEARNER_CONFIG", "CACLA_CONFIG", "default_options"]

#: The learner's hyperparameters (``LearnerConfig``) and their defaults, read
#: from the Rust crate (one source): the paper's learner (``algorithm =
#: "reinforce"``) with ``normalisation = "decision"`` and ``single_option =
#: "skip"``, which learn a user's problem (the paper's experiment files set the
#: published ``"batch"`` and ``"train"``), and PPO's settings (``algorithm =
#: "ppo"`` only: ``clip``, ``epochs``, ``minibatch``, ``gae_lambda``,
#: ``entropy``, ``value_coef``, ``max_grad_norm``, ``rollout``, ``envs``).
LEARNER_CONFIG: dict[str, Any] = json.loads(_core.learner_defaults())

#: CACLA's settings for a ``Box`` action space and their defaults, read from
#: the Rust crate (``CaclaConfig``): ``sigma`` (θ's exploration standard
#: deviation as a fraction of its box's half-width, fixed over training),
#: ``argument_learning_rate`` (Adam's rate for the argument actor) and
#: ``argument_hidden`` (its tanh units), ``argument_rule`` (``"cacla"``: a step
#: towards θ when δ > 0; ``"gradient"``: the Gaussian policy's gradient, by δ's
#: size and sign). ``hidden`` and ``learning_rate`` stay the top level's (and
#: the critic's).
CACLA_CONFIG: dict[str, Any] = json.loads(_core.cacla_defaults())


def _config_json(config: dict[str, Any]) -> str:
    """The learner's settings as the JSON the crate reads; a float setting that is NaN or infinite (which JSON
    cannot carry) is a ``ValueError`` naming it, as the crate's own range checks are."""
    for key, value in config.items():
        if isinstance(value, (float, np.floating)) and not np.isfinite(value):
            raise ValueError(f"Learner: {key} must be a finite number, found {value}")
    return json.dumps(config)


def _space_sizes(observation_space: Any, action_space: Any,
                 ignore: Sequence[str] = ()) -> tuple[Observations, Actions]:
    """The featuriser of the observations and the flat actions of spaces the learner can use (see
    :mod:`ooi.spaces`); raises ``TypeError``/``ValueError`` naming the argument and the part."""
    return Observations(observation_space, ignore), Actions(action_space)


def _same_step(env: VectorEnv) -> bool:
    """Whether the vector env auto-resets in the same step (``AutoresetMode.SAME_STEP``), else in the next
    (``NEXT_STEP``, Gymnasium's default); any other mode is a ``ValueError``."""
    found = env.metadata.get("autoreset_mode", AutoresetMode.NEXT_STEP)
    try:
        mode = AutoresetMode(found)
    except ValueError:
        mode = None
    if mode not in (AutoresetMode.NEXT_STEP, AutoresetMode.SAME_STEP):
        name = str(mode) if mode is not None else repr(found)
        raise ValueError(f"env: autoreset_mode {name} is not supported; the learner steps vector envs whose "
                         "autoreset_mode is AutoresetMode.NEXT_STEP (Gymnasium's default) or AutoresetMode.SAME_STEP")
    return mode == AutoresetMode.SAME_STEP


def _builtin_core(env: Any) -> Any:
    """The Rust core of an ooi env under only the wrappers ``gym.make`` adds (which change
    nothing), or None: any other wrapper (a ``TimeLimit``, a reward wrapper) is
    Python the learner must go through."""
    from gymnasium.wrappers import OrderEnforcing, PassiveEnvChecker

    from .envs import OoiEnv

    while isinstance(env, (OrderEnforcing, PassiveEnvChecker)):
        env = env.env
    return env._core if isinstance(env, OoiEnv) else None


def default_options() -> OptionSet:
    """The default agent's options over discrete actions (``ooi::experiment::DEFAULT_OPTIONS``): ``primitive``
    is one option, ``act``, that learns its policy over every action and ends after each step (the flat
    policy; memory comes from the LSTM of ``DEFAULT_AGENT_LEARNER``); ``learned-N`` is
    :meth:`OptionSet.learned`."""
    name = _core.DEFAULT_OPTIONS
    if name.startswith("learned-"):
        return OptionSet.learned(int(name.removeprefix("learned-")))
    return OptionSet([Option("act", policy="learned", ends="always")])


class Learner:
    """The paper's learner over ``options``, for envs of these spaces.

    Args:
        options: an :class:`ooi.OptionSet`, or ``None`` for the default agent: over
            discrete actions, an experiment file's agent without ``options``
            (:func:`default_options`, with the learner settings
            ``_core.DEFAULT_AGENT_LEARNER`` where ``config`` gives none:
            recurrent PPO, chosen by the sweep of docs/defaults.md); over a
            ``Box`` a Gaussian policy (below). One made with
            ``OptionSet.builtin(name, expert=True)`` brings the paper's fixed
            expert top level, which the learner follows instead of learning one.
        observation_space: any Gymnasium space made of ``Discrete``, ``Box``,
            ``MultiDiscrete``, ``MultiBinary``, ``Tuple`` and ``Dict`` (see
            :mod:`ooi.spaces` for the features of each). Tables and OOIs may
            name observations of ``Discrete``, ``MultiDiscrete`` and
            ``MultiBinary`` spaces and of ``Tuple`` s of them (a tuple key,
            ``{(1, 0): 2}``, or the index).
        action_space: ``Discrete(n)``, or ``MultiDiscrete(nvec)`` as the
            ``prod(nvec)`` actions of its components (an action table entry
            is then a tuple of components; :meth:`act` returns the array);
            or a float ``Box`` with finite bounds (continuous actions, below).
        seed: seeds the networks' initialisation, the sampling and (from the
            same generator) the env's first ``reset``: a seed gives one run.
        ignore: parts of the observation to drop, by their ``Dict`` key
            (dotted for nested ones: ``"inner.mission"``), such as MiniGrid's
            ``"mission"`` (``Text``, which cannot be a feature).
        observation_labels, action_labels: names that option tables may use
            (an ooi env's ``env.unwrapped.observation_labels``); by default the
            indices as strings.
        **config: ``LearnerConfig`` fields (see :data:`LEARNER_CONFIG` for the
            names and the defaults), e.g. ``hidden=100``,
            ``learning_rate=0.001``, ``network="lstm"``; ``algorithm="ppo"``
            trains with PPO (its settings ``clip=0.2``, ``epochs=10``,
            ``minibatch=64``, ``gae_lambda=0.95``, ``entropy=0.0``,
            ``value_coef=0.5``, ``max_grad_norm=0.5``, ``rollout=2048`` apply
            to it alone); with ``network="lstm"`` that is recurrent PPO with
            the masks applied. ``envs=N`` (PPO) trains a built-in env as N
            side by side; a vector env brings its own ``num_envs``.

    **Box actions** (continuous): the options are parametric (:class:`ooi.Option`
    with ``argument=`` and a ``policy(obs, theta)`` callable, or
    ``policy="argument"``), with OOIs as for discrete sets; the top level is
    the paper's learner, which chooses the option where none runs, and the
    arguments θ are learned by CACLA (van Hasselt & Wiering 2007; the crate's
    ``ooi::agent::Cacla``): an actor from the observation's features to each
    parametric option's mean θ, θ drawn around it when the option starts
    (``sigma`` of its box's half-width), its mean stepped towards θ when the
    option did better than the critic expected (δ > 0). ``options=None`` (or
    :meth:`OptionSet.gaussian`) is a plain Gaussian policy over the box (one
    option acting its argument for one step). CACLA's settings are
    :data:`CACLA_CONFIG`'s (``sigma=0.1``, ``argument_learning_rate=0.0001``,
    ``argument_hidden=20``, ``argument_rule="cacla"``, or ``"gradient"``: the
    Gaussian policy's gradient, or ``"policy"``: θ is one more output of the
    learner's own network, drawn with the top-level choice and learned by
    its rule; see docs/continuous.md). Options may also be learned Gaussians
    over the box (``Option(policy="learned", ends="learned")``: their mean,
    log σ and termination are outputs of the one network; ``gaussian_sigma``
    is σ before learning, 0.5 of the half-width). ``algorithm="ppo"`` and
    ``network="lstm"`` work over a box, but for a parametric option under
    CACLA's rules (``"cacla"``, ``"gradient"``), whose critic needs
    ``network="mlp"`` and ``fixed_steps="keep"``. The box's bounds must be finite
    (give a bounded ``action_space`` inside the env's to act in part of an
    unbounded one). :meth:`learn` takes a single Gymnasium env (not a vector
    env); :meth:`act` returns an array of the action space's shape and dtype.

    Raises ``TypeError`` for a space the learner cannot use, ``ValueError`` for
    an option set that does not fit the spaces or a bad config value.
    """

    def __init__(self, options: OptionSet | None, observation_space: Any, action_space: Any, seed: int = 0,
                 observation_labels: list[str] | None = None, action_labels: list[str] | None = None,
                 ignore: Sequence[str] = (), **config: Any) -> None:
        continuous = isinstance(action_space, spaces.Box)
        if options is None and not continuous:
            # The default agent, as an experiment file's agent without options: its options, and its learner
            # settings where the caller gives none.
            options = default_options()
            config = {**_core.DEFAULT_AGENT_LEARNER, **config}
        elif options is None:
            options = OptionSet.gaussian()
        if not isinstance(options, OptionSet):
            raise TypeError(f"options: expected an ooi.OptionSet or None, found {type(options).__name__}")
        known = {**LEARNER_CONFIG, **CACLA_CONFIG} if continuous else LEARNER_CONFIG
        unknown = sorted(set(config) - set(known))
        if unknown:
            if unknown[0] in CACLA_CONFIG:
                raise TypeError(f"{unknown[0]}: a CACLA setting, for a Box action space only; the action space is "
                                f"{action_space!r}")
            raise TypeError(f"{unknown[0]}: not a learner setting; the settings are: {', '.join(known)}")
        if not isinstance(seed, (int, np.integer)) or seed < 0:
            raise ValueError(f"seed: expected a non-negative int, found {seed!r}")
        self._continuous = continuous
        if continuous:
            self._init_continuous(options, observation_space, action_space, int(seed), observation_labels, ignore,
                                  dict(config))
            return
        observations, actions = _space_sizes(observation_space, action_space, ignore)
        n_actions, n_obs = actions.n, observations.n_observations
        self.options = options
        self.observation_space = observation_space
        self.action_space = action_space
        self.ignore = list(observations.ignore)
        self.seed = int(seed)
        self.config = dict(config)
        self._labels = (observation_labels, action_labels)
        self._sets = options._resolve(n_actions, n_obs, observation_labels, action_labels, observations, actions)
        self._core = _core.LearnerCore(self._sets, n_actions, n_obs, observations.n_features, _config_json(self.config),
                                       self.seed, observations.json, actions.components)
        self._n_obs = n_obs

    def _init_continuous(self, options: OptionSet, observation_space: Any, action_space: spaces.Box, seed: int,
                         observation_labels: list[str] | None, ignore: Sequence[str], config: dict) -> None:
        """:meth:`__init__` over a ``Box`` action space: CACLA (``ContinuousLearnerCore``)."""
        if not np.issubdtype(action_space.dtype, np.floating):
            raise TypeError(f"action_space: a Box of {action_space.dtype} actions; the learner takes a float Box "
                            "(continuous actions), or Discrete/MultiDiscrete ones")
        low = np.asarray(action_space.low, dtype=np.float64).ravel().tolist()
        high = np.asarray(action_space.high, dtype=np.float64).ravel().tolist()
        _core.check_bounds("action_space", low, high)
        observations = Observations(observation_space, ignore)
        self.options = options
        self.observation_space = observation_space
        self.action_space = action_space
        self.ignore = list(observations.ignore)
        self.seed = seed
        self.config = config
        self._labels = (observation_labels, None)
        self._sets = options._resolve_continuous(action_space, observations)
        # Each option's argument shape, to give θ back as it was declared.
        self._argument_shapes = [
            None if o._argument is None and o._policy_data != "argument" else
            tuple(o._argument[2]) if o._argument is not None else action_space.shape
            for o in options.options]
        cacla = {**CACLA_CONFIG, **{k: config[k] for k in CACLA_CONFIG if k in config}}
        top = {k: v for k, v in config.items() if k not in CACLA_CONFIG}
        self._core = _core.ContinuousLearnerCore(self._sets, observations.n_observations, observations.n_features,
                                                 _config_json(top), seed, float(cacla["sigma"]),
                                                 float(cacla["argument_learning_rate"]),
                                                 int(cacla["argument_hidden"]), observations.json,
                                                 cacla["argument_rule"])
        self._n_obs = observations.n_observations

    @property
    def episodes(self) -> int:
        """Episodes trained so far."""
        return self._core.episodes

    def learn(self, env: gym.Env | VectorEnv, episodes: int, progress: bool = True) -> np.ndarray:
        """Trains for ``episodes`` episodes on ``env``; returns each episode's return (float32 array).

        A built-in ooi env (``gymnasium.make("ooi/…")``) is trained on a fresh
        Rust environment of its kind, without calling Python per step (and with
        the GIL released, unless an option calls Python); with ``envs=N``
        (PPO), on N of them side by side. Any other env, and a built-in one
        under wrappers of its own (a ``TimeLimit``, reward shaping), is stepped
        from Rust through its ``reset``/``step``; an exception it raises
        propagates unchanged. ``progress`` draws a bar on stderr.

        A ``gymnasium.vector.VectorEnv`` (its ``single_observation_space`` and
        ``single_action_space`` those of the learner) is stepped side by side:
        each sub-environment runs in a lane of its own (the running option, an
        LSTM's state, the episode so far), and every sub-environment's episodes
        feed this learner, in the order they end (sub-environments in index
        order within a step); the returns are theirs, in that order. Its first
        ``reset`` is seeded from the learner's generator. Gymnasium's
        auto-reset modes ``NEXT_STEP`` (the default: the step after an
        episode's end resets that sub-environment, its action ignored) and
        ``SAME_STEP`` are handled, from ``env.metadata["autoreset_mode"]``. The
        built-in vector env (``gymnasium.make_vec("ooi/…",
        vectorization_mode="vector_entry_point")``) is trained on ``num_envs``
        fresh Rust environments of its kind, as a built-in env is.

        Over a ``Box`` action space: a Gymnasium env stepped from Rust with
        actions of its action space's shape and dtype, inside its bounds; its
        action space must be the learner's or contain it (a bounded box inside
        an unbounded one). A vector env is stepped side by side as above (the
        actions a ``(num_envs, *shape)`` array), for an agent whose arguments
        the network learns: learned Gaussian options, options without
        arguments, or ``argument_rule="policy"``; CACLA's argument actor
        (``argument_rule`` ``"cacla"`` or ``"gradient"`` over parametric
        options) follows one env at a time, and a vector env is then a
        ``ValueError``.
        """
        if not isinstance(episodes, (int, np.integer)) or episodes < 1:
            raise ValueError(f"episodes: expected a positive int, found {episodes!r}")
        if self._continuous:
            return self._learn_continuous(env, int(episodes), bool(progress))
        if isinstance(env, VectorEnv):
            return self._learn_vector(env, int(episodes), bool(progress))
        for name, mine, theirs in (("observation_space", self.observation_space, env.observation_space),
                                   ("action_space", self.action_space, env.action_space)):
            if mine != theirs:
                raise ValueError(f"env: its {name} is {theirs}, the learner was made for {mine}")
        lanes = int(self.config.get("envs", 1))
        core = _builtin_core(env)
        if core is not None:
            return self._core.learn_builtin(core, int(episodes), bool(progress), lanes)
        if lanes > 1:
            raise ValueError(f"envs: {lanes} environments side by side need a vector env (gymnasium.vector.SyncVectorEnv "
                             "or gymnasium.make_vec) or a built-in ooi env; this is a single Python env")
        return self._core.learn_python(env, int(episodes), bool(progress))

    def _learn_continuous(self, env: gym.Env | VectorEnv, episodes: int, progress: bool) -> np.ndarray:
        """:meth:`learn` over a ``Box`` action space, the env (or each of a vector env's) stepped from Rust."""
        vector = isinstance(env, VectorEnv)
        single = "single_" if vector else ""
        observation_space = env.single_observation_space if vector else env.observation_space
        if observation_space != self.observation_space:
            raise ValueError(f"env: its {single}observation_space is {observation_space}, the learner was made for "
                             f"{self.observation_space}")
        mine, theirs = self.action_space, env.single_action_space if vector else env.action_space
        inside = (isinstance(theirs, spaces.Box) and theirs.shape == mine.shape and theirs.dtype == mine.dtype
                  and bool(np.all(theirs.low <= mine.low)) and bool(np.all(mine.high <= theirs.high)))
        if not inside:
            raise ValueError(f"env: its {single}action_space is {theirs}, the learner was made for {mine} (which "
                             "must be the env's, or a box inside it of the same shape and dtype)")
        cast = None if mine.dtype == np.float32 else (mine.dtype, mine.low, mine.high)
        if not vector:
            lanes = int(self.config.get("envs", 1))
            if lanes > 1:
                raise ValueError(f"envs: {lanes} environments side by side need a vector env "
                                 "(gymnasium.vector.SyncVectorEnv or gymnasium.make_vec); this is a single env")
            return self._core.learn_python(env, episodes, progress, list(mine.shape), cast)
        # CACLA's argument actor follows one env at a time: the core refuses a vector env for it (ValueError).
        return self._core.learn_vector(env, self._vector_size(env), episodes, progress, _same_step(env),
                                       list(mine.shape), cast)

    def _vector_size(self, env: VectorEnv) -> int:
        """The vector env's ``num_envs``, checked against the ``envs`` setting."""
        n = int(env.num_envs)
        if n < 1:
            raise ValueError(f"env: a vector env of {n} environments")
        envs = self.config.get("envs")
        if envs is not None and int(envs) != n:
            raise ValueError(f"envs: the learner was made for {envs} environments side by side, the vector env has {n}")
        return n

    def _learn_vector(self, env: VectorEnv, episodes: int, progress: bool) -> np.ndarray:
        """:meth:`learn` over a vector env, one lane per sub-environment."""
        from .vector import OoiVectorEnv

        for name, mine, theirs in (("observation_space", self.observation_space, env.single_observation_space),
                                   ("action_space", self.action_space, env.single_action_space)):
            if mine != theirs:
                raise ValueError(f"env: its single_{name} is {theirs}, the learner was made for {mine}")
        n = self._vector_size(env)
        if type(env) is OoiVectorEnv:
            return self._core.learn_builtin(_core.EnvCore(env.kind, json.dumps(env.params)), episodes, progress, n)
        return self._core.learn_vector(env, n, episodes, progress, _same_step(env))

    def act(self, obs: Any, greedy: bool = False) -> Any:
        """The primitive action for observation ``obs``, for evaluation (nothing is learned): an int, or for
        a ``MultiDiscrete`` action space the array of its components.

        The learner keeps the hierarchy's state between calls: where no option
        runs, the top level picks one among those the OOIs allow, then the
        option picks the action and whether it ends after it. An LSTM learner
        also carries its state from decision to decision, as in training. Call
        :meth:`begin_episode` after each ``reset``. ``greedy`` takes the most
        probable output instead of sampling. :attr:`current_option` is the
        option behind the action.

        Over a ``Box`` action space: an array of its shape and dtype, within
        its bounds; a parametric option's argument is drawn around the
        learned mean when it starts (the mean itself with ``greedy``) and
        held while it runs (:attr:`argument`).
        """
        if self._continuous:
            a = np.asarray(self._core.act(obs, bool(greedy)), dtype=self.action_space.dtype)
            return np.clip(a.reshape(self.action_space.shape), self.action_space.low, self.action_space.high)
        return self._core.act(obs, bool(greedy))

    def _option_index(self, option: str | int) -> int:
        names = self.options.names
        if isinstance(option, str):
            if option not in names:
                raise ValueError(f"option: no option is named {option!r}; the options are: {', '.join(names)}")
            return names.index(option)
        if not isinstance(option, (int, np.integer)) or not 0 <= option < len(names):
            raise ValueError(f"option: expected an option name or an index below {len(names)}, found {option!r}")
        return int(option)

    def _need_box(self, what: str) -> None:
        if not self._continuous:
            raise ValueError(f"{what}: only for a Box action space (parametric options); the action space is "
                             f"{self.action_space!r}")

    @property
    def argument(self) -> np.ndarray | None:
        """Box actions: the running option's argument θ (of its argument's shape), ``None`` if no option runs
        or it takes none."""
        self._need_box("argument")
        i = self._core.current_option
        shape = None if i is None else self._argument_shapes[i]
        return None if shape is None else np.asarray(self._core.argument).reshape(shape)

    def argument_mean(self, obs: Any, option: str | int) -> np.ndarray:
        """Box actions: the learned mean argument μ(obs) of ``option`` (a name or an index), clipped to its box:
        the θ a greedy :meth:`act` starts it with in ``obs``."""
        self._need_box("argument_mean")
        i = self._option_index(option)
        if self._argument_shapes[i] is None:
            raise ValueError(f"option: {self.options.names[i]!r} takes no argument")
        return np.asarray(self._core.mean(obs, i)).reshape(self._argument_shapes[i])

    @property
    def cacla_stats(self) -> dict[str, int]:
        """Box actions: ``{"ended": …, "updates": …}``, parametric options that ended in training and, of them,
        those whose TD error δ was positive (the actor stepped towards their θ)."""
        self._need_box("cacla_stats")
        ended, updates = self._core.stats
        return {"ended": ended, "updates": updates}

    def begin_episode(self) -> None:
        """Forgets the running and previous option and an LSTM's state (call it after ``env.reset()``)."""
        self._core.begin_episode()

    @property
    def current_option(self) -> str | None:
        """The name of the option running, if any."""
        i = self._core.current_option
        return None if i is None else self.options.names[i]

    @property
    def previous_option(self) -> str | None:
        """The name of the option that ended last in this episode, if any."""
        i = self._core.previous_option
        return None if i is None else self.options.names[i]

    def save(self, path: str | os.PathLike) -> None:
        """Writes the networks in the crate's weights format (``ooi-weights-1``, as ``ooi run`` writes).

        A ``"python"`` entry beside the crate's fields (which the crate ignores)
        records the option set, spaces, seed and config, so that :meth:`load`
        can rebuild the learner, unless an option holds a callable (then pass
        ``options=`` to :meth:`load`). Over a ``Box`` action space the
        argument actor is an ``"arguments"`` entry beside them (``inputs``, ``hidden``, ``outputs``, ``actor``), as ``ooi run`` writes it.
        """
        weights = json.loads(self._core.weights_json())
        weights["python"] = {
            "options": self.options._describe(),
            "observation_space": space_to_json(self.observation_space),
            "action_space": space_to_json(self.action_space),
            "ignore": self.ignore,
            "seed": self.seed,
            "config": self.config,
            "observation_labels": self._labels[0],
            "action_labels": self._labels[1],
        }
        with open(path, "w") as f:
            json.dump(weights, f)

    @classmethod
    def load(cls, path: str | os.PathLike, options: OptionSet | None = None, observation_space: Any = None,
             action_space: Any = None, **config: Any) -> "Learner":
        """A learner with the weights of ``path``: one :meth:`save` wrote, or one of ``ooi run``'s
        ``runs/…weights.json`` (then give ``options`` and the spaces)."""
        with open(path) as f:
            weights = json.load(f)
        extra = weights.pop("python", None) or {}
        if options is None:
            d = extra.get("options")
            if d is None:
                raise ValueError("options: the weights file does not describe its option set (it holds callables, or "
                                 "was written by `ooi run`); pass options=")
            options = OptionSet._from_description(d)
        observation_space = observation_space or space_from_json(extra.get("observation_space"), "observation_space")
        action_space = action_space or space_from_json(extra.get("action_space"), "action_space")
        if "ignore" not in config and extra.get("ignore"):
            config["ignore"] = extra["ignore"]
        cfg = {**extra.get("config", {}), **config}
        if weights.get("network", "mlp") != "mlp" and "network" not in cfg:
            cfg["network"] = weights["network"]
        if "hidden" not in cfg and cfg.get("network", "mlp") == "mlp" and "hidden" in weights:
            cfg["hidden"] = weights["hidden"]
        if "argument_hidden" not in cfg and isinstance(weights.get("arguments"), dict):
            cfg["argument_hidden"] = weights["arguments"]["hidden"]
        learner = cls(options, observation_space, action_space, seed=extra.get("seed", 0),
                      observation_labels=extra.get("observation_labels"), action_labels=extra.get("action_labels"), **cfg)
        learner._core.load_weights_json(json.dumps(weights))
        return learner


