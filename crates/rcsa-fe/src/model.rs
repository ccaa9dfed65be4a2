//! Small FE models: nodes, elements, fixed DOFs, damping, and sparse assembly on the free DOFs.

use std::collections::{HashMap, HashSet};

use faer::sparse::{SparseColMat, Triplet};
use rcsa_core::{Direction, Dof, DofSet, VirtualPoint};

use crate::element;
use crate::error::{FeError, Result};
use crate::material::{Material, Section};
use crate::mesh::{BeamLine, BoxMesh};

/// An element of an [`FeModel`].
#[derive(Debug, Clone)]
pub enum Element {
    /// Two-node 3-D beam; `orientation` fixes the local y axis (any vector not along the beam).
    Beam {
        /// End nodes.
        nodes: [u64; 2],
        /// Material.
        material: Material,
        /// Cross-section.
        section: Section,
        /// Orientation vector.
        orientation: [f64; 3],
    },
    /// Trilinear hex8 solid.
    Hex8 {
        /// Corner nodes, standard order.
        nodes: [u64; 8],
        /// Material.
        material: Material,
    },
    /// Spring (and optional dashpot) between two nodes, or from a node to ground (`b = None`),
    /// per axis of `frame` (rows): 3 translational values, or 6 with rotations.
    Spring {
        /// First node.
        a: u64,
        /// Second node, or ground.
        b: Option<u64>,
        /// Spring axes (rows).
        frame: [[f64; 3]; 3],
        /// Stiffness per axis (N/m, then N·m/rad).
        stiffness: Vec<f64>,
        /// Viscous damping per axis (N·s/m, then N·m·s/rad); empty for none. Discrete dashpots
        /// make damping non-proportional: such a model has no real modal model, so
        /// `modal_analysis` rejects it, while the direct reference uses it as it is.
        damping: Vec<f64>,
    },
    /// Lumped mass with optional rotary inertia about x, y, z.
    Mass {
        /// Node.
        node: u64,
        /// Mass (kg).
        mass: f64,
        /// Rotary inertia (kg·m²); non-zero values give the node rotational DOFs.
        inertia: [f64; 3],
    },
    /// A 6-DOF node tied by springs to the least-squares rigid motion of a node patch
    /// (RBE3-like): gap = u_node − T u_patch, stiffness per DOF ux..rz.
    PatchLink {
        /// The 6-DOF node.
        node: u64,
        /// The patch as a rigid virtual point (its id is not used).
        patch: VirtualPoint,
        /// Stiffness per DOF.
        stiffness: [f64; 6],
    },
}

/// Damping of a substructure, chosen so FBS and direct assembly describe the same structure.
#[derive(Debug, Clone, Copy, PartialEq)]
pub enum Damping {
    /// Undamped.
    None,
    /// Modal damping C = MΦ diag(2ζω_r) ΦᵀM with one ratio for every mode.
    Modal {
        /// Damping ratio.
        zeta: f64,
    },
    /// Rayleigh damping C = αM + βK, giving ζ_r = α/(2ω_r) + βω_r/2.
    Rayleigh {
        /// Mass-proportional coefficient (1/s).
        alpha: f64,
        /// Stiffness-proportional coefficient (s).
        beta: f64,
    },
}

/// A small FE model of one substructure.
#[derive(Debug, Clone)]
pub struct FeModel {
    name: String,
    node_ids: Vec<u64>,
    coords: Vec<[f64; 3]>,
    index: HashMap<u64, usize>,
    elements: Vec<Element>,
    fixed: HashSet<Dof>,
    damping: Damping,
}

/// Assembled matrices on the free DOFs.
#[derive(Debug, Clone)]
pub struct Assembled {
    /// Free DOF labels, the matrix ordering.
    pub free: DofSet,
    /// All DOF labels including fixed ones.
    pub all: DofSet,
    /// Stiffness triplets (row, col, value) on the free DOFs (duplicates summed on build).
    pub k: Vec<(usize, usize, f64)>,
    /// Mass triplets on the free DOFs.
    pub m: Vec<(usize, usize, f64)>,
    /// Discrete dashpot triplets on the free DOFs (empty for proportional damping only).
    pub c: Vec<(usize, usize, f64)>,
}

