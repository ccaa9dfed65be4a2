//! The passes of [`super::validate`], in the order it runs them; each adds the problems it
//! finds to the report and returns what later passes need (name indices, the kinematic tree,
//! the contact graph).

use super::*;

/// The frequency grid, damping defaults and cutting coefficient: the run's settings.
pub(super) fn settings(r: &mut Report<'_>, f: &MachineFile) -> rcsa_core::Result<rcsa_core::FrequencyGrid> {
    let fp = Path::root("frequency");
    let grid = match f.frequency.spacing {
        Spacing::Linear => {
            rcsa_core::FrequencyGrid::linear(f.frequency.start_hz, f.frequency.stop_hz, f.frequency.lines)
        }
        Spacing::Logarithmic => {
            rcsa_core::FrequencyGrid::logarithmic(f.frequency.start_hz, f.frequency.stop_hz, f.frequency.lines)
        }
    };
    if let Err(e) = &grid {
        r.add(&fp, e.to_string());
    }
    if f.frequency.lines > MAX_LINES {
        r.add(
            &fp.key("lines"),
            format!(
                "{} lines: at most {MAX_LINES} (every receptance array holds all lines; split the band into runs)",
                f.frequency.lines
            ),
        );
    }
    if f.frequency.stop_hz > MAX_FREQUENCY_HZ {
        r.add(
            &fp.key("stop_hz"),
            format!(
                "{:e} Hz is above {MAX_FREQUENCY_HZ:e} Hz: machine-tool structures have no modes there that modal data could describe",
                f.frequency.stop_hz
            ),
        );
    }
    check_ratio(r, &Path::root("modal_damping"), "modal damping ratio", f.modal_damping);
    if let Some(ks) = f.cutting_coefficient {
        if !(ks.is_finite() && ks > 0.0) {
            r.add(
                &Path::root("cutting_coefficient"),
                format!("a cutting coefficient must be positive (N/m²), not {ks}"),
            );
        }
    }

    grid
}

/// Substructure names, sources and models.
pub(super) fn substructures<'a>(r: &mut Report<'_>, f: &'a MachineFile) -> HashMap<&'a str, usize> {
    let sp = Path::root("substructures");
    let subs = index_names(r, &sp, "substructure", f.substructures.iter().map(|s| s.name.as_str()));
    for (i, s) in f.substructures.iter().enumerate() {
        let p = sp.index(i);
        let sources = [s.fe.is_some(), s.modal.is_some(), s.matrices.is_some(), s.frf.is_some()]
            .iter()
            .filter(|&&b| b)
            .count();
        match sources {
            0 => r.add(
                &p,
                format!(
                    "substructure `{}` needs a source: `fe`, `modal`, `matrices` or `frf`",
                    s.name
                ),
            ),
            1 => {}
            _ => r.add(
                &p.key(if s.frf.is_some() {
                    "frf"
                } else if s.modal.is_some() {
                    "modal"
                } else {
                    "matrices"
                }),
                format!(
                    "substructure `{}` has {sources} sources; give one of `fe`, `modal`, `matrices` or `frf`, not both",
                    s.name
                ),
            ),
        }
        if let Some(ms) = &s.modal {
            if usize::from(ms.uff.is_some()) + usize::from(ms.json.is_some()) != 1 {
                r.add(
                    &p.key("modal"),
                    format!(
                        "substructure `{}`: give the modal data as `uff: PATH` or `json: PATH` (one)",
                        s.name
                    ),
                );
            }
        }
        if let Some(frf) = &s.frf {
            frf_source(r, &p, s, frf);
        }
        if let Some(ff) = &s.file_frame {
            let fp = p.key("file_frame");
            if s.fe.is_some() {
                r.add(
                    &fp,
                    "`file_frame` places file data; a built-in `fe` model is placed by its coordinates",
                );
            }
            if let Some(q) = ff.rotation {
                let mut worst = 0.0f64;
                for i in 0..3 {
                    for j in 0..3 {
                        let dot: f64 = (0..3).map(|k| q[i][k] * q[j][k]).sum();
                        worst = worst.max((dot - if i == j { 1.0 } else { 0.0 }).abs());
                    }
                }
                let det = q[0][0] * (q[1][1] * q[2][2] - q[1][2] * q[2][1])
                    - q[0][1] * (q[1][0] * q[2][2] - q[1][2] * q[2][0])
                    + q[0][2] * (q[1][0] * q[2][1] - q[1][1] * q[2][0]);
                if !(worst <= 1e-9) || !(det > 0.0) {
                    r.add(
                        &fp.key("rotation"),
                        format!("not a rotation (rows orthonormal to 1e-9 and determinant +1): RRᵀ − I up to {worst:.2e}, det {det:.6}"),
                    );
                }
            }
            if ff.translation.is_some_and(|t| t.iter().any(|v| !v.is_finite())) {
                r.add(&fp.key("translation"), "translation must be finite");
            }
        }
        if let Some(z) = s.modal_damping {
            check_ratio(r, &p.key("modal_damping"), "modal damping ratio", z);
        }
        if let Some(m) = &s.modes {
            if m.count.is_some() == m.up_to_hz.is_some() {
                r.add(&p.key("modes"), "give exactly one of `count` or `up_to_hz`");
            }
            if m.count == Some(0) {
                r.add(&p.key("modes").key("count"), "mode count must be at least 1");
            }
            if let Some(hz) = m.up_to_hz {
                if !(hz.is_finite() && hz > 0.0) {
                    r.add(
                        &p.key("modes").key("up_to_hz"),
                        format!("{hz} Hz keeps no mode: give a positive frequency (a substructure without modes would be rigid ground)"),
                    );
                }
            }
        }
        if let Some(fe) = &s.fe {
            fe_model(r, &p.key("fe"), fe);
        }
    }

    subs
}

