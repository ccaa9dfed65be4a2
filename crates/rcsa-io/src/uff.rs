//! Universal File Format (UFF/UNV) reader: datasets 15 and 2411 (nodes), 55 (data at nodes:
//! normal and complex modes), 2414 (analysis data as NX/Simcenter writes it), 58 ASCII and 58b
//! binary (functions at nodal DOFs: FRFs, time histories); every other dataset is recorded by
//! type and skipped. Written by hand: no Rust crate reads UFF.
//!
//! The reader trusts nothing in a file. Counts in headers (a 58's number of values, a 58b's byte
//! count) never size an allocation: values are read from what is actually there, and a 58b's
//! byte count is checked against the bytes left. Numbers are scanned rather than cut at fixed
//! columns, because writers run fixed-width fields together (`4.1E+03-3.1E+03`) and some do not
//! keep the widths at all; text fields (record 6 of a 58) are the exception and are cut at their
//! documented columns. Fortran `D` exponents are accepted. Errors name the file, the 1-based line
//! and the dataset.

use std::path::Path;

use rcsa_core::c64;

use crate::error::{IoError, Result};

/// One node of dataset 15 or 2411.
#[derive(Debug, Clone, PartialEq)]
pub struct UffNode {
    /// Node label.
    pub label: i64,
    /// Coordinates (file units; dataset 164 gives them).
    pub xyz: [f64; 3],
}

/// Values at one node (dataset 55 or 2414): real data have zero imaginary parts.
#[derive(Debug, Clone, PartialEq)]
pub struct NodeValues {
    /// Node label.
    pub label: i64,
    /// The node's data values (3 or 6 DOFs for mode shapes).
    pub values: Vec<c64>,
}

/// Dataset 55: data at nodes.
#[derive(Debug, Clone, PartialEq)]
pub struct DataAtNodes {
    /// Analysis type: 2 normal mode, 3 complex eigenvalue, …
    pub analysis_type: i64,
    /// Data characteristic: 2 three DOFs, 3 six DOFs, …
    pub data_characteristic: i64,
    /// Data type: 2 real, 5 complex.
    pub data_type: i64,
    /// Mode number (normal and complex modes).
    pub mode: Option<i64>,
    /// Natural frequency (Hz) of a normal mode.
    pub frequency_hz: Option<f64>,
    /// Modal mass of a normal mode.
    pub modal_mass: Option<f64>,
    /// Modal viscous damping ratio of a normal mode.
    pub viscous_damping: Option<f64>,
    /// Modal hysteretic damping ratio of a normal mode.
    pub hysteretic_damping: Option<f64>,
    /// Eigenvalue of a complex mode (rad/s).
    pub eigenvalue: Option<c64>,
    /// The real values of record 8 as read.
    pub reals: Vec<f64>,
    /// Values per node.
    pub nodes: Vec<NodeValues>,
}

/// Dataset 2414: analysis data (at nodes).
#[derive(Debug, Clone, PartialEq)]
pub struct AnalysisData {
    /// Analysis type (2 normal mode, …).
    pub analysis_type: i64,
    /// Data characteristic (2 three DOFs, 3 six DOFs, …).
    pub data_characteristic: i64,
    /// Data type (2 real single, 4 real double, 5 complex single, 6 complex double).
    pub data_type: i64,
    /// Record 12, the analysis-specific reals (field 2 is the frequency of a normal mode).
    pub record12: Vec<f64>,
    /// Values per node.
    pub nodes: Vec<NodeValues>,
}

