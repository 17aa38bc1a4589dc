//! Options ⟨π, I, β⟩ with Option-Observation Initiation Sets.
//!
//! An option ([`OptionDef`]) has a memoryless policy over primitive actions
//! ([`OptionPolicy`]: fixed, or learned among allowed actions) and a
//! termination ([`Termination`]: fixed or learned). Its initiation set
//! ([`InitiationSet`]) is a subset of Ω × (O ∪ {∅}), as in the paper:
//! `O_t = { ω ∈ O : (x_t, ω_{t−1}) ∈ I_ω }` with `ω_0 = ∅` at the start of an
//! episode. An [`OptionSet`] turns (observation, previous option, current
//! option) into the paper's mask over the network's `2(|O| + |A|)` outputs.
//!
//! **Output layout.** Output `k` of the network means: option or action
//! `k mod (|O|+|A|)` (options first, then actions, as in the paper's example
//! masks), and then *continue* the current option if `k < |O|+|A|`, *end* it
//! otherwise. So an option always runs at least one step, and its termination
//! is decided together with its action ("do this, then end").
//!
//! The top level only picks options, and never ends. Inside an option only
//! primitive actions are allowed (a two-level hierarchy, as in all of the
//! paper's experiments). A fixed policy or a fixed termination narrows the
//! option's mask to one column or one half; where a single output is left
//! the decision is fixed and needs no network.
//!
//! **Closed-loop options.** A [`Controller`] is a hand-written memoryless
//! policy over the observation's *features* (not its index), such as "turn
//! until the red blob is centred, then drive to it"; it may also give the
//! option's termination ("end when the QR code is readable"). This is how the
//! robot's options of the paper are written ([`crate::option_sets::khepera`]).
//!
//! **Parametric options** over continuous actions, which take an argument θ
//! when they start, are in [`parametric`].

pub mod parametric;

use crate::env::Observation;
use crate::Rng;
use rand::seq::SliceRandom;
use std::sync::Arc;

/// A hand-written closed-loop option: a memoryless map from the observed
/// features to a primitive action, and a termination condition.
///
/// Implementations must be pure functions of `features`, so that runs stay
/// reproducible and the option stays memoryless, as the paper requires.
pub trait Controller: Send + Sync + std::fmt::Debug {
    /// The primitive action to take on seeing `features`.
    fn act(&self, features: &[f32]) -> usize;
    /// Whether the option ends after acting on `features`.
    fn ends(&self, features: &[f32]) -> bool;
}

/// A shared [`Controller`]; two are equal when they are the same object.
#[derive(Clone, Debug)]
pub struct ControllerRef(pub Arc<dyn Controller>);

impl PartialEq for ControllerRef {
    fn eq(&self, other: &Self) -> bool {
        Arc::ptr_eq(&self.0, &other.0)
    }
}

/// How an option picks its primitive actions.
#[derive(Clone, Debug, PartialEq)]
pub enum OptionPolicy {
    /// Learned by the network, among the actions marked `true`.
    Learned {
        /// `allowed[a]`: the option may take action `a`.
        allowed: Vec<bool>,
    },
    /// Hand-written: `table[observation index]` is the action taken there.
    Fixed(Vec<usize>),
    /// Hand-written over the features: [`Controller::act`].
    Controller(ControllerRef),
}

/// When an option ends. The end is decided with the action: "take this
/// action, then end".
#[derive(Clone, Debug, PartialEq)]
pub enum Termination {
    /// Learned by the network (the "end" half of its outputs).
    Learned,
    /// Runs until the episode ends.
    Never,
    /// Ends after every step: a one-step option.
    Always,
    /// Ends after acting in the observations marked `true`.
    Table(Vec<bool>),
    /// Ends after acting where [`Controller::ends`] says so.
    Controller(ControllerRef),
}

/// One option: a name (for files, errors and plots), a policy and a
/// termination. Its initiation set lives in the [`OptionSet`], since it names
/// other options.
#[derive(Clone, Debug, PartialEq)]
pub struct OptionDef {
    /// Name, unique in its set.
    pub name: String,
    /// π_ω.
    pub policy: OptionPolicy,
    /// β_ω.
    pub termination: Termination,
}

