//! The plan of one coupling problem: the DOFs each component must supply, the sparse gap
//! rows of B with their joint laws, the outputs, and the direct-sum term lists when they are
//! cheaper than forming B Y.

use super::*;

/// One non-zero of a gap row of B.
#[derive(Debug, Clone, Copy)]
pub(super) struct Entry {
    pub(super) component: usize,
    pub(super) local: usize,
    pub(super) global: usize,
    pub(super) coef: f64,
}

/// One term of a direct sum over receptance entries: `coef · Y_component[at]`.
#[derive(Debug, Clone, Copy)]
pub(super) struct Term {
    pub(super) component: usize,
    /// Entry i·n + j of the component's required block.
    pub(super) at: usize,
    /// Entry min(i, j)·n + max(i, j): the same value in a symmetric block, in its upper triangle.
    pub(super) upper: usize,
    /// The same entry of the upper triangle packed row by row ([`packed_index`]).
    pub(super) packed: usize,
    pub(super) coef: f64,
}

/// Index of entry (i, j), i ≤ j, of an `n × n` upper triangle stored row by row: rows
/// 0 .. i hold n + (n − 1) + … + (n − i + 1) = i·n − i(i − 1)/2 entries.
pub(super) fn packed_index(n: usize, i: usize, j: usize) -> usize {
    debug_assert!(i <= j && j < n);
    i * n - i * i.saturating_sub(1) / 2 + (j - i)
}

/// Index of entry (i, j) in a block of `len` entries: full (n²) or packed (symmetric).
pub(super) fn block_index(n: usize, len: usize, i: usize, j: usize) -> usize {
    if len == n * n {
        i * n + j
    } else {
        packed_index(n, i.min(j), i.max(j))
    }
}

/// Where a direct sum reads a block's entries ([`Term`]).
#[derive(Debug, Clone, Copy, PartialEq, Eq)]
pub(super) enum Layout {
    /// Entry (i, j) at i·n + j.
    Full,
    /// A symmetric full block, read in its upper triangle only.
    Upper,
    /// The upper triangle, packed.
    Packed,
}

/// Z = B Y Bᵀ and (B Y)_{:,O} as sums over receptance entries, term lists indexed by
/// `start[r·cols + s] .. start[r·cols + s + 1]`.
#[derive(Debug, Clone)]
pub(super) struct DirectTerms {
    pub(super) z: Vec<Term>,
    pub(super) z_start: Vec<usize>,
    pub(super) rhs: Vec<Term>,
    pub(super) rhs_start: Vec<usize>,
}

/// Coefficient below which a frame entry is treated as zero (keeps axis-aligned B sparse).
pub(super) const FRAME_EPS: f64 = 1e-14;

/// Precomputed structure of one coupling problem: which DOFs of each component enter, the
/// sparse gap rows, their joint laws and the output indices.
#[derive(Debug, Clone)]
pub struct CouplingPlan {
    pub(super) required: Vec<Vec<Dof>>,
    pub(super) offsets: Vec<usize>,
    /// Start of component c's `required × required` block in the lane-minor gather buffers.
    pub(super) block_offsets: Vec<usize>,
    /// Sparse gap rows; each entry knows its component, so the per-line kernel does no lookups.
    pub(super) rows: Vec<Vec<Entry>>,
    pub(super) laws: Vec<JointDirection>,
    /// Outputs as global indices and as (component, local index).
    pub(super) outputs: Vec<usize>,
    pub(super) outputs_local: Vec<(usize, usize)>,
    pub(super) output_labels: DofSet,
    pub(super) pair_names: String,
    /// Set when summing Z and the right-hand sides term by term is cheaper than forming B Y
    /// (axis-aligned joints: about four terms per entry instead of a `rows × DOFs` buffer).
    pub(super) direct: Option<DirectTerms>,
}

/// A rigid point whose receptances are described about another reference point: the pairs see
/// the motion `map · [u; θ]` of the component's six DOFs of `point` (e.g.
/// [`crate::rigid_transfer`] from the stored centre to the joint). Lets a cached projection serve
/// every joint location without copying the receptances.
#[derive(Debug, Clone, Copy)]
pub struct PointMap {
    /// The point the map applies to.
    pub point: PointRef,
    /// Motion seen by the pairs from the stored six DOFs (ux … rz).
    pub map: [[f64; 6]; 6],
}

impl CouplingPlan {
    /// Plans the coupling of components whose available DOFs are `components`.
    ///
    /// Fails, naming the culprit, on an unknown component, a pair point missing the DOFs its
    /// joint needs, a pair joining a point to itself, or two outputs with the same label.
    pub fn new(components: &[&DofSet], pairs: &[ContactPair], outputs: &[OutputRef]) -> Result<Self> {
        Self::with_point_maps(components, pairs, outputs, &[])
    }