/// Dataset 58 / 58b: a function at nodal DOFs.
#[derive(Debug, Clone, PartialEq)]
pub struct Function {
    /// Function type: 1 time response, 4 frequency response function, …
    pub function_type: i64,
    /// Response node and direction.
    pub response: (i64, i64),
    /// Reference node and direction.
    pub reference: (i64, i64),
    /// Ordinate data type: 2 real single, 4 real double, 5 complex single, 6 complex double.
    pub ordinate_type: i64,
    /// Record 9's specific data type of the ordinate numerator (8 displacement, 11 velocity,
    /// 12 acceleration, …; 0 unknown or absent).
    pub numerator: i64,
    /// Record 10's specific data type of the ordinate denominator (13 excitation force; 0
    /// unknown or absent).
    pub denominator: i64,
    /// Abscissa of every value.
    pub abscissa: Vec<f64>,
    /// Ordinates (real data have zero imaginary parts).
    pub ordinate: Vec<c64>,
    /// Whether the dataset was binary (58b).
    pub binary: bool,
}

/// What a dataset holds.
#[derive(Debug, Clone, PartialEq)]
pub enum DatasetData {
    /// 15 or 2411.
    Nodes(Vec<UffNode>),
    /// 55.
    DataAtNodes(DataAtNodes),
    /// 2414.
    AnalysisData(AnalysisData),
    /// 58 or 58b.
    Function(Function),
    /// 164: unit factors (divide a file value by its factor to get SI).
    Units {
        /// Length factor (1000 for mm).
        length: f64,
        /// Force factor.
        force: f64,
        /// Temperature factor.
        temperature: f64,
    },
    /// Any other type, skipped.
    Skipped,
}

/// One dataset of a file, in file order.
#[derive(Debug, Clone, PartialEq)]
pub struct Dataset {
    /// Dataset type number (58 for 58b).
    pub kind: u32,
    /// 1-based line of the type number.
    pub line: usize,
    /// Content.
    pub data: DatasetData,
}

/// Reads every dataset of a UFF file.
pub fn read_uff(path: &Path) -> Result<Vec<Dataset>> {
    let p = path.display().to_string();
    let bytes = std::fs::read(path).map_err(|source| IoError::File {
        path: p.clone(),
        source,
    })?;
    parse_uff(&bytes, &p)
}

/// A line of the file: its 1-based number and text (CR stripped, non-UTF-8 replaced).
struct Line {
    number: usize,
    text: String,
}

struct Cursor<'a> {
    bytes: &'a [u8],
    pos: usize,
    line: usize,
}

impl<'a> Cursor<'a> {
    fn next_line(&mut self) -> Option<Line> {
        if self.pos >= self.bytes.len() {
            return None;
        }
        let rest = &self.bytes[self.pos..];
        let end = rest.iter().position(|&b| b == b'\n').unwrap_or(rest.len());
        let raw = &rest[..end];
        let raw = raw.strip_suffix(b"\r").unwrap_or(raw);
        self.pos += (end + 1).min(rest.len());
        self.line += 1;
        Some(Line {
            number: self.line,
            text: String::from_utf8_lossy(raw).into_owned(),
        })
    }

    fn take_bytes(&mut self, n: usize) -> Option<&'a [u8]> {
        let out = self.bytes.get(self.pos..self.pos.checked_add(n)?)?;
        self.line += out.iter().filter(|&&b| b == b'\n').count();
        self.pos += n;
        Some(out)
    }
}

fn is_delimiter(text: &str) -> bool {
    text.trim() == "-1"
}