impl OptionDef {
    /// An option that learns its policy over every one of `n_actions`
    /// actions and its termination.
    pub fn learned(name: &str, n_actions: usize) -> OptionDef {
        OptionDef {
            name: name.into(),
            policy: OptionPolicy::Learned { allowed: vec![true; n_actions] },
            termination: Termination::Learned,
        }
    }
}

/// I_ω ⊆ Ω × (O ∪ {∅}), stored as a product: the previous options (or ∅)
/// after which ω may start, and the observations in which it may start.
#[derive(Clone, Debug, PartialEq)]
pub struct InitiationSet {
    /// (x, ∅) ∈ I_ω: ω may be the first option of an episode.
    pub at_start: bool,
    /// `after[j]`: ω may start right after option `j` ended.
    pub after: Vec<bool>,
    /// `observations[x]`: ω may start in observation `x`; `None` for all.
    pub observations: Option<Vec<bool>>,
}

impl InitiationSet {
    /// The set Ω × (O ∪ {∅}) of an option without OOIs.
    pub fn everywhere(n_options: usize) -> InitiationSet {
        InitiationSet { at_start: true, after: vec![true; n_options], observations: None }
    }

    /// May start at the beginning of an episode and after the listed options.
    pub fn after(n_options: usize, previous: &[usize]) -> InitiationSet {
        let mut after = vec![false; n_options];
        for &j in previous {
            after[j] = true;
        }
        InitiationSet { at_start: true, after, observations: None }
    }

    /// (x, ω_{t−1}) ∈ I_ω, with `previous == None` for ∅. An observation
    /// without an index is in every observation filter.
    pub fn contains(&self, observation: Option<usize>, previous: Option<usize>) -> bool {
        let by_previous = match previous {
            None => self.at_start,
            Some(j) => self.after[j],
        };
        let by_observation = match (&self.observations, observation) {
            (Some(obs), Some(x)) => obs.get(x).copied().unwrap_or(false),
            _ => true,
        };
        by_previous && by_observation
    }

    /// The initiation sets of OOIs written by the options' `names`, as an
    /// experiment file's `start` and `[agents.after]` and Python's
    /// `OptionSet(after=, start=)` give them: option j may start after
    /// option p ends iff `after` lists j under p, and may begin an episode
    /// iff `start` lists it (every option when `start` is `None`). Every
    /// option must be a key of `after`; no observation filter. Checked in
    /// this order: `after` entry by entry (its key, then the names under
    /// it), the options `after` misses, then `start`; the caller words the
    /// error for its own fields.
    pub fn named<'a>(
        names: &[&str],
        after: impl IntoIterator<Item = (&'a str, &'a [String])>,
        start: Option<&[String]>,
    ) -> Result<Vec<InitiationSet>, NamedOoiError> {
        let n = names.len();
        let find = |name: &str| names.iter().position(|o| *o == name);
        let mut initiation: Vec<InitiationSet> = (0..n)
            .map(|_| InitiationSet { at_start: start.is_none(), after: vec![false; n], observations: None })
            .collect();
        let mut listed = vec![false; n];
        for (previous, nexts) in after {
            let p = find(previous).ok_or_else(|| NamedOoiError::UnknownPrevious(previous.into()))?;
            listed[p] = true;
            for next in nexts {
                let j = find(next)
                    .ok_or_else(|| NamedOoiError::UnknownNext { previous: previous.into(), name: next.clone() })?;
                initiation[j].after[p] = true;
            }
        }
        if let Some(missing) = (0..n).find(|&j| !listed[j]) {
            return Err(NamedOoiError::NotListed(names[missing].into()));
        }
        for s in start.unwrap_or(&[]) {
            let j = find(s).ok_or_else(|| NamedOoiError::UnknownStart(s.clone()))?;
            initiation[j].at_start = true;
        }
        Ok(initiation)
    }
}

