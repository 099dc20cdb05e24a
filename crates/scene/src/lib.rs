//! # follower-scene
//!
//! The scene renderer: what the robot's camera sees of printed targets over a background,
//! with exact ground truth. Pure computation: no I/O, no clock, no global random state; every
//! frame is a function of its [`Scene`]. It depends only on `follower-core`, so the detector's
//! and the pose's own tests and benches render their frames with it; the closed-loop
//! simulator (`follower-sim`) draws its camera views with it too.
//!
//! A [`Scene`] is a [`Camera`], a [`Background`], zero or more [`PlacedTarget`]s (a
//! [`Target`] — the marker or a decoy — at a [`MarkerPose`] with a physical unit size), some
//! [`Effects`] and a seed. [`Scene::render`] turns it into a [`Rendered`] frame: an 8-bit
//! [`GrayImage`] plus one [`TargetTruth`] per target, computed from the geometry alone
//! (projected circle centres, the projected ellipses' equivalent diameters, range, bearing,
//! tilt, visibility). Everything is deterministic from the seed.
//!
//! One module per job:
//!
//! * [`camera`]: the pinhole camera (OpenCV pixel convention);
//! * [`pose`]: where a target is and how it is turned (the evaluation set's convention);
//! * [`target`]: paper and discs, in target units (the marker, its mirror image, decoys);
//! * [`background`]: flat, procedural clutter, foliage, a supplied photograph, or a dot
//!   pattern over one of them;
//! * [`pattern`]: dot lattices, perforated panels and polka dots on a plane in perspective;
//! * [`effects`]: lighting, blur, noise and exposure, applied in linear light;
//! * [`truth`]: exact projections (circle conics) and the truth records;
//! * [`render`]: rasterising targets by inverse homography with edge-only supersampling;
//! * [`image`]: the owned output image;
//! * [`truth_line`]: one line of a `truth.jsonl` file, the serde type `follower render`
//!   writes and `follower compare` and the tests read;
//! * [`alloc_count`]: a counting global allocator for the "allocates nothing per frame"
//!   tests of the detector and the pose.
//!
//! ```
//! use follower_scene::{Background, Effects, MarkerPose, Scene};
//! let scene = Scene::default()
//!     .with_background(Background::Clutter { density: 1.0 })
//!     .with_marker(MarkerPose::at(1.0, 10.0, 0.0).yaw(40.0), 0.096)
//!     .with_effects(Effects::none().motion_blur(3.0, 0.0))
//!     .with_seed(7);
//! let frame = scene.render();
//! assert_eq!((frame.image.width, frame.image.height), (640, 480));
//! let truth = frame.marker().expect("one marker");
//! assert!(truth.center_px[0] > 320.0 && truth.circles.iter().all(|c| c.visible));
//! ```

#![warn(missing_docs)]

pub mod alloc_count;
pub mod background;
pub mod camera;
pub mod effects;
pub mod image;
pub mod math;
pub mod pattern;
pub mod pose;
pub mod render;
pub mod target;
pub mod truth;
pub mod truth_line;

pub use background::{Background, RoundKind, RoundShape};
pub use camera::Camera;
pub use effects::{Effects, Gradient, LightSpot, MotionBlur, Shadow};
pub use image::GrayImage;
pub use pattern::{Lattice, Pattern};
pub use pose::MarkerPose;
pub use target::{Disc, Target, TargetKind, DEFAULT_INK, DEFAULT_PAPER};
pub use truth::{CircleTruth, Ellipse, TargetTruth};

/// A problem with a scene's settings: which value (`key`, a dotted path such as
/// `targets[0].pose.distance_m`) and what is wrong with it; the workspace's one
/// configuration-problem type.
pub use follower_core::ConfigIssue as SceneError;

