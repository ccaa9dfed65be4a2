//! Shared test support: random toy systems built with rcsa-fe, their FBS solution through
//! rcsa-core, and the direct full-order reference. Strategies are plain functions returning
//! `impl Strategy`, in the style of nalgebra's proptest support.
#![allow(dead_code)]

use proptest::prelude::*;
use rcsa::core::*;
use rcsa::fe::*;

pub const EYE: [[f64; 3]; 3] = [[1.0, 0.0, 0.0], [0.0, 1.0, 0.0], [0.0, 0.0, 1.0]];

/// One attachment of a toy part that joints may use.
#[derive(Debug, Clone)]
pub struct Site {
    pub attachment: Attachment,
    /// Point id of the attachment in FBS (VP id or node id).
    pub point: u64,
    /// Whether the site carries rotations (rigid VP or beam node).
    pub rotations: bool,
}

/// A toy substructure with its attachment sites and an output DOF.
#[derive(Debug, Clone)]
pub struct ToyPart {
    pub fe: FeModel,
    pub sites: Vec<Site>,
    pub output: Dof,
}

/// A coupled toy system.
#[derive(Debug, Clone)]
pub struct ToySystem {
    pub parts: Vec<FeModel>,
    pub modal: Vec<ModalModel>,
    pub joints: Vec<FeJoint>,
    pub outputs: Vec<(usize, Dof)>,
}

/// Part kinds.
#[derive(Debug, Clone, Copy)]
pub enum Kind {
    Chain,
    Beam,
    Box,
}

/// Random joint law for one direction: mostly flexible, some free or rigid. Joint damping
/// ratios start at 1 %: an undamped joint mode (e.g. a free part on springs, whose rigid-body
/// modes carry no structural damping) is a singular point where the response, and the gap
/// between any two correct methods, grows without bound.
pub fn joint_direction() -> impl Strategy<Value = JointDirection> {
    prop_oneof![
        6 => (6.0f64..9.0, 0.01f64..0.2).prop_map(|(lk, z)| JointDirection::with_damping_ratio(10f64.powf(lk), z, 1.0)),
        1 => Just(JointDirection::Free),
        1 => Just(JointDirection::Rigid),
    ]
}