/// A substructure known by FRFs: no mode selection; a cross estimate's modes, damping and
/// reference DOFs.
fn frf_source(r: &mut Report<'_>, p: &Path, s: &SubstructureSpec, frf: &FrfSpec) {
    if s.modes.is_some() {
        r.add(
            &p.key("modes"),
            format!("substructure `{}` is known by FRFs: it has no modes to select", s.name),
        );
    }
    if let Some(ce) = &frf.cross_estimate {
        let cp = p.key("frf").key("cross_estimate");
        if ce.modes_hz.is_empty() {
            r.add(&cp.key("modes_hz"), "list at least one natural frequency (Hz)");
        }
        if let Some(i) = ce.modes_hz.iter().position(|f| !(f.is_finite() && *f > 0.0)) {
            r.add(
                &cp.key("modes_hz").index(i),
                format!("{} Hz must be positive", ce.modes_hz[i]),
            );
        }
        if let Some(d) = &ce.damping {
            if d.len() != ce.modes_hz.len() {
                r.add(
                    &cp.key("damping"),
                    format!("{} damping ratios for {} modes", d.len(), ce.modes_hz.len()),
                );
            }
            if let Some(i) = d.iter().position(|z| !(z.is_finite() && *z > 0.0 && *z < 1.0)) {
                r.add(
                    &cp.key("damping").index(i),
                    format!("damping ratio {} must lie in (0, 1)", d[i]),
                );
            }
        }
        if ce.references.is_empty() {
            r.add(&cp.key("references"), "give at least one reference DOF");
        }
        for (i, d) in ce.references.iter().enumerate() {
            if Direction::parse(&d.direction).is_none() {
                r.add(
                    &cp.key("references").index(i).key("direction"),
                    format!("`{}` is not ux, uy, uz, rx, ry or rz", d.direction),
                );
            }
        }
    }
}

