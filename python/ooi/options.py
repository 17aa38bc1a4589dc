"""Options ⟨π, β⟩ and their Option-Observation Initiation Sets, written as in experiment files.

An :class:`Option` has a policy and a termination in the vocabulary of the
experiment files' ``[[options]]`` tables, plus Python callables for
closed-loop options; an :class:`OptionSet` adds the OOIs: which options may
start an episode (``start``) and which may follow each option (``after``).
The set is resolved (labels to indices, sizes checked) when a
:class:`ooi.Learner` or :class:`ooi.OptionsEnv` is made over an env.
"""

from __future__ import annotations

import json
import numbers
from collections.abc import Callable, Mapping, Sequence
from typing import Any, Union

from . import _core

__all__ = ["Option", "OptionSet"]

Policy = Union[str, Mapping[Any, Any], Callable[[Any], int], Callable[[Any, Any], Any]]
Ends = Union[str, Sequence[Any], Callable[[Any], bool], Callable[[Any, Any], bool]]


def _label(value: Any, what: str, argument: str) -> str | int | tuple:
    """A label (str), an index (int), or a tuple of values (a MultiDiscrete's or a Tuple's), checked for type."""
    if isinstance(value, (tuple, list)) or type(value).__name__ == "ndarray":
        items = [_label(v, what, argument) for v in value]
        if not items or any(isinstance(v, str) for v in items):
            raise TypeError(f"{argument}: a tuple {what} holds int values, found {value!r}")
        return tuple(items)
    if isinstance(value, bool) or not isinstance(value, (str, int)) and not hasattr(value, "__index__"):
        raise TypeError(f"{argument}: expected an {what} label (str), index (int) or tuple of values, found {value!r}")
    if isinstance(value, str):
        return value
    i = int(value.__index__())
    if i < 0 and what == "action":
        raise ValueError(f"{argument}: {what} index {i} is negative")
    return i


def _argument(argument: Any, at: str) -> tuple[list[float], list[float], list[int]] | None:
    """An option's argument box as ``(low, high, shape)`` (flat lists), checked: a float
    ``gymnasium.spaces.Box``, or a pair ``(low, high)`` of equal shapes (the crate's ``BoundsError``
    messages for ``low > high`` and non-finite bounds)."""
    import numpy as np
    from gymnasium import spaces

    if argument is None:
        return None
    if isinstance(argument, spaces.Box):
        if not np.issubdtype(argument.dtype, np.floating):
            raise TypeError(f"{at}: θ is real: expected a float Box, found {argument!r}")
        low, high = np.asarray(argument.low, dtype=np.float64), np.asarray(argument.high, dtype=np.float64)
    elif isinstance(argument, (tuple, list)) and len(argument) == 2:
        try:
            low, high = np.asarray(argument[0], dtype=np.float64), np.asarray(argument[1], dtype=np.float64)
        except (TypeError, ValueError):
            raise TypeError(f"{at}: expected a gymnasium.spaces.Box or a pair (low, high) of numbers or arrays, "
                            f"found {argument!r}") from None
        if low.shape != high.shape:
            raise ValueError(f"{at}: low has shape {low.shape} and high {high.shape}; give one pair per dimension")
    else:
        raise TypeError(f"{at}: expected a gymnasium.spaces.Box or a pair (low, high), found {argument!r}")
    if low.size == 0:
        raise ValueError(f"{at}: an empty box; an option without argument takes argument=None")
    shape = list(low.shape) if low.ndim else [1]
    lo, hi = low.ravel().tolist(), high.ravel().tolist()
    _core.check_bounds(at, lo, hi)
    return lo, hi, shape


def _jsonable(value: Any) -> Any:
    """Tuples as lists (for JSON)."""
    return [_jsonable(v) for v in value] if isinstance(value, tuple) else value


def _tuples(value: Any) -> Any:
    """Lists back to tuples (from JSON)."""
    return tuple(_tuples(v) for v in value) if isinstance(value, list) else value