/// A wrong name in OOIs written by name ([`InitiationSet::named`]).
#[derive(Clone, Debug, PartialEq, Eq, thiserror::Error)]
pub enum NamedOoiError {
    /// A key of `after` names no option.
    #[error("after: no option is named `{0}`")]
    UnknownPrevious(String),
    /// A name listed under `after[previous]` names no option.
    #[error("after.{previous}: no option is named `{name}`")]
    UnknownNext {
        /// The key it is listed under.
        previous: String,
        /// The unknown name.
        name: String,
    },
    /// A name in `start` names no option.
    #[error("start: no option is named `{0}`")]
    UnknownStart(String),
    /// An option that is not a key of `after`.
    #[error("after: option `{0}` is not listed")]
    NotListed(String),
}

/// A problem with an option set, found when it is built or checked.
#[derive(Debug, thiserror::Error, PartialEq)]
pub enum OptionSetError {
    /// The set has no option.
    #[error("the option set is empty")]
    Empty,
    /// Two options share a name.
    #[error("two options are named `{0}`")]
    DuplicateName(String),
    /// Sizes that do not agree.
    #[error("option `{option}`: {what}")]
    Inconsistent {
        /// The option.
        option: String,
        /// What disagrees.
        what: String,
    },
    /// The set does not fit the environment's sizes.
    #[error("{0}")]
    Size(String),
    /// After some previous option (or at the start) no option may start.
    #[error("no option may start {after}{observation}: every initiation set excludes it; add an option to the OOIs of {after_short}")]
    NoSuccessor {
        /// "after option `x` ends" or "at the start of an episode".
        after: String,
        /// " in observation k", or empty.
        observation: String,
        /// The option or "∅ (the start)".
        after_short: String,
    },
}

/// Options with their initiation sets, and the masks they imply.
#[derive(Clone, Debug, PartialEq)]
pub struct OptionSet {
    n_actions: usize,
    options: Vec<OptionDef>,
    initiation: Vec<InitiationSet>,
    /// Learned OOIs ([`OptionSet::with_learned_oois`]).
    learned_oois: bool,
}

/// What one network output means.
#[derive(Clone, Copy, Debug, PartialEq, Eq)]
pub struct Output {
    /// The option (top level) or action (inside an option) chosen.
    pub choice: Choice,
    /// End the current option after this step.
    pub end: bool,
}

/// An option or a primitive action.
#[derive(Clone, Copy, Debug, PartialEq, Eq)]
pub enum Choice {
    /// Start option `ω`.
    Option(usize),
    /// Take primitive action `a`.
    Action(usize),
}

impl OptionSet {
    /// Builds a set, checking that sizes agree and names are unique.
    pub fn new(
        n_actions: usize,
        options: Vec<OptionDef>,
        initiation: Vec<InitiationSet>,
    ) -> Result<OptionSet, OptionSetError> {
        if options.is_empty() {
            return Err(OptionSetError::Empty);
        }
        let n = options.len();
        for (i, o) in options.iter().enumerate() {
            if options[..i].iter().any(|p| p.name == o.name) {
                return Err(OptionSetError::DuplicateName(o.name.clone()));
            }
            let bad = |what: String| Err(OptionSetError::Inconsistent { option: o.name.clone(), what });
            match &o.policy {
                OptionPolicy::Learned { allowed } if allowed.len() != n_actions => {
                    return bad(format!("allows {} actions, the environment has {n_actions}", allowed.len()))
                }
                OptionPolicy::Learned { allowed } if !allowed.iter().any(|&a| a) => {
                    return bad("allows no action".into())
                }
                OptionPolicy::Fixed(table) if table.iter().any(|&a| a >= n_actions) => {
                    return bad(format!("its fixed policy takes an action ≥ {n_actions}"))
                }
                _ => {}
            }
        }
        if initiation.len() != n {
            return Err(OptionSetError::Inconsistent {
                option: options[0].name.clone(),
                what: format!("{} initiation sets for {n} options", initiation.len()),
            });
        }
        for (o, i) in options.iter().zip(&initiation) {
            if i.after.len() != n {
                return Err(OptionSetError::Inconsistent {
                    option: o.name.clone(),
                    what: format!("its initiation set names {} previous options, the set has {n}", i.after.len()),
                });
            }
        }
        Ok(OptionSet { n_actions, options, initiation, learned_oois: false })
    }

