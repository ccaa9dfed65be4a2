//! The floating-body warning: rigid motions no contact holds.

use super::*;

/// Warns about each substructure that the contacts leave free in some rigid motion.
///
/// Each joint direction that holds (rigid, or stiffer than [`MIN_HOLDING_STIFFNESS`]) constrains
/// the relative rigid motion of its two bodies by one row: with q = (u, θ) a body's rigid motion
/// about the machine origin, nᵀu + (x × n)ᵀθ for a translation along n at the contact point x,
/// nᵀθ for a rotation; the row acts on q_carriage − q_track, and the base does not move. The
/// null space of all rows is the assembly's free rigid motion. A body with `fixed` FE supports is
/// held in all six. Each body's free motions are named about its own contact centre c (the mean
/// of its contacts' region centres): u + θ × c and θ, so that a body held at one point floats in
/// rx, ry, rz about that point, not in translations. Geometry is taken at every axis value 0,
/// where all frames are parallel (placements are translations): x is the carriage region's
/// centre.
pub(super) fn floating_bodies(r: &mut Report<'_>, f: &MachineFile, root: usize, parent: &[Option<usize>]) {
    let n = f.substructures.len();
    let index: HashMap<&str, usize> = f
        .substructures
        .iter()
        .enumerate()
        .map(|(i, s)| (s.name.as_str(), i))
        .collect();
    let offset: HashMap<&str, [f64; 3]> = f
        .kinematics
        .iter()
        .map(|k| (k.substructure.as_str(), k.offset))
        .collect();
    let origin = |s: usize| {
        let mut o = [0.0f64; 3];
        let mut cur = Some(s);
        for _ in 0..n {
            let Some(c) = cur else { break };
            let d = offset
                .get(f.substructures[c].name.as_str())
                .copied()
                .unwrap_or([0.0; 3]);
            for a in 0..3 {
                o[a] += d[a];
            }
            cur = parent[c];
        }
        o
    };
    // Unknowns: six per body but the base, in body order.
    let column = |s: usize| (s != root).then(|| 6 * (s - usize::from(s > root)));
    let unknowns = 6 * (n - 1);
    let mut rows: Vec<(Option<usize>, Option<usize>, [f64; 6])> = Vec::new();
    let mut size = 1e-3f64;
    // Each body's contact centre: the sum of its contacts' region centres, and their number.
    let mut centre = vec![([0.0f64; 3], 0usize); n];
    for (b, s) in f.substructures.iter().enumerate() {
        if s.fe.as_ref().is_some_and(|fe| !fe.fixed.is_empty()) {
            if let Some(c) = column(b) {
                for k in 0..6 {
                    let mut row = [0.0; 6];
                    row[k] = 1.0;
                    rows.push((Some(c), None, row));
                }
            }
        }
    }
    for c in &f.contacts {
        let (Some(&cb), Some(&tb)) = (
            index.get(c.carriage.substructure.as_str()),
            index.get(c.track.substructure.as_str()),
        ) else {
            continue;
        };
        let region = &c.carriage.region;
        let o = origin(cb);
        let x: [f64; 3] = std::array::from_fn(|a| 0.5 * (region.min[a] + region.max[a]) + o[a]);
        size = x.iter().fold(size, |m, v| m.max(v.abs()));
        let (track, to) = (&c.track.region, origin(tb));
        let xt: [f64; 3] = std::array::from_fn(|a| 0.5 * (track.min[a] + track.max[a]) + to[a]);
        for (b, p) in [(cb, x), (tb, xt)] {
            for a in 0..3 {
                centre[b].0[a] += p[a];
            }
            centre[b].1 += 1;
        }
        let frame = c
            .joint
            .frame
            .unwrap_or([[1.0, 0.0, 0.0], [0.0, 1.0, 0.0], [0.0, 0.0, 1.0]]);
        for (d, law) in c.joint.directions.iter().enumerate().take(6) {
            let holds = match law {
                DirectionLaw::Keyword(k) => k == "rigid",
                DirectionLaw::Flexible { stiffness, .. } => *stiffness >= MIN_HOLDING_STIFFNESS,
            };
            if !holds {
                continue;
            }
            let row = if d < 3 {
                let v = frame[d];
                let m = [
                    x[1] * v[2] - x[2] * v[1],
                    x[2] * v[0] - x[0] * v[2],
                    x[0] * v[1] - x[1] * v[0],
                ];
                [v[0], v[1], v[2], m[0], m[1], m[2]]
            } else {
                let v = frame[d - 3];
                [0.0, 0.0, 0.0, v[0], v[1], v[2]]
            };
            rows.push((column(cb), column(tb), row));
        }
    }
    if unknowns == 0 {
        return;
    }
    // Rotations in units of the machine's size (θ·size) so that both halves of a row weigh alike.
    let a = faer::Mat::<f64>::from_fn(rows.len().max(1), unknowns, |i, j| {
        let Some(&(cc, tc, row)) = rows.get(i) else { return 0.0 };
        let entry = |c: Option<usize>| {
            c.filter(|&c| (c..c + 6).contains(&j))
                .map_or(0.0, |c| row[j - c] / if j - c >= 3 { size } else { 1.0 })
        };
        entry(cc) - entry(tc)
    });
    let Ok(svd) = a.svd() else { return };
    let sv = svd.S().column_vector();
    let smax = (0..sv.nrows()).map(|i| sv[i]).fold(0.0f64, f64::max);
    let v = svd.V();
    let null: Vec<usize> = (0..unknowns)
        .filter(|&k| k >= sv.nrows() || !(sv[k] > 1e-9 * smax))
        .collect();
    if null.is_empty() {
        return;
    }
    pub(super) const MOTIONS: [&str; 6] = ["ux", "uy", "uz", "rx", "ry", "rz"];
    for b in 0..n {
        let Some(c) = column(b) else { continue };
        let (sum, count) = centre[b];
        let p: [f64; 3] = std::array::from_fn(|a| sum[a] / count.max(1) as f64);
        // Null vector k's motion of body b about p: translations u + θ × p, rotations θ.
        let about_p = |k: usize| -> [f64; 6] {
            let (u, t) = (
                [v[(c, k)], v[(c + 1, k)], v[(c + 2, k)]],
                [v[(c + 3, k)] / size, v[(c + 4, k)] / size, v[(c + 5, k)] / size],
            );
            [
                u[0] + t[1] * p[2] - t[2] * p[1],
                u[1] + t[2] * p[0] - t[0] * p[2],
                u[2] + t[0] * p[1] - t[1] * p[0],
                v[(c + 3, k)],
                v[(c + 4, k)],
                v[(c + 5, k)],
            ]
        };
        let motions: Vec<[f64; 6]> = null.iter().map(|&k| about_p(k)).collect();
        let free: Vec<&str> = (0..6)
            .filter(|&j| motions.iter().map(|m| m[j].powi(2)).sum::<f64>().sqrt() > 1e-6)
            .map(|j| MOTIONS[j])
            .collect();
        if free.is_empty() {
            continue;
        }
        r.warn(
            &Path::root("substructures").index(b),
            format!(
                "substructure `{}` floats in {}: no contact holds these rigid motions (about its contacts' centre ({}), at axis values 0), so the lowest lines' receptance is a free mass line, not the structure's; make the joint directions that hold it rigid or flexible, or add a contact (a feed drive)",
                f.substructures[b].name,
                free.join(", "),
                p.iter().map(|x| format!("{:.4}", x).trim_end_matches('0').trim_end_matches('.').to_string()).collect::<Vec<_>>().join(", ")
            ),
        );
    }
}
