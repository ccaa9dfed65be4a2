//! Direct FRF of a coupled full-order model (THEORY §6): the verification reference.
//!
//! Joints act between the least-squares rigid motions of node patches (the same idealisation as
//! FBS with virtual points): K_tot = blockdiag(K_s) + Gᵀ k G, C_tot = blockdiag(C_s) + Gᵀ c G,
//! rigid directions enter as Lagrange-multiplier constraints G u = 0. A second joint kind,
//! distributed springs between node pairs, is the idealisation the paper compared against.
//! Solved per frequency with faer's sparse LU on one merged pattern (symbolic factorisation
//! reused). Modal damping (C = MΦ diag(2ζω) ΦᵀM, a full matrix per part) enters as a dense block
//! of the sparse matrix for a part with its every mode, as a low-rank term around the sparse LU
//! for a part known by its lowest modes (the `low_rank_damping` module), or, on request, through
//! one dense LU of the whole system. Where every damping can be a low-rank term (joint dampers
//! as rank-one columns), each line factors the real K − ω²M instead of a complex matrix
//! ([`CoupledFeSystem::factors_real`]).

use faer::linalg::solvers::Solve;
use faer::sparse::linalg::solvers::{Lu, SymbolicLu};
use faer::sparse::{SparseColMat, SymbolicSparseColMat};
use faer::Mat;
use rayon::prelude::*;
use rcsa_core::{
    c64, Direction, Dof, DofSet, FrequencyGrid, FrfArray, Joint, JointDirection, ModalModel, PointKind, VirtualPoint,
};

use crate::double_double::{sub_cprod, Dd, Halves};
use crate::eigen::{modal_analysis, ModalOptions};
use crate::error::{FeError, Result};
use crate::low_rank_damping::{LowRankSolver, ModalDamping, SparseFactor};
use crate::model::{Damping, FeModel};
use crate::refinement::refine;

/// A line is taken from the real factorization of K − ω²M only when refinement brings its
/// residual to this fraction of the load. A residual ρ moves the outputs by about κ·ρ of their
/// scale (κ, the line's output condition, stayed below 0.2 on lines exactly at the coupled
/// resonances of `tests/low_rank_damping.rs`); near a resonance of the undamped part the
/// Woodbury form cancels digits that refinement may not recover (residuals of 1e-9 seen there),
/// and such a line is solved again with the complex factorization, which holds the damping and
/// needs no cancellation.
const REAL_FACTOR_RESIDUAL: f64 = 1e-12;

/// Which modes a part's modal damping acts on.
#[derive(Debug, Clone, Copy, PartialEq, Eq, Default)]
pub enum DampedModes {
    /// Every mode: the modal basis given for a part must be complete (it is computed when
    /// absent), so C = MΦ diag(2ζω) ΦᵀM is the damping of the whole structure.
    #[default]
    Every,
    /// The modes given, which may be the lowest few of a sparse solve: C damps those modes
    /// with their ratios, and the part's higher modes are undamped. A partial basis must be
    /// M-orthogonal to the modes it leaves out (true of eigenvectors), so that C leaves them
    /// undamped rather than coupling them.
    Given,
}

/// How modal damping enters the per-frequency solves.
#[derive(Debug, Clone, Copy, PartialEq, Eq, Default)]
pub enum DampingSolve {
    /// Part by part: a part with its every mode (small enough for dense modal analysis) adds
    /// its C as a dense block of the sparse matrix; a part with its lowest modes only enters
    /// as a low-rank term.
    #[default]
    Auto,
    /// One dense LU of the whole system per frequency, C assembled as a full matrix.
    Dense,
    /// Every part's C as a low-rank (Woodbury) term around the sparse LU: the cost grows with
    /// the number of damped modes, not with the square of the part's DOFs.
    LowRank,
}

/// Options of [`CoupledFeSystem::new`].
#[derive(Debug, Clone, Copy, PartialEq, Eq, Default)]
pub struct DirectOptions {
    /// Which modes modal damping acts on.
    pub damped_modes: DampedModes,
    /// How modal damping is solved.
    pub solve: DampingSolve,
}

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