/// A built-in FE model: boxes, beams, links and fixed regions, within the element-size, DOF
/// and memory bounds.
fn fe_model(r: &mut Report<'_>, fp: &Path, fe: &FeSpec) {
    if fe.boxes.is_empty() && fe.beams.is_empty() {
        r.add(fp, "an FE model needs at least one box or beam");
    }
    for (b, bx) in fe.boxes.iter().enumerate() {
        let bp = fp.key("boxes").index(b);
        if bx.size.iter().any(|&v| !(v.is_finite() && v > 0.0)) || bx.divisions.contains(&0) {
            r.add(&bp, "box size must be positive and divisions at least 1");
            continue;
        }
        if let Some(message) = coordinate_problem(bx.origin) {
            r.add(&bp.key("origin"), message);
        } else if let Some(message) = coordinate_problem(std::array::from_fn(|a| bx.origin[a] + bx.size[a])) {
            r.add(&bp.key("size"), format!("the far corner {message}"));
        }
        if let Some(a) = (0..3).find(|&a| bx.size[a] / (bx.divisions[a] as f64) < MIN_ELEMENT_LENGTH) {
            r.add(
                &bp,
                format!(
                    "elements {:e} m long along {} are shorter than {MIN_ELEMENT_LENGTH:e} m: nodes \
                     closer than that cannot be told apart",
                    bx.size[a] / (bx.divisions[a] as f64),
                    ["x", "y", "z"][a]
                ),
            );
        }
    }
    let bound = fe_dof_bound(fe);
    if bound.is_none_or(|d| d > MAX_FE_DOFS) {
        let size = bound.map_or("more than 10¹⁹".into(), |d| format!("about {:.2e}", d as f64));
        r.add(
            fp,
            format!(
                "the boxes and beams would make {size} DOFs; the built-in FE code takes at \
                 most {MAX_FE_DOFS} per substructure: coarsen the divisions or give the \
                 substructure's modal data from a file"
            ),
        );
    }
    if let Some(bytes) = fe_factor_bytes_bound(fe).filter(|_| bound.is_some_and(|d| d <= MAX_FE_DOFS)) {
        let limit = memory_limit_gb();
        if bytes > limit * 1e9 {
            r.add(
                fp,
                format!(
                    "the mesh's sparse factor could take up to {:.1} GB (an upper bound from its DOFs and bandwidth), \
                     over the {limit} GB limit: coarsen the divisions, or raise the limit with the \
                     environment variable RCSA_MEMORY_GB",
                    bytes / 1e9
                ),
            );
        }
    }
    let beams: Vec<&str> = fe.beams.iter().map(|b| b.name.as_str()).collect();
    for (b, bm) in fe.beams.iter().enumerate() {
        let bp = fp.key("beams").index(b);
        if bm.elements == 0 {
            r.add(&bp.key("elements"), "a beam needs at least one element");
        }
        if !(bm.diameter.is_finite() && (MIN_ELEMENT_LENGTH..=MAX_COORDINATE).contains(&bm.diameter)) {
            r.add(
                &bp.key("diameter"),
                format!(
                    "diameter {:e} m must lie in [{MIN_ELEMENT_LENGTH:e}, {MAX_COORDINATE:e}] m",
                    bm.diameter
                ),
            );
        }
        for (key, x) in [("from", bm.from), ("to", bm.to)] {
            if let Some(message) = coordinate_problem(x) {
                r.add(&bp.key(key), message);
            }
        }
        let length = (0..3).map(|a| (bm.to[a] - bm.from[a]).powi(2)).sum::<f64>().sqrt();
        if length == 0.0 {
            r.add(&bp, format!("beam `{}` starts and ends at the same point", bm.name));
        } else if bm.elements > 0 && length / (bm.elements as f64) < MIN_ELEMENT_LENGTH {
            r.add(
                &bp,
                format!(
                    "beam `{}` is {length:e} m long in {} elements: elements must be at least \
                     {MIN_ELEMENT_LENGTH:e} m long",
                    bm.name, bm.elements
                ),
            );
        }
    }
    for (l, link) in fe.links.iter().enumerate() {
        let lp = fp.key("links").index(l);
        if !beams.contains(&link.beam.as_str()) {
            r.add(&lp.key("beam"), unknown("beam", &link.beam, &beams));
        }
        check_region(r, &lp.key("region"), &link.region);
        let stiff = |k: f64| k.is_finite() && k > 0.0;
        if !(stiff(link.stiffness) && stiff(link.rotational_stiffness)) {
            r.add(&lp, "link stiffnesses must be positive and finite");
        }
    }
    for (x, region) in fe.fixed.iter().enumerate() {
        check_region(r, &fp.key("fixed").index(x), region);
    }
}

