//! The Hough backend on rendered scenes: its candidates land on the renderer's circles, and
//! recognition on them finds the marker.
//!
//! The scenes: the 96 mm marker at 0.5 to 2 m, turned (yaw) by 0 to 50 degrees and rolled,
//! over clutter, sharp or with 3 to 5 px of motion blur. The golden value of each circle is
//! the centre of its projected ellipse, from the renderer's geometry (`CircleTruth::ellipse`),
//! which is what a circle finder can see. It differs from the projection of the circle's own
//! centre by a perspective offset that grows with tilt and nearness: at these poses it reaches
//! 0.36 px (TL at 0.5 m, yaw 50 degrees), so the test bounds it (0.4 px) and also checks the
//! nearest candidate against the projected centre, with the 0.5 px bound as well. Motion blur
//! is symmetric, so it moves no centre.

use follower_detector::{Backend, Detector, DetectorConfig};
use follower_scene::{Effects, MarkerPose};

use crate::support::{dist, Case};

/// Largest distance, pixels, from a visible circle's true centre to the nearest candidate.
const CENTER_PX: f64 = 0.5;

/// A detector with the Hough backend and otherwise default settings.
fn hough() -> Detector {
    Detector::new(DetectorConfig {
        backend: Backend::Hough,
        ..DetectorConfig::default()
    })
    .expect("the Hough config is valid")
}

/// Marker scenes at several distances and tilts, some blurred.
fn cases() -> Vec<Case> {
    let mut cases = Vec::new();
    let mut seed = 500;
    for (d, bearing) in [(0.5, -10.0), (0.8, 8.0), (1.2, -4.0), (2.0, 12.0)] {
        for (yaw, roll) in [(0.0, 0.0), (25.0, 15.0), (40.0, -30.0), (50.0, 60.0)] {
            for blur in [None, Some((4.0, 35.0))] {
                seed += 1;
                let pose = MarkerPose::at(d, bearing, 2.0).yaw(yaw).roll(roll);
                let mut c = Case::marker(format!("{d} m yaw {yaw}"), pose).seed(seed);
                if let Some((len, angle)) = blur {
                    c = c.effects(Effects::none().motion_blur(len, angle));
                    c.name.push_str(" blur");
                }
                cases.push(c);
            }
        }
    }
    cases
}

#[test]
fn hough_candidates_recover_every_visible_circle_within_half_a_pixel() {
    let mut det = hough();
    let (mut worst, mut worst_projected, mut worst_offset, mut n) = (0.0f64, 0.0f64, 0.0f64, 0);
    let mut failures = Vec::new();
    for case in cases() {
        let frame = case.scene().render();
        det.detect(&frame.image.view());
        let cands = det.candidates();
        for c in frame.truth[0].circles.iter().filter(|c| c.visible) {
            let e = c.ellipse.expect("a visible circle has an ellipse");
            worst_offset = worst_offset.max(dist(e.center, c.center_px));
            let nearest = |p: [f64; 2]| {
                cands
                    .iter()
                    .map(|k| dist(k.center, p))
                    .fold(f64::INFINITY, f64::min)
            };
            let (err, projected) = (nearest(e.center), nearest(c.center_px));
            n += 1;
            if err < CENTER_PX && projected < CENTER_PX {
                worst = worst.max(err);
                worst_projected = worst_projected.max(projected);
            } else {
                failures.push(format!(
                    "{} {:?}: nearest candidates {err:.2} px from the ellipse centre {:?}, \
                     {projected:.2} px from the projected centre (d {:.1})",
                    case.describe(),
                    c.role,
                    e.center,
                    c.diameter_px
                ));
            }
        }
    }
    println!(
        "{n} circles; worst centre error {worst:.3} px (ellipse centre), {worst_projected:.3} px \
         (projected centre); ellipse vs projected centre at most {worst_offset:.3} px"
    );
    assert!(n >= 100, "only {n} visible circles");
    assert!(worst_offset < 0.4, "perspective offset {worst_offset}");
    assert!(failures.is_empty(), "{}", failures.join("\n"));
}

#[test]
fn hough_recognition_finds_the_marker() {
    let mut det = hough();
    let mut failures = Vec::new();
    let cases = cases();
    for case in &cases {
        let frame = case.scene().render();
        let truth = &frame.truth[0];
        match det.detect(&frame.image.view()) {
            Some(m) if dist(m.center_px, truth.center_px) < 1.5 && m.count() == 4 => {}
            other => failures.push(format!(
                "{}: {:?} (true centre {:?})",
                case.describe(),
                other.map(|m| (m.center_px, m.count())),
                truth.center_px
            )),
        }
    }
    assert!(
        failures.is_empty(),
        "{} of {}:\n{}",
        failures.len(),
        cases.len(),
        failures.join("\n")
    );
}
