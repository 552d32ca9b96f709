//! Rotation vectors (axis times angle), enough for the orientation error of a hand.

type Mat3 = [[f64; 3]; 3];

/// The rotation matrix of rotation vector `r` (Rodrigues).
pub fn matrix(r: [f64; 3]) -> Mat3 {
    let th = (r[0] * r[0] + r[1] * r[1] + r[2] * r[2]).sqrt();
    // sin(th)/th and (1 - cos th)/th², by their series near zero.
    let (a, b) = if th < 1e-6 {
        (1.0 - th * th / 6.0, 0.5 - th * th / 24.0)
    } else {
        (th.sin() / th, (1.0 - th.cos()) / (th * th))
    };
    let [x, y, z] = r;
    [
        [
            1.0 - b * (y * y + z * z),
            -a * z + b * x * y,
            a * y + b * x * z,
        ],
        [
            a * z + b * x * y,
            1.0 - b * (x * x + z * z),
            -a * x + b * y * z,
        ],
        [
            -a * y + b * x * z,
            a * x + b * y * z,
            1.0 - b * (x * x + y * y),
        ],
    ]
}

/// The rotation vector of rotation matrix `m`, angle in [0, π].
pub fn log(m: &Mat3) -> [f64; 3] {
    let tr = m[0][0] + m[1][1] + m[2][2];
    let c = ((tr - 1.0) / 2.0).clamp(-1.0, 1.0);
    let th = c.acos();
    let w = [m[2][1] - m[1][2], m[0][2] - m[2][0], m[1][0] - m[0][1]];
    if th < 1e-6 {
        // sin th / th ≈ 1: the skew part is the rotation vector.
        return [w[0] / 2.0, w[1] / 2.0, w[2] / 2.0];
    }
    if th < std::f64::consts::PI - 1e-4 {
        let k = th / (2.0 * th.sin());
        return [k * w[0], k * w[1], k * w[2]];
    }
    // Near π: the axis from the symmetric part, R + I = 2 n nᵀ (for th = π), sign from w.
    let d = [m[0][0], m[1][1], m[2][2]];
    let i = (0..3)
        .max_by(|&a, &b| d[a].partial_cmp(&d[b]).unwrap())
        .unwrap();
    let mut n = [0.0; 3];
    n[i] = ((d[i] + 1.0) / 2.0).max(0.0).sqrt();
    for j in 0..3 {
        if j != i {
            n[j] = (m[i][j] + m[j][i]) / (4.0 * n[i]);
        }
    }
    let norm = (n[0] * n[0] + n[1] * n[1] + n[2] * n[2]).sqrt();
    let sign = if n[0] * w[0] + n[1] * w[1] + n[2] * w[2] < 0.0 {
        -1.0
    } else {
        1.0
    };
    [
        sign * th * n[0] / norm,
        sign * th * n[1] / norm,
        sign * th * n[2] / norm,
    ]
}

/// The orientation error of `r` against `r_m`, both rotation vectors in the base frame: the
/// rotation vector of R(r)·R(r_m)ᵀ, i.e. the rotation (base frame) that takes the model's
/// orientation to the measured one. Equal to `r − r_m` when both turn about one axis.
pub fn error(r: [f64; 3], r_m: [f64; 3]) -> [f64; 3] {
    let a = matrix(r);
    let b = matrix(r_m);
    let mut m = [[0.0; 3]; 3];
    for i in 0..3 {
        for j in 0..3 {
            m[i][j] = (0..3).map(|k| a[i][k] * b[j][k]).sum();
        }
    }
    log(&m)
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn log_inverts_matrix() {
        let near_pi = std::f64::consts::PI - 5e-5;
        for (r, tol) in [
            ([0.0, 0.0, 0.0], 1e-12),
            ([1e-8, -2e-8, 3e-9], 1e-12),
            ([0.3, -0.2, 0.9], 1e-9),
            ([-1.2, 0.4, 2.0], 1e-9),
            ([0.0, 0.0, 3.1], 1e-9),
            ([2.0, -2.0, 1.0], 1e-9),
            // Near π the axis comes from the symmetric part.
            ([0.0, 0.0, near_pi], 1e-7),
            (
                [near_pi / 3.0, -2.0 * near_pi / 3.0, 2.0 * near_pi / 3.0],
                1e-7,
            ),
        ] {
            let back = log(&matrix(r));
            for k in 0..3 {
                assert!((back[k] - r[k]).abs() < tol, "{r:?} -> {back:?}");
            }
        }
    }

    #[test]
    fn error_about_one_axis_is_the_difference() {
        let e = error([0.0, 0.0, 0.55], [0.0, 0.0, 0.5]);
        assert!((e[2] - 0.05).abs() < 1e-12 && e[0].abs() < 1e-12 && e[1].abs() < 1e-12);
    }
}
