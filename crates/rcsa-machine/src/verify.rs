//! Independent checks of a machine's FBS result: the coupled model assembled directly in the
//! modal coordinates of the same retained modes, and the direct full-order FE reference.
//!
//! Each substructure contributes diag(m_r (ω_r² − ω² + 2i ζ_r ω ω_r)) in its modal coordinates
//! η_s; each joint direction with gap g = ψ η (ψ = axis · (φ_b − φ_a) at the virtual points)
//! carries a force λ = k̃ g (k̃ = k + iωc), and the system is assembled in mixed form
//!
//! ```text
//! [ Z_m   Ψᵀ      ] [η]   [Φ_Oᵀ]
//! [ Ψ    −K̃⁻¹    ] [λ] = [ 0  ]
//! ```
//!
//! with −1/k̃ on the diagonal of a flexible direction and 0 for a rigid one (the constraint
//! ψ η = 0). Eliminating λ gives Z_m + Ψᵀ K̃ Ψ, the penalty form; the mixed form is solved
//! instead because it keeps its digits for stiff joints, where k ψᵀψ would swamp the modal
//! terms (a 10¹⁴ N/m joint on a 10⁷ N/m mode loses about seven digits in penalty form). The
//! response at the outputs is Φ_O η. This solves one assembled system per line, where FBS
//! couples receptances, so agreement to round-off shows the coupling exact for any truncation.

use faer::linalg::solvers::Solve;
use faer::Mat;
use rcsa_core::{c64, Direction, Dof, DofSet, FrequencyGrid, FrfArray, JointDirection};

use crate::build::Substructure;
use crate::error::Result;
use crate::pose::{pose_models, Pose};
use crate::resolved::NamedId;
use crate::validate::Machine;

/// The substructures with their retained modes alone, or `None` when none has residual
/// flexibility. [`modal_assembly_at_pose`] has no coordinate for a residual, so FBS is compared
/// with it on these models.
pub fn without_residuals(subs: &[Substructure]) -> Option<Vec<Substructure>> {
    subs.iter().any(|s| s.modal.residual().is_some()).then(|| {
        subs.iter()
            .map(|s| Substructure {
                modal: s.modal.clone().without_residual(),
                ..s.clone()
            })
            .collect()
    })
}

