//! Exact ground truth from the geometry.
//!
//! A disc of radius `r` centred at `c` on the target is the conic
//! `Q = [[1, 0, -cx], [0, 1, -cy], [-cx, -cy, cx² + cy² - r²]]` in target units; through the
//! homography `H` (units to pixels) its image is the conic `H^-T Q H^-1`, an ellipse whenever
//! the whole disc is in front of the camera. [`Ellipse`] holds its centre and semi-axes `a >=
//! b`, and [`CircleTruth::diameter_px`] is the equivalent diameter `2 sqrt(a b)` (the
//! evaluation set's definition). [`CircleTruth::center_px`] is the projection of the disc's
//! 3-D centre, which is not the ellipse's centre under perspective.

use follower_core::marker::Role;

use super::math::{self, Mat3};
use super::{Camera, MarkerPose, PlacedTarget, Scene, TargetKind};

/// An ellipse in the image, pixels.
#[derive(Clone, Copy, Debug, PartialEq)]
pub struct Ellipse {
    /// Centre of the ellipse.
    pub center: [f64; 2],
    /// Semi-major axis.
    pub a: f64,
    /// Semi-minor axis.
    pub b: f64,
    /// Direction of the major axis, degrees from the image x axis towards +y (down).
    pub angle_deg: f64,
}

impl Ellipse {
    /// The ellipse of a homogeneous conic matrix `c` (`x^T c x = 0`), or `None` if it is not a
    /// real, non-degenerate ellipse.
    pub fn from_conic(c: &Mat3) -> Option<Ellipse> {
        let (a, b, cc) = (c[0][0], (c[0][1] + c[1][0]) / 2.0, c[1][1]);
        let (d, e) = ((c[0][2] + c[2][0]) / 2.0, (c[1][2] + c[2][1]) / 2.0);
        let f = c[2][2];
        let det2 = a * cc - b * b;
        if !det2.is_finite() || det2 <= 0.0 {
            return None;
        }
        let x0 = (b * e - cc * d) / det2;
        let y0 = (b * d - a * e) / det2;
        let f0 = f + d * x0 + e * y0;
        // (x - x0)^T A2 (x - x0) = -f0; A2 is definite, of the sign of `a`.
        let (sa, sf) = if a > 0.0 { (1.0, -f0) } else { (-1.0, f0) };
        if sf.is_nan() || sf <= 0.0 {
            return None;
        }
        let (a, b, cc) = (a * sa, b * sa, cc * sa);
        let mean = (a + cc) / 2.0;
        let rad = (((a - cc) / 2.0).powi(2) + b * b).sqrt();
        let (l_small, l_big) = (mean - rad, mean + rad);
        if l_small.is_nan() || l_small <= 0.0 {
            return None;
        }
        let semi_major = (sf / l_small).sqrt();
        let semi_minor = (sf / l_big).sqrt();
        // The eigenvector of the larger eigenvalue is at 0.5 atan2(2b, a - c); the major axis
        // is perpendicular to it.
        let angle = 0.5 * (2.0 * b).atan2(a - cc) + std::f64::consts::FRAC_PI_2;
        let mut angle_deg = angle.to_degrees();
        if angle_deg >= 180.0 {
            angle_deg -= 180.0;
        }
        Some(Ellipse {
            center: [x0, y0],
            a: semi_major,
            b: semi_minor,
            angle_deg,
        })
    }

    /// The equivalent diameter `2 sqrt(a b)`.
    pub fn equivalent_diameter(&self) -> f64 {
        2.0 * (self.a * self.b).sqrt()
    }

    /// Axis-aligned bounding box `[x0, y0, x1, y1]`.
    pub fn bbox(&self) -> [f64; 4] {
        let (s, c) = self.angle_deg.to_radians().sin_cos();
        let hx = ((self.a * c).powi(2) + (self.b * s).powi(2)).sqrt();
        let hy = ((self.a * s).powi(2) + (self.b * c).powi(2)).sqrt();
        [
            self.center[0] - hx,
            self.center[1] - hy,
            self.center[0] + hx,
            self.center[1] + hy,
        ]
    }

    /// The boundary point at parameter `theta` (radians).
    pub fn point(&self, theta: f64) -> [f64; 2] {
        let (s, c) = self.angle_deg.to_radians().sin_cos();
        let (u, v) = (self.a * theta.cos(), self.b * theta.sin());
        [
            self.center[0] + u * c - v * s,
            self.center[1] + u * s + v * c,
        ]
    }
}

