//! Record-level defects of the node datasets, cut from the real sample `2411_and_2414.uff` (one
//! 2411 mesh and 2414 mode shapes, six values per node): a node record short of a value, a
//! node defined twice, a header whose values-per-node count is wrong. Each must be refused,
//! naming the node and the line of the culprit, never read as something else.

mod common;

use rcsa_io::uff::{parse_uff, DatasetData};

/// The sample's first 2411 and first 2414 datasets (a one-mode file), as lines.
fn one_mode_file() -> Option<Vec<String>> {
    let dir = common::shared_uff()?;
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
    Some(keep)
}

fn parse(lines: &[String]) -> Result<Vec<rcsa_io::uff::Dataset>, String> {
    parse_uff(format!("{}\n", lines.join("\n")).as_bytes(), "sample.uff").map_err(|e| e.to_string())
}

/// The 1-based line of the 2414 dataset's label line of node `label`.
fn node_line(lines: &[String], label: &str) -> usize {
    let start = lines.iter().position(|l| l.trim() == "2414").unwrap();
    start + 14 + lines[start + 14..].iter().position(|l| l.trim() == label).unwrap() + 1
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
