//! Your own problem through the whole pipeline: an environment written
//! outside the library, its own options and OOIs, trained by ooi's runner.
//!
//! **The lamp corridor.** A lamp at the west end of a corridor shows red or
//! green, seen only there. At the east end are two doors: the red door pays
//! +10 if the lamp was red, the green door if it was green; the wrong door
//! pays −10; both end the episode. Every step costs 0.1. A memoryless policy
//! sees only "door" at the east end, so it cannot do better than a coin
//! (0 on average, minus the walk).
//!
//! **Options.** `walk-red` and `walk-green` walk east and end at the doors
//! (the same policy: they differ only in their name), `open-red` and
//! `open-green` open their door. With OOIs, `open-red` may only follow
//! `walk-red` and `open-green` only `walk-green`: the option that just ended
//! carries the lamp's colour, as in the paper's object gathering. The
//! optimum is 10 − 0.1 · (length − 1) − 0.1, against 0 − the same without
//! OOIs.
//!
//! ```sh
//! cargo run --release --example lamp_corridor            # trains into results/lamp-corridor
//! cargo run --release -- plot results/lamp-corridor       # the stock `ooi` reads it
//! cargo run --release -- explain results/lamp-corridor --agent ooi
//! cargo run --release --example lamp_corridor -- explain results/lamp-corridor --agent ooi
//! ```
//!
//! With arguments it is the whole `ooi` command line, over the built-in
//! environments and this one (`ooi::cli::main_with`).

use ooi::env::{EnvError, Observation, Step};
use ooi::experiment::{self, RunOptions};
use ooi::options::{InitiationSet, OptionDef, OptionPolicy, OptionSet, Termination};
use ooi::task::{parse_params, Task, TaskKinds};
use ooi::{Environment, Experiment, Rng};
use rand::Rng as _;
use std::process::ExitCode;
use std::sync::Arc;

/// The corridor's parameters: `[environment] kind = "lamp-corridor"`.
#[derive(Clone, Copy, Debug, serde::Deserialize)]
#[serde(deny_unknown_fields, default)]
struct Corridor {
    /// Cells from the lamp to the doors, both included.
    length: usize,
    /// Steps before the episode is truncated.
    max_steps: usize,
}

impl Default for Corridor {
    fn default() -> Corridor {
        Corridor { length: 5, max_steps: 100 }
    }
}

// Observations and actions, by index.
const RED_LAMP: usize = 0;
const GREEN_LAMP: usize = 1;
const HALL: usize = 2;
const DOORS: usize = 3;
const EAST: usize = 0;
const WEST: usize = 1;
const OPEN_RED: usize = 2;
const OPEN_GREEN: usize = 3;

/// The environment itself: knows nothing of options.
struct LampCorridor {
    config: Corridor,
    position: usize,
    red: bool,
    t: usize,
    done: bool,
}

impl LampCorridor {
    fn observe(&self, observation: &mut Observation) {
        let x = match self.position {
            0 if self.red => RED_LAMP,
            0 => GREEN_LAMP,
            p if p + 1 == self.config.length => DOORS,
            _ => HALL,
        };
        observation.set_one_hot(x);
    }
}

impl Environment for LampCorridor {
    fn name(&self) -> &'static str {
        "lamp-corridor"
    }
    fn n_features(&self) -> usize {
        4
    }
    fn n_actions(&self) -> usize {
        4
    }
    fn n_observations(&self) -> Option<usize> {
        Some(4)
    }
    fn observation_label(&self, index: usize) -> String {
        ["red-lamp", "green-lamp", "hall", "doors"].get(index).unwrap_or(&"?").to_string()
    }
    fn action_label(&self, action: usize) -> String {
        ["east", "west", "open-red", "open-green"].get(action).unwrap_or(&"?").to_string()
    }
    fn reset(&mut self, rng: &mut Rng, observation: &mut Observation) {
        self.red = rng.random_bool(0.5);
        self.position = 0;
        self.t = 0;
        self.done = false;
        self.observe(observation);
    }
    fn step(&mut self, action: usize, _rng: &mut Rng, observation: &mut Observation) -> Result<Step, EnvError> {
        if action >= 4 {
            return Err(EnvError::ActionOutOfRange { env: "lamp-corridor", action, n_actions: 4 });
        }
        if self.done {
            return Err(EnvError::EpisodeOver { env: "lamp-corridor" });
        }
        self.t += 1;
        let at_doors = self.position + 1 == self.config.length;
        let mut reward = -0.1;
        let mut terminated = false;
        match action {
            EAST => self.position = (self.position + 1).min(self.config.length - 1),
            WEST => self.position = self.position.saturating_sub(1),
            door if at_doors => {
                reward += if (door == OPEN_RED) == self.red { 10.0 } else { -10.0 };
                terminated = true;
            }
            _ => {} // no door to open here
        }
        let truncated = !terminated && self.t >= self.config.max_steps;
        self.done = terminated || truncated;
        self.observe(observation);
        Ok(Step { reward, terminated, truncated })
    }
}