/// The receptance at every named point's x, y, z at `pose` (labels as in FBS results), from the
/// modal-coordinate assembly of the retained modes. Residual flexibility has no modal
/// coordinate and is left out: compare with FBS of the models [`without_residuals`] returns.
pub fn modal_assembly_at_pose(
    m: &Machine,
    subs: &[Substructure],
    pose: &Pose,
    grid: &FrequencyGrid,
) -> Result<FrfArray> {
    let pm = pose_models(m, subs, pose)?;
    let offsets: Vec<usize> = pm
        .projected
        .iter()
        .scan(0, |acc, p| {
            let o = *acc;
            *acc += p.nmodes();
            Some(o)
        })
        .collect();
    let nmodes: usize = pm.projected.iter().map(|p| p.nmodes()).sum();
    // Joint rows ψ over all modal coordinates, with their laws.
    let mut rows: Vec<(Vec<f64>, JointDirection)> = Vec::new();
    for pair in &pm.pairs {
        let q = pair.joint.frame();
        for (d, &law) in pair.joint.directions().iter().enumerate() {
            if law == JointDirection::Free {
                continue;
            }
            let base = if d < 3 { 0 } else { 3 };
            let axis = q[d % 3];
            let mut psi = vec![0.0; nmodes];
            for (side, sign) in [(pair.b, 1.0), (pair.a, -1.0)] {
                let model = &pm.projected[side.component];
                let shapes = model.shapes();
                for (k, &ak) in axis.iter().enumerate() {
                    if ak == 0.0 {
                        continue;
                    }
                    let dof = Dof::new(side.point, Direction::from_index(base + k).expect("index < 6"));
                    let row = model.dofs().require(&dof, "modal assembly")?;
                    for r in 0..model.nmodes() {
                        psi[offsets[side.component] + r] += sign * ak * shapes[(row, r)];
                    }
                }
            }
            rows.push((psi, law));
        }
    }
    let n = nmodes + rows.len();
    // Output shapes Φ_O (outputs × modes).
    let labels: Vec<Dof> = pm.point_dofs.iter().flatten().copied().collect();
    let out_of = |label: &Dof| {
        *pm.outputs
            .iter()
            .find(|o| o.dof == *label)
            .expect("every point label is an output")
    };
    let phi_o = Mat::<f64>::from_fn(labels.len(), nmodes, |i, j| {
        let out = out_of(&labels[i]);
        let model = &pm.projected[out.component];
        let lo = offsets[out.component];
        if j < lo || j >= lo + model.nmodes() {
            return 0.0;
        }
        let row = model.dofs().position(&out.dof).expect("outputs are model DOFs");
        model.shapes()[(row, j - lo)]
    });
    let set = DofSet::new(labels.clone(), "modal assembly outputs")?;
    let mut result = FrfArray::zeros(grid.clone(), set.clone(), set);
    for f in 0..grid.len() {
        let w = grid.omega(f);
        let mut z = Mat::<c64>::zeros(n, n);
        for (s, p) in pm.projected.iter().enumerate() {
            for r in 0..p.nmodes() {
                let (wr, zr, mr) = (p.omega()[r], p.zeta()[r], p.modal_mass()[r]);
                z[(offsets[s] + r, offsets[s] + r)] = c64::new(wr * wr - w * w, 2.0 * zr * w * wr) * mr;
            }
        }
        for (l, (psi, law)) in rows.iter().enumerate() {
            for a in 0..nmodes {
                z[(nmodes + l, a)] = c64::new(psi[a], 0.0);
                z[(a, nmodes + l)] = c64::new(psi[a], 0.0);
            }
            // 0 for a rigid direction, 1/k̃ for a flexible one (k > 0: `Joint::new`).
            if let Some(h) = law.compliance(w) {
                z[(nmodes + l, nmodes + l)] = -h;
            }
        }
        let rhs = Mat::<c64>::from_fn(n, labels.len(), |a, j| {
            c64::new(if a < nmodes { phi_o[(j, a)] } else { 0.0 }, 0.0)
        });
        let eta = z.partial_piv_lu().solve(&rhs);
        let mut blk = result.at_mut(f);
        for i in 0..labels.len() {
            for j in 0..labels.len() {
                let mut acc = c64::new(0.0, 0.0);
                for a in 0..nmodes {
                    acc += eta[(a, j)] * phi_o[(i, a)];
                }
                blk[(i, j)] = acc;
            }
        }
    }
    Ok(result)
}

/// The direct full-order reference: every substructure's full FE model
/// coupled with the same idealisation as FBS (joints between the virtual-point motions of the
/// pose's patches and windows), at the x, y, z of named point `point`. Dense solves when every
/// substructure has its full modal basis (modal damping makes C full), meant for a few lines;
/// a substructure solved for its lowest modes (the sparse eigensolver) is damped in those
/// modes only, through a low-rank term around a sparse LU, and its higher modes are undamped.
/// Rotated bodies (rotary axes) keep their DOFs in
/// their body frames; the joints act in the machine frame through each body's rotation, and the
/// point's block is rotated to the machine frame as FBS reports it.
pub fn direct_at_pose(
    m: &Machine,
    subs: &[Substructure],
    pose: &Pose,
    grid: &FrequencyGrid,
    point: NamedId,
) -> Result<FrfArray> {
    direct_at_points(m, subs, pose, grid, &[point])
}

