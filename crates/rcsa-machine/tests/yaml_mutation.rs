//! Bounded mutation test of the machine loader (parse and validate) over the bundled machines and
//! the `rcsa init` starter: the readers' shared mutants (truncations, byte flips, deleted and
//! duplicated lines, absurd integers) and, per number of the file, the values that broke
//! earlier versions (1e300, -1, .nan, 0). Every mutant must load or give errors that name the
//! file, never panic, and finish promptly. Deterministic: a fixed seed, the same mutants every
//! run (`RCSA_MUTATION_SEED` explores others).

#[path = "../../rcsa-io/tests/mutants/mod.rs"]
mod mutants;

use std::path::Path;
use std::time::{Duration, Instant};

use rcsa_machine::{load_machine, MachineError};

/// Each number token of the text replaced in turn by each absurd value (every `step`-th one).
fn number_mutants(text: &str, step: usize) -> Vec<(String, String)> {
    let mut out = Vec::new();
    let is_number = |t: &str| !t.is_empty() && t.parse::<f64>().is_ok();
    let mut count = 0;
    for (i, line) in text.lines().enumerate() {
        if line.trim_start().starts_with('#') {
            continue;
        }
        for tok in line.split(|c: char| c.is_whitespace() || ",[]{}:".contains(c)) {
            if !is_number(tok) {
                continue;
            }
            count += 1;
            if count % step != 0 {
                continue;
            }
            for absurd in ["1e300", "-1", ".nan", "0"] {
                let mutated: String = text
                    .lines()
                    .enumerate()
                    .map(|(j, l)| {
                        if j == i {
                            l.replacen(tok, absurd, 1)
                        } else {
                            l.to_string()
                        }
                    })
                    .collect::<Vec<_>>()
                    .join("\n");
                out.push((format!("line {} `{tok}` → {absurd}", i + 1), mutated));
            }
        }
    }
    out
}

#[test]
fn mutated_machine_files_never_panic_or_hang() {
    let root = Path::new(env!("CARGO_MANIFEST_DIR")).join("../..");
    let files = [
        root.join("examples/machines/three_axis_column.yaml"),
        root.join("examples/machines/five_axis_trunnion.yaml"),
        root.join("examples/machines/gantry.yaml"),
        root.join("crates/rcsa-cli/src/starter.yaml"),
    ];
    let mut seed = std::env::var("RCSA_MUTATION_SEED")
        .ok()
        .and_then(|s| s.parse().ok())
        .unwrap_or(0x7a31_2026u64);
    let (mut total, mut refused) = (0, 0);
    for path in files {
        let text = std::fs::read_to_string(&path).unwrap();
        let name = path.file_name().unwrap().to_string_lossy().to_string();
        let mut all: Vec<(String, String)> = mutants::mutants(text.as_bytes(), &mut seed)
            .into_iter()
            .map(|(what, b)| (what, String::from_utf8_lossy(&b).into_owned()))
            .collect();
        all.extend(number_mutants(&text, 3));
        for (what, m) in all {
            let started = Instant::now();
            let result = std::panic::catch_unwind(|| load_machine(&m, &name));
            let took = started.elapsed();
            match result {
                Err(_) => panic!("{name}, {what}: the loader panicked"),
                Ok(Err(e)) => {
                    refused += 1;
                    let text = e.to_string();
                    let named = match &e {
                        MachineError::Invalid(problems) => problems.iter().all(|p| p.file == name),
                        _ => text.contains(&name),
                    };
                    assert!(named, "{name}, {what}: error does not name the file: {text}");
                }
                Ok(Ok(_)) => {}
            }
            assert!(took < Duration::from_secs(5), "{name}, {what}: took {took:?}");
            total += 1;
        }
    }
    eprintln!("{total} mutants, {refused} refused with errors, none panicked");
    assert!(total > 1500 && refused > 500, "{total} mutants, {refused} refused");
}