    /// The same options without OOIs: every I_ω = Ω × (O ∪ {∅}).
    pub fn without_oois(&self) -> OptionSet {
        let n = self.options.len();
        OptionSet {
            n_actions: self.n_actions,
            options: self.options.clone(),
            initiation: (0..n).map(|_| InitiationSet::everywhere(n)).collect(),
            learned_oois: false,
        }
    }

    /// The same options with **learned OOIs**: every option may start
    /// anywhere, and the top level's input carries the one-hot of the option
    /// that just ended (none at the start of an episode), so that its policy
    /// `π(ω′ | x, ω)` learns which option follows which where. An option
    /// whose probability after ω in x is (near) zero is, in effect, outside
    /// the initiation set at (x, ω); `ooi explain --graph` draws the edges
    /// the policy keeps. A memoryless top level over (x, ω) is a finite
    /// state controller whose nodes are the options (Theorem 1 read
    /// backwards), learned whole instead of drawn (random OOIs) or
    /// designed.
    ///
    /// The previous option gets inputs of its own, after the running
    /// option's one-hot: the top level after ω ends and ω's own steps are
    /// different situations (for the critic too), and should not share an
    /// input.
    pub fn with_learned_oois(&self) -> OptionSet {
        OptionSet { learned_oois: true, ..self.without_oois() }
    }

    /// Whether the OOIs are learned ([`OptionSet::with_learned_oois`]).
    pub fn learned_oois(&self) -> bool {
        self.learned_oois
    }

    /// Inputs a network over this set takes besides the observation's
    /// features: the running option's one-hot, and with learned OOIs the
    /// previous option's.
    pub fn n_option_inputs(&self) -> usize {
        self.options.len() * if self.learned_oois { 2 } else { 1 }
    }

    /// Random OOIs (section "Modified DuplicatedInput"): `n` options that
    /// learn their policy over every primitive action and their termination,
    /// each followed by `n / 2` options drawn from `rng`. Any option may start
    /// an episode.
    pub fn random_oois(n: usize, n_actions: usize, rng: &mut Rng) -> OptionSet {
        let options: Vec<OptionDef> = (0..n).map(|i| OptionDef::learned(&format!("ω{}", i + 1), n_actions)).collect();
        let mut initiation: Vec<InitiationSet> =
            (0..n).map(|_| InitiationSet { at_start: true, after: vec![false; n], observations: None }).collect();
        let mut order: Vec<usize> = (0..n).collect();
        for previous in 0..n {
            order.shuffle(rng);
            for &next in &order[..(n / 2).max(1)] {
                initiation[next].after[previous] = true;
            }
        }
        OptionSet { n_actions, options, initiation, learned_oois: false }
    }

    /// `n` one-step options with learned OOIs: each learns its policy over
    /// every primitive action and ends after one step, and the top level,
    /// which sees the option that just ended, chooses the next one at every
    /// step ([`OptionSet::with_learned_oois`]). With learned OOIs an option
    /// that continues is the top level choosing it again, so one step loses
    /// nothing and leaves no termination to learn: the top level over
    /// (observation, previous option) is an `n`-node finite state
    /// controller, each node's action drawn from its option's policy.
    pub fn learned_controller(n: usize, n_actions: usize) -> OptionSet {
        let options = (0..n)
            .map(|i| OptionDef {
                termination: Termination::Always,
                ..OptionDef::learned(&format!("ω{}", i + 1), n_actions)
            })
            .collect();
        OptionSet { n_actions, options, initiation: vec![InitiationSet::everywhere(n); n], learned_oois: true }
    }

    /// One option, `act`, that learns its policy over every primitive action
    /// and ends after one step: the flat policy over actions, as a set (an
    /// experiment file's `options = "primitive"`). With `network = "lstm"` it
    /// is the recurrent agent over primitive actions.
    pub fn primitive(n_actions: usize) -> OptionSet {
        let act = OptionDef { termination: Termination::Always, ..OptionDef::learned("act", n_actions) };
        OptionSet { n_actions, options: vec![act], initiation: vec![InitiationSet::everywhere(1)], learned_oois: false }
    }