/// A target placed in the scene: what, where, and how big.
#[derive(Clone, Debug, PartialEq)]
pub struct PlacedTarget {
    /// The paper and its discs.
    pub target: Target,
    /// Where its anchor is and how it is turned (at the start of the exposure).
    pub pose: MarkerPose,
    /// Length of one target unit in metres (the marker's side / 8: 0.012 for the 96 mm print).
    pub unit_m: f64,
    /// If set, the target moves linearly from `pose` to this pose during the exposure
    /// (object motion blur, rendered by averaging one instant per pixel of travel, up to 128); the truth is then taken
    /// at mid-exposure.
    pub motion_to: Option<MarkerPose>,
}

impl PlacedTarget {
    /// `target` at `pose`, one unit being `unit_m` metres.
    pub fn new(target: Target, pose: MarkerPose, unit_m: f64) -> Self {
        Self {
            target,
            pose,
            unit_m,
            motion_to: None,
        }
    }

    /// The genuine marker with side `side_m` metres at `pose`.
    pub fn marker(pose: MarkerPose, side_m: f64) -> Self {
        let target = Target::marker();
        let unit_m = target.unit_for_width(side_m);
        Self::new(target, pose, unit_m)
    }

    /// The same, moving to `end` during the exposure.
    pub fn moving_to(mut self, end: MarkerPose) -> Self {
        self.motion_to = Some(end);
        self
    }

    /// The pose at the middle of the exposure (the pose the truth describes).
    pub fn mid_pose(&self) -> MarkerPose {
        match &self.motion_to {
            Some(end) => self.pose.lerp(end, 0.5),
            None => self.pose,
        }
    }

    /// The homography from target units `(s, t, 1)` to homogeneous pixels for `pose`:
    /// `K [unit R e1 | unit R e2 | t - unit R (anchor, 0)]`.
    pub fn homography(&self, camera: &Camera, pose: &MarkerPose) -> math::Mat3 {
        let r = pose.rotation();
        let t = pose.translation();
        let u = self.unit_m;
        let [ax, ay] = self.target.anchor;
        let m = [
            [
                u * r[0][0],
                u * r[0][1],
                t[0] - u * (r[0][0] * ax + r[0][1] * ay),
            ],
            [
                u * r[1][0],
                u * r[1][1],
                t[1] - u * (r[1][0] * ax + r[1][1] * ay),
            ],
            [
                u * r[2][0],
                u * r[2][1],
                t[2] - u * (r[2][0] * ax + r[2][1] * ay),
            ],
        ];
        math::mul(&camera.matrix(), &m)
    }

    /// Camera-frame position (metres) of the target point `p` (units) at `pose`.
    pub fn point_m(&self, pose: &MarkerPose, p: [f64; 2]) -> [f64; 3] {
        let r = pose.rotation();
        let t = pose.translation();
        let local = [
            (p[0] - self.target.anchor[0]) * self.unit_m,
            (p[1] - self.target.anchor[1]) * self.unit_m,
            0.0,
        ];
        let q = math::mul_vec(&r, local);
        [t[0] + q[0], t[1] + q[1], t[2] + q[2]]
    }

    /// Checks the target, the pose(s) and the unit size.
    pub fn validate(&self) -> Result<(), SceneError> {
        self.target.validate()?;
        self.pose.validate()?;
        if let Some(end) = &self.motion_to {
            end.validate().map_err(|e| e.within("motion_to"))?;
        }
        if !(self.unit_m.is_finite() && self.unit_m > 0.0) {
            return Err(SceneError::new(
                "unit_m",
                format!("must be positive, got {}", self.unit_m),
            ));
        }
        Ok(())
    }
}

/// Everything needed to render one frame.
#[derive(Clone, Debug, PartialEq)]
pub struct Scene {
    /// The camera.
    pub camera: Camera,
    /// What is behind the targets.
    pub background: Background,
    /// The targets, drawn in order (later ones cover earlier ones).
    pub targets: Vec<PlacedTarget>,
    /// Lighting, blur, noise and exposure.
    pub effects: Effects,
    /// Seed of every random choice (background clutter, noise).
    pub seed: u64,
}

