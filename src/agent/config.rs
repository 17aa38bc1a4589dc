//! The learner's hyperparameters: what an experiment file's `[learner]`
//! table, `LearnerConfig` in Rust and `ooi.Learner(...)`'s keywords hold.

pub use crate::nn::{Gate, RecurrentInit};

/// The learner's hyperparameters; what an experiment file's `[learner]`
/// table holds. Defaults are the paper's, but for two of the published
/// code's quirks that its curves need and a user's problem does not
/// (`normalisation = "decision"`, `single_option = "skip"`; the paper's
/// experiment files set `"batch"` and `"train"`).
#[derive(Clone, Copy, Debug, PartialEq, serde::Deserialize, serde::Serialize)]
#[serde(deny_unknown_fields, default)]
pub struct LearnerConfig {
    /// The learning rule: `"reinforce"` (the paper's policy gradient with a
    /// baseline, `reinforce.rs`) or `"ppo"` (`ppo.rs`); see [`Algorithm`].
    pub algorithm: Algorithm,
    /// Hidden units of the policy and value networks (paper: 100).
    pub hidden: usize,
    /// Adam's learning rate, for both networks (paper: 0.001).
    pub learning_rate: f32,
    /// Episodes between two updates (published code: 10).
    pub update_every: usize,
    /// Discount of the returns (published code: 1; see the module docs).
    pub gamma: f32,
    /// Epochs of critic training per update (published code: 10).
    pub critic_epochs: usize,
    /// Minibatch size of critic training (published code: 10).
    pub critic_batch: usize,
    /// How the policy's masked sigmoids are normalised in the loss; see
    /// [`Normalisation`].
    pub normalisation: Normalisation,
    /// The hidden layer of both networks: `"mlp"` (the paper's 100 tanh
    /// units, `hidden`) or `"lstm"` (the paper's "LSTM over options",
    /// `lstm_units` units, its state carried through the episode).
    pub network: Network,
    /// LSTM units (paper: 20).
    pub lstm_units: usize,
    /// How the LSTM is fed; see [`LstmInput`].
    pub lstm_input: LstmInput,
    /// Decisions in the window of `lstm_input = "window"` (published: 30).
    pub lstm_window: usize,
    /// The LSTM's input, forget and output gates: `"sigmoid"` or
    /// `"hard-sigmoid"` (Keras 2's default, which the published code ran
    /// with); see [`Gate`].
    pub lstm_gate: Gate,
    /// How the LSTM's recurrent weights start: `"glorot"` or `"orthogonal"`
    /// (Keras' default); see [`RecurrentInit`].
    pub lstm_recurrent_init: RecurrentInit,
    /// Whether the fixed steps of options are kept in the batch; see
    /// [`FixedSteps`].
    pub fixed_steps: FixedSteps,
    /// A top-level decision whose initiation sets leave one option; see
    /// [`SingleOption`].
    pub single_option: SingleOption,
    /// PPO's settings (`algorithm = "ppo"` only; unset, [`Ppo::default`]'s):
    /// the clipping range ε of the surrogate (0.2).
    pub clip: Option<f32>,
    /// PPO: passes over each rollout (10).
    pub epochs: Option<usize>,
    /// PPO: decisions per minibatch (64); with an LSTM, whole episodes are
    /// grouped until they hold this many.
    pub minibatch: Option<usize>,
    /// PPO: λ of the GAE(λ) advantages (0.95).
    pub gae_lambda: Option<f32>,
    /// PPO: weight of the entropy bonus (0.0).
    pub entropy: Option<f32>,
    /// PPO: the entropy bonus falls linearly from `entropy` to 0 over this
    /// many of the run's episodes, then stays 0 (unset: constant). An early
    /// bonus keeps the top level from settling on the first plateau
    /// (Tiger's "listen forever"); see docs/defaults.md.
    pub entropy_episodes: Option<usize>,
    /// PPO: weight of the value loss (0.5).
    pub value_coef: Option<f32>,
    /// PPO: the gradients of both networks are scaled together to this
    /// L2 norm at most (0.5).
    pub max_grad_norm: Option<f32>,
    /// PPO: decisions per update (2048); the update waits for the episode
    /// that reaches it to end.
    pub rollout: Option<usize>,
    /// PPO: environments stepped side by side in one run (1), each in a
    /// lane of its own seeded from the run's RNG, every lane's episodes
    /// feeding the one learner (see [`crate::agent::Lanes`]); the rollout
    /// counts the decisions of all lanes' ended episodes.
    pub envs: Option<usize>,
    /// How rewards are scaled before learning (both rules); unset, `"none"`.
    /// See [`RewardScaling`].
    pub reward_scaling: Option<RewardScaling>,
    /// Learned Gaussian options over a box of actions: the standard
    /// deviation σ of their Gaussian before learning, in units of the box's
    /// half-width (unset: 0.5). The network's log-σ head learns from there.
    pub gaussian_sigma: Option<f32>,
}