/// A random toy part of `kind` whose node ids start at `base`.
pub fn toy_part(kind: Kind, base: u64, force_ground: bool) -> impl Strategy<Value = ToyPart> {
    let damping = prop_oneof![
        (0.005f64..0.05).prop_map(|z| Damping::Modal { zeta: z }),
        (1e-8f64..1e-6).prop_map(|b| Damping::Rayleigh { alpha: 0.0, beta: b }),
    ];
    (2usize..5, any::<bool>(), damping, 0.5f64..2.0, any::<u64>()).prop_map(
        move |(n, grounded, damping, scale, mask)| {
            let grounded = grounded || force_ground;
            let mut fe = FeModel::new(&format!("part{base}"));
            let mut sites = Vec::new();
            let output = match kind {
                Kind::Chain => {
                    for i in 0..n {
                        fe.add_node(base + i as u64, [i as f64, 0.0, 0.0]).unwrap();
                        fe.add_element(Element::Mass {
                            node: base + i as u64,
                            mass: scale * (1.0 + i as f64 * 0.3),
                            inertia: [0.0; 3],
                        })
                        .unwrap();
                        if i > 0 {
                            let k = [1e6 * scale, 2e6, 1.5e6 / scale];
                            fe.add_element(Element::Spring {
                                a: base + i as u64 - 1,
                                b: Some(base + i as u64),
                                frame: EYE,
                                stiffness: k.to_vec(),
                                damping: vec![],
                            })
                            .unwrap();
                        }
                    }
                    if grounded {
                        fe.add_element(Element::Spring {
                            a: base,
                            b: None,
                            frame: EYE,
                            stiffness: vec![3e6; 3],
                            damping: vec![],
                        })
                        .unwrap();
                    }
                    for i in [0, n - 1] {
                        sites.push(Site {
                            attachment: Attachment::Node(base + i as u64),
                            point: base + i as u64,
                            rotations: false,
                        });
                    }
                    Dof::new(base + (n / 2) as u64, Direction::Ux)
                }
                Kind::Beam => {
                    let line = BeamLine::new([0.0; 3], [0.3 * scale, 0.05, 0.0], n, base);
                    // Soft material for the same reason as the boxes below: the stiffest parts set
                    // λ_max, and ε·λ_max/ω² is the floor of the reference at low frequency.
                    fe.add_beam_line(&line, soft_material(), Section::circle(0.03), [0.0, 0.0, 1.0])
                        .unwrap();
                    if grounded {
                        fe.fix(&[base], &Direction::ALL).unwrap();
                    }
                    for i in [n / 2, n] {
                        sites.push(Site {
                            attachment: Attachment::Node(base + i as u64),
                            point: base + i as u64,
                            rotations: true,
                        });
                    }
                    Dof::new(base + n as u64, Direction::Uy)
                }
                Kind::Box => {
                    // A soft (polymer-like) box keeps its modes within two decades of the chains and
                    // beams. A steel box would put λ_max ~ 1e13 next to ω² ~ 1e5, and the round-off
                    // of its rigid-body null space (ε·λ_max/ω²) would then limit the agreement with
                    // the reference, not the coupling being tested.
                    let mesh = BoxMesh::new([0.0; 3], [0.1 * scale, 0.06, 0.04], [n.min(3), 1, 1], base);
                    fe.add_box(&mesh, soft_material()).unwrap();
                    if grounded {
                        let ids: Vec<u64> = mesh.face(Face::XMin).iter().map(|n| n.0).collect();
                        fe.fix(&ids, &Direction::TRANSLATIONS).unwrap();
                    }
                    for (k, face) in [Face::ZMax, Face::XMax].into_iter().enumerate() {
                        // A random patch: the face nodes picked by `mask`, or the whole face when
                        // the pick has fewer than three nodes.
                        let all = mesh.face(face);
                        let picked: Vec<(u64, [f64; 3])> = all
                            .iter()
                            .enumerate()
                            .filter(|(i, _)| mask >> ((i + 16 * k) % 64) & 1 == 1)
                            .map(|(_, n)| *n)
                            .collect();
                        let nodes = if picked.len() >= 3 { picked } else { all };
                        let c = centroid(&nodes);
                        let id = base + 50_000 + k as u64;
                        let kind = if k == 0 {
                            PointKind::Rigid
                        } else {
                            PointKind::Translational
                        };
                        let vp = VirtualPoint::new(&format!("vp{id}"), id, c, kind, &nodes, None)
                            .or_else(|_| {
                                VirtualPoint::new(
                                    &format!("vp{id}"),
                                    id,
                                    centroid(&mesh.face(face)),
                                    kind,
                                    &mesh.face(face),
                                    None,
                                )
                            })
                            .unwrap();
                        sites.push(Site {
                            attachment: Attachment::Patch(vp),
                            point: id,
                            rotations: kind == PointKind::Rigid,
                        });
                    }
                    Dof::new(mesh.nearest([0.1 * scale, 0.06, 0.0]).0, Direction::Uz)
                }
            };
            fe.set_damping(damping).unwrap();
            ToyPart { fe, sites, output }
        },
    )
}

/// A polymer-like material (E = 5 GPa, ν = 0.35, ρ = 2000 kg/m³) for the toy beams and boxes.
pub fn soft_material() -> Material {
    Material::new(5e9, 0.35, 2000.0).unwrap()
}

pub fn centroid(nodes: &[(u64, [f64; 3])]) -> [f64; 3] {
    let n = nodes.len() as f64;
    [0, 1, 2].map(|a| nodes.iter().map(|p| p.1[a]).sum::<f64>() / n)
}

