//! Small fixed-size geometry: 2x2 symmetric matrix roots, affine maps and homographies
//! between marker units and image pixels. Everything lives on the stack (nalgebra's
//! fixed-size types), so recognition allocates nothing.

use nalgebra::{Matrix3, SMatrix, SVector};

/// Whether `x` is a positive number (false for NaN): the guard before a square root or a
/// division by a measured quantity.
#[inline]
pub fn is_positive(x: f64) -> bool {
    x > 0.0
}

/// A row-major 2x2 matrix.
pub type M2 = [[f64; 2]; 2];

/// A 2-D point or vector.
pub type P2 = [f64; 2];

/// A symmetric 2x2 matrix stored as (xx, yy, xy).
pub type Sym2 = [f64; 3];

/// Eigen-decomposition of a symmetric 2x2 matrix: (larger eigenvalue, smaller eigenvalue,
/// angle of the larger one's eigenvector from +x).
///
/// ```
/// use follower_detector::geometry::eig_sym2;
/// let (l1, l2, a) = eig_sym2([4.0, 1.0, 0.0]);
/// assert_eq!((l1, l2, a), (4.0, 1.0, 0.0));
/// ```
pub fn eig_sym2(m: Sym2) -> (f64, f64, f64) {
    let [a, c, b] = m;
    let mean = 0.5 * (a + c);
    let d = (0.25 * (a - c) * (a - c) + b * b).sqrt();
    let angle = 0.5 * (2.0 * b).atan2(a - c);
    (mean + d, mean - d, angle)
}

/// `m^p` for a symmetric positive-definite 2x2 matrix `m` and a real power `p` (as a full
/// 2x2 matrix, row-major). `None` if `m` is not positive definite.
pub fn sym2_pow(m: Sym2, p: f64) -> Option<M2> {
    let (l1, l2, t) = eig_sym2(m);
    if !(l2 > 0.0 && l1.is_finite()) {
        return None;
    }
    let (c, s) = (t.cos(), t.sin());
    let (p1, p2) = (l1.powf(p), l2.powf(p));
    Some([
        [p1 * c * c + p2 * s * s, (p1 - p2) * c * s],
        [(p1 - p2) * c * s, p1 * s * s + p2 * c * c],
    ])
}

/// The inverse of a 2x2 matrix, or `None` if it is singular.
pub fn inv2(m: &M2) -> Option<M2> {
    let d = m[0][0] * m[1][1] - m[0][1] * m[1][0];
    if d.abs() < 1e-12 || !d.is_finite() {
        return None;
    }
    Some([[m[1][1] / d, -m[0][1] / d], [-m[1][0] / d, m[0][0] / d]])
}

/// `m * s * m^T` for a symmetric `s`: the covariance `s` carried through the linear map `m`.
///
/// ```
/// use follower_detector::geometry::congruence;
/// // A disc's covariance (r^2/4 on the diagonal) stretched 2x along x.
/// assert_eq!(congruence(&[[2.0, 0.0], [0.0, 1.0]], [1.0, 1.0, 0.0]), [4.0, 1.0, 0.0]);
/// ```
pub fn congruence(m: &M2, s: Sym2) -> Sym2 {
    let [a, d, b] = s;
    // m * S
    let ms = [
        [m[0][0] * a + m[0][1] * b, m[0][0] * b + m[0][1] * d],
        [m[1][0] * a + m[1][1] * b, m[1][0] * b + m[1][1] * d],
    ];
    [
        ms[0][0] * m[0][0] + ms[0][1] * m[0][1],
        ms[1][0] * m[1][0] + ms[1][1] * m[1][1],
        ms[0][0] * m[1][0] + ms[0][1] * m[1][1],
    ]
}

/// `m * v` for a row-major 2x2 matrix.
#[inline]
pub fn mul2(m: &M2, v: P2) -> P2 {
    [
        m[0][0] * v[0] + m[0][1] * v[1],
        m[1][0] * v[0] + m[1][1] * v[1],
    ]
}

/// Euclidean norm.
#[inline]
pub fn norm(v: P2) -> f64 {
    (v[0] * v[0] + v[1] * v[1]).sqrt()
}