    /// Number of options |O|.
    pub fn n_options(&self) -> usize {
        self.options.len()
    }
    /// Number of primitive actions |A|.
    pub fn n_actions(&self) -> usize {
        self.n_actions
    }
    /// Size of the network output and of the mask, 2(|O| + |A|).
    pub fn n_outputs(&self) -> usize {
        2 * (self.options.len() + self.n_actions)
    }
    /// The options.
    pub fn options(&self) -> &[OptionDef] {
        &self.options
    }
    /// The initiation sets, one per option.
    pub fn initiation_sets(&self) -> &[InitiationSet] {
        &self.initiation
    }
    /// Index of the option named `name`.
    pub fn find(&self, name: &str) -> Option<usize> {
        self.options.iter().position(|o| o.name == name)
    }

    /// What output `k` means.
    pub fn output(&self, k: usize) -> Output {
        let half = self.options.len() + self.n_actions;
        let j = k % half;
        let choice = if j < self.options.len() { Choice::Option(j) } else { Choice::Action(j - self.options.len()) };
        Output { choice, end: k >= half }
    }

    /// Writes the top-level mask for observation `x` after `previous`
    /// (`None` = ∅): 1 on "start ω, continue" for every ω with
    /// (x, previous) ∈ I_ω, 0 elsewhere. Returns how many are allowed.
    pub fn top_mask(&self, observation: Option<usize>, previous: Option<usize>, mask: &mut [f32]) -> usize {
        mask.fill(0.0);
        let mut count = 0;
        for (j, i) in self.initiation.iter().enumerate() {
            if i.contains(observation, previous) {
                mask[j] = 1.0;
                count += 1;
            }
        }
        count
    }

    /// Writes the mask inside option `option` at observation `x`: its allowed
    /// primitive actions, in the "continue" half, the "end" half, or both as
    /// its termination says. Returns how many outputs are allowed; 0 means a
    /// fixed policy or termination table does not cover `x`. For an index
    /// alone: a [`Controller`] needs the features, see [`Self::option_mask_at`].
    pub fn option_mask(&self, option: usize, observation: Option<usize>, mask: &mut [f32]) -> usize {
        self.mask_inside(option, observation, None, mask)
    }

    /// [`Self::option_mask`] for a whole observation, which controllers read.
    pub fn option_mask_at(&self, option: usize, observation: &Observation, mask: &mut [f32]) -> usize {
        self.mask_inside(option, observation.index, Some(&observation.features), mask)
    }

    fn mask_inside(
        &self,
        option: usize,
        observation: Option<usize>,
        features: Option<&[f32]>,
        mask: &mut [f32],
    ) -> usize {
        mask.fill(0.0);
        let o = &self.options[option];
        let half = self.options.len() + self.n_actions;
        let (cont, end) = match &o.termination {
            Termination::Learned => (true, true),
            Termination::Never => (true, false),
            Termination::Always => (false, true),
            Termination::Table(t) => match observation.and_then(|x| t.get(x)) {
                Some(&e) => (!e, e),
                None => return 0,
            },
            Termination::Controller(c) => match features {
                Some(f) => {
                    let e = c.0.ends(f);
                    (!e, e)
                }
                None => return 0,
            },
        };
        let mut count = 0;
        let mut allow = |a: usize| {
            let col = self.options.len() + a;
            if cont {
                mask[col] = 1.0;
                count += 1;
            }
            if end {
                mask[half + col] = 1.0;
                count += 1;
            }
        };
        match &o.policy {
            OptionPolicy::Learned { allowed } => {
                for (a, _) in allowed.iter().enumerate().filter(|(_, &ok)| ok) {
                    allow(a);
                }
            }
            OptionPolicy::Fixed(table) => match observation.and_then(|x| table.get(x)) {
                Some(&a) => allow(a),
                None => return 0,
            },
            OptionPolicy::Controller(c) => match features {
                // A controller's action outside the environment's is its bug;
                // it is refused as uncovered rather than indexing past the mask.
                Some(f) => match c.0.act(f) {
                    a if a < self.n_actions => allow(a),
                    _ => return 0,
                },
                None => return 0,
            },
        }
        count
    }

