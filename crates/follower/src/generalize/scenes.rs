//! The frames of `follower generalize`: each one a function of its id and the run's seed
//! alone (so a frame listed as a miss or a false alarm renders again, identically, from its id
//! and the seed, whatever the budget).
//!
//! Positives put the genuine marker fully in view (the cut profile: across the image edge,
//! two or three circles in view) at a random place and orientation over clutter or a
//! photograph, under mild random conditions (below), with one condition set from
//! the frame's curve bin (the defocus and small-marker blur curves' frames also draw their TL
//! circle at 10-30 px, log-uniform, in place of the mild 20-60). Negatives hold no marker:
//! dot lattices, perforated panels, polka dots, text, foliage, the decoy prints and plain
//! clutter or photographs, under the mild conditions and, each with probability 1/4, the
//! curves' full ranges of motion blur, exposure gain and a hard shadow edge.
//!
//! The mild conditions: TL circle 20-60 px (log-uniform), tilt 0-30 deg in a random direction,
//! any roll; exposure gain 0.7-1.4, contrast 0.85-1, read noise 0.5-3 levels, shot noise
//! 0-0.04, vignetting 0-0.3; in 30% of frames motion blur up to 2 px, in 30% defocus up to
//! 0.8 px, in half an illumination gradient up to 0.2; a paper margin of 0.3-2 units in half;
//! clutter of density 0.5-2 or (when photographs are given, in half the frames) a photograph.

use follower_scene::{
    sub_seed, Background, Camera, Effects, GrayImage, Lattice, MarkerPose, Pattern, PlacedTarget,
    Scene, Target,
};
use rand::{Rng, SeedableRng};
use rand_pcg::Pcg64;
use serde::Serialize;

use crate::output::round;

/// One varied condition of the detection-rate curves.
#[derive(Clone, Copy, Debug, PartialEq, Eq)]
pub enum Axis {
    /// Motion-blur length, px (random direction).
    Blur,
    /// Light left on the shadowed side of a hard edge through the marker.
    Shadow,
    /// Exposure gain.
    Gain,
    /// Tilt of the marker's plane, degrees.
    Tilt,
    /// TL circle diameter, px.
    Size,
    /// Defocus radius, px, on a small marker (TL circle 10-30 px, where a defocus of a few
    /// pixels is a good part of a circle's radius).
    Defocus,
    /// Motion-blur length, px (random direction), on a small marker (TL circle 10-30 px,
    /// where the blur is as long as a circle is wide or longer).
    BlurSmall,
}

impl Axis {
    /// Every axis, in the report's order.
    pub const ALL: [Axis; 7] = [
        Axis::Blur,
        Axis::Shadow,
        Axis::Gain,
        Axis::Tilt,
        Axis::Size,
        Axis::Defocus,
        Axis::BlurSmall,
    ];

    /// The short name (JSON `axis`, frame ids, plot file names).
    pub fn name(self) -> &'static str {
        match self {
            Axis::Blur => "blur",
            Axis::Shadow => "shadow",
            Axis::Gain => "gain",
            Axis::Tilt => "tilt",
            Axis::Size => "size",
            Axis::Defocus => "defocus",
            Axis::BlurSmall => "blur-small",
        }
    }

    /// What is varied, with its unit.
    pub fn label(self) -> &'static str {
        match self {
            Axis::Blur => "motion-blur length (px)",
            Axis::Shadow => "light left in the shadow (hard edge through the marker)",
            Axis::Gain => "exposure gain",
            Axis::Tilt => "tilt (deg)",
            Axis::Size => "TL circle diameter (px)",
            Axis::Defocus => "defocus radius (px), TL circle 10-30 px",
            Axis::BlurSmall => "motion-blur length (px), TL circle 10-30 px",
        }
    }

    /// The bin edges, ascending.
    pub fn edges(self) -> &'static [f64] {
        match self {
            Axis::Blur | Axis::BlurSmall => {
                &[0.0, 2.0, 4.0, 6.0, 8.0, 10.0, 12.0, 14.0, 16.0, 18.0, 20.0]
            }
            Axis::Shadow => &[0.2, 0.3, 0.4, 0.5, 0.6, 0.7, 0.8, 0.9, 1.0],
            Axis::Gain => &[0.1, 0.16, 0.25, 0.4, 0.63, 1.0, 1.6, 2.5, 4.0],
            Axis::Tilt => &[0.0, 10.0, 20.0, 30.0, 40.0, 50.0, 60.0, 70.0],
            Axis::Size => &[6.0, 8.0, 10.0, 12.0, 16.0, 20.0, 30.0, 45.0, 70.0, 120.0],
            Axis::Defocus => &[0.0, 0.5, 1.0, 1.5, 2.0, 2.5, 3.0, 3.5, 4.0],
        }
    }

    /// Whether the axis is drawn (and plotted) on a log scale.
    pub fn log(self) -> bool {
        matches!(self, Axis::Gain | Axis::Size)
    }

    /// Whether the axis' frames draw a small marker (TL in [`SMALL_TL_PX`]) in place of the
    /// mild conditions' 20-60 px.
    pub fn small_marker(self) -> bool {
        matches!(self, Axis::Defocus | Axis::BlurSmall)
    }
}

