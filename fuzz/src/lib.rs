//! Shared parts of `follower`'s fuzz targets (docs/testing.md): a reader that turns the
//! fuzzer's bytes into the few numbers a target needs, the detector settings the targets
//! choose among, and the rendered frames (from `follower-scene`) that the detector, step and
//! classifier targets start from, rendered once per process.

use std::sync::OnceLock;

use follower_detector::classifier::Classifier;
use follower_detector::{Backend, DetectorConfig, ShapeMode, ThresholdMode};
use follower_runtime::pipeline::Perception;
use follower_runtime::settings::{load_classifier, Settings};
use follower_scene::{Background, Camera, MarkerPose, Scene};

/// Reads numbers from the front of the fuzzer's input; past its end every read gives 0, so
/// any input is usable.
pub struct Bytes<'a> {
    data: &'a [u8],
}

impl<'a> Bytes<'a> {
    /// A reader over `data`.
    pub fn new(data: &'a [u8]) -> Self {
        Self { data }
    }

    /// The next byte (0 past the end).
    pub fn u8(&mut self) -> u8 {
        match self.data.split_first() {
            Some((&b, rest)) => {
                self.data = rest;
                b
            }
            None => 0,
        }
    }

    /// The next two bytes, little-endian.
    pub fn u16(&mut self) -> u16 {
        u16::from_le_bytes([self.u8(), self.u8()])
    }

    /// The next four bytes, little-endian.
    pub fn u32(&mut self) -> u32 {
        u32::from_le_bytes([self.u8(), self.u8(), self.u8(), self.u8()])
    }

    /// The next eight bytes, little-endian.
    pub fn u64(&mut self) -> u64 {
        u64::from(self.u32()) | (u64::from(self.u32()) << 32)
    }

    /// The next `n` bytes (fewer at the end).
    pub fn take(&mut self, n: usize) -> &'a [u8] {
        let (head, rest) = self.data.split_at(n.min(self.data.len()));
        self.data = rest;
        head
    }

    /// Everything not read yet.
    pub fn rest(&mut self) -> &'a [u8] {
        std::mem::take(&mut self.data)
    }
}

/// Detector settings from one flags byte and one tuning byte: the backend (connected
/// components or Hough), the threshold, the shape filter, the opening, two-circle markers and
/// the tile size; every combination is a valid configuration.
pub fn detector_config(flags: u8, tuning: u8) -> DetectorConfig {
    let mut c = if flags & 0x04 != 0 {
        DetectorConfig::seed()
    } else {
        DetectorConfig::default()
    };
    c.backend = if flags & 0x01 != 0 {
        Backend::Hough
    } else {
        Backend::ConnectedComponents
    };
    if flags & 0x08 != 0 {
        c.threshold = match c.threshold {
            ThresholdMode::Otsu => ThresholdMode::Adaptive,
            ThresholdMode::Adaptive => ThresholdMode::Otsu,
        };
    }
    if flags & 0x10 != 0 {
        c.shape = match c.shape {
            ShapeMode::Ellipse => ShapeMode::BoundingBox,
            ShapeMode::BoundingBox => ShapeMode::Ellipse,
        };
    }
    c.opening = flags & 0x20 == 0;
    c.allow_two_circles = flags & 0x40 == 0;
    c.tile_size = [4, 8, 16, 64][usize::from(tuning & 3)];
    c.min_contrast = tuning & 0xF0;
    c.min_diameter_px = [2.0, 3.0, 5.0, 12.0][usize::from((tuning >> 2) & 3)];
    c
}

/// Whether the flags byte of [`detector_config`] asks for the classifier (bit 1).
pub fn wants_classifier(flags: u8) -> bool {
    flags & 0x02 != 0
}

/// The classifier of the model built into the binary (`config/circle-classifier.bin`).
pub fn builtin_classifier() -> &'static Classifier {
    static CLASSIFIER: OnceLock<Classifier> = OnceLock::new();
    CLASSIFIER.get_or_init(|| match load_classifier(None) {
        Ok(c) => c,
        Err(e) => panic!("the built-in classifier model does not load: {e}"),
    })
}

/// The default settings (no configuration file), as `follower step` and `run` start from.
pub fn default_settings() -> &'static Settings {
    static SETTINGS: OnceLock<Settings> = OnceLock::new();
    SETTINGS.get_or_init(|| match Settings::from_config(None) {
        Ok(s) => s,
        Err(e) => panic!("the default settings do not build: {e}"),
    })
}

