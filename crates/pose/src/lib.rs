//! # follower-pose
//!
//! Where the marker is, from a [`Detection`]: distance, bearing, elevation and the tilt of the
//! marker plane, with the method that produced them.
//!
//! - [`camera`]: the camera model, pinhole intrinsics plus two-term radial distortion; only
//!   the points a pose uses are undistorted, never the image.
//! - [`planar`]: the full pose. Four circles: IPPE's two candidate poses from the centres'
//!   homography, each refined on the reprojection error, and the planar ambiguity resolved by
//!   the centres, the circles' ellipse sizes and, when tracking, the previous pose. Two or three
//!   circles: the same machinery started from the detector's map, with the circles' ellipse
//!   axes as extra evidence, since the centres alone no longer fix the pose.
//! - [`thesis`]: the thesis' calibrated models, `D = k / d` and a `dx -> angle` table.
//! - [`calibrate`]: fitting those models and the camera's intrinsics from frames of the marker.
//!
//! ```
//! use follower_detector::Intrinsics;
//! use follower_pose::{CameraModel, PoseEstimator, PoseModel};
//! let k = Intrinsics { fx: 604.0, fy: 604.0, cx: 320.0, cy: 240.0 };
//! let estimator = PoseEstimator::new(CameraModel::pinhole(k), 0.096, PoseModel::Geometric).unwrap();
//! assert_eq!(estimator.marker_size_m(), 0.096);
//! ```

#![warn(missing_docs)]

pub mod calibrate;
pub mod camera;
pub mod error;
pub mod planar;
pub mod thesis;

pub use camera::CameraModel;
pub use error::ConfigIssue;
pub use planar::Pose;
pub use thesis::{BearingTable, ThesisModel};

use follower_detector::geometry::fit_homography4;
use follower_detector::marker::MARKER_SIDE_UNITS;
use follower_detector::{Detection, Fit, Role};

use crate::planar::{CircleView, FitWeights};

/// Which model turns detections into distance and bearing.
#[derive(Clone, Debug, PartialEq, Default)]
pub enum PoseModel {
    /// The full pose from the circles' geometry and the camera model (default).
    #[default]
    Geometric,
    /// The thesis' calibrated `D = k / d` and bearing table.
    Thesis(ThesisModel),
}

/// The method behind an [`Estimate`].
#[derive(Clone, Copy, Debug, PartialEq, Eq)]
pub enum Method {
    /// Four circles: the planar pose from their centres.
    Planar,
    /// Three circles: a pose from their centres and ellipses.
    ThreeCircles,
    /// Two circles: a pose from their centres and ellipses.
    TwoCircles,
    /// The circles' apparent sizes only (the fallback when no pose converges).
    Sizes,
    /// The thesis' calibrated models.
    Thesis,
}

impl Method {
    /// Name used in JSON output and logs.
    pub fn name(self) -> &'static str {
        match self {
            Method::Planar => "planar",
            Method::ThreeCircles => "three_circles",
            Method::TwoCircles => "two_circles",
            Method::Sizes => "sizes",
            Method::Thesis => "thesis",
        }
    }
}

/// Where the marker is.
#[derive(Clone, Copy, Debug, PartialEq)]
pub struct Estimate {
    /// Camera centre to marker centre, metres.
    pub distance_m: f64,
    /// Horizontal angle of the marker centre, degrees, positive to the right.
    pub bearing_deg: f64,
    /// Vertical angle of the marker centre, degrees, positive up.
    pub elevation_deg: f64,
    /// Angle between the marker's normal and the line of sight, degrees; `None` unless four
    /// circles fixed the pose.
    pub tilt_deg: Option<f64>,
    /// The full pose, when one was fitted.
    pub pose: Option<Pose>,
    /// What produced the figures.
    pub method: Method,
    /// Root-mean-square reprojection error of the circle centres, pixels (pose methods only).
    pub reprojection_px: Option<f64>,
    /// Relative likelihood of the rejected, flipped pose (0: clear-cut, 1: indistinguishable);
    /// pose methods only.
    pub flip_likelihood: Option<f64>,
}

