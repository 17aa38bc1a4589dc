"""ooi: options with Option-Observation Initiation Sets (Steckelmacher et al., AAAI 2018) for Gymnasium.

Built on the Rust crate ``ooi``:

- the paper's environments as Gymnasium envs, registered on import:
  ``gymnasium.make("ooi/TreeMaze-v0")``, ``ooi/ObjectGathering-v0``,
  ``ooi/DuplicatedInput-v0``, ``ooi/Khepera-v0``, ``ooi/Pomdp-v0`` (``file=``),
  and batched with ``gymnasium.make_vec(..., vectorization_mode="vector_entry_point")``;
- :class:`Option` and :class:`OptionSet`: options and their OOIs, written as
  in experiment files, or built in (:meth:`OptionSet.builtin`);
- :class:`Learner`: the paper's learner over any Gymnasium env with
  ``Discrete`` or ``MultiDiscrete`` actions and observations of
  ``Discrete``, ``Box``, ``MultiDiscrete``, ``MultiBinary``, ``Tuple`` and
  ``Dict`` spaces (:mod:`ooi.spaces`; built-in envs train in Rust alone);
  over ``Box`` actions, parametric options (``Option(..., argument=Box)``)
  whose arguments CACLA learns, or a Gaussian policy (``options=None``);
- :class:`OptionsEnv`: OOIs as action masks for other learners;
- :class:`History`: an env seen through its last K steps (memory without recurrence);
- :func:`run`: the paper's experiments, as ``ooi run``.

Example::

    import gymnasium as gym, ooi
    env = gym.make("ooi/TreeMaze-v0")
    learner = ooi.Learner(ooi.OptionSet.builtin("treemaze-14"), env.observation_space, env.action_space, seed=5)
    returns = learner.learn(env, episodes=3000)
"""

from . import _core
from .envs import OoiEnv, register_envs
from .experiment import run
from .learner import CACLA_CONFIG, LEARNER_CONFIG, Learner, default_options
from .options import Option, OptionSet
from .vector import OoiVectorEnv
from .wrappers import History, OptionsEnv

__version__ = _core.__version__
__all__ = ["Option", "OptionSet", "Learner", "default_options", "OptionsEnv", "History", "run", "OoiEnv", "OoiVectorEnv", "LEARNER_CONFIG",
           "CACLA_CONFIG", "register_envs"]

register_envs()