/// Ground truth of one disc of a target.
#[derive(Clone, Copy, Debug, PartialEq)]
pub struct CircleTruth {
    /// Index of the disc in [`super::Target::discs`] (for the marker, [`Role::index`]).
    pub index: usize,
    /// The marker circle, for the genuine marker only.
    pub role: Option<Role>,
    /// Projection of the disc's 3-D centre, pixels (NaN if behind the camera).
    pub center_px: [f64; 2],
    /// Equivalent diameter `2 sqrt(a b)` of the projected ellipse, pixels (NaN if the disc
    /// does not project to an ellipse).
    pub diameter_px: f64,
    /// The projected ellipse, if the disc is wholly in front of the camera.
    pub ellipse: Option<Ellipse>,
    /// The whole ellipse lies inside the image (`[-0.5, w - 0.5] x [-0.5, h - 0.5]`) and no
    /// later target's paper covers any of it.
    pub visible: bool,
}

/// Ground truth of one placed target.
#[derive(Clone, Debug, PartialEq)]
pub struct TargetTruth {
    /// Index of the target in [`Scene::targets`].
    pub index: usize,
    /// What it is.
    pub kind: TargetKind,
    /// Whether it is the genuine marker (not mirrored, not a decoy).
    pub genuine: bool,
    /// Projection of the anchor (the marker's centre (4, 4)), pixels (NaN if behind the
    /// camera).
    pub center_px: [f64; 2],
    /// Every disc, in the target's order.
    pub circles: Vec<CircleTruth>,
    /// Camera centre to the anchor, metres.
    pub distance_m: f64,
    /// `atan2(X, Z)` of the anchor, degrees, positive right.
    pub bearing_deg: f64,
    /// `asin(-Y / distance)` of the anchor, degrees, positive up.
    pub elevation_deg: f64,
    /// Angle between the target plane's normal and the line of sight from the camera to the
    /// anchor, degrees (0 = facing the camera). This is the evaluation set's `tilt_deg`.
    pub tilt_deg: f64,
    /// Angle between the plane's normal and the camera's optical axis (reversed), degrees:
    /// the tilt as seen in a camera-aligned frame, which differs from `tilt_deg` off-axis.
    pub tilt_from_axis_deg: f64,
    /// The pose the truth describes (mid-exposure for a moving target).
    pub pose: MarkerPose,
    /// The anchor in the camera frame (x right, y down, z forward), metres.
    pub translation_m: [f64; 3],
    /// One target unit, metres.
    pub unit_m: f64,
    /// Printed width (for the marker, its side), metres.
    pub width_m: f64,
    /// Every disc is visible.
    pub all_visible: bool,
}

/// The truth of every target of `scene`.
pub(crate) fn scene_truth(scene: &Scene) -> Vec<TargetTruth> {
    let cam = &scene.camera;
    let covers: Vec<Option<Mat3>> = scene
        .targets
        .iter()
        .map(|pt| math::inverse(&pt.homography(cam, &pt.mid_pose())))
        .collect();
    scene
        .targets
        .iter()
        .enumerate()
        .map(|(i, pt)| {
            let later: Vec<(&PlacedTarget, &Mat3)> = scene.targets[i + 1..]
                .iter()
                .zip(&covers[i + 1..])
                .filter_map(|(t, h)| h.as_ref().map(|h| (t, h)))
                .collect();
            target_truth(i, pt, cam, &later)
        })
        .collect()
}

/// Whether pixel `p` is covered by the paper of `pt`, whose inverse homography is `hinv`.
pub(crate) fn paper_covers(pt: &PlacedTarget, hinv: &Mat3, p: [f64; 2]) -> bool {
    let q = math::mul_vec(hinv, [p[0], p[1], 1.0]);
    if q[2].is_nan() || q[2] <= 0.0 {
        return false;
    }
    let (s, t) = (q[0] / q[2], q[1] / q[2]);
    let [x0, y0, x1, y1] = pt.target.paper_rect();
    s >= x0 && s <= x1 && t >= y0 && t <= y1
}