/// Parses UFF content; `path` is used in errors only.
pub fn parse_uff(bytes: &[u8], path: &str) -> Result<Vec<Dataset>> {
    let mut c = Cursor { bytes, pos: 0, line: 0 };
    let mut out = Vec::new();
    let err = |line: usize, kind: &str, message: String| IoError::Invalid {
        path: path.into(),
        location: format!("line {line}, dataset {kind}"),
        message,
    };
    loop {
        // Find the opening delimiter; text before it (or between datasets) is ignored.
        let mut found = false;
        while let Some(l) = c.next_line() {
            if is_delimiter(&l.text) {
                found = true;
                break;
            }
        }
        if !found {
            return Ok(out);
        }
        // The type line; a delimiter right after a delimiter is an empty slot (some writers).
        let header = loop {
            match c.next_line() {
                None => return Ok(out),
                Some(l) if is_delimiter(&l.text) => continue,
                Some(l) if l.text.trim().is_empty() => continue,
                Some(l) => break l,
            }
        };
        let mut fields = header.text.split_whitespace();
        let tag = fields.next().unwrap_or("");
        let binary = tag.ends_with(['b', 'B']);
        let number = tag.trim_end_matches(['b', 'B']);
        let kind: u32 = number
            .parse()
            .map_err(|_| err(header.number, tag, format!("`{tag}` is not a dataset type")))?;
        let tag_s = tag.to_string();
        let mut lines: Vec<Line> = Vec::new();
        if binary {
            let nums: Vec<i64> = fields.filter_map(|f| f.parse().ok()).collect();
            // byte order, float format, ASCII lines following, bytes following.
            let [order, float_format, nascii, nbytes] = match nums.as_slice() {
                [a, b, c2, d, ..] => [*a, *b, *c2, *d],
                _ => {
                    return Err(err(
                        header.number,
                        &tag_s,
                        "binary header needs byte order, float format, line and byte counts".into(),
                    ))
                }
            };
            if float_format != 2 {
                return Err(err(
                    header.number,
                    &tag_s,
                    format!("floating-point format {float_format} is not IEEE 754 (2); only IEEE data are read"),
                ));
            }
            if !(0..=1000).contains(&nascii) {
                return Err(err(
                    header.number,
                    &tag_s,
                    format!("{nascii} header lines is not plausible"),
                ));
            }
            for _ in 0..nascii {
                let l = c
                    .next_line()
                    .ok_or_else(|| err(header.number, &tag_s, "file ends inside the binary header".into()))?;
                lines.push(l);
            }
            let n = usize::try_from(nbytes).map_err(|_| err(header.number, &tag_s, format!("byte count {nbytes}")))?;
            let data = c.take_bytes(n).ok_or_else(|| {
                err(
                    header.number,
                    &tag_s,
                    format!(
                        "header promises {n} bytes of data; the file has {} left",
                        bytes.len() - c.pos
                    ),
                )
            })?;
            // Up to the closing delimiter (the rest of the line after the data, then "-1").
            while let Some(l) = c.next_line() {
                if is_delimiter(&l.text) {
                    break;
                }
            }
            let little = order == 1;
            let f = parse_58(&lines, Some((data, little)), path, header.number)?;
            out.push(Dataset {
                kind,
                line: header.number,
                data: DatasetData::Function(f),
            });
            continue;
        }
        let mut closed = false;
        while let Some(l) = c.next_line() {
            if is_delimiter(&l.text) {
                closed = true;
                break;
            }
            lines.push(l);
        }
        if !closed {
            return Err(err(
                header.number,
                &tag_s,
                "file ends before the dataset's closing -1".into(),
            ));
        }
        let data = match kind {
            15 => DatasetData::Nodes(parse_15(&lines, path)?),
            2411 => DatasetData::Nodes(parse_2411(&lines, path)?),
            55 => DatasetData::DataAtNodes(parse_55(&lines, path, header.number)?),
            2414 => DatasetData::AnalysisData(parse_2414(&lines, path, header.number)?),
            58 => DatasetData::Function(parse_58(&lines, None, path, header.number)?),
            164 => parse_164(&lines, path, header.number)?,
            _ => DatasetData::Skipped,
        };
        out.push(Dataset {
            kind,
            line: header.number,
            data,
        });
    }
}

