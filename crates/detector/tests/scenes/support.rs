//! Shared helpers of the detector's scene tests: scenes rendered by `follower-scene` with
//! exact ground truth, the detector run on them, and comparisons of a
//! detection with the truth that report every failure with its scene, so that one run shows
//! every pose that went wrong.

use std::fmt::Write as _;

use follower_detector::filter::Candidate;
use follower_detector::{Detection, Detector, DetectorConfig, Role};
use follower_scene::{
    Background, Camera, Effects, MarkerPose, PlacedTarget, Rendered, Scene, Target, TargetTruth,
};

/// Side of the default printed marker, metres (12 mm unit).
pub const MARKER_M: f64 = 0.096;

/// Side of the large print used from 3 m on, metres (25 mm unit).
pub const LARGE_MARKER_M: f64 = 0.2;

/// One scene to render: a target at a pose over clutter, with effects and a seed.
#[derive(Clone, Debug)]
pub struct Case {
    /// Short name for failure messages.
    pub name: String,
    /// What is printed (the marker, its mirror image or a decoy), margins included.
    pub target: Target,
    /// Where it is.
    pub pose: MarkerPose,
    /// One target unit, metres.
    pub unit_m: f64,
    /// Clutter density of the background.
    pub density: f64,
    /// Degradations.
    pub effects: Effects,
    /// Scene seed (clutter and noise).
    pub seed: u64,
}

impl Case {
    /// The genuine 96 mm marker with a 1-unit paper margin at `pose`, over clutter of density
    /// 1, sharp, seed 1.
    pub fn marker(name: impl Into<String>, pose: MarkerPose) -> Self {
        Self::target(name, Target::marker().with_margin(1.0), pose)
    }

    /// `target` at `pose`, one unit being 12 mm (the 96 mm marker's), over clutter of
    /// density 1, sharp, seed 1.
    pub fn target(name: impl Into<String>, target: Target, pose: MarkerPose) -> Self {
        Self {
            name: name.into(),
            target,
            pose,
            unit_m: MARKER_M / 8.0,
            density: 1.0,
            effects: Effects::none(),
            seed: 1,
        }
    }

    /// The same case with a marker of side `side_m` (one unit is `side_m / 8`).
    pub fn side(mut self, side_m: f64) -> Self {
        self.unit_m = side_m / 8.0;
        self
    }

    /// The same case with `units` of paper margin on every side.
    pub fn margin(mut self, units: f64) -> Self {
        self.target = self.target.with_margin(units);
        self
    }

    /// The same case over clutter of `density`.
    pub fn density(mut self, density: f64) -> Self {
        self.density = density;
        self
    }

    /// The same case with `effects`.
    pub fn effects(mut self, effects: Effects) -> Self {
        self.effects = effects;
        self
    }

    /// The same case with `seed`.
    pub fn seed(mut self, seed: u64) -> Self {
        self.seed = seed;
        self
    }

    /// The scene (default 640 x 480 camera, fx = fy = 604).
    pub fn scene(&self) -> Scene {
        Scene::default()
            .with_background(Background::Clutter {
                density: self.density,
            })
            .with_target(PlacedTarget::new(
                self.target.clone(),
                self.pose,
                self.unit_m,
            ))
            .with_effects(self.effects)
            .with_seed(self.seed)
    }

    /// Everything that defines the scene, for failure messages.
    pub fn describe(&self) -> String {
        let p = &self.pose;
        let mut s = format!(
            "[{}] {:?} side {:.3} m margin {:?} at d {} m bearing {} elev {} yaw {} pitch {} \
             roll {}, clutter {}, seed {}",
            self.name,
            self.target.kind,
            self.unit_m * self.target.size[0],
            self.target.margin,
            p.distance_m,
            p.bearing_deg,
            p.elevation_deg,
            p.yaw_deg,
            p.pitch_deg,
            p.roll_deg,
            self.density,
            self.seed
        );
        if self.effects != Effects::none() {
            let _ = write!(s, ", effects {}", describe_effects(&self.effects));
        }
        s
    }
}