    /// As [`CouplingPlan::new`], with the pairs seeing mapped motions at the points of `maps`
    /// (the DOFs the mapped gap rows touch must be present; a map no pair uses changes nothing).
    /// Outputs at a mapped point stay unmapped.
    pub fn with_point_maps(
        components: &[&DofSet],
        pairs: &[ContactPair],
        outputs: &[OutputRef],
        maps: &[PointMap],
    ) -> Result<Self> {
        let bad = |reason: String| CoreError::InvalidCoupling { reason };
        let nc = components.len();
        let mut required: Vec<Vec<Dof>> = vec![Vec::new(); nc];
        let mut local: Vec<std::collections::HashMap<Dof, usize>> = vec![Default::default(); nc];
        let mut need = |c: usize, d: Dof, required: &mut Vec<Vec<Dof>>| -> usize {
            *local[c].entry(d).or_insert_with(|| {
                required[c].push(d);
                required[c].len() - 1
            })
        };
        for o in outputs {
            if o.component >= nc {
                return Err(bad(format!("output {} names component {} of {nc}", o.dof, o.component)));
            }
            components[o.component].require(&o.dof, &format!("outputs of component {}", o.component))?;
        }
        // First pass: local indices per component; outputs first so they keep a stable order.
        let out_local: Vec<(usize, usize)> = outputs
            .iter()
            .map(|o| (o.component, need(o.component, o.dof, &mut required)))
            .collect();
        // (component, local index, coefficient) terms of each gap row, with its joint law.
        type LocalRow = (Vec<(usize, usize, f64)>, JointDirection);
        let mut local_rows: Vec<LocalRow> = Vec::new();
        for p in pairs {
            for side in [p.a, p.b] {
                if side.component >= nc {
                    return Err(bad(format!(
                        "pair `{}` names component {} of {nc}",
                        p.name, side.component
                    )));
                }
            }
            if p.a == p.b {
                return Err(bad(format!(
                    "pair `{}` joins point {} of component {} to itself",
                    p.name, p.a.point, p.a.component
                )));
            }
            let q = p.joint.frame();
            for (d, law) in p.joint.directions().iter().enumerate() {
                if *law == JointDirection::Free {
                    continue;
                }
                let (axis, dirs) = if d < 3 {
                    (q[d], [Direction::Ux, Direction::Uy, Direction::Uz])
                } else {
                    (q[d - 3], [Direction::Rx, Direction::Ry, Direction::Rz])
                };
                let mut row = Vec::new();
                for (side, sign) in [(p.b, 1.0), (p.a, -1.0)] {
                    if let Some(m) = maps.iter().find(|m| m.point == side) {
                        // axis · (G u0)_{dirs} = Σ_m (Σ_k axis_k G[dir_k][m]) u0_m over all six.
                        let first = if d < 3 { 0 } else { 3 };
                        let coefs: [f64; 6] =
                            std::array::from_fn(|j| (0..3).map(|k| axis[k] * m.map[first + k][j]).sum());
                        let scale = coefs.iter().fold(0.0f64, |a, c| a.max(c.abs()));
                        for (j, &dir) in Direction::ALL.iter().enumerate() {
                            if coefs[j].abs() <= FRAME_EPS * scale {
                                continue;
                            }
                            let dof = Dof::new(side.point, dir);
                            components[side.component].require(
                                &dof,
                                &format!(
                                    "component {} (pair `{}`, mapped point {})",
                                    side.component, p.name, side.point
                                ),
                            )?;
                            row.push((
                                side.component,
                                need(side.component, dof, &mut required),
                                sign * coefs[j],
                            ));
                        }
                        continue;
                    }
                    for (k, &dir) in dirs.iter().enumerate() {
                        if axis[k].abs() <= FRAME_EPS {
                            continue;
                        }
                        let dof = Dof::new(side.point, dir);
                        components[side.component].require(
                            &dof,
                            &format!("component {} (pair `{}`, joint direction {d})", side.component, p.name),
                        )?;
                        row.push((side.component, need(side.component, dof, &mut required), sign * axis[k]));
                    }
                }
                local_rows.push((row, *law));
            }
        }
        let mut offsets = vec![0; nc + 1];
        let mut block_offsets = vec![0; nc + 1];
        for c in 0..nc {
            offsets[c + 1] = offsets[c] + required[c].len();
            block_offsets[c + 1] = block_offsets[c] + required[c].len() * required[c].len();
        }
        let rows: Vec<Vec<Entry>> = local_rows
            .iter()
            .map(|(r, _)| {
                r.iter()
                    .map(|&(c, i, v)| Entry {
                        component: c,
                        local: i,
                        global: offsets[c] + i,
                        coef: v,
                    })
                    .collect()
            })
            .collect();
        let laws = local_rows.iter().map(|(_, l)| *l).collect();
        let labels: Vec<Dof> = outputs.iter().map(|o| o.dof).collect();
        let output_labels = DofSet::new(
            labels,
            "coupled outputs (relabel points so outputs of different components differ)",
        )
        .map_err(|e| bad(e.to_string()))?;
        let outputs = out_local.iter().map(|&(c, i)| offsets[c] + i).collect();
        let direct = direct_terms(&rows, &required, &out_local);
        Ok(Self {
            direct,
            required,
            offsets,
            block_offsets,
            rows,
            laws,
            outputs,
            outputs_local: out_local,
            output_labels,
            pair_names: pairs.iter().map(|p| p.name.as_str()).collect::<Vec<_>>().join(", "),
        })
    }

