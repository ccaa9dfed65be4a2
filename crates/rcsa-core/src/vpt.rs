//! Virtual-point transformation (THEORY §3): replace an interface node patch by one point with 3
//! translational or 6 rigid DOFs through the weighted least-squares rigid fit T = (RᵀWR)⁻¹RᵀW.

use faer::{Mat, MatMut, MatRef};

use crate::c64;
use crate::dof::{Direction, Dof, DofSet};
use crate::error::{CoreError, Result};
use crate::frf::FrfArray;

/// Which rigid DOFs a virtual point carries.
#[derive(Debug, Clone, Copy, PartialEq, Eq, Hash)]
pub enum PointKind {
    /// `ux uy uz`: the weighted mean translation of the patch.
    Translational,
    /// `ux uy uz rx ry rz`: the least-squares rigid motion of the patch.
    Rigid,
}

impl PointKind {
    /// The directions carried.
    pub fn directions(self) -> &'static [Direction] {
        match self {
            PointKind::Translational => &Direction::TRANSLATIONS,
            PointKind::Rigid => &Direction::ALL,
        }
    }

    /// Number of DOFs (3 or 6).
    pub fn ndofs(self) -> usize {
        self.directions().len()
    }
}

/// The 3 × 6 rigid-body map of a node at offset `d = x_p − x_q` from the reference (THEORY §1):
/// u_p = u_q + θ × d.
pub fn rigid_body_rows(d: [f64; 3]) -> [[f64; 6]; 3] {
    let [dx, dy, dz] = d;
    [
        [1.0, 0.0, 0.0, 0.0, dz, -dy],
        [0.0, 1.0, 0.0, -dz, 0.0, dx],
        [0.0, 0.0, 1.0, dy, -dx, 0.0],
    ]
}

/// The 6 × 6 map from a rigid motion [u; θ] described at `from` to the same motion described at
/// `to`: u_to = u_from + θ × (to − from), θ unchanged. A rigid point's least-squares fit is
/// equivariant under a change of centre, so T at `to` equals this map times T at `from`.
pub fn rigid_transfer(from: [f64; 3], to: [f64; 3]) -> [[f64; 6]; 6] {
    let rows = rigid_body_rows([to[0] - from[0], to[1] - from[1], to[2] - from[2]]);
    let mut g = [[0.0; 6]; 6];
    g[..3].copy_from_slice(&rows);
    for (i, row) in g.iter_mut().enumerate().skip(3) {
        row[i] = 1.0;
    }
    g
}

/// Relative singular-value threshold below which a patch motion counts as unobservable.
/// Geometric scale enters as patch-size ratios (σ_rot/σ_trans ≈ patch radius in metres), so
/// 1e-9 accepts any physical patch down to nanometre size while collinear nodes give ~1e-16.
const RANK_TOLERANCE: f64 = 1e-9;

/// One measured or modelled translation of a patch node: the DOF its data are labelled with,
/// the node's position and the unit direction of the measured motion, both in the virtual
/// point's frame. A triaxial node gives three channels; a uniaxial accelerometer, or a body whose
/// frame is turned against the point's, gives channels along other directions.
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct Channel {
    /// The label of the data (`ux`, `uy` or `uz` of the node, in the data's own frame).
    pub dof: Dof,
    /// Node coordinates.
    pub position: [f64; 3],
    /// Direction of the measured translation (normalised on use; must not be zero).
    pub direction: [f64; 3],
}

impl Channel {
    /// The three translations `ux uy uz` of node `node` along the axes: a triaxial sensor, or
    /// an FE node.
    pub fn triaxial(node: u64, position: [f64; 3]) -> [Self; 3] {
        Direction::TRANSLATIONS.map(|d| Self::along_axis(Dof::new(node, d), position))
    }

    /// The node's translation along its own axis `dof.dir`, the usual case.
    pub fn along_axis(dof: Dof, position: [f64; 3]) -> Self {
        let mut direction = [0.0; 3];
        if let Some(a) = Direction::TRANSLATIONS.iter().position(|&d| d == dof.dir) {
            direction[a] = 1.0;
        }
        Self {
            dof,
            position,
            direction,
        }
    }
}

/// A virtual point: an interface patch of channels (translations of nodes), represented by a
/// reference point `centre` with [`PointKind`] DOFs.
#[derive(Debug, Clone)]
pub struct VirtualPoint {
    name: String,
    id: u64,
    centre: [f64; 3],
    kind: PointKind,
    /// Node ids in order of first appearance among the channels.
    nodes: Vec<u64>,
    channels: Vec<Channel>,
    /// T, `kind.ndofs() × channels`.
    transform: Mat<f64>,
}

