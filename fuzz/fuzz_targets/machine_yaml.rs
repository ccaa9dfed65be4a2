//! Fuzz target: parsing and validating a machine description must return a machine or an
//! error for any text, never panic.
#![no_main]

use libfuzzer_sys::fuzz_target;

fuzz_target!(|data: &[u8]| {
    if let Ok(text) = std::str::from_utf8(data) {
        let _ = rcsa_machine::load_machine(text, "fuzz.yaml");
    }
});