/// The effects that differ from [`Effects::none`], compactly.
pub fn describe_effects(e: &Effects) -> String {
    let n = Effects::none();
    let mut parts = Vec::new();
    if let Some(m) = e.motion_blur {
        parts.push(format!("motion_blur({}, {})", m.length_px, m.angle_deg));
    }
    let scalars = [
        ("defocus", e.defocus_radius_px, n.defocus_radius_px),
        ("noise", e.noise_sigma, n.noise_sigma),
        ("shot_noise", e.noise_shot, n.noise_shot),
        ("gain", e.gain, n.gain),
        ("offset", e.offset, n.offset),
        ("contrast", e.contrast, n.contrast),
        ("vignetting", e.vignetting, n.vignetting),
        ("sharpen", e.sharpen, n.sharpen),
    ];
    for (name, v, default) in scalars {
        if v != default {
            parts.push(format!("{name}({v})"));
        }
    }
    if let Some(g) = e.gradient {
        parts.push(format!("gradient({}, {})", g.amplitude, g.angle_deg));
    }
    if let Some(s) = e.shadow {
        parts.push(format!(
            "shadow({:?}, {}, {}, {})",
            s.point_px, s.angle_deg, s.factor, s.penumbra_px
        ));
    }
    if let Some(s) = e.spot {
        parts.push(format!(
            "spot({:?}, {}, {})",
            s.center_px, s.radius_px, s.amplitude
        ));
    }
    parts.join(".")
}

/// A detector with the default settings.
pub fn detector() -> Detector {
    Detector::new(DetectorConfig::default()).expect("the default config is valid")
}

/// Runs a fresh default detector on `frame`; also returns its candidates.
pub fn detect(frame: &Rendered) -> (Option<Detection>, Vec<Candidate>) {
    let mut d = detector();
    let det = d.detect(&frame.image.view());
    (det, d.candidates().to_vec())
}

/// The pose whose anchor (the marker's centre) projects to pixel (`u`, `v`) of the default
/// camera at `distance_m`, facing the camera; from the pose convention of
/// `follower_scene::pose`: `u = cx + fx tan(b)`, `v = cy - fy tan(el) / cos(b)`.
pub fn pose_at_pixel(distance_m: f64, u: f64, v: f64) -> MarkerPose {
    MarkerPose::at_pixel(&Camera::default(), distance_m, u, v)
}

/// Bearing of the default camera's ray through pixel `px`, degrees, positive to the right:
/// `atan((u - cx) / fx)`. The camera is a pinhole, so for the marker centre's projection this
/// is exactly the truth's `atan2(X, Z)` of the marker centre.
pub fn ray_bearing_deg(px: [f64; 2]) -> f64 {
    let cam = Camera::default();
    ((px[0] - cam.cx) / cam.fx).atan().to_degrees()
}

/// Pixel distance.
pub fn dist(a: [f64; 2], b: [f64; 2]) -> f64 {
    (a[0] - b[0]).hypot(a[1] - b[1])
}

/// How close a detection must be to the truth.
#[derive(Clone, Copy, Debug)]
pub struct Tolerance {
    /// Largest marker-centre error, pixels.
    pub center_px: f64,
    /// Largest circle-centre error is `max(circle_px, circle_frac * true diameter)`.
    pub circle_px: f64,
    /// See `circle_px`.
    pub circle_frac: f64,
    /// Largest relative error of a circle's equivalent diameter.
    pub diameter_frac: f64,
    /// Largest error of the bearing of the detected centre's ray, degrees (`None`: not
    /// checked).
    pub bearing_deg: Option<f64>,
}