/// Random part kinds.
pub fn kind() -> impl Strategy<Value = Kind> {
    prop_oneof![Just(Kind::Chain), Just(Kind::Beam), Just(Kind::Box)]
}

/// A random joint between sites: 3-DOF, or 6-DOF when both sites carry rotations.
fn joint_for(name: &str, rot: bool, dirs: &[JointDirection], rotate: f64) -> Joint {
    let (c, s) = (rotate.cos(), rotate.sin());
    let frame = [[c, s, 0.0], [-s, c, 0.0], [0.0, 0.0, 1.0]];
    // Rotational stiffness of a real joint is about k·L² for a patch of size L; L = 0.1 m keeps
    // the random joints physical (k_rot ≫ k·L² makes interface systems needlessly ill-posed).
    let rotational = |d: JointDirection| match d {
        JointDirection::Flexible { stiffness, damping } => JointDirection::flexible(stiffness * 0.01, damping * 0.01),
        other => other,
    };
    let d = if rot {
        dirs[..3]
            .iter()
            .copied()
            .chain(dirs[3..].iter().map(|&d| rotational(d)))
            .collect()
    } else {
        dirs[..3].to_vec()
    };
    Joint::new(name, frame, d).unwrap()
}

/// A random system of 2–3 parts joined in a chain by 1–2 joints per link, plus optionally one
/// joint with both ends on the same part. Part 0 is always grounded: a system that is free as a
/// whole makes K − ω²M of the direct reference nearly singular at low frequency (condition
/// λ_max/ω²), so the reference, not FBS, would limit the achievable agreement.
pub fn toy_system() -> impl Strategy<Value = ToySystem> {
    (2usize..4)
        .prop_flat_map(|np| {
            let parts = proptest::collection::vec(kind(), np).prop_flat_map(|kinds| {
                kinds
                    .iter()
                    .enumerate()
                    .map(|(i, &k)| toy_part(k, 1000 * (i as u64 + 1), i == 0))
                    .collect::<Vec<_>>()
            });
            let laws = proptest::collection::vec(proptest::collection::vec(joint_direction(), 6), 2 * np);
            (
                parts,
                laws,
                proptest::collection::vec(0.0f64..1.0, 2 * np),
                any::<bool>(),
                any::<bool>(),
            )
        })
        .prop_map(|(parts, laws, angles, self_pair, second)| {
            let mut joints = Vec::new();
            let mut j = 0;
            for p in 1..parts.len() {
                let nlinks = if second { 2 } else { 1 };
                for l in 0..nlinks {
                    let (sa, sb) = (&parts[p - 1].sites[(l + 1) % 2], &parts[p].sites[l % 2]);
                    let rot = sa.rotations && sb.rotations;
                    joints.push(FeJoint {
                        name: format!("j{j}"),
                        a: (p - 1, sa.attachment.clone()),
                        b: (p, sb.attachment.clone()),
                        joint: joint_for(&format!("j{j}"), rot, &laws[j], angles[j]),
                    });
                    j += 1;
                }
            }
            if self_pair && !second {
                let last = parts.len() - 1;
                let (sa, sb) = (&parts[last].sites[0], &parts[last].sites[1]);
                let rot = sa.rotations && sb.rotations;
                let flexible: Vec<JointDirection> = laws[j]
                    .iter()
                    .map(|d| {
                        if *d == JointDirection::Rigid {
                            JointDirection::flexible(5e7, 10.0)
                        } else {
                            *d
                        }
                    })
                    .collect();
                joints.push(FeJoint {
                    name: "self".into(),
                    a: (last, sa.attachment.clone()),
                    b: (last, sb.attachment.clone()),
                    joint: joint_for("self", rot, &flexible, angles[j]),
                });
            }
            let outputs: Vec<(usize, Dof)> = parts.iter().enumerate().map(|(i, p)| (i, p.output)).collect();
            let fe: Vec<FeModel> = parts.into_iter().map(|p| p.fe).collect();
            let modal = fe
                .iter()
                .map(|f| modal_analysis(f, &ModalOptions::default()).unwrap())
                .collect();
            ToySystem {
                parts: fe,
                modal,
                joints,
                outputs,
            }
        })
}

