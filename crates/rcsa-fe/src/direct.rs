//! Direct FRF of a coupled full-order model (THEORY §6): the verification reference.
//!
//! Joints act between the least-squares rigid motions of node patches (the same idealisation as
//! FBS with virtual points): K_tot = blockdiag(K_s) + Gᵀ k G, C_tot = blockdiag(C_s) + Gᵀ c G,
//! rigid directions enter as Lagrange-multiplier constraints G u = 0. A second joint kind,
//! distributed springs between node pairs, is the idealisation the paper compared against.
//! Solved per frequency with faer's sparse LU (symbolic factorisation reused), or dense LU when
//! a substructure has modal damping (its C = MΦ diag(2ζω) ΦᵀM is a full matrix).

use faer::linalg::solvers::Solve;
use faer::sparse::linalg::solvers::{Lu, SymbolicLu};
use faer::sparse::{SparseColMat, Triplet};
use faer::Mat;
use rcsa_core::{c64, Direction, Dof, DofSet, FrequencyGrid, FrfArray, Joint, JointDirection, ModalModel, PointKind, VirtualPoint};

use crate::eigen::{modal_analysis, ModalOptions};
use crate::error::{FeError, Result};
use crate::model::{Damping, FeModel};

/// Where one end of a joint attaches to its substructure.
#[derive(Debug, Clone)]
pub enum Attachment {
    /// Directly to a node's own DOFs.
    Node(u64),
    /// To the least-squares rigid motion of a node patch (a virtual point).
    Patch(VirtualPoint),
}

/// A joint between two attachments, gap g = Q (u_b − u_a) in the joint frame.
#[derive(Debug, Clone)]
pub struct FeJoint {
    /// Name used in errors.
    pub name: String,
    /// First side: substructure index and attachment.
    pub a: (usize, Attachment),
    /// Second side.
    pub b: (usize, Attachment),
    /// Joint law (3 or 6 directions).
    pub joint: Joint,
}

/// Springs between node pairs (each pair gets the joint's per-direction law).
#[derive(Debug, Clone)]
pub struct DistributedJoint {
    /// Name used in errors.
    pub name: String,
    /// Substructure of the first node of each pair.
    pub a_part: usize,
    /// Substructure of the second node.
    pub b_part: usize,
    /// Node pairs.
    pub node_pairs: Vec<(u64, u64)>,
    /// Per-spring law (3 translational directions; rigid is not allowed here).
    pub joint: Joint,
}

/// A coupled full-order model ready for per-frequency solves.
#[derive(Debug)]
pub struct CoupledFeSystem {
    name: String,
    part_dofs: Vec<DofSet>,
    all_dofs: Vec<DofSet>,
    offsets: Vec<usize>,
    n: usize,
    k: Vec<(usize, usize, f64)>,
    m: Vec<(usize, usize, f64)>,
    c: Vec<(usize, usize, f64)>,
    dense_c: Option<Mat<f64>>,
    constraints: Vec<Vec<(usize, f64)>>,
}

type Row = Vec<(usize, f64)>;