/// `a - b`.
#[inline]
pub fn sub(a: P2, b: P2) -> P2 {
    [a[0] - b[0], a[1] - b[1]]
}

/// An affine map `x = A u + t`.
#[derive(Clone, Copy, Debug, PartialEq)]
pub struct Affine {
    /// Linear part, row-major.
    pub a: M2,
    /// Translation.
    pub t: P2,
}

impl Affine {
    /// Applies the map.
    #[inline]
    pub fn apply(&self, u: P2) -> P2 {
        let v = mul2(&self.a, u);
        [v[0] + self.t[0], v[1] + self.t[1]]
    }

    /// Determinant of the linear part (positive: orientation kept).
    pub fn det(&self) -> f64 {
        self.a[0][0] * self.a[1][1] - self.a[0][1] * self.a[1][0]
    }

    /// The inverse linear part, or `None` if singular.
    pub fn inv_linear(&self) -> Option<M2> {
        inv2(&self.a)
    }

    /// As a 3x3 homography.
    pub fn to_homography(&self) -> [[f64; 3]; 3] {
        [
            [self.a[0][0], self.a[0][1], self.t[0]],
            [self.a[1][0], self.a[1][1], self.t[1]],
            [0.0, 0.0, 1.0],
        ]
    }
}

/// Least-squares affine map taking `src[i]` to `dst[i]` (at least three points, not
/// collinear).
///
/// ```
/// use follower_detector::geometry::fit_affine;
/// let src = [[0.0, 0.0], [1.0, 0.0], [0.0, 1.0]];
/// let dst = [[10.0, 5.0], [12.0, 5.0], [10.0, 8.0]];
/// let m = fit_affine(&src, &dst).unwrap();
/// assert!((m.apply([1.0, 1.0])[0] - 12.0).abs() < 1e-9);
/// assert!((m.apply([1.0, 1.0])[1] - 8.0).abs() < 1e-9);
/// ```
pub fn fit_affine(src: &[P2], dst: &[P2]) -> Option<Affine> {
    if src.len() < 3 || src.len() != dst.len() {
        return None;
    }
    let n = src.len() as f64;
    let mean = |p: &[P2]| {
        let s = p.iter().fold([0.0, 0.0], |a, q| [a[0] + q[0], a[1] + q[1]]);
        [s[0] / n, s[1] / n]
    };
    let (ms, md) = (mean(src), mean(dst));
    // Normal equations on centred coordinates: A = (D^T S)(S^T S)^-1.
    let (mut sxx, mut sxy, mut syy) = (0.0, 0.0, 0.0);
    let mut ds = [[0.0; 2]; 2];
    for (s, d) in src.iter().zip(dst) {
        let (u, v) = (s[0] - ms[0], s[1] - ms[1]);
        let (x, y) = (d[0] - md[0], d[1] - md[1]);
        sxx += u * u;
        sxy += u * v;
        syy += v * v;
        ds[0][0] += x * u;
        ds[0][1] += x * v;
        ds[1][0] += y * u;
        ds[1][1] += y * v;
    }
    let det = sxx * syy - sxy * sxy;
    if det.abs() < 1e-9 * (sxx * syy).max(1e-300) || !det.is_finite() {
        return None;
    }
    let inv = [[syy / det, -sxy / det], [-sxy / det, sxx / det]];
    let mut a = [[0.0; 2]; 2];
    for r in 0..2 {
        for c in 0..2 {
            a[r][c] = ds[r][0] * inv[0][c] + ds[r][1] * inv[1][c];
        }
    }
    let am = mul2(&a, ms);
    Some(Affine {
        a,
        t: [md[0] - am[0], md[1] - am[1]],
    })
}

/// Applies a row-major homography to a point.
#[inline]
pub fn apply_h(h: &[[f64; 3]; 3], p: P2) -> P2 {
    let w = h[2][0] * p[0] + h[2][1] * p[1] + h[2][2];
    [
        (h[0][0] * p[0] + h[0][1] * p[1] + h[0][2]) / w,
        (h[1][0] * p[0] + h[1][1] * p[1] + h[1][2]) / w,
    ]
}