fn target_truth(
    index: usize,
    pt: &PlacedTarget,
    cam: &Camera,
    later: &[(&PlacedTarget, &Mat3)],
) -> TargetTruth {
    let pose = pt.mid_pose();
    let h = pt.homography(cam, &pose);
    let hinv = math::inverse(&h);
    let nan2 = [f64::NAN; 2];
    let center_px = cam
        .project(pt.point_m(&pose, pt.target.anchor))
        .unwrap_or(nan2);
    let circles: Vec<CircleTruth> = pt
        .target
        .discs
        .iter()
        .enumerate()
        .map(|(k, d)| {
            let center_px = cam.project(pt.point_m(&pose, d.center)).unwrap_or(nan2);
            let ellipse = hinv.as_ref().and_then(|hi| {
                let r = d.diameter / 2.0;
                let [cx, cy] = d.center;
                let q = [
                    [1.0, 0.0, -cx],
                    [0.0, 1.0, -cy],
                    [-cx, -cy, cx * cx + cy * cy - r * r],
                ];
                let conic = math::mul(&math::transpose(hi), &math::mul(&q, hi));
                disc_in_front(pt, &pose, d.center, r)
                    .then(|| Ellipse::from_conic(&conic))
                    .flatten()
            });
            let visible = ellipse.is_some_and(|e| {
                let [x0, y0, x1, y1] = e.bbox();
                cam.contains([x0, y0])
                    && cam.contains([x1, y1])
                    && !later.iter().any(|(t, hi)| {
                        (0..48).any(|j| {
                            paper_covers(t, hi, e.point(j as f64 * std::f64::consts::TAU / 48.0))
                        }) || paper_covers(t, hi, e.center)
                    })
            });
            CircleTruth {
                index: k,
                role: if pt.target.is_marker() { d.role } else { None },
                center_px,
                diameter_px: ellipse.map_or(f64::NAN, |e| e.equivalent_diameter()),
                ellipse,
                visible,
            }
        })
        .collect();
    let r = pose.rotation();
    let normal = [r[0][2], r[1][2], r[2][2]];
    let translation_m = pose.translation();
    let all_visible = circles.iter().all(|c| c.visible);
    TargetTruth {
        index,
        kind: pt.target.kind.clone(),
        genuine: pt.target.is_marker(),
        center_px,
        circles,
        distance_m: math::norm(translation_m),
        bearing_deg: translation_m[0].atan2(translation_m[2]).to_degrees(),
        elevation_deg: pose.elevation_deg,
        tilt_deg: pose.tilt_deg(),
        tilt_from_axis_deg: normal[2].abs().clamp(0.0, 1.0).acos().to_degrees(),
        pose,
        translation_m,
        unit_m: pt.unit_m,
        width_m: pt.target.size[0] * pt.unit_m,
        all_visible,
    }
}

/// Whether every point of the disc is in front of the camera (z > 0).
fn disc_in_front(pt: &PlacedTarget, pose: &MarkerPose, c: [f64; 2], r: f64) -> bool {
    let p = pt.point_m(pose, c);
    let rot = pose.rotation();
    // z over the disc is p.z + u r (cos a R[2][0] + sin a R[2][1]); its minimum:
    let spread = pt.unit_m * r * (rot[2][0].hypot(rot[2][1]));
    p[2] - spread > 0.0
}

#[cfg(test)]
mod tests {
    use super::*;

    /// The conic matrix of the ellipse with centre `c`, semi-axes `a`, `b`, major axis at
    /// `angle` radians, scaled by `k`.
    fn conic(c: [f64; 2], a: f64, b: f64, angle: f64, k: f64) -> Mat3 {
        let (s, co) = angle.sin_cos();
        // Points x = c + R diag(a, b) (cos t, sin t): (x - c)^T R diag(1/a², 1/b²) R^T (x - c) = 1.
        let m00 = co * co / (a * a) + s * s / (b * b);
        let m11 = s * s / (a * a) + co * co / (b * b);
        let m01 = co * s * (1.0 / (a * a) - 1.0 / (b * b));
        let d = -(m00 * c[0] + m01 * c[1]);
        let e = -(m01 * c[0] + m11 * c[1]);
        let f = m00 * c[0] * c[0] + 2.0 * m01 * c[0] * c[1] + m11 * c[1] * c[1] - 1.0;
        [
            [k * m00, k * m01, k * d],
            [k * m01, k * m11, k * e],
            [k * d, k * e, k * f],
        ]
    }

    #[test]
    fn ellipse_from_conic_recovers_the_parameters() {
        for k in [1.0, -3.0, 1e-4] {
            for angle_deg in [0.0f64, 30.0, 95.0, 170.0] {
                let e =
                    Ellipse::from_conic(&conic([10.0, 5.0], 4.0, 2.0, angle_deg.to_radians(), k))
                        .expect("an ellipse");
                assert!((e.center[0] - 10.0).abs() < 1e-9 && (e.center[1] - 5.0).abs() < 1e-9);
                assert!((e.a - 4.0).abs() < 1e-9 && (e.b - 2.0).abs() < 1e-9);
                assert!(
                    (e.angle_deg - angle_deg).abs() < 1e-6,
                    "{} vs {angle_deg}",
                    e.angle_deg
                );
                assert!((e.equivalent_diameter() - 2.0 * 8f64.sqrt()).abs() < 1e-9);
                let p = e.point(0.7);
                let c = conic([10.0, 5.0], 4.0, 2.0, angle_deg.to_radians(), 1.0);
                let v = math::mul_vec(&c, [p[0], p[1], 1.0]);
                assert!((v[0] * p[0] + v[1] * p[1] + v[2]).abs() < 1e-9);
                let [x0, _, x1, _] = e.bbox();
                assert!(x0 < p[0] && p[0] < x1);
            }
        }
        // A hyperbola and an imaginary ellipse are rejected.
        assert!(
            Ellipse::from_conic(&[[1.0, 0.0, 0.0], [0.0, -1.0, 0.0], [0.0, 0.0, -1.0]]).is_none()
        );
        assert!(
            Ellipse::from_conic(&[[1.0, 0.0, 0.0], [0.0, 1.0, 0.0], [0.0, 0.0, 1.0]]).is_none()
        );
    }
}
