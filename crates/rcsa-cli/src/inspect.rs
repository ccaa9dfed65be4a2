//! `rcsa inspect`: what a data file holds, each UFF dataset with its type and key values, or a
//! modal-data JSON file's nodes and modes, as text or JSON.

use std::path::PathBuf;

use anyhow::Result;
use rcsa_core::c64;

use crate::commands::name;
use crate::{say, BadInput};

/// Arguments of `rcsa inspect`.
#[derive(Debug, clap::Args)]
pub struct InspectArgs {
    /// A UFF/UNV file, or an `rcsa-modal-1` JSON file.
    pub file: PathBuf,
    /// Print JSON (for UFF, one object per dataset, as `../shared/data/uff/expected.json`).
    #[arg(long)]
    pub json: bool,
}

/// `rcsa inspect`.
pub fn inspect(args: &InspectArgs) -> Result<()> {
    let (file, json) = (args.file.as_path(), args.json);
    let f = name(file);
    if file.extension().and_then(|e| e.to_str()) == Some("json") {
        let stem = file.file_stem().and_then(|s| s.to_str()).unwrap_or("model");
        let d = rcsa_io::read_modal_json(file, stem, 0.0).map_err(|e| BadInput(e.to_string()))?;
        let m = &d.model;
        let hz: Vec<f64> = m.omega().iter().map(|w| w / (2.0 * std::f64::consts::PI)).collect();
        if json {
            let v = serde_json::json!({
                "format": rcsa_io::FORMAT,
                "nodes": d.nodes.len(),
                "dofs": m.dofs().len(),
                "modes": m.nmodes(),
                "frequencies_hz": hz,
                "rigid_modes": m.rigid_mode_count(),
            });
            say!("{}", serde_json::to_string_pretty(&v)?);
        } else {
            say!(
                "{f}: {} modal data, {} nodes, {} DOFs, {} modes ({} rigid-body), {:.2}–{:.2} Hz",
                rcsa_io::FORMAT,
                d.nodes.len(),
                m.dofs().len(),
                m.nmodes(),
                m.rigid_mode_count(),
                hz.first().copied().unwrap_or(0.0),
                hz.last().copied().unwrap_or(0.0)
            );
        }
        return Ok(());
    }
    if file
        .extension()
        .and_then(|e| e.to_str())
        .is_some_and(|e| e.eq_ignore_ascii_case("csv"))
    {
        let d = rcsa_io::read_frf_matrix(file).map_err(|e| BadInput(e.to_string()))?;
        let hz = d.frf.grid().hz();
        let n = d.frf.outputs().len();
        let direct = (0..n).filter(|&i| d.measured[i * n + i]).count();
        let dofs: Vec<String> = d.frf.outputs().iter().map(|x| x.to_string()).collect();
        if json {
            let v = serde_json::json!({
                "format": "frf-csv",
                "dofs": dofs,
                "lines": hz.len(),
                "start_hz": hz[0],
                "stop_hz": hz[hz.len() - 1],
                "pairs_measured": d.measured_count(),
                "direct": direct,
            });
            say!("{}", serde_json::to_string_pretty(&v)?);
        } else {
            say!(
                "{f}: FRF CSV, {n} DOFs ({}), {} lines {:.3}–{:.3} Hz, {} of {} entries measured (reciprocals \
                 included), {direct} direct",
                dofs.join(" "),
                hz.len(),
                hz[0],
                hz[hz.len() - 1],
                d.measured_count(),
                n * n
            );
        }
        return Ok(());
    }
    let sets = rcsa_io::read_uff(file).map_err(|e| BadInput(e.to_string()))?;
    if sets.is_empty() {
        return Err(BadInput(format!(
            "{f}: no UFF dataset found (no `-1` delimiter line); not a UFF file?"
        ))
        .into());
    }
    if json {
        let v: Vec<serde_json::Value> = sets.iter().map(describe).collect();
        say!("{}", serde_json::to_string_pretty(&v)?);
        return Ok(());
    }
    say!("{f}: {} datasets", sets.len());
    for d in &sets {
        say!("  line {:>7}: {}", d.line, describe_text(d));
    }
    Ok(())
}

/// A complex value as JSON: a number when real data, else [re, im].
fn complex_json(z: c64, complex: bool) -> serde_json::Value {
    if complex {
        serde_json::json!([z.re, z.im])
    } else {
        serde_json::json!(z.re)
    }
}

