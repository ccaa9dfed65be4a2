//! The UFF reader on the real sample files in `../shared/data/uff/` (written by Simcenter
//! Testlab, NX, Oros, PAK and pyuff), checked dataset by dataset against `expected.json`, which
//! an independent reader (pyuff 2.5.8) produced. Where `../shared` is absent (a user's clone)
//! the test says so and passes; CI sets `RCSA_REQUIRE_SHARED=1` and then absence fails.

mod common;

use rcsa_io::uff::{read_uff, DatasetData};
use serde_json::Value;

/// Relative agreement for values the independent reader printed with ~6 significant digits.
fn close(a: f64, b: f64) -> bool {
    (a - b).abs() <= 1e-5 * b.abs().max(1e-12) || (a - b).abs() <= 1e-12
}

fn num(v: &Value) -> f64 {
    v.as_f64().unwrap_or_else(|| panic!("not a number: {v}"))
}

/// A real or [re, im] expected value against a complex one.
fn same(expected: &Value, re: f64, im: f64) -> bool {
    match expected {
        Value::Array(p) => close(re, num(&p[0])) && close(im, num(&p[1])),
        v => close(re, num(v)) && im == 0.0,
    }
}

#[test]
fn every_sample_file_matches_the_independent_reader() {
    let Some(dir) = common::shared_uff() else { return };
    let expected: Value = serde_json::from_str(&std::fs::read_to_string(dir.join("expected.json")).unwrap()).unwrap();
    let files = expected.as_object().unwrap();
    assert!(files.len() >= 13);
    for (name, sets) in files {
        let got = read_uff(&dir.join(name)).unwrap_or_else(|e| panic!("{name}: {e}"));
        let sets = sets.as_array().unwrap();
        let kinds: Vec<u32> = got.iter().map(|d| d.kind).collect();
        let want: Vec<u64> = sets.iter().map(|s| s["type"].as_u64().unwrap()).collect();
        assert_eq!(
            kinds.iter().map(|&k| k as u64).collect::<Vec<_>>(),
            want,
            "{name}: dataset types"
        );
        for (k, (d, e)) in got.iter().zip(sets).enumerate() {
            let at = format!("{name}, dataset {k} (type {}, line {})", d.kind, d.line);
            match &d.data {
                DatasetData::Nodes(nodes) => {
                    assert_eq!(nodes.len() as u64, e["nodes"].as_u64().unwrap(), "{at}: node count");
                    assert_eq!(nodes[0].label, e["first_node"].as_i64().unwrap(), "{at}");
                    for a in 0..3 {
                        assert!(
                            close(nodes[0].xyz[a], num(&e["first_xyz"][a])),
                            "{at}: {:?}",
                            nodes[0].xyz
                        );
                    }
                }
                DatasetData::DataAtNodes(m) => {
                    assert_eq!(m.nodes.len() as u64, e["nodes"].as_u64().unwrap(), "{at}: node count");
                    assert_eq!(m.analysis_type, e["analysis_type"].as_i64().unwrap(), "{at}");
                    assert_eq!(m.data_characteristic, e["data_ch"].as_i64().unwrap(), "{at}");
                    assert_eq!(m.nodes[0].label, e["first_node"].as_i64().unwrap(), "{at}");
                    if let Some(f) = e.get("freq") {
                        assert!(
                            close(m.frequency_hz.unwrap(), num(f)),
                            "{at}: frequency {:?}",
                            m.frequency_hz
                        );
                        assert!(close(m.modal_mass.unwrap(), num(&e["modal_m"])), "{at}");
                        assert!(close(m.viscous_damping.unwrap(), num(&e["modal_damp_vis"])), "{at}");
                        assert!(close(m.hysteretic_damping.unwrap(), num(&e["modal_damp_his"])), "{at}");
                    }
                    if let Some(eig) = e.get("eig") {
                        let l = m.eigenvalue.unwrap();
                        assert!(close(l.re, num(&eig[0])) && close(l.im, num(&eig[1])), "{at}: {l}");
                    }
                    // first_r1: the first DOF's values over the first nodes.
                    for (i, v) in e["first_r1"].as_array().unwrap().iter().enumerate() {
                        let z = m.nodes[i].values[0];
                        assert!(same(v, z.re, z.im), "{at}: node {i} r1 = {z} vs {v}");
                    }
                }
                DatasetData::AnalysisData(a) => {
                    assert_eq!(a.nodes.len() as u64, e["nodes"].as_u64().unwrap(), "{at}: node count");
                    assert_eq!(a.analysis_type, e["analysis_type"].as_i64().unwrap(), "{at}");
                    assert_eq!(
                        a.data_characteristic,
                        e["data_characteristic"].as_i64().unwrap(),
                        "{at}"
                    );
                    assert!(
                        close(a.record12[1], num(&e["record12_field2"])),
                        "{at}: {:?}",
                        &a.record12[..2]
                    );
                }
                DatasetData::Function(f) => {
                    assert_eq!(
                        f.ordinate.len() as u64,
                        e["points"].as_u64().unwrap(),
                        "{at}: point count"
                    );
                    assert_eq!(f.function_type, e["func_type"].as_i64().unwrap(), "{at}");
                    assert_eq!(
                        f.response,
                        (e["rsp_node"].as_i64().unwrap(), e["rsp_dir"].as_i64().unwrap()),
                        "{at}"
                    );
                    assert_eq!(
                        f.reference,
                        (e["ref_node"].as_i64().unwrap(), e["ref_dir"].as_i64().unwrap()),
                        "{at}"
                    );
                    for (i, x) in e["x_first"].as_array().unwrap().iter().enumerate() {
                        assert!(close(f.abscissa[i], num(x)), "{at}: x[{i}] = {} vs {x}", f.abscissa[i]);
                    }
                    for (i, y) in e["data_first"].as_array().unwrap().iter().enumerate() {
                        let z = f.ordinate[i];
                        assert!(same(y, z.re, z.im), "{at}: y[{i}] = {z} vs {y}");
                    }
                }
                DatasetData::Units { length, force, .. } => {
                    // Both samples with a 164 are in millimetres (factor 1000) or SI.
                    assert!([1.0, 1000.0].contains(length) && *force > 0.0, "{at}: {length} {force}");
                }
                DatasetData::Skipped => {}
            }
        }
    }
}

