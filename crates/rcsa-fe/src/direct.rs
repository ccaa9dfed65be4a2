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
use rcsa_core::{
    c64, Direction, Dof, DofSet, FrequencyGrid, FrfArray, Joint, JointDirection, ModalModel, PointKind, VirtualPoint,
};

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
    /// Per part: rotation from its body frame to the frame joints are given in.
    rotations: Vec<[[f64; 3]; 3]>,
}

/// The identity rotation: parts whose body frames are the joints' frame.
const IDENTITY: [[f64; 3]; 3] = [[1.0, 0.0, 0.0], [0.0, 1.0, 0.0], [0.0, 0.0, 1.0]];

type Row = Vec<(usize, f64)>;

impl CoupledFeSystem {
    /// Assembles the coupled system. `modal[i]` may supply the full modal basis of part i
    /// (needed for modal damping; computed if absent). Every part's body frame is the frame
    /// the joints are given in.
    pub fn new(
        name: &str,
        parts: &[&FeModel],
        modal: &[Option<&ModalModel>],
        joints: &[FeJoint],
        distributed: &[DistributedJoint],
    ) -> Result<Self> {
        Self::with_rotations(name, parts, modal, &vec![IDENTITY; parts.len()], joints, distributed)
    }

    /// [`CoupledFeSystem::new`] for parts whose body frames are rotated: `rotations[i]` maps
    /// part i's body-frame vectors into the frame the joints (their axes) are given in, as a
    /// machine pose places tilted or turned bodies. A joint row Qᵀ(u_b − u_a) in that frame is
    /// (R_bᵀQ)ᵀ u_b − (R_aᵀQ)ᵀ u_a in body-frame DOFs. Patches and outputs stay in body frames.
    pub fn with_rotations(
        name: &str,
        parts: &[&FeModel],
        modal: &[Option<&ModalModel>],
        rotations: &[[[f64; 3]; 3]],
        joints: &[FeJoint],
        distributed: &[DistributedJoint],
    ) -> Result<Self> {
        if rotations.len() != parts.len() {
            return Err(FeError::SolveFailed {
                model: name.into(),
                reason: format!("{} rotations for {} parts", rotations.len(), parts.len()),
            });
        }
        let mut sys = Self {
            rotations: rotations.to_vec(),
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
            sys.c.extend(shift(&asm.c, off));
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
                    let d: Vec<f64> = (0..full.nmodes())
                        .map(|r| 2.0 * full.zeta()[r] * full.omega()[r])
                        .collect();
                    let nf = asm.nfree();
                    let cs = Mat::<f64>::from_fn(nf, nf, |i, j| {
                        (0..d.len()).map(|r| mphi[(i, r)] * d[r] * mphi[(j, r)]).sum()
                    });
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
            // Only the modal blocks: the sparse C (Rayleigh parts, joint dampers) enters through
            // the triplets on both solve paths.
            let mut c = Mat::<f64>::zeros(sys.n, sys.n);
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

    fn side_terms(
        &self,
        joint: &str,
        part: usize,
        at: &Attachment,
        d: usize,
        axis: [f64; 3],
        sign: f64,
        row: &mut Row,
    ) -> Result<()> {
        if part >= self.part_dofs.len() {
            return Err(FeError::SolveFailed {
                model: self.name.clone(),
                reason: format!("joint `{joint}` names part {part}"),
            });
        }
        let rot = d >= 3;
        let dirs = if rot {
            [Direction::Rx, Direction::Ry, Direction::Rz]
        } else {
            Direction::TRANSLATIONS
        };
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
                                return Err(FeError::UnknownDof {
                                    model: self.name.clone(),
                                    dof,
                                    what: format!("joint `{joint}`"),
                                });
                            }
                        }
                    }
                }
                Attachment::Patch(vp) => {
                    if rot && vp.kind() != PointKind::Rigid {
                        return Err(FeError::SolveFailed {
                            model: self.name.clone(),
                            reason: format!(
                                "joint `{joint}` couples rotations of translational patch `{}`",
                                vp.name()
                            ),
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
            // The axis in each side's body frame: Rᵀ q (rotation vectors transform alike).
            let in_body = |part: usize| -> [f64; 3] {
                let r = self.rotations.get(part).unwrap_or(&IDENTITY);
                let v = [0, 1, 2].map(|c| (0..3).map(|i| r[i][c] * axis[i]).sum::<f64>());
                // Keep exact zeros exact, so axis-aligned joints stay sparse in body frames.
                v.map(|x| if x.abs() < 1e-15 { 0.0 } else { x })
            };
            let mut row = Vec::new();
            self.side_terms(&j.name, j.b.0, &j.b.1, d, in_body(j.b.0), 1.0, &mut row)?;
            self.side_terms(&j.name, j.a.0, &j.a.1, d, in_body(j.a.0), -1.0, &mut row)?;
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

    /// Undamped natural frequencies (Hz, ascending, rigid-body modes as 0) of the coupled
    /// system, with rigid joints eliminated through the null space of their constraints.
    /// Dense: meant for the small systems of tests and examples.
    pub fn natural_frequencies_hz(&self) -> Result<Vec<f64>> {
        let k = crate::model::to_dense(self.n, &self.k);
        let m = crate::model::to_dense(self.n, &self.m);
        let (kr, mr) = if self.constraints.is_empty() {
            (k, m)
        } else {
            let g = Mat::<f64>::from_fn(self.constraints.len(), self.n, |r, c| {
                self.constraints[r].iter().filter(|t| t.0 == c).map(|t| t.1).sum()
            });
            let svd = g.svd().map_err(|e| FeError::SolveFailed {
                model: self.name.clone(),
                reason: format!("SVD: {e:?}"),
            })?;
            let s = svd.S().column_vector();
            let smax = (0..s.nrows()).map(|i| s[i]).fold(0.0, f64::max);
            let rank = (0..s.nrows()).filter(|&i| s[i] > 1e-12 * smax).count();
            let nullspace = svd.V().subcols(rank, self.n - rank).to_owned();
            (
                nullspace.transpose() * &k * &nullspace,
                nullspace.transpose() * &m * &nullspace,
            )
        };
        let (lambda, _) = crate::eigen::generalized_eigen(&self.name, &kr, &mr)?;
        let lmax = lambda.iter().fold(0.0f64, |a, &b| a.max(b));
        Ok(lambda
            .iter()
            .map(|&l| {
                if l < 1e-10 * lmax {
                    0.0
                } else {
                    l.sqrt() / (2.0 * std::f64::consts::PI)
                }
            })
            .collect())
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
                        return Err(FeError::UnknownDof {
                            model: self.name.clone(),
                            dof: *d,
                            what: format!("part {p}"),
                        });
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
            // Symmetric diagonal scaling D Z D: substructures of very different stiffness (a
            // steel box next to a soft spring chain) make Z badly graded, and scaling keeps the
            // reference accurate to far below the tolerances it is used for.
            let d = self.scaling(w);
            for (i, g) in ii.iter().enumerate() {
                if let Some(g) = g {
                    rhs[(*g, i)] = c64::new(d[*g], 0.0);
                }
            }
            let trip: Vec<Triplet<usize, usize, c64>> = self
                .triplets(w)
                .into_iter()
                .map(|t| Triplet::new(t.row, t.col, t.val * (d[t.row] * d[t.col])))
                .collect();
            let scaled = if let Some(c) = &self.dense_c {
                let mut z = Mat::<c64>::zeros(nt, nt);
                for t in &trip {
                    z[(t.row, t.col)] += t.val;
                }
                for i in 0..self.n {
                    for j in 0..self.n {
                        z[(i, j)] += c64::new(0.0, w * c[(i, j)] * d[i] * d[j]);
                    }
                }
                let lu = z.partial_piv_lu();
                let mut x = lu.solve(&rhs);
                // Iterative refinement with residuals in double-double precision: the reference
                // must be more accurate than what it checks, also near lightly damped resonances.
                for _ in 0..3 {
                    let r = residual_dense(&z, &x, &rhs);
                    x += lu.solve(&r);
                }
                x
            } else {
                let a = SparseColMat::<usize, c64>::try_new_from_triplets(nt, nt, &trip).map_err(|e| {
                    FeError::SolveFailed {
                        model: self.name.clone(),
                        reason: format!("sparse build: {e:?}"),
                    }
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
                let mut x = lu.solve(&rhs);
                for _ in 0..3 {
                    let r = residual_triplets(nt, &trip, &x, &rhs);
                    x += lu.solve(&r);
                }
                x
            };
            let sol = Mat::<c64>::from_fn(nt, inputs.len(), |i, j| scaled[(i, j)] * d[i]);
            let mut blk = out.at_mut(f);
            for (i, g) in oi.iter().enumerate() {
                for j in 0..inputs.len() {
                    blk[(i, j)] = g.map_or(c64::new(0.0, 0.0), |g| sol[(g, j)]);
                }
            }
            if out
                .at(f)
                .col_iter()
                .any(|c| c.iter().any(|z| !z.re.is_finite() || !z.im.is_finite()))
            {
                return Err(FeError::SolveFailed {
                    model: self.name.clone(),
                    reason: format!("singular coupled system at {} Hz", grid.hz()[f]),
                });
            }
        }
        Ok(out)
    }

    /// Diagonal scaling: 1/√(|K_ii| + ω²|M_ii| + ω|C_ii|) on DOFs, and for each multiplier
    /// the reciprocal of its largest scaled constraint coefficient.
    fn scaling(&self, w: f64) -> Vec<f64> {
        let mut diag = vec![0.0f64; self.n];
        for &(r, c, v) in &self.k {
            if r == c {
                diag[r] += v.abs();
            }
        }
        for &(r, c, v) in &self.m {
            if r == c {
                diag[r] += w * w * v.abs();
            }
        }
        for &(r, c, v) in &self.c {
            if r == c {
                diag[r] += w * v.abs();
            }
        }
        if let Some(c) = &self.dense_c {
            for i in 0..self.n {
                diag[i] += w * c[(i, i)].abs();
            }
        }
        let mut d: Vec<f64> = diag
            .iter()
            .map(|&x| if x > 0.0 && x.is_finite() { 1.0 / x.sqrt() } else { 1.0 })
            .collect();
        for row in &self.constraints {
            let m = row.iter().map(|&(g, v)| (v * d[g]).abs()).fold(0.0f64, f64::max);
            d.push(if m > 0.0 { 1.0 / m } else { 1.0 });
        }
        d
    }

    /// Complex triplets of [[K − ω²M + iωC, Gᵀ], [G, 0]] (the sparse part; dense C added apart).
    fn triplets(&self, w: f64) -> Vec<Triplet<usize, usize, c64>> {
        let mut t = Vec::with_capacity(self.k.len() + self.m.len() + self.c.len() + 2 * self.constraints.len() * 8);
        t.extend(self.k.iter().map(|&(r, c, v)| Triplet::new(r, c, c64::new(v, 0.0))));
        t.extend(
            self.m
                .iter()
                .map(|&(r, c, v)| Triplet::new(r, c, c64::new(-w * w * v, 0.0))),
        );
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

/// Double-double accumulator (error-free transformations with FMA), for residuals r = b − A x
/// that keep their digits when A x nearly cancels b.
#[derive(Clone, Copy, Default)]
struct Dd {
    hi: f64,
    lo: f64,
}

impl Dd {
    fn add(&mut self, v: f64) {
        let s = self.hi + v;
        let bb = s - self.hi;
        let err = (self.hi - (s - bb)) + (v - bb);
        self.hi = s;
        self.lo += err;
    }

    /// Adds a·b exactly (product and its rounding error).
    fn add_prod(&mut self, a: f64, b: f64) {
        let p = a * b;
        let e = a.mul_add(b, -p);
        self.add(p);
        self.lo += e;
    }

    fn value(self) -> f64 {
        self.hi + self.lo
    }
}

/// Accumulates −a·x (complex) into (re, im).
fn sub_cprod(re: &mut Dd, im: &mut Dd, a: c64, x: c64) {
    re.add_prod(-a.re, x.re);
    re.add_prod(a.im, x.im);
    im.add_prod(-a.re, x.im);
    im.add_prod(-a.im, x.re);
}

fn residual_dense(z: &Mat<c64>, x: &Mat<c64>, b: &Mat<c64>) -> Mat<c64> {
    Mat::from_fn(b.nrows(), b.ncols(), |i, j| {
        let (mut re, mut im) = (Dd::default(), Dd::default());
        re.add(b[(i, j)].re);
        im.add(b[(i, j)].im);
        for k in 0..z.ncols() {
            sub_cprod(&mut re, &mut im, z[(i, k)], x[(k, j)]);
        }
        c64::new(re.value(), im.value())
    })
}

fn residual_triplets(n: usize, a: &[Triplet<usize, usize, c64>], x: &Mat<c64>, b: &Mat<c64>) -> Mat<c64> {
    let mut acc = vec![(Dd::default(), Dd::default()); n * b.ncols()];
    for i in 0..n {
        for j in 0..b.ncols() {
            acc[i * b.ncols() + j].0.add(b[(i, j)].re);
            acc[i * b.ncols() + j].1.add(b[(i, j)].im);
        }
    }
    for t in a {
        for j in 0..b.ncols() {
            let (re, im) = &mut acc[t.row * b.ncols() + j];
            sub_cprod(re, im, t.val, x[(t.col, j)]);
        }
    }
    Mat::from_fn(n, b.ncols(), |i, j| {
        let (re, im) = acc[i * b.ncols() + j];
        c64::new(re.value(), im.value())
    })
}