impl Assembled {
    /// Number of free DOFs.
    pub fn nfree(&self) -> usize {
        self.free.len()
    }

    /// Sparse stiffness.
    pub fn k_sparse(&self) -> Result<SparseColMat<usize, f64>> {
        to_sparse(self.nfree(), &self.k)
    }

    /// Sparse mass.
    pub fn m_sparse(&self) -> Result<SparseColMat<usize, f64>> {
        to_sparse(self.nfree(), &self.m)
    }

    /// Dense stiffness.
    pub fn k_dense(&self) -> faer::Mat<f64> {
        to_dense(self.nfree(), &self.k)
    }

    /// Dense mass.
    pub fn m_dense(&self) -> faer::Mat<f64> {
        to_dense(self.nfree(), &self.m)
    }
}

/// Adds an element matrix on `dofs` to triplets over the free DOFs (fixed DOFs drop out).
fn scatter_into(free: &DofSet, out: &mut Vec<(usize, usize, f64)>, dofs: &[Dof], mat: &faer::Mat<f64>) {
    let idx: Vec<Option<usize>> = dofs.iter().map(|d| free.position(d)).collect();
    for (a, ia) in idx.iter().enumerate() {
        let Some(ia) = *ia else { continue };
        for (b, ib) in idx.iter().enumerate() {
            if let Some(ib) = *ib {
                if mat[(a, b)] != 0.0 {
                    out.push((ia, ib, mat[(a, b)]));
                }
            }
        }
    }
}

/// Matrix of a spring or dashpot with per-axis `values` in `frame`: S = Qᵀ diag(v) Q per 3 × 3
/// block (translations, then rotations), and [[S, −S], [−S, S]] between two nodes.
fn spring_matrix(frame: &[[f64; 3]; 3], values: &[f64], two_nodes: bool) -> faer::Mat<f64> {
    let nd = values.len();
    let s = faer::Mat::<f64>::from_fn(nd, nd, |i, j| {
        if i / 3 != j / 3 {
            return 0.0;
        }
        let blk = i / 3;
        (0..3)
            .map(|ax| frame[ax][i % 3] * values[3 * blk + ax] * frame[ax][j % 3])
            .sum()
    });
    if !two_nodes {
        return s;
    }
    faer::Mat::<f64>::from_fn(2 * nd, 2 * nd, |i, j| {
        let sign = if (i < nd) == (j < nd) { 1.0 } else { -1.0 };
        sign * s[(i % nd, j % nd)]
    })
}

pub(crate) fn to_sparse(n: usize, t: &[(usize, usize, f64)]) -> Result<SparseColMat<usize, f64>> {
    let trip: Vec<Triplet<usize, usize, f64>> = t.iter().map(|&(r, c, v)| Triplet::new(r, c, v)).collect();
    SparseColMat::try_new_from_triplets(n, n, &trip).map_err(|e| FeError::SolveFailed {
        model: "assembly".into(),
        reason: format!("sparse build: {e:?}"),
    })
}

pub(crate) fn to_dense(n: usize, t: &[(usize, usize, f64)]) -> faer::Mat<f64> {
    let mut m = faer::Mat::zeros(n, n);
    for &(r, c, v) in t {
        m[(r, c)] += v;
    }
    m
}

impl FeModel {
    /// An empty, undamped model.
    pub fn new(name: &str) -> Self {
        Self {
            name: name.to_string(),
            node_ids: Vec::new(),
            coords: Vec::new(),
            index: HashMap::new(),
            elements: Vec::new(),
            fixed: HashSet::new(),
            damping: Damping::None,
        }
    }

    /// Model name.
    pub fn name(&self) -> &str {
        &self.name
    }