/// Axis names, motions and ranges.
pub(super) fn axes<'a>(r: &mut Report<'_>, f: &'a MachineFile) -> HashMap<&'a str, usize> {
    let ap = Path::root("axes");
    let axes = index_names(r, &ap, "axis", f.axes.iter().map(|a| a.name.as_str()));
    for (i, a) in f.axes.iter().enumerate() {
        let p = ap.index(i);
        let (dir, range) = match (&a.linear, &a.rotary) {
            (Some(l), None) => (l.direction, l.stroke),
            (None, Some(ro)) => (ro.direction, ro.range_deg),
            _ => {
                r.add(
                    &p,
                    format!("axis `{}` needs exactly one of `linear` or `rotary`", a.name),
                );
                continue;
            }
        };
        if !(dir.iter().all(|v| v.is_finite()) && dir.iter().map(|v| v * v).sum::<f64>() > 0.0) {
            r.add(&p, "axis direction must be a non-zero vector");
        }
        if !(range[0].is_finite() && range[1].is_finite() && range[0] <= range[1]) {
            r.add(&p, format!("axis range {range:?} must be finite with min ≤ max"));
        }
    }

    axes
}

/// The kinematic tree: every substructure placed exactly once, one root, parents exist, no
/// cycles. Returns each substructure's parent and the roots found.
pub(super) fn kinematics(
    r: &mut Report<'_>,
    f: &MachineFile,
    subs: &HashMap<&str, usize>,
    axes: &HashMap<&str, usize>,
) -> (Vec<Option<usize>>, Vec<usize>) {
    let sub_names: Vec<&str> = f.substructures.iter().map(|s| s.name.as_str()).collect();
    let axis_names: Vec<&str> = f.axes.iter().map(|a| a.name.as_str()).collect();
    // Kinematic tree: every substructure placed exactly once, one root, parents exist, no cycles.
    let kp = Path::root("kinematics");
    let n = f.substructures.len();
    let mut parent: Vec<Option<usize>> = vec![None; n];
    let mut placed = vec![false; n];
    let mut roots = Vec::new();
    for (i, pl) in f.kinematics.iter().enumerate() {
        let p = kp.index(i);
        let Some(&s) = subs.get(pl.substructure.as_str()) else {
            r.add(
                &p.key("substructure"),
                unknown("substructure", &pl.substructure, &sub_names),
            );
            continue;
        };
        if std::mem::replace(&mut placed[s], true) {
            r.add(
                &p.key("substructure"),
                format!("substructure `{}` is placed twice", pl.substructure),
            );
        }
        match &pl.parent {
            None => roots.push(s),
            Some(par) => match subs.get(par.as_str()) {
                Some(&q) if q == s => r.add(&p.key("parent"), "a substructure cannot be its own parent"),
                Some(&q) => parent[s] = Some(q),
                None => r.add(&p.key("parent"), unknown("substructure", par, &sub_names)),
            },
        }
        if let Some(ax) = &pl.axis {
            match axes.get(ax.as_str()) {
                Some(_) => {}
                None => r.add(&p.key("axis"), unknown("axis", ax, &axis_names)),
            }
        }
    }
    for (s, &done) in placed.iter().enumerate() {
        if !done && subs.get(f.substructures[s].name.as_str()) == Some(&s) {
            r.add(
                &kp,
                format!(
                    "substructure `{}` is not placed in the kinematic tree",
                    f.substructures[s].name
                ),
            );
        }
    }
    if roots.len() != 1 && !f.kinematics.is_empty() {
        let names: Vec<String> = roots.iter().map(|&s| format!("`{}`", sub_names[s])).collect();
        let found = match names.len() {
            0 => "found none (every substructure has a parent)".to_string(),
            k => format!("found {k}: {}", names.join(", ")),
        };
        r.add(
            &kp,
            format!("the kinematic tree needs exactly one root (no parent), {found}"),
        );
    }
    for s in 0..n {
        let mut seen = HashSet::new();
        let mut cur = s;
        while let Some(p) = parent[cur] {
            if !seen.insert(cur) {
                r.add(
                    &kp,
                    format!("the kinematic tree has a cycle through `{}`", sub_names[s]),
                );
                break;
            }
            cur = p;
        }
    }

    (parent, roots)
}