/// The TL circle's range, px (log-uniform), of the curves on a small marker
/// ([`Axis::small_marker`]).
pub const SMALL_TL_PX: (f64, f64) = (10.0, 30.0);

/// The kinds of marker-free frames, in the report's order.
pub const NEGATIVE_KINDS: [&str; 13] = [
    "lattice-square",
    "lattice-hex",
    "lattice-diamond",
    "perforated",
    "polka",
    "text",
    "foliage",
    "mirrored",
    "equal-discs",
    "ratios-1122",
    "swapped-sizes",
    "random-discs",
    "plain",
];

/// What a frame was made of, for listing it (values rounded; angles in degrees).
#[derive(Clone, Debug, Default, Serialize)]
pub struct Params {
    /// The background: `clutter d=..`, `photo NAME`, `foliage leaf=.. px`, a pattern.
    pub background: String,
    /// The target (marker or decoy), if any.
    #[serde(skip_serializing_if = "Option::is_none")]
    pub target: Option<String>,
    /// True TL circle diameter (for a decoy, the marker's at the same pose), px.
    #[serde(skip_serializing_if = "Option::is_none")]
    pub tl_px: Option<f64>,
    /// True tilt.
    #[serde(skip_serializing_if = "Option::is_none")]
    pub tilt_deg: Option<f64>,
    /// Pose: yaw, pitch, roll.
    #[serde(skip_serializing_if = "Option::is_none")]
    pub yaw_pitch_roll_deg: Option<[f64; 3]>,
    /// Distance of the 96 mm print, metres.
    #[serde(skip_serializing_if = "Option::is_none")]
    pub distance_m: Option<f64>,
    /// True centre, px.
    #[serde(skip_serializing_if = "Option::is_none")]
    pub center_px: Option<[f64; 2]>,
    /// Paper margin, units.
    #[serde(skip_serializing_if = "Option::is_none")]
    pub margin_units: Option<f64>,
    /// Circles wholly in view, where the marker is cut by the image edge.
    #[serde(skip_serializing_if = "Option::is_none")]
    pub circles_in_view: Option<usize>,
    /// Motion blur length (px) and direction.
    #[serde(skip_serializing_if = "Option::is_none")]
    pub blur: Option<[f64; 2]>,
    /// Defocus radius, px.
    #[serde(skip_serializing_if = "Option::is_none")]
    pub defocus_px: Option<f64>,
    /// Exposure gain.
    pub gain: f64,
    /// Read noise, levels.
    pub noise: f64,
    /// Quality of the JPEG round trip the frame went through.
    #[serde(skip_serializing_if = "Option::is_none")]
    pub jpeg_quality: Option<u8>,
    /// Light left in the shadow of a hard edge.
    #[serde(skip_serializing_if = "Option::is_none")]
    pub shadow_factor: Option<f64>,
}

/// A frame to render and its description.
pub struct Frame {
    /// The scene.
    pub scene: Scene,
    /// What it was made of.
    pub params: Params,
    /// The marker's true centre and TL diameter (positives only).
    pub truth: Option<([f64; 2], f64)>,
}

/// The photographs, each with the name it is listed by.
pub struct Photos {
    /// (file name, picture) pairs.
    pub images: Vec<(String, GrayImage)>,
}