impl VirtualPoint {
    /// Builds the transformation for the patch `nodes` (id, coordinates) about `centre`, each node
    /// with its three translations `ux uy uz`.
    ///
    /// `id` is the point id its DOF labels carry. `weights` (one per node, positive) default to 1.
    /// Fails, naming the point, on an empty patch, bad weights, non-finite coordinates or a
    /// patch that cannot observe all requested DOFs (e.g. collinear nodes for a rigid point).
    pub fn new(
        name: &str,
        id: u64,
        centre: [f64; 3],
        kind: PointKind,
        nodes: &[(u64, [f64; 3])],
        weights: Option<&[f64]>,
    ) -> Result<Self> {
        if let Some(w) = weights {
            let reason = if w.len() != nodes.len() {
                Some(format!("{} weights for {} nodes", w.len(), nodes.len()))
            } else {
                w.iter()
                    .position(|&x| !(x.is_finite() && x > 0.0))
                    .map(|i| format!("weight {i} ({}) must be positive and finite", w[i]))
            };
            if let Some(reason) = reason {
                return Err(CoreError::InvalidPatch {
                    point: name.to_string(),
                    reason,
                });
            }
        }
        let mut seen = std::collections::HashSet::new();
        if let Some((dup, _)) = nodes.iter().find(|(id, _)| !seen.insert(*id)) {
            return Err(CoreError::InvalidPatch {
                point: name.to_string(),
                reason: format!("node {dup} appears twice in the patch"),
            });
        }
        let channels: Vec<Channel> = nodes.iter().flat_map(|&(n, x)| Channel::triaxial(n, x)).collect();
        let channel_weights: Option<Vec<f64>> = weights.map(|w| w.iter().flat_map(|&v| [v; 3]).collect());
        Self::from_channels(name, id, centre, kind, &channels, channel_weights.as_deref())
    }

    /// Builds the transformation for a patch of `channels` about `centre`: any translations of
    /// any nodes, as long as together they observe every DOF of `kind`.
    ///
    /// `weights` (one per channel, positive) default to 1. Fails, naming the point, on an empty
    /// patch, bad weights, a channel that is not a translation, appears twice, or has a
    /// non-finite position or a zero direction, or a patch that cannot observe all requested
    /// DOFs (the error names the unobservable motions).
    pub fn from_channels(
        name: &str,
        id: u64,
        centre: [f64; 3],
        kind: PointKind,
        channels: &[Channel],
        weights: Option<&[f64]>,
    ) -> Result<Self> {
        let err = |reason: String| CoreError::InvalidPatch {
            point: name.to_string(),
            reason,
        };
        if channels.is_empty() {
            return Err(err("the patch has no nodes".into()));
        }
        if let Some(w) = weights {
            if w.len() != channels.len() {
                return Err(err(format!("{} weights for {} channels", w.len(), channels.len())));
            }
            if let Some(i) = w.iter().position(|&x| !(x.is_finite() && x > 0.0)) {
                return Err(err(format!("weight {i} ({}) must be positive and finite", w[i])));
            }
        }
        if centre.iter().any(|c| !c.is_finite()) {
            return Err(err("centre is not finite".into()));
        }
        let mut seen = std::collections::HashSet::new();
        let mut nodes = Vec::new();
        let mut positions = std::collections::HashMap::new();
        let mut directions = Vec::with_capacity(channels.len());
        for ch in channels {
            let node = ch.dof.point;
            if !Direction::TRANSLATIONS.contains(&ch.dof.dir) {
                return Err(err(format!("channel {} is not a translation", ch.dof)));
            }
            if ch.position.iter().any(|c| !c.is_finite()) {
                return Err(err(format!("node {node} has non-finite coordinates")));
            }
            let length = ch.direction.iter().map(|v| v * v).sum::<f64>().sqrt();
            if !(length.is_finite() && length > 0.0) {
                return Err(err(format!("channel {} has no direction", ch.dof)));
            }
            if !seen.insert(ch.dof) {
                return Err(err(format!("channel {} appears twice in the patch", ch.dof)));
            }
            match positions.entry(node) {
                std::collections::hash_map::Entry::Vacant(v) => {
                    v.insert(ch.position);
                    nodes.push(node);
                }
                std::collections::hash_map::Entry::Occupied(o) if *o.get() != ch.position => {
                    return Err(err(format!(
                        "node {node} has channels at two positions, {:?} and {:?}",
                        o.get(),
                        ch.position
                    )));
                }
                std::collections::hash_map::Entry::Occupied(_) => {}
            }
            // Unit axes stay exact, so triaxial patches get the plain R rows bit for bit.
            directions.push(ch.direction.map(|v| if length == 1.0 { v } else { v / length }));
        }
        let nd = kind.ndofs();
        let nc = channels.len();
        // sqrt(W) R, so that the least-squares fit is an ordinary one on a stable SVD. Row c is
        // the channel's direction times the rigid-body map of its node.
        let sqrt_w = |c: usize| weights.map_or(1.0, |w| w[c].sqrt());
        let rw = Mat::<f64>::from_fn(nc, nd, |r, c| {
            let x = channels[r].position;
            let rows = rigid_body_rows([x[0] - centre[0], x[1] - centre[1], x[2] - centre[2]]);
            let d = directions[r];
            sqrt_w(r) * (d[0] * rows[0][c] + d[1] * rows[1][c] + d[2] * rows[2][c])
        });
        // Full SVD: with fewer channels than point DOFs (one node, rigid point) there are fewer
        // singular values than columns, and the missing ones are zeros whose V columns name the
        // unobservable motions.
        let svd = rw.svd().map_err(|e| err(format!("SVD did not converge: {e:?}")))?;
        let s = svd.S().column_vector();
        let sv = |i: usize| if i < s.nrows() { s[i] } else { 0.0 };
        let smax = (0..nd).map(sv).fold(0.0f64, f64::max);
        let weak: Vec<usize> = (0..nd).filter(|&i| sv(i) <= RANK_TOLERANCE * smax).collect();
        if !weak.is_empty() {
            let v = svd.V();
            let dirs = kind.directions();
            let descr: Vec<String> = weak
                .iter()
                .map(|&k| {
                    let terms: Vec<String> = (0..nd)
                        .filter(|&i| v[(i, k)].abs() > 0.05)
                        .map(|i| format!("{:+.3}·{}", v[(i, k)], dirs[i]))
                        .collect();
                    terms.join(" ")
                })
                .collect();
            return Err(CoreError::RankDeficientPatch {
                point: name.to_string(),
                nodes: nodes.len(),
                channels: nc,
                unobservable: format!("the motion(s) [{}]", descr.join("], [")),
            });
        }
        // T = V Σ⁻¹ Uᵀ sqrt(W): the pseudo-inverse of a tall full-rank matrix, i.e. (RᵀWR)⁻¹RᵀW.
        let (u, v) = (svd.U(), svd.V());
        let transform = Mat::<f64>::from_fn(nd, nc, |i, j| {
            let mut acc = 0.0;
            for k in 0..nd {
                acc += v[(i, k)] * u[(j, k)] / s[k];
            }
            acc * sqrt_w(j)
        });
        Ok(Self {
            name: name.to_string(),
            id,
            centre,
            kind,
            nodes,
            channels: channels.to_vec(),
            transform,
        })
    }