/// Named points: names, substructures, exactly one source.
pub(super) fn points<'a>(
    r: &mut Report<'_>,
    f: &'a MachineFile,
    subs: &HashMap<&str, usize>,
) -> HashMap<&'a str, usize> {
    let sub_names: Vec<&str> = f.substructures.iter().map(|s| s.name.as_str()).collect();
    // Points.
    let pp = Path::root("points");
    let points = index_names(r, &pp, "point", f.points.iter().map(|p| p.name.as_str()));
    for (i, pt) in f.points.iter().enumerate() {
        let p = pp.index(i);
        if !subs.contains_key(pt.substructure.as_str()) {
            r.add(
                &p.key("substructure"),
                unknown("substructure", &pt.substructure, &sub_names),
            );
        }
        let kinds = [pt.node.is_some(), pt.near.is_some(), pt.patch.is_some()]
            .iter()
            .filter(|&&b| b)
            .count();
        if kinds != 1 {
            r.add(
                &p,
                format!("point `{}` needs exactly one of `node`, `near` or `patch`", pt.name),
            );
        }
        if let Some(near) = &pt.near {
            if !(near.tolerance.is_finite() && near.tolerance >= 0.0) {
                r.add(&p.key("near").key("tolerance"), "tolerance must be non-negative");
            }
        }
        if let Some(patch) = &pt.patch {
            check_region(r, &p.key("patch").key("region"), &patch.region);
            if patch.dofs != 3 && patch.dofs != 6 {
                r.add(
                    &p.key("patch").key("dofs"),
                    format!("a virtual point has 3 or 6 DOFs, not {}", patch.dofs),
                );
            }
        }
    }

    points
}

/// The contacts, the graph's edges: sides, regions, point DOFs, joint laws.
pub(super) fn contacts<'a>(
    r: &mut Report<'_>,
    f: &'a MachineFile,
    subs: &HashMap<&str, usize>,
) -> (HashMap<&'a str, usize>, UnGraph<SubId, ContactId>, Vec<NodeIndex>) {
    let sub_names: Vec<&str> = f.substructures.iter().map(|s| s.name.as_str()).collect();
    let n = f.substructures.len();
    // Contacts: the graph's edges.
    let cp = Path::root("contacts");
    let contacts = index_names(r, &cp, "contact", f.contacts.iter().map(|c| c.name.as_str()));
    let mut graph = UnGraph::<SubId, ContactId>::new_undirected();
    let nodes: Vec<NodeIndex> = SubId::all(n).map(|s| graph.add_node(s)).collect();
    for (i, c) in f.contacts.iter().enumerate() {
        let p = cp.index(i);
        let mut ends = Vec::new();
        for (key, side) in [("carriage", &c.carriage), ("track", &c.track)] {
            match subs.get(side.substructure.as_str()) {
                Some(&s) => ends.push(s),
                None => r.add(
                    &p.key(key).key("substructure"),
                    unknown("substructure", &side.substructure, &sub_names),
                ),
            }
            check_region(r, &p.key(key).key("region"), &side.region);
        }
        check_region(r, &p.key("window"), &c.window);
        if c.dofs != 3 && c.dofs != 6 {
            r.add(
                &p.key("dofs"),
                format!("contact points have 3 or 6 DOFs, not {}", c.dofs),
            );
        }
        let nd = c.joint.directions.len();
        if nd != usize::from(c.dofs) {
            r.add(
                &p.key("joint").key("directions"),
                format!("{nd} joint directions for {}-DOF contact points", c.dofs),
            );
        }
        for (d, law) in c.joint.directions.iter().enumerate() {
            check_law(r, &p.key("joint").key("directions").index(d), law);
        }
        if let Some(frame) = c.joint.frame {
            let dirs = vec![rcsa_core::JointDirection::Rigid; 3];
            if let Err(e) = rcsa_core::Joint::new(&c.name, frame, dirs) {
                r.add(&p.key("joint").key("frame"), e.to_string());
            }
        }
        for (d, law) in c.joint.directions.iter().enumerate() {
            if let DirectionLaw::Flexible { stiffness, .. } = law {
                if stiffness.is_finite() && *stiffness > 0.0 && *stiffness < MIN_HOLDING_STIFFNESS {
                    r.warn(
                        &p.key("joint").key("directions").index(d),
                        format!("stiffness {stiffness:e} is below {MIN_HOLDING_STIFFNESS} N/m (N·m/rad): it holds nothing, as `free` would"),
                    );
                }
            }
        }
        match ends[..] {
            [a, b] if a == b => r.add(
                &p.key("track").key("substructure"),
                format!(
                    "contact `{}` has `{}` on both sides: a contact joins two substructures (a joint within one body has no effect)",
                    c.name, c.track.substructure
                ),
            ),
            [a, b] => {
                graph.add_edge(nodes[a], nodes[b], ContactId::new(i));
            }
            _ => {}
        }
    }
    if f.contacts.is_empty() {
        r.add(
            &cp,
            "no contacts: rcsa couples substructures through contacts, so a machine needs at least one (two substructures and a joint)",
        );
    }

    (contacts, graph, nodes)
}

