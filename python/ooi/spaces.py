"""Gymnasium spaces as the learner sees them: the observation's features and index, and the action as one index.

Observations (the featuriser is the crate's ``ooi::space``, built once from
the space and run in Rust every step):

============================  ===============================================  =====================
space                         features                                         index (tables, OOIs)
============================  ===============================================  =====================
``Discrete(n, start)``        one-hot of ``x - start``                         ``x - start``
``Box`` of floats             the values, flattened (C order)                  none
``Box`` of integers / bools   ``(x - low) / (high - low)``, in [0, 1]          none
``MultiDiscrete(nvec, start)``  one-hot per component (of ``x_i - start_i``)   mixed radix
``MultiBinary(n)``            the bits                                         mixed radix (base 2)
``Tuple``                     its parts', in order                             mixed radix, if all
                                                                               its parts are indexed
``Dict``                      its parts', in ``space.spaces`` order            none
``Text``, ``Graph``,          refused (``TypeError`` naming the part) unless
``Sequence``, others          dropped with ``ignore=``
============================  ===============================================  =====================

Gymnasium's ``spaces.Dict`` sorts its keys unless it is given an
``OrderedDict``: the features follow ``space.spaces``, whichever order that is.
The mixed-radix index of discrete values ``(v_1, …, v_k)`` (each less its
start) among ``(n_1, …, n_k)`` is ``((v_1·n_2 + v_2)·n_3 + …)·n_k + v_k``: the
first component is the most significant; only spaces of at most 65,536
observations have an index (tables hold an entry per observation). A table names such an observation by
the tuple of its values, ``{(1, 0): 2}``, or by its index.

Actions: ``Discrete(n)``, or ``MultiDiscrete(nvec)`` as the product of its
components: one flat action among ``prod(nvec)`` (the same mixed radix),
decoded into the component vector for ``env.step``, so that an option's
actions stay one categorical choice and the OOIs and masks are unchanged; at
most :data:`MAX_ACTIONS` of them.
"""

from __future__ import annotations

import json
from collections.abc import Sequence
from typing import Any

import numpy as np
from gymnasium import spaces

from . import _core

__all__ = ["MAX_ACTIONS"]

#: Most flat actions a ``MultiDiscrete`` action space may have: the network
#: has two outputs per action, computed at every step.
MAX_ACTIONS = 4096


def _path(parent: str, name: Any) -> str:
    return f"{parent}.{name}" if parent else str(name)


def _where(path: str) -> str:
    return f"part {path!r}" if path else "the space"


def _describe(space: Any, path: str, ignore: set[str], used: set[str]) -> dict | None:
    """The JSON description of ``space`` for ``ooi._core.SpaceCore`` (None: ignored)."""
    if path in ignore:
        used.add(path)
        return None
    if isinstance(space, spaces.Discrete):
        return {"discrete": int(space.n), "start": int(space.start)}
    if isinstance(space, spaces.Box):
        size = int(np.prod(space.shape))
        if np.issubdtype(space.dtype, np.floating):
            return {"box": size}
        low = np.asarray(space.low, dtype=np.float64).ravel()
        high = np.asarray(space.high, dtype=np.float64).ravel()
        return {"box": size, "low": low.tolist(), "high": high.tolist()}
    if isinstance(space, spaces.MultiDiscrete):
        nvec = np.asarray(space.nvec).ravel()
        start = np.asarray(getattr(space, "start", np.zeros_like(space.nvec))).ravel()
        return {"multi_discrete": [int(n) for n in nvec], "start": [int(s) for s in start]}
    if isinstance(space, spaces.MultiBinary):
        return {"multi_binary": int(np.prod(space.shape))}
    if isinstance(space, spaces.Tuple):
        parts = []
        for i, s in enumerate(space.spaces):
            if _path(path, i) in ignore:
                raise ValueError(f"ignore: {_path(path, i)!r} is an element of a Tuple; only a Dict's entries can be "
                                 "dropped")
            parts.append(_describe(s, _path(path, i), ignore, used))
        return {"tuple": parts}
    if isinstance(space, spaces.Dict):
        entries = []
        for k, s in space.spaces.items():
            d = _describe(s, _path(path, k), ignore, used)
            if d is not None:
                entries.append([str(k), d])
        return {"dict": entries}
    hint = f"; drop it with ignore=[{path!r}]" if path else ""
    raise TypeError(f"observation_space: {_where(path)} is {space!r}, which cannot be a feature (the learner takes "
                    f"Discrete, Box, MultiDiscrete, MultiBinary, Tuple and Dict){hint}")


