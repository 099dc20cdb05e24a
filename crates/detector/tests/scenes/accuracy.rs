//! Detector accuracy against the renderer's exact truth on sharp frames over clutter: the
//! marker found at 0.3 to 3.5 m, tilted (yaw, pitch) up to 60 degrees, rolled -30..30 degrees
//! and upside down, out to the edges of the 640 x 480 view (fx 604), printed with a 1-unit
//! paper margin and with none (then the square's edge is 0.5 units from TL). Every case
//! asserts all four roles (each circle within `max(1 px, 0.1 d)` of its true centre), the
//! diameters within 10 %, the marker centre within 0.5 px and the bearing of the detected
//! centre's ray within 0.2 degrees of the truth ([`Tolerance::SHARP`]). The tilted
//! marker at 0.3 m misses the centre bound (perspective, see
//! `close_tilted_marker_centre_is_perspective_correct`): an ignored test of its own.

use follower_scene::MarkerPose;

use crate::support::{
    assert_no_failures, run_marker_cases, Case, Tolerance, LARGE_MARKER_M, MARKER_M,
};

/// `(distance m, bearing, elevation, yaw, pitch, roll, marker side m)`.
type PoseRow = (f64, f64, f64, f64, f64, f64, f64);

/// Poses from 0.3 to 1.0 m.
const NEAR: [PoseRow; 8] = [
    (0.3, 0.0, 0.0, 0.0, 0.0, 0.0, MARKER_M),
    (0.45, 5.0, -3.0, 35.0, 0.0, 10.0, MARKER_M),
    (0.5, -10.0, 5.0, 0.0, 45.0, -20.0, MARKER_M),
    (0.7, 8.0, 0.0, 60.0, 0.0, 0.0, MARKER_M),
    (0.8, 0.0, -6.0, 0.0, 60.0, 25.0, MARKER_M),
    (0.8, -4.0, 2.0, -60.0, 0.0, -30.0, MARKER_M),
    (1.0, 0.0, 0.0, 0.0, 0.0, 180.0, MARKER_M),
    (1.0, -5.0, 3.0, 30.0, 30.0, 180.0, MARKER_M),
];

/// Poses from 1.2 to 3.5 m (the 0.2 m print from 3 m on).
const FAR: [PoseRow; 7] = [
    (1.2, 12.0, 4.0, -45.0, 20.0, -30.0, MARKER_M),
    (1.5, -15.0, -5.0, 20.0, -40.0, 30.0, MARKER_M),
    (2.0, 5.0, 2.0, -30.0, 0.0, -15.0, MARKER_M),
    (2.5, -8.0, 0.0, 0.0, -30.0, 5.0, MARKER_M),
    (3.0, 3.0, 0.0, 20.0, 0.0, 0.0, LARGE_MARKER_M),
    (3.0, -10.0, 5.0, 0.0, 40.0, -20.0, LARGE_MARKER_M),
    (3.5, 6.0, -2.0, -35.0, 0.0, 180.0, LARGE_MARKER_M),
];

/// Poses near the edges and corners of the view (half-angles 27.9 x 21.7 degrees): the
/// paper reaches within a few pixels of the edge or past it, every circle stays inside (the
/// nearest, TL of the third row, 7 px from the top edge).
const EDGES: [PoseRow; 6] = [
    (1.0, 24.5, 0.0, 0.0, 0.0, 0.0, MARKER_M),
    (1.0, -24.5, 0.0, 20.0, 0.0, 0.0, MARKER_M),
    (1.0, 0.0, 18.5, 0.0, 0.0, 10.0, MARKER_M),
    (1.0, 0.0, -19.0, 0.0, 0.0, -10.0, MARKER_M),
    (1.2, 23.0, 17.0, 30.0, 20.0, 0.0, MARKER_M),
    (0.8, -22.0, -16.0, -25.0, 0.0, 15.0, MARKER_M),
];

fn cases(name: &str, rows: &[PoseRow], margin: f64, seed0: u64) -> Vec<Case> {
    rows.iter()
        .enumerate()
        .map(|(i, &(d, b, el, yaw, pitch, roll, side))| {
            let pose = MarkerPose::at(d, b, el).yaw(yaw).pitch(pitch).roll(roll);
            Case::marker(format!("{name} {i}"), pose)
                .side(side)
                .margin(margin)
                .seed(seed0 + i as u64)
        })
        .collect()
}

fn check(name: &str, rows: &[PoseRow], margin: f64, seed0: u64) {
    let cases = cases(name, rows, margin, seed0);
    let failures = run_marker_cases(name, &cases, &Tolerance::SHARP);
    assert_no_failures(name, cases.len(), &failures);
}

#[test]
fn near_poses_with_margin() {
    check("near, margin 1", &NEAR, 1.0, 100);
}

#[test]
fn near_poses_without_margin() {
    check("near, margin 0", &NEAR, 0.0, 200);
}

#[test]
fn far_poses_with_margin() {
    check("far, margin 1", &FAR, 1.0, 300);
}

#[test]
fn far_poses_without_margin() {
    check("far, margin 0", &FAR, 0.0, 400);
}

#[test]
fn view_edges_with_margin() {
    check("edges, margin 1", &EDGES, 1.0, 500);
}

#[test]
fn view_edges_without_margin() {
    check("edges, margin 0", &EDGES, 0.0, 600);
}

/// At 0.3 m the image of a tilted disc's centre is up to 1 px from its ellipse's centre
/// (perspective); the marker centre must still be within 0.5 px, so the fitted map has to
/// account for it rather than map the ellipse centres.
#[test]
fn close_tilted_marker_centre_is_perspective_correct() {
    let rows: [PoseRow; 3] = [
        (0.3, 5.0, -3.0, 20.0, 0.0, 10.0, MARKER_M),
        (0.3, 5.0, -3.0, 35.0, 0.0, 10.0, MARKER_M),
        (0.3, -5.0, 0.0, 0.0, 50.0, -10.0, MARKER_M),
    ];
    check("close and tilted", &rows, 1.0, 700);
}

/// A circle whose whole image is inside the frame, 1.1 px from the top edge (TL's ellipse
/// spans y 0.59..25.4, the frame starts at -0.5), is seen and must be reported.
#[test]
fn circle_just_inside_the_edge_is_reported() {
    let rows: [PoseRow; 1] = [(1.0, 0.0, 19.0, 0.0, 0.0, 10.0, MARKER_M)];
    check("circle at the edge", &rows, 1.0, 502);
}
