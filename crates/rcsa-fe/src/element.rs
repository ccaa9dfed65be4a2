//! Element matrices: 3-D beams (Timoshenko or Euler–Bernoulli, consistent mass), hex8 solids
//! (2×2×2 Gauss, consistent mass), springs and lumped masses. Each kernel returns dense element
//! matrices in the global frame; assembly lives in `model`.

use faer::Mat;

use crate::material::{Material, Section};

/// Local beam frame: rows e1 (axis), e2, e3 with e2 ⟂ e1 in the plane of `orientation`.
/// Returns `None` when the beam has zero length or the orientation is parallel to the axis.
pub fn beam_frame(x1: [f64; 3], x2: [f64; 3], orientation: [f64; 3]) -> Option<([[f64; 3]; 3], f64)> {
    let d = [x2[0] - x1[0], x2[1] - x1[1], x2[2] - x1[2]];
    let len = norm(d);
    if !(len > 0.0) {
        return None;
    }
    let e1 = scale(d, 1.0 / len);
    let e3 = cross(e1, orientation);
    let n3 = norm(e3);
    if n3 < 1e-9 * norm(orientation) || n3 == 0.0 {
        return None;
    }
    let e3 = scale(e3, 1.0 / n3);
    let e2 = cross(e3, e1);
    Some(([e1, e2, e3], len))
}

/// Stiffness and consistent mass of a 2-node 3-D beam (12 × 12, DOFs ux..rz per node), global frame.
///
/// Shear deformation enters the stiffness through Φ = 12EI/(κGAL²) (exact static response of
/// a Timoshenko beam under end loads); the mass is the Euler–Bernoulli consistent mass with
/// torsional inertia ρ(I_y + I_z).
pub fn beam(material: &Material, section: &Section, frame: [[f64; 3]; 3], len: f64) -> (Mat<f64>, Mat<f64>) {
    let (e, g, rho) = (material.youngs_modulus, material.shear_modulus(), material.density);
    let l = len;
    let mut k = Mat::<f64>::zeros(12, 12);
    let mut m = Mat::<f64>::zeros(12, 12);
    let put = |mat: &mut Mat<f64>, idx: &[usize], vals: &[[f64; 4]], n: usize, factor: f64| {
        for a in 0..n {
            for b in 0..n {
                mat[(idx[a], idx[b])] += factor * vals[a][b];
            }
        }
    };
    let two = [[1.0, -1.0, 0.0, 0.0], [-1.0, 1.0, 0.0, 0.0], [0.0; 4], [0.0; 4]];
    put(&mut k, &[0, 6], &two, 2, e * section.area / l);
    put(&mut k, &[3, 9], &two, 2, g * section.torsion / l);
    let phi = |i: f64| {
        section
            .shear_factor
            .map_or(0.0, |kap| 12.0 * e * i / (kap * g * section.area * l * l))
    };
    // Bending in x–y: (v1, θz1, v2, θz2).
    let py = phi(section.iz);
    let bxy = [
        [12.0, 6.0 * l, -12.0, 6.0 * l],
        [6.0 * l, (4.0 + py) * l * l, -6.0 * l, (2.0 - py) * l * l],
        [-12.0, -6.0 * l, 12.0, -6.0 * l],
        [6.0 * l, (2.0 - py) * l * l, -6.0 * l, (4.0 + py) * l * l],
    ];
    put(
        &mut k,
        &[1, 5, 7, 11],
        &bxy,
        4,
        e * section.iz / ((1.0 + py) * l.powi(3)),
    );
    // Bending in x–z: (w1, θy1, w2, θy2); θy = −w', so couplings change sign.
    let pz = phi(section.iy);
    let bxz = [
        [12.0, -6.0 * l, -12.0, -6.0 * l],
        [-6.0 * l, (4.0 + pz) * l * l, 6.0 * l, (2.0 - pz) * l * l],
        [-12.0, 6.0 * l, 12.0, 6.0 * l],
        [-6.0 * l, (2.0 - pz) * l * l, 6.0 * l, (4.0 + pz) * l * l],
    ];
    put(
        &mut k,
        &[2, 4, 8, 10],
        &bxz,
        4,
        e * section.iy / ((1.0 + pz) * l.powi(3)),
    );
    let ra = rho * section.area * l;
    let mtwo = [[2.0, 1.0, 0.0, 0.0], [1.0, 2.0, 0.0, 0.0], [0.0; 4], [0.0; 4]];
    put(&mut m, &[0, 6], &mtwo, 2, ra / 6.0);
    put(&mut m, &[3, 9], &mtwo, 2, rho * (section.iy + section.iz) * l / 6.0);
    let mxy = [
        [156.0, 22.0 * l, 54.0, -13.0 * l],
        [22.0 * l, 4.0 * l * l, 13.0 * l, -3.0 * l * l],
        [54.0, 13.0 * l, 156.0, -22.0 * l],
        [-13.0 * l, -3.0 * l * l, -22.0 * l, 4.0 * l * l],
    ];
    put(&mut m, &[1, 5, 7, 11], &mxy, 4, ra / 420.0);
    let mxz = [
        [156.0, -22.0 * l, 54.0, 13.0 * l],
        [-22.0 * l, 4.0 * l * l, -13.0 * l, -3.0 * l * l],
        [54.0, -13.0 * l, 156.0, 22.0 * l],
        [13.0 * l, -3.0 * l * l, 22.0 * l, 4.0 * l * l],
    ];
    put(&mut m, &[2, 4, 8, 10], &mxz, 4, ra / 420.0);
    let t = Mat::<f64>::from_fn(12, 12, |i, j| if i / 3 == j / 3 { frame[i % 3][j % 3] } else { 0.0 });
    let kg = t.transpose() * &k * &t;
    let mg = t.transpose() * &m * &t;
    (kg, mg)
}

