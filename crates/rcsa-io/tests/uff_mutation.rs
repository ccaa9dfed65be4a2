//! Bounded mutation test of the UFF reader over the real sample files: truncations, byte
//! flips, deleted and duplicated lines, and absurd counts and sizes written into header fields.
//! Every mutant must give a result or an error naming the file, never a panic, and must finish
//! promptly (the reader never sizes an allocation from a count in the file, so a count of 10¹²
//! cannot make it reserve memory). Deterministic: the same mutants every run.

mod common;

use std::path::PathBuf;
use std::time::{Duration, Instant};

use rcsa_io::uff::parse_uff;

fn lcg(seed: &mut u64) -> u64 {
    *seed = seed.wrapping_mul(6364136223846793005).wrapping_add(1442695040888963407);
    *seed >> 17
}

/// Mutants of one file.
fn mutants(bytes: &[u8], seed: &mut u64) -> Vec<(String, Vec<u8>)> {
    let n = bytes.len();
    let mut out = Vec::new();
    for k in 1..=24 {
        let cut = n * k / 25;
        out.push((format!("truncated at {cut}"), bytes[..cut].to_vec()));
    }
    for _ in 0..120 {
        let at = (lcg(seed) as usize) % n;
        let mut b = bytes.to_vec();
        b[at] = (lcg(seed) & 0xff) as u8;
        out.push((format!("byte {at} flipped"), b));
    }
    let lines: Vec<&[u8]> = bytes.split(|&c| c == b'\n').collect();
    for _ in 0..30 {
        let at = (lcg(seed) as usize) % lines.len();
        let mut deleted: Vec<&[u8]> = lines.clone();
        deleted.remove(at);
        out.push((format!("line {} deleted", at + 1), deleted.join(&b'\n')));
        let mut doubled = lines.clone();
        doubled.insert(at, lines[at]);
        out.push((format!("line {} duplicated", at + 1), doubled.join(&b'\n')));
    }
    // Absurd numbers in place of integer fields of the first lines of every dataset (counts,
    // sizes, types, node labels).
    for absurd in ["999999999999", "-999999999", "18446744073709551616", "0"] {
        for (i, l) in lines.iter().enumerate().take(400) {
            let text = String::from_utf8_lossy(l);
            let Some(tok) = text.split_whitespace().find(|t| t.parse::<i64>().is_ok() && *t != "-1") else {
                continue;
            };
            if !lcg(seed).is_multiple_of(4) {
                continue;
            }
            let mut m = lines.clone();
            let replaced = text.replacen(tok, absurd, 1).into_bytes();
            m[i] = &replaced;
            out.push((format!("line {} field `{tok}` → {absurd}", i + 1), m.join(&b'\n')));
        }
    }
    out
}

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
