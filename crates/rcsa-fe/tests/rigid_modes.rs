//! Rigid-body modes are told from flexible ones by round-off, not by a ratio a refined mesh
//! passes: a clamped 1 m steel bar of 200 beam elements (first mode 36 Hz, top 9.8 MHz, a ratio
//! of 3.7e-6) keeps its first mode, at the Euler–Bernoulli frequency; the same bar free has six
//! rigid-body modes at exactly 0 and its first flexible one at the free–free frequency.

use rcsa_core::{Direction, ModalModel};
use rcsa_fe::*;

const D: f64 = 0.05;

fn bar(clamped: bool) -> ModalModel {
    let mut fe = FeModel::new("bar");
    let line = BeamLine::new([0.0; 3], [1.0, 0.0, 0.0], 200, 1);
    fe.add_beam_line(&line, Material::steel(), Section::circle(D), [0.0, 0.0, 1.0])
        .unwrap();
    if clamped {
        fe.fix(&[1], &Direction::ALL).unwrap();
    }
    modal_analysis(&fe, &ModalOptions::default()).unwrap()
}

/// √(EI / (ρA L⁴)) of the bar (L = 1 m).
fn beam_scale() -> f64 {
    let steel = Material::steel();
    let (area, inertia) = (
        std::f64::consts::PI * D * D / 4.0,
        std::f64::consts::PI * D.powi(4) / 64.0,
    );
    (steel.youngs_modulus * inertia / (steel.density * area)).sqrt()
}

#[test]
fn a_refined_clamped_bar_keeps_its_first_mode() {
    let m = bar(true);
    let hz: Vec<f64> = m.omega().iter().map(|w| w / (2.0 * std::f64::consts::PI)).collect();
    let top = hz.iter().cloned().fold(0.0, f64::max);
    assert!(hz[0] > 0.0 && hz[0] / top < 1e-5, "first {} Hz, top {top} Hz", hz[0]);
    // Clamped–free: (β₁L)² = 3.5160. Timoshenko shear and the consistent mass lower it by well
    // under 1 % at L/d = 20 with 200 elements.
    let euler_bernoulli = 3.5160 * beam_scale() / (2.0 * std::f64::consts::PI);
    assert!(
        (hz[0] / euler_bernoulli - 1.0).abs() < 0.01,
        "{} vs {euler_bernoulli} Hz",
        hz[0]
    );
    assert!(
        (hz[1] / hz[0] - 1.0).abs() < 1e-6,
        "the round bar bends alike in y and z"
    );
}

#[test]
fn the_free_bar_has_six_rigid_body_modes_at_zero() {
    let m = bar(false);
    let w = m.omega();
    assert!(w[..6].iter().all(|&w| w == 0.0), "{:?}", &w[..8]);
    // Free–free: (β₁L)² = 22.373; the first flexible mode is the torsion-free bending pair.
    let free_free = 22.373 * beam_scale() / (2.0 * std::f64::consts::PI);
    let first = w[6] / (2.0 * std::f64::consts::PI);
    assert!((first / free_free - 1.0).abs() < 0.01, "{first} vs {free_free} Hz");
}