/// Natural coordinates of the 8 hex corners, in the element's node order.
pub const HEX_CORNERS: [[f64; 3]; 8] = [
    [-1.0, -1.0, -1.0],
    [1.0, -1.0, -1.0],
    [1.0, 1.0, -1.0],
    [-1.0, 1.0, -1.0],
    [-1.0, -1.0, 1.0],
    [1.0, -1.0, 1.0],
    [1.0, 1.0, 1.0],
    [-1.0, 1.0, 1.0],
];

/// Stiffness and consistent mass of a trilinear hex8 (24 × 24, DOFs ux uy uz per node).
/// Returns `None` if the Jacobian is not positive at a Gauss point (inverted or degenerate).
pub fn hex8(material: &Material, x: &[[f64; 3]; 8]) -> Option<(Mat<f64>, Mat<f64>)> {
    let (e, nu, rho) = (material.youngs_modulus, material.poisson_ratio, material.density);
    let lam = e * nu / ((1.0 + nu) * (1.0 - 2.0 * nu));
    let mu = e / (2.0 * (1.0 + nu));
    let mut d = [[0.0; 6]; 6];
    for i in 0..3 {
        for j in 0..3 {
            d[i][j] = lam;
        }
        d[i][i] = lam + 2.0 * mu;
        d[i + 3][i + 3] = mu;
    }
    let gp = 1.0 / 3f64.sqrt();
    let mut k = Mat::<f64>::zeros(24, 24);
    let mut m = Mat::<f64>::zeros(24, 24);
    for gz in [-gp, gp] {
        for gy in [-gp, gp] {
            for gx in [-gp, gp] {
                let xi = [gx, gy, gz];
                let mut n = [0.0; 8];
                let mut dn = [[0.0; 3]; 8];
                for a in 0..8 {
                    let c = HEX_CORNERS[a];
                    let f = [1.0 + c[0] * xi[0], 1.0 + c[1] * xi[1], 1.0 + c[2] * xi[2]];
                    n[a] = f[0] * f[1] * f[2] / 8.0;
                    dn[a] = [
                        c[0] * f[1] * f[2] / 8.0,
                        f[0] * c[1] * f[2] / 8.0,
                        f[0] * f[1] * c[2] / 8.0,
                    ];
                }
                let mut jac = [[0.0; 3]; 3];
                for a in 0..8 {
                    for i in 0..3 {
                        for j in 0..3 {
                            jac[i][j] += dn[a][i] * x[a][j];
                        }
                    }
                }
                let (inv, det) = inverse3(jac)?;
                if det <= 0.0 {
                    return None;
                }
                let dxn: Vec<[f64; 3]> = (0..8)
                    .map(|a| {
                        let mut g = [0.0; 3];
                        for i in 0..3 {
                            for j in 0..3 {
                                g[i] += inv[i][j] * dn[a][j];
                            }
                        }
                        g
                    })
                    .collect();
                let mut b = [[0.0; 24]; 6];
                for a in 0..8 {
                    let [gx_, gy_, gz_] = dxn[a];
                    let c = 3 * a;
                    b[0][c] = gx_;
                    b[1][c + 1] = gy_;
                    b[2][c + 2] = gz_;
                    b[3][c] = gy_;
                    b[3][c + 1] = gx_;
                    b[4][c + 1] = gz_;
                    b[4][c + 2] = gy_;
                    b[5][c] = gz_;
                    b[5][c + 2] = gx_;
                }
                let mut db = [[0.0; 24]; 6];
                for i in 0..6 {
                    for j in 0..24 {
                        db[i][j] = (0..6).map(|q| d[i][q] * b[q][j]).sum();
                    }
                }
                for i in 0..24 {
                    for j in 0..24 {
                        let v: f64 = (0..6).map(|q| b[q][i] * db[q][j]).sum();
                        k[(i, j)] += v * det;
                    }
                }
                for a in 0..8 {
                    for bb in 0..8 {
                        let v = rho * n[a] * n[bb] * det;
                        for c in 0..3 {
                            m[(3 * a + c, 3 * bb + c)] += v;
                        }
                    }
                }
            }
        }
    }
    Some((k, m))
}