    /// Name of the point.
    pub fn name(&self) -> &str {
        &self.name
    }

    /// Point id used in its DOF labels.
    pub fn id(&self) -> u64 {
        self.id
    }

    /// Reference point coordinates.
    pub fn centre(&self) -> [f64; 3] {
        self.centre
    }

    /// DOF kind.
    pub fn kind(&self) -> PointKind {
        self.kind
    }

    /// Patch node ids, in order of first appearance among the channels.
    pub fn nodes(&self) -> &[u64] {
        &self.nodes
    }

    /// The patch's channels, T's column order.
    pub fn channels(&self) -> &[Channel] {
        &self.channels
    }

    /// T, `ndofs × channels`.
    pub fn transform(&self) -> MatRef<'_, f64> {
        self.transform.as_ref()
    }

    /// The virtual point's DOF labels.
    pub fn dofs(&self) -> Vec<Dof> {
        Dof::of_point(self.id, self.kind.directions())
    }

    /// The channels' DOF labels, T's column order (`ux uy uz` of each node for
    /// [`VirtualPoint::new`]).
    pub fn nodal_dofs(&self) -> Vec<Dof> {
        self.channels.iter().map(|c| c.dof).collect()
    }
}

/// Buffers of [`Projection::apply_two_sided_into`], reused across frequency lines. A workspace
/// belongs to one projection: it records the old DOFs that projection touches on first use.
#[derive(Debug, Clone, Default)]
pub struct TwoSidedWorkspace {
    touched: Vec<usize>,
    slot: Vec<usize>,
    ypt: Vec<c64>,
}

/// A linear map from an old DOF set to a new one: rows are virtual points (through T) or kept
/// DOFs (identity). Stored sparsely since each row touches only one patch.
#[derive(Debug, Clone)]
pub struct Projection {
    new_dofs: DofSet,
    rows: Vec<Vec<(usize, f64)>>,
}

/// Relative size below which a projection coefficient is round-off (a few ulps of the row's
/// largest entry after the SVD).
const DROP_BELOW: f64 = 1e-13;

impl Projection {
    /// Builds the map from `old` to `points`' DOFs followed by `keep`.
    pub fn new(old: &DofSet, points: &[&VirtualPoint], keep: &[Dof]) -> Result<Self> {
        Self::turned(old, points, keep, &[[1.0, 0.0, 0.0], [0.0, 1.0, 0.0], [0.0, 0.0, 1.0]])
    }