class Observations:
    """How observations of ``space`` become features and indices (built once).

    ``plain`` is ``"discrete"`` (``Discrete`` from 0) or ``"box"`` (a float
    ``Box``), which the learner reads without the general featuriser, or
    ``None``; ``core`` is the ``SpaceCore`` of any other space.
    """

    def __init__(self, space: Any, ignore: Sequence[str] = ()) -> None:
        if isinstance(ignore, str) or not isinstance(ignore, Sequence):
            raise TypeError(f"ignore: expected a list of parts (Dict keys, dotted for nested ones), found {ignore!r}")
        ignore = [str(p) for p in ignore]
        self.space = space
        self.ignore = ignore
        self.one_hot = isinstance(space, spaces.Discrete)
        self.core: Any = None
        self.plain: str | None = None
        if not ignore and isinstance(space, spaces.Discrete) and int(space.start) == 0:
            self.plain = "discrete"
            self.n_observations: int | None = int(space.n)
            self.n_features = int(space.n)
            self.components: list[tuple[int, int]] | None = [(0, int(space.n))]
            self.json: str | None = None
            return
        if not ignore and isinstance(space, spaces.Box) and np.issubdtype(space.dtype, np.floating):
            self.plain = "box"
            self.n_observations, self.n_features, self.components, self.json = None, int(np.prod(space.shape)), None, None
            return
        used: set[str] = set()
        description = _describe(space, "", set(ignore), used)
        unknown = [p for p in ignore if p not in used]
        if unknown:
            raise ValueError(f"ignore: no part {unknown[0]!r} in the observation space {space!r} (parts are named by "
                             "their Dict keys, dotted for nested ones: 'outer.inner')")
        self.json = json.dumps(description)
        self.core = _core.SpaceCore(self.json)
        self.n_observations = self.core.n_observations
        self.n_features = self.core.n_features
        self.components = self.core.components

    def observe(self, obs: Any) -> tuple[np.ndarray, int | None]:
        """``(features, index)`` of ``obs``, as the learner reads it."""
        if self.plain == "discrete":
            x = int(obs)
            f = np.zeros(self.n_features, dtype=np.float32)
            f[x] = 1.0
            return f, x
        if self.plain == "box":
            return np.asarray(obs, dtype=np.float32).ravel(), None
        return self.core.observe(obs)

    def key(self, key: Any, at: str) -> int | str:
        """An option table's observation ``key`` (a label, an index or a tuple of values) as the Rust side takes it."""
        if self.n_observations is None:
            raise ValueError(f"{at}: observation {key!r}: the observation space {self.space!r} has no index (Discrete, "
                             "MultiDiscrete, MultiBinary and Tuples of them, of at most 65,536 observations, have one), so a "
                             "table cannot name its "
                             "observations; use \"learned\" or a callable")
        if not isinstance(key, tuple):
            return key
        if self.one_hot:
            raise ValueError(f"{at}: observation {key!r}: a Discrete observation is named by an int (or a label)")
        values = _flatten(key)
        comps = self.components or []
        if len(values) != len(comps):
            raise ValueError(f"{at}: observation {key!r} has {len(values)} values, the observation space "
                             f"{self.space!r} has {len(comps)} component{'s' if len(comps) != 1 else ''}")
        digits = []
        for i, (v, (start, n)) in enumerate(zip(values, comps)):
            if not start <= v < start + n:
                raise ValueError(f"{at}: observation {key!r}: component {i} is {v}, outside {start}..={start + n - 1}")
            digits.append(v - start)
        return int(self.core.index_of(digits))


def _flatten(key: Any) -> list[int]:
    out: list[int] = []
    for v in key:
        if isinstance(v, (tuple, list)):
            out.extend(_flatten(v))
        else:
            out.append(int(v))
    return out