/// The task: the environment factory and the designer's option set.
impl Task for Corridor {
    fn environment(&self) -> Box<dyn Environment> {
        Box::new(LampCorridor { config: *self, position: 0, red: false, t: 0, done: true })
    }
    fn option_set_names(&self) -> Vec<String> {
        vec!["lamp-4".into()]
    }
    fn option_set(&self, name: &str) -> Option<OptionSet> {
        (name == "lamp-4").then(lamp_options)
    }
    fn optimum(&self) -> Option<f32> {
        Some(10.0 - 0.1 * self.length as f32)
    }
}

/// Two walks that end at the doors, two one-step openers, and the OOIs that
/// let each opener follow its own walk only.
fn lamp_options() -> OptionSet {
    let walk = |name: &str| OptionDef {
        name: name.into(),
        policy: OptionPolicy::Fixed(vec![EAST; 4]),
        termination: Termination::Table(vec![false, false, false, true]),
    };
    let open = |name: &str, door: usize| OptionDef {
        name: name.into(),
        policy: OptionPolicy::Fixed(vec![door; 4]),
        termination: Termination::Always,
    };
    let options =
        vec![walk("walk-red"), walk("walk-green"), open("open-red", OPEN_RED), open("open-green", OPEN_GREEN)];
    // Walks may start an episode (or follow an opener, which ends it anyway);
    // each opener only after its walk.
    let initiation = vec![
        InitiationSet::after(4, &[2, 3]),
        InitiationSet::after(4, &[2, 3]),
        InitiationSet { at_start: false, after: vec![true, false, false, false], observations: None },
        InitiationSet { at_start: false, after: vec![false, true, false, false], observations: None },
    ];
    OptionSet::new(4, options, initiation).expect("a consistent set")
}

/// The experiment: the designed OOIs against none, and the same options
/// written as `[[options]]` over the environment's labels.
const EXPERIMENT: &str = r#"
name = "lamp-corridor"
description = "a user's environment: the lamp's colour is carried by the option that just ended"
runs = 4
episodes = 3000
seed = 1

[environment]
kind = "lamp-corridor"
length = 5

[[options]]
name = "walk-a"
policy = { "*" = "east" }
ends = ["doors"]

[[options]]
name = "walk-b"
policy = { "*" = "east" }
ends = ["doors"]

[[options]]
name = "red"
policy = { "*" = "open-red" }
ends = "always"

[[options]]
name = "green"
policy = { "*" = "open-green" }
ends = "always"

[[agents]]
name = "ooi"
options = "lamp-4"

[[agents]]
name = "no-ooi"
options = "lamp-4"
oois = "none"

[[agents]]
name = "file-ooi"
options = ["walk-a", "walk-b", "red", "green"]
start = ["walk-a", "walk-b"]
[agents.after]
walk-a = ["red"]
walk-b = ["green"]
red = ["walk-a", "walk-b"]
green = ["walk-a", "walk-b"]
"#;

fn kinds() -> TaskKinds {
    TaskKinds::built_in().with("lamp-corridor", |params| Ok(Arc::new(parse_params::<Corridor>(params)?)))
}

