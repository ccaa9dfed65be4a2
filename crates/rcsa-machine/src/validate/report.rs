//! The report validation fills: problems and warnings with their YAML path and line, and
//! names looked up with a did-you-mean.

use super::*;

/// Collects problems with their YAML location.
pub(super) struct Report<'a> {
    pub(super) text: &'a str,
    pub(super) file: &'a str,
    pub(super) problems: Vec<Problem>,
    pub(super) warnings: Vec<Problem>,
}

/// A YAML path under construction.
#[derive(Clone)]
pub(super) struct Path(Vec<PathStep>);

#[derive(Clone)]
pub(super) enum PathStep {
    Key(&'static str),
    Index(usize),
}

impl Path {
    pub(super) fn root(key: &'static str) -> Self {
        Path(vec![PathStep::Key(key)])
    }
    pub(super) fn key(&self, k: &'static str) -> Self {
        let mut p = self.clone();
        p.0.push(PathStep::Key(k));
        p
    }
    pub(super) fn index(&self, i: usize) -> Self {
        let mut p = self.clone();
        p.0.push(PathStep::Index(i));
        p
    }
    pub(super) fn display(&self) -> String {
        let mut s = String::new();
        for step in &self.0 {
            match step {
                PathStep::Key(k) if s.is_empty() => s.push_str(k),
                PathStep::Key(k) => {
                    s.push('.');
                    s.push_str(k);
                }
                PathStep::Index(i) => s.push_str(&format!("[{i}]")),
            }
        }
        s
    }
    pub(super) fn steps(&self) -> Vec<Step<'static>> {
        self.0
            .iter()
            .map(|s| match s {
                PathStep::Key(k) => Step::Key(k),
                PathStep::Index(i) => Step::Index(*i),
            })
            .collect()
    }
}

impl Report<'_> {
    pub(super) fn problem(&self, path: &Path, message: impl Into<String>) -> Problem {
        Problem {
            file: self.file.to_string(),
            path: path.display(),
            line: locate(self.text, &path.steps()),
            message: message.into(),
        }
    }

    pub(super) fn add(&mut self, path: &Path, message: impl Into<String>) {
        let p = self.problem(path, message);
        self.problems.push(p);
    }

    pub(super) fn warn(&mut self, path: &Path, message: impl Into<String>) {
        let p = self.problem(path, message);
        self.warnings.push(p);
    }
}

/// Levenshtein distance, for "did you mean" suggestions.
pub(crate) fn distance(a: &str, b: &str) -> usize {
    let b: Vec<char> = b.chars().collect();
    let mut prev: Vec<usize> = (0..=b.len()).collect();
    for (i, ca) in a.chars().enumerate() {
        let mut cur = vec![i + 1; b.len() + 1];
        for (j, &cb) in b.iter().enumerate() {
            cur[j + 1] = (prev[j] + usize::from(ca != cb)).min(prev[j + 1] + 1).min(cur[j] + 1);
        }
        prev = cur;
    }
    prev[b.len()]
}

/// "unknown X `name`" with the closest known name when one is near.
pub(super) fn unknown(kind: &str, name: &str, known: &[&str]) -> String {
    let best = known.iter().min_by_key(|k| distance(name, k));
    match best {
        Some(b) if distance(name, b) <= (name.len().max(b.len()) / 3).max(2) => {
            format!("unknown {kind} `{name}`; did you mean `{b}`?")
        }
        _ if known.is_empty() => format!("unknown {kind} `{name}` (none are defined)"),
        _ => format!("unknown {kind} `{name}`; known: {}", known.join(", ")),
    }
}

pub(super) fn index_names<'a>(
    r: &mut Report<'_>,
    path: &Path,
    kind: &str,
    names: impl Iterator<Item = &'a str>,
) -> HashMap<&'a str, usize> {
    let mut map = HashMap::new();
    for (i, n) in names.enumerate() {
        if n.trim().is_empty() {
            r.add(&path.index(i).key("name"), format!("{kind} name is empty"));
        } else if let Some(first) = map.insert(n, i) {
            r.add(
                &path.index(i).key("name"),
                format!("duplicate {kind} name `{n}` (first at index {first})"),
            );
            map.insert(n, first);
        }
    }
    map
}