/// The numbers on a line, split at blanks and at a sign that starts a new field
/// (`4.1E+03-3.1E+03`); Fortran `D` exponents become `E`.
fn reals(line: &Line, path: &str, dataset: &str) -> Result<Vec<f64>> {
    let text = line.text.replace(['D', 'd'], "E");
    let mut tokens: Vec<String> = Vec::new();
    for word in text.split_whitespace() {
        let mut cur = String::new();
        let mut prev: Option<char> = None;
        for ch in word.chars() {
            let starts_new = (ch == '-' || ch == '+') && !cur.is_empty() && !matches!(prev, Some('E') | Some('e'));
            if starts_new {
                tokens.push(std::mem::take(&mut cur));
            }
            cur.push(ch);
            prev = Some(ch);
        }
        if !cur.is_empty() {
            tokens.push(cur);
        }
    }
    tokens
        .iter()
        .map(|t| {
            t.parse::<f64>().map_err(|_| IoError::Invalid {
                path: path.into(),
                location: format!("line {}, dataset {dataset}", line.number),
                message: format!("`{t}` is not a number"),
            })
        })
        .collect()
}

fn ints(line: &Line, path: &str, dataset: &str) -> Result<Vec<i64>> {
    line.text
        .split_whitespace()
        .map(|t| {
            t.parse::<i64>().map_err(|_| IoError::Invalid {
                path: path.into(),
                location: format!("line {}, dataset {dataset}", line.number),
                message: format!("`{t}` is not an integer"),
            })
        })
        .collect()
}

fn need<'l>(lines: &'l [Line], i: usize, path: &str, dataset: &str, after: usize, what: &str) -> Result<&'l Line> {
    lines.get(i).ok_or_else(|| IoError::Invalid {
        path: path.into(),
        location: format!("line {}, dataset {dataset}", lines.last().map_or(after, |l| l.number)),
        message: format!("the dataset ends before {what}"),
    })
}

fn parse_15(lines: &[Line], path: &str) -> Result<Vec<UffNode>> {
    // 4I10, 3E13.5: label, definition and display coordinate systems, colour, x y z.
    lines
        .iter()
        .filter(|l| !l.text.trim().is_empty())
        .map(|l| match reals(l, path, "15")?.as_slice() {
            [label, _, _, _, x, y, z, ..] if label.fract() == 0.0 => Ok(UffNode {
                label: *label as i64,
                xyz: [*x, *y, *z],
            }),
            _ => Err(IoError::Invalid {
                path: path.into(),
                location: format!("line {}, dataset 15", l.number),
                message: "a node line needs a label, two coordinate systems, a colour and three coordinates".into(),
            }),
        })
        .collect()
}

fn parse_2411(lines: &[Line], path: &str) -> Result<Vec<UffNode>> {
    let lines: Vec<&Line> = lines.iter().filter(|l| !l.text.trim().is_empty()).collect();
    let nodes = lines
        .chunks(2)
        .map(|pair| {
            let bad = |l: &Line, m: &str| IoError::Invalid {
                path: path.into(),
                location: format!("line {}, dataset 2411", l.number),
                message: m.into(),
            };
            let [rec1, rec2] = pair else {
                return Err(bad(pair[0], "a node needs two records (label line, coordinate line)"));
            };
            let label = *ints(rec1, path, "2411")?
                .first()
                .ok_or_else(|| bad(rec1, "missing node label"))?;
            match reals(rec2, path, "2411")?.as_slice() {
                [x, y, z, ..] => Ok((
                    rec1.number,
                    UffNode {
                        label,
                        xyz: [*x, *y, *z],
                    },
                )),
                _ => Err(bad(rec2, "a coordinate line needs three values")),
            }
        })
        .collect::<Result<Vec<_>>>()?;
    let mut first: std::collections::HashMap<i64, usize> = std::collections::HashMap::with_capacity(nodes.len());
    for (line, node) in &nodes {
        if let Some(earlier) = first.insert(node.label, *line) {
            return Err(IoError::Invalid {
                path: path.into(),
                location: format!("line {line}, dataset 2411"),
                message: format!("node {} is defined twice (first on line {earlier})", node.label),
            });
        }
    }
    Ok(nodes.into_iter().map(|(_, n)| n).collect())
}