/// Every substructure reaches the root through contacts; then the floating-body warnings.
pub(super) fn connectivity(
    r: &mut Report<'_>,
    f: &MachineFile,
    graph: &UnGraph<SubId, ContactId>,
    nodes: &[NodeIndex],
    (parent, root): (&[Option<usize>], usize),
) {
    let (sp, n) = (Path::root("substructures"), f.substructures.len());
    let sub_names: Vec<&str> = f.substructures.iter().map(|s| s.name.as_str()).collect();
    // Connectivity: every substructure reaches the root through contacts.
    if n > 0 && r.problems.is_empty() {
        let mut reached = vec![false; n];
        let mut bfs = Bfs::new(graph, nodes[root]);
        while let Some(nx) = bfs.next(graph) {
            reached[graph[nx].index()] = true;
        }
        for s in (0..n).filter(|&s| !reached[s]) {
            r.add(
                &sp.index(s),
                format!(
                    "substructure `{}` is not connected to the base `{}` by any contact",
                    sub_names[s], sub_names[root]
                ),
            );
        }
    }

    if r.problems.is_empty() {
        floating_bodies(r, f, root, parent);
    }
}

/// Outputs: names, points, directions.
pub(super) fn outputs(r: &mut Report<'_>, f: &MachineFile, points: &HashMap<&str, usize>) {
    let point_names: Vec<&str> = f.points.iter().map(|p| p.name.as_str()).collect();
    // Outputs.
    let op = Path::root("outputs");
    if f.outputs.is_empty() {
        r.add(
            &op,
            "no outputs: give at least one (a named point and its directions) for the run to compute",
        );
    }
    index_names(r, &op, "output", f.outputs.iter().map(|o| o.name.as_str()));
    for (i, o) in f.outputs.iter().enumerate() {
        let p = op.index(i);
        for (key, name) in [
            ("point", Some(&o.point)),
            ("excitation", o.excitation.as_ref()),
            ("relative_to", o.relative_to.as_ref()),
        ] {
            if let Some(name) = name {
                if !points.contains_key(name.as_str()) {
                    r.add(&p.key(key), unknown("point", name, &point_names));
                }
            }
        }
        if o.directions.is_empty() {
            r.add(&p.key("directions"), "an output needs at least one direction");
        }
        if o.relative_to.as_ref() == Some(&o.point) {
            r.add(
                &p.key("relative_to"),
                format!(
                    "output `{}` is relative to its own point `{}`: the relative motion is zero",
                    o.name, o.point
                ),
            );
        }
        let mut seen_dirs = HashSet::new();
        for (d, dir) in o.directions.iter().enumerate() {
            if let Some(parsed) = rcsa_core::Direction::parse(dir) {
                if parsed.is_rotation() {
                    r.add(
                        &p.key("directions").index(d),
                        format!("`{dir}` is a rotation: named points carry translations only; use x, y or z"),
                    );
                }
                if !seen_dirs.insert(parsed) {
                    r.add(
                        &p.key("directions").index(d),
                        format!("direction `{dir}` is given twice in output `{}`", o.name),
                    );
                }
            }
        }
        for (d, dir) in o.directions.iter().enumerate() {
            if rcsa_core::Direction::parse(dir).is_none() {
                r.add(
                    &p.key("directions").index(d),
                    format!("unknown direction `{dir}`; use x, y or z"),
                );
            }
        }
    }
}