/// Turns detections into [`Estimate`]s for one camera and marker.
#[derive(Clone, Debug, PartialEq)]
pub struct PoseEstimator {
    camera: CameraModel,
    marker_size_m: f64,
    model: PoseModel,
}

/// Weight of a circle's axis lengths against its centre when the centres alone cannot fix the
/// pose (two or three circles). Axes are biased by blur; half weight keeps them a tiebreaker.
const AXES_WEIGHT_PARTIAL: f64 = 0.5;

impl PoseEstimator {
    /// An estimator; refuses a marker size that is not a positive length or a thesis model
    /// with a bad constant. The camera is checked against a frame size by
    /// [`CameraModel::validate`], which the caller runs once it knows the frame size.
    pub fn new(
        camera: CameraModel,
        marker_size_m: f64,
        model: PoseModel,
    ) -> Result<Self, ConfigIssue> {
        if !(marker_size_m.is_finite() && marker_size_m > 0.0) {
            return Err(ConfigIssue::new(
                "marker.size_m",
                format!("must be a positive length in metres, got {marker_size_m}"),
            ));
        }
        if let PoseModel::Thesis(t) = &model {
            t.validate()?;
        }
        Ok(Self {
            camera,
            marker_size_m,
            model,
        })
    }

    /// The camera model.
    pub fn camera(&self) -> &CameraModel {
        &self.camera
    }

    /// Side of the marker's white square, metres.
    pub fn marker_size_m(&self) -> f64 {
        self.marker_size_m
    }

    /// The same estimator for another camera (e.g. intrinsics rescaled to a frame size).
    pub fn with_camera(&self, camera: CameraModel) -> Self {
        Self {
            camera,
            ..self.clone()
        }
    }

    fn unit_m(&self) -> f64 {
        self.marker_size_m / MARKER_SIDE_UNITS
    }

    /// Distance, bearing and pose of `det`. `previous` is the last frame's pose of the same
    /// marker when tracking: it breaks a near-tie between the two mirror poses.
    pub fn estimate(&self, det: &Detection, previous: Option<&Pose>) -> Estimate {
        if let PoseModel::Thesis(t) = &self.model {
            return self.thesis(det, t);
        }
        self.pose(det, previous)
            .unwrap_or_else(|| self.size_estimate(det))
    }

    /// The circles as normalized, undistorted views. An ellipse's axes are taken to the
    /// normalized image through the focal lengths along x and y (its shape matrix
    /// `S R diag(a², b²) R' S` with `S = diag(1 / fx, 1 / fy)`) and the local scale of the
    /// distortion at its centre.
    fn views(&self, det: &Detection, out: &mut [CircleView; 4]) -> usize {
        let k = &self.camera.intrinsics;
        let mut n = 0;
        for c in det.seen() {
            let center = self.camera.normalize(c.center);
            let (a, b) = (c.major_px / 2.0, c.minor_px / 2.0);
            let (sin, cos) = c.angle_rad.sin_cos();
            let (sx, sy) = (1.0 / k.fx, 1.0 / k.fy);
            let m00 = sx * sx * (a * a * cos * cos + b * b * sin * sin);
            let m11 = sy * sy * (a * a * sin * sin + b * b * cos * cos);
            let m01 = sx * sy * (a * a - b * b) * sin * cos;
            let (half_tr, det2) = ((m00 + m11) / 2.0, m00 * m11 - m01 * m01);
            let disc = (half_tr * half_tr - det2).max(0.0).sqrt();
            // Distortion scales a small shape by the radial factor's local magnification.
            let local = self.camera.local_scale(center);
            out[n] = CircleView {
                role: c.role,
                center,
                axes: [
                    2.0 * (half_tr + disc).max(0.0).sqrt() / local,
                    2.0 * (half_tr - disc).max(0.0).sqrt() / local,
                ],
            };
            n += 1;
        }
        n
    }