    /// The DOFs of component `c` whose receptances the plan needs, in the order the blocks
    /// passed to [`CouplingPlan::solve_line`] must use.
    pub fn required_dofs(&self, c: usize) -> &[Dof] {
        &self.required[c]
    }

    /// Number of constraint rows (non-free joint directions).
    pub fn nconstraints(&self) -> usize {
        self.rows.len()
    }

    /// Output labels of the coupled receptance.
    pub fn output_labels(&self) -> &DofSet {
        &self.output_labels
    }

    /// Whether the kernel forms Z and the right-hand sides as direct sums over receptance
    /// entries (axis-aligned joints), rather than through B Y (mapped points, rotated frames):
    /// chosen by operation count when the plan is made. Only direct sums read packed or
    /// symmetric blocks in their upper triangles.
    pub fn sums_directly(&self) -> bool {
        self.direct.is_some()
    }

    /// Names of the coupled pairs, comma separated.
    pub fn pair_names(&self) -> &str {
        &self.pair_names
    }
}

/// The direct term lists of a plan, or `None` when forming B Y costs fewer operations
/// (counted as lane operations per batch: the B Y rows, their clearing and the sums over them).
pub(super) fn direct_terms(
    rows: &[Vec<Entry>],
    required: &[Vec<Dof>],
    outputs: &[(usize, usize)],
) -> Option<DirectTerms> {
    let nr = rows.len();
    // Count before building: Z has Σ_c (entries on c over all rows)² terms, the right-hand
    // sides Σ_outputs (entries on the output's component), so a plan that will use B Y never
    // allocates the lists.
    let mut on = vec![0usize; required.len()];
    for e in rows.iter().flatten() {
        on[e.component] += 1;
    }
    let direct: usize = on.iter().map(|k| k * k).sum::<usize>() + outputs.iter().map(|&(c, _)| on[c]).sum::<usize>();
    let ng: usize = required.iter().map(Vec::len).sum();
    let through_by: usize = rows
        .iter()
        .map(|r| ng + r.iter().map(|e| required[e.component].len()).sum::<usize>() + nr * r.len())
        .sum();
    if direct > through_by {
        return None;
    }
    let mut d = DirectTerms {
        z: Vec::new(),
        z_start: vec![0],
        rhs: Vec::new(),
        rhs_start: vec![0],
    };
    for r in rows {
        for s in rows {
            for e in r {
                let n = required[e.component].len();
                for f in s.iter().filter(|f| f.component == e.component) {
                    d.z.push(Term {
                        component: e.component,
                        at: e.local * n + f.local,
                        upper: e.local.min(f.local) * n + e.local.max(f.local),
                        packed: packed_index(n, e.local.min(f.local), e.local.max(f.local)),
                        coef: e.coef * f.coef,
                    });
                }
            }
            d.z_start.push(d.z.len());
        }
        for &(oc, ol) in outputs {
            let n = required[oc].len();
            for e in r.iter().filter(|e| e.component == oc) {
                d.rhs.push(Term {
                    component: oc,
                    at: e.local * n + ol,
                    upper: e.local.min(ol) * n + e.local.max(ol),
                    packed: packed_index(n, e.local.min(ol), e.local.max(ol)),
                    coef: e.coef,
                });
            }
            d.rhs_start.push(d.rhs.len());
        }
    }
    debug_assert_eq!(d.z.len() + d.rhs.len(), direct);
    Some(d)
}