impl Default for Scene {
    /// The default camera, a flat mid-grey background (reflectance 0.5), no targets, no
    /// effects, seed 0.
    fn default() -> Self {
        Self::new(Camera::default())
    }
}

impl Scene {
    /// An empty scene seen by `camera` (flat 0.5 background, no effects, seed 0).
    pub fn new(camera: Camera) -> Self {
        Self {
            camera,
            background: Background::Flat(0.5),
            targets: Vec::new(),
            effects: Effects::none(),
            seed: 0,
        }
    }

    /// The same scene with another camera.
    pub fn with_camera(mut self, camera: Camera) -> Self {
        self.camera = camera;
        self
    }

    /// The same scene with another background.
    pub fn with_background(mut self, background: Background) -> Self {
        self.background = background;
        self
    }

    /// The same scene with one more target.
    pub fn with_target(mut self, target: PlacedTarget) -> Self {
        self.targets.push(target);
        self
    }

    /// The same scene with the genuine marker (side `side_m` metres) at `pose`.
    pub fn with_marker(self, pose: MarkerPose, side_m: f64) -> Self {
        self.with_target(PlacedTarget::marker(pose, side_m))
    }

    /// The same scene with other effects.
    pub fn with_effects(mut self, effects: Effects) -> Self {
        self.effects = effects;
        self
    }

    /// The same scene with another seed.
    pub fn with_seed(mut self, seed: u64) -> Self {
        self.seed = seed;
        self
    }

    /// Checks every setting; [`Scene::render`] never fails, but renders an invalid scene as
    /// best it can (an invalid camera gives an empty image, an invalid target is skipped).
    pub fn validate(&self) -> Result<(), SceneError> {
        self.camera.validate()?;
        self.background.validate()?;
        for (i, t) in self.targets.iter().enumerate() {
            t.validate()
                .map_err(|e| e.within(&format!("targets[{i}]")))?;
        }
        self.effects.validate()?;
        Ok(())
    }

    /// The ground truth of every target (in scene order), without rendering.
    pub fn truth(&self) -> Vec<TargetTruth> {
        truth::scene_truth(self)
    }

    /// The round shapes the background draws behind the targets (clutter only; see
    /// [`Background::round_shapes`]), in pixels of the frame: what labelling a circle
    /// detector's candidates needs besides the targets' truth.
    pub fn background_round_shapes(&self) -> Vec<RoundShape> {
        if self.camera.validate().is_err() {
            return Vec::new();
        }
        self.background
            .round_shapes(&self.camera, sub_seed(self.seed, 1))
    }

    /// Renders the frame and its ground truth.
    pub fn render(&self) -> Rendered {
        Rendered {
            image: render::render_image(self),
            truth: self.truth(),
        }
    }
}

/// A rendered frame and its ground truth.
#[derive(Clone, Debug, PartialEq)]
pub struct Rendered {
    /// The 8-bit grayscale frame.
    pub image: GrayImage,
    /// One record per target, in scene order (decoys included; see
    /// [`TargetTruth::genuine`]).
    pub truth: Vec<TargetTruth>,
}

impl Rendered {
    /// The truth of the first genuine marker, if any.
    pub fn marker(&self) -> Option<&TargetTruth> {
        self.truth.iter().find(|t| t.genuine)
    }
}

/// A 64-bit seed for sub-stream `stream` of `seed` (SplitMix64 finaliser).
pub fn sub_seed(seed: u64, stream: u64) -> u64 {
    let mut z = seed ^ stream.wrapping_mul(0x9E37_79B9_7F4A_7C15);
    z = z.wrapping_add(0x9E37_79B9_7F4A_7C15);
    z = (z ^ (z >> 30)).wrapping_mul(0xBF58_476D_1CE4_E5B9);
    z = (z ^ (z >> 27)).wrapping_mul(0x94D0_49BB_1331_11EB);
    z ^ (z >> 31)
}