/// Reads `count` values per node, node after node: a label line, then as many value lines as
/// needed. `complex` doubles the reals per value.
fn node_values(lines: &[Line], path: &str, dataset: &str, count: usize, complex: bool) -> Result<Vec<NodeValues>> {
    let per = if complex { 2 * count } else { count };
    let mut out = Vec::new();
    let mut i = 0;
    while i < lines.len() {
        if lines[i].text.trim().is_empty() {
            i += 1;
            continue;
        }
        let label_line = &lines[i];
        let label = *ints(label_line, path, dataset)?
            .first()
            .ok_or_else(|| IoError::Invalid {
                path: path.into(),
                location: format!("line {}, dataset {dataset}", label_line.number),
                message: "missing node label".into(),
            })?;
        i += 1;
        let mut vals: Vec<f64> = Vec::with_capacity(per.min(128));
        while vals.len() < per {
            // A node's values end at the next label line (one bare integer) or the dataset's
            // end: either while values are missing means this node's record is short.
            let short = || IoError::Invalid {
                path: path.into(),
                location: format!("line {}, dataset {dataset}", label_line.number),
                message: format!(
                    "node {label} has {} of its {per} values ({count} per node{}, as the header says)",
                    vals.len(),
                    if complex { ", complex" } else { "" }
                ),
            };
            let l = lines.get(i).ok_or_else(short)?;
            if is_label_line(l) {
                return Err(short());
            }
            vals.extend(reals(l, path, dataset)?);
            i += 1;
            if vals.len() > per {
                return Err(IoError::Invalid {
                    path: path.into(),
                    location: format!("line {}, dataset {dataset}", l.number),
                    message: format!(
                        "node {label} has {} values where the header says {count} per node{}",
                        vals.len(),
                        if complex { " (complex: two reals each)" } else { "" }
                    ),
                });
            }
        }
        let values = if complex {
            vals.chunks(2)
                .take(count)
                .map(|p| c64::new(p[0], p.get(1).copied().unwrap_or(0.0)))
                .collect()
        } else {
            vals.iter().take(count).map(|&v| c64::new(v, 0.0)).collect()
        };
        out.push(NodeValues { label, values });
    }
    Ok(out)
}

/// Whether a line of node data is a node's label line: one bare integer, where value lines
/// hold reals written with a point or an exponent.
fn is_label_line(line: &Line) -> bool {
    let mut tokens = line.text.split_whitespace();
    matches!((tokens.next(), tokens.next()), (Some(t), None) if t.trim_start_matches(['-', '+']).bytes().all(|b| b.is_ascii_digit()))
}

/// A header's values-per-node count, 1–64, or an error naming the line.
fn values_per_node(ndv: i64, line: usize, path: &str, dataset: &str) -> Result<usize> {
    usize::try_from(ndv)
        .ok()
        .filter(|&n| (1..=64).contains(&n))
        .ok_or_else(|| IoError::Invalid {
            path: path.into(),
            location: format!("line {line}, dataset {dataset}"),
            message: format!("{ndv} values per node is not plausible"),
        })
}

fn parse_55(lines: &[Line], path: &str, at: usize) -> Result<DataAtNodes> {
    let d = "55";
    // Records 1–5: text. Record 6: model type, analysis type, data characteristic, specific
    // data type, data type, values per node.
    let r6 = ints(need(lines, 5, path, d, at, "record 6")?, path, d)?;
    let [_, analysis_type, data_characteristic, _, data_type, ndv] = r6[..] else {
        return Err(IoError::Invalid {
            path: path.into(),
            location: format!("line {}, dataset 55", lines[5].number),
            message: format!("record 6 needs 6 integers, has {}", r6.len()),
        });
    };
    let r7 = ints(need(lines, 6, path, d, at, "record 7")?, path, d)?;
    let reals8 = reals(need(lines, 7, path, d, at, "record 8")?, path, d)?;
    let ndv = values_per_node(ndv, lines[5].number, path, d)?;
    let complex = data_type == 5;
    let mut ds = DataAtNodes {
        analysis_type,
        data_characteristic,
        data_type,
        mode: r7.get(3).copied(),
        frequency_hz: None,
        modal_mass: None,
        viscous_damping: None,
        hysteretic_damping: None,
        eigenvalue: None,
        reals: reals8.clone(),
        nodes: node_values(&lines[8..], path, d, ndv, complex)?,
    };
    match analysis_type {
        2 => {
            ds.frequency_hz = reals8.first().copied();
            ds.modal_mass = reals8.get(1).copied();
            ds.viscous_damping = reals8.get(2).copied();
            ds.hysteretic_damping = reals8.get(3).copied();
        }
        3 => {
            if let [re, im, ..] = reals8[..] {
                ds.eigenvalue = Some(c64::new(re, im));
            }
        }
        _ => {}
    }
    Ok(ds)
}

