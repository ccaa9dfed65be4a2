//! Checks of single values: ratios, regions, joint laws.

use super::*;

pub(super) fn check_ratio(r: &mut Report<'_>, path: &Path, what: &str, v: f64) {
    if !(v.is_finite() && (0.0..1.0).contains(&v)) {
        r.add(path, format!("{what} {v} must lie in [0, 1)"));
    }
}

pub(super) fn check_region(r: &mut Report<'_>, path: &Path, region: &RegionSpec) {
    for a in 0..3 {
        if !(region.min[a].is_finite() && region.max[a].is_finite()) || region.min[a] > region.max[a] {
            r.add(
                path,
                format!(
                    "region min {:?} must not exceed max {:?} (axis {a})",
                    region.min, region.max
                ),
            );
            return;
        }
    }
}

pub(super) fn check_law(r: &mut Report<'_>, path: &Path, law: &DirectionLaw) {
    match law {
        DirectionLaw::Keyword(k) if k == "free" || k == "rigid" => {}
        DirectionLaw::Keyword(k) => r.add(
            path,
            format!("unknown joint direction `{k}`; use `free`, `rigid` or {{stiffness: …}}"),
        ),
        DirectionLaw::Flexible {
            stiffness,
            damping,
            damping_ratio,
            reference_mass,
        } => {
            if !(stiffness.is_finite() && *stiffness > 0.0) {
                r.add(
                    path,
                    format!("stiffness {stiffness} must be positive (use `free` for none)"),
                );
            }
            if damping.is_some() && damping_ratio.is_some() {
                r.add(path, "give `damping` or `damping_ratio`, not both");
            }
            if let Some(c) = damping {
                if !(c.is_finite() && *c >= 0.0) {
                    r.add(path, format!("damping {c} must be non-negative"));
                }
            }
            if let Some(z) = damping_ratio {
                check_ratio(r, path, "joint damping ratio", *z);
            }
            if let Some(m) = reference_mass {
                if !(m.is_finite() && *m > 0.0) {
                    r.add(path, format!("reference mass {m} must be positive"));
                }
            }
        }
    }
}
