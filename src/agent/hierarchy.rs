//! Running options under OOIs: the layer between an environment and any
//! learner.
//!
//! At every primitive step the hierarchy either continues the running
//! option or, where none runs, lets the top level choose one among the
//! options whose initiation set holds in (observation, option that just
//! ended), ∅ at the start of an episode. The running option then picks an
//! action and whether to end after it. Every choice with more than one
//! allowed output is asked of a [`Policy`] (the learner's network, or a
//! frozen copy for evaluation); the others are taken here and only told to
//! it:
//! - the choice of a fixed top level (the paper's expert), checked against
//!   the initiation sets;
//! - an option's step with one allowed output (a fixed policy with a fixed
//!   termination): the published code's "advantage 0" for hand-written
//!   options;
//! - a top-level choice with one option left, under `single_option =
//!   "skip"` ([`SingleOption`]); by default it is sampled, as published.
//!
//! The hierarchy knows nothing of networks: what a policy records of a
//! decision, and how it learns, is the learner's (`reinforce.rs`).
//!
//! **Continuous actions.** With [`Hierarchy::with_continuous`] the options
//! are [`ContinuousOptions`]: [`Hierarchy::act_continuous`] asks an
//! [`ArgumentPolicy`] for a parametric option's argument θ when the option
//! starts, keeps it while the option runs ([`Hierarchy::argument`]) and
//! writes the controller's action at each step. The top level's choice is
//! the one [`Hierarchy::act`] makes, with the same masks; a controller's
//! step is the one fixed output it implies, told to the policy. A learned
//! Gaussian option's step is asked of the policy
//! ([`Policy::sample_gaussian`]): "continue" or "end" as its termination
//! allows, and the action drawn from the network's Gaussian head. Without
//! continuous options nothing of this runs.

use super::error::LearnError;
use super::SingleOption;
use crate::action::Bounds;
use crate::env::Observation;
use crate::options::parametric::{ContinuousOptions, ContinuousPolicy};
use crate::options::{Choice, FixedTopLevel, OptionPolicy, OptionSet, Termination};
use crate::Rng;
use std::sync::Arc;

/// Where a decision is made.
#[derive(Clone, Copy, Debug, PartialEq, Eq)]
pub struct At {
    /// The running option; `None` for the top level.
    pub option: Option<usize>,
    /// The option that ended last in this episode (`None`: ∅, none yet).
    pub previous: Option<usize>,
}

/// What the hierarchy asks of a policy.
pub trait Policy {
    /// Chooses one output of [`OptionSet::output`]'s layout at `observation`,
    /// among those `mask` allows (`> 0`, at least two).
    fn sample(&mut self, observation: &Observation, at: At, mask: &[f32], rng: &mut Rng) -> Result<usize, LearnError>;
    /// Output `k` was taken without sampling (forced by a fixed top level,
    /// or the one the mask allows): the policy may record it or move a
    /// state, as training does.
    fn take(&mut self, observation: &Observation, at: At, k: usize);
    /// A step of a learned Gaussian option: chooses one output among those
    /// `mask` allows (one or more: "continue" and "end" of the placeholder
    /// action, as the termination allows) and draws the action `x` from the
    /// network's Gaussian head, in units of the action box (its centre 0,
    /// its half-width 1; the hierarchy maps and clips it).
    fn sample_gaussian(
        &mut self,
        observation: &Observation,
        at: At,
        mask: &[f32],
        x: &mut [f32],
        rng: &mut Rng,
    ) -> Result<usize, LearnError>;
    /// A parametric option starts: writes its argument θ into `theta` (of
    /// `bounds`) and returns `true` if the policy draws it itself (an
    /// argument head of the network, drawn with the top-level choice just
    /// made); `false` (the default) leaves it to the [`ArgumentPolicy`].
    fn argument(&mut self, _: &Observation, _: usize, _: &Bounds, _: &mut [f32], _: &mut Rng) -> bool {
        false
    }
    /// Whether [`Policy::argument`] draws `option`'s θ: then a top-level
    /// choice of it is sampled even where it is forced (a fixed top level,
    /// a lone option under `single_option = "skip"`), from a mask of that
    /// option alone, so that its θ is drawn and learned with it.
    fn draws_argument(&self, _option: usize) -> bool {
        false
    }
}