    fn pose(&self, det: &Detection, previous: Option<&Pose>) -> Option<Estimate> {
        let unit_m = self.unit_m();
        let mut buf = [CircleView {
            role: Role::TL,
            center: [0.0; 2],
            axes: [0.0; 2],
        }; 4];
        let n = self.views(det, &mut buf);
        let views = &buf[..n];
        let model = Role::ALL.map(|r| {
            let c = r.center();
            [(c[0] - 4.0) * unit_m, (c[1] - 4.0) * unit_m]
        });
        // The four circle centres in the normalized image: measured ones when all four are
        // seen, else the detector's prediction for the missing ones.
        let mut image = Role::ALL.map(|r| self.camera.normalize(det.project(r.center())));
        for v in views {
            image[v.role.index()] = v.center;
        }
        let hn = fit_homography4(&model, &image)?;
        let starts = planar::ippe(&hn)?;
        let (method, axes_in_fit) = match (det.fit, n) {
            (Fit::FourCircles, 4) => (Method::Planar, 0.0),
            (_, 3) | (_, 4) => (Method::ThreeCircles, AXES_WEIGHT_PARTIAL),
            _ => (Method::TwoCircles, AXES_WEIGHT_PARTIAL),
        };
        let weights = FitWeights {
            focal: self.camera.focal(),
            axes_in_fit,
        };
        let mut best: Option<planar::Candidate> = None;
        let mut other_cost = f64::INFINITY;
        for start in starts {
            let Some(pose) = planar::refine(start, views, unit_m, &weights) else {
                continue;
            };
            // The print's front faces the camera: its normal points away.
            if pose.normal().dot(&pose.translation) <= 0.0 || pose.translation.z <= 0.0 {
                continue;
            }
            let Some(c) = planar::score(pose, views, unit_m, weights.focal, previous) else {
                continue;
            };
            match best {
                Some(b) if b.cost <= c.cost => other_cost = other_cost.min(c.cost),
                _ => {
                    if let Some(b) = best {
                        other_cost = other_cost.min(b.cost);
                    }
                    best = Some(c);
                }
            }
        }
        let best = best?;
        let p = best.pose;
        if !(p.distance_m().is_finite() && p.distance_m() > 0.0) {
            return None;
        }
        Some(Estimate {
            distance_m: p.distance_m(),
            bearing_deg: p.bearing_deg(),
            elevation_deg: p.elevation_deg(),
            tilt_deg: (method == Method::Planar).then(|| p.tilt_deg()),
            pose: Some(p),
            method,
            reprojection_px: Some(best.rms_px),
            flip_likelihood: Some((-(other_cost - best.cost) / 2.0).exp().min(1.0)),
        })
    }

    /// Distance from the circles' apparent sizes (their major axes, which tilt does not
    /// shorten), bearing from the marker centre's ray.
    fn size_estimate(&self, det: &Detection) -> Estimate {
        let unit_m = self.unit_m();
        let [xn, yn] = self.camera.normalize(det.center_px);
        let f = self.camera.focal();
        let (mut d_sum, mut major_sum) = (0.0, 0.0);
        for c in det.seen().filter(|c| c.major_px > 0.0) {
            d_sum += c.role.diameter() * unit_m;
            major_sum += c.major_px;
        }
        let z = if major_sum > 0.0 {
            f * d_sum / major_sum
        } else {
            f64::NAN
        };
        Estimate {
            distance_m: z * (1.0 + xn * xn + yn * yn).sqrt(),
            bearing_deg: xn.atan().to_degrees(),
            elevation_deg: (-yn).atan2((1.0 + xn * xn).sqrt()).to_degrees(),
            tilt_deg: None,
            pose: None,
            method: Method::Sizes,
            reprojection_px: None,
            flip_likelihood: None,
        }
    }

