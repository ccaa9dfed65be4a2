//! Reading a machine description: the one place serde_yaml is called, and a locator that maps
//! YAML paths back to lines so validation errors can point at the text.

use crate::error::{MachineError, Result};
use crate::schema::MachineFile;

/// Parses YAML text into the schema types. `file` names the source in errors.
///
/// serde_yaml's message is kept and made plainer where it is known to mislead: a tab in the
/// indentation is named as such, a flow collection (`{`, `[`) left open on its line is pointed
/// at (YAML reads on into the next lines and fails there), and an unknown field gets the
/// nearest expected one as a suggestion.
pub fn parse_machine(text: &str, file: &str) -> Result<MachineFile> {
    serde_yaml::from_str(text).map_err(|e| {
        let (mut line, mut column) = e.location().map_or((0, 0), |l| (l.line(), l.column()));
        let mut message = e.to_string();
        if let Some(suggestion) = suggest_field(&message) {
            message = format!("{message}; did you mean `{suggestion}`?");
        }
        if let Some((l, c)) = tab_indent(text) {
            (line, column) = (l, c);
            message = format!("a tab in the indentation: YAML indents with spaces only (serde_yaml: {message})");
        } else if let Some((l, open)) = unclosed_flow(text).filter(|&(l, _)| line == 0 || l <= line) {
            message = format!(
                "`{open}` opened on line {l} is not closed on that line, so what follows was read as part of it (serde_yaml: {message})"
            );
            (line, column) = (l, 0);
        }
        MachineError::Parse {
            file: file.to_string(),
            line,
            column,
            message,
        }
    })
}

/// The first line (1-based) and column whose indentation holds a tab.
fn tab_indent(text: &str) -> Option<(usize, usize)> {
    text.lines().enumerate().find_map(|(i, l)| {
        let indent = &l[..l.len() - l.trim_start().len()];
        indent.find('\t').map(|c| (i + 1, c + 1))
    })
}

/// The first line (1-based) that leaves a `{` or `[` open at its end (outside quotes and
/// comments), with the bracket. The examples write each flow collection on one line.
fn unclosed_flow(text: &str) -> Option<(usize, char)> {
    for (i, l) in text.lines().enumerate() {
        let mut stack = Vec::new();
        let mut quote = None;
        for ch in l.chars() {
            match (quote, ch) {
                (Some(q), c) if c == q => quote = None,
                (Some(_), _) => {}
                (None, '"' | '\'') => quote = Some(ch),
                (None, '#') => break,
                (None, '{' | '[') => stack.push(ch),
                (None, '}' | ']') => {
                    stack.pop();
                }
                _ => {}
            }
        }
        if let Some(&open) = stack.first() {
            return Some((i + 1, open));
        }
    }
    None
}

/// For serde's "unknown field `x`, expected one of `a`, `b`" (or "expected `a`"), the expected
/// field nearest to x, if it is a plausible typo (at most two edits, or a prefix).
fn suggest_field(message: &str) -> Option<String> {
    let rest = message.split("unknown field `").nth(1)?;
    let (given, rest) = rest.split_once('`')?;
    let expected: Vec<&str> = rest.split('`').skip(1).step_by(2).collect();
    let (best, d) = expected
        .iter()
        .map(|&e| (e, crate::validate::distance(given, e)))
        .min_by_key(|&(_, d)| d)?;
    (d <= 2 || best.starts_with(given) || given.starts_with(best)).then(|| best.to_string())
}

/// One step of a YAML path.
#[derive(Debug, Clone, Copy, PartialEq, Eq)]
pub enum Step<'a> {
    /// A mapping key.
    Key(&'a str),
    /// A sequence index.
    Index(usize),
}