/// What picks a parametric option's argument θ when the option starts
/// (CACLA's actor in training, its mean apart from it).
pub trait ArgumentPolicy {
    /// Writes θ for `option` starting at `observation` into `theta`, within
    /// `bounds` (of `theta.len()` dimensions, at least one).
    fn argument(&mut self, observation: &Observation, option: usize, bounds: &Bounds, theta: &mut [f32], rng: &mut Rng);
}

/// One decision of the hierarchy, as [`Hierarchy::log_decisions`] records it.
#[derive(Clone, Copy, Debug, PartialEq, Eq)]
pub enum Decision {
    /// The top level started `option` in `observation` after `previous`
    /// (`None`: ∅, the start of the episode).
    Top {
        /// The observation's index, where it has one.
        observation: Option<usize>,
        /// The option that just ended.
        previous: Option<usize>,
        /// The option started.
        option: usize,
    },
    /// Inside `option`, primitive `action` in `observation`, then ending the
    /// option (`end`) or not.
    Step {
        /// The running option.
        option: usize,
        /// The observation's index, where it has one.
        observation: Option<usize>,
        /// The primitive action.
        action: usize,
        /// The option ends after this step.
        end: bool,
    },
}

/// A primitive action of the running option.
#[derive(Clone, Copy, Debug, PartialEq, Eq)]
pub struct Act {
    /// The option that chose it.
    pub option: usize,
    /// The primitive action.
    pub action: usize,
    /// The option ends after this step.
    pub end: bool,
    /// It was the policy's choice, not taken without sampling.
    pub sampled: bool,
}

/// Options, their initiation sets and the top level, run step by step.
#[derive(Clone, Debug)]
pub struct Hierarchy {
    options: OptionSet,
    /// A hand-written top level (the expert), or `None` to ask the policy.
    top_level: Option<FixedTopLevel>,
    single_option: SingleOption,
    current: Option<usize>,
    previous: Option<usize>,
    /// The episode's index, for errors.
    episode: usize,
    mask: Vec<f32>,
    /// The option of every primitive step, while logging (for rendering).
    option_log: Option<Vec<usize>>,
    /// Every decision, while logging (for `ooi explain` by behaviour).
    decision_log: Option<Vec<Decision>>,
    /// The options' controllers and arguments, over continuous actions.
    continuous: Option<Arc<ContinuousOptions>>,
    /// θ of the running option (empty if it takes none).
    argument: Vec<f32>,
}

impl Hierarchy {
    /// The hierarchy of `options`, with a learned top level.
    pub fn new(options: OptionSet, single_option: SingleOption) -> Hierarchy {
        Hierarchy {
            mask: vec![0.0; options.n_outputs()],
            options,
            top_level: None,
            single_option,
            current: None,
            previous: None,
            episode: 0,
            option_log: None,
            decision_log: None,
            continuous: None,
            argument: Vec::new(),
        }
    }

    /// The hierarchy of `options` over continuous actions, with a learned
    /// top level; run it with [`Hierarchy::act_continuous`].
    pub fn with_continuous(options: Arc<ContinuousOptions>, single_option: SingleOption) -> Hierarchy {
        Hierarchy { continuous: Some(options.clone()), ..Hierarchy::new(options.set().clone(), single_option) }
    }

    /// The continuous options, if the hierarchy runs them.
    pub fn continuous(&self) -> Option<&ContinuousOptions> {
        self.continuous.as_deref()
    }

    /// The argument θ of the running option (empty if none runs, or if it
    /// takes none).
    pub fn argument(&self) -> &[f32] {
        &self.argument
    }

    /// Replaces the learned top level by a fixed one (the paper's expert).
    pub fn with_fixed_top_level(mut self, top_level: FixedTopLevel) -> Hierarchy {
        self.top_level = Some(top_level);
        self
    }

    /// The option set.
    pub fn options(&self) -> &OptionSet {
        &self.options
    }

    /// Whether the top level is fixed.
    pub fn fixed_top_level(&self) -> bool {
        self.top_level.is_some()
    }