    /// Adds a node.
    pub fn add_node(&mut self, id: u64, x: [f64; 3]) -> Result<()> {
        if self.index.contains_key(&id) {
            return Err(FeError::DuplicateNode {
                model: self.name.clone(),
                node: id,
            });
        }
        if x.iter().any(|c| !c.is_finite()) {
            return Err(FeError::InvalidProperty {
                what: format!("node {id}"),
                reason: "non-finite coordinates".into(),
            });
        }
        self.index.insert(id, self.node_ids.len());
        self.node_ids.push(id);
        self.coords.push(x);
        Ok(())
    }

    /// Adds the nodes and hex8 elements of a box mesh.
    pub fn add_box(&mut self, mesh: &BoxMesh, material: Material) -> Result<()> {
        for &(id, x) in &mesh.nodes {
            self.add_node(id, x)?;
        }
        for &h in &mesh.hexes {
            self.add_element(Element::Hex8 { nodes: h, material })?;
        }
        Ok(())
    }

    /// Adds the beam elements of a line; nodes already present (e.g. shared) are reused.
    pub fn add_beam_line(
        &mut self,
        line: &BeamLine,
        material: Material,
        section: Section,
        orientation: [f64; 3],
    ) -> Result<()> {
        for &(id, x) in &line.nodes {
            if !self.index.contains_key(&id) {
                self.add_node(id, x)?;
            }
        }
        for &e in &line.elements {
            self.add_element(Element::Beam {
                nodes: e,
                material,
                section,
                orientation,
            })?;
        }
        Ok(())
    }

    /// Adds an element after checking its nodes and properties.
    pub fn add_element(&mut self, e: Element) -> Result<()> {
        let idx = self.elements.len();
        let bad = |reason: String| FeError::InvalidElement {
            model: self.name.clone(),
            element: idx,
            reason,
        };
        let nodes: Vec<u64> = match &e {
            Element::Beam {
                nodes,
                section,
                orientation,
                ..
            } => {
                section.validate()?;
                let (x1, x2) = (self.coords_of(nodes[0], idx)?, self.coords_of(nodes[1], idx)?);
                if element::beam_frame(x1, x2, *orientation).is_none() {
                    return Err(bad(
                        "beam has zero length or its orientation vector is parallel to it".into()
                    ));
                }
                nodes.to_vec()
            }
            Element::Hex8 { nodes, material } => {
                let mut x = [[0.0; 3]; 8];
                for (a, &n) in nodes.iter().enumerate() {
                    x[a] = self.coords_of(n, idx)?;
                }
                if element::hex8(material, &x).is_none() {
                    return Err(bad("hex8 is inverted or degenerate (non-positive Jacobian)".into()));
                }
                nodes.to_vec()
            }
            Element::Spring {
                a,
                b,
                stiffness,
                frame,
                damping,
            } => {
                if !damping.is_empty() && damping.len() != stiffness.len() {
                    return Err(bad(format!(
                        "{} dashpot values for {} spring axes",
                        damping.len(),
                        stiffness.len()
                    )));
                }
                if damping.iter().any(|c| !(c.is_finite() && *c >= 0.0)) {
                    return Err(bad("dashpot damping must be finite and non-negative".into()));
                }
                if stiffness.len() != 3 && stiffness.len() != 6 {
                    return Err(bad(format!(
                        "a spring has 3 or 6 stiffness values, not {}",
                        stiffness.len()
                    )));
                }
                if stiffness.iter().any(|k| !(k.is_finite() && *k >= 0.0)) {
                    return Err(bad("spring stiffness must be finite and non-negative".into()));
                }
                rcsa_core::Joint::new(
                    &format!("spring {idx}"),
                    *frame,
                    vec![rcsa_core::JointDirection::Rigid; 3],
                )?;
                let mut v = vec![*a];
                v.extend(b.iter());
                v
            }
            Element::Mass { node, mass, inertia } => {
                if !(mass.is_finite() && *mass >= 0.0) || inertia.iter().any(|j| !(j.is_finite() && *j >= 0.0)) {
                    return Err(bad("mass and inertia must be finite and non-negative".into()));
                }
                vec![*node]
            }
            Element::PatchLink { node, patch, stiffness } => {
                if stiffness.iter().any(|k| !(k.is_finite() && *k > 0.0)) {
                    return Err(bad("patch-link stiffness must be positive and finite".into()));
                }
                if patch.kind() != rcsa_core::PointKind::Rigid {
                    return Err(bad("a patch link needs a rigid (6-DOF) patch".into()));
                }
                let mut v = vec![*node];
                v.extend(patch.nodes());
                v
            }
        };
        for n in nodes {
            self.coords_of(n, idx)?;
        }
        self.elements.push(e);
        Ok(())
    }

