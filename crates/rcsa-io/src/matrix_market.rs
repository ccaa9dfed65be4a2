//! FE matrices from other codes: Matrix Market coordinate files (what ANSYS and Abaqus export
//! for stiffness and mass), with a CSV map from matrix rows to node DOFs and a CSV of node
//! coordinates, so `rcsa-fe`'s modal analysis can run on them.
//!
//! - `K.mtx`, `M.mtx`: `%%MatrixMarket matrix coordinate real symmetric|general`, 1-based
//!   indices; a symmetric file stores one triangle and is mirrored here.
//! - DOF map CSV, header `row,node,direction`: matrix row (1-based), node id, `ux`…`rz`.
//! - Nodes CSV, header `node,x,y,z` (m).
//!
//! Counts in the size line never size an allocation beyond the entries actually read.

use std::path::Path;

use rcsa_core::{Direction, Dof, DofSet};

use crate::error::{IoError, Result};

/// A square sparse matrix as 0-based triplets (symmetric storage mirrored).
#[derive(Debug, Clone)]
pub struct Triplets {
    /// Rows (= columns).
    pub n: usize,
    /// (row, column, value), 0-based.
    pub entries: Vec<(usize, usize, f64)>,
}

/// Reads a square real Matrix Market coordinate file.
pub fn read_matrix_market(path: &Path) -> Result<Triplets> {
    let p = path.display().to_string();
    let text = std::fs::read_to_string(path).map_err(|source| IoError::File {
        path: p.clone(),
        source,
    })?;
    let bad = |line: usize, message: String| IoError::Invalid {
        path: p.clone(),
        location: format!("line {line}"),
        message,
    };
    let mut lines = text.lines().enumerate().map(|(i, l)| (i + 1, l));
    let (_, banner) = lines.next().ok_or_else(|| bad(1, "empty file".into()))?;
    let b: Vec<String> = banner.split_whitespace().map(|s| s.to_ascii_lowercase()).collect();
    if b.len() < 5 || b[0] != "%%matrixmarket" || b[1] != "matrix" {
        return Err(bad(
            1,
            "not a Matrix Market file (`%%MatrixMarket matrix …` banner)".into(),
        ));
    }
    if b[2] != "coordinate" {
        return Err(bad(1, format!("`{}` storage: only `coordinate` is read", b[2])));
    }
    if b[3] != "real" && b[3] != "integer" {
        return Err(bad(1, format!("`{}` values: stiffness and mass are real", b[3])));
    }
    let symmetric = match b[4].as_str() {
        "symmetric" => true,
        "general" => false,
        s => return Err(bad(1, format!("`{s}` symmetry: use `symmetric` or `general`"))),
    };
    let (size_line, size) = lines
        .by_ref()
        .find(|(_, l)| !l.trim_start().starts_with('%') && !l.trim().is_empty())
        .ok_or_else(|| bad(1, "no size line".into()))?;
    let dims: Vec<usize> = size
        .split_whitespace()
        .map(|t| t.parse().map_err(|_| bad(size_line, format!("`{t}` is not a count"))))
        .collect::<Result<_>>()?;
    let [rows, cols, nnz] = dims[..] else {
        return Err(bad(size_line, "the size line needs rows, columns and entries".into()));
    };
    if rows != cols {
        return Err(bad(size_line, format!("{rows} × {cols} is not square")));
    }
    let mut entries = Vec::with_capacity(nnz.min(text.len() / 6));
    for (ln, l) in lines {
        let l = l.trim();
        if l.is_empty() || l.starts_with('%') {
            continue;
        }
        let t: Vec<&str> = l.split_whitespace().collect();
        let [i, j, v] = t[..] else {
            return Err(bad(ln, "an entry needs row, column and value".into()));
        };
        let i: usize = i.parse().map_err(|_| bad(ln, format!("`{i}` is not a row")))?;
        let j: usize = j.parse().map_err(|_| bad(ln, format!("`{j}` is not a column")))?;
        let v: f64 = v.parse().map_err(|_| bad(ln, format!("`{v}` is not a number")))?;
        if i == 0 || j == 0 || i > rows || j > rows {
            return Err(bad(ln, format!("entry ({i}, {j}) outside 1…{rows}")));
        }
        if !v.is_finite() {
            return Err(bad(ln, format!("entry ({i}, {j}) is {v}")));
        }
        entries.push((i - 1, j - 1, v));
        if symmetric && i != j {
            entries.push((j - 1, i - 1, v));
        }
    }
    let stored = if symmetric {
        entries.iter().filter(|e| e.0 >= e.1).count()
    } else {
        entries.len()
    };
    if stored != nnz {
        return Err(bad(
            size_line,
            format!("the size line announces {nnz} entries; the file has {stored}"),
        ));
    }
    Ok(Triplets { n: rows, entries })
}