impl CoupledFeSystem {
    /// Assembles the coupled system. `modal[i]` may supply the full modal basis of part i
    /// (needed for modal damping; computed if absent).
    pub fn new(
        name: &str,
        parts: &[&FeModel],
        modal: &[Option<&ModalModel>],
        joints: &[FeJoint],
        distributed: &[DistributedJoint],
    ) -> Result<Self> {
        let mut sys = Self {
            name: name.into(),
            part_dofs: Vec::new(),
            all_dofs: Vec::new(),
            offsets: vec![0],
            n: 0,
            k: Vec::new(),
            m: Vec::new(),
            c: Vec::new(),
            dense_c: None,
            constraints: Vec::new(),
        };
        let mut dense_blocks = Vec::new();
        for (p, fe) in parts.iter().enumerate() {
            let asm = fe.assemble()?;
            let off = sys.n;
            fn shift(t: &[(usize, usize, f64)], off: usize) -> impl Iterator<Item = (usize, usize, f64)> + '_ {
                t.iter().map(move |&(r, c, v)| (r + off, c + off, v))
            }
            sys.k.extend(shift(&asm.k, off));
            sys.m.extend(shift(&asm.m, off));
            match fe.damping() {
                Damping::None => {}
                Damping::Rayleigh { alpha, beta } => {
                    sys.c.extend(shift(&asm.m, off).map(|(r, c, v)| (r, c, alpha * v)));
                    sys.c.extend(shift(&asm.k, off).map(|(r, c, v)| (r, c, beta * v)));
                }
                Damping::Modal { .. } => {
                    let owned;
                    let full = match modal.get(p).copied().flatten() {
                        Some(mm) => mm,
                        None => {
                            owned = modal_analysis(fe, &ModalOptions::default())?;
                            &owned
                        }
                    };
                    if full.nmodes() != asm.nfree() {
                        return Err(FeError::InvalidDamping {
                            model: fe.name().into(),
                            reason: format!(
                                "modal damping needs the full modal basis ({} modes), got {}",
                                asm.nfree(),
                                full.nmodes()
                            ),
                        });
                    }
                    let phi = full.restricted(asm.free.as_slice())?;
                    let mphi = asm.m_dense() * phi.shapes();
                    let d: Vec<f64> = (0..full.nmodes()).map(|r| 2.0 * full.zeta()[r] * full.omega()[r]).collect();
                    let nf = asm.nfree();
                    let cs = Mat::<f64>::from_fn(nf, nf, |i, j| (0..d.len()).map(|r| mphi[(i, r)] * d[r] * mphi[(j, r)]).sum());
                    dense_blocks.push((off, cs));
                }
            }
            sys.n += asm.nfree();
            sys.offsets.push(sys.n);
            sys.part_dofs.push(asm.free);
            sys.all_dofs.push(asm.all);
        }
        for j in joints {
            sys.add_joint(j)?;
        }
        for d in distributed {
            sys.add_distributed(d)?;
        }
        if !dense_blocks.is_empty() {
            let mut c = Mat::<f64>::zeros(sys.n, sys.n);
            for &(r, col, v) in &sys.c {
                c[(r, col)] += v;
            }
            for (off, cs) in dense_blocks {
                for i in 0..cs.nrows() {
                    for j in 0..cs.ncols() {
                        c[(off + i, off + j)] += cs[(i, j)];
                    }
                }
            }
            sys.dense_c = Some(c);
        }
        Ok(sys)
    }

    /// Whether a DOF is fixed in its part (present in the part's full DOF set but not free).
    fn fixed_or_present(&self, part: usize, dof: &Dof) -> bool {
        self.all_dofs[part].position(dof).is_some()
    }

    fn global(&self, part: usize, dof: &Dof) -> Option<usize> {
        self.part_dofs.get(part)?.position(dof).map(|i| self.offsets[part] + i)
    }

    fn side_terms(&self, joint: &str, part: usize, at: &Attachment, d: usize, axis: [f64; 3], sign: f64, row: &mut Row) -> Result<()> {
        if part >= self.part_dofs.len() {
            return Err(FeError::SolveFailed { model: self.name.clone(), reason: format!("joint `{joint}` names part {part}") });
        }
        let rot = d >= 3;
        let dirs = if rot { [Direction::Rx, Direction::Ry, Direction::Rz] } else { Direction::TRANSLATIONS };
        for k in 0..3 {
            if axis[k] == 0.0 {
                continue;
            }
            let coef = sign * axis[k];
            match at {
                Attachment::Node(n) => {
                    // A fixed DOF contributes nothing; a DOF the node lacks is an error.
                    let dof = Dof::new(*n, dirs[k]);
                    match self.global(part, &dof) {
                        Some(g) => row.push((g, coef)),
                        None => {
                            if !self.fixed_or_present(part, &dof) {
                                return Err(FeError::UnknownDof { model: self.name.clone(), dof, what: format!("joint `{joint}`") });
                            }
                        }
                    }
                }
                Attachment::Patch(vp) => {
                    if rot && vp.kind() != PointKind::Rigid {
                        return Err(FeError::SolveFailed {
                            model: self.name.clone(),
                            reason: format!("joint `{joint}` couples rotations of translational patch `{}`", vp.name()),
                        });
                    }
                    let t = vp.transform();
                    let ti = if rot { 3 + k } else { k };
                    for (j, nd) in vp.nodal_dofs().iter().enumerate() {
                        if let Some(g) = self.global(part, nd) {
                            row.push((g, coef * t[(ti, j)]));
                        }
                    }
                }
            }
        }
        Ok(())
    }

    fn add_row(&mut self, row: Row, law: JointDirection) {
        match law {
            JointDirection::Free => {}
            JointDirection::Rigid => self.constraints.push(row),
            JointDirection::Flexible { stiffness, damping } => {
                for &(a, va) in &row {
                    for &(b, vb) in &row {
                        self.k.push((a, b, stiffness * va * vb));
                        if damping != 0.0 {
                            self.c.push((a, b, damping * va * vb));
                        }
                    }
                }
            }
        }
    }

    fn add_joint(&mut self, j: &FeJoint) -> Result<()> {
        let q = *j.joint.frame();
        for (d, &law) in j.joint.directions().iter().enumerate() {
            if law == JointDirection::Free {
                continue;
            }
            let axis = q[d % 3];
            let mut row = Vec::new();
            self.side_terms(&j.name, j.b.0, &j.b.1, d, axis, 1.0, &mut row)?;
            self.side_terms(&j.name, j.a.0, &j.a.1, d, axis, -1.0, &mut row)?;
            self.add_row(row, law);
        }
        Ok(())
    }

    fn add_distributed(&mut self, dj: &DistributedJoint) -> Result<()> {
        if dj.joint.directions().contains(&JointDirection::Rigid) {
            return Err(FeError::SolveFailed {
                model: self.name.clone(),
                reason: format!("distributed joint `{}` cannot be rigid", dj.name),
            });
        }
        for &(na, nb) in &dj.node_pairs {
            let fj = FeJoint {
                name: dj.name.clone(),
                a: (dj.a_part, Attachment::Node(na)),
                b: (dj.b_part, Attachment::Node(nb)),
                joint: dj.joint.clone(),
            };
            self.add_joint(&fj)?;
        }
        Ok(())
    }

    /// Number of DOFs (free DOFs of all parts) and of rigid constraints.
    pub fn size(&self) -> (usize, usize) {
        (self.n, self.constraints.len())
    }

    /// Receptances from `inputs` to `outputs` (part index, DOF). Output labels are the DOFs,
    /// so they must be unique across parts. A fixed DOF gives a zero row/column.
    pub fn frf(&self, grid: &FrequencyGrid, outputs: &[(usize, Dof)], inputs: &[(usize, Dof)]) -> Result<FrfArray> {
        let locate = |list: &[(usize, Dof)]| -> Result<Vec<Option<usize>>> {
            list.iter()
                .map(|(p, d)| {
                    if *p >= self.part_dofs.len() {
                        return Err(FeError::UnknownDof { model: self.name.clone(), dof: *d, what: format!("part {p}") });
                    }
                    Ok(self.global(*p, d))
                })
                .collect()
        };
        let (oi, ii) = (locate(outputs)?, locate(inputs)?);
        let olabels = DofSet::new(outputs.iter().map(|o| o.1).collect(), "direct outputs")?;
        let ilabels = DofSet::new(inputs.iter().map(|o| o.1).collect(), "direct inputs")?;
        let mut out = FrfArray::zeros(grid.clone(), olabels, ilabels);
        let nt = self.n + self.constraints.len();
        let mut symbolic: Option<SymbolicLu<usize>> = None;
        for f in 0..grid.len() {
            let w = grid.omega(f);
            let mut rhs = Mat::<c64>::zeros(nt, inputs.len());
            for (j, g) in ii.iter().enumerate() {
                if let Some(g) = g {
                    rhs[(*g, j)] = c64::new(1.0, 0.0);
                }
            }
            let trip = self.triplets(w);
            let sol = if let Some(c) = &self.dense_c {
                let mut z = Mat::<c64>::zeros(nt, nt);
                for t in &trip {
                    z[(t.row, t.col)] += t.val;
                }
                for i in 0..self.n {
                    for j in 0..self.n {
                        z[(i, j)] += c64::new(0.0, w * c[(i, j)]);
                    }
                }
                z.partial_piv_lu().solve(&rhs)
            } else {
                let a = SparseColMat::<usize, c64>::try_new_from_triplets(nt, nt, &trip).map_err(|e| FeError::SolveFailed {
                    model: self.name.clone(),
                    reason: format!("sparse build: {e:?}"),
                })?;
                let sym = match &symbolic {
                    Some(s) => s.clone(),
                    None => {
                        let s = SymbolicLu::try_new(a.symbolic()).map_err(|e| FeError::SolveFailed {
                            model: self.name.clone(),
                            reason: format!("symbolic LU: {e:?}"),
                        })?;
                        symbolic = Some(s.clone());
                        s
                    }
                };
                let lu = Lu::try_new_with_symbolic(sym, a.as_ref()).map_err(|e| FeError::SolveFailed {
                    model: self.name.clone(),
                    reason: format!("sparse LU at {} Hz: {e:?}", grid.hz()[f]),
                })?;
                lu.solve(&rhs)
            };
            let mut blk = out.at_mut(f);
            for (i, g) in oi.iter().enumerate() {
                for j in 0..inputs.len() {
                    blk[(i, j)] = g.map_or(c64::new(0.0, 0.0), |g| sol[(g, j)]);
                }
            }
            if out.at(f).col_iter().any(|c| c.iter().any(|z| !z.re.is_finite() || !z.im.is_finite())) {
                return Err(FeError::SolveFailed {
                    model: self.name.clone(),
                    reason: format!("singular coupled system at {} Hz", grid.hz()[f]),
                });
            }
        }
        Ok(out)
    }

    /// Complex triplets of [[K − ω²M + iωC, Gᵀ], [G, 0]] (the sparse part; dense C added apart).
    fn triplets(&self, w: f64) -> Vec<Triplet<usize, usize, c64>> {
        let mut t = Vec::with_capacity(self.k.len() + self.m.len() + self.c.len() + 2 * self.constraints.len() * 8);
        t.extend(self.k.iter().map(|&(r, c, v)| Triplet::new(r, c, c64::new(v, 0.0))));
        t.extend(self.m.iter().map(|&(r, c, v)| Triplet::new(r, c, c64::new(-w * w * v, 0.0))));
        t.extend(self.c.iter().map(|&(r, c, v)| Triplet::new(r, c, c64::new(0.0, w * v))));
        for (l, row) in self.constraints.iter().enumerate() {
            let lr = self.n + l;
            for &(g, v) in row {
                t.push(Triplet::new(lr, g, c64::new(v, 0.0)));
                t.push(Triplet::new(g, lr, c64::new(v, 0.0)));
            }
        }
        // The multiplier block's diagonal is structurally present (zero) so the pattern is
        // identical at every frequency and the symbolic factorisation can be reused.
        for l in 0..self.constraints.len() {
            t.push(Triplet::new(self.n + l, self.n + l, c64::new(0.0, 0.0)));
        }
        t
    }
}