fn parse_2414(lines: &[Line], path: &str, at: usize) -> Result<AnalysisData> {
    let d = "2414";
    // 1 label, 2 name, 3 location, 4–8 text, 9 six integers, 10–11 integers, 12–13 reals.
    let r9 = ints(need(lines, 8, path, d, at, "record 9")?, path, d)?;
    let [_, analysis_type, data_characteristic, _, data_type, ndv] = r9[..] else {
        return Err(IoError::Invalid {
            path: path.into(),
            location: format!("line {}, dataset 2414", lines[8].number),
            message: format!("record 9 needs 6 integers, has {}", r9.len()),
        });
    };
    let mut record12 = reals(need(lines, 11, path, d, at, "record 12")?, path, d)?;
    record12.extend(reals(need(lines, 12, path, d, at, "record 13")?, path, d)?);
    let ndv = values_per_node(ndv, lines[8].number, path, d)?;
    let complex = data_type == 5 || data_type == 6;
    Ok(AnalysisData {
        analysis_type,
        data_characteristic,
        data_type,
        record12,
        nodes: node_values(&lines[13..], path, d, ndv, complex)?,
    })
}

fn parse_164(lines: &[Line], path: &str, at: usize) -> Result<DatasetData> {
    // Record 1: units code, description, temperature mode; record 2: length, force and
    // temperature factors (SI = file value / factor).
    let r2 = reals(need(lines, 1, path, "164", at, "record 2")?, path, "164")?;
    let [length, force, temperature] = match r2[..] {
        [a, b, c, ..] => [a, b, c],
        _ => {
            return Err(IoError::Invalid {
                path: path.into(),
                location: format!("line {}, dataset 164", lines[1].number),
                message: "record 2 needs the length, force and temperature factors".into(),
            })
        }
    };
    for (what, v) in [("length", length), ("force", force), ("temperature", temperature)] {
        if !(v.is_finite() && v > 0.0) {
            return Err(IoError::Invalid {
                path: path.into(),
                location: format!("line {}, dataset 164", lines[1].number),
                message: format!("{what} factor {v} is not positive"),
            });
        }
    }
    Ok(DatasetData::Units {
        length,
        force,
        temperature,
    })
}

/// A fixed-column integer field, blank as 0.
fn column_int(line: &Line, from: usize, to: usize, path: &str) -> Result<i64> {
    let s = line.text.get(from..to.min(line.text.len())).unwrap_or("").trim();
    if s.is_empty() {
        return Ok(0);
    }
    s.parse().map_err(|_| IoError::Invalid {
        path: path.into(),
        location: format!("line {}, dataset 58", line.number),
        message: format!("`{s}` in columns {}–{to} is not an integer", from + 1),
    })
}