/// A CSV reader with trimmed fields and a header row, or an error naming the file.
pub(crate) fn csv_reader(path: &Path) -> Result<csv::Reader<std::fs::File>> {
    csv::ReaderBuilder::new()
        .trim(csv::Trim::All)
        .from_path(path)
        .map_err(|e| IoError::Invalid {
            path: path.display().to_string(),
            location: "(open)".into(),
            message: e.to_string(),
        })
}

/// Reads a DOF map (`row,node,direction`) for `n` matrix rows: the DOF of every row, in order.
pub fn read_dof_map(path: &Path, n: usize) -> Result<DofSet> {
    let p = path.display().to_string();
    let bad = |line: u64, message: String| IoError::Invalid {
        path: p.clone(),
        location: format!("line {line}"),
        message,
    };
    // Rows are gathered before anything of size `n` is allocated: `n` comes from a size line
    // and may be absurd, while the map's own length is bounded by its file.
    let mut mapped: Vec<(usize, Dof, u64)> = Vec::new();
    for (k, rec) in csv_reader(path)?.records().enumerate() {
        let line = k as u64 + 2;
        let rec = rec.map_err(|e| bad(line, e.to_string()))?;
        let (Some(r), Some(node), Some(dir)) = (rec.get(0), rec.get(1), rec.get(2)) else {
            return Err(bad(line, "needs row, node and direction".into()));
        };
        let r: usize = r.parse().map_err(|_| bad(line, format!("`{r}` is not a row")))?;
        let node: u64 = node
            .parse()
            .map_err(|_| bad(line, format!("`{node}` is not a node id")))?;
        let dir = Direction::parse(dir).ok_or_else(|| bad(line, format!("`{dir}` is not ux, uy, uz, rx, ry or rz")))?;
        if r == 0 || r > n {
            return Err(bad(line, format!("row {r} outside the matrices' 1…{n}")));
        }
        mapped.push((r - 1, Dof::new(node, dir), line));
    }
    mapped.sort_by_key(|&(r, _, line)| (r, line));
    if let Some(w) = mapped.windows(2).find(|w| w[0].0 == w[1].0) {
        return Err(bad(w[1].2, format!("row {} mapped twice", w[1].0 + 1)));
    }
    if let Some(r) = (0..n).find(|&r| mapped.get(r).is_none_or(|m| m.0 != r)) {
        return Err(bad(1, format!("matrix row {} has no DOF", r + 1)));
    }
    DofSet::new(mapped.into_iter().map(|(_, d, _)| d).collect(), &p).map_err(|source| IoError::Model {
        path: p.clone(),
        source,
    })
}

/// Reads node coordinates (`node,x,y,z`).
pub fn read_nodes_csv(path: &Path) -> Result<Vec<(u64, [f64; 3])>> {
    let p = path.display().to_string();
    let mut out = Vec::new();
    for (k, rec) in csv_reader(path)?.records().enumerate() {
        let line = k + 2;
        let bad = |message: String| IoError::Invalid {
            path: p.clone(),
            location: format!("line {line}"),
            message,
        };
        let rec = rec.map_err(|e| bad(e.to_string()))?;
        let f: Vec<&str> = rec.iter().collect();
        let [node, x, y, z] = f[..] else {
            return Err(bad("needs node, x, y, z".into()));
        };
        let node: u64 = node.parse().map_err(|_| bad(format!("`{node}` is not a node id")))?;
        let c = [x, y, z].map(|v| v.parse::<f64>().ok().filter(|v| v.is_finite()));
        let [Some(x), Some(y), Some(z)] = c else {
            return Err(bad("coordinates must be finite numbers".into()));
        };
        out.push((node, [x, y, z]));
    }
    Ok(out)
}