/// Positions: exactly one kind, every axis given, values inside the strokes.
pub(super) fn positions(r: &mut Report<'_>, f: &MachineFile, axes: &HashMap<&str, usize>) {
    let axis_names: Vec<&str> = f.axes.iter().map(|a| a.name.as_str()).collect();
    // Positions.
    let pos = Path::root("positions");
    let kinds = [
        f.positions.grid.is_some(),
        f.positions.list.is_some(),
        f.positions.csv.is_some(),
    ]
    .iter()
    .filter(|&&b| b)
    .count();
    if kinds != 1 {
        r.add(&pos, "give exactly one of `grid`, `list` or `csv`");
    }
    let range_of = |a: usize| {
        let ax = &f.axes[a];
        ax.linear
            .as_ref()
            .map(|l| l.stroke)
            .or(ax.rotary.as_ref().map(|ro| ro.range_deg))
    };
    let check_value = |r: &mut Report<'_>, path: &Path, axis: &str, v: f64| match axes.get(axis) {
        None => r.add(path, unknown("axis", axis, &axis_names)),
        Some(&a) => {
            if let Some([lo, hi]) = range_of(a) {
                if !(v.is_finite() && v >= lo - 1e-12 && v <= hi + 1e-12) {
                    r.add(
                        path,
                        format!("value {v} of axis `{axis}` lies outside its range [{lo}, {hi}]"),
                    );
                }
            }
        }
    };
    // Every axis needs a value at every pose: a missing one would fail each pose of the sweep.
    let missing = |given: &dyn Fn(&str) -> bool| -> Option<String> {
        let names: Vec<String> = axis_names
            .iter()
            .filter(|a| !given(a))
            .map(|a| format!("`{a}`"))
            .collect();
        (!names.is_empty()).then(|| format!("no value for axis {}", names.join(", ")))
    };
    if let Some(grid) = &f.positions.grid {
        if let Some(msg) = missing(&|a| grid.contains_key(a)) {
            r.add(&pos.key("grid"), msg);
        }
        for (axis, range) in grid {
            if range.count == 0 {
                r.add(&pos.key("grid"), format!("axis `{axis}`: count must be at least 1"));
            }
            check_value(r, &pos.key("grid"), axis, range.from);
            check_value(r, &pos.key("grid"), axis, range.to);
        }
    }
    if let Some(list) = &f.positions.list {
        for (i, pose) in list.iter().enumerate() {
            if let Some(msg) = missing(&|a| pose.contains_key(a)) {
                r.add(&pos.key("list").index(i), msg);
            }
            for (axis, &v) in pose {
                check_value(r, &pos.key("list").index(i), axis, v);
            }
        }
    }
}

/// The stage override: every contact exactly once.
pub(super) fn stages(r: &mut Report<'_>, f: &MachineFile, contacts: &HashMap<&str, usize>) {
    let contact_names: Vec<&str> = f.contacts.iter().map(|c| c.name.as_str()).collect();
    // Stage override: every contact exactly once.
    if let Some(stages) = &f.stages {
        let stp = Path::root("stages");
        let mut count: BTreeMap<&str, usize> = BTreeMap::new();
        for (i, st) in stages.iter().enumerate() {
            if st.contacts.is_empty() {
                r.add(&stp.index(i), "a stage must couple at least one contact");
            }
            for (j, c) in st.contacts.iter().enumerate() {
                if contacts.contains_key(c.as_str()) {
                    *count.entry(c.as_str()).or_default() += 1;
                } else {
                    r.add(
                        &stp.index(i).key("contacts").index(j),
                        unknown("contact", c, &contact_names),
                    );
                }
            }
        }
        for name in &contact_names {
            match count.get(name).copied().unwrap_or(0) {
                1 => {}
                0 => r.add(&stp, format!("contact `{name}` is not coupled by any stage")),
                k => r.add(
                    &stp,
                    format!("contact `{name}` is coupled by {k} stages; each contact exactly once"),
                ),
            }
        }
    }
}