    /// Checks that the set fits an environment of `n_actions` actions and,
    /// if it is discrete, `n_observations` observations: the action count,
    /// and the length of every table over observations (fixed policies,
    /// termination tables, observation filters), so that a mismatch is an
    /// error before training rather than a wrong mask at some step.
    pub fn check_sizes(&self, n_actions: usize, n_observations: Option<usize>) -> Result<(), OptionSetError> {
        if self.n_actions != n_actions {
            return Err(OptionSetError::Size(format!(
                "the option set is over {} actions, the environment has {n_actions}",
                self.n_actions
            )));
        }
        let tables = self.options.iter().zip(&self.initiation).flat_map(|(o, i)| {
            let policy = match &o.policy {
                OptionPolicy::Fixed(t) => Some(("fixed policy", t.len())),
                _ => None,
            };
            let termination = match &o.termination {
                Termination::Table(t) => Some(("termination table", t.len())),
                _ => None,
            };
            let filter = i.observations.as_ref().map(|t| ("initiation set's observation filter", t.len()));
            [policy, termination, filter].into_iter().flatten().map(move |(what, len)| (&o.name, what, len))
        });
        // A continuous environment's coarse labels (Khepera's QR digit) have
        // no count to check against.
        let Some(n) = n_observations else { return Ok(()) };
        for (name, what, len) in tables {
            if len != n {
                return Err(OptionSetError::Size(format!(
                    "option `{name}`: its {what} covers {len} observations, the environment has {n}"
                )));
            }
        }
        Ok(())
    }

    /// Checks that some option may start at the start of an episode and after
    /// each option ends, in every observation (of `n_observations`, if the
    /// environment is discrete). Options that never end are not checked
    /// after, since nothing follows them.
    pub fn check_successors(&self, n_observations: Option<usize>) -> Result<(), OptionSetError> {
        // Without observation filters one observation stands for all.
        let filtered = self.initiation.iter().any(|i| i.observations.is_some());
        let observations: Vec<Option<usize>> = match n_observations {
            Some(n) if filtered => (0..n).map(Some).collect(),
            _ => vec![None],
        };
        let previous = std::iter::once(None)
            .chain((0..self.options.len()).filter(|&j| self.options[j].termination != Termination::Never).map(Some));
        for p in previous {
            for &x in &observations {
                if !self.initiation.iter().any(|i| i.contains(x, p)) {
                    let (after, after_short) = match p {
                        None => ("at the start of an episode".to_string(), "∅ (the start of an episode)".to_string()),
                        Some(j) => (
                            format!("after option `{}` ends", self.options[j].name),
                            format!("`{}`", self.options[j].name),
                        ),
                    };
                    let observation = match x {
                        Some(x) if filtered => format!(" in observation {x}"),
                        _ => String::new(),
                    };
                    return Err(OptionSetError::NoSuccessor { after, observation, after_short });
                }
            }
        }
        Ok(())
    }
}

/// A hand-written memoryless top-level policy μ: the option to start for
/// each (previous option or ∅, observation). It must respect the OOIs; the
/// learner reports an error where it picks an option they forbid.
#[derive(Clone, Debug, PartialEq)]
pub struct FixedTopLevel {
    /// `table[0][x]` at the start of an episode, `table[j + 1][x]` after
    /// option `j`; `None` where the situation cannot arise.
    pub table: Vec<Vec<Option<usize>>>,
}

impl FixedTopLevel {
    /// μ(x, ω_{t−1}).
    pub fn choose(&self, observation: Option<usize>, previous: Option<usize>) -> Option<usize> {
        let row = self.table.get(previous.map_or(0, |j| j + 1))?;
        *row.get(observation?)?
    }
}

#[cfg(test)]
mod tests {
    use super::*;
    use rand::SeedableRng;

    /// The paper's example: two options, three actions.
    fn two_options() -> OptionSet {
        let options = vec![
            OptionDef {
                name: "a".into(),
                policy: OptionPolicy::Learned { allowed: vec![true; 3] },
                termination: Termination::Learned,
            },
            OptionDef {
                name: "b".into(),
                policy: OptionPolicy::Learned { allowed: vec![true; 3] },
                termination: Termination::Learned,
            },
        ];
        // b may not follow itself; a may follow anything.
        let init = vec![InitiationSet::everywhere(2), InitiationSet::after(2, &[0])];
        OptionSet::new(3, options, init).unwrap()
    }