    fn coords_of(&self, id: u64, element: usize) -> Result<[f64; 3]> {
        self.index
            .get(&id)
            .map(|&i| self.coords[i])
            .ok_or_else(|| FeError::UnknownNode {
                model: self.name.clone(),
                what: format!("element {element}"),
                node: id,
            })
    }

    /// Fixes DOFs `dirs` of `nodes` (DOFs a node does not have are ignored).
    pub fn fix(&mut self, nodes: &[u64], dirs: &[Direction]) -> Result<()> {
        for &n in nodes {
            if !self.index.contains_key(&n) {
                return Err(FeError::UnknownNode {
                    model: self.name.clone(),
                    what: "fixed DOF".into(),
                    node: n,
                });
            }
            for &d in dirs {
                self.fixed.insert(Dof::new(n, d));
            }
        }
        Ok(())
    }

    /// Sets the damping model.
    pub fn set_damping(&mut self, damping: Damping) -> Result<()> {
        let ok = match damping {
            Damping::None => true,
            Damping::Modal { zeta } => zeta.is_finite() && (0.0..1.0).contains(&zeta),
            Damping::Rayleigh { alpha, beta } => alpha.is_finite() && beta.is_finite() && alpha >= 0.0 && beta >= 0.0,
        };
        if !ok {
            return Err(FeError::InvalidDamping {
                model: self.name.clone(),
                reason: format!("invalid damping {damping:?}"),
            });
        }
        self.damping = damping;
        Ok(())
    }

    /// The damping model.
    pub fn damping(&self) -> Damping {
        self.damping
    }

    /// Coordinates of a node.
    pub fn node(&self, id: u64) -> Option<[f64; 3]> {
        self.index.get(&id).map(|&i| self.coords[i])
    }