    fn thesis(&self, det: &Detection, t: &ThesisModel) -> Estimate {
        let c = self.camera.undistort_px(det.center_px);
        let k = &self.camera.intrinsics;
        let dx = c[0] - k.cx;
        let bearing_deg = match &t.bearing_table {
            Some(table) => table.bearing_deg(dx),
            None => (dx / k.fx).atan().to_degrees(),
        };
        let yn = (c[1] - k.cy) / k.fy;
        Estimate {
            distance_m: t.distance_m(thesis::largest_circle_px(det)),
            bearing_deg,
            elevation_deg: (-yn).atan2((1.0 + (dx / k.fx).powi(2)).sqrt()).to_degrees(),
            tilt_deg: None,
            pose: None,
            method: Method::Thesis,
            reprojection_px: None,
            flip_likelihood: None,
        }
    }
}

#[cfg(test)]
mod tests {
    //! Exact synthetic views: a pose, the camera, and the circles' images computed from the
    //! projected conics (not from this crate's own prediction), so the golden values are the
    //! geometry itself.
    use super::*;
    use follower_detector::{CircleObservation, Intrinsics};
    use nalgebra::{Matrix3, Rotation3, Vector3};

    fn k() -> Intrinsics {
        Intrinsics {
            fx: 610.0,
            fy: 600.0,
            cx: 322.0,
            cy: 238.0,
        }
    }

    /// A marker of side `side_m` at `t` (its centre, camera frame) turned by `yaw`, `pitch`,
    /// `roll` degrees about its own y, x and z axes.
    fn pose(t: [f64; 3], yaw: f64, pitch: f64, roll: f64) -> Pose {
        let r = Rotation3::from_axis_angle(&Vector3::y_axis(), yaw.to_radians())
            * Rotation3::from_axis_angle(&Vector3::x_axis(), pitch.to_radians())
            * Rotation3::from_axis_angle(&Vector3::z_axis(), roll.to_radians());
        Pose {
            rotation: r.into_inner(),
            translation: Vector3::new(t[0], t[1], t[2]),
        }
    }

    /// Ellipse centre, axes and angle of the image of a circle of `radius_m` about the
    /// marker-frame point `c` under `pose`, through an ideal pinhole camera `k`, from the conic
    /// `H^-T C H^-1`.
    fn conic_image(
        pose: &Pose,
        k: &Intrinsics,
        c: [f64; 2],
        radius_m: f64,
    ) -> ([f64; 2], f64, f64, f64) {
        let km = Matrix3::new(k.fx, 0.0, k.cx, 0.0, k.fy, k.cy, 0.0, 0.0, 1.0);
        let o = pose.transform(c);
        let h = km
            * Matrix3::from_columns(&[
                pose.rotation.column(0).into_owned(),
                pose.rotation.column(1).into_owned(),
                o,
            ]);
        let hi = h.try_inverse().unwrap();
        let circle = Matrix3::new(1.0, 0.0, 0.0, 0.0, 1.0, 0.0, 0.0, 0.0, -radius_m * radius_m);
        let q = hi.transpose() * circle * hi;
        let a2 = nalgebra::Matrix2::new(q[(0, 0)], q[(0, 1)], q[(1, 0)], q[(1, 1)]);
        let b = nalgebra::Vector2::new(q[(0, 2)], q[(1, 2)]);
        let centre = -a2.try_inverse().unwrap() * b;
        let f0 = q[(2, 2)] + b.dot(&centre);
        let eig = nalgebra::SymmetricEigen::new(a2 / -f0);
        let (l0, l1) = (eig.eigenvalues[0], eig.eigenvalues[1]);
        let (lmin, vmin) = if l0 < l1 {
            (l0, eig.eigenvectors.column(0))
        } else {
            (l1, eig.eigenvectors.column(1))
        };
        let lmax = l0.max(l1);
        let angle = vmin[1].atan2(vmin[0]);
        (
            [centre.x, centre.y],
            2.0 / lmin.sqrt(),
            2.0 / lmax.sqrt(),
            angle,
        )
    }

