//! Fuzz target: the UFF reader must return a result or an error for any bytes, never panic,
//! hang or allocate without bound.
#![no_main]

use libfuzzer_sys::fuzz_target;

fuzz_target!(|data: &[u8]| {
    let _ = rcsa_io::parse_uff(data, "fuzz.uff");
});