fn inverse3(a: [[f64; 3]; 3]) -> Option<([[f64; 3]; 3], f64)> {
    let det = a[0][0] * (a[1][1] * a[2][2] - a[1][2] * a[2][1]) - a[0][1] * (a[1][0] * a[2][2] - a[1][2] * a[2][0])
        + a[0][2] * (a[1][0] * a[2][1] - a[1][1] * a[2][0]);
    if !det.is_finite() || det == 0.0 {
        return None;
    }
    let mut inv = [[0.0; 3]; 3];
    for i in 0..3 {
        for j in 0..3 {
            let (r0, r1) = ((j + 1) % 3, (j + 2) % 3);
            let (c0, c1) = ((i + 1) % 3, (i + 2) % 3);
            inv[i][j] = (a[r0][c0] * a[r1][c1] - a[r0][c1] * a[r1][c0]) / det;
        }
    }
    Some((inv, det))
}

pub(crate) fn norm(a: [f64; 3]) -> f64 {
    (a[0] * a[0] + a[1] * a[1] + a[2] * a[2]).sqrt()
}

fn scale(a: [f64; 3], s: f64) -> [f64; 3] {
    [a[0] * s, a[1] * s, a[2] * s]
}

fn cross(a: [f64; 3], b: [f64; 3]) -> [f64; 3] {
    [
        a[1] * b[2] - a[2] * b[1],
        a[2] * b[0] - a[0] * b[2],
        a[0] * b[1] - a[1] * b[0],
    ]
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn hex_unit_cube_mass_and_rigid_modes() {
        let mat = Material::steel();
        let x: [[f64; 3]; 8] = HEX_CORNERS.map(|c| [0.5 * (c[0] + 1.0), 0.5 * (c[1] + 1.0), 0.5 * (c[2] + 1.0)]);
        let (k, m) = hex8(&mat, &x).unwrap();
        // Total mass in x: sum of the x-x block.
        let total: f64 = (0..8)
            .flat_map(|a| (0..8).map(move |b| (a, b)))
            .map(|(a, b)| m[(3 * a, 3 * b)])
            .sum();
        assert!((total - mat.density).abs() < 1e-9 * mat.density);
        // A rigid rotation about z produces no force.
        let u: Vec<f64> = (0..24)
            .map(|i| {
                let p = x[i / 3];
                match i % 3 {
                    0 => -p[1],
                    1 => p[0],
                    _ => 0.0,
                }
            })
            .collect();
        for i in 0..24 {
            let f: f64 = (0..24).map(|j| k[(i, j)] * u[j]).sum();
            assert!(f.abs() < 1e-6 * mat.youngs_modulus * 1e-9, "{f}");
        }
    }

    #[test]
    fn inverted_hex_is_rejected() {
        let mut x: [[f64; 3]; 8] = HEX_CORNERS;
        x.swap(0, 1);
        x.swap(2, 3);
        x.swap(4, 5);
        x.swap(6, 7);
        assert!(hex8(&Material::steel(), &x).is_none());
    }
}