/// The random stream of frame `id` under `seed` (FNV-1a of the id, then SplitMix).
pub fn rng_for(seed: u64, id: &str) -> Pcg64 {
    let mut h: u64 = 0xcbf2_9ce4_8422_2325;
    for b in id.bytes() {
        h = (h ^ u64::from(b)).wrapping_mul(0x0100_0000_01b3);
    }
    Pcg64::seed_from_u64(sub_seed(seed, h))
}

fn r3(v: f64) -> f64 {
    round(v, 3).unwrap_or(v)
}

fn log_uniform(rng: &mut Pcg64, lo: f64, hi: f64) -> f64 {
    (rng.gen_range(lo.ln()..hi.ln())).exp()
}

/// Uniform in `lo..hi` (log-uniform on a log axis), `lo` itself when the range is empty.
fn in_bin(rng: &mut Pcg64, lo: f64, hi: f64, log: bool) -> f64 {
    if hi <= lo {
        lo
    } else if log {
        log_uniform(rng, lo, hi)
    } else {
        rng.gen_range(lo..hi)
    }
}

/// The mild conditions (module docs) as effects, recorded in `p`.
fn mild_effects(rng: &mut Pcg64, p: &mut Params) -> Effects {
    let gain = rng.gen_range(0.7..1.4);
    let noise = rng.gen_range(0.5..3.0);
    let mut e = Effects::none()
        .gain(gain)
        .contrast(rng.gen_range(0.85..1.0))
        .noise(noise)
        .shot_noise(rng.gen_range(0.0..0.04))
        .vignetting(rng.gen_range(0.0..0.3));
    if rng.gen_bool(0.3) {
        let (len, angle) = (rng.gen_range(0.0..2.0), rng.gen_range(0.0..180.0));
        e = e.motion_blur(len, angle);
        p.blur = Some([r3(len), r3(angle)]);
    }
    if rng.gen_bool(0.3) {
        let r = rng.gen_range(0.0..0.8);
        e = set_defocus(e, p, r);
    }
    if rng.gen_bool(0.5) {
        e = e.gradient(rng.gen_range(0.0..0.2), rng.gen_range(0.0..360.0));
    }
    p.gain = r3(gain);
    p.noise = r3(noise);
    e
}

fn set_blur(e: Effects, p: &mut Params, len: f64, angle: f64) -> Effects {
    p.blur = Some([r3(len), r3(angle)]);
    e.motion_blur(len, angle)
}

fn set_defocus(e: Effects, p: &mut Params, radius: f64) -> Effects {
    p.defocus_px = Some(r3(radius));
    e.defocus(radius)
}

fn set_gain(mut e: Effects, p: &mut Params, gain: f64) -> Effects {
    p.gain = r3(gain);
    e.gain = gain;
    e
}

/// A hard (1 px) shadow edge through `point` in a random direction.
fn set_shadow(
    e: Effects,
    p: &mut Params,
    rng: &mut Pcg64,
    point: [f64; 2],
    factor: f64,
) -> Effects {
    p.shadow_factor = Some(r3(factor));
    e.shadow(point, rng.gen_range(0.0..360.0), factor, 1.0)
}

/// Clutter or (in half the frames, when there are any) a photograph: a random crop of 4:3
/// aspect, 30-100% of the largest such crop, mirrored in half.
fn background(rng: &mut Pcg64, photos: &Photos) -> (Background, String) {
    if !photos.images.is_empty() && rng.gen_bool(0.5) {
        let (name, img) = &photos.images[rng.gen_range(0..photos.images.len())];
        let (iw, ih) = (img.width as f64, img.height as f64);
        let full_w = iw.min(ih * 4.0 / 3.0);
        let cw = (full_w * rng.gen_range(0.3..1.0)).max(8.0).min(iw);
        let ch = (cw * 0.75).max(6.0).min(ih);
        let x0 = rng.gen_range(0.0..=(iw - cw).max(0.0)) as usize;
        let y0 = rng.gen_range(0.0..=(ih - ch).max(0.0)) as usize;
        let (cw, ch) = (cw as usize, ch as usize);
        let mirror = rng.gen_bool(0.5);
        let mut data = Vec::with_capacity(cw * ch);
        for y in y0..y0 + ch {
            let row = &img.data[y * img.width..(y + 1) * img.width];
            for i in 0..cw {
                let x = if mirror { x0 + cw - 1 - i } else { x0 + i };
                data.push(row[x]);
            }
        }
        if let Some(crop) = GrayImage::from_raw(cw, ch, data) {
            let label = format!(
                "photo {name} crop {x0},{y0} {cw}x{ch}{}",
                if mirror { " mirrored" } else { "" }
            );
            return (Background::Image(crop), label);
        }
    }
    let density = rng.gen_range(0.5..2.0);
    (
        Background::Clutter { density },
        format!("clutter d={:.2}", density),
    )
}