    /// [`Projection::new`] for data whose axes are turned against the points' frame: a kept
    /// DOF is row i of `rotation` (new = R · old) times its node's translations or rotations in
    /// `old` ([`Projection::turned_sources`]), so it needs those of them with a non-zero
    /// coefficient. The points' channels already carry their directions. With the identity,
    /// kept rows are plain copies.
    pub fn turned(old: &DofSet, points: &[&VirtualPoint], keep: &[Dof], rotation: &[[f64; 3]; 3]) -> Result<Self> {
        let mut labels = Vec::new();
        let mut rows = Vec::new();
        for vp in points {
            let cols = old.require_all(&vp.nodal_dofs(), &format!("patch of virtual point `{}`", vp.name))?;
            for (i, d) in vp.dofs().into_iter().enumerate() {
                labels.push(d);
                // Coefficients at round-off of the row's largest are the SVD's noise on exact
                // zeros (a translational point's x row has no y or z terms); dropping them keeps
                // the map as sparse as the geometry, which is what the per-line kernels pay for.
                let scale = (0..cols.len()).fold(0.0f64, |m, j| m.max(vp.transform[(i, j)].abs()));
                rows.push(
                    cols.iter()
                        .enumerate()
                        .map(|(j, &c)| (c, vp.transform[(i, j)]))
                        .filter(|&(_, t)| t.abs() > DROP_BELOW * scale)
                        .collect(),
                );
            }
        }
        for d in keep {
            let row = Self::turned_sources(*d, rotation)
                .into_iter()
                .map(|(src, t)| Ok((old.require(&src, "kept DOFs")?, t)))
                .collect::<Result<_>>()?;
            rows.push(row);
            labels.push(*d);
        }
        Ok(Self {
            new_dofs: DofSet::new(labels, "projected DOFs")?,
            rows,
        })
    }

    /// What kept DOF `dof` is made of in data turned by `rotation` (new = R · old): its row of
    /// R over the node's translations (or rotations), as (old DOF, coefficient). Exact zeros of
    /// an axis-aligned rotation are left out, so the identity and quarter turns need one DOF.
    pub fn turned_sources(dof: Dof, rotation: &[[f64; 3]; 3]) -> Vec<(Dof, f64)> {
        let triple = if Direction::TRANSLATIONS.contains(&dof.dir) {
            &Direction::ALL[..3]
        } else {
            &Direction::ALL[3..]
        };
        let i = triple
            .iter()
            .position(|&t| t == dof.dir)
            .expect("a direction is in its triple");
        triple
            .iter()
            .zip(rotation[i])
            .filter(|&(_, t)| t != 0.0)
            .map(|(&dir, t)| (Dof::new(dof.point, dir), t))
            .collect()
    }

    /// The new DOF labels.
    pub fn dofs(&self) -> &DofSet {
        &self.new_dofs
    }

    /// P · X for a real `old × m` matrix (mode shapes).
    pub fn apply_real(&self, x: MatRef<'_, f64>) -> Mat<f64> {
        Mat::from_fn(self.rows.len(), x.ncols(), |i, k| {
            self.rows[i].iter().map(|&(j, t)| t * x[(j, k)]).sum()
        })
    }

    /// P · X · Pᵀ for a real square `old × old` matrix (residual flexibility).
    pub fn apply_two_sided_real(&self, x: MatRef<'_, f64>) -> Mat<f64> {
        let n = self.rows.len();
        Mat::from_fn(n, n, |i, k| {
            let mut acc = 0.0;
            for &(a, ta) in &self.rows[i] {
                for &(b, tb) in &self.rows[k] {
                    acc += ta * x[(a, b)] * tb;
                }
            }
            acc
        })
    }

    /// P · Y · Pᵀ for a complex square matrix (projected receptances, two-sided).
    pub fn apply_two_sided(&self, y: MatRef<'_, c64>) -> Mat<c64> {
        let mut out = Mat::zeros(self.rows.len(), self.rows.len());
        let mut ws = TwoSidedWorkspace::default();
        self.apply_two_sided_into(y, &mut ws, out.as_mut());
        out
    }

    /// P · Y · Pᵀ into `out`, as (Y Pᵀ) restricted to the old DOFs P touches, then P · that:
    /// |touched| · n · nnz + n² · nnz products instead of n² · nnz².
    pub fn apply_two_sided_into(&self, y: MatRef<'_, c64>, ws: &mut TwoSidedWorkspace, mut out: MatMut<'_, c64>) {
        let n = self.rows.len();
        if ws.touched.is_empty() {
            let mut t: Vec<usize> = self.rows.iter().flatten().map(|&(a, _)| a).collect();
            t.sort_unstable();
            t.dedup();
            ws.slot = vec![usize::MAX; y.nrows()];
            for (i, &a) in t.iter().enumerate() {
                ws.slot[a] = i;
            }
            ws.touched = t;
            ws.ypt = vec![c64::new(0.0, 0.0); ws.touched.len() * n];
        }
        // Row-major blocks (the FrfArray layout) take the contiguous path: MatRef indexing per
        // entry was most of this function's time in machine sweeps.
        match y.try_as_row_major() {
            Some(y) => {
                for (ti, &a) in ws.touched.iter().enumerate() {
                    let ya = y.row(a).as_slice();
                    for (k, row) in self.rows.iter().enumerate() {
                        ws.ypt[ti * n + k] = row.iter().map(|&(b, tb)| ya[b] * tb).sum();
                    }
                }
            }
            None => {
                for (ti, &a) in ws.touched.iter().enumerate() {
                    for (k, row) in self.rows.iter().enumerate() {
                        ws.ypt[ti * n + k] = row.iter().map(|&(b, tb)| y[(a, b)] * tb).sum();
                    }
                }
            }
        }
        for (i, row) in self.rows.iter().enumerate() {
            for k in 0..n {
                out[(i, k)] = row.iter().map(|&(a, ta)| ws.ypt[ws.slot[a] * n + k] * ta).sum();
            }
        }
    }