/// How rewards are scaled before the learner sees them.
///
/// A policy gradient's step, a critic's fit and PPO's clipped gradient norm
/// all depend on the unit of the rewards: Tiger's −100 for the wrong door
/// next to −1 for listening makes the critic's error dominate PPO's shared
/// gradient norm and its fit slow. `Returns` divides every reward by the
/// running standard deviation of the discounted returns `R_e` of every
/// decision of every finished episode so far (Welford's algorithm, from the
/// first update on), as Stable-Baselines3's `VecNormalize` and CleanRL's
/// `NormalizeReward` do with their forward return: the learner then sees
/// values of order 1 whatever the task's unit. The episode's return and
/// every record stay in the task's own unit.
#[derive(Clone, Copy, Debug, Default, PartialEq, Eq, serde::Deserialize, serde::Serialize)]
#[serde(rename_all = "kebab-case")]
pub enum RewardScaling {
    /// The rewards as the environment gives them (the paper's).
    #[default]
    None,
    /// Divided by the running standard deviation of the returns.
    Returns,
}

/// The default agent's learner settings, over its options
/// (`experiment::DEFAULT_OPTIONS`): recurrent PPO.
pub const DEFAULT_AGENT_LEARNER: [(&str, &str); 2] = [("algorithm", "ppo"), ("network", "lstm")];

/// The most environments side by side (`envs`).
const MAX_ENVS: usize = 4096;

/// The learning rule over the hierarchy's decisions.
#[derive(Clone, Copy, Debug, Default, PartialEq, Eq, serde::Deserialize, serde::Serialize)]
#[serde(rename_all = "kebab-case")]
pub enum Algorithm {
    /// The paper's: Monte-Carlo returns, a value baseline fitted to them, one
    /// policy-gradient step every `update_every` episodes (default).
    #[default]
    Reinforce,
    /// Proximal policy optimisation (Schulman et al. 2017) over the same
    /// joint network and OOI masks: the clipped surrogate on each sampled
    /// decision's probability, GAE(λ) advantages from the value network,
    /// epochs of shuffled minibatches per rollout.
    Ppo,
}

/// PPO's settings, resolved: [`LearnerConfig`]'s PPO keys or these
/// defaults (those of Stable-Baselines3 and CleanRL, which a PPO user
/// expects).
#[derive(Clone, Copy, Debug, PartialEq)]
pub struct Ppo {
    /// Clipping range ε.
    pub clip: f32,
    /// Passes over each rollout.
    pub epochs: usize,
    /// Decisions per minibatch.
    pub minibatch: usize,
    /// GAE's λ.
    pub gae_lambda: f32,
    /// Entropy bonus weight.
    pub entropy: f32,
    /// Episodes over which the entropy bonus falls to 0 (`None`: constant).
    pub entropy_episodes: Option<usize>,
    /// Value loss weight.
    pub value_coef: f32,
    /// Largest L2 norm of the gradient of both networks.
    pub max_grad_norm: f32,
    /// Decisions per update.
    pub rollout: usize,
    /// Environments side by side.
    pub envs: usize,
}

impl Ppo {
    /// The entropy bonus' weight after `episodes` episodes: `entropy`, or
    /// with `entropy_episodes` its linear fall to 0.
    pub fn entropy_at(&self, episodes: usize) -> f32 {
        match self.entropy_episodes {
            Some(n) => self.entropy * (1.0 - episodes as f32 / n as f32).max(0.0),
            None => self.entropy,
        }
    }
}