impl Tolerance {
    /// Sharp frames: centre 0.5 px, circles `max(1 px, 0.1 d)`, diameters 10 %, bearing
    /// 0.2 degrees.
    pub const SHARP: Tolerance = Tolerance {
        center_px: 0.5,
        circle_px: 1.0,
        circle_frac: 0.1,
        diameter_frac: 0.1,
        bearing_deg: Some(0.2),
    };
}

/// What a comparison measured, for summaries.
#[derive(Clone, Copy, Debug, Default)]
pub struct Measured {
    /// Marker-centre error, pixels.
    pub center_err_px: f64,
    /// Worst circle-centre error, pixels.
    pub circle_err_px: f64,
    /// Worst relative diameter error.
    pub diameter_err: f64,
    /// Bearing error, degrees.
    pub bearing_err_deg: f64,
}

/// The truth of the scene's only target.
pub fn truth(frame: &Rendered) -> &TargetTruth {
    frame.truth.first().expect("one target in the scene")
}

/// The roles the truth shows fully inside the image.
pub fn visible_roles(t: &TargetTruth) -> Vec<Role> {
    t.circles
        .iter()
        .filter(|c| c.visible)
        .filter_map(|c| c.role)
        .collect()
}

/// Compares `det` with the truth of `frame` (rendered from `case`): found, exactly the
/// fully visible circles seen, each in its true role (centre within tolerance of that
/// role's true centre), diameters, marker centre and bearing. `Err` says everything that
/// was wrong and what the detector returned.
pub fn check_marker(
    case: &Case,
    frame: &Rendered,
    det: Option<&Detection>,
    cands: &[Candidate],
    tol: &Tolerance,
) -> Result<Measured, String> {
    let t = truth(frame);
    let Some(det) = det else {
        let missing = discs_missing_from_candidates(frame, cands, 0.0);
        let seen = if missing.is_empty() {
            "every visible circle is among them".to_string()
        } else {
            format!("missing: {}", missing.join(", "))
        };
        return Err(format!(
            "{}: not found ({} candidates; {seen})",
            case.describe(),
            cands.len()
        ));
    };
    let mut problems = Vec::new();
    let mut m = Measured {
        center_err_px: dist(det.center_px, t.center_px),
        ..Measured::default()
    };
    if m.center_err_px > tol.center_px {
        problems.push(format!(
            "centre {:.2?} vs true {:.2?}: error {:.3} px > {}",
            det.center_px, t.center_px, m.center_err_px, tol.center_px
        ));
    }
    for ct in &t.circles {
        let role = ct.role.expect("the genuine marker's circles have roles");
        let got = det.circle(role);
        match (ct.visible, got) {
            (true, None) => problems.push(format!("{role} (visible) not reported")),
            (false, Some(o)) => problems.push(format!(
                "{role} reported at {:.2?} but it is not fully in the image",
                o.center
            )),
            (false, None) => {}
            (true, Some(o)) => {
                let e = dist(o.center, ct.center_px);
                let allowed = tol.circle_px.max(tol.circle_frac * ct.diameter_px);
                m.circle_err_px = m.circle_err_px.max(e);
                if e > allowed {
                    // Name the role whose true centre it is nearest, if another.
                    let nearest = t
                        .circles
                        .iter()
                        .min_by(|a, b| {
                            dist(o.center, a.center_px).total_cmp(&dist(o.center, b.center_px))
                        })
                        .and_then(|c| c.role);
                    problems.push(format!(
                        "{role} at {:.2?} vs true {:.2?}: error {e:.2} px > {allowed:.2} \
                         (nearest true circle: {nearest:?})",
                        o.center, ct.center_px
                    ));
                }
                let de = (o.diameter_px - ct.diameter_px).abs() / ct.diameter_px;
                m.diameter_err = m.diameter_err.max(de);
                if de > tol.diameter_frac {
                    problems.push(format!(
                        "{role} diameter {:.2} vs true {:.2}: {:.1} % > {} %",
                        o.diameter_px,
                        ct.diameter_px,
                        100.0 * de,
                        100.0 * tol.diameter_frac
                    ));
                }
            }
        }
    }
    if let Some(max_b) = tol.bearing_deg {
        let bearing_deg = ray_bearing_deg(det.center_px);
        m.bearing_err_deg = (bearing_deg - t.bearing_deg).abs();
        if m.bearing_err_deg > max_b {
            problems.push(format!(
                "bearing {bearing_deg:.3} vs true {:.3} deg: error {:.3} > {max_b}",
                t.bearing_deg, m.bearing_err_deg
            ));
        }
    }
    if problems.is_empty() {
        Ok(m)
    } else {
        Err(format!(
            "{}:\n    {}\n    detector returned: {}",
            case.describe(),
            problems.join("\n    "),
            describe_detection(det)
        ))
    }
}

