//! Record-level defects of the node datasets, cut from the real sample `2411_and_2414.uff` (one
//! 2411 mesh and 2414 mode shapes, six values per node): a node record short of a value, a
//! node defined twice, a header whose values-per-node count is wrong. Each must be refused,
//! naming the node and the line of the culprit, never read as something else.

mod common;
#[path = "common/one_mode.rs"]
mod one_mode;

use one_mode::node_line;
use rcsa_io::uff::{parse_uff, DatasetData};

/// The cut file, or None where the shared samples are absent.
fn one_mode_file() -> Option<Vec<String>> {
    common::shared_uff().map(|dir| one_mode::one_mode_file(&dir))
}

fn parse(lines: &[String]) -> Result<Vec<rcsa_io::uff::Dataset>, String> {
    parse_uff(format!("{}\n", lines.join("\n")).as_bytes(), "sample.uff").map_err(|e| e.to_string())
}

#[test]
fn the_cut_file_reads_as_one_mode_at_every_node() {
    let Some(lines) = one_mode_file() else { return };
    let data = parse(&lines).unwrap();
    let nodes = data
        .iter()
        .find_map(|d| match &d.data {
            DatasetData::Nodes(n) => Some(n.len()),
            _ => None,
        })
        .unwrap();
    let shape = data
        .iter()
        .find_map(|d| match &d.data {
            DatasetData::AnalysisData(a) => Some(a),
            _ => None,
        })
        .unwrap();
    assert_eq!(shape.nodes.len(), nodes);
    assert!(shape.nodes.iter().all(|n| n.values.len() == 6));
}

#[test]
fn a_node_record_short_of_a_value_is_refused_at_its_node() {
    let Some(mut lines) = one_mode_file() else { return };
    let at = node_line(&lines, "2");
    // Node 2's value line loses its last value: before, node 3's label was read as it.
    let values = &mut lines[at];
    let cut = values.trim_end().rfind(' ').unwrap();
    values.truncate(cut);
    let e = parse(&lines).unwrap_err();
    assert!(
        e.contains(&format!("line {at}, dataset 2414")) && e.contains("node 2 has 5 of its 6 values"),
        "{e}"
    );
}

#[test]
fn a_node_record_with_a_value_too_many_is_refused_at_its_line() {
    let Some(mut lines) = one_mode_file() else { return };
    let at = node_line(&lines, "5");
    lines[at].push_str("  1.00000E+00");
    let e = parse(&lines).unwrap_err();
    assert!(
        e.contains(&format!("line {}, dataset 2414", at + 1))
            && e.contains("node 5 has 7 values where the header says 6"),
        "{e}"
    );
}

#[test]
fn a_wrong_values_per_node_count_is_refused_at_the_first_node() {
    let Some(mut lines) = one_mode_file() else { return };
    let start = lines.iter().position(|l| l.trim() == "2414").unwrap();
    // Record 9's last field: 6 values per node, written as 3.
    let r9 = &mut lines[start + 9];
    assert!(r9.trim_end().ends_with('6'), "{r9}");
    let n = r9.trim_end().len();
    r9.replace_range(n - 1..n, "3");
    let e = parse(&lines).unwrap_err();
    let first = node_line(&lines, "1");
    assert!(
        e.contains(&format!("line {}, dataset 2414", first + 1))
            && e.contains("node 1 has 6 values where the header says 3"),
        "{e}"
    );
}

#[test]
fn a_node_defined_twice_is_refused_naming_both_lines() {
    let Some(mut lines) = one_mode_file() else { return };
    let start = lines.iter().position(|l| l.trim() == "2411").unwrap();
    // Node records are two lines each: the label record starts with the label. Node 2's
    // label becomes 1.
    let second = start + 3;
    let label = lines[second].split_whitespace().next().unwrap().to_string();
    assert_eq!(label, "2", "{}", lines[second]);
    lines[second] = lines[second].replacen("         2", "         1", 1);
    let e = parse(&lines).unwrap_err();
    assert!(
        e.contains(&format!("line {}, dataset 2411", second + 1))
            && e.contains(&format!("node 1 is defined twice (first on line {})", second - 1)),
        "{e}"
    );
}