class Actions:
    """A ``Discrete(n)`` or ``MultiDiscrete`` action space as ``n`` flat actions."""

    def __init__(self, space: Any) -> None:
        self.space = space
        self.components: list[tuple[int, int]] | None = None
        if isinstance(space, spaces.Discrete):
            if int(space.start) != 0:
                raise ValueError(f"action_space: a Discrete space must start at 0, found start={space.start}")
            self.n = int(space.n)
            return
        if isinstance(space, spaces.MultiDiscrete):
            if np.ndim(space.nvec) != 1:
                raise ValueError(f"action_space: a MultiDiscrete of shape {space.shape}; the learner takes a flat nvec")
            start = np.asarray(getattr(space, "start", np.zeros_like(space.nvec)))
            self.components = [(int(s), int(n)) for s, n in zip(start, space.nvec)]
            n = int(np.prod([int(k) for k in space.nvec], dtype=object))
            if n > MAX_ACTIONS:
                raise ValueError(f"action_space: {space!r} has {n} actions (the product of its components), more than "
                                 f"the {MAX_ACTIONS} the learner takes as one choice")
            self.n = n
            return
        raise TypeError(f"action_space: the learner needs a Discrete or MultiDiscrete action space (or a float Box, "
                        f"for parametric options), found {space!r}")

    def key(self, action: Any, at: str) -> int | str:
        """An option table's ``action`` (a label, a flat index, or a MultiDiscrete's tuple) as the Rust side takes it."""
        if not isinstance(action, tuple):
            return action
        if self.components is None:
            raise ValueError(f"{at}: action {action!r} is a tuple; a Discrete action is an int or a label")
        values = _flatten(action)
        if len(values) != len(self.components):
            raise ValueError(f"{at}: action {action!r} has {len(values)} values, the action space {self.space!r} has "
                             f"{len(self.components)} components")
        flat = 0
        for i, (v, (start, n)) in enumerate(zip(values, self.components)):
            if not start <= v < start + n:
                raise ValueError(f"{at}: action {action!r}: component {i} is {v}, outside {start}..={start + n - 1}")
            flat = flat * n + (v - start)
        return flat

    def to_env(self, a: int) -> Any:
        """Flat action ``a`` as ``env.step`` takes it."""
        return a if self.components is None else _core.action_of(self.components, a)


def space_to_json(space: Any) -> dict:
    """A JSON-able description of ``space`` that :func:`space_from_json` rebuilds (for ``Learner.save``)."""
    if isinstance(space, spaces.Discrete):
        d: dict = {"discrete": int(space.n)}
        if int(space.start) != 0:
            d["start"] = int(space.start)
        return d
    if isinstance(space, spaces.Box):
        # JSON has no infinity (the crate's reader refuses it): unbounded is null.
        def bounds(a: Any) -> list:
            return [float(v) if np.isfinite(v) else None for v in np.asarray(a, dtype=np.float64).ravel()]

        d = {"box": list(space.shape), "low": bounds(space.low), "high": bounds(space.high)}
        if space.dtype != np.float32:
            d["dtype"] = str(space.dtype)
        return d
    if isinstance(space, spaces.MultiDiscrete):
        return {"multi_discrete": np.asarray(space.nvec).tolist(),
                "start": np.asarray(getattr(space, "start", np.zeros_like(space.nvec))).tolist()}
    if isinstance(space, spaces.MultiBinary):
        return {"multi_binary": list(space.shape)}
    if isinstance(space, spaces.Tuple):
        return {"tuple": [space_to_json(s) for s in space.spaces]}
    if isinstance(space, spaces.Dict):
        return {"dict": [[k, space_to_json(s)] for k, s in space.spaces.items()]}
    if isinstance(space, spaces.Text):
        return {"text": [int(space.min_length), int(space.max_length)], "charset": "".join(sorted(space.character_set))}
    return {"unknown": repr(space)}


def space_from_json(d: dict | None, argument: str) -> Any:
    """The space :func:`space_to_json` described."""
    if d is None or "unknown" in d:
        raise ValueError(f"{argument}: the weights file does not record it; pass {argument}=")
    if "discrete" in d:
        return spaces.Discrete(d["discrete"], start=d.get("start", 0))
    if "box" in d:
        shape = tuple(d["box"])
        dtype = np.dtype(d.get("dtype", "float32"))

        def bounds(values: list, inf: float) -> np.ndarray:
            return np.array([inf if v is None else v for v in values], dtype=np.float64).reshape(shape).astype(dtype)

        return spaces.Box(bounds(d["low"], -np.inf), bounds(d["high"], np.inf), dtype=dtype)
    if "multi_discrete" in d:
        return spaces.MultiDiscrete(np.array(d["multi_discrete"]), start=np.array(d["start"]))
    if "multi_binary" in d:
        n = d["multi_binary"]
        return spaces.MultiBinary(n[0] if len(n) == 1 else n)
    if "tuple" in d:
        return spaces.Tuple([space_from_json(s, argument) for s in d["tuple"]])
    if "dict" in d:
        from collections import OrderedDict

        return spaces.Dict(OrderedDict((k, space_from_json(s, argument)) for k, s in d["dict"]))
    if "text" in d:
        lo, hi = d["text"]
        return spaces.Text(min_length=lo, max_length=hi, charset=d["charset"])
    raise ValueError(f"{argument}: unknown space description {d!r}")
