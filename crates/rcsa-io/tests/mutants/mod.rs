//! Deterministic mutants of a text file, shared by the readers' mutation tests: truncations,
//! byte flips, deleted and duplicated lines, and absurd numbers in place of integer fields.

fn lcg(seed: &mut u64) -> u64 {
    *seed = seed.wrapping_mul(6364136223846793005).wrapping_add(1442695040888963407);
    *seed >> 17
}

/// Mutants of one file, each with what was done to it.
pub fn mutants(bytes: &[u8], seed: &mut u64) -> Vec<(String, Vec<u8>)> {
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
    // Absurd numbers in place of integer fields of the first lines (counts, sizes, types, node
    // labels, rows), fields split at blanks and commas.
    for absurd in ["999999999999", "-999999999", "18446744073709551616", "0"] {
        for (i, l) in lines.iter().enumerate().take(400) {
            let text = String::from_utf8_lossy(l);
            let Some(tok) = text
                .split(|c: char| c.is_whitespace() || c == ',')
                .find(|t| t.parse::<i64>().is_ok() && *t != "-1")
            else {
                continue;
            };
            // Every line of a small file; a quarter of a large one's.
            if lines.len() > 100 && !lcg(seed).is_multiple_of(4) {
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