class Option:
    """One option: a name, a policy π and a termination β.

    Args:
        name: unique in its set; ``start`` and ``after`` name options by it.
        policy: what the option does in each observation:

            - ``"learned"``: learned over every action (the default);
            - ``{"learned": [actions]}``: learned over these actions only;
            - a table ``{observation: action}``, with ``"*"`` for every other
              observation; observations and actions by index, or by label for
              an env with labels (an ooi env's ``observation_labels``); an
              observation of a ``MultiDiscrete``/``MultiBinary`` space or a
              ``Tuple`` of discretes by the tuple of its values
              (``{(1, 0): 2}``), an action of a ``MultiDiscrete`` space by
              the tuple of its components;
            - a callable ``policy(obs) -> action`` of the observation (its
              index for a ``Discrete`` space, else its float32 feature
              vector, see :mod:`ooi.spaces`): a closed-loop option; it must
              be a pure function of ``obs``.

            Over a ``Box`` action space (see :class:`ooi.Learner`):

            - a callable ``policy(obs, theta) -> action`` of the observation
              (as above) and the option's argument θ (a float32 array of the
              argument's shape, empty without argument), returning an array
              of the action space's shape (a float for a box of one value);
              the learner clips it into the action box;
            - ``"learned"`` (or ``"gaussian"``, which says so and is refused
              over discrete actions): a learned Gaussian over the box, its
              mean and log σ outputs of the learner's network at
              ``(obs, option)`` as a discrete option's actions are (σ starts
              at ``gaussian_sigma``, 0.5 of the half-width); no argument;
            - ``"argument"``: the option acts its argument (θ is the
              action; ``argument`` defaults to the action space), a Gaussian
              policy over the box when CACLA picks θ.
        ends: when the option ends, after acting:

            - ``"learned"`` (the default), ``"always"`` (one step), ``"never"``;
            - a list of observations: it ends after acting in one of them;
            - a callable ``ends(obs) -> bool``; over a ``Box`` action space
              ``ends(obs, theta) -> bool``. Over a ``Box`` action space
              ``"learned"`` is for a learned Gaussian option only (a
              ``ValueError`` beside a callable policy), and lists are for
              ``Discrete`` actions only.
        argument: makes the option parametric: θ is chosen when the option
            starts (by CACLA, :class:`ooi.Learner` over a ``Box`` action
            space) and held while it runs. A float ``gymnasium.spaces.Box``,
            or a pair ``(low, high)`` of numbers or arrays; ``None`` (the
            default): no argument. Its policy must be a callable of
            ``(obs, theta)`` or ``"argument"``.

    A table action out of range, an unknown label, a tuple of the wrong
    length or out of range, a table over observations without index (a
    ``Box``, a ``Dict``) or that misses an observation raises ``ValueError``
    when the set is resolved against an env; so does an ``argument`` over a
    ``Discrete`` action space. An argument with ``low > high`` or a bound that
    is not finite raises ``ValueError`` here, naming the entry (``Option 'set':
    argument: low[0] = 3 is above high[0] = 1``).
    """

    def __init__(self, name: str, policy: Policy = "learned", ends: Ends = "learned", argument: Any = None) -> None:
        if not isinstance(name, str) or not name:
            raise TypeError(f"name: expected a non-empty str, found {name!r}")
        self.name = name
        self.policy = policy
        self.ends = ends
        self.argument = argument
        # Tables keep their keys as given (labels, indices, tuples): tuples
        # become indices when the set is resolved against the spaces.
        self._policy_data, self._policy_fn = self._policy(policy)
        self._ends_data, self._ends_fn = self._ends(ends)
        self._argument = _argument(argument, f"Option {name!r}: argument")
        if self._argument is not None and self._policy_fn is None and self._policy_data != "argument":
            raise ValueError(f"Option {name!r}: argument: a parametric option's policy is a callable "
                             f"policy(obs, theta) or \"argument\"; {policy!r} cannot take θ")

    def _policy(self, policy: Policy) -> tuple[Any, Callable | None]:
        at = f"Option {self.name!r}: policy"
        if callable(policy) and not isinstance(policy, (str, Mapping)):
            return None, policy
        if isinstance(policy, str) and policy in ("learned", "argument", "gaussian"):
            return policy, None
        if isinstance(policy, str):
            raise ValueError(f"{at}: unknown value {policy!r}; use \"learned\", {{\"learned\": [actions]}}, a table, a callable, "
                             "or (Box actions) \"argument\" or \"gaussian\"")
        if isinstance(policy, Mapping):
            if set(policy) == {"learned"}:
                actions = policy["learned"]
                if isinstance(actions, (str, bytes)) or not isinstance(actions, Sequence):
                    raise TypeError(f"{at}: {{\"learned\": …}} takes a list of actions, found {actions!r}")
                return {"learned": [_label(a, "action", at) for a in actions]}, None
            table = {}
            for key, action in policy.items():
                k = key if key == "*" else _label(key, "observation", at)
                table[k] = _label(action, "action", at)
            return table, None
        raise TypeError(f"{at}: expected \"learned\", {{\"learned\": [actions]}}, a dict observation -> action or a callable, found {type(policy).__name__}")

    def _ends(self, ends: Ends) -> tuple[Any, Callable | None]:
        at = f"Option {self.name!r}: ends"
        if callable(ends) and not isinstance(ends, str):
            return None, ends
        if isinstance(ends, str):
            if ends not in ("learned", "always", "never"):
                raise ValueError(f"{at}: unknown value {ends!r}; use \"learned\", \"always\", \"never\", a list of observations or a callable")
            return ends, None
        if isinstance(ends, Sequence) or isinstance(ends, (set, frozenset)):
            return [_label(x, "observation", at) for x in ends], None
        raise TypeError(f"{at}: expected \"learned\", \"always\", \"never\", a list of observations or a callable, found {type(ends).__name__}")

    def _spec(self, observations: Any = None, actions: Any = None) -> tuple:
        """The Rust side's spec: the policy and termination as JSON, tuple keys and actions as indices of the
        spaces (``ooi.spaces.Observations`` / ``Actions``; ``None``: labels and indices only)."""
        def obs(k: Any, at: str) -> Any:
            if observations is not None:
                k = observations.key(k, at)
            elif isinstance(k, tuple):
                raise ValueError(f"{at}: observation {k!r}: a tuple names an observation of a MultiDiscrete or Tuple space")
            if isinstance(k, int) and k < 0:
                raise ValueError(f"{at}: observation index {k} is negative")
            return k

        def act(a: Any, at: str) -> Any:
            if actions is not None:
                return actions.key(a, at)
            if isinstance(a, tuple):
                raise ValueError(f"{at}: action {a!r}: a tuple names an action of a MultiDiscrete space")
            return a

        at = f"options: option `{self.name}`: policy"
        space = actions.space if actions is not None else None
        if self._argument is not None:
            raise ValueError(f"options: option `{self.name}`: argument: a parametric option needs a Box action space; "
                             f"the action space is {space!r}")
        p = self._policy_data
        if p == "argument":
            raise ValueError(f"{at}: \"argument\" acts the option's argument, for a Box action space; the action "
                             f"space is {space!r}")
        if p == "gaussian":
            raise ValueError(f"{at}: \"gaussian\" is a learned Gaussian over a Box action space; the action space is "
                             f"{space!r} (use \"learned\" for a learned policy over its actions)")
        if isinstance(p, dict) and set(p) == {"learned"}:
            p = {"learned": [act(a, at) for a in p["learned"]]}
        elif isinstance(p, dict):
            p = {str(k if k == "*" else obs(k, at)): act(a, at) for k, a in p.items()}
        e = self._ends_data
        if isinstance(e, list):
            e = [obs(x, f"options: option `{self.name}`: ends") for x in e]
        return (self.name, None if self._policy_fn else json.dumps(p), self._policy_fn,
                None if self._ends_fn else json.dumps(e), self._ends_fn)

    def _continuous_spec(self) -> tuple:
        """The Rust side's spec of an option over a ``Box`` action space (``ContinuousOptionsCore.build``)."""
        at = f"options: option `{self.name}`"
        learned = self._policy_fn is None and self._policy_data in ("learned", "gaussian")
        if self._policy_fn is None and self._policy_data not in ("argument", "learned", "gaussian"):
            raise ValueError(f"{at}: policy: over a Box action space an option's policy is \"learned\" (a Gaussian "
                             "over the box, its mean and log σ learned), a callable policy(obs, theta) or \"argument\" "
                             f"(it acts its argument), found {self.policy!r}")
        if learned and self._argument is not None:
            raise ValueError(f"{at}: argument: a learned Gaussian option takes no argument (its action is learned "
                             "whole); give it policy=callable(obs, theta) to act an argument")
        if self._ends_fn is None and self._ends_data not in ("always", "never", "learned"):
            raise ValueError(f"{at}: ends: over a Box action space an option ends \"always\" (after one step), "
                             f"\"never\", \"learned\" (with policy=\"learned\") or by a callable ends(obs, theta), "
                             f"found {self.ends!r}")
        if self._ends_fn is None and self._ends_data == "learned" and not learned:
            raise ValueError(f"{at}: ends: \"learned\" needs policy=\"learned\" (a learned Gaussian option); a "
                             "controller's option ends \"always\", \"never\" or by a callable ends(obs, theta)")
        policy = "learned" if learned else None if self._policy_fn else self._policy_data
        return (self.name, policy, self._policy_fn, self._argument, None if self._ends_fn else self._ends_data,
                self._ends_fn)

    def _describe(self) -> dict | None:
        if self._policy_fn is not None or self._ends_fn is not None:
            return None
        p = self._policy_data
        if isinstance(p, dict) and set(p) != {"learned"}:
            if any(isinstance(k, tuple) for k in p):
                p = {"table": [[_jsonable(k), _jsonable(a)] for k, a in p.items()]}
            else:
                p = {str(k): _jsonable(a) for k, a in p.items()}
        elif isinstance(p, dict):
            p = {"learned": [_jsonable(a) for a in p["learned"]]}
        e = self._ends_data
        d = {"name": self.name, "policy": p, "ends": [_jsonable(x) for x in e] if isinstance(e, list) else e}
        if self._argument is not None:
            low, high, shape = self._argument
            d["argument"] = {"low": low, "high": high, "shape": shape}
        return d

    @staticmethod
    def _from_description(o: dict) -> "Option":
        p = o["policy"]
        if isinstance(p, dict) and set(p) == {"table"}:
            p = {_tuples(k): _tuples(a) for k, a in p["table"]}
        elif isinstance(p, dict) and set(p) == {"learned"}:
            p = {"learned": [_tuples(a) for a in p["learned"]]}
        elif isinstance(p, dict):
            p = {k: _tuples(a) for k, a in p.items()}
        e = o["ends"]
        a = o.get("argument")
        if a is not None:
            import numpy as np

            a = (np.reshape(a["low"], a["shape"]), np.reshape(a["high"], a["shape"]))
        return Option(o["name"], p, [_tuples(x) for x in e] if isinstance(e, list) else e, argument=a)

    def __repr__(self) -> str:
        argument = "" if self.argument is None else f", argument={self.argument!r}"
        return f"Option({self.name!r}, policy={self.policy!r}, ends={self.ends!r}{argument})"