    /// Two-sided projection of a square FRF array whose outputs and inputs are both `old`
    /// (the path for substructures known by FRFs only).
    pub fn apply_frf(&self, frf: &FrfArray) -> Result<FrfArray> {
        if frf.outputs() != frf.inputs() {
            return Err(CoreError::InvalidCoupling {
                reason: "two-sided projection needs an FRF array with equal output and input DOFs".into(),
            });
        }
        let mut out = FrfArray::zeros(frf.grid().clone(), self.new_dofs.clone(), self.new_dofs.clone());
        let mut ws = TwoSidedWorkspace::default();
        for f in 0..frf.grid().len() {
            self.apply_two_sided_into(frf.at(f), &mut ws, out.at_mut(f));
        }
        Ok(out)
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    fn square_patch() -> Vec<(u64, [f64; 3])> {
        vec![
            (1, [0.0, 0.0, 0.0]),
            (2, [1.0, 0.0, 0.0]),
            (3, [1.0, 1.0, 0.0]),
            (4, [0.0, 1.0, 0.0]),
        ]
    }

    #[test]
    fn recovers_rigid_motion() {
        let c = [0.5, 0.5, 0.0];
        let vp = VirtualPoint::new("p", 100, c, PointKind::Rigid, &square_patch(), None).unwrap();
        let q = [1e-3, -2e-3, 0.5e-3, 0.01, -0.02, 0.03];
        let mut u = [0.0; 12];
        for (p, (_, x)) in square_patch().iter().enumerate() {
            let r = rigid_body_rows([x[0] - c[0], x[1] - c[1], x[2] - c[2]]);
            for a in 0..3 {
                u[3 * p + a] = (0..6).map(|b| r[a][b] * q[b]).sum();
            }
        }
        let t = vp.transform();
        for i in 0..6 {
            let qi: f64 = (0..12).map(|j| t[(i, j)] * u[j]).sum();
            assert!((qi - q[i]).abs() < 1e-14, "{i}: {qi} vs {}", q[i]);
        }
    }

    /// The reading of each channel under the rigid motion q about c.
    fn readings(channels: &[Channel], c: [f64; 3], q: &[f64; 6]) -> Vec<f64> {
        channels
            .iter()
            .map(|ch| {
                let x = ch.position;
                let r = rigid_body_rows([x[0] - c[0], x[1] - c[1], x[2] - c[2]]);
                let norm = ch.direction.iter().map(|v| v * v).sum::<f64>().sqrt();
                (0..3)
                    .map(|a| ch.direction[a] / norm * (0..6).map(|b| r[a][b] * q[b]).sum::<f64>())
                    .sum()
            })
            .collect()
    }

    #[test]
    fn triaxial_channels_are_the_node_patch() {
        let w = [1.0, 2.0, 3.0, 4.0];
        let a = VirtualPoint::new("p", 9, [0.3, 0.6, 0.1], PointKind::Rigid, &square_patch(), Some(&w)).unwrap();
        let channels: Vec<Channel> = square_patch()
            .iter()
            .flat_map(|&(n, x)| Channel::triaxial(n, x))
            .collect();
        assert_eq!(channels[4].direction, [0.0, 1.0, 0.0]);
        assert_eq!(channels[4].dof, Dof::new(2, Direction::Uy));
        let cw: Vec<f64> = w.iter().flat_map(|&v| [v; 3]).collect();
        let b = VirtualPoint::from_channels("p", 9, [0.3, 0.6, 0.1], PointKind::Rigid, &channels, Some(&cw)).unwrap();
        assert_eq!(a.transform(), b.transform());
        assert_eq!(a.nodal_dofs(), b.nodal_dofs());
        assert_eq!(a.nodes(), &[1, 2, 3, 4]);
    }

    /// Uniaxial and biaxial sensors, some along skew directions (a turned body), still recover
    /// a rigid motion exactly when together they see all six motions.
    #[test]
    fn partial_and_skew_channels_recover_rigid_motion() {
        let p = square_patch();
        let s = 0.5f64.sqrt();
        let ch = |n: usize, dir: Direction, d: [f64; 3]| Channel {
            dof: Dof::new(p[n].0, dir),
            position: p[n].1,
            direction: d,
        };
        let channels = [
            ch(0, Direction::Uz, [0.0, 0.0, 1.0]),
            ch(1, Direction::Uz, [0.0, 0.0, 2.0]), // not unit: normalised
            ch(2, Direction::Uz, [0.0, 0.0, 1.0]),
            ch(0, Direction::Ux, [s, s, 0.0]),
            ch(1, Direction::Uy, [-s, s, 0.0]),
            ch(3, Direction::Ux, [1.0, 0.0, 0.0]),
        ];
        let c = [0.4, 0.5, 0.2];
        let vp = VirtualPoint::from_channels("uniaxial", 100, c, PointKind::Rigid, &channels, None).unwrap();
        assert_eq!(vp.nodes(), &[1, 2, 3, 4]);
        assert_eq!(vp.transform().ncols(), 6);
        let q = [1e-3, -2e-3, 0.5e-3, 0.01, -0.02, 0.03];
        let u = readings(&channels, c, &q);
        let t = vp.transform();
        for i in 0..6 {
            let qi: f64 = (0..6).map(|j| t[(i, j)] * u[j]).sum();
            assert!((qi - q[i]).abs() < 1e-14, "{i}: {qi} vs {}", q[i]);
        }
    }

    #[test]
    fn channels_that_miss_a_motion_are_named() {
        // Only normal (uz) sensors on a flat patch: in-plane translations and the drilling
        // rotation are unobservable.
        let channels: Vec<Channel> = square_patch()
            .iter()
            .map(|&(n, x)| Channel::along_axis(Dof::new(n, Direction::Uz), x))
            .collect();
        let e = VirtualPoint::from_channels("normal only", 1, [0.5, 0.5, 0.0], PointKind::Rigid, &channels, None)
            .unwrap_err();
        assert!(
            matches!(
                e,
                CoreError::RankDeficientPatch {
                    nodes: 4,
                    channels: 4,
                    ..
                }
            ),
            "{e}"
        );
        let text = e.to_string();
        assert!(text.contains("normal only") && text.contains("rz"), "{text}");
        // A translational point needs in-plane channels too.
        assert!(
            VirtualPoint::from_channels("n", 1, [0.5, 0.5, 0.0], PointKind::Translational, &channels, None).is_err()
        );
    }

    #[test]
    fn bad_channels_are_errors() {
        let x = [0.0; 3];
        let good = Channel::along_axis(Dof::new(1, Direction::Ux), x);
        let cases: [(Vec<Channel>, &str); 5] = [
            (
                vec![Channel::along_axis(Dof::new(1, Direction::Rx), x)],
                "not a translation",
            ),
            (
                vec![Channel {
                    direction: [0.0; 3],
                    ..good
                }],
                "no direction",
            ),
            (
                vec![Channel {
                    position: [f64::NAN, 0.0, 0.0],
                    ..good
                }],
                "non-finite",
            ),
            (vec![good, good], "twice"),
            (
                vec![
                    good,
                    Channel {
                        dof: Dof::new(1, Direction::Uy),
                        position: [0.0, 0.0, 1.0],
                        direction: [0.0, 1.0, 0.0],
                    },
                ],
                "two positions",
            ),
        ];
        for (channels, what) in cases {
            let e = VirtualPoint::from_channels("bad", 1, x, PointKind::Translational, &channels, None).unwrap_err();
            assert!(e.to_string().contains(what), "{e}");
        }
        let e =
            VirtualPoint::from_channels("w", 1, x, PointKind::Translational, &[good], Some(&[1.0, 2.0])).unwrap_err();
        assert!(e.to_string().contains("2 weights for 1 channels"), "{e}");
    }

    /// Turning the data and projecting equals projecting unturned data with turned channel
    /// directions and turned kept rows: what a substructure measured in its own axes needs.
    #[test]
    fn turned_projection_equals_projecting_turned_data() {
        use crate::grid::FrequencyGrid;
        let (c, sn) = (0.6f64.cos(), 0.6f64.sin());
        // A turn about an oblique axis, so no entry is zero.
        let rz = [[c, -sn, 0.0], [sn, c, 0.0], [0.0, 0.0, 1.0]];
        let rx = [[1.0, 0.0, 0.0], [0.0, c, -sn], [0.0, sn, c]];
        let r: [[f64; 3]; 3] =
            std::array::from_fn(|i| std::array::from_fn(|j| (0..3).map(|k| rz[i][k] * rx[k][j]).sum()));
        let patch = square_patch();
        let mut labels: Vec<Dof> = patch
            .iter()
            .flat_map(|n| Dof::of_point(n.0, &Direction::TRANSLATIONS))
            .collect();
        labels.extend(Dof::of_point(9, &Direction::ALL));
        let old = DofSet::new(labels.clone(), "data").unwrap();
        let n = labels.len();
        let grid = FrequencyGrid::from_hz(vec![5.0, 50.0]).unwrap();
        let data: Vec<c64> = (0..2 * n * n)
            .map(|k| c64::new((k as f64 * 0.37).sin(), (k as f64 * 0.11).cos()))
            .collect();
        let frf = FrfArray::from_data(grid, old.clone(), old.clone(), data).unwrap();
        let turned_positions: Vec<(u64, [f64; 3])> = patch
            .iter()
            .map(|&(id, x)| (id, std::array::from_fn(|i| (0..3).map(|k| r[i][k] * x[k]).sum())))
            .collect();
        let centre = [0.2, 0.9, -0.1];
        let keep = Dof::of_point(9, &Direction::ALL);
        // Reference: turn the data, then an ordinary node patch.
        let vp = VirtualPoint::new("p", 100, centre, PointKind::Rigid, &turned_positions, None).unwrap();
        let reference = Projection::new(frf.outputs(), &[&vp], &keep)
            .unwrap()
            .apply_frf(&frf.rotated(&r).unwrap())
            .unwrap();
        // Channels along the turned axes, on the data as measured.
        let channels: Vec<Channel> = turned_positions
            .iter()
            .flat_map(|&(id, x)| {
                Direction::TRANSLATIONS
                    .iter()
                    .enumerate()
                    .map(move |(a, &dir)| Channel {
                        dof: Dof::new(id, dir),
                        position: x,
                        direction: [r[0][a], r[1][a], r[2][a]],
                    })
            })
            .collect();
        let cvp = VirtualPoint::from_channels("p", 100, centre, PointKind::Rigid, &channels, None).unwrap();
        let turned = Projection::turned(frf.outputs(), &[&cvp], &keep, &r)
            .unwrap()
            .apply_frf(&frf)
            .unwrap();
        assert_eq!(turned.outputs(), reference.outputs());
        for f in 0..2 {
            let scale = reference.at(f).norm_max();
            for i in 0..12 {
                for j in 0..12 {
                    let (a, b) = (turned.get(f, i, j), reference.get(f, i, j));
                    assert!((a - b).norm() <= 1e-13 * scale, "line {f} ({i}, {j}): {a} vs {b}");
                }
            }
        }
        // Turned kept DOFs need the whole triple; the identity does not.
        let partial = DofSet::new(vec![Dof::new(9, Direction::Ux)], "one").unwrap();
        assert!(Projection::turned(&partial, &[], &[Dof::new(9, Direction::Ux)], &r).is_err());
        assert!(Projection::new(&partial, &[], &[Dof::new(9, Direction::Ux)]).is_ok());
    }

    #[test]
    fn translational_point_is_weighted_mean() {
        let w = [1.0, 2.0, 3.0, 4.0];
        let vp = VirtualPoint::new("p", 9, [0.0; 3], PointKind::Translational, &square_patch(), Some(&w)).unwrap();
        let t = vp.transform();
        assert!((t[(0, 0)] - 0.1).abs() < 1e-15);
        assert!((t[(1, 10)] - 0.4).abs() < 1e-15);
        assert!(t[(0, 1)].abs() < 1e-15);
    }

    #[test]
    fn two_sided_frf_projection_equals_projected_modes() {
        use crate::dof::DofSet;
        use crate::grid::FrequencyGrid;
        use crate::modal::ModalModel;
        let patch = square_patch();
        let vp = VirtualPoint::new("p", 100, [0.5, 0.5, 0.0], PointKind::Rigid, &patch, None).unwrap();
        let nodal = DofSet::new(vp.nodal_dofs(), "nodal").unwrap();
        let shapes = Mat::from_fn(12, 5, |i, r| ((i * 7 + r * 3) as f64 * 0.37).sin());
        let model = ModalModel::from_hz(
            "m",
            nodal.clone(),
            shapes,
            &[0.0, 50.0, 120.0, 300.0, 700.0],
            vec![0.0, 0.02, 0.02, 0.03, 0.01],
            vec![1.0; 5],
        )
        .unwrap();
        let grid = FrequencyGrid::from_hz(vec![10.0, 80.0, 400.0]).unwrap();
        let frf = model.receptance(&grid, nodal.as_slice()).unwrap();
        let proj = Projection::new(&nodal, &[&vp], &[]).unwrap();
        let two_sided = proj.apply_frf(&frf).unwrap();
        let exact = model.project(&[&vp], &[]).unwrap();
        let direct = exact.receptance(&grid, exact.dofs().as_slice()).unwrap();
        for f in 0..grid.len() {
            for i in 0..6 {
                for j in 0..6 {
                    let (a, b) = (two_sided.get(f, i, j), direct.get(f, i, j));
                    assert!((a - b).norm() <= 1e-12 * direct.at(f).norm_max(), "{f} {i} {j}");
                }
            }
        }
    }

    /// Moving a rigid point's projected receptances with `rigid_transfer` equals projecting
    /// about the new centre directly (weighted, non-planar patch; a kept nodal DOF sees the
    /// one-sided map on its cross terms).
    #[test]
    fn rigid_transfer_equals_projection_about_the_new_centre() {
        use crate::dof::DofSet;
        use crate::grid::FrequencyGrid;
        use crate::modal::ModalModel;
        let patch = vec![
            (1, [0.0, 0.0, 0.0]),
            (2, [0.3, 0.0, 0.05]),
            (3, [0.3, 0.2, 0.0]),
            (4, [0.0, 0.2, -0.04]),
            (5, [0.15, 0.1, 0.02]),
        ];
        let w = [1.0, 0.5, 2.0, 1.5, 3.0];
        let (c0, c1) = ([0.15, 0.1, 0.0], [0.42, -0.3, 0.25]);
        let at = |c| VirtualPoint::new("p", 100, c, PointKind::Rigid, &patch, Some(&w)).unwrap();
        let (vp0, vp1) = (at(c0), at(c1));
        let mut labels = vp0.nodal_dofs();
        labels.push(Dof::new(9, crate::Direction::Uy));
        let nodal = DofSet::new(labels, "nodal").unwrap();
        let shapes = Mat::from_fn(16, 6, |i, r| ((i * 5 + r * 11) as f64 * 0.29).cos());
        let model = ModalModel::from_hz(
            "m",
            nodal.clone(),
            shapes,
            &[0.0, 40.0, 90.0, 210.0, 500.0, 900.0],
            vec![0.0, 0.02, 0.03, 0.02, 0.01, 0.05],
            vec![1.0; 6],
        )
        .unwrap();
        let grid = FrequencyGrid::from_hz(vec![15.0, 95.0, 640.0]).unwrap();
        let frf = model.receptance(&grid, nodal.as_slice()).unwrap();
        let keep = [Dof::new(9, crate::Direction::Uy)];
        let mut moved = Projection::new(&nodal, &[&vp0], &keep)
            .unwrap()
            .apply_frf(&frf)
            .unwrap();
        moved.transform_point(100, &rigid_transfer(c0, c1)).unwrap();
        let direct = Projection::new(&nodal, &[&vp1], &keep)
            .unwrap()
            .apply_frf(&frf)
            .unwrap();
        for f in 0..grid.len() {
            let scale = direct.at(f).norm_max();
            for i in 0..7 {
                for j in 0..7 {
                    let (a, b) = (moved.get(f, i, j), direct.get(f, i, j));
                    assert!((a - b).norm() <= 1e-12 * scale, "line {f}, {i}/{j}: {a} vs {b}");
                }
            }
        }
    }

    #[test]
    fn transform_point_needs_all_six_dofs() {
        use crate::dof::DofSet;
        use crate::grid::FrequencyGrid;
        let three = DofSet::of_points(&[4], &crate::Direction::TRANSLATIONS, "t").unwrap();
        let grid = FrequencyGrid::from_hz(vec![1.0]).unwrap();
        let mut frf = FrfArray::zeros(grid, three.clone(), three);
        let e = frf.transform_point(4, &rigid_transfer([0.0; 3], [1.0; 3])).unwrap_err();
        assert!(e.to_string().contains("point 4 has 3 of its six"), "{e}");
        // A point the array does not hold is left alone.
        frf.transform_point(5, &rigid_transfer([0.0; 3], [1.0; 3])).unwrap();
    }

    #[test]
    fn single_node_rigid_point_is_an_error_not_a_panic() {
        let e = VirtualPoint::new("one", 1, [0.0; 3], PointKind::Rigid, &[(7, [0.1, 0.0, 0.0])], None).unwrap_err();
        assert!(matches!(e, CoreError::RankDeficientPatch { nodes: 1, .. }), "{e}");
        let two = [(1, [0.0; 3]), (2, [1.0, 0.0, 0.0])];
        assert!(VirtualPoint::new("two", 1, [0.5, 0.0, 0.0], PointKind::Rigid, &two, None).is_err());
    }

    #[test]
    fn collinear_patch_names_the_rotation() {
        let line = vec![(1, [0.0, 0.0, 0.0]), (2, [1.0, 0.0, 0.0]), (3, [2.0, 0.0, 0.0])];
        let e = VirtualPoint::new("rail-3", 1, [1.0, 0.0, 0.0], PointKind::Rigid, &line, None).unwrap_err();
        let msg = e.to_string();
        assert!(msg.contains("rail-3") && msg.contains("rx"), "{msg}");
        // The same nodes are fine for a translational point.
        assert!(VirtualPoint::new("rail-3", 1, [1.0, 0.0, 0.0], PointKind::Translational, &line, None).is_ok());
        assert!(VirtualPoint::new("e", 1, [0.0; 3], PointKind::Rigid, &[], None).is_err());
    }
}