/// Random frequency lines spread over the system's band (below and above its modes).
pub fn lines_for(sys: &ToySystem, fractions: &[f64]) -> FrequencyGrid {
    let mut w: Vec<f64> = sys
        .modal
        .iter()
        .flat_map(|m| m.omega().iter().copied().filter(|&x| x > 0.0))
        .collect();
    w.sort_by(f64::total_cmp);
    let (lo, hi) = (
        w[0] / (2.0 * std::f64::consts::PI),
        w[w.len() / 2] / (2.0 * std::f64::consts::PI),
    );
    let mut hz: Vec<f64> = fractions
        .iter()
        .map(|&t| lo * 0.2 * (hi * 3.0 / (lo * 0.2)).powf(t))
        .collect();
    hz.sort_by(f64::total_cmp);
    hz.dedup_by(|a, b| (*a - *b).abs() < 1e-9 * *b);
    FrequencyGrid::from_hz(hz).unwrap()
}

/// The points and kept DOFs each part contributes to FBS, plus contact pairs.
fn fbs_setup(sys: &ToySystem) -> (Vec<Vec<VirtualPoint>>, Vec<Vec<Dof>>, Vec<ContactPair>) {
    let np = sys.parts.len();
    let mut vps: Vec<Vec<VirtualPoint>> = vec![Vec::new(); np];
    let mut keep: Vec<Vec<Dof>> = vec![Vec::new(); np];
    for &(p, d) in &sys.outputs {
        keep[p].push(d);
    }
    let mut pairs = Vec::new();
    let point = |part: usize,
                 at: &Attachment,
                 ndofs: usize,
                 vps: &mut Vec<Vec<VirtualPoint>>,
                 keep: &mut Vec<Vec<Dof>>|
     -> u64 {
        match at {
            Attachment::Node(n) => {
                for &d in &Direction::ALL[..ndofs] {
                    let dof = Dof::new(*n, d);
                    if !keep[part].contains(&dof) {
                        keep[part].push(dof);
                    }
                }
                *n
            }
            Attachment::Patch(vp) => {
                if !vps[part].iter().any(|v| v.id() == vp.id()) {
                    vps[part].push(vp.clone());
                }
                vp.id()
            }
        }
    };
    for j in &sys.joints {
        let nd = j.joint.ndofs();
        let pa = point(j.a.0, &j.a.1, nd, &mut vps, &mut keep);
        let pb = point(j.b.0, &j.b.1, nd, &mut vps, &mut keep);
        pairs.push(ContactPair {
            name: j.name.clone(),
            a: PointRef {
                component: j.a.0,
                point: pa,
            },
            b: PointRef {
                component: j.b.0,
                point: pb,
            },
            joint: j.joint.clone(),
        });
    }
    (vps, keep, pairs)
}

/// Each part's receptance at its projected DOFs, keeping `modes[p]` modes, with or without
/// the residual flexibility of the rest.
pub fn component_frfs(
    sys: &ToySystem,
    modes: &[usize],
    residual: bool,
    grid: &FrequencyGrid,
) -> (Vec<FrfArray>, Vec<ContactPair>) {
    let (models, pairs) = component_models(sys, modes, residual);
    let frfs = models
        .iter()
        .map(|model| model.receptance(grid, model.dofs().as_slice()).unwrap())
        .collect();
    (frfs, pairs)
}