/// One rendered frame and where its marker is.
pub struct RenderedFrame {
    /// Width, pixels.
    pub width: usize,
    /// Height, pixels.
    pub height: usize,
    /// The grey levels, row by row.
    pub data: Vec<u8>,
    /// The marker's centre in the frame, pixels.
    pub center: [f64; 2],
}

/// Width and height of [`rendered_frames`]: small, so that the detector targets run
/// thousands of frames a second.
pub const RENDER_SIZE: (usize, usize) = (64, 48);

/// The scenes of [`rendered_frames`]: (distance m, bearing, elevation, yaw, roll, background).
const SCENES: [(f64, f64, f64, f64, f64, u8); 8] = [
    (0.22, 0.0, 0.0, 0.0, 0.0, 0),
    (0.3, 10.0, -5.0, 30.0, 20.0, 1),
    (0.5, -12.0, 4.0, -50.0, 100.0, 1),
    (0.2, 0.0, 0.0, 20.0, 190.0, 2),
    (0.28, 24.0, 0.0, 0.0, 45.0, 1),
    (0.6, 0.0, 8.0, 10.0, 0.0, 0),
    (0.25, -26.0, -18.0, 60.0, 300.0, 2),
    (0.33, 5.0, 0.0, 0.0, 0.0, 3),
];

/// Eight 64 x 48 frames of the 96 mm marker at different distances, bearings, tilts and
/// rolls over flat paper, clutter and foliage, some cut by the frame's edge; rendered once.
pub fn rendered_frames() -> &'static [RenderedFrame] {
    static FRAMES: OnceLock<Vec<RenderedFrame>> = OnceLock::new();
    FRAMES.get_or_init(|| {
        SCENES
            .iter()
            .enumerate()
            .map(|(i, &(d, bearing, elev, yaw, roll, bg))| {
                render(RENDER_SIZE, i as u64, [d, bearing, elev, yaw, roll], bg)
            })
            .collect()
    })
}

/// Renders a `size` frame (focal length 151 px per 160 px of width) of the 96 mm marker at
/// `[distance m, bearing, elevation, yaw, roll]` (degrees) over background 0 (flat paper),
/// 1 (clutter), 2 (foliage) or 3 (dense clutter), from `seed`; the scenes of
/// [`rendered_frames`] and of the seed generator (`examples/seeds.rs`).
pub fn render(size: (usize, usize), seed: u64, pose: [f64; 5], background: u8) -> RenderedFrame {
    let (w, h) = size;
    let [distance_m, bearing_deg, elevation_deg, yaw_deg, roll_deg] = pose;
    let background = match background {
        0 => Background::Flat(0.8),
        1 => Background::Clutter { density: 1.0 },
        2 => Background::Foliage { leaf_px: 12.0 },
        _ => Background::Clutter { density: 3.0 },
    };
    let scene = Scene::default()
        .with_camera(Camera::new(w, h, 151.0 * w as f64 / 160.0))
        .with_background(background)
        .with_marker(
            MarkerPose::at(distance_m, bearing_deg, elevation_deg)
                .yaw(yaw_deg)
                .roll(roll_deg),
            0.096,
        )
        .with_seed(seed);
    let frame = scene.render();
    let center = frame
        .marker()
        .map_or([w as f64 / 2.0, h as f64 / 2.0], |t| t.center_px);
    RenderedFrame {
        width: frame.image.width,
        height: frame.image.height,
        data: frame.image.data,
        center,
    }
}

/// A directory of this process for the recording targets' files (under `/dev/shm` when it
/// exists, the system's temporary directory otherwise), made on first use and reused.
pub fn scratch_dir(name: &str) -> std::path::PathBuf {
    let base = if std::path::Path::new("/dev/shm").is_dir() {
        std::path::PathBuf::from("/dev/shm")
    } else {
        std::env::temp_dir()
    };
    let dir = base.join(format!("follower-fuzz-{name}-{}", std::process::id()));
    if let Err(e) = std::fs::create_dir_all(&dir) {
        panic!("cannot make the scratch directory {}: {e}", dir.display());
    }
    dir
}

/// The daemon's perception for the detector configuration `flags` and `tuning` pick
/// ([`detector_config`], [`wants_classifier`]) on the default settings; `None` where those
/// settings are refused.
pub fn perception(flags: u8, tuning: u8) -> Option<Perception> {
    let mut setup = default_settings().clone();
    setup.detector = detector_config(flags, tuning);
    setup.classifier = wants_classifier(flags).then(|| builtin_classifier().clone());
    Perception::new(&setup).ok()
}