class OptionSet:
    """Options and their OOIs.

    Args:
        options: the :class:`Option` list (names unique).
        start: with ``after``, the options that may start an episode (all, if
            omitted).
        after: ``{option: [options that may start after it ends]}``, every
            option listed; omitted, the set has no OOIs (every option may
            start anywhere).

    Or built in: :meth:`builtin` (the paper's sets, by name, optionally with
    their hand-written expert top level), :meth:`random` (random OOIs), any set
    :meth:`without_oois`, and any set with observation filters
    (:meth:`only_in`, an experiment file's ``[agents.in]``). An unknown option
    name in ``start`` or ``after`` raises ``ValueError`` here.
    """

    def __init__(self, options: Sequence[Option], start: Sequence[str] | None = None,
                 after: Mapping[str, Sequence[str]] | None = None) -> None:
        options = list(options)
        if not options:
            raise ValueError("options: the set is empty")
        for o in options:
            if not isinstance(o, Option):
                raise TypeError(f"options: expected ooi.Option items, found {type(o).__name__}")
        names = [o.name for o in options]
        for i, n in enumerate(names):
            if n in names[:i]:
                raise ValueError(f"options: two options are named {n!r}")
        known = ", ".join(names)
        if after is not None:
            if not isinstance(after, Mapping):
                raise TypeError(f"after: expected a dict option -> [options], found {type(after).__name__}")
            for prev, nexts in after.items():
                if prev not in names:
                    raise ValueError(f"after: unknown option {prev!r}; the options are: {known}")
                if isinstance(nexts, str):
                    raise TypeError(f"after[{prev!r}]: expected a list of option names, found the str {nexts!r}")
                for n in nexts:
                    if n not in names:
                        raise ValueError(f"after[{prev!r}]: unknown option {n!r}; the options are: {known}")
            missing = [n for n in names if n not in after]
            if missing:
                raise ValueError(f"after: option {missing[0]!r} is not listed; with `after`, list the options that may follow every option")
        if start is not None:
            if after is None:
                raise ValueError("start: only goes with `after`")
            if isinstance(start, str):
                raise TypeError(f"start: expected a list of option names, found the str {start!r}")
            for n in start:
                if n not in names:
                    raise ValueError(f"start: unknown option {n!r}; the options are: {known}")
        self.options = options
        self.start = None if start is None else list(start)
        self.after = None if after is None else {k: list(v) for k, v in after.items()}
        self._core: Any = None
        self._builtin: dict | None = None
        self._in: dict[str, list[str]] | None = None
        self._learned_oois = False

    @classmethod
    def _resolved(cls, core: Any, builtin: dict) -> "OptionSet":
        self = cls.__new__(cls)
        self.options, self.start, self.after = [], None, None
        self._core, self._builtin, self._in = core, builtin, None
        self._learned_oois = False
        return self

    @classmethod
    def builtin(cls, name: str, expert: bool = False, **env_params: Any) -> "OptionSet":
        """The paper's option set ``name`` with its designed OOIs.

        ``treemaze-14``, ``treemaze-8``, ``treemaze-4``, ``object-gathering-12``,
        ``duplicated-input-2``, ``khepera-12``, ``khepera-primitive``, and
        ``alternate-2`` of a pomdp (``file=``, ``max_steps=``). ``env_params``
        are the environment's parameters where the set depends on them (the
        TreeMaze's ``corridor`` and ``height``).

        With ``expert=True``, the set comes with the paper's hand-written top
        level (an experiment file's ``top_level = "expert"``), over the options
        it runs on: a :class:`ooi.Learner` of it follows that top level instead
        of learning one, in ``learn`` and ``act``. ``object-gathering-12`` and
        ``khepera-12`` have one; it reads the observation's index (Khepera's
        QR reading), so ``act`` from a Khepera ``Box`` observation cannot
        follow it, while ``learn`` on ``ooi/Khepera-v0`` (in Rust) can. An
        expert set takes neither :meth:`without_oois` nor :meth:`only_in`.
        """
        if not isinstance(expert, bool):
            raise TypeError(f"expert: expected a bool, found {expert!r}")
        core = _core.OptionSetCore.builtin(name, json.dumps(env_params), expert)
        d = {"builtin": name, "params": env_params, "without_oois": False}
        if expert:
            d["expert"] = True
        return cls._resolved(core, d)

    @property
    def expert(self) -> bool:
        """Whether the set comes with a built-in expert top level (``builtin(..., expert=True)``)."""
        return bool(self._core is not None and self._core.expert)

    def only_in(self, observations: Mapping[str, Sequence[Any]]) -> "OptionSet":
        """The same set, where option ``name`` may start only in the observations listed for it.

        As an experiment file's ``[agents.in]``: ``{"G1": ["x3", 5]}`` lets
        ``G1`` start only in the observations labelled ``x3`` and of index 5,
        on top of its OOIs (after which options it may start). Observations are
        labels (a built-in set's environment's, or the ``observation_labels``
        given to the :class:`ooi.Learner` / :class:`ooi.OptionsEnv`) or
        indices. Only for discrete observations. Unknown names and
        observations raise ``ValueError`` (for a set of :class:`Option`, when
        the learner resolves it).
        """
        if not isinstance(observations, Mapping):
            raise TypeError(f"observations: expected a dict option -> [observations], found {type(observations).__name__}")
        if self.expert:
            raise ValueError("only_in: the expert runs on the designed OOIs")
        if self._learned_oois:
            raise ValueError("only_in: learned OOIs let every option start in every observation")
        filters: dict[str, list[str]] = {}
        for name, listed in observations.items():
            if not isinstance(name, str):
                raise TypeError(f"observations: expected option names (str) as keys, found {name!r}")
            if isinstance(listed, str):
                raise TypeError(f"observations[{name!r}]: expected a list of observations, found the str {listed!r}")
            filters[name] = [str(_label(x, "observation", f"observations[{name!r}]")) for x in listed]
        if self._core is not None and self._core.labels_known:
            self._core.only_in(list(filters.items()))  # checked now; applied when resolved
        out = self._copy()
        out._in = {**(self._in or {}), **filters}
        return out

    @classmethod
    def gaussian(cls) -> "OptionSet":
        """For a ``Box`` action space: one option, ``gaussian``, that acts its argument for one step, its
        argument the action box. Under CACLA (:class:`ooi.Learner`) it is a Gaussian policy over the box,
        its mean learned by observation; the learner's default when ``options`` is ``None``."""
        return cls([Option("gaussian", policy="argument", ends="always")])

    @classmethod
    def random(cls, n: int, n_actions: int, seed: int = 0) -> "OptionSet":
        """``n`` learned options over ``n_actions`` actions, each followed by ``n // 2`` drawn from ``seed``."""
        core = _core.OptionSetCore.random(int(n), int(n_actions), int(seed))
        return cls._resolved(core, {"random": [int(n), int(n_actions), int(seed)], "without_oois": False})

    @classmethod
    def learned(cls, n: int) -> "OptionSet":
        """``n`` one-step options (each learns its policy over every action and ends after one step) with
        **learned OOIs**.

        Every option may start anywhere, and the top level's input carries the option that just ended (none
        at the start of an episode), so its policy ``π(ω' | x, ω)`` learns which option follows which in which
        observation, where random OOIs draw it and designed ones are written by hand: a memoryless top level
        over (observation, previous option) is an ``n``-node finite state controller whose nodes are the
        options. (An option that goes on is the top level choosing it again, so one step loses nothing.) An
        experiment file's ``options = "learned-N"``; :meth:`with_learned_oois` (a file's ``oois =
        "learned"``) keeps a set's own options. ``ooi explain --graph`` draws what was learned. ``n`` is a
        whole number from 2 to 1000.

        Raises ``ValueError`` for any other ``n``.
        """
        if isinstance(n, bool) or not isinstance(n, numbers.Integral) or not 2 <= int(n) <= 1000:
            raise ValueError(f"n: learned OOIs need a whole number of options from 2 to 1000, found {n!r}")
        return cls([Option(f"ω{i + 1}", ends="always") for i in range(int(n))]).with_learned_oois()

    def with_learned_oois(self) -> "OptionSet":
        """The same options with learned OOIs (see :meth:`learned`; an experiment file's ``oois = "learned"``).

        Raises ``ValueError`` for an expert set, a set with :meth:`only_in` filters, or fewer than 2 options.
        """
        if self.expert:
            raise ValueError("with_learned_oois: the expert runs on the designed OOIs")
        if self._in:
            raise ValueError("with_learned_oois: learned OOIs let every option start in every observation; "
                             "drop the only_in filters")
        if len(self) < 2:
            raise ValueError(f"with_learned_oois: learned OOIs need at least 2 options to choose between, found "
                             f"{len(self)}")
        out = self._copy()
        out._learned_oois = True
        return out

    @property
    def learned_oois(self) -> bool:
        """Whether the OOIs are learned (:meth:`learned`, :meth:`with_learned_oois`)."""
        return self._learned_oois

    def without_oois(self) -> "OptionSet":
        """The same options, every one allowed to start anywhere, after anything (an experiment file's
        ``oois = "none"``); observation filters of :meth:`only_in` still apply."""
        if self._core is not None:
            out = OptionSet._resolved(self._core.without_oois(), {**self._builtin, "without_oois": True})
        else:
            out = OptionSet(self.options)
        out._in = self._in
        return out

    def _copy(self) -> "OptionSet":
        out = OptionSet.__new__(OptionSet)
        out.__dict__.update(self.__dict__)
        return out

    @property
    def names(self) -> list[str]:
        """The options' names, in order (an option's index is its position)."""
        return self._core.names if self._core is not None else [o.name for o in self.options]

    def __len__(self) -> int:
        return len(self.names)

    def __repr__(self) -> str:
        filters = "" if not self._in else f", only_in={self._in!r}"
        if self._builtin is not None:
            return f"OptionSet({self._builtin}{filters})"
        return f"OptionSet({self.options!r}, start={self.start!r}, after={self.after!r}{filters})"

    def _resolve(self, n_actions: int, n_observations: int | None,
                 observation_labels: Sequence[str] | None = None,
                 action_labels: Sequence[str] | None = None,
                 observations: Any = None, actions: Any = None) -> Any:
        """The Rust set over an env of these sizes (and labels), checked; ``observations`` and ``actions`` (an
        ``ooi.spaces.Observations`` / ``Actions``) turn tuple keys into indices and tell callables' arguments."""
        if self._core is not None:
            core = self._core
            if self._in:
                # A built-in set's own environment's labels, else (a random set) the env's, or indices.
                labels = None if core.labels_known else list(observation_labels) if observation_labels is not None \
                    else [str(i) for i in range(n_observations or 0)]
                core = core.only_in(list(self._in.items()), labels)
        else:
            obs_labels = list(observation_labels) if observation_labels is not None else (
                [str(i) for i in range(n_observations)] if n_observations is not None else [])
            act_labels = list(action_labels) if action_labels is not None else [str(a) for a in range(n_actions)]
            if len(act_labels) != n_actions:
                raise ValueError(f"action_labels: {len(act_labels)} labels for {n_actions} actions")
            if n_observations is not None and len(obs_labels) != n_observations:
                raise ValueError(f"observation_labels: {len(obs_labels)} labels for {n_observations} observations")
            after = None if self.after is None else list(self.after.items())
            one_hot = observations.one_hot if observations is not None else n_observations is not None
            components = actions.components if actions is not None else None
            core = _core.OptionSetCore.build([o._spec(observations, actions) for o in self.options], after,
                                             self.start, obs_labels, act_labels, one_hot, components)
            if self._in:
                core = core.only_in(list(self._in.items()), obs_labels)
        if self._learned_oois:
            core = core.with_learned_oois()
        core.check(n_actions, n_observations)
        return core

    def _resolve_continuous(self, action_space: Any, observations: Any) -> Any:
        """The Rust set (``ContinuousOptionsCore``) over a float ``Box`` action space (bounds checked finite
        by the learner); ``observations`` (an ``ooi.spaces.Observations``) tells callables' arguments."""
        import numpy as np

        if self._core is not None:
            raise ValueError(f"options: {self!r} is over Discrete actions; over a Box action space use ooi.Option with "
                             "policy(obs, theta) callables or \"argument\", or OptionSet.gaussian()")
        if self._in:
            raise ValueError("only_in: observation filters are not implemented over a Box action space")
        if self._learned_oois:
            raise ValueError("options: learned OOIs are for Discrete actions; over a Box action space use designed "
                             "OOIs or none")
        low = np.asarray(action_space.low, dtype=np.float64).ravel().tolist()
        high = np.asarray(action_space.high, dtype=np.float64).ravel().tolist()
        after = None if self.after is None else list(self.after.items())
        return _core.ContinuousOptionsCore.build([o._continuous_spec() for o in self.options], after, self.start, low,
                                                 high, list(action_space.shape), observations.one_hot)

    def _describe(self) -> dict | None:
        """A JSON-able description to rebuild the set from, or None if it holds callables."""
        if self._builtin is not None:
            d = dict(self._builtin)
        else:
            opts = [o._describe() for o in self.options]
            if any(o is None for o in opts):
                return None
            d = {"options": opts, "start": self.start, "after": self.after}
        if self._in:
            d["only_in"] = self._in
        if self._learned_oois:
            d["learned_oois"] = True
        return d

    @classmethod
    def _from_description(cls, d: dict) -> "OptionSet":
        if "builtin" in d:
            s = cls.builtin(d["builtin"], bool(d.get("expert", False)), **d.get("params", {}))
        elif "random" in d:
            s = cls.random(*d["random"])
        else:
            s = cls([Option._from_description(o) for o in d["options"]], start=d["start"], after=d["after"])
        if d.get("without_oois"):
            s = s.without_oois()
        if d.get("learned_oois"):
            s = s.with_learned_oois()
        return s.only_in(d["only_in"]) if d.get("only_in") else s