impl Default for Ppo {
    fn default() -> Self {
        Ppo {
            clip: 0.2,
            epochs: 10,
            minibatch: 64,
            gae_lambda: 0.95,
            entropy: 0.0,
            entropy_episodes: None,
            value_coef: 0.5,
            max_grad_norm: 0.5,
            rollout: 2048,
            envs: 1,
        }
    }
}

/// A top-level decision of a learned top level at which the initiation
/// sets leave a single option (after ω2 in DuplicatedInput, which may not
/// follow itself; after an option that only itself may follow).
///
/// The published code sampled and recorded it like any other decision: with
/// the batch normalisation its masked sigmoid counts in the batch's sum and
/// its advantage trains the network at that input, which the top level's
/// other decisions in the same observation share (with the per-decision
/// normalisation its gradient is zero).
///
/// The paper's experiment files set `"train"`, which reproduces the
/// published DuplicatedInput curve. The default is `"skip"`: with the batch
/// normalisation, a decision that cannot be otherwise still pushes the
/// shared sum, and on a user's task whose OOIs leave one option (POPGym's
/// RepeatFirst with `say-k` options that only follow themselves) the
/// published pair stayed at the random level where either fix learned it.
#[derive(Clone, Copy, Debug, Default, PartialEq, Eq, serde::Deserialize, serde::Serialize)]
#[serde(rename_all = "kebab-case")]
pub enum SingleOption {
    /// Recorded and trained as every other decision (the published code and
    /// the paper's experiment files).
    Train,
    /// Taken without sampling; it never trains the policy, as a fixed
    /// option's steps (default; it slows the OOIs' learning of
    /// DuplicatedInput down by half against the published curve).
    #[default]
    Skip,
}

/// What becomes of an option's fixed steps (one allowed output: a fixed or
/// closed-loop policy with a fixed termination) in the batch.
///
/// They never train the policy. The published code still fed them to the
/// value network and counted them in the loss's mean (`Keep`, the default:
/// it reproduced the published curves). With closed-loop options of a
/// hundred primitive steps that makes nearly every entry of the batch a
/// fixed step, so `Skip` folds each one into the decision before it: its
/// reward is added to that decision's (discounted per primitive step), and
/// neither the critic nor an LSTM sees it. The LSTM then runs over the
/// agent's decisions only: over options, as the paper's baseline is named.
/// Since it no longer steps through an option (whose input carries the
/// option's one-hot), its top-level input carries the one-hot of the option
/// that just ended instead. A memoryless network's top-level input stays
/// without it, as in the paper.
#[derive(Clone, Copy, Debug, Default, PartialEq, Eq, serde::Deserialize, serde::Serialize)]
#[serde(rename_all = "kebab-case")]
pub enum FixedSteps {
    /// In the batch, as the published code (default).
    #[default]
    Keep,
    /// Folded into the previous decision.
    Skip,
}

/// How an LSTM network sees the episode.
#[derive(Clone, Copy, Debug, Default, PartialEq, Eq, serde::Deserialize, serde::Serialize)]
#[serde(rename_all = "kebab-case")]
pub enum LstmInput {
    /// State carried through the episode, BPTT through the episode (default).
    #[default]
    Recurrent,
    /// The published code's: a stateless LSTM reads the last `lstm_window`
    /// decisions, zero-padded in front, at every decision.
    Window,
}

/// The hidden layer of the policy and value networks.
#[derive(Clone, Copy, Debug, Default, PartialEq, Eq, serde::Deserialize, serde::Serialize)]
#[serde(rename_all = "kebab-case")]
pub enum Network {
    /// One dense tanh layer: the memoryless networks of the paper.
    #[default]
    Mlp,
    /// An LSTM layer stepped at every decision of an episode, its state
    /// carried from the episode's start, trained by backpropagation through
    /// the whole episode (the policy in one pass per update, the value in
    /// `critic_epochs` passes over the episodes in shuffled order, one Adam
    /// step per episode). The published code instead fed a zero-padded
    /// window of the last 30 decisions to a stateless LSTM.
    Lstm,
}