    /// Whether any decision is the policy's to learn: an option's policy or
    /// termination, or the top level's choice when it is not fixed and has
    /// more than one option. A fully fixed agent (the expert) learns nothing.
    pub fn learns(&self) -> bool {
        let options_learn = self
            .options
            .options()
            .iter()
            .any(|o| matches!(o.policy, OptionPolicy::Learned { .. }) || o.termination == Termination::Learned);
        options_learn || (self.top_level.is_none() && self.options.n_options() > 1)
    }

    /// Starts episode `episode` (its index, for errors): no option runs, none
    /// has ended.
    pub fn start_episode(&mut self, episode: usize) {
        self.episode = episode;
        self.current = None;
        self.previous = None;
        self.argument.clear();
    }

    /// The running option, if any.
    pub fn current(&self) -> Option<usize> {
        self.current
    }

    /// The option that ended last in this episode, if any.
    pub fn previous(&self) -> Option<usize> {
        self.previous
    }

    /// The next primitive action at `observation`: the top level first
    /// starts an option where none runs; the option then acts and, if it
    /// ends after this step, the next call asks the top level again.
    pub fn act<P: Policy>(
        &mut self,
        observation: &Observation,
        policy: &mut P,
        rng: &mut Rng,
    ) -> Result<Act, LearnError> {
        let option = match self.current {
            Some(o) => o,
            None => {
                let o = self.choose_option(observation, policy, rng)?;
                self.current = Some(o);
                o
            }
        };
        let at = At { option: Some(option), previous: self.previous };
        let allowed = self.options.option_mask_at(option, observation, &mut self.mask);
        if allowed == 0 {
            return Err(LearnError::Uncovered {
                episode: self.episode,
                option: self.options.options()[option].name.clone(),
                observation: observation.index,
            });
        }
        let sampled = allowed > 1;
        let k = if sampled {
            policy.sample(observation, at, &self.mask, rng)?
        } else {
            let k = self.only_allowed();
            policy.take(observation, at, k);
            k
        };
        let output = self.options.output(k);
        let Choice::Action(action) = output.choice else { unreachable!("an option's mask only allows actions") };
        self.finish_step(option, observation, action, output.end);
        Ok(Act { option, action, end: output.end, sampled })
    }

    /// Logs an option's step and, if it ends, makes it the previous option.
    fn finish_step(&mut self, option: usize, observation: &Observation, action: usize, end: bool) {
        if let Some(log) = &mut self.decision_log {
            log.push(Decision::Step { option, observation: observation.index, action, end });
        }
        if let Some(log) = &mut self.option_log {
            log.push(option);
        }
        if end {
            self.previous = Some(option);
            self.current = None;
        }
    }

    /// The next continuous action at `observation`, written to `action`
    /// (the environment's box, where it is clipped): the top level first
    /// starts an option where none runs, as in [`Hierarchy::act`], and
    /// `arguments` gives its θ if it takes one; the option's controller then
    /// acts on (features, θ) and says whether it ends. That step is the one
    /// output of the placeholder action ([`ContinuousOptions`]) with its
    /// end, told to `policy` as a fixed decision; the returned
    /// [`Act::action`] is that placeholder, 0.
    ///
    /// # Panics
    /// If the hierarchy was not built [`Hierarchy::with_continuous`].
    pub fn act_continuous<P: Policy, A: ArgumentPolicy>(
        &mut self,
        observation: &Observation,
        policy: &mut P,
        arguments: &mut A,
        action: &mut [f32],
        rng: &mut Rng,
    ) -> Result<Act, LearnError> {
        let continuous = self.continuous.clone().expect("act_continuous needs Hierarchy::with_continuous");
        let option = match self.current {
            Some(o) => o,
            None => {
                let o = self.choose_option(observation, policy, rng)?;
                self.current = Some(o);
                let bounds = &continuous.options()[o].argument;
                self.argument.clear();
                self.argument.resize(bounds.dim(), 0.0);
                if bounds.dim() > 0 {
                    if !policy.argument(observation, o, bounds, &mut self.argument, rng) {
                        arguments.argument(observation, o, bounds, &mut self.argument, rng);
                    }
                    bounds.clip(&mut self.argument);
                }
                o
            }
        };
        let at = At { option: Some(option), previous: self.previous };
        // The placeholder action is column |O| of either half.
        let n = self.options.n_options();
        let (end, sampled) = match &continuous.options()[option].policy {
            ContinuousPolicy::Controller(controller) => {
                controller.act(&observation.features, &self.argument, action);
                let end = controller.ends(&observation.features, &self.argument);
                let k = if end { n + n + self.options.n_actions() } else { n };
                policy.take(observation, at, k);
                (end, false)
            }
            ContinuousPolicy::Gaussian(_) => {
                self.options.option_mask_at(option, observation, &mut self.mask);
                let k = policy.sample_gaussian(observation, at, &self.mask, action, rng)?;
                // x in units of the box: a = c + h x.
                let bounds = continuous.actions();
                for (i, a) in action.iter_mut().enumerate() {
                    let (lo, hi) = (bounds.low()[i], bounds.high()[i]);
                    *a = 0.5 * (lo + hi) + 0.5 * (hi - lo) * *a;
                }
                (self.options.output(k).end, true)
            }
        };
        continuous.actions().clip(action);
        self.finish_step(option, observation, 0, end);
        if end {
            self.argument.clear();
        }
        Ok(Act { option, action: 0, end, sampled })
    }