    #[test]
    fn masks_are_the_papers_example() {
        let set = two_options();
        let mut mask = vec![9.0; 10];
        // Inside any option: (0 0 1 1 1) in both halves.
        assert_eq!(set.option_mask(0, None, &mut mask), 6);
        assert_eq!(mask, [0., 0., 1., 1., 1., 0., 0., 1., 1., 1.]);
        // Top level after a: a = b = 1, end half all zero.
        assert_eq!(set.top_mask(None, Some(0), &mut mask), 2);
        assert_eq!(mask, [1., 1., 0., 0., 0., 0., 0., 0., 0., 0.]);
        // After b: b excluded.
        assert_eq!(set.top_mask(None, Some(1), &mut mask), 1);
        assert_eq!(mask, [1., 0., 0., 0., 0., 0., 0., 0., 0., 0.]);
        // At the start (∅): both.
        assert_eq!(set.top_mask(None, None, &mut mask), 2);
        assert_eq!(set.output(1), Output { choice: Choice::Option(1), end: false });
        assert_eq!(set.output(9), Output { choice: Choice::Action(2), end: true });
        assert_eq!(set.without_oois().top_mask(None, Some(1), &mut mask), 2);
    }

    #[test]
    fn fixed_policy_and_termination_narrow_the_mask() {
        let options = vec![
            OptionDef {
                name: "f".into(),
                policy: OptionPolicy::Fixed(vec![2, 0]),
                termination: Termination::Table(vec![true, false]),
            },
            OptionDef { name: "g".into(), policy: OptionPolicy::Fixed(vec![1, 1]), termination: Termination::Learned },
        ];
        let set = OptionSet::new(3, options, vec![InitiationSet::everywhere(2); 2]).unwrap();
        let mut mask = vec![0.0; 10];
        assert_eq!(set.option_mask(0, Some(0), &mut mask), 1);
        assert_eq!(mask[5 + 2 + 2], 1.0); // action 2, then end
        assert_eq!(set.option_mask(0, Some(1), &mut mask), 1);
        assert_eq!(mask[2], 1.0); // action 0, continue
        assert_eq!(set.option_mask(1, Some(0), &mut mask), 2);
        assert_eq!((mask[3], mask[8]), (1.0, 1.0));
        // A table that does not cover the observation gives an empty mask.
        assert_eq!(set.option_mask(0, Some(5), &mut mask), 0);
        assert_eq!(set.option_mask(0, None, &mut mask), 0);
    }

    /// Goes right (action 2) while feature 0 is below 0.5, stops (0) and
    /// ends at or above it.
    #[derive(Debug)]
    struct Threshold;
    impl Controller for Threshold {
        fn act(&self, f: &[f32]) -> usize {
            if f[0] < 0.5 {
                2
            } else {
                0
            }
        }
        fn ends(&self, f: &[f32]) -> bool {
            f[0] >= 0.5
        }
    }

    #[test]
    fn a_controller_narrows_the_mask_from_the_features() {
        let c = ControllerRef(Arc::new(Threshold));
        let options = vec![
            OptionDef {
                name: "c".into(),
                policy: OptionPolicy::Controller(c.clone()),
                termination: Termination::Controller(c.clone()),
            },
            OptionDef { name: "l".into(), policy: OptionPolicy::Controller(c), termination: Termination::Learned },
        ];
        let set = OptionSet::new(3, options, vec![InitiationSet::everywhere(2); 2]).unwrap();
        let mut mask = vec![0.0; 10];
        let mut obs = Observation { features: vec![0.2], index: None };
        assert_eq!(set.option_mask_at(0, &obs, &mut mask), 1);
        assert_eq!(mask, [0., 0., 0., 0., 1., 0., 0., 0., 0., 0.]); // right, continue
        obs.features[0] = 0.7;
        assert_eq!(set.option_mask_at(0, &obs, &mut mask), 1);
        assert_eq!(mask, [0., 0., 0., 0., 0., 0., 0., 1., 0., 0.]); // stop, then end
        assert_eq!(set.option_mask_at(1, &obs, &mut mask), 2);
        assert_eq!((mask[2], mask[7]), (1.0, 1.0));
        // Without features a controller cannot decide: uncovered, not a guess.
        assert_eq!(set.option_mask(0, Some(0), &mut mask), 0);
    }

