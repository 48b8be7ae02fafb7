//! 3 x 3 matrices for rotations (row-major `m[row][col]`): products, the rotation about
//! an axis (Rodrigues), and 3 x 3 linear solves. Used by the rig (bone frames), by the
//! surface fit of match ends (`hkt::surface_fit`) and by the sensor fit of denoising
//! (`mesh::smooth`).
//!
//! ```
//! use hkt_track::mesh::mat3::{apply, axis_angle, mul, transpose, IDENTITY};
//! let r = axis_angle([0.0, 0.0, 1.0], std::f64::consts::FRAC_PI_2);
//! let x = apply(&r, [1.0, 0.0, 0.0]);
//! assert!((x[1] - 1.0).abs() < 1e-15 && x[0].abs() < 1e-15);
//! let id = mul(&transpose(&r), &r);
//! assert!((0..3).all(|i| (0..3).all(|j| (id[i][j] - IDENTITY[i][j]).abs() < 1e-15)));
//! ```

use super::{norm, scale};

/// 3x3 matrix, row-major: `m[row][col]`. Columns of a bone frame are its X, Y, Z axes.
pub type Mat3 = [[f64; 3]; 3];

/// The identity.
pub const IDENTITY: Mat3 = [[1.0, 0.0, 0.0], [0.0, 1.0, 0.0], [0.0, 0.0, 1.0]];

/// The solution of the 3 x 3 system `a x = b` (Cramer's rule); `None` when `a` is
/// singular to 1e-12 of its size (the cube of its entries' absolute sum).
pub fn solve(a: &Mat3, b: [f64; 3]) -> Option<[f64; 3]> {
    let det = |m: Mat3| {
        m[0][0] * (m[1][1] * m[2][2] - m[1][2] * m[2][1])
            - m[0][1] * (m[1][0] * m[2][2] - m[1][2] * m[2][0])
            + m[0][2] * (m[1][0] * m[2][1] - m[1][1] * m[2][0])
    };
    let d = det(*a);
    let size: f64 = a
        .iter()
        .flatten()
        .map(|x| x.abs())
        .sum::<f64>()
        .max(f64::MIN_POSITIVE);
    if d.is_nan() || d.abs() <= 1e-12 * size.powi(3) {
        return None;
    }
    let mut x = [0.0; 3];
    for (k, xk) in x.iter_mut().enumerate() {
        let mut m = *a;
        for i in 0..3 {
            m[i][k] = b[i];
        }
        *xk = det(m) / d;
    }
    x.iter().all(|v| v.is_finite()).then_some(x)
}

/// `a b`.
pub fn mul(a: &Mat3, b: &Mat3) -> Mat3 {
    let mut m = [[0.0; 3]; 3];
    for (r, row) in m.iter_mut().enumerate() {
        for (c, v) in row.iter_mut().enumerate() {
            *v = a[r][0] * b[0][c] + a[r][1] * b[1][c] + a[r][2] * b[2][c];
        }
    }
    m
}

/// `a^T`.
pub fn transpose(a: &Mat3) -> Mat3 {
    let mut m = [[0.0; 3]; 3];
    for (r, row) in m.iter_mut().enumerate() {
        for (c, v) in row.iter_mut().enumerate() {
            *v = a[c][r];
        }
    }
    m
}

/// `a v`.
pub fn apply(a: &Mat3, v: [f64; 3]) -> [f64; 3] {
    [
        a[0][0] * v[0] + a[0][1] * v[1] + a[0][2] * v[2],
        a[1][0] * v[0] + a[1][1] * v[1] + a[1][2] * v[2],
        a[2][0] * v[0] + a[2][1] * v[1] + a[2][2] * v[2],
    ]
}

/// Column `c` of `a`.
pub fn column(a: &Mat3, c: usize) -> [f64; 3] {
    [a[0][c], a[1][c], a[2][c]]
}

/// The matrix with columns `x`, `y`, `z`.
pub fn from_columns(x: [f64; 3], y: [f64; 3], z: [f64; 3]) -> Mat3 {
    [[x[0], y[0], z[0]], [x[1], y[1], z[1]], [x[2], y[2], z[2]]]
}

/// `v` at unit length (a zero vector stays zero).
pub fn normalize(v: [f64; 3]) -> [f64; 3] {
    let l = norm(v);
    if l > 0.0 {
        scale(v, 1.0 / l)
    } else {
        v
    }
}

/// Rotation by `angle` (radians) about the unit `axis` (Rodrigues).
pub fn axis_angle(axis: [f64; 3], angle: f64) -> Mat3 {
    let [x, y, z] = axis;
    let (s, c) = angle.sin_cos();
    let t = 1.0 - c;
    [
        [c + x * x * t, x * y * t - z * s, x * z * t + y * s],
        [y * x * t + z * s, c + y * y * t, y * z * t - x * s],
        [z * x * t - y * s, z * y * t + x * s, c + z * z * t],
    ]
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn solve_finds_the_solution_and_refuses_a_singular_system() {
        let a = [[2.0, 1.0, 0.0], [1.0, 3.0, 1.0], [0.0, 1.0, 4.0]];
        let x = [1.0, -2.0, 0.5];
        let b = apply(&a, x);
        let y = solve(&a, b).expect("regular");
        assert!((0..3).all(|i| (y[i] - x[i]).abs() < 1e-14), "{y:?}");
        let singular = [[1.0, 2.0, 3.0], [2.0, 4.0, 6.0], [0.0, 1.0, 1.0]];
        assert_eq!(solve(&singular, [1.0, 2.0, 3.0]), None);
    }
}
