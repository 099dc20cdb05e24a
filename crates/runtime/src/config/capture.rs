//! `[capture]`: what is asked of a live camera (`follower record`, `follower run`).

use super::camera::{DEFAULT_HEIGHT, DEFAULT_WIDTH, MAX_SIDE};
use super::reader::Section;

/// The capture settings of `[capture]`.
#[derive(Clone, Copy, Debug, PartialEq)]
pub struct CaptureConfig {
    /// Frame width asked of the camera, pixels.
    pub width: usize,
    /// Frame height asked of the camera, pixels.
    pub height: usize,
    /// Frame rate asked of the camera.
    pub fps: f64,
    /// Bytes per Y row of the Pi camera's YUV420 stream; `None`: the width rounded up to 64.
    pub picam_stride: Option<usize>,
    /// First reconnection delay, milliseconds.
    pub retry_initial_ms: u64,
    /// Longest reconnection delay, milliseconds.
    pub retry_max_ms: u64,
}

impl Default for CaptureConfig {
    fn default() -> Self {
        Self {
            width: DEFAULT_WIDTH,
            height: DEFAULT_HEIGHT,
            fps: 30.0,
            picam_stride: None,
            retry_initial_ms: 100,
            retry_max_ms: 5000,
        }
    }
}

/// An integer of `key` in `range`, `what` saying what it counts.
fn int(
    s: &mut Section<'_>,
    key: &'static str,
    range: std::ops::RangeInclusive<i64>,
    what: &str,
) -> Option<i64> {
    s.checked(
        key,
        |n| range.contains(&n),
        |n| {
            format!(
                "must be {what} in {}..={}, got {n}",
                range.start(),
                range.end()
            )
        },
    )
}

/// Reads `[capture]`.
pub(super) fn read(s: &mut Section<'_>) -> CaptureConfig {
    let d = CaptureConfig::default();
    let width = int(s, "width", 1..=MAX_SIDE, "a number of pixels");
    let height = int(s, "height", 1..=MAX_SIDE, "a number of pixels");
    let fps = s.checked(
        "fps",
        |f: f64| f.is_finite() && f > 0.0 && f <= 1000.0,
        |f| format!("must be frames per second in (0, 1000], got {f}"),
    );
    let stride = int(
        s,
        "picam_stride",
        0..=4 * MAX_SIDE,
        "a number of bytes (0: width rounded up to 64)",
    );
    let initial = int(s, "retry_initial_ms", 1..=60_000, "milliseconds");
    let max = int(s, "retry_max_ms", 1..=600_000, "milliseconds");
    let c = CaptureConfig {
        width: width.map_or(d.width, |n| n as usize),
        height: height.map_or(d.height, |n| n as usize),
        fps: fps.unwrap_or(d.fps),
        picam_stride: stride.filter(|&n| n > 0).map(|n| n as usize),
        retry_initial_ms: initial.map_or(d.retry_initial_ms, |n| n as u64),
        retry_max_ms: max.map_or(d.retry_max_ms, |n| n as u64),
    };
    if c.picam_stride.is_some_and(|n| n < c.width) {
        s.issue(
            "picam_stride",
            format!("must be 0 or at least capture.width ({})", c.width),
        );
    }
    if c.retry_max_ms < c.retry_initial_ms {
        s.issue(
            "retry_max_ms",
            format!(
                "must not be below capture.retry_initial_ms ({})",
                c.retry_initial_ms
            ),
        );
    }
    c
}

#[cfg(test)]
mod tests {
    use super::*;
    use crate::config::tests::keys;
    use crate::config::Config;

    #[test]
    fn capture_section_maps_and_reports_every_problem() {
        let c = Config::parse(
            "[capture]\nwidth = 500\nheight = 376\nfps = 15\npicam_stride = 512\nretry_initial_ms = 50\nretry_max_ms = 800\n",
            "t",
        )
        .unwrap();
        assert_eq!(
            c.capture,
            CaptureConfig {
                width: 500,
                height: 376,
                fps: 15.0,
                picam_stride: Some(512),
                retry_initial_ms: 50,
                retry_max_ms: 800,
            }
        );
        assert_eq!(
            Config::parse("[capture]\npicam_stride = 0\n", "t")
                .unwrap()
                .capture
                .picam_stride,
            None
        );
        assert_eq!(
            keys("[capture]\nwidth = 0\nfps = -1\npicam_stride = 100\nretry_initial_ms = 900\nretry_max_ms = 10\nexposure = 3\n"),
            [
                "capture.exposure",
                "capture.width",
                "capture.fps",
                "capture.picam_stride",
                "capture.retry_max_ms"
            ]
        );
    }
}