/// Yaw and pitch of a plane tilted by `tilt` degrees, its normal turned `azimuth` degrees
/// around the line of sight: `tan(yaw) = tan(tilt) cos(azimuth)`, then `cos(pitch) =
/// cos(tilt) / cos(yaw)` (so that `cos(tilt) = cos(yaw) cos(pitch)`), signed as `sin(azimuth)`.
fn yaw_pitch(tilt: f64, azimuth: f64) -> (f64, f64) {
    let (t, a) = (tilt.to_radians(), azimuth.to_radians());
    let yaw = (t.tan() * a.cos()).atan();
    let c = (t.cos() / yaw.cos()).clamp(-1.0, 1.0);
    let pitch = c.acos() * a.sin().signum();
    (yaw.to_degrees(), pitch.to_degrees())
}

/// `target` (in the marker's 8 x 8 frame, 12 mm units) placed fully in view with the
/// marker's TL circle at about `tl_px` and tilt `tilt`, or `None` if 40 random places (200
/// with `cut`) all fail. Records the pose in `p`; returns the placed target and the marker's truth at its
/// pose (centre, TL diameter). With `cut`, placed instead across the image's edge, with two
/// or three of its circles wholly in view and the others cut or outside (its centre up to a
/// quarter of the frame beyond the edge), as a marker leaving the view is seen.
fn place(
    rng: &mut Pcg64,
    cam: &Camera,
    target: &Target,
    (tl_px, tilt): (f64, f64),
    cut: bool,
    p: &mut Params,
) -> Option<(PlacedTarget, [f64; 2], f64)> {
    let (yaw, pitch) = yaw_pitch(tilt, rng.gen_range(0.0..360.0));
    let roll = rng.gen_range(-180.0..180.0);
    let margin = if rng.gen_bool(0.5) {
        0.0
    } else {
        rng.gen_range(0.3..2.0)
    };
    let unit_m = 0.012;
    let (w, h) = (cam.width as f64, cam.height as f64);
    for _ in 0..if cut { 200 } else { 40 } {
        let (u, v) = if cut {
            (
                rng.gen_range(-0.25 * w..1.25 * w),
                rng.gen_range(-0.25 * h..1.25 * h),
            )
        } else {
            (rng.gen_range(0.0..w), rng.gen_range(0.0..h))
        };
        let at = |d: f64| {
            MarkerPose::at_pixel(cam, d, u, v)
                .yaw(yaw)
                .pitch(pitch)
                .roll(roll)
        };
        let probe = Scene::new(*cam).with_marker(at(1.0), 0.096).truth();
        let d1 = probe.first()?.circles.first()?.diameter_px;
        if !d1.is_finite() || d1 <= 0.0 {
            continue;
        }
        let d = d1 / tl_px;
        let marker = Scene::new(*cam).with_marker(at(d), 0.096).truth();
        let truth = marker.first()?;
        // The paper (with its margin) in view too: its corners inside the frame.
        let placed = PlacedTarget::new(target.clone().with_margin(margin), at(d), unit_m);
        let corners_in = || {
            let [x0, y0, x1, y1] = placed.target.paper_rect();
            [[x0, y0], [x1, y0], [x1, y1], [x0, y1]].iter().all(|&c| {
                cam.project(placed.point_m(&placed.pose, c))
                    .is_some_and(|q| {
                        q[0] >= 0.0
                            && q[1] >= 0.0
                            && q[0] <= cam.width as f64 - 1.0
                            && q[1] <= cam.height as f64 - 1.0
                    })
            })
        };
        let in_view = truth.circles.iter().filter(|c| c.visible).count();
        let placed_well = if cut {
            (2..=3).contains(&in_view)
        } else {
            truth.all_visible && corners_in()
        };
        if !placed_well {
            continue;
        }
        let tl = truth.circles[0].diameter_px;
        p.tl_px = Some(r3(tl));
        p.tilt_deg = Some(r3(truth.tilt_deg));
        p.yaw_pitch_roll_deg = Some([r3(yaw), r3(pitch), r3(roll)]);
        p.distance_m = Some(r3(d));
        p.center_px = Some([r3(truth.center_px[0]), r3(truth.center_px[1])]);
        p.margin_units = Some(r3(margin));
        p.circles_in_view = cut.then_some(in_view);
        return Some((placed, truth.center_px, tl));
    }
    None
}