fn main() -> ExitCode {
    if std::env::args().len() > 1 {
        return ooi::cli::main_with(kinds());
    }
    let exp = match Experiment::parse_with(EXPERIMENT, "examples/lamp_corridor.rs", &kinds()) {
        Ok(exp) => exp,
        Err(e) => {
            eprintln!("error: {e}");
            return ExitCode::from(2);
        }
    };
    for w in &exp.warnings {
        eprintln!("warning: {w}");
    }
    let out = std::path::PathBuf::from("results").join(&exp.name);
    // --resume: running the example again keeps what it trained.
    let options = RunOptions {
        runs: None,
        episodes: None,
        seed: None,
        jobs: 0,
        out: out.clone(),
        agents: None,
        resume: true,
        progress: true,
    };
    match experiment::run(&exp, &options) {
        Ok(summary) => {
            for a in &summary.agents {
                println!("{:<10} final_mean {:>7.3} ± {:.3}", a.name, a.final_mean, a.final_std);
            }
            println!("results in {}: now `ooi plot {0}` or `ooi explain {0} --agent ooi`", out.display());
            ExitCode::SUCCESS
        }
        Err(e) => {
            eprintln!("error: {e}");
            ExitCode::from(2)
        }
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn the_corridor_passes_the_environment_checker() {
        ooi::env::check(Corridor::default().environment().as_mut(), 3).unwrap();
    }

    /// A hand-worked episode: red lamp, walk to the doors, open red.
    #[test]
    fn a_hand_worked_episode() {
        let mut env = LampCorridor { config: Corridor::default(), position: 0, red: true, t: 0, done: false };
        let mut obs = Observation::for_env(&env);
        let mut rng = <Rng as rand::SeedableRng>::seed_from_u64(0);
        let mut total = 0.0;
        for _ in 0..4 {
            total += env.step(EAST, &mut rng, &mut obs).unwrap().reward;
        }
        assert_eq!(obs.index, Some(DOORS));
        let last = env.step(OPEN_RED, &mut rng, &mut obs).unwrap();
        assert!(last.terminated);
        assert!((total + last.reward - 9.5).abs() < 1e-5);
        assert!((Corridor::default().optimum().unwrap() - 9.5).abs() < 1e-6);
    }

    /// Through the runner: OOIs reach the optimum 9.5, no OOIs stay at the
    /// coin's −0.5 (a random door: 0 in expectation, minus the 5 steps).
    #[test]
    fn oois_beat_no_oois_through_the_runner() {
        let exp = Experiment::parse_with(EXPERIMENT, "example", &kinds()).unwrap();
        assert!(exp.warnings.is_empty(), "{:?}", exp.warnings);
        let dir = std::env::temp_dir().join(format!("ooi-lamp-{}", std::process::id()));
        let options = RunOptions {
            runs: Some(2),
            episodes: Some(3000),
            seed: None,
            jobs: 0,
            out: dir.clone(),
            agents: None,
            resume: false,
            progress: false,
        };
        experiment::run(&exp, &options).unwrap();
        // Mean return over episodes 2,000–3,000 of both runs (2,000
        // episodes: a standard error of about 0.2 on a coin's ±10). OOIs
        // reach 8.3–9 by episode 1,600 (measured, 4 runs), the optimum is 9.5.
        let level = |agent: &str| {
            let returns: Vec<f32> = (0..2)
                .flat_map(|k| {
                    let csv = ooi::experiment::results::run_csv(&dir, agent, k);
                    ooi::experiment::results::RunRecord::read(&csv).unwrap().returns[2000..].to_vec()
                })
                .collect();
            returns.iter().sum::<f32>() / returns.len() as f32
        };
        assert!(level("ooi") > 8.0, "ooi {}", level("ooi"));
        assert!(level("file-ooi") > 8.0, "file-ooi {}", level("file-ooi"));
        // Chance is −0.5 (a coin at the doors after the 5-step walk), and a
        // memoryless top level can do no better: the doors look the same.
        assert!(level("no-ooi") < 0.5, "no-ooi {}", level("no-ooi"));
        let text = ooi::explain::explain(&dir, "ooi", 0).unwrap();
        assert!(text.contains("as recorded by the run"), "{text}");
        let text = ooi::explain::explain_with(&dir, "ooi", 0, &kinds()).unwrap();
        assert!(text.contains("walk-red"), "{text}");
        std::fs::remove_dir_all(&dir).unwrap();
    }
}