    /// The top level's choice among the options allowed after `previous`.
    fn choose_option<P: Policy>(
        &mut self,
        observation: &Observation,
        policy: &mut P,
        rng: &mut Rng,
    ) -> Result<usize, LearnError> {
        let previous = self.previous;
        let at = At { option: None, previous };
        let allowed = self.options.top_mask(observation.index, previous, &mut self.mask);
        if allowed == 0 {
            return Err(LearnError::NoOptionAvailable {
                episode: self.episode,
                after: match previous {
                    None => "at the start of the episode".into(),
                    Some(p) => format!("after option `{}` ends", self.options.options()[p].name),
                },
                observation: observation.index,
            });
        }
        let k = if let Some(fixed) = &self.top_level {
            let k = match fixed.choose(observation.index, previous) {
                Some(o) if self.mask.get(o).is_some_and(|&m| m > 0.0) => o,
                chosen => {
                    return Err(LearnError::FixedTopLevel {
                        episode: self.episode,
                        chosen: chosen.map(|o| self.options.options()[o].name.clone()),
                        observation: observation.index,
                    })
                }
            };
            self.take_choice(observation, at, k, policy, rng)?
        } else if allowed == 1 && self.single_option == SingleOption::Skip {
            let k = self.only_allowed();
            self.take_choice(observation, at, k, policy, rng)?
        } else {
            policy.sample(observation, at, &self.mask, rng)?
        };
        let Choice::Option(option) = self.options.output(k).choice else {
            unreachable!("the top-level mask only allows options")
        };
        if let Some(log) = &mut self.decision_log {
            log.push(Decision::Top { observation: observation.index, previous, option });
        }
        Ok(option)
    }

    /// A forced top-level choice `k`: told to the policy, or sampled from a
    /// mask of `k` alone where the policy draws its argument.
    fn take_choice<P: Policy>(
        &mut self,
        observation: &Observation,
        at: At,
        k: usize,
        policy: &mut P,
        rng: &mut Rng,
    ) -> Result<usize, LearnError> {
        if !policy.draws_argument(k) {
            policy.take(observation, at, k);
            return Ok(k);
        }
        self.mask.fill(0.0);
        self.mask[k] = 1.0;
        policy.sample(observation, at, &self.mask, rng)
    }

    fn only_allowed(&self) -> usize {
        self.mask.iter().position(|&m| m > 0.0).expect("one allowed output")
    }

    /// Starts (`true`) or stops logging the option behind every primitive
    /// step, read with [`Hierarchy::take_option_log`]. Logging changes
    /// nothing else: same seed, same episodes.
    pub fn log_options(&mut self, on: bool) {
        self.option_log = on.then(Vec::new);
    }

    /// The options logged since the last call, one per primitive step.
    pub fn take_option_log(&mut self) -> Vec<usize> {
        self.option_log.as_mut().map(std::mem::take).unwrap_or_default()
    }

    /// Starts (`true`) or stops logging every decision, read with
    /// [`Hierarchy::take_decision_log`]. Logging changes nothing else.
    pub fn log_decisions(&mut self, on: bool) {
        self.decision_log = on.then(Vec::new);
    }