/// The denominator of `y = ŷ / Σ ŷ` in the actor loss.
///
/// While acting both are the paper's per-decision distribution. When
/// learning, the published code computed the sum with `K.sum` over the
/// whole batch tensor, so each decision's probability was divided by the sum
/// over *every* sampled decision of the batch (`Batch`: it is what
/// reproduced the published curves, and the paper's experiment files set
/// it). `Decision` divides by the decision's own sum, as the paper's
/// equation reads (default: the gradient of each decision is then its own).
#[derive(Clone, Copy, Debug, PartialEq, Eq, serde::Deserialize, serde::Serialize)]
#[serde(rename_all = "kebab-case")]
pub enum Normalisation {
    /// Over all sampled decisions of the batch (published code).
    Batch,
    /// Over each decision's outputs (paper).
    Decision,
}

impl Default for LearnerConfig {
    fn default() -> Self {
        LearnerConfig::paper()
    }
}

impl LearnerConfig {
    /// The defaults of an agent whose OOIs are learned (`learned-N`, `oois =
    /// "learned"`, an agent without options), applied to `table`, the
    /// settings a user wrote: unless `algorithm` is written, PPO. The
    /// paper's rule, one Adam step every 10 episodes, learns which option
    /// follows which too slowly (ABAB over 4 one-step options, 3 runs × 4,000
    /// episodes: exact values 5.50–5.57 of 10, the memoryless level, against
    /// PPO's 9.93–9.98; docs/defaults.md). PPO's own defaults apply, entropy
    /// 0 included: a bonus of 0.01 did a little worse on ABAB (9.84–9.94)
    /// and much worse on Tiger. Designed and random OOIs keep the paper's
    /// rule.
    pub fn apply_learned_oois_defaults(table: &mut toml::Table) {
        table.entry("algorithm").or_insert_with(|| toml::Value::String("ppo".into()));
    }

    /// σ of a learned Gaussian option before learning ([`LearnerConfig::gaussian_sigma`]).
    pub fn gaussian_sigma(&self) -> f32 {
        self.gaussian_sigma.unwrap_or(0.5)
    }

    /// The defaults of the default agent (an experiment file's agent without
    /// `options`, Python's `ooi.Learner(None, …)` over discrete actions),
    /// applied to `table`, the settings a user wrote: each of
    /// [`DEFAULT_AGENT_LEARNER`] that is not written. Chosen by the sweep of
    /// docs/defaults.md.
    pub fn apply_default_agent_defaults(table: &mut toml::Table) {
        for (key, value) in DEFAULT_AGENT_LEARNER {
            table.entry(key).or_insert_with(|| toml::Value::String(value.into()));
        }
    }

    /// The paper's learner (section "Learning Algorithm", `reinforce.rs`)
    /// with its published settings, but for two of the published code's
    /// quirks (`normalisation = "decision"`, `single_option = "skip"`; the
    /// paper's experiment files set `"batch"` and `"train"`).
    pub fn paper() -> LearnerConfig {
        LearnerConfig {
            hidden: 100,
            learning_rate: 0.001,
            update_every: 10,
            gamma: 1.0,
            critic_epochs: 10,
            critic_batch: 10,
            normalisation: Normalisation::Decision,
            network: Network::Mlp,
            lstm_units: 20,
            lstm_input: LstmInput::Recurrent,
            lstm_window: 30,
            lstm_gate: Gate::Sigmoid,
            lstm_recurrent_init: RecurrentInit::Glorot,
            fixed_steps: FixedSteps::Keep,
            single_option: SingleOption::Skip,
            algorithm: Algorithm::Reinforce,
            clip: None,
            epochs: None,
            minibatch: None,
            gae_lambda: None,
            entropy: None,
            entropy_episodes: None,
            value_coef: None,
            max_grad_norm: None,
            rollout: None,
            envs: None,
            reward_scaling: None,
            gaussian_sigma: None,
        }
    }
}

