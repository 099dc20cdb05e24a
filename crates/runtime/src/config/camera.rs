//! `[camera]`: the frame size the intrinsics are for, the pinhole intrinsics and the radial
//! distortion; and `[marker]`, the printed marker's size.

use follower_detector::marker::DEFAULT_MARKER_SIZE_M;
use follower_detector::Intrinsics;
use follower_pose::CameraModel;

use super::reader::Section;

/// Default focal length, pixels (the thesis' calibration of the Pi camera at 640x480).
pub const DEFAULT_FOCAL_PX: f64 = 604.0;
/// Default frame width of `[camera]`.
pub const DEFAULT_WIDTH: usize = 640;
/// Default frame height of `[camera]`.
pub const DEFAULT_HEIGHT: usize = 480;
/// Largest frame side accepted in `[camera]`: the detector's own limit.
pub const MAX_SIDE: i64 = follower_detector::MAX_SIDE as i64;
/// Largest marker side accepted, metres.
pub const MAX_MARKER_SIZE_M: f64 = 10.0;

/// The camera of `[camera]`.
#[derive(Clone, Copy, Debug, PartialEq)]
pub struct CameraConfig {
    /// Frame width the intrinsics are for, pixels.
    pub width: usize,
    /// Frame height the intrinsics are for, pixels.
    pub height: usize,
    /// Pinhole intrinsics.
    pub intrinsics: Intrinsics,
    /// Radial distortion coefficients `k1`, `k2` (0 and 0: none).
    pub distortion: [f64; 2],
}

/// Reads `[camera]`.
pub(super) fn read(s: &mut Section<'_>) -> CameraConfig {
    let side = |s: &mut Section<'_>, key, default| {
        s.checked(
            key,
            |n: i64| (1..=MAX_SIDE).contains(&n),
            |n| format!("must be a whole number of pixels in 1..={MAX_SIDE}, got {n}"),
        )
        .map_or(default, |n| n as usize)
    };
    let width = side(s, "width", DEFAULT_WIDTH);
    let height = side(s, "height", DEFAULT_HEIGHT);
    let focal = |s: &mut Section<'_>, key| {
        s.checked(
            key,
            |f: f64| f.is_finite() && f > 0.0,
            |f| format!("must be a positive focal length in pixels, got {f}"),
        )
    };
    let fx = focal(s, "fx");
    let fy = focal(s, "fy");
    let principal = |s: &mut Section<'_>, key, size: usize, dim: &str| {
        let range = 0.0..=size as f64;
        s.checked(
            key,
            |c: f64| range.contains(&c),
            |c| format!("must lie in the frame, 0..={size} (camera.{dim}), got {c}"),
        )
        .unwrap_or(size as f64 / 2.0)
    };
    let cx = principal(s, "cx", width, "width");
    let cy = principal(s, "cy", height, "height");
    let coefficient = |s: &mut Section<'_>, key| {
        s.checked(key, f64::is_finite, |k| {
            format!("must be a finite number, got {k}")
        })
        .unwrap_or(0.0)
    };
    let k1 = coefficient(s, "k1");
    let k2 = coefficient(s, "k2");
    let intrinsics = Intrinsics {
        fx: fx.or(fy).unwrap_or(DEFAULT_FOCAL_PX),
        fy: fy.or(fx).unwrap_or(DEFAULT_FOCAL_PX),
        cx,
        cy,
    };
    // The pose crate's rules add whether the distortion folds the frame back (the other
    // values are checked above).
    if let Err(e) = CameraModel::new(intrinsics, k1, k2).validate(width, height) {
        if e.key == "camera.k1" || e.key == "camera.k2" {
            s.push([e]);
        }
    }
    CameraConfig {
        width,
        height,
        intrinsics,
        distortion: [k1, k2],
    }
}

/// Reads `[marker]`: the side of the marker's white square, metres.
pub(super) fn marker(s: &mut Section<'_>) -> f64 {
    s.checked(
        "size_m",
        |m: f64| m.is_finite() && m > 0.0 && m <= MAX_MARKER_SIZE_M,
        |m| format!("must be in metres, above 0 and at most {MAX_MARKER_SIZE_M}, got {m}"),
    )
    .unwrap_or(DEFAULT_MARKER_SIZE_M)
}

#[cfg(test)]
mod tests {
    use crate::config::tests::keys;
    use crate::config::Config;
    use follower_detector::Intrinsics;

    #[test]
    fn camera_values_and_defaults() {
        let c = Config::parse(
            "[camera]\nwidth = 1280\nheight = 720\nfx = 900\ncy = 300.5\nk1 = -0.21\nk2 = 0.05\n",
            "t",
        )
        .unwrap();
        let cam = c.camera.unwrap();
        assert_eq!((cam.width, cam.height), (1280, 720));
        // One focal length given sets both; the principal point defaults to the centre.
        assert_eq!(
            cam.intrinsics,
            Intrinsics {
                fx: 900.0,
                fy: 900.0,
                cx: 640.0,
                cy: 300.5
            }
        );
        assert_eq!(cam.distortion, [-0.21, 0.05]);
        assert_eq!(Config::parse("", "t").unwrap().camera, None);
    }

    #[test]
    fn camera_problems_name_their_key() {
        // A lens whose distortion folds the frame back, and a non-number.
        assert_eq!(
            keys("[camera]\nfx = 300\nfy = 300\nk1 = -0.9\n"),
            ["camera.k1"]
        );
        assert_eq!(keys("[camera]\nk2 = \"x\"\n"), ["camera.k2"]);
        assert_eq!(
            keys("[camera]\nwidth = 0\ncx = 700\nfx = -1\n"),
            ["camera.width", "camera.fx", "camera.cx"]
        );
        assert_eq!(keys("[marker]\nsize_m = 11\n"), ["marker.size_m"]);
    }
}