/// Finds the 1-based line of a YAML path in block-style YAML (the style of the examples).
/// Flow collections (`[a, b]`) resolve to the line of their key. Returns the deepest line found.
pub fn locate(text: &str, path: &[Step<'_>]) -> Option<usize> {
    let lines: Vec<&str> = text.lines().collect();
    let raw_indent = |l: &str| l.len() - l.trim_start().len();
    let content = |i: usize| {
        let t = lines[i].trim_start();
        !(t.is_empty() || t.starts_with('#'))
    };
    // Search window [start, end): the lines of the value located so far.
    let (mut start, mut end) = (0usize, lines.len());
    let mut found = None;
    for step in path {
        let window: Vec<usize> = (start..end).filter(|&i| content(i)).collect();
        let hit = match step {
            Step::Key(key) => {
                let base = window.iter().map(|&i| item_indent(lines[i])).min();
                window.iter().copied().find(|&i| {
                    Some(item_indent(lines[i])) == base
                        && lines[i]
                            .trim_start()
                            .trim_start_matches("- ")
                            .starts_with(&format!("{key}:"))
                })
            }
            Step::Index(n) => {
                let base = window.iter().map(|&i| raw_indent(lines[i])).min();
                window
                    .iter()
                    .copied()
                    .filter(|&i| Some(raw_indent(lines[i])) == base && lines[i].trim_start().starts_with('-'))
                    .nth(*n)
            }
        };
        let Some(i) = hit else { break };
        found = Some(i + 1);
        // A key's value is the following deeper-indented lines; an item's is its own line (whose
        // first key follows the dash) and the deeper lines after it.
        let (level, first) = match step {
            Step::Key(_) => (item_indent(lines[i]), i + 1),
            Step::Index(_) => (raw_indent(lines[i]), i),
        };
        start = first;
        end = (i + 1..lines.len())
            .find(|&k| content(k) && raw_indent(lines[k]) <= level)
            .unwrap_or(lines.len());
    }
    found
}

/// The steps of a displayed YAML path (`contacts[2].joint.directions[0]`, as [`crate::Problem`]s
/// print them); `None` when the text is not one.
pub fn parse_path(path: &str) -> Option<Vec<Step<'_>>> {
    let mut steps = Vec::new();
    for part in path.split('.') {
        let key_end = part.find('[').unwrap_or(part.len());
        let key = &part[..key_end];
        if key.is_empty() || !key.chars().all(|c| c.is_ascii_alphanumeric() || c == '_') {
            return None;
        }
        steps.push(Step::Key(key));
        let mut rest = &part[key_end..];
        while !rest.is_empty() {
            let (index, after) = rest.strip_prefix('[')?.split_once(']')?;
            steps.push(Step::Index(index.parse().ok()?));
            rest = after;
        }
    }
    Some(steps)
}

/// Indentation of a line's first key, counting a leading "- " as indentation.
fn item_indent(l: &str) -> usize {
    let lead = l.len() - l.trim_start().len();
    let t = l.trim_start();
    if let Some(rest) = t.strip_prefix("- ") {
        lead + 2 + (rest.len() - rest.trim_start().len())
    } else {
        lead
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    const TEXT: &str = "name: m\ncontacts:\n  - name: a\n    joint:\n      directions: [free]\n  - name: b\n    joint:\n      frame: x\n      directions:\n        - rigid\n        - free\n";

    #[test]
    fn locates_keys_and_indices() {
        use Step::*;
        assert_eq!(locate(TEXT, &[Key("name")]), Some(1));
        assert_eq!(locate(TEXT, &[Key("contacts"), Index(1)]), Some(6));
        assert_eq!(locate(TEXT, &[Key("contacts"), Index(1), Key("name")]), Some(6));
        assert_eq!(
            locate(TEXT, &[Key("contacts"), Index(0), Key("joint"), Key("directions")]),
            Some(5)
        );
        assert_eq!(
            locate(
                TEXT,
                &[Key("contacts"), Index(1), Key("joint"), Key("directions"), Index(1)]
            ),
            Some(11)
        );
        // A path that runs out resolves to its deepest located ancestor.
        assert_eq!(
            locate(TEXT, &[Key("contacts"), Index(0), Key("joint"), Key("nothing")]),
            Some(4)
        );
    }

    #[test]
    fn displayed_paths_parse_back_into_steps() {
        use Step::*;
        assert_eq!(
            parse_path("contacts[1].joint.directions[0]"),
            Some(vec![
                Key("contacts"),
                Index(1),
                Key("joint"),
                Key("directions"),
                Index(0)
            ])
        );
        assert_eq!(parse_path("stages"), Some(vec![Key("stages")]));
        assert_eq!(
            parse_path("a[1][2].b_c"),
            Some(vec![Key("a"), Index(1), Index(2), Key("b_c")])
        );
        for not_a_path in ["", "a..b", "a[x]", "a[1", "[1]", "a b", "a.[1]"] {
            assert_eq!(parse_path(not_a_path), None, "{not_a_path}");
        }
        let located = parse_path("contacts[1].joint.directions[1]").and_then(|p| locate(TEXT, &p));
        assert_eq!(located, Some(11));
    }

    #[test]
    fn parse_errors_carry_line_and_column() {
        let e = parse_machine(
            "name: m\nfrequency: {start_hz: 1, stop_hz: 2, lines: 3, bogus: 1}\n",
            "m.yaml",
        )
        .unwrap_err();
        let msg = e.to_string();
        assert!(msg.starts_with("m.yaml:2:"), "{msg}");
        assert!(msg.contains("bogus"), "{msg}");
    }
}