/// A [`LearnerConfig`] value out of range; the message starts with the
/// key's name ([`ConfigError::key`]).
#[derive(Clone, Copy, Debug, PartialEq, thiserror::Error)]
#[non_exhaustive]
pub enum ConfigError {
    /// A count outside `1..=max`.
    #[error("{key} must be from 1 to {max}, found {found}")]
    Range {
        /// The key.
        key: &'static str,
        /// Its largest value.
        max: usize,
        /// As given.
        found: usize,
    },
    /// A rate that is not a positive number (`learning_rate`, `clip`).
    #[error("{key} must be a positive number, found {found}")]
    Positive {
        /// The key.
        key: &'static str,
        /// As given.
        found: f32,
    },
    /// A fraction outside [0, 1] (`gamma`, `gae_lambda`).
    #[error("{key} must be in [0, 1], found {found}")]
    Fraction {
        /// The key.
        key: &'static str,
        /// As given.
        found: f32,
    },
    /// A weight that is negative or not a number (`entropy`, `value_coef`).
    #[error("{key} must be a number ≥ 0, found {found}")]
    Negative {
        /// The key.
        key: &'static str,
        /// As given.
        found: f32,
    },
    /// `max_grad_norm` not a positive number.
    #[error("max_grad_norm must be a positive number (inf: no clipping), found {0}")]
    MaxGradNorm(f32),
    /// A minibatch larger than its rollout.
    #[error("minibatch must be at most rollout ({rollout}), found {minibatch}: a minibatch is part of a rollout")]
    MinibatchOverRollout {
        /// `minibatch`.
        minibatch: usize,
        /// `rollout`.
        rollout: usize,
    },
    /// A PPO key under `algorithm = "reinforce"`.
    #[error("{key} is a PPO setting, but the algorithm is \"reinforce\"; set algorithm = \"ppo\" or remove {key}")]
    PpoOnly {
        /// The key.
        key: &'static str,
    },
}

impl ConfigError {
    /// The key whose value is wrong (the first word of the message).
    pub fn key(&self) -> &'static str {
        match self {
            ConfigError::Range { key, .. }
            | ConfigError::Positive { key, .. }
            | ConfigError::Fraction { key, .. }
            | ConfigError::Negative { key, .. }
            | ConfigError::PpoOnly { key } => key,
            ConfigError::MaxGradNorm(_) => "max_grad_norm",
            ConfigError::MinibatchOverRollout { .. } => "minibatch",
        }
    }
}

impl LearnerConfig {
    /// Checks ranges, naming the first field out of range. The upper
    /// bounds keep every buffer the learner allocates from these sizes
    /// within memory (a network's parameters, with the environment's inputs,
    /// are bounded again by the experiment's validation).
    pub fn check(&self) -> Result<(), ConfigError> {
        for (key, v, max) in [
            ("hidden", self.hidden, 10_000),
            ("lstm_units", self.lstm_units, 1_000),
            ("lstm_window", self.lstm_window, 10_000),
            ("update_every", self.update_every, 100_000),
            ("critic_epochs", self.critic_epochs, 10_000),
            ("critic_batch", self.critic_batch, 1_000_000),
        ] {
            if v == 0 || v > max {
                return Err(ConfigError::Range { key, max, found: v });
            }
        }
        if !(self.learning_rate > 0.0 && self.learning_rate.is_finite()) {
            return Err(ConfigError::Positive { key: "learning_rate", found: self.learning_rate });
        }
        if !(0.0..=1.0).contains(&self.gamma) {
            return Err(ConfigError::Fraction { key: "gamma", found: self.gamma });
        }
        if let Some(found) = self.gaussian_sigma {
            if !(found > 0.0 && found.is_finite()) {
                return Err(ConfigError::Positive { key: "gaussian_sigma", found });
            }
        }
        self.check_ppo()
    }