/// Which positive frame to make.
#[derive(Clone, Copy, Debug, PartialEq)]
pub enum Profile {
    /// A curve's bin: the axis' condition drawn within `lo..hi`, everything else mild.
    Curve(Axis, f64, f64),
    /// The control frame: a large frontal marker, TL 40-80 px, tilt under 10 deg, over
    /// clutter, no blur, gain 1, read noise 1 level.
    Control,
    /// eval-dev's hard profile: size, tilt and blur over their full ranges at once.
    Hard,
    /// The marker cut by the image edge (two or three circles in view), mild conditions.
    Cut,
}

/// A positive frame of `profile`.
pub fn positive(seed: u64, id: &str, profile: Profile, photos: &Photos) -> Option<Frame> {
    let (clean, combined, cut) = (
        profile == Profile::Control,
        profile == Profile::Hard,
        profile == Profile::Cut,
    );
    let axis = match profile {
        Profile::Curve(a, lo, hi) => Some((a, lo, hi)),
        _ => None,
    };
    let cam = Camera::default();
    let mut rng = rng_for(seed, id);
    let mut p = Params::default();
    let (bg, label) = if clean {
        let density = rng.gen_range(0.5..1.5);
        (
            Background::Clutter { density },
            format!("clutter d={density:.2}"),
        )
    } else {
        background(&mut rng, photos)
    };
    p.background = label;
    let mut effects = if clean {
        p.gain = 1.0;
        p.noise = 1.0;
        Effects::none().noise(1.0)
    } else {
        mild_effects(&mut rng, &mut p)
    };
    let mut tl = log_uniform(&mut rng, 20.0, 60.0);
    let mut tilt = rng.gen_range(0.0..30.0);
    if clean {
        tl = log_uniform(&mut rng, 40.0, 80.0);
        tilt = rng.gen_range(0.0..10.0);
    }
    if combined {
        // eval-dev's hard profile: size, tilt and blur over their full ranges at once.
        tl = log_uniform(&mut rng, 6.0, 120.0);
        tilt = rng.gen_range(0.0..70.0);
        let len = rng.gen_range(0.0..20.0);
        effects = set_blur(effects, &mut p, len, rng.gen_range(0.0..180.0));
    }
    let mut shadow = None;
    if let Some((a, lo, hi)) = axis {
        let x = in_bin(&mut rng, lo, hi, a.log());
        if a.small_marker() {
            tl = log_uniform(&mut rng, SMALL_TL_PX.0, SMALL_TL_PX.1);
        }
        match a {
            Axis::Blur | Axis::BlurSmall => {
                effects = set_blur(effects, &mut p, x, rng.gen_range(0.0..180.0))
            }
            Axis::Gain => effects = set_gain(effects, &mut p, x),
            Axis::Tilt => tilt = x,
            Axis::Size => tl = x,
            Axis::Shadow => shadow = Some(x),
            Axis::Defocus => effects = set_defocus(effects, &mut p, x),
        }
    }
    let (placed, center, tl_true) =
        place(&mut rng, &cam, &Target::marker(), (tl, tilt), cut, &mut p)?;
    if let Some(factor) = shadow {
        // Through the marker: within 1.5 units of its centre (TL diameter = 3 units).
        let off = tl_true / 2.0;
        let point = [
            center[0] + rng.gen_range(-off..off),
            center[1] + rng.gen_range(-off..off),
        ];
        effects = set_shadow(effects, &mut p, &mut rng, point, factor);
    }
    p.target = Some("marker".to_string());
    let scene = Scene::new(cam)
        .with_background(bg)
        .with_target(placed)
        .with_effects(effects)
        .with_seed(rng.gen());
    Some(Frame {
        scene,
        params: p,
        truth: Some((center, tl_true)),
    })
}

