//! A one-mode UFF file cut from the shared sample `2411_and_2414.uff`, for record-level mutants
//! (shared by rcsa-io's record tests and the CLI's; each includes it by path).
#![allow(dead_code)]

use std::path::Path;

/// The first 2411 and first 2414 datasets (a one-mode file) of `dir`'s sample
/// `2411_and_2414.uff`, as lines.
pub fn one_mode_file(dir: &Path) -> Vec<String> {
    let text = std::fs::read_to_string(dir.join("2411_and_2414.uff")).unwrap();
    let lines: Vec<String> = text.lines().map(str::to_string).collect();
    let delimiters: Vec<usize> = (0..lines.len()).filter(|&i| lines[i].trim() == "-1").collect();
    // Delimiter pairs: [open, close] of each dataset.
    let mut keep = Vec::new();
    let mut seen = (false, false);
    for pair in delimiters.chunks(2) {
        let [open, close] = pair else { break };
        let kind = lines[open + 1].trim();
        let wanted = match kind {
            "2411" if !seen.0 => {
                seen.0 = true;
                true
            }
            "2414" if !seen.1 => {
                seen.1 = true;
                true
            }
            _ => false,
        };
        if wanted {
            keep.extend_from_slice(&lines[*open..=*close]);
        }
    }
    assert!(seen.0 && seen.1, "the sample has a 2411 and a 2414 dataset");
    keep
}

/// The 1-based line of the 2414 dataset's label line of node `label`.
pub fn node_line(lines: &[String], label: &str) -> usize {
    let start = lines.iter().position(|l| l.trim() == "2414").unwrap();
    start + 14 + lines[start + 14..].iter().position(|l| l.trim() == label).unwrap() + 1
}