    /// The decisions logged since the last call, in the order they were made.
    pub fn take_decision_log(&mut self) -> Vec<Decision> {
        self.decision_log.as_mut().map(std::mem::take).unwrap_or_default()
    }
}

/// Output `k` with probability `p[k]` (`p` sums to 1), or the most probable
/// with `greedy`: how a frozen policy acts for evaluation.
pub(super) fn pick(p: &[f32], greedy: bool, rng: &mut Rng) -> usize {
    use rand::Rng as _;
    if greedy {
        let mut best = 0;
        for (k, &v) in p.iter().enumerate() {
            if v > p[best] {
                best = k;
            }
        }
        return best;
    }
    let u = rng.random::<f32>();
    let mut acc = 0.0;
    let mut last = 0;
    for (k, &v) in p.iter().enumerate() {
        if v > 0.0 {
            last = k;
            acc += v;
            if u < acc {
                return k;
            }
        }
    }
    last
}

#[cfg(test)]
mod tests {
    use super::*;
    use crate::options::{InitiationSet, OptionDef, OptionPolicy, Termination};
    use rand::SeedableRng;

    /// Answers from a script and keeps what it was asked and told.
    #[derive(Default)]
    struct Script {
        answers: Vec<usize>,
        asked: Vec<(At, Vec<usize>)>,
        told: Vec<(At, usize)>,
    }

    impl Policy for Script {
        fn sample(&mut self, _: &Observation, at: At, mask: &[f32], _: &mut Rng) -> Result<usize, LearnError> {
            let allowed = (0..mask.len()).filter(|&j| mask[j] > 0.0).collect();
            self.asked.push((at, allowed));
            Ok(self.answers.remove(0))
        }
        fn take(&mut self, _: &Observation, at: At, k: usize) {
            self.told.push((at, k));
        }
        /// Answers the next output and x = 0.5 in every entry.
        fn sample_gaussian(
            &mut self,
            o: &Observation,
            at: At,
            mask: &[f32],
            x: &mut [f32],
            rng: &mut Rng,
        ) -> Result<usize, LearnError> {
            x.fill(0.5);
            self.sample(o, at, mask, rng)
        }
    }

    /// Two options over two actions: `a` acts 0 and ends (one allowed
    /// output), `b` learns its action and termination. `a` may start only
    /// at the start and after `b`; `b` anywhere. Outputs: options 0–1 and
    /// actions 2–3 to continue, then the same four (4–7) to end.
    fn set() -> OptionSet {
        let a = OptionDef { name: "a".into(), policy: OptionPolicy::Fixed(vec![0]), termination: Termination::Always };
        let b = OptionDef {
            name: "b".into(),
            policy: OptionPolicy::Learned { allowed: vec![true, true] },
            termination: Termination::Learned,
        };
        let init = vec![InitiationSet::after(2, &[1]), InitiationSet::everywhere(2)];
        OptionSet::new(2, vec![a, b], init).unwrap()
    }