/// The decoy print of a decoy kind.
fn decoy(kind: &str, rng: &mut Pcg64) -> (Target, String) {
    match kind {
        "mirrored" => (Target::mirrored_marker(), "mirrored marker".into()),
        "equal-discs" => {
            let d = rng.gen_range(1.5..3.0);
            let mut t = Target::ratios(&[d; 4]);
            t.kind = follower_scene::TargetKind::EqualSquare;
            (t, format!("four equal discs of {d:.2} units"))
        }
        "ratios-1122" => {
            // 1:1:2:2 round the square, starting anywhere, either way round.
            let base = rng.gen_range(1.2..1.7);
            let start = rng.gen_range(0..4);
            let mut d = [base, base, 2.0 * base, 2.0 * base];
            d.rotate_left(start);
            if rng.gen_bool(0.5) {
                d.reverse();
            }
            (
                Target::ratios(&d),
                format!("diameters {d:.2?} (TL TR BR BL)"),
            )
        }
        "swapped-sizes" => {
            // The marker's diameters in an order that is no rotation of the marker's own
            // (a rotation would be the genuine marker turned in its plane).
            let sizes = [3.0, 2.5, 1.5, 2.0];
            let mut perm = [0usize, 1, 2, 3];
            loop {
                for i in (1..4).rev() {
                    let j = rng.gen_range(0..=i);
                    perm.swap(i, j);
                }
                let rotation = (0..4).any(|r| (0..4).all(|i| perm[i] == (i + r) % 4));
                if !rotation {
                    break;
                }
            }
            let d = perm.map(|i| sizes[i]);
            (Target::ratios(&d), format!("diameters {d:?} (TL TR BR BL)"))
        }
        _ => {
            let n = rng.gen_range(3..9);
            let s = rng.gen();
            (
                Target::random_discs(n, s),
                format!("{n} random discs (seed {s})"),
            )
        }
    }
}

/// The plane of a lattice: 0.5-3 m away near the optical axis, yaw up to 60 and pitch up
/// to 40 deg, any roll; `pitch_px` at its origin facing the camera.
fn lattice_pattern(
    rng: &mut Pcg64,
    cam: &Camera,
    lattice: Lattice,
    pitch_px: f64,
    tilted: bool,
) -> Pattern {
    let d = rng.gen_range(0.5..3.0);
    let mut pat = Pattern::facing(cam, lattice, pitch_px, d);
    pat.pose = MarkerPose::at(d, rng.gen_range(-15.0..15.0), rng.gen_range(-10.0..10.0))
        .roll(rng.gen_range(-180.0..180.0));
    if tilted {
        pat.pose = pat
            .pose
            .yaw(rng.gen_range(-60.0..60.0))
            .pitch(rng.gen_range(-40.0..40.0));
    }
    pat
}

/// A panel of 30-90% of the frame's half size, or (with probability `unbounded`) none.
fn panel(rng: &mut Pcg64, cam: &Camera, pat: &Pattern, unbounded: f64) -> Option<[f64; 2]> {
    if rng.gen_bool(unbounded) {
        return None;
    }
    let m_per_px = pat.pose.distance_m / cam.fx;
    Some([
        rng.gen_range(0.3..0.9) * cam.width as f64 / 2.0 * m_per_px,
        rng.gen_range(0.3..0.9) * cam.height as f64 / 2.0 * m_per_px,
    ])
}