    /// Node ids with coordinates, in insertion order.
    pub fn nodes(&self) -> impl Iterator<Item = (u64, [f64; 3])> + '_ {
        self.node_ids.iter().copied().zip(self.coords.iter().copied())
    }

    /// The elements.
    pub fn elements(&self) -> &[Element] {
        &self.elements
    }

    /// Whether a node carries rotational DOFs (touched by a beam, 6-DOF spring, rotary inertia
    /// or patch link).
    fn rotational_nodes(&self) -> HashSet<u64> {
        let mut s = HashSet::new();
        for e in &self.elements {
            match e {
                Element::Beam { nodes, .. } => s.extend(nodes.iter().copied()),
                Element::Spring { a, b, stiffness, .. } if stiffness.len() == 6 => {
                    s.insert(*a);
                    s.extend(b.iter().copied());
                }
                Element::Mass { node, inertia, .. } if inertia.iter().any(|&j| j > 0.0) => {
                    s.insert(*node);
                }
                Element::PatchLink { node, .. } => {
                    s.insert(*node);
                }
                _ => {}
            }
        }
        s
    }

    /// All DOF labels, node-major in insertion order.
    pub fn all_dofs(&self) -> DofSet {
        let rot = self.rotational_nodes();
        let mut v = Vec::new();
        for &n in &self.node_ids {
            let dirs: &[Direction] = if rot.contains(&n) {
                &Direction::ALL
            } else {
                &Direction::TRANSLATIONS
            };
            v.extend(Dof::of_point(n, dirs));
        }
        DofSet::new(v, &format!("model `{}`", self.name)).expect("node ids are unique")
    }

    /// Assembles K and M on the free DOFs.
    pub fn assemble(&self) -> Result<Assembled> {
        let all = self.all_dofs();
        let free_labels: Vec<Dof> = all.iter().copied().filter(|d| !self.fixed.contains(d)).collect();
        let free = DofSet::new(free_labels, "free DOFs")?;
        let (mut k, mut m, mut c) = (Vec::new(), Vec::new(), Vec::new());
        let mut scatter = |dofs: &[Dof], ke: &faer::Mat<f64>, me: Option<&faer::Mat<f64>>| {
            scatter_into(&free, &mut k, dofs, ke);
            if let Some(me) = me {
                scatter_into(&free, &mut m, dofs, me);
            }
        };
        let node_dofs =
            |ns: &[u64], dirs: &[Direction]| -> Vec<Dof> { ns.iter().flat_map(|&n| Dof::of_point(n, dirs)).collect() };
        for e in &self.elements {
            match e {
                Element::Beam {
                    nodes,
                    material,
                    section,
                    orientation,
                } => {
                    let (x1, x2) = (self.node(nodes[0]).unwrap(), self.node(nodes[1]).unwrap());
                    let (frame, len) = element::beam_frame(x1, x2, *orientation).expect("validated");
                    let (ke, me) = element::beam(material, section, frame, len);
                    scatter(&node_dofs(nodes, &Direction::ALL), &ke, Some(&me));
                }
                Element::Hex8 { nodes, material } => {
                    let x = nodes.map(|n| self.node(n).unwrap());
                    let (ke, me) = element::hex8(material, &x).expect("validated");
                    scatter(&node_dofs(nodes, &Direction::TRANSLATIONS), &ke, Some(&me));
                }
                Element::Spring {
                    a,
                    b,
                    frame,
                    stiffness,
                    damping,
                } => {
                    let nd = stiffness.len();
                    let mut dofs = node_dofs(&[*a], &Direction::ALL[..nd]);
                    if let Some(b) = b {
                        dofs.extend(node_dofs(&[*b], &Direction::ALL[..nd]));
                    }
                    scatter(&dofs, &spring_matrix(frame, stiffness, b.is_some()), None);
                    if !damping.is_empty() {
                        scatter_into(&free, &mut c, &dofs, &spring_matrix(frame, damping, b.is_some()));
                    }
                }
                Element::Mass { node, mass, inertia } => {
                    let rot = inertia.iter().any(|&j| j > 0.0);
                    let nd = if rot { 6 } else { 3 };
                    let me = faer::Mat::<f64>::from_fn(nd, nd, |i, j| {
                        if i != j {
                            0.0
                        } else if i < 3 {
                            *mass
                        } else {
                            inertia[i - 3]
                        }
                    });
                    let zero = faer::Mat::<f64>::zeros(nd, nd);
                    scatter(&node_dofs(&[*node], &Direction::ALL[..nd]), &zero, Some(&me));
                }
                Element::PatchLink { node, patch, stiffness } => {
                    // G = [I₆, −T]; K = Gᵀ diag(k) G.
                    let t = patch.transform();
                    let n = 6 + t.ncols();
                    let g = faer::Mat::<f64>::from_fn(6, n, |i, j| {
                        if j < 6 {
                            if i == j {
                                1.0
                            } else {
                                0.0
                            }
                        } else {
                            -t[(i, j - 6)]
                        }
                    });
                    let ke = faer::Mat::<f64>::from_fn(n, n, |a, b| {
                        (0..6).map(|i| g[(i, a)] * stiffness[i] * g[(i, b)]).sum()
                    });
                    let mut dofs = node_dofs(&[*node], &Direction::ALL);
                    dofs.extend(patch.nodal_dofs());
                    scatter(&dofs, &ke, None);
                }
            }
        }
        Ok(Assembled { free, all, k, m, c })
    }
}