/// Inverse of a row-major 3x3 matrix (a homography), or `None` if singular.
pub fn invert3(h: &[[f64; 3]; 3]) -> Option<[[f64; 3]; 3]> {
    let m = Matrix3::from_fn(|r, c| h[r][c]);
    let inv = m.try_inverse()?;
    let mut out = [[0.0; 3]; 3];
    for (r, row) in out.iter_mut().enumerate() {
        for (c, v) in row.iter_mut().enumerate() {
            *v = inv[(r, c)];
        }
    }
    Some(out)
}

/// Centre of the ellipse that a homography `h` (marker units to pixels) makes of the circle
/// of `radius` around `center`. Perspective moves it off `apply_h(h, center)`, the image of the
/// circle's centre, towards the side nearer the camera: by up to a pixel for a large circle
/// seen close and tilted.
///
/// ```
/// use follower_detector::geometry::projected_circle_center;
/// // Under an affine map the ellipse is centred on the image of the centre.
/// let h = [[10.0, 2.0, 50.0], [-1.0, 9.0, 40.0], [0.0, 0.0, 1.0]];
/// let c = projected_circle_center(&h, [2.0, 2.0], 1.5).unwrap();
/// assert!((c[0] - 74.0).abs() < 1e-9 && (c[1] - 56.0).abs() < 1e-9);
/// ```
pub fn projected_circle_center(h: &[[f64; 3]; 3], center: P2, radius: f64) -> Option<P2> {
    let hm = Matrix3::from_fn(|r, c| h[r][c]);
    let hi = hm.try_inverse()?;
    let (cx, cy) = (center[0], center[1]);
    let conic = Matrix3::new(
        1.0,
        0.0,
        -cx,
        0.0,
        1.0,
        -cy,
        -cx,
        -cy,
        cx * cx + cy * cy - radius * radius,
    );
    let q = hi.transpose() * conic * hi;
    let (a, b, c, d, e) = (q[(0, 0)], q[(0, 1)], q[(1, 1)], q[(0, 2)], q[(1, 2)]);
    let det = a * c - b * b;
    if !is_positive(det.abs()) || !det.is_finite() {
        return None;
    }
    // The centre solves [a b; b c] x = -[d; e].
    Some([(-d * c + e * b) / det, (-e * a + d * b) / det])
}

/// Jacobian of a homography at `p` (row-major 2x2): the local affine map around `p`.
pub fn jacobian_h(h: &[[f64; 3]; 3], p: P2) -> M2 {
    let w = h[2][0] * p[0] + h[2][1] * p[1] + h[2][2];
    let x = apply_h(h, p);
    let mut j = [[0.0; 2]; 2];
    for r in 0..2 {
        for c in 0..2 {
            j[r][c] = (h[r][c] - x[r] * h[2][c]) / w;
        }
    }
    j
}