    /// The detection an ideal detector would report for `pose`, seeing only `roles`, with
    /// pixel positions passed through `distort`.
    fn view(
        pose: &Pose,
        side_m: f64,
        roles: &[Role],
        distort: impl Fn([f64; 2]) -> [f64; 2],
    ) -> Detection {
        let k = k();
        let unit = side_m / 8.0;
        let px = |p: [f64; 2]| {
            let q = pose.transform([(p[0] - 4.0) * unit, (p[1] - 4.0) * unit]);
            distort([k.fx * q.x / q.z + k.cx, k.fy * q.y / q.z + k.cy])
        };
        let mut circles = [None; 4];
        for &role in roles {
            let c = role.center();
            let (_, major, minor, angle) = conic_image(
                pose,
                &k,
                [(c[0] - 4.0) * unit, (c[1] - 4.0) * unit],
                role.diameter() * unit / 2.0,
            );
            circles[role.index()] = Some(CircleObservation {
                role,
                // The image of the circle's centre, as the detector reports after its
                // perspective correction.
                center: px(c),
                diameter_px: (major * minor).sqrt(),
                major_px: major,
                minor_px: minor,
                angle_rad: angle,
            });
        }
        let src = Role::ALL.map(|r| r.center());
        let dst = Role::ALL.map(|r| px(r.center()));
        Detection {
            circles,
            center_px: px([4.0, 4.0]),
            homography: fit_homography4(&src, &dst).unwrap(),
            fit: match roles.len() {
                4 => Fit::FourCircles,
                3 => Fit::ThreeCircles,
                _ => Fit::TwoCircles,
            },
            confidence: 1.0,
            residual_px: 0.0,
        }
    }

    fn estimator(k1: f64, k2: f64) -> PoseEstimator {
        PoseEstimator::new(CameraModel::new(k(), k1, k2), 0.096, PoseModel::Geometric).unwrap()
    }

    #[test]
    fn exact_four_circle_views_give_the_exact_pose() {
        for (t, yaw, pitch, roll) in [
            ([0.0, 0.0, 0.6], 0.0, 0.0, 0.0),
            ([0.25, -0.1, 0.8], 50.0, 0.0, 20.0),
            ([-0.3, 0.15, 1.2], -30.0, 35.0, -70.0),
            ([0.05, 0.02, 0.3], 10.0, -60.0, 180.0),
        ] {
            let truth = pose(t, yaw, pitch, roll);
            let det = view(&truth, 0.096, &Role::ALL, |p| p);
            let e = estimator(0.0, 0.0).estimate(&det, None);
            assert_eq!(e.method, Method::Planar);
            let p = e.pose.unwrap();
            assert!(
                (p.translation - truth.translation).norm() < 1e-7,
                "{t:?}: {:?}",
                p.translation
            );
            if yaw != 0.0 || pitch != 0.0 {
                // Tilted: the flip is told apart and the rotation recovered.
                assert!(
                    (p.rotation - truth.rotation).norm() < 1e-6,
                    "{t:?}: {}",
                    p.rotation
                );
            }
            assert!((e.distance_m - truth.distance_m()).abs() < 1e-7);
            assert!((e.tilt_deg.unwrap() - truth.tilt_deg()).abs() < 1e-4);
            assert!(e.reprojection_px.unwrap() < 1e-6);
        }
    }

    #[test]
    fn distortion_is_removed_from_the_points_used() {
        let (k1, k2) = (-0.28, 0.07);
        let cam = CameraModel::new(k(), k1, k2);
        let truth = pose([0.3, -0.2, 0.9], 25.0, -15.0, 5.0);
        let det = view(&truth, 0.096, &Role::ALL, |p| {
            cam.pixel(CameraModel::pinhole(k()).normalize(p))
        });
        let e = estimator(k1, k2).estimate(&det, None);
        assert!(
            (e.distance_m - truth.distance_m()).abs() < 1e-6,
            "{}",
            e.distance_m
        );
        assert!((e.bearing_deg - truth.bearing_deg()).abs() < 1e-5);
        // Read as a pinhole, the same pixels are off by more than a percent.
        let wrong = estimator(0.0, 0.0).estimate(&det, None);
        assert!((wrong.distance_m - truth.distance_m()).abs() > 0.01 * truth.distance_m());
    }