/// A detection, compactly.
pub fn describe_detection(det: &Detection) -> String {
    let mut s = format!(
        "{:?} centre {:.2?} confidence {:.3} residual {:.3} px; circles",
        det.fit, det.center_px, det.confidence, det.residual_px
    );
    for c in det.seen() {
        let _ = write!(
            s,
            " {} {:.2?} d {:.2} ({:.2}x{:.2});",
            c.role, c.center, c.diameter_px, c.major_px, c.minor_px
        );
    }
    s
}

/// Panics listing every failure, if any, after `total` checks.
pub fn assert_no_failures(what: &str, total: usize, failures: &[String]) {
    assert!(
        failures.is_empty(),
        "{what}: {} of {total} cases failed:\n  {}",
        failures.len(),
        failures.join("\n  ")
    );
}

/// Renders each case, detects, and checks it against the truth with `tol`; returns the
/// failures (also checking first that every case shows the marker fully, as intended), and
/// prints the worst errors of the cases that passed (seen with `--nocapture`).
pub fn run_marker_cases(what: &str, cases: &[Case], tol: &Tolerance) -> Vec<String> {
    let mut failures = Vec::new();
    let mut worst = Measured::default();
    for case in cases {
        let frame = case.scene().render();
        assert!(
            truth(&frame).all_visible,
            "test setup: the marker is not fully in view: {}",
            case.describe()
        );
        let (det, cands) = detect(&frame);
        match check_marker(case, &frame, det.as_ref(), &cands, tol) {
            Ok(m) => {
                worst.center_err_px = worst.center_err_px.max(m.center_err_px);
                worst.circle_err_px = worst.circle_err_px.max(m.circle_err_px);
                worst.diameter_err = worst.diameter_err.max(m.diameter_err);
                worst.bearing_err_deg = worst.bearing_err_deg.max(m.bearing_err_deg);
            }
            Err(e) => failures.push(e),
        }
    }
    println!(
        "{what}: {} of {} cases passed; worst: centre {:.3} px, circle {:.3} px, diameter {:.1} %, \
         bearing {:.3} deg",
        cases.len() - failures.len(),
        cases.len(),
        worst.center_err_px,
        worst.circle_err_px,
        100.0 * worst.diameter_err,
        worst.bearing_err_deg
    );
    failures
}

/// For a decoy frame: the true discs (fully visible, at least `min_diameter_px` across)
/// that no candidate lies on (within `max(1.5 px, 0.15 d)` of the disc's centre).
pub fn discs_missing_from_candidates(
    frame: &Rendered,
    cands: &[Candidate],
    min_diameter_px: f64,
) -> Vec<String> {
    truth(frame)
        .circles
        .iter()
        .filter(|c| c.visible && c.diameter_px >= min_diameter_px)
        .filter(|c| {
            !cands
                .iter()
                .any(|k| dist(k.center, c.center_px) <= 1.5f64.max(0.15 * c.diameter_px))
        })
        .map(|c| {
            let name = c
                .role
                .map_or(format!("disc {}", c.index), |r| r.to_string());
            format!("{name} at {:.1?} (d {:.1} px)", c.center_px, c.diameter_px)
        })
        .collect()
}