/// One UFF dataset in the shape of `../shared/data/uff/expected.json`.
fn describe(d: &rcsa_io::uff::Dataset) -> serde_json::Value {
    use rcsa_io::uff::DatasetData;
    use serde_json::json;
    match &d.data {
        DatasetData::Nodes(n) => json!({
            "type": d.kind,
            "nodes": n.len(),
            "first_node": n.first().map(|x| x.label),
            "first_xyz": n.first().map(|x| x.xyz),
        }),
        DatasetData::DataAtNodes(m) => {
            let complex = m.data_type == 5;
            let mut v = json!({
                "type": 55,
                "nodes": m.nodes.len(),
                "analysis_type": m.analysis_type,
                "data_ch": m.data_characteristic,
                "first_node": m.nodes.first().map(|x| x.label),
                "first_r1": m.nodes.iter().take(3).filter_map(|x| x.values.first()).map(|&z| complex_json(z, complex)).collect::<Vec<_>>(),
            });
            if m.analysis_type == 2 {
                v["freq"] = json!(m.frequency_hz);
                v["modal_m"] = json!(m.modal_mass);
                v["modal_damp_vis"] = json!(m.viscous_damping);
                v["modal_damp_his"] = json!(m.hysteretic_damping);
            }
            if let Some(l) = m.eigenvalue {
                v["eig"] = json!([l.re, l.im]);
            }
            v
        }
        DatasetData::AnalysisData(a) => json!({
            "type": 2414,
            "nodes": a.nodes.len(),
            "analysis_type": a.analysis_type,
            "data_characteristic": a.data_characteristic,
            "record12_field2": a.record12.get(1),
        }),
        DatasetData::Function(f) => {
            let complex = f.ordinate_type == 5 || f.ordinate_type == 6;
            json!({
                "type": 58,
                "points": f.ordinate.len(),
                "func_type": f.function_type,
                "rsp_node": f.response.0,
                "rsp_dir": f.response.1,
                "ref_node": f.reference.0,
                "ref_dir": f.reference.1,
                "x_first": f.abscissa.iter().take(2).collect::<Vec<_>>(),
                "data_first": f.ordinate.iter().take(3).map(|&z| complex_json(z, complex)).collect::<Vec<_>>(),
            })
        }
        DatasetData::Units {
            length,
            force,
            temperature,
        } => json!({
            "type": 164,
            "length_factor": length,
            "force_factor": force,
            "temperature_factor": temperature,
        }),
        DatasetData::Skipped => json!({ "type": d.kind }),
    }
}

fn describe_text(d: &rcsa_io::uff::Dataset) -> String {
    use rcsa_io::uff::DatasetData;
    match &d.data {
        DatasetData::Nodes(n) => match n.first() {
            Some(x) => format!(
                "dataset {} (nodes): {} nodes, first {} at ({}, {}, {})",
                d.kind,
                n.len(),
                x.label,
                x.xyz[0],
                x.xyz[1],
                x.xyz[2]
            ),
            None => format!("dataset {} (nodes): empty", d.kind),
        },
        DatasetData::DataAtNodes(m) => match (m.frequency_hz, m.eigenvalue) {
            (Some(f), _) => format!(
                "dataset 55 (normal mode {}): {f} Hz, modal mass {}, damping {} viscous / {} hysteretic, {} nodes × {} values",
                m.mode.unwrap_or(0),
                m.modal_mass.unwrap_or(f64::NAN),
                m.viscous_damping.unwrap_or(f64::NAN),
                m.hysteretic_damping.unwrap_or(f64::NAN),
                m.nodes.len(),
                m.nodes.first().map_or(0, |x| x.values.len())
            ),
            (None, Some(l)) => format!(
                "dataset 55 (complex mode {}): eigenvalue {} {:+}i, {} nodes",
                m.mode.unwrap_or(0),
                l.re,
                l.im,
                m.nodes.len()
            ),
            _ => format!("dataset 55 (analysis type {}): {} nodes", m.analysis_type, m.nodes.len()),
        },
        DatasetData::AnalysisData(a) => format!(
            "dataset 2414 (analysis type {}): {} nodes, record 12 field 2 = {}",
            a.analysis_type,
            a.nodes.len(),
            a.record12.get(1).copied().unwrap_or(f64::NAN)
        ),
        DatasetData::Function(f) => format!(
            "dataset 58{} (function type {}): {} points from {} step {}, response {}:{}, reference {}:{}",
            if f.binary { "b" } else { "" },
            f.function_type,
            f.ordinate.len(),
            f.abscissa.first().copied().unwrap_or(f64::NAN),
            // The difference of two stored abscissae carries their rounding (…199999999997).
            rounded_to_12_digits(if f.abscissa.len() > 1 { f.abscissa[1] - f.abscissa[0] } else { 0.0 }),
            f.response.0,
            f.response.1,
            f.reference.0,
            f.reference.1
        ),
        DatasetData::Units { length, force, temperature } => format!(
            "dataset 164 (units): SI = value / factor; length {length}, force {force}, temperature {temperature}"
        ),
        DatasetData::Skipped => format!("dataset {} (skipped)", d.kind),
    }
}

/// `v` rounded to 12 significant digits, so that it prints in its shortest form.
fn rounded_to_12_digits(v: f64) -> f64 {
    format!("{v:.11e}").parse().unwrap_or(v)
}
