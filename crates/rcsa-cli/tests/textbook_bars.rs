//! The issue-32 rows about textbook bars, through the CLI: refined meshes and stiff links are not
//! mistaken for rigid-body modes, and stiff joints cost `verify`'s check (a) no digits.

mod common;

use common::{rcsa, root, scratch, text};

fn machine(name: &str) -> String {
    root().join("tests/machines").join(name).display().to_string()
}

/// A 1 m bar of 200 beam elements (top mode near 10 MHz) linked at 2e9 N·m/rad: valid, and its
/// first bending mode is where a cantilever on a flexible hub puts it. A clamped–free
/// Euler–Bernoulli bar of this section has 1.875² / (2π L²) √(EI / ρA) = 36 Hz on a rigid hub;
/// the hub's link and bolts lower it, and nothing can raise it.
#[test]
fn a_bar_of_200_beam_elements_is_a_structure_not_a_mechanism() {
    let tmp = scratch("beam200");
    let file = machine("beam_bar_on_hub.yaml");
    let o = rcsa(&["validate", &file], tmp.path());
    let t = text(&o);
    assert_eq!(o.status.code(), Some(0), "{t}");
    assert!(!t.contains("rigid-body modes") && t.contains("valid."), "{t}");
    let o = rcsa(&["run", &file, "--out", "out"], tmp.path());
    let t = text(&o);
    assert_eq!(o.status.code(), Some(0), "{t}");
    let row = t
        .lines()
        .find(|l| l.starts_with("| (no axes) |"))
        .expect("the pose's row");
    let first: f64 = row
        .split('|')
        .nth(2)
        .unwrap()
        .trim()
        .split(' ')
        .next()
        .unwrap()
        .parse()
        .unwrap();
    assert!((15.0..36.0).contains(&first), "first mode {first} Hz: {row}");
}

/// The `rcsa init` starter with its arm refined to 60 elements, and with its arm's link at
/// 2e9 N·m/rad: both valid.
#[test]
fn the_starter_takes_a_refined_arm_and_a_stiff_link() {
    let tmp = scratch("starter");
    let dir = tmp.path();
    let o = rcsa(&["init", "."], dir);
    assert_eq!(o.status.code(), Some(0), "{}", text(&o));
    let starter = std::fs::read_to_string(dir.join("machine.yaml")).unwrap();
    let arm = "elements: 3, diameter: 0.05";
    let link = "rotational_stiffness: 5.0e8";
    assert!(
        starter.contains(arm) && starter.contains(link),
        "the starter changed: update this test"
    );
    for (name, text_of) in [
        ("refined.yaml", starter.replace(arm, "elements: 60, diameter: 0.05")),
        ("stiff_link.yaml", starter.replace(link, "rotational_stiffness: 2.0e9")),
    ] {
        std::fs::write(dir.join(name), text_of).unwrap();
        let o = rcsa(&["validate", name], dir);
        let t = text(&o);
        assert_eq!(o.status.code(), Some(0), "{name}: {t}");
        assert!(!t.contains("rigid-body modes"), "{name}: {t}");
    }
}

/// A clamped bar cut in two and joined by 1e12 or 1e14 N/m: `verify` passes, check (a) to
/// round-off (the modal assembly is solved in mixed form; the penalty form failed at 1.4e-8
/// and 1.6e-6 here).
#[test]
fn stiff_joints_verify() {
    let tmp = scratch("stiff");
    let dir = tmp.path();
    let bar = std::fs::read_to_string(machine("clamped_bar_halves.yaml")).unwrap();
    for k in ["1.0e12", "1.0e14"] {
        let name = format!("bar_{k}.yaml");
        std::fs::write(dir.join(&name), bar.replace("1.0e14", k)).unwrap();
        let o = rcsa(&["verify", &name, "--json"], dir);
        let t = String::from_utf8_lossy(&o.stdout).to_string();
        assert_eq!(o.status.code(), Some(0), "{name}: {}", text(&o));
        let v: serde_json::Value = serde_json::from_str(&t).unwrap();
        let rows = v["round_off"]["poses"].as_array().expect("check (a) poses");
        assert_eq!(rows.len(), 1, "a machine without axes has one pose: {t}");
        // Both sides are backward stable; FBS's interface solve bounds the difference by about
        // ε / rcond (2.6e-11 at this interface's 8e-6): ten times that is the test's limit.
        let worst = rows[0]["worst"].as_f64().unwrap();
        let rcond = rows[0]["worst_interface"]["rcond"].as_f64().unwrap();
        let bound = 10.0 * f64::EPSILON / rcond;
        assert!(worst <= bound, "{name}: check (a) {worst:e} above {bound:e}");
    }
}
