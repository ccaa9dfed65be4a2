//! Bounded mutation test of the UFF reader over the real sample files: truncations, byte
//! flips, deleted and duplicated lines, and absurd counts and sizes written into header fields.
//! Every mutant must give a result or an error naming the file, never a panic, and must finish
//! promptly (the reader never sizes an allocation from a count in the file, so a count of 10¹²
//! cannot make it reserve memory). Deterministic: the same mutants every run.

mod common;
mod mutants;

use std::path::PathBuf;
use std::time::{Duration, Instant};

use rcsa_io::uff::parse_uff;

use mutants::mutants;

#[test]
fn mutated_sample_files_never_panic_or_hang() {
    let Some(dir) = common::shared_uff() else { return };
    let mut seed = 0x5eed_2026u64;
    let mut total = 0;
    let mut errors = 0;
    let mut files: Vec<PathBuf> = std::fs::read_dir(&dir)
        .unwrap()
        .map(|e| e.unwrap().path())
        .filter(|p| p.extension().and_then(|e| e.to_str()) == Some("uff"))
        .collect();
    files.sort();
    for path in files {
        let bytes = std::fs::read(&path).unwrap();
        // The two 1 MB time histories are cut to their first 64 kB to bound the test's time
        // (their structure is one dataset; the cut still ends mid-data).
        let bytes = &bytes[..bytes.len().min(64 * 1024)];
        let name = path.file_name().unwrap().to_string_lossy().to_string();
        for (what, m) in mutants(bytes, &mut seed) {
            let started = Instant::now();
            let result = std::panic::catch_unwind(|| parse_uff(&m, &name));
            let took = started.elapsed();
            match result {
                Err(_) => panic!("{name}, {what}: the reader panicked"),
                Ok(Err(e)) => {
                    errors += 1;
                    assert!(
                        e.to_string().starts_with(&name),
                        "{name}, {what}: error does not name the file: {e}"
                    );
                }
                Ok(Ok(_)) => {}
            }
            // A hang shows as a mutant taking seconds where the original takes milliseconds.
            assert!(took < Duration::from_secs(5), "{name}, {what}: took {took:?}");
            total += 1;
        }
    }
    eprintln!("{total} mutants, {errors} rejected with an error, none panicked");
    assert!(total > 2000 && errors > 100, "{total} mutants, {errors} errors");
}
