//! The `.pomdp` reader must return a model or an error for any input, never
//! panic; a model it returns must have distributions where it promises them.
#![no_main]

use libfuzzer_sys::fuzz_target;

fuzz_target!(|data: &[u8]| {
    if let Ok(text) = std::str::from_utf8(data) {
        if let Ok(m) = ooi::pomdp::Pomdp::parse(text) {
            assert!((m.start.iter().sum::<f64>() - 1.0).abs() < 1e-6);
            for a in 0..m.actions.len() {
                for s in 0..m.states.len() {
                    let t: f64 = m.transitions(s, a).map(|e| e.1).sum();
                    let o: f64 = m.observation_probabilities(a, s).map(|e| e.1).sum();
                    assert!((t - 1.0).abs() < 1e-6 && (o - 1.0).abs() < 1e-6);
                }
            }
        }
    }
});