/// A negative frame of `kind` (one of [`NEGATIVE_KINDS`]); `text` renders text pages.
pub fn negative(
    seed: u64,
    id: &str,
    kind: &str,
    photos: &Photos,
    text: &dyn Fn(&mut Pcg64) -> Option<(GrayImage, String)>,
) -> Option<Frame> {
    let cam = Camera::default();
    let mut rng = rng_for(seed, id);
    let mut p = Params::default();
    let (base, base_label) = background(&mut rng, photos);
    let mut effects = mild_effects(&mut rng, &mut p);
    let mut target = None;
    let bg = match kind {
        "lattice-square" | "lattice-hex" | "lattice-diamond" | "perforated" | "polka" => {
            let lattice = match kind {
                "lattice-square" => Lattice::Square,
                "lattice-hex" => Lattice::Hex,
                "lattice-diamond" => Lattice::Diamond,
                _ => Lattice::ALL[rng.gen_range(0..3)],
            };
            let (pitch_px, tilted) = match kind {
                "perforated" => (log_uniform(&mut rng, 6.0, 25.0), true),
                "polka" => (log_uniform(&mut rng, 20.0, 70.0), rng.gen_bool(0.5)),
                _ => (log_uniform(&mut rng, 6.0, 40.0), rng.gen_bool(0.8)),
            };
            let mut pat = lattice_pattern(&mut rng, &cam, lattice, pitch_px, tilted);
            match kind {
                "perforated" => {
                    pat.dot = rng.gen_range(0.4..0.7);
                    pat.dot_level = rng.gen_range(0.01..0.12);
                    pat.ground_level = rng.gen_range(0.35..0.75);
                    pat.half_extent_m = panel(&mut rng, &cam, &pat, 0.0);
                }
                "polka" => {
                    pat.dot = rng.gen_range(0.35..0.7);
                    pat.jitter = rng.gen_range(0.1..0.25);
                    pat.size_jitter = rng.gen_range(0.1..0.4);
                    let a = rng.gen_range(0.02..0.9);
                    let b = if a > 0.45 {
                        rng.gen_range(0.02..a - 0.3)
                    } else {
                        rng.gen_range(a + 0.3..1.0)
                    };
                    (pat.dot_level, pat.ground_level) = (a, b);
                    pat.half_extent_m = panel(&mut rng, &cam, &pat, 0.5);
                }
                _ => {
                    pat.dot = rng.gen_range(0.3..0.8);
                    if rng.gen_bool(0.5) {
                        pat.size_jitter = rng.gen_range(0.0..0.1);
                    }
                    if rng.gen_bool(0.3) {
                        (pat.dot_level, pat.ground_level) = (pat.ground_level, pat.dot_level);
                    }
                    pat.half_extent_m = panel(&mut rng, &cam, &pat, 0.5);
                }
            }
            p.background = format!(
                "{} lattice pitch {:.1} px dots {:.2} levels {:.2}/{:.2} jitter {:.2}/{:.2} \
                 ypr [{:.0}, {:.0}, {:.0}] at {:.2} m{} over {base_label}",
                lattice.name(),
                pitch_px,
                pat.dot,
                pat.dot_level,
                pat.ground_level,
                pat.jitter,
                pat.size_jitter,
                pat.pose.yaw_deg,
                pat.pose.pitch_deg,
                pat.pose.roll_deg,
                pat.pose.distance_m,
                if pat.half_extent_m.is_some() {
                    " panel"
                } else {
                    ""
                },
            );
            Background::Pattern {
                base: Box::new(base),
                pattern: pat,
            }
        }
        "text" => {
            let (page, label) = text(&mut rng)?;
            p.background = label;
            Background::Image(page)
        }
        "foliage" => {
            let leaf = log_uniform(&mut rng, 4.0, 40.0);
            p.background = format!("foliage leaf {leaf:.1} px");
            Background::Foliage { leaf_px: leaf }
        }
        "plain" => {
            p.background = base_label;
            if matches!(base, Background::Clutter { .. }) {
                let density = rng.gen_range(0.5..4.0);
                p.background = format!("clutter d={density:.2}");
                Background::Clutter { density }
            } else {
                base
            }
        }
        _ => {
            let (t, label) = decoy(kind, &mut rng);
            let tl = log_uniform(&mut rng, 8.0, 90.0);
            let tilt = rng.gen_range(0.0..60.0);
            let (placed, _, _) = place(&mut rng, &cam, &t, (tl, tilt), false, &mut p)?;
            p.target = Some(label);
            p.center_px = None;
            target = Some(placed);
            p.background = base_label;
            base
        }
    };
    // The curves' full ranges, each in a quarter of the frames.
    if rng.gen_bool(0.25) {
        let len = rng.gen_range(0.0..20.0);
        effects = set_blur(effects, &mut p, len, rng.gen_range(0.0..180.0));
    }
    if rng.gen_bool(0.25) {
        let g = log_uniform(&mut rng, 0.1, 4.0);
        effects = set_gain(effects, &mut p, g);
    }
    if rng.gen_bool(0.25) {
        let point = [
            rng.gen_range(0.2..0.8) * cam.width as f64,
            rng.gen_range(0.2..0.8) * cam.height as f64,
        ];
        let factor = rng.gen_range(0.2..1.0);
        effects = set_shadow(effects, &mut p, &mut rng, point, factor);
    }
    let mut scene = Scene::new(cam)
        .with_background(bg)
        .with_effects(effects)
        .with_seed(rng.gen());
    if let Some(t) = target {
        scene = scene.with_target(t);
    }
    Some(Frame {
        scene,
        params: p,
        truth: None,
    })
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn yaw_and_pitch_give_the_tilt() {
        for (tilt, az) in [
            (0.0, 10.0),
            (30.0, 0.0),
            (45.0, 90.0),
            (60.0, 200.0),
            (70.0, 300.0),
        ] {
            let (y, p) = yaw_pitch(tilt, az);
            let got = (y.to_radians().cos() * p.to_radians().cos())
                .acos()
                .to_degrees();
            assert!((got - tilt).abs() < 1e-9, "{tilt} {az}: {got}");
        }
    }

    #[test]
    fn frames_are_functions_of_their_id() {
        let none = Photos { images: Vec::new() };
        let blur = Profile::Curve(Axis::Blur, 4.0, 6.0);
        let a = positive(5, "blur/2/3", blur, &none);
        let b = positive(5, "blur/2/3", blur, &none);
        let (a, b) = (a.unwrap(), b.unwrap());
        assert_eq!(a.scene, b.scene);
        let len = a.params.blur.unwrap()[0];
        assert!((4.0..6.0).contains(&len), "{len}");
        let c = positive(6, "blur/2/3", blur, &none);
        assert_ne!(a.scene, c.unwrap().scene);
        // The size axis sets the TL diameter within a few percent (perspective).
        let f = positive(5, "size/0", Profile::Curve(Axis::Size, 100.0, 100.0), &none);
        let tl = f.unwrap().truth.unwrap().1;
        assert!((tl - 100.0).abs() < 5.0, "{tl}");
    }

    /// The defocus and small-marker blur curves draw a small marker (TL 10-30 px, within a
    /// few percent for perspective) and set their own condition within the bin.
    #[test]
    fn small_marker_curves_draw_tl_10_to_30_px() {
        let none = Photos { images: Vec::new() };
        let (lo, hi) = SMALL_TL_PX;
        for (axis, bin, range) in [
            (Axis::BlurSmall, 8, 16.0..18.0),
            (Axis::Defocus, 6, 3.0..3.5),
        ] {
            assert!(axis.small_marker());
            for k in 0..12 {
                let id = format!("{}/{bin}/{k}", axis.name());
                let profile = Profile::Curve(axis, range.start, range.end);
                let f = positive(3, &id, profile, &none).expect("a small marker is placed");
                let tl = f.truth.expect("a positive's truth").1;
                assert!((0.95 * lo..=1.05 * hi).contains(&tl), "{id}: TL {tl} px");
                let x = match axis {
                    Axis::BlurSmall => f.params.blur.expect("the blur drawn")[0],
                    _ => f.params.defocus_px.expect("the defocus drawn"),
                };
                assert!(range.contains(&x), "{id}: {x}");
            }
        }
    }

    /// The cut profile's marker crosses the image edge: two or three circles wholly in view,
    /// the others not.
    #[test]
    fn cut_frames_show_two_or_three_circles() {
        let none = Photos { images: Vec::new() };
        let mut made = 0;
        for k in 0..20 {
            let Some(f) = positive(9, &format!("cut/{k}"), Profile::Cut, &none) else {
                continue;
            };
            made += 1;
            let truth = f.scene.truth();
            let marker = truth.first().expect("the marker's truth");
            let in_view = marker.circles.iter().filter(|c| c.visible).count();
            assert!(
                (2..=3).contains(&in_view),
                "cut/{k}: {in_view} circles in view"
            );
        }
        assert!(made >= 18, "only {made} of 20 cut frames placed");
    }

    #[test]
    fn swapped_sizes_are_never_a_turned_marker() {
        let mut rng = rng_for(1, "x");
        for _ in 0..200 {
            let (t, _) = decoy("swapped-sizes", &mut rng);
            let d: Vec<f64> = t.discs.iter().map(|d| d.diameter).collect();
            let m = [3.0, 2.5, 1.5, 2.0];
            for r in 0..4 {
                assert!((0..4).any(|i| d[i] != m[(i + r) % 4]), "{d:?}");
            }
        }
    }
}