    #[test]
    fn initiation_sets_filter_observations() {
        let i = InitiationSet { at_start: false, after: vec![true, false], observations: Some(vec![false, true]) };
        assert!(i.contains(Some(1), Some(0)));
        assert!(!i.contains(Some(0), Some(0)));
        assert!(!i.contains(Some(1), Some(1)));
        assert!(!i.contains(Some(1), None));
    }

    #[test]
    fn no_successor_is_reported_with_the_option() {
        let options = vec![
            OptionDef { name: "x".into(), policy: OptionPolicy::Fixed(vec![0]), termination: Termination::Always },
            OptionDef { name: "y".into(), policy: OptionPolicy::Fixed(vec![0]), termination: Termination::Always },
        ];
        // Only x may follow y; nothing may follow x.
        let init = vec![InitiationSet::after(2, &[1]), InitiationSet::after(2, &[1])];
        let set = OptionSet::new(1, options, init).unwrap();
        let err = set.check_successors(Some(1)).unwrap_err();
        assert!(err.to_string().contains("after option `x` ends"), "{err}");
        assert!(two_options().check_successors(Some(6)).is_ok());
    }

    #[test]
    fn random_oois_follow_the_paper() {
        let mut rng = Rng::seed_from_u64(5);
        let set = OptionSet::random_oois(8, 20, &mut rng);
        let mut mask = vec![0.0; set.n_outputs()];
        for prev in 0..8 {
            assert_eq!(set.top_mask(None, Some(prev), &mut mask), 4, "N/2 options after each");
        }
        assert_eq!(set.top_mask(None, None, &mut mask), 8);
        assert_eq!(set.option_mask(3, None, &mut mask), 40);
        let again = OptionSet::random_oois(8, 20, &mut Rng::seed_from_u64(5));
        assert_eq!(set, again);
    }

    /// OOIs by name: who may follow whom, who may start, and each wrong
    /// name found in the order a reader would fix it.
    #[test]
    fn named_oois_are_read_and_their_errors_ordered() {
        let names = ["a", "b"];
        let list = |v: &[&str]| v.iter().map(|s| s.to_string()).collect::<Vec<_>>();
        let (to_b, to_ab) = (list(&["b"]), list(&["a", "b"]));
        let sets = InitiationSet::named(&names, [("a", &to_b[..]), ("b", &to_ab[..])], Some(&list(&["a"]))).unwrap();
        assert_eq!(sets[0], InitiationSet { at_start: true, after: vec![false, true], observations: None });
        assert_eq!(sets[1], InitiationSet { at_start: false, after: vec![true, true], observations: None });
        let all = InitiationSet::named(&names, [("a", &to_b[..]), ("b", &to_b[..])], None).unwrap();
        assert!(all.iter().all(|i| i.at_start));
        let e = |after: Vec<(&'static str, Vec<String>)>, start: &[&str]| {
            let after: Vec<(&str, &[String])> = after.iter().map(|(p, n)| (*p, &n[..])).collect();
            InitiationSet::named(&names, after, Some(&list(start))).unwrap_err()
        };
        assert_eq!(e(vec![("c", list(&["x"]))], &["y"]), NamedOoiError::UnknownPrevious("c".into()));
        let next = NamedOoiError::UnknownNext { previous: "a".into(), name: "x".into() };
        assert_eq!(e(vec![("a", list(&["x"]))], &["y"]), next);
        assert_eq!(e(vec![("a", list(&["b"]))], &["y"]), NamedOoiError::NotListed("b".into()));
        assert_eq!(e(vec![("a", list(&["b"])), ("b", list(&[]))], &["y"]), NamedOoiError::UnknownStart("y".into()));
    }
}