    /// A hand-worked episode: the top level picks `b` (asked among both),
    /// `b` acts 1 and continues, then acts 0 and ends; after `b` the top level
    /// picks `a` (asked: both allowed), `a` acts 0 without asking and ends;
    /// after `a` only `b` may start: with `single_option = "train"` that lone
    /// choice is still asked, with "skip" it is taken.
    #[test]
    fn a_hand_worked_episode() {
        for single_option in [SingleOption::Train, SingleOption::Skip] {
            let mut h = Hierarchy::new(set(), single_option);
            let obs = Observation { features: vec![1.0], index: Some(0) };
            let mut rng = Rng::seed_from_u64(0);
            let lone_asked = single_option == SingleOption::Train;
            let mut answers = vec![1, 3, 6, 0];
            if lone_asked {
                answers.push(1);
            }
            answers.push(2);
            let mut p = Script { answers, ..Default::default() };
            h.log_decisions(true);
            h.start_episode(0);
            let start = At { option: None, previous: None };
            assert_eq!(h.act(&obs, &mut p, &mut rng).unwrap(), Act { option: 1, action: 1, end: false, sampled: true });
            assert_eq!((h.current(), h.previous()), (Some(1), None));
            assert_eq!(h.act(&obs, &mut p, &mut rng).unwrap(), Act { option: 1, action: 0, end: true, sampled: true });
            assert_eq!((h.current(), h.previous()), (None, Some(1)));
            assert_eq!(h.act(&obs, &mut p, &mut rng).unwrap(), Act { option: 0, action: 0, end: true, sampled: false });
            assert_eq!(h.act(&obs, &mut p, &mut rng).unwrap(), Act { option: 1, action: 0, end: false, sampled: true });
            let in_b = |previous| At { option: Some(1), previous };
            let mut asked = vec![
                (start, vec![0, 1]),
                (in_b(None), vec![2, 3, 6, 7]),
                (in_b(None), vec![2, 3, 6, 7]),
                (At { option: None, previous: Some(1) }, vec![0, 1]),
            ];
            let mut told = vec![(At { option: Some(0), previous: Some(1) }, 6)];
            let after_a = At { option: None, previous: Some(0) };
            if lone_asked {
                asked.push((after_a, vec![1]));
            } else {
                told.push((after_a, 1));
            }
            asked.push((in_b(Some(0)), vec![2, 3, 6, 7]));
            assert_eq!(p.asked, asked, "{single_option:?}");
            assert_eq!(p.told, told, "{single_option:?}");
            let log = h.take_decision_log();
            assert_eq!(log[0], Decision::Top { observation: Some(0), previous: None, option: 1 });
            assert_eq!(log[4], Decision::Step { option: 0, observation: Some(0), action: 0, end: true });
            assert_eq!(log.len(), 7, "four steps, three top-level choices");
        }
    }

    /// A fixed top level is followed, told and checked against the OOIs.
    #[test]
    fn a_fixed_top_level_is_told_and_checked() {
        let obs = Observation { features: vec![1.0], index: Some(0) };
        let mut rng = Rng::seed_from_u64(0);
        // Start with `a`; after `a`, `a` again, which the OOIs forbid.
        let mu = FixedTopLevel { table: vec![vec![Some(0)], vec![Some(0)], vec![Some(1)]] };
        let mut h = Hierarchy::new(set(), SingleOption::Train).with_fixed_top_level(mu);
        let mut p = Script::default();
        h.start_episode(3);
        assert_eq!(h.act(&obs, &mut p, &mut rng).unwrap().option, 0);
        assert_eq!(p.told[0], (At { option: None, previous: None }, 0));
        assert!(p.asked.is_empty());
        let e = h.act(&obs, &mut p, &mut rng).unwrap_err();
        assert_eq!(e, LearnError::FixedTopLevel { episode: 3, chosen: Some("a".into()), observation: Some(0) });
    }

    /// Goes at speed θ until feature 0 reaches 0.5 (`go`), or stops for one
    /// step (`stop`, no argument).
    #[derive(Debug)]
    struct Go;
    impl crate::options::parametric::ContinuousController for Go {
        fn act(&self, _: &[f32], theta: &[f32], action: &mut [f32]) {
            action[0] = theta.first().copied().unwrap_or(0.0);
        }
        fn ends(&self, f: &[f32], theta: &[f32]) -> bool {
            theta.is_empty() || f[0] >= 0.5
        }
    }

    /// Answers θ = 5 and keeps what it was asked.
    #[derive(Default)]
    struct Five(Vec<(usize, usize)>);
    impl ArgumentPolicy for Five {
        fn argument(&mut self, _: &Observation, option: usize, _: &Bounds, theta: &mut [f32], _: &mut Rng) {
            self.0.push((option, theta.len()));
            theta.fill(5.0);
        }
    }

