//! The experiment loader must return an experiment or an error for any
//! input, never panic or abort: parse and validate the file, then build what
//! a run builds before training (the environment, each agent's option set and
//! learner, one episode's reset) without training.
#![no_main]

use libfuzzer_sys::fuzz_target;

fuzz_target!(|data: &[u8]| {
    if let Ok(text) = std::str::from_utf8(data) {
        ooi_fuzz_loader(text);
    }
});

fn ooi_fuzz_loader(text: &str) {
    let Ok(exp) = ooi::Experiment::parse(text, "fuzz.toml") else { return };
    let env = exp.task.environment();
    for a in 0..exp.agents.len() {
        let (learner, _rng) = ooi::experiment::new_learner(&exp, a, env.as_ref(), 1);
        assert!(learner.actor_params().iter().all(|p| p.is_finite()));
    }
}
