//! The issue-32 rows about UFF node records, through the CLI: a one-mode file cut from the
//! shared sample `2411_and_2414.uff`, with a 2414 row short of a value, a row with a value too
//! many, a wrong values-per-node count, and a 2411 label given twice. `inspect` and `validate`
//! (the file as a substructure's modal data) must refuse each with exit 2, naming the file, the
//! line and the node.

mod common;
#[path = "../../rcsa-io/tests/common/one_mode.rs"]
mod one_mode;

use std::path::Path;

use common::{example, rcsa, scratch, shared_uff, text};
use one_mode::{node_line, one_mode_file};

/// Each mutant: its name, the cut file changed, and what the message must say (1-based lines).
fn mutants(lines: &[String]) -> Vec<(&'static str, Vec<String>, Vec<String>)> {
    let mut out = Vec::new();
    // Node 2's value row loses its last value.
    let mut short = lines.to_vec();
    let at = node_line(lines, "2");
    let cut = short[at].trim_end().rfind(' ').unwrap();
    short[at].truncate(cut);
    out.push((
        "short_row",
        short,
        vec![
            format!("line {at}, dataset 2414"),
            "node 2 has 5 of its 6 values".into(),
        ],
    ));
    // Node 5's value row gains one.
    let mut long = lines.to_vec();
    let at = node_line(lines, "5");
    long[at].push_str("  1.00000E+00");
    out.push((
        "long_row",
        long,
        vec![
            format!("line {}, dataset 2414", at + 1),
            "node 5 has 7 values where the header says 6".into(),
        ],
    ));
    // Record 9 says 3 values per node where there are 6.
    let mut count = lines.to_vec();
    let start = lines.iter().position(|l| l.trim() == "2414").unwrap();
    let n = count[start + 9].trim_end().len();
    assert!(count[start + 9].trim_end().ends_with('6'), "{}", count[start + 9]);
    count[start + 9].replace_range(n - 1..n, "3");
    out.push((
        "wrong_count",
        count,
        vec![
            format!("line {}, dataset 2414", node_line(lines, "1") + 1),
            "node 1 has 6 values where the header says 3".into(),
        ],
    ));
    // Node 2's 2411 label record says 1.
    let mut twice = lines.to_vec();
    let second = lines.iter().position(|l| l.trim() == "2411").unwrap() + 3;
    assert_eq!(twice[second].split_whitespace().next(), Some("2"), "{}", twice[second]);
    twice[second] = twice[second].replacen("         2", "         1", 1);
    out.push((
        "label_twice",
        twice,
        vec![
            format!("line {}, dataset 2411", second + 1),
            format!("node 1 is defined twice (first on line {})", second - 1),
        ],
    ));
    out
}

fn run(dir: &Path, args: &[&str]) -> (Option<i32>, String) {
    let o = rcsa(args, dir);
    let t = text(&o);
    assert!(!t.contains("panicked"), "{args:?}: {t}");
    (o.status.code(), t)
}

#[test]
fn node_record_defects_are_refused_by_inspect_and_validate() {
    let Some(shared) = shared_uff() else { return };
    let lines = one_mode_file(&shared);
    let tmp = scratch("uff-inputs");
    let dir = tmp.path();
    // The intact cut reads: one mode.
    std::fs::write(dir.join("intact.uff"), format!("{}\n", lines.join("\n"))).unwrap();
    let (code, t) = run(dir, &["inspect", "intact.uff"]);
    assert_eq!(code, Some(0), "{t}");
    // A machine whose spindle head takes its modes from the file.
    let three_axis = std::fs::read_to_string(example("three_axis_column.yaml")).unwrap();
    let head = "  - name: spindle_head\n    fe:\n";
    let start = three_axis.find(head).unwrap() + "  - name: spindle_head\n".len();
    let end = start + three_axis[start..].find("    modes:").unwrap();
    for (name, mutant, messages) in mutants(&lines) {
        let file = format!("{name}.uff");
        std::fs::write(dir.join(&file), format!("{}\n", mutant.join("\n"))).unwrap();
        let machine = format!(
            "{}    modal: {{ uff: {file} }}\n{}",
            &three_axis[..start],
            &three_axis[end..]
        );
        std::fs::write(dir.join(format!("{name}.yaml")), machine).unwrap();
        for args in [
            vec!["inspect", file.as_str()],
            vec!["validate", &format!("{name}.yaml")],
        ] {
            let (code, t) = run(dir, &args);
            assert_eq!(code, Some(2), "{name}: {args:?}: {t}");
            assert!(t.contains(&file), "{name}: {args:?}: the file is not named: {t}");
            for m in &messages {
                assert!(t.contains(m.as_str()), "{name}: {args:?}: expected `{m}` in: {t}");
            }
        }
    }
}