/// [`direct_at_pose`] at several named points at once, with the cross receptances between
/// them (what relative outputs need): rows and columns are the points' x, y, z labels in
/// order.
pub fn direct_at_points(
    m: &Machine,
    subs: &[Substructure],
    pose: &Pose,
    grid: &FrequencyGrid,
    named: &[NamedId],
) -> Result<FrfArray> {
    use rcsa_fe::{Attachment, CoupledFeSystem, FeJoint, Part};
    let file = m.source();
    if let Some(&p) = named.iter().find(|&&p| p.index() >= m.named_ids().len()) {
        return Err(crate::pose::problem(
            file,
            "points".into(),
            format!("no named point {p}: the machine has {}", m.named_ids().len()),
        ));
    }
    let frames = crate::pose::body_frames(m, pose)?;
    let points = crate::pose::contact_points(m, subs, &frames, pose)?;
    let joints = m
        .contact_ids()
        .zip(&points)
        .map(|(k, p)| {
            let c = m.contact(k);
            Ok(FeJoint {
                name: m.contact_spec(k).name.clone(),
                a: (c.track.index(), Attachment::Patch(p.track.clone())),
                b: (c.carriage.index(), Attachment::Patch(p.carriage.clone())),
                joint: crate::pose::joint_in_machine_frame(m, k, &frames[c.carriage.index()])?,
            })
        })
        .collect::<Result<Vec<_>>>()?;
    let parts: Vec<_> = subs
        .iter()
        .enumerate()
        .map(|(i, s)| {
            s.fe.as_ref().ok_or_else(|| {
                let (key, what) = if s.frf.is_some() {
                    ("frf", "FRFs")
                } else {
                    ("modal", "modal data")
                };
                crate::pose::problem(
                    file,
                    format!("substructures[{i}].{key}"),
                    format!(
                        "the direct full-order reference needs FE substructures; `{}` is known by {what} only",
                        s.name
                    ),
                )
            })
        })
        .collect::<Result<_>>()?;
    let parts: Vec<Part<'_>> = parts
        .iter()
        .zip(subs)
        .zip(&frames)
        .map(|((fe, s), frame)| Part::new(fe).with_modal(&s.full_modal).rotated(frame.r))
        .collect();
    // A sparse-solved substructure has its lowest modes only: the reference damps those (a
    // low-rank term around the sparse LU) and leaves its higher modes undamped.
    let options = rcsa_fe::DirectOptions {
        damped_modes: rcsa_fe::DampedModes::Given,
        solve: rcsa_fe::DampingSolve::Auto,
    };
    let sys = CoupledFeSystem::new(&m.file.name, &parts, &joints, &[], &options)?;
    let all = crate::pose::named_points(m, subs)?;
    let mut io: Vec<(usize, Dof)> = Vec::new();
    let mut labels = Vec::new();
    for &point in named {
        let np = &all[point.index()];
        if np.patch.is_some() {
            return Err(crate::pose::problem(
                file,
                format!("points[{point}].patch"),
                format!(
                    "point `{}`: the direct full-order reference reports node points only, not patch points",
                    m.named_name(point)
                ),
            ));
        }
        io.extend(
            Direction::TRANSLATIONS
                .iter()
                .map(|&d| (np.substructure.index(), Dof::new(np.node, d))),
        );
        labels.extend(np.labels);
    }
    // Labelled by the points' FBS labels: substructures may number their nodes alike.
    let set = DofSet::new(labels, "direct reference")?;
    let raw = sys.frf_labelled(grid, &io, &io, set.clone(), set.clone())?;
    // Machine frame: block (a, b) is R_a G_body R_bᵀ.
    let rot: Vec<[[f64; 3]; 3]> = named
        .iter()
        .map(|&p| frames[all[p.index()].substructure.index()].r)
        .collect();
    let mut out = FrfArray::zeros(grid.clone(), set.clone(), set);
    let np3 = named.len();
    for f in 0..grid.len() {
        let g = raw.at(f);
        let mut dst = out.at_mut(f);
        for pa in 0..np3 {
            for pb in 0..np3 {
                let (ra, rb) = (rot[pa], rot[pb]);
                for i in 0..3 {
                    for j in 0..3 {
                        let mut acc = rcsa_core::c64::new(0.0, 0.0);
                        for a in 0..3 {
                            for b in 0..3 {
                                acc += g[(3 * pa + a, 3 * pb + b)] * (ra[i][a] * rb[j][b]);
                            }
                        }
                        dst[(3 * pa + i, 3 * pb + j)] = acc;
                    }
                }
            }
        }
    }
    Ok(out)
}