/// One part of a [`CoupledFeSystem`]: its FE model, optionally its modal basis (needed for modal
/// damping; computed if absent), and the rotation from its body frame to the frame the joints
/// are given in.
#[derive(Debug, Clone, Copy)]
pub struct Part<'a> {
    /// The FE model.
    pub model: &'a FeModel,
    /// Its modal basis, if already computed.
    pub modal: Option<&'a ModalModel>,
    /// Maps the part's body-frame vectors into the joints' frame, as a machine pose places
    /// tilted or turned bodies: a joint row Qᵀ(u_b − u_a) in that frame is
    /// (R_bᵀQ)ᵀ u_b − (R_aᵀQ)ᵀ u_a in body-frame DOFs. Patches and outputs stay in body frames.
    pub rotation: [[f64; 3]; 3],
}

impl<'a> Part<'a> {
    /// A part whose body frame is the joints' frame, its modes computed when needed.
    pub fn new(model: &'a FeModel) -> Self {
        Self {
            model,
            modal: None,
            rotation: IDENTITY,
        }
    }

    /// The same part with its modal basis given.
    pub fn with_modal(self, modal: &'a ModalModel) -> Self {
        Self {
            modal: Some(modal),
            ..self
        }
    }

    /// The same part rotated into the joints' frame by `rotation`.
    pub fn rotated(self, rotation: [[f64; 3]; 3]) -> Self {
        Self { rotation, ..self }
    }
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
    /// The modal C = U diag(d) Uᵀ of each part that enters as a low-rank term.
    modal_damping: Vec<ModalDamping>,
    /// Every modal C assembled densely, on the dense path only ([`DampingSolve::Dense`]).
    dense_c: Option<Mat<f64>>,
    constraints: Vec<Vec<(usize, f64)>>,
    /// Each damped flexible joint direction: its row g and coefficient c (C gets c g gᵀ).
    /// Its row.len()² entries are in `c` too; this is the same damping as a rank-one term each.
    dampers: Vec<(Row, f64)>,
    /// Per part: rotation from its body frame to the frame joints are given in.
    rotations: Vec<[[f64; 3]; 3]>,
}

/// The most damped joint directions [`CoupledFeSystem::factors_real`] takes as rank-one terms:
/// each costs a solve per line, and distributed springs can bring thousands.
pub const REAL_FACTOR_MAX_DAMPERS: usize = 256;

/// The identity rotation: parts whose body frames are the joints' frame.
const IDENTITY: [[f64; 3]; 3] = [[1.0, 0.0, 0.0], [0.0, 1.0, 0.0], [0.0, 0.0, 1.0]];

type Row = Vec<(usize, f64)>;

/// K (with the constraint rows and columns), M and C summed onto one CSC pattern, so each
/// frequency fills the values of K − ω²M + iωC without sorting triplets.
#[derive(Debug)]
struct Pattern {
    symbolic: SymbolicSparseColMat<usize>,
    /// Row and column of each stored entry.
    row: Vec<usize>,
    col: Vec<usize>,
    k: Vec<f64>,
    m: Vec<f64>,
    c: Vec<f64>,
}