/// Each part's modal model projected to its virtual points and kept DOFs (truncated to
/// `modes`, optionally with residual flexibility), and the contact pairs.
pub fn component_models(sys: &ToySystem, modes: &[usize], residual: bool) -> (Vec<ModalModel>, Vec<ContactPair>) {
    let (vps, keep, pairs) = fbs_setup(sys);
    let models = (0..sys.parts.len())
        .map(|p| {
            let refs: Vec<&VirtualPoint> = vps[p].iter().collect();
            let full = sys.modal[p].project(&refs, &keep[p]).unwrap();
            let mut model = full.truncated(modes[p]);
            if residual {
                let r = residual_flexibility(&full, modes[p], full.dofs().as_slice()).unwrap();
                model = model.with_residual(r).unwrap();
            }
            model
        })
        .collect();
    (models, pairs)
}

/// One-shot FBS of the system at its outputs.
pub fn fbs(sys: &ToySystem, modes: &[usize], residual: bool, grid: &FrequencyGrid) -> CoupledFrf {
    try_fbs(sys, modes, residual, grid).unwrap()
}

/// [`fbs`], or the coupling's error (a singular interface of a truncated basis).
pub fn try_fbs(
    sys: &ToySystem,
    modes: &[usize],
    residual: bool,
    grid: &FrequencyGrid,
) -> rcsa::core::Result<CoupledFrf> {
    let (frfs, pairs) = component_frfs(sys, modes, residual, grid);
    let sets: Vec<&DofSet> = frfs.iter().map(|f| f.outputs()).collect();
    let outputs: Vec<OutputRef> = sys
        .outputs
        .iter()
        .map(|&(c, dof)| OutputRef { component: c, dof })
        .collect();
    let plan = CouplingPlan::new(&sets, &pairs, &outputs).unwrap();
    let refs: Vec<&FrfArray> = frfs.iter().collect();
    plan.couple(&refs, &CouplingOptions::default())
}

/// Full-basis mode counts.
pub fn full_modes(sys: &ToySystem) -> Vec<usize> {
    sys.modal.iter().map(|m| m.nmodes()).collect()
}

/// Direct full-order reference at the outputs.
fn toy_parts(sys: &ToySystem) -> Vec<Part<'_>> {
    sys.parts
        .iter()
        .zip(&sys.modal)
        .map(|(p, m)| Part::new(p).with_modal(m))
        .collect()
}

pub fn direct(sys: &ToySystem, grid: &FrequencyGrid) -> FrfArray {
    let cs = CoupledFeSystem::new("toy", &toy_parts(sys), &sys.joints, &[], &DirectOptions::default()).unwrap();
    cs.frf(grid, &sys.outputs, &sys.outputs).unwrap()
}

/// Lowest non-zero natural frequency (Hz) of the coupled full-order system.
pub fn lowest_coupled_hz(sys: &ToySystem) -> f64 {
    let cs = CoupledFeSystem::new("toy", &toy_parts(sys), &sys.joints, &[], &DirectOptions::default()).unwrap();
    cs.natural_frequencies_hz()
        .unwrap()
        .into_iter()
        .find(|&f| f > 0.0)
        .unwrap_or(f64::INFINITY)
}

/// max over lines of max |a − b| / max |b| at that line.
pub fn rel_error(a: &FrfArray, b: &FrfArray) -> f64 {
    (0..a.grid().len()).map(|f| line_error(a, b, f)).fold(0.0, f64::max)
}

/// [`rel_error`] on line `f` alone.
pub fn line_error(a: &FrfArray, b: &FrfArray, f: usize) -> f64 {
    let (x, y) = (a.at(f), b.at(f));
    let mut scale = 0.0f64;
    let mut err = 0.0f64;
    for i in 0..x.nrows() {
        for j in 0..x.ncols() {
            scale = scale.max(y[(i, j)].norm());
            err = err.max((x[(i, j)] - y[(i, j)]).norm());
        }
    }
    err / scale
}

/// Whether every entry is finite.
pub fn finite(a: &FrfArray) -> bool {
    a.data().iter().all(|z| z.re.is_finite() && z.im.is_finite())
}