/// Real NX output (nodes in 2411, ten normal modes in 2414) as a substructure model; a file
/// with modes but no node coordinates is refused naming the node.
#[test]
fn real_nx_file_reads_as_a_modal_model() {
    let Some(dir) = common::shared_uff() else { return };
    let d = rcsa_io::read_uff_modal(&dir.join("2411_and_2414.uff"), "plate", 0.02).unwrap();
    assert_eq!(d.nodes.len(), 441);
    assert_eq!(d.model.nmodes(), 10);
    assert_eq!(d.model.dofs().len(), 441 * 6);
    let hz: Vec<f64> = d
        .model
        .omega()
        .iter()
        .map(|w| w / (2.0 * std::f64::consts::PI))
        .collect();
    // record12_field2 of the ten 2414 datasets in expected.json, ascending.
    for (a, b) in hz.iter().zip([
        0.956363, 2.34163, 5.88075, 7.50675, 8.54122, 14.9563, 17.0424, 17.818, 19.7208, 25.7643,
    ]) {
        assert!(close(*a, b), "{a} vs {b}");
    }
    assert!(d.model.zeta().iter().all(|&z| z == 0.02));
    let e = rcsa_io::read_uff_modal(&dir.join("uff55_translation.uff"), "x", 0.02)
        .unwrap_err()
        .to_string();
    assert!(
        e.contains("uff55_translation.uff") && e.contains("node 1") && e.contains("no coordinates"),
        "{e}"
    );
}