impl CoupledFeSystem {
    /// Assembles the coupled system of `parts` joined by `joints` and `distributed` springs.
    /// `options` choose which modes modal damping acts on and how it is solved: with
    /// [`DampedModes::Given`], a part's modal basis may hold its lowest modes only (a sparse
    /// solve's): the reference then damps those modes and leaves the others undamped, the
    /// structure FBS with those modes describes up to truncation.
    pub fn new(
        name: &str,
        parts: &[Part<'_>],
        joints: &[FeJoint],
        distributed: &[DistributedJoint],
        options: &DirectOptions,
    ) -> Result<Self> {
        let rotations: Vec<[[f64; 3]; 3]> = parts.iter().map(|p| p.rotation).collect();
        let mut sys = Self {
            rotations,
            name: name.into(),
            part_dofs: Vec::new(),
            all_dofs: Vec::new(),
            offsets: vec![0],
            n: 0,
            k: Vec::new(),
            m: Vec::new(),
            c: Vec::new(),
            modal_damping: Vec::new(),
            dense_c: None,
            constraints: Vec::new(),
            dampers: Vec::new(),
        };
        let mut dense_parts = Vec::new();
        for part in parts {
            let fe = part.model;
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
                    let full = match part.modal {
                        Some(mm) => mm,
                        None => {
                            owned = modal_analysis(fe, &ModalOptions::default())?;
                            &owned
                        }
                    };
                    if full.nmodes() > asm.nfree()
                        || (full.nmodes() < asm.nfree() && options.damped_modes == DampedModes::Every)
                    {
                        return Err(FeError::InvalidDamping {
                            model: fe.name().into(),
                            reason: format!(
                                "modal damping needs the full modal basis ({} modes), got {}{}",
                                asm.nfree(),
                                full.nmodes(),
                                if full.nmodes() < asm.nfree() {
                                    " (DampedModes::Given damps the given modes only)"
                                } else {
                                    ""
                                }
                            ),
                        });
                    }
                    let md = ModalDamping::new(off, &asm, full)?;
                    match options.solve {
                        DampingSolve::Dense => dense_parts.push(md),
                        DampingSolve::Auto if full.nmodes() == asm.nfree() => sys.c.extend(md.entries()),
                        _ => sys.modal_damping.push(md),
                    }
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
        if !dense_parts.is_empty() {
            // Only the modal blocks: the sparse C (Rayleigh parts, joint dampers) enters through
            // the triplets on every solve path.
            let mut c = Mat::<f64>::zeros(sys.n, sys.n);
            for md in &dense_parts {
                md.add_dense(&mut c);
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
                if damping != 0.0 {
                    self.dampers.push((row, damping));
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

    /// Whether [`CoupledFeSystem::frf`] solves with one dense LU of the whole system (modal
    /// damping through [`DampingSolve::Dense`]) rather than a sparse LU.
    pub fn is_dense(&self) -> bool {
        self.dense_c.is_some()
    }

    /// The number of damped modes that enter the sparse solves as a low-rank term.
    pub fn low_rank_modes(&self) -> usize {
        self.modal_damping.iter().map(|md| md.d.len()).sum()
    }

    /// Whether [`CoupledFeSystem::frf`] factors a real matrix per line: K − ω²M with the
    /// constraints, every damping (modal and joint dampers) entering as a low-rank term. True
    /// when the sparse path is taken, no part damps through the sparse matrix (Rayleigh
    /// damping, dashpot elements, a complete basis's modal C as a dense block) and there are at
    /// most [`REAL_FACTOR_MAX_DAMPERS`] damped joint directions. A real factorization has a
    /// quarter of a complex one's arithmetic and half its memory. A line whose refinement does
    /// not converge on it is solved again with the complex factorization.
    pub fn factors_real(&self) -> bool {
        let damper_entries: usize = self.dampers.iter().map(|(row, _)| row.len() * row.len()).sum();
        self.dense_c.is_none() && self.c.len() == damper_entries && self.dampers.len() <= REAL_FACTOR_MAX_DAMPERS
    }

    /// Number of DOFs (free DOFs of all parts) and of rigid constraints.
    pub fn size(&self) -> (usize, usize) {
        (self.n, self.constraints.len())
    }

    /// Receptances from `inputs` to `outputs` (part index, DOF). Output labels are the DOFs,
    /// so they must be unique across parts. A fixed DOF gives a zero row/column. The lines are
    /// solved on the rayon pool, as many at once as it has threads, each with its own
    /// factorisation (memory grows with the pool); the result does not depend on the count.
    pub fn frf(&self, grid: &FrequencyGrid, outputs: &[(usize, Dof)], inputs: &[(usize, Dof)]) -> Result<FrfArray> {
        let olabels = DofSet::new(outputs.iter().map(|o| o.1).collect(), "direct outputs")?;
        let ilabels = DofSet::new(inputs.iter().map(|o| o.1).collect(), "direct inputs")?;
        self.frf_labelled(grid, outputs, inputs, olabels, ilabels)
    }

    /// As [`CoupledFeSystem::frf`], with the result's rows and columns labelled by the caller
    /// (one label per output and input, in order), so that parts may share node numbers.
    pub fn frf_labelled(
        &self,
        grid: &FrequencyGrid,
        outputs: &[(usize, Dof)],
        inputs: &[(usize, Dof)],
        olabels: DofSet,
        ilabels: DofSet,
    ) -> Result<FrfArray> {
        if olabels.len() != outputs.len() || ilabels.len() != inputs.len() {
            return Err(FeError::SolveFailed {
                model: self.name.clone(),
                reason: format!(
                    "{} output and {} input labels for {} outputs and {} inputs",
                    olabels.len(),
                    ilabels.len(),
                    outputs.len(),
                    inputs.len()
                ),
            });
        }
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
        let mut out = FrfArray::zeros(grid.clone(), olabels, ilabels);
        let nt = self.n + self.constraints.len();
        let pattern = self.pattern()?;
        // The sparse LU's symbolic analysis depends on the pattern only: once for every line.
        let symbolic = match self.dense_c {
            Some(_) => None,
            None => Some(
                SymbolicLu::try_new(pattern.symbolic.as_ref()).map_err(|e| FeError::SolveFailed {
                    model: self.name.clone(),
                    reason: format!("symbolic LU: {e:?}"),
                })?,
            ),
        };
        let factors_real = self.factors_real();
        // Lines are independent: solved in parallel (each holds its own factorization), written
        // in line order, and the first failing line in order is the error reported.
        let line = |f: usize| -> Result<Mat<c64>> {
            let w = grid.omega(f);
            let mut rhs = Mat::<c64>::zeros(nt, inputs.len());
            // Symmetric diagonal scaling D Z D: substructures of very different stiffness (a
            // steel box next to a soft spring chain) make Z badly graded, and scaling keeps the
            // reference accurate to far below the tolerances it is used for.
            let d = self.scaling(w);
            for (i, g) in ii.iter().enumerate() {
                if let Some(g) = g {
                    rhs[(*g, i)] = c64::new(d[*g], 0.0);
                }
            }
            let p = &pattern;
            let values: Vec<c64> = (0..p.row.len())
                .map(|e| c64::new(p.k[e] - w * w * p.m[e], w * p.c[e]) * (d[p.row[e]] * d[p.col[e]]))
                .collect();
            let scaled = if let Some(c) = &self.dense_c {
                let mut z = Mat::<c64>::zeros(nt, nt);
                for (e, v) in values.iter().enumerate() {
                    z[(p.row[e], p.col[e])] += v;
                }
                for i in 0..self.n {
                    for j in 0..self.n {
                        z[(i, j)] += c64::new(0.0, w * c[(i, j)] * d[i] * d[j]);
                    }
                }
                let lu = z.partial_piv_lu();
                // Iterative refinement with residuals in double-double precision: the reference
                // must be more accurate than what it checks, also near lightly damped resonances.
                refine(lu.solve(&rhs), |r| lu.solve(r), |x| residual_dense(&z, x, &rhs)).x
            } else {
                let a = SparseColMat::<usize, c64>::new(p.symbolic.clone(), values);
                let sym = symbolic.clone().expect("analysed for the sparse path");
                let lu_failed = |e: faer::sparse::linalg::LuError| FeError::SolveFailed {
                    model: self.name.clone(),
                    reason: format!("sparse LU at {} Hz: {e:?}", grid.hz()[f]),
                };
                // Without damping this is the plain sparse solve; with it, the Woodbury form,
                // whose two terms cancel near the undamped sparse part's resonances: the
                // refinement against the whole operator (the joint dampers in `a`, the modal
                // damping as its low-rank term) recovers those digits. The residual of the
                // solution returned is at round-off unless the Woodbury form lost every digit (a
                // line almost exactly on such a resonance), where refinement cannot recover it.
                let solve_with = |factor: SparseFactor<'_>, dampers: &[(Row, f64)]| {
                    let solver = LowRankSolver::new(factor, &self.modal_damping, dampers, &d, w);
                    let refined = refine(
                        solver.solve(rhs.as_ref()),
                        |r| solver.solve(r),
                        |x| residual_sparse(p, a.val(), x, &rhs, &solver.apply_modal(x.as_ref())),
                    );
                    let relative = refined.residual / rhs.norm_max();
                    (refined, relative, solver.rank())
                };
                let mut on_real = None;
                if factors_real {
                    let real =
                        SparseColMat::<usize, f64>::new(p.symbolic.clone(), a.val().iter().map(|v| v.re).collect());
                    let lu = Lu::try_new_with_symbolic(sym.clone(), real.as_ref()).map_err(lu_failed)?;
                    let (refined, relative, rank) = solve_with(SparseFactor::Real(&lu), &self.dampers);
                    if rank == 0 || relative <= REAL_FACTOR_RESIDUAL {
                        on_real = Some(refined);
                    }
                }
                let refined = match on_real {
                    Some(refined) => refined,
                    // The complex factorization, joint dampers inside it: what a line the real
                    // one could not refine falls back to, and every line of a system it does not
                    // apply to.
                    None => {
                        let lu = Lu::try_new_with_symbolic(sym, a.as_ref()).map_err(lu_failed)?;
                        let (refined, relative, _) = solve_with(SparseFactor::Complex(&lu), &[]);
                        if self.low_rank_modes() > 0 && !(relative <= 1e-6) {
                            return Err(FeError::SolveFailed {
                                model: self.name.clone(),
                                reason: format!(
                                    "the low-rank damping solve did not converge at {} Hz (residual {relative:.1e} of the load)",
                                    grid.hz()[f]
                                ),
                            });
                        }
                        refined
                    }
                };
                refined.x
            };
            let blk = Mat::<c64>::from_fn(oi.len(), inputs.len(), |i, j| {
                oi[i].map_or(c64::new(0.0, 0.0), |g| scaled[(g, j)] * d[g])
            });
            if blk
                .col_iter()
                .any(|c| c.iter().any(|z| !z.re.is_finite() || !z.im.is_finite()))
            {
                return Err(FeError::SolveFailed {
                    model: self.name.clone(),
                    reason: format!("singular coupled system at {} Hz", grid.hz()[f]),
                });
            }
            Ok(blk)
        };
        let blocks: Vec<Result<Mat<c64>>> = (0..grid.len()).into_par_iter().map(line).collect();
        for (f, blk) in blocks.into_iter().enumerate() {
            out.at_mut(f).copy_from(blk?);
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
        for md in &self.modal_damping {
            md.add_diagonal(w, &mut diag);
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

    /// The merged pattern of [[K − ω²M + iωC, Gᵀ], [G, 0]] (the sparse part; a dense C is
    /// added apart). Every matrix gets an explicit zero wherever another has an entry, so the
    /// three share one symbolic structure and their value arrays line up. The triplets of all
    /// three are sorted once, by column then row, and summed into the shared positions: joint
    /// rows are dense over their patches, so a machine's joints bring millions of them.
    fn pattern(&self) -> Result<Pattern> {
        let nt = self.n + self.constraints.len();
        let (k_len, m_len, c_len) = (self.k.len(), self.m.len(), self.c.len());
        let g_len: usize = self.constraints.iter().map(|row| 2 * row.len() + 1).sum();
        // (column, row, which matrix, value); the multiplier block's diagonal is structurally
        // present (zero) so the LU's pattern is the same at every frequency.
        let mut entries: Vec<(usize, usize, u8, f64)> = Vec::with_capacity(k_len + g_len + m_len + c_len);
        entries.extend(self.k.iter().map(|&(r, c, v)| (c, r, 0, v)));
        for (l, row) in self.constraints.iter().enumerate() {
            let lr = self.n + l;
            for &(g, v) in row {
                entries.push((g, lr, 0, v));
                entries.push((lr, g, 0, v));
            }
            entries.push((lr, lr, 0, 0.0));
        }
        entries.extend(self.m.iter().map(|&(r, c, v)| (c, r, 1, v)));
        entries.extend(self.c.iter().map(|&(r, c, v)| (c, r, 2, v)));
        if let Some(&(c, r, _, _)) = entries.iter().find(|e| e.0 >= nt || e.1 >= nt) {
            return Err(FeError::SolveFailed {
                model: self.name.clone(),
                reason: format!("sparse build: entry ({r}, {c}) outside the {nt} × {nt} system"),
            });
        }
        // Stable, so duplicates are summed in the order they were assembled.
        entries.sort_by_key(|e| (e.0, e.1));
        let mut col_ptr = vec![0usize; nt + 1];
        let (mut row, mut col) = (Vec::new(), Vec::new());
        let mut values = [Vec::new(), Vec::new(), Vec::new()];
        let mut last = None;
        for (c, r, which, v) in entries {
            if last != Some((c, r)) {
                last = Some((c, r));
                row.push(r);
                col.push(c);
                col_ptr[c + 1] += 1;
                for a in &mut values {
                    a.push(0.0);
                }
            }
            *values[which as usize].last_mut().expect("pushed above") += v;
        }
        for j in 0..nt {
            col_ptr[j + 1] += col_ptr[j];
        }
        let [k, m, c] = values;
        Ok(Pattern {
            symbolic: SymbolicSparseColMat::new_checked(nt, nt, col_ptr, None, row.clone()),
            row,
            col,
            k,
            m,
            c,
        })
    }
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

/// b − (A + L) x with A (`values` on `p`'s pattern) summed in double-double and `lx` = L x,
/// the low-rank term, in working precision: a backward error of order nε in its factors, as
/// rounding a dense C's entries is on the dense path.
fn residual_sparse(p: &Pattern, values: &[c64], x: &Mat<c64>, b: &Mat<c64>, lx: &Mat<c64>) -> Mat<c64> {
    let (n, nc) = (b.nrows(), b.ncols());
    let mut acc = vec![(Dd::default(), Dd::default()); n * nc];
    for i in 0..n {
        for j in 0..nc {
            acc[i * nc + j].0.add(b[(i, j)].re);
            acc[i * nc + j].1.add(b[(i, j)].im);
            acc[i * nc + j].0.add(-lx[(i, j)].re);
            acc[i * nc + j].1.add(-lx[(i, j)].im);
        }
    }
    // −a·x per entry and right-hand side, as `sub_cprod` sums it, each factor split once.
    let xs: Vec<(Halves, Halves)> = (0..n)
        .flat_map(|k| (0..nc).map(move |j| (k, j)))
        .map(|(k, j)| (Halves::of(x[(k, j)].re), Halves::of(x[(k, j)].im)))
        .collect();
    for (e, &v) in values.iter().enumerate() {
        let (i, k) = (p.row[e], p.col[e]);
        let (re_neg, im) = (Halves::of(v.re).neg(), Halves::of(v.im));
        let im_neg = im.neg();
        for j in 0..nc {
            let (xr, xi) = xs[k * nc + j];
            let (acc_re, acc_im) = &mut acc[i * nc + j];
            acc_re.add_split_prod(re_neg, xr);
            acc_re.add_split_prod(im, xi);
            acc_im.add_split_prod(re_neg, xi);
            acc_im.add_split_prod(im_neg, xr);
        }
    }
    Mat::from_fn(n, b.ncols(), |i, j| {
        let (re, im) = acc[i * b.ncols() + j];
        c64::new(re.value(), im.value())
    })
}
