//! The FSC reader must return a checked controller or an error, never panic;
//! a controller it returns must reduce without panicking.
#![no_main]

use libfuzzer_sys::fuzz_target;

fuzz_target!(|data: &[u8]| {
    if let Ok(text) = std::str::from_utf8(data) {
        if let Ok(f) = ooi::fsc::Fsc::parse(text) {
            if f.nodes <= 8 && f.n_observations() <= 8 {
                let _ = f.reduce();
            }
        }
    }
});