    /// The PPO keys that are set, by name.
    fn ppo_keys(&self) -> impl Iterator<Item = &'static str> {
        [
            ("clip", self.clip.is_some()),
            ("epochs", self.epochs.is_some()),
            ("minibatch", self.minibatch.is_some()),
            ("gae_lambda", self.gae_lambda.is_some()),
            ("entropy", self.entropy.is_some()),
            ("entropy_episodes", self.entropy_episodes.is_some()),
            ("value_coef", self.value_coef.is_some()),
            ("max_grad_norm", self.max_grad_norm.is_some()),
            ("rollout", self.rollout.is_some()),
            ("envs", self.envs.is_some()),
        ]
        .into_iter()
        .filter_map(|(name, set)| set.then_some(name))
    }

    fn check_ppo(&self) -> Result<(), ConfigError> {
        if self.algorithm != Algorithm::Ppo {
            return match self.ppo_keys().next() {
                Some(key) => Err(ConfigError::PpoOnly { key }),
                None => Ok(()),
            };
        }
        let p = self.ppo();
        for (key, v, max) in [
            ("epochs", p.epochs, 10_000),
            ("minibatch", p.minibatch, 1_000_000),
            ("rollout", p.rollout, 10_000_000),
            ("envs", p.envs, MAX_ENVS),
            ("entropy_episodes", p.entropy_episodes.unwrap_or(1), 1_000_000_000),
        ] {
            if v == 0 || v > max {
                return Err(ConfigError::Range { key, max, found: v });
            }
        }
        if p.minibatch > p.rollout {
            return Err(ConfigError::MinibatchOverRollout { minibatch: p.minibatch, rollout: p.rollout });
        }
        if !(p.clip > 0.0 && p.clip.is_finite()) {
            return Err(ConfigError::Positive { key: "clip", found: p.clip });
        }
        if !(0.0..=1.0).contains(&p.gae_lambda) {
            return Err(ConfigError::Fraction { key: "gae_lambda", found: p.gae_lambda });
        }
        for (key, v) in [("entropy", p.entropy), ("value_coef", p.value_coef)] {
            if !(v >= 0.0 && v.is_finite()) {
                return Err(ConfigError::Negative { key, found: v });
            }
        }
        if p.max_grad_norm.is_nan() || p.max_grad_norm <= 0.0 {
            return Err(ConfigError::MaxGradNorm(p.max_grad_norm));
        }
        Ok(())
    }

    /// The learning rule and the settings that differ from the defaults, as
    /// a user's file would write them: `ppo (clip = 0.1, hidden = 20)`, or
    /// `reinforce (the defaults)`.
    pub fn describe(&self) -> String {
        let (mine, defaults) = (self.to_table(), LearnerConfig::default().to_table());
        let changed: Vec<String> = mine
            .iter()
            .filter(|(k, v)| *k != "algorithm" && defaults.get(*k) != Some(*v))
            .map(|(k, v)| format!("{k} = {v}"))
            .collect();
        let algorithm = match self.algorithm {
            Algorithm::Reinforce => "reinforce",
            Algorithm::Ppo => "ppo",
        };
        match changed.is_empty() {
            true => format!("{algorithm} (the defaults)"),
            false => format!("{algorithm} ({})", changed.join(", ")),
        }
    }

    /// The settings as a TOML table, as a file writes them: the unset PPO
    /// keys left out, every f32 as its shortest decimal (0.001, not
    /// 0.0010000000474974513).
    pub fn to_table(&self) -> toml::Table {
        let mut table = toml::Table::try_from(self).expect("the settings serialise");
        for (_, v) in table.iter_mut() {
            if let toml::Value::Float(x) = v {
                *x = (*x as f32).to_string().parse().expect("a float's decimal");
            }
        }
        table
    }

    /// PPO's settings: the keys set, the others [`Ppo::default`]'s.
    pub fn ppo(&self) -> Ppo {
        let d = Ppo::default();
        Ppo {
            clip: self.clip.unwrap_or(d.clip),
            epochs: self.epochs.unwrap_or(d.epochs),
            minibatch: self.minibatch.unwrap_or(d.minibatch),
            gae_lambda: self.gae_lambda.unwrap_or(d.gae_lambda),
            entropy: self.entropy.unwrap_or(d.entropy),
            entropy_episodes: self.entropy_episodes.or(d.entropy_episodes),
            value_coef: self.value_coef.unwrap_or(d.value_coef),
            max_grad_norm: self.max_grad_norm.unwrap_or(d.max_grad_norm),
            rollout: self.rollout.unwrap_or(d.rollout),
            envs: self.envs.unwrap_or(d.envs),
        }
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    /// `ooi run`'s line names what differs from the defaults as a file
    /// writes it.
    #[test]
    fn the_description_names_what_differs_as_written() {
        let c =
            LearnerConfig { learning_rate: 0.0003, algorithm: Algorithm::Ppo, clip: Some(0.1), ..Default::default() };
        assert_eq!(c.describe(), "ppo (clip = 0.1, learning_rate = 0.0003)");
        assert_eq!(LearnerConfig::default().describe(), "reinforce (the defaults)");
        assert_eq!(c.to_table()["clip"], toml::Value::Float(0.1));
    }

    /// `entropy_episodes = 100`: the weight 0.05 falls to 0.025 at 50
    /// episodes and 0 at 100, and stays there; unset, it stays 0.05. The
    /// key is PPO's and counts from 1.
    #[test]
    fn the_entropy_bonus_falls_linearly_over_entropy_episodes() {
        let ppo = |entropy_episodes| LearnerConfig {
            algorithm: Algorithm::Ppo,
            entropy: Some(0.05),
            entropy_episodes,
            ..Default::default()
        };
        let p = ppo(Some(100)).ppo();
        let at: Vec<f32> = [0, 50, 100, 150].iter().map(|&e| p.entropy_at(e)).collect();
        assert_eq!(at, [0.05, 0.025, 0.0, 0.0]);
        assert_eq!(ppo(None).ppo().entropy_at(1_000_000), 0.05);
        assert_eq!(ppo(Some(100)).check(), Ok(()));
        assert_eq!(
            ppo(Some(0)).check(),
            Err(ConfigError::Range { key: "entropy_episodes", max: 1_000_000_000, found: 0 })
        );
        let reinforce = LearnerConfig { entropy_episodes: Some(100), ..Default::default() };
        assert_eq!(reinforce.check(), Err(ConfigError::PpoOnly { key: "entropy_episodes" }));
    }

    /// PPO's settings at their bounds: a count at its largest passes and
    /// one past it is refused, a minibatch as large as the rollout passes,
    /// and a clip of 0 or ∞, an infinite entropy or value weight, and a
    /// max_grad_norm of 0 are refused, each naming its key.
    #[test]
    fn ppo_settings_are_checked_at_their_bounds() {
        let ppo = LearnerConfig { algorithm: Algorithm::Ppo, rollout: Some(10_000_000), ..Default::default() };
        let with = |f: &dyn Fn(&mut LearnerConfig)| {
            let mut c = ppo;
            f(&mut c);
            c.check()
        };
        assert_eq!(with(&|c| c.epochs = Some(10_000)), Ok(()));
        assert_eq!(
            with(&|c| c.epochs = Some(10_001)),
            Err(ConfigError::Range { key: "epochs", max: 10_000, found: 10_001 })
        );
        assert_eq!(with(&|c| c.epochs = Some(0)), Err(ConfigError::Range { key: "epochs", max: 10_000, found: 0 }));
        assert_eq!(
            with(&|c| c.minibatch = Some(10_000_000)),
            Err(ConfigError::Range { key: "minibatch", max: 1_000_000, found: 10_000_000 })
        );
        assert_eq!(with(&|c| (c.minibatch, c.rollout) = (Some(100), Some(100))), Ok(()));
        assert_eq!(
            with(&|c| (c.minibatch, c.rollout) = (Some(101), Some(100))),
            Err(ConfigError::MinibatchOverRollout { minibatch: 101, rollout: 100 })
        );
        for clip in [0.0, f32::INFINITY] {
            assert_eq!(with(&|c| c.clip = Some(clip)), Err(ConfigError::Positive { key: "clip", found: clip }));
        }
        assert_eq!(with(&|c| c.clip = Some(1e-6)), Ok(()));
        assert_eq!(with(&|c| c.entropy = Some(0.0)), Ok(()));
        assert_eq!(
            with(&|c| c.entropy = Some(f32::INFINITY)),
            Err(ConfigError::Negative { key: "entropy", found: f32::INFINITY })
        );
        assert_eq!(
            with(&|c| c.value_coef = Some(f32::INFINITY)),
            Err(ConfigError::Negative { key: "value_coef", found: f32::INFINITY })
        );
        assert_eq!(with(&|c| c.max_grad_norm = Some(0.0)), Err(ConfigError::MaxGradNorm(0.0)));
        assert_eq!(with(&|c| c.entropy_episodes = Some(1_000_000_000)), Ok(()));
    }
}