    #[test]
    fn partial_views_use_centres_and_ellipses() {
        let truth = pose([0.2, 0.05, 0.7], 20.0, 10.0, 15.0);
        for (roles, method) in [
            (&[Role::TL, Role::TR, Role::BL][..], Method::ThreeCircles),
            (&[Role::TL, Role::BL][..], Method::TwoCircles),
            (&[Role::TR, Role::BR][..], Method::TwoCircles),
        ] {
            let det = view(&truth, 0.096, roles, |p| p);
            let e = estimator(0.0, 0.0).estimate(&det, None);
            assert_eq!(e.method, method);
            assert!(e.tilt_deg.is_none());
            // Exact centres and exact conic axes: the pose is recovered exactly.
            let rel = (e.distance_m - truth.distance_m()).abs() / truth.distance_m();
            assert!(
                rel < 1e-6,
                "{roles:?}: {} vs {}",
                e.distance_m,
                truth.distance_m()
            );
            assert!(
                (e.bearing_deg - truth.bearing_deg()).abs() < 1e-5,
                "{roles:?}"
            );
        }
    }

    #[test]
    fn a_near_tie_between_mirror_poses_goes_to_the_previous_pose() {
        // Small, far and only slightly tilted: both poses reproject the centres to within the
        // rounding noise added here, so the likelihood of the flip is high.
        let truth = pose([0.1, 0.0, 2.5], 8.0, 4.0, 0.0);
        let round = |p: [f64; 2]| [(p[0] * 20.0).round() / 20.0, (p[1] * 20.0).round() / 20.0];
        let det = view(&truth, 0.096, &Role::ALL, round);
        let est = estimator(0.0, 0.0);
        let free = est.estimate(&det, None);
        assert!(
            free.flip_likelihood.unwrap() > 0.05,
            "{:?}",
            free.flip_likelihood
        );
        // The mirror of the truth about the line of sight.
        let hinted = est.estimate(&det, Some(&truth));
        assert!(hinted.pose.unwrap().normal_angle_deg(&truth) < 6.0);
        let mirror = {
            let n = truth.normal();
            let s = truth.translation.normalize();
            let reflected = 2.0 * n.dot(&s) * s - n;
            Pose {
                rotation: Rotation3::rotation_between(&n, &reflected)
                    .unwrap()
                    .into_inner()
                    * truth.rotation,
                translation: truth.translation,
            }
        };
        let other = est.estimate(&det, Some(&mirror));
        assert!(other.pose.unwrap().normal_angle_deg(&mirror) < 6.0);
        // Either way the distance hardly moves: the ambiguity is in the normal.
        assert!((hinted.distance_m - other.distance_m).abs() < 0.01 * truth.distance_m());
    }

    #[test]
    fn the_thesis_model_is_k_over_d_and_the_table() {
        let truth = pose([0.1, 0.0, 1.0], 0.0, 0.0, 0.0);
        let det = view(&truth, 0.096, &Role::ALL, |p| p);
        let table = BearingTable::new(vec![[-300.0, -25.0], [300.0, 25.0]]).unwrap();
        let model = ThesisModel {
            k_px_m: 21.77,
            bearing_table: Some(table),
        };
        let est =
            PoseEstimator::new(CameraModel::pinhole(k()), 0.096, PoseModel::Thesis(model)).unwrap();
        let e = est.estimate(&det, None);
        assert_eq!(e.method, Method::Thesis);
        let d = det.circle(Role::TL).unwrap().diameter_px;
        assert!((e.distance_m - 21.77 / d).abs() < 1e-12);
        let dx = det.center_px[0] - k().cx;
        assert!((e.bearing_deg - dx * 25.0 / 300.0).abs() < 1e-9);
        // A bad constant is refused with its key.
        let bad = ThesisModel {
            k_px_m: 0.0,
            bearing_table: None,
        };
        let err = PoseEstimator::new(CameraModel::pinhole(k()), 0.096, PoseModel::Thesis(bad))
            .unwrap_err();
        assert_eq!(err.key, "pose.k_px_m");
    }
}