fn parse_58(lines: &[Line], binary: Option<(&[u8], bool)>, path: &str, at: usize) -> Result<Function> {
    let d = "58";
    let bad = |line: usize, m: String| IoError::Invalid {
        path: path.into(),
        location: format!("line {line}, dataset 58"),
        message: m,
    };
    // Record 6 (I5,I10,I5,I10,1X,10A1,I10,I4,1X,10A1,I10,I4).
    let r6 = need(lines, 5, path, d, at, "record 6")?;
    let function_type = column_int(r6, 0, 5, path)?;
    let response = (column_int(r6, 41, 51, path)?, column_int(r6, 51, 55, path)?);
    let reference = (column_int(r6, 66, 76, path)?, column_int(r6, 76, 80, path)?);
    // Record 7 (3I10,3E13.5): ordinate type, count, spacing, x min, x increment, z.
    let r7 = need(lines, 6, path, d, at, "record 7")?;
    let ordinate_type = column_int(r7, 0, 10, path)?;
    let declared = column_int(r7, 10, 20, path)?;
    let even = column_int(r7, 20, 30, path)? == 1;
    let xr = reals(
        &Line {
            number: r7.number,
            text: r7.text.get(30..).unwrap_or("").to_string(),
        },
        path,
        d,
    )?;
    let (x0, dx) = (xr.first().copied().unwrap_or(0.0), xr.get(1).copied().unwrap_or(0.0));
    let (complex, double) = match ordinate_type {
        2 => (false, false),
        4 => (false, true),
        5 => (true, false),
        6 => (true, true),
        t => return Err(bad(r7.number, format!("ordinate data type {t} is not 2, 4, 5 or 6"))),
    };
    if declared < 0 {
        return Err(bad(r7.number, format!("{declared} values")));
    }
    // Records 8–11: axis descriptions; of these only the ordinate's numerator and denominator
    // types (records 9 and 10, first field) matter. Record 12: the data.
    // An unreadable type is "unknown" (0) rather than an error: only FRF substructures need
    // it, and they reject 0 with a message naming the dataset.
    let data_kind = |index: usize| {
        lines
            .get(index)
            .and_then(|l| column_int(l, 0, 10, path).ok())
            .unwrap_or(0)
    };
    let (numerator, denominator) = (data_kind(8), data_kind(9));
    let raw: Vec<f64> = match binary {
        Some((bytes, little)) => {
            let width = if double { 8 } else { 4 };
            bytes
                .chunks_exact(width)
                .map(|b| {
                    if double {
                        let a: [u8; 8] = b.try_into().expect("chunk of 8");
                        if little {
                            f64::from_le_bytes(a)
                        } else {
                            f64::from_be_bytes(a)
                        }
                    } else {
                        let a: [u8; 4] = b.try_into().expect("chunk of 4");
                        (if little {
                            f32::from_le_bytes(a)
                        } else {
                            f32::from_be_bytes(a)
                        }) as f64
                    }
                })
                .collect()
        }
        None => {
            let mut v = Vec::new();
            for l in lines.iter().skip(11) {
                v.extend(reals(l, path, d)?);
            }
            v
        }
    };
    let per = match (even, complex) {
        (true, false) => 1,
        (true, true) => 2,
        (false, false) => 2,
        (false, true) => 3,
    };
    // The declared count is a hint only: files in the wild declare more than they hold.
    let n = raw.len() / per;
    let mut abscissa = Vec::with_capacity(n);
    let mut ordinate = Vec::with_capacity(n);
    for (k, g) in raw.chunks_exact(per).enumerate() {
        match (even, complex) {
            (true, false) => {
                abscissa.push(x0 + dx * k as f64);
                ordinate.push(c64::new(g[0], 0.0));
            }
            (true, true) => {
                abscissa.push(x0 + dx * k as f64);
                ordinate.push(c64::new(g[0], g[1]));
            }
            (false, false) => {
                abscissa.push(g[0]);
                ordinate.push(c64::new(g[1], 0.0));
            }
            (false, true) => {
                abscissa.push(g[0]);
                ordinate.push(c64::new(g[1], g[2]));
            }
        }
    }
    Ok(Function {
        function_type,
        response,
        reference,
        ordinate_type,
        numerator,
        denominator,
        abscissa,
        ordinate,
        binary: binary.is_some(),
    })
}