/// The homography taking four `src` points exactly to four `dst` points (no three
/// collinear), normalised so that `h[2][2] = 1`. Points are centred and scaled first for
/// conditioning.
///
/// ```
/// use follower_detector::geometry::{apply_h, fit_homography4};
/// let src = [[0.0, 0.0], [8.0, 0.0], [8.0, 8.0], [0.0, 8.0]];
/// let dst = [[100.0, 100.0], [180.0, 110.0], [170.0, 190.0], [95.0, 180.0]];
/// let h = fit_homography4(&src, &dst).unwrap();
/// let p = apply_h(&h, [8.0, 8.0]);
/// assert!((p[0] - 170.0).abs() < 1e-6 && (p[1] - 190.0).abs() < 1e-6);
/// ```
pub fn fit_homography4(src: &[P2; 4], dst: &[P2; 4]) -> Option<[[f64; 3]; 3]> {
    let (ts, s) = normaliser(src);
    let (td, d) = normaliser(dst);
    let mut m = SMatrix::<f64, 8, 8>::zeros();
    let mut b = SVector::<f64, 8>::zeros();
    for i in 0..4 {
        let (u, v) = (s[i][0], s[i][1]);
        let (x, y) = (d[i][0], d[i][1]);
        let r = 2 * i;
        m[(r, 0)] = u;
        m[(r, 1)] = v;
        m[(r, 2)] = 1.0;
        m[(r, 6)] = -u * x;
        m[(r, 7)] = -v * x;
        b[r] = x;
        m[(r + 1, 3)] = u;
        m[(r + 1, 4)] = v;
        m[(r + 1, 5)] = 1.0;
        m[(r + 1, 6)] = -u * y;
        m[(r + 1, 7)] = -v * y;
        b[r + 1] = y;
    }
    let hvec = m.lu().solve(&b)?;
    let hn = Matrix3::new(
        hvec[0], hvec[1], hvec[2], hvec[3], hvec[4], hvec[5], hvec[6], hvec[7], 1.0,
    );
    // H = Td^-1 * Hn * Ts
    let h = td.try_inverse()? * hn * ts;
    let k = h[(2, 2)];
    if !k.is_finite() || k.abs() < 1e-15 {
        return None;
    }
    let mut out = [[0.0; 3]; 3];
    for (r, row) in out.iter_mut().enumerate() {
        for (c, v) in row.iter_mut().enumerate() {
            *v = h[(r, c)] / k;
        }
    }
    if out.iter().flatten().all(|v| v.is_finite()) {
        Some(out)
    } else {
        None
    }
}

/// Similarity taking `pts` to zero mean and unit mean distance; returns it and the mapped
/// points.
fn normaliser(pts: &[P2; 4]) -> (Matrix3<f64>, [P2; 4]) {
    let c = pts
        .iter()
        .fold([0.0, 0.0], |a, p| [a[0] + p[0] / 4.0, a[1] + p[1] / 4.0]);
    let mean_d = pts.iter().map(|p| norm(sub(*p, c))).sum::<f64>() / 4.0;
    let s = if mean_d > 0.0 { 1.0 / mean_d } else { 1.0 };
    let t = Matrix3::new(s, 0.0, -s * c[0], 0.0, s, -s * c[1], 0.0, 0.0, 1.0);
    let mut out = [[0.0; 2]; 4];
    for (o, p) in out.iter_mut().zip(pts) {
        *o = [s * (p[0] - c[0]), s * (p[1] - c[1])];
    }
    (t, out)
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn sym_pow_inverts_square_root() {
        let m = [5.0, 2.0, 1.5];
        let r = sym2_pow(m, 0.5).unwrap();
        // r * r == m
        let rr = [
            r[0][0] * r[0][0] + r[0][1] * r[1][0],
            r[1][0] * r[0][1] + r[1][1] * r[1][1],
            r[0][0] * r[0][1] + r[0][1] * r[1][1],
        ];
        for (a, b) in rr.iter().zip(m) {
            assert!((a - b).abs() < 1e-12);
        }
        assert!(sym2_pow([1.0, -1.0, 0.0], 0.5).is_none());
    }

    #[test]
    fn homography_jacobian_matches_finite_difference() {
        let h = [[1.2, 0.1, 30.0], [-0.05, 0.9, 40.0], [0.001, 0.002, 1.0]];
        let p = [3.0, 5.0];
        let j = jacobian_h(&h, p);
        let e = 1e-6;
        for c in 0..2 {
            let mut q = p;
            q[c] += e;
            let (a, b) = (apply_h(&h, q), apply_h(&h, p));
            for r in 0..2 {
                assert!(((a[r] - b[r]) / e - j[r][c]).abs() < 1e-5);
            }
        }
    }

    #[test]
    fn degenerate_fits_are_refused() {
        let line = [[0.0, 0.0], [1.0, 1.0], [2.0, 2.0]];
        assert!(fit_affine(&line, &line).is_none());
        let sq = [[0.0, 0.0], [1.0, 0.0], [1.0, 1.0], [0.0, 1.0]];
        let col = [[0.0, 0.0], [1.0, 0.0], [2.0, 0.0], [3.0, 0.0]];
        assert!(fit_homography4(&sq, &col).is_none());
    }
}