    /// A learned Gaussian option's step is asked of the policy with its
    /// mask ("continue" and "end" of the placeholder action, columns 2 and 5
    /// of two options over one action; only "end" for a one-step option):
    /// the draw x = 0.5 in units of the box [0, 4] acts 2 + 2 · 0.5 = 3, and
    /// the output chosen says whether the option ends.
    #[test]
    fn a_gaussian_option_asks_for_its_step_and_its_action() {
        use crate::options::parametric::{ContinuousOption, ContinuousOptions, GaussianEnds};
        let options = vec![
            ContinuousOption::gaussian("g", GaussianEnds::Learned),
            ContinuousOption::gaussian("one", GaussianEnds::Always),
        ];
        let actions = Bounds::new("actions", vec![0.0], vec![4.0]).unwrap();
        let set = ContinuousOptions::new(actions, options, vec![InitiationSet::everywhere(2); 2]).unwrap();
        assert_eq!(set.gaussian_dim(), 1);
        let mut h = Hierarchy::with_continuous(Arc::new(set), SingleOption::Skip);
        // Top level: g; g continues (2), then ends (5); top level: one, which ends (5).
        let mut p = Script { answers: vec![0, 2, 5, 1, 5], ..Default::default() };
        let (mut rng, mut action) = (Rng::seed_from_u64(0), [0.0]);
        let obs = Observation { features: vec![0.0], index: None };
        h.start_episode(0);
        let mut acts = vec![];
        for _ in 0..3 {
            acts.push(h.act_continuous(&obs, &mut p, &mut Five::default(), &mut action, &mut rng).unwrap());
            assert_eq!(action, [3.0]);
        }
        let act = |option, end| Act { option, action: 0, end, sampled: true };
        assert_eq!(acts, [act(0, false), act(0, true), act(1, true)]);
        let top = |previous| (At { option: None, previous }, vec![0, 1]);
        let inside = |option, previous, allowed| (At { option: Some(option), previous }, allowed);
        assert_eq!(
            p.asked,
            [
                top(None),
                inside(0, None, vec![2, 5]),
                inside(0, None, vec![2, 5]),
                top(Some(0)),
                inside(1, Some(0), vec![5])
            ]
        );
        assert!(p.told.is_empty(), "nothing is taken without asking");
    }

    /// Continuous options through the same top level: `go`'s argument is
    /// asked once when it starts, clipped to its box [0, 1], held while it
    /// runs and dropped when it ends; its action is clipped to the
    /// environment's box [0, 0.8]; each of its steps is told to the policy
    /// as the placeholder action's one output (continue: 2, end: 5); `stop`
    /// takes no argument. The discrete path cannot run these options.
    #[test]
    fn continuous_options_carry_their_argument() {
        use crate::options::parametric::{ContinuousOption, ContinuousOptions};
        let go = ContinuousOption::new("go", vec![0.0], vec![1.0], Arc::new(Go)).unwrap();
        let stop = ContinuousOption::new("stop", vec![], vec![], Arc::new(Go)).unwrap();
        let actions = Bounds::new("actions", vec![0.0], vec![0.8]).unwrap();
        let set = ContinuousOptions::new(actions, vec![go, stop], vec![InitiationSet::everywhere(2); 2]).unwrap();
        let mut h = Hierarchy::with_continuous(Arc::new(set), SingleOption::Skip);
        let mut p = Script { answers: vec![0, 1], ..Default::default() };
        let mut args = Five::default();
        let (mut rng, mut action) = (Rng::seed_from_u64(0), [9.0]);
        let mut obs = Observation { features: vec![0.0], index: None };
        h.start_episode(0);
        let act = h.act_continuous(&obs, &mut p, &mut args, &mut action, &mut rng).unwrap();
        assert_eq!(
            (act, action, h.argument()),
            (Act { option: 0, action: 0, end: false, sampled: false }, [0.8], &[1.0][..])
        );
        obs.features[0] = 0.7;
        let act = h.act_continuous(&obs, &mut p, &mut args, &mut action, &mut rng).unwrap();
        assert_eq!((act.end, h.argument(), h.previous()), (true, &[][..], Some(0)));
        let act = h.act_continuous(&obs, &mut p, &mut args, &mut action, &mut rng).unwrap();
        assert_eq!((act.option, act.end, action), (1, true, [0.0]));
        assert_eq!(args.0, [(0, 1)], "asked once, for go's one dimension");
        let top = |previous| (At { option: None, previous }, vec![0, 1]);
        assert_eq!(p.asked, [top(None), top(Some(0))]);
        let in_option = |option, previous, k| (At { option: Some(option), previous }, k);
        assert_eq!(p.told, [in_option(0, None, 2), in_option(0, None, 5), in_option(1, Some(0), 5)]);
        h.start_episode(1);
        let mut p = Script { answers: vec![0], ..Default::default() };
        assert!(matches!(h.act(&obs, &mut p, &mut rng), Err(LearnError::Uncovered { .. })));
    }
}
