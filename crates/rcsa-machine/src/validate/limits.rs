//! Resource bounds checked before anything is allocated: FE model size, factor memory,
//! coordinates.

/// The most DOFs a substructure's built-in FE model may have. Its modal analysis (sparse Lanczos
/// on a sparse Cholesky factor) takes seconds at 10⁴ DOFs and grows faster than linearly, so a
/// mesh past this is a typo in its divisions, not a model: rejecting it here keeps a run from
/// exhausting memory while it meshes.
pub const MAX_FE_DOFS: usize = 1_000_000;

/// Largest coordinate of a built-in mesh (m). Coincident nodes are merged at 1 nm, so
/// coordinates must stay far below the 9.2 × 10⁹ m where that key overflows; a machine is metres.
pub const MAX_COORDINATE: f64 = 1e4;

/// Shortest element of a built-in mesh, and thinnest beam (m): a thousand times the 1 nm at which
/// coincident nodes are merged, so distinct nodes stay distinct.
pub const MIN_ELEMENT_LENGTH: f64 = 1e-6;

/// Why a mesh point is unusable: not finite, or beyond [`MAX_COORDINATE`].
pub(super) fn coordinate_problem(x: [f64; 3]) -> Option<String> {
    if x.iter().any(|v| !v.is_finite()) {
        Some(format!("{x:?} must be finite"))
    } else if x.iter().any(|v| v.abs() > MAX_COORDINATE) {
        Some(format!("{x:?} lies beyond ±{MAX_COORDINATE:e} m"))
    } else {
        None
    }
}

/// An upper bound on the DOFs of an FE description (nodes shared by touching boxes counted
/// twice), or `None` when even that count overflows.
/// An upper bound of the bytes the sparse Cholesky factor of a built-in FE model takes: each
/// box's DOFs times its bandwidth in an ordering along its longest side (three DOFs on each
/// node of a cross-section of the two shorter sides), 8 bytes an entry. Nested dissection
/// (faer's ordering) needs less, so the bound refuses no mesh that would fit. `None` on
/// overflow.
pub fn fe_factor_bytes_bound(fe: &crate::schema::FeSpec) -> Option<f64> {
    let mut bytes = 0.0f64;
    for bx in &fe.boxes {
        let mut n: Vec<f64> = bx.divisions.iter().map(|&d| d as f64 + 1.0).collect();
        n.sort_by(f64::total_cmp);
        let dofs = 3.0 * n.iter().product::<f64>();
        let bandwidth = 3.0 * n[0] * n.get(1).copied().unwrap_or(1.0);
        bytes += 8.0 * dofs * bandwidth;
    }
    for bm in &fe.beams {
        bytes += 8.0 * 6.0 * (bm.elements as f64 + 1.0) * 12.0;
    }
    bytes.is_finite().then_some(bytes)
}

/// The memory a substructure's sparse factor may take, in GB: `RCSA_MEMORY_GB`, default
/// [`DEFAULT_MEMORY_GB`].
pub fn memory_limit_gb() -> f64 {
    std::env::var("RCSA_MEMORY_GB")
        .ok()
        .and_then(|v| v.trim().parse::<f64>().ok())
        .filter(|v| v.is_finite() && *v > 0.0)
        .unwrap_or(DEFAULT_MEMORY_GB)
}

/// The default of [`memory_limit_gb`].
pub const DEFAULT_MEMORY_GB: f64 = 16.0;

/// An upper bound of a built-in FE model's DOFs; `None` on overflow.
pub fn fe_dof_bound(fe: &crate::schema::FeSpec) -> Option<usize> {
    let mut dofs = 0usize;
    for bx in &fe.boxes {
        let nodes = bx
            .divisions
            .iter()
            .try_fold(1usize, |acc, &d| acc.checked_mul(d.checked_add(1)?))?;
        dofs = dofs.checked_add(nodes.checked_mul(3)?)?;
    }
    for bm in &fe.beams {
        dofs = dofs.checked_add(bm.elements.checked_add(1)?.checked_mul(6)?)?;
    }
    Some(dofs)
}
