//! What is behind the targets, as a reflectance map (0 = black, 1 = white) over the frame.
//!
//! * [`Background::Flat`]: one level, for simple tests;
//! * [`Background::Clutter`]: a procedural indoor-ish texture from the scene's seed: fractal
//!   value noise, a linear gradient, and random filled shapes (rotated rectangles, ellipses,
//!   black blobs, clusters of small dark dots — circle-like distractors — rings and thick
//!   lines), each antialiased through its analytic signed distance;
//! * [`Background::Image`]: a supplied photograph, stretched to the frame (bilinear), so a
//!   caller that loads images (the CLI) can use real backgrounds without this crate doing I/O;
//! * [`Background::Pattern`]: a dot lattice, perforated panel or polka dots on a plane in
//!   perspective ([`crate::pattern`]), over another background;
//! * [`Background::Foliage`]: a foliage-like texture of overlapping leaves (elongated
//!   ellipses of random shade and direction) over dark value noise: many small blobs of every
//!   size and contrast, the gaps between them dark and irregular.

use rand::Rng;
use rand::SeedableRng;
use rand_pcg::Pcg64;

use super::pattern::Pattern;
use super::{Camera, GrayImage, SceneError};

/// The background behind the targets.
#[derive(Clone, Debug, PartialEq)]
pub enum Background {
    /// Uniform reflectance (0..1).
    Flat(f64),
    /// Procedural clutter; `density` scales the number of shapes (0 = noise and gradient
    /// only, 1 = a typical cluttered room, about 60 shapes in a 640 x 480 frame; up to 10).
    Clutter {
        /// Shape density, 0..=10.
        density: f64,
    },
    /// A grayscale picture (0..255 read as reflectance 0..1), stretched to fill the frame.
    Image(GrayImage),
    /// A dot pattern drawn over another background.
    Pattern {
        /// What lies behind (and around a bounded panel).
        base: Box<Background>,
        /// The dots.
        pattern: Pattern,
    },
    /// Foliage-like texture; `leaf_px` is the typical leaf length in pixels (2..=200).
    Foliage {
        /// Typical leaf length, pixels.
        leaf_px: f64,
    },
}

impl Default for Background {
    /// Flat mid-grey (0.5).
    fn default() -> Self {
        Background::Flat(0.5)
    }
}

impl Background {
    /// Checks the level, density or picture.
    pub fn validate(&self) -> Result<(), SceneError> {
        match self {
            Background::Flat(l) if !(l.is_finite() && (0.0..=1.5).contains(l)) => Err(
                SceneError::new("background.level", format!("must be in 0..1.5, got {l}")),
            ),
            Background::Clutter { density }
                if !(density.is_finite() && (0.0..=10.0).contains(density)) =>
            {
                Err(SceneError::new(
                    "background.density",
                    format!("must be in 0..=10, got {density}"),
                ))
            }
            Background::Image(img)
                if img.width == 0
                    || img.height == 0
                    || img.width.checked_mul(img.height) != Some(img.data.len()) =>
            {
                Err(SceneError::new(
                    "background.image",
                    format!(
                        "needs a non-empty image with width * height bytes, got {}x{} with {}",
                        img.width,
                        img.height,
                        img.data.len()
                    ),
                ))
            }
            Background::Pattern { base, pattern } => {
                base.validate()?;
                pattern.validate()
            }
            Background::Foliage { leaf_px }
                if !(leaf_px.is_finite() && (2.0..=200.0).contains(leaf_px)) =>
            {
                Err(SceneError::new(
                    "background.leaf_px",
                    format!("must be in 2..=200, got {leaf_px}"),
                ))
            }
            _ => Ok(()),
        }
    }

    /// Fills `out` (`width * height` of `camera`, row-major) with the background's
    /// reflectance; random choices come from `seed`. Invalid settings are clamped (a flat
    /// level into 0..1.5, a density into 0..10; an unusable image gives flat 0.5).
    pub fn fill(&self, camera: &Camera, seed: u64, out: &mut [f32]) {
        let (w, h) = (camera.width, camera.height);
        if out.len() != w * h {
            return;
        }
        match self {
            Background::Flat(l) => {
                let l = if l.is_finite() {
                    l.clamp(0.0, 1.5)
                } else {
                    0.5
                };
                out.fill(l as f32);
            }
            Background::Clutter { density } => {
                let d = if density.is_finite() {
                    density.clamp(0.0, 10.0)
                } else {
                    1.0
                };
                clutter(w, h, d, seed, out);
            }
            Background::Image(img) => {
                if self.validate().is_err() {
                    out.fill(0.5);
                } else {
                    stretch(img, w, h, out);
                }
            }
            Background::Pattern { base, pattern } => {
                base.fill(camera, super::sub_seed(seed, 1), out);
                pattern.draw(camera, super::sub_seed(seed, 2), out);
            }
            Background::Foliage { leaf_px } => {
                let leaf = if leaf_px.is_finite() {
                    leaf_px.clamp(2.0, 200.0)
                } else {
                    10.0
                };
                foliage(w, h, leaf, seed, out);
            }
        }
    }
}

/// A round shape the clutter drew (a disc, an ellipse or one disc of a black blob): what a
/// circle detector may rightly take for a circle. Positions are in pixels of the frame.
#[derive(Clone, Copy, Debug, PartialEq)]
pub struct RoundShape {
    /// Centre, pixels.
    pub center_px: [f64; 2],
    /// Semi-axes, pixels, larger first (equal for a disc).
    pub semi_axes_px: [f64; 2],
    /// What it is.
    pub kind: RoundKind,
}

/// Which kind of [`RoundShape`].
#[derive(Clone, Copy, Debug, PartialEq, Eq)]
pub enum RoundKind {
    /// A single dark dot (of a dot cluster): a true disc.
    Dot,
    /// One disc of a black blob (overlapping discs: their union is not round).
    BlobDisc,
    /// A filled ellipse (a tilted disc looks like one).
    Ellipse,
}

impl Background {
    /// The round shapes [`Background::fill`] draws with the same `camera` and `seed` (in
    /// drawing order; later shapes may cover them); empty but for clutter. Costs one fill.
    pub fn round_shapes(&self, camera: &Camera, seed: u64) -> Vec<RoundShape> {
        let mut shapes = Vec::new();
        if let Background::Clutter { density } = self {
            let d = if density.is_finite() {
                density.clamp(0.0, 10.0)
            } else {
                1.0
            };
            let mut out = vec![0.0; camera.width * camera.height];
            clutter_with(
                camera.width,
                camera.height,
                d,
                seed,
                &mut out,
                Some(&mut shapes),
            );
        }
        shapes
    }
}

/// Bilinear stretch of `img` over a `w` x `h` frame (pixel centres aligned at the corners'
/// half-pixel offsets, as an image resize does).
fn stretch(img: &GrayImage, w: usize, h: usize, out: &mut [f32]) {
    let sx = img.width as f64 / w as f64;
    let sy = img.height as f64 / h as f64;
    let px = |x: usize, y: usize| f32::from(img.data[y * img.width + x]) / 255.0;
    for y in 0..h {
        let fy = ((y as f64 + 0.5) * sy - 0.5).clamp(0.0, (img.height - 1) as f64);
        // fy and fx are clamped to >= 0: truncation is the floor.
        let y0 = fy as usize;
        let y1 = (y0 + 1).min(img.height - 1);
        let ty = (fy - y0 as f64) as f32;
        for x in 0..w {
            let fx = ((x as f64 + 0.5) * sx - 0.5).clamp(0.0, (img.width - 1) as f64);
            let x0 = fx as usize;
            let x1 = (x0 + 1).min(img.width - 1);
            let tx = (fx - x0 as f64) as f32;
            let a = px(x0, y0) * (1.0 - tx) + px(x1, y0) * tx;
            let b = px(x0, y1) * (1.0 - tx) + px(x1, y1) * tx;
            out[y * w + x] = a * (1.0 - ty) + b * ty;
        }
    }
}

/// A lattice of random values, interpolated with a smoothstep: one octave of value noise.
struct ValueNoise {
    cell: f64,
    cols: usize,
    values: Vec<f32>,
}

impl ValueNoise {
    fn new(w: usize, h: usize, cell: f64, rng: &mut Pcg64) -> Self {
        let cols = (w as f64 / cell).ceil() as usize + 2;
        let rows = (h as f64 / cell).ceil() as usize + 2;
        let values = (0..cols * rows)
            .map(|_| rng.gen_range(-1.0f32..1.0))
            .collect();
        Self { cell, cols, values }
    }

    fn at(&self, x: f64, y: f64) -> f32 {
        let (gx, gy) = (x / self.cell, y / self.cell);
        // A float-to-integer cast saturates at 0 and truncates, which is the floor for the
        // non-negative coordinates of the frame, without a libm call per octave and pixel.
        let (ix, iy) = (gx as usize, gy as usize);
        let s = |t: f64| (t * t * (3.0 - 2.0 * t)) as f32;
        let (tx, ty) = (s(gx - ix as f64), s(gy - iy as f64));
        let v = |i: usize, j: usize| self.values.get(j * self.cols + i).copied().unwrap_or(0.0);
        let a = v(ix, iy) * (1.0 - tx) + v(ix + 1, iy) * tx;
        let b = v(ix, iy + 1) * (1.0 - tx) + v(ix + 1, iy + 1) * tx;
        a * (1.0 - ty) + b * ty
    }
}

/// One random shape, with an analytic signed distance (pixels, negative inside).
#[derive(Clone, Copy, Debug)]
enum Shape {
    /// Rotated rectangle: centre, half sizes, direction (cos, sin).
    Rect {
        c: [f64; 2],
        half: [f64; 2],
        dir: [f64; 2],
    },
    /// Rotated ellipse (approximate distance): centre, semi-axes, direction.
    Ellipse {
        c: [f64; 2],
        ax: [f64; 2],
        dir: [f64; 2],
    },
    /// Disc.
    Disc { c: [f64; 2], r: f64 },
    /// Ring: centre, radius, half thickness.
    Ring { c: [f64; 2], r: f64, half: f64 },
    /// Thick segment: ends and half width.
    Line { a: [f64; 2], b: [f64; 2], half: f64 },
}

impl Shape {
    fn sdf(&self, p: [f64; 2]) -> f64 {
        match *self {
            Shape::Rect { c, half, dir } => {
                let (dx, dy) = (p[0] - c[0], p[1] - c[1]);
                let u = (dx * dir[0] + dy * dir[1]).abs() - half[0];
                let v = (-dx * dir[1] + dy * dir[0]).abs() - half[1];
                let outside = u.max(0.0).hypot(v.max(0.0));
                outside + u.max(v).min(0.0)
            }
            Shape::Ellipse { c, ax, dir } => {
                let (dx, dy) = (p[0] - c[0], p[1] - c[1]);
                let u = (dx * dir[0] + dy * dir[1]) / ax[0];
                let v = (-dx * dir[1] + dy * dir[0]) / ax[1];
                // First-order distance: (|q| - 1) / |grad|q||, good near the edge.
                let k = u.hypot(v);
                if k == 0.0 {
                    return -ax[0].min(ax[1]);
                }
                let gu = u / (k * ax[0]);
                let gv = v / (k * ax[1]);
                (k - 1.0) / gu.hypot(gv).max(1e-9)
            }
            Shape::Disc { c, r } => (p[0] - c[0]).hypot(p[1] - c[1]) - r,
            Shape::Ring { c, r, half } => ((p[0] - c[0]).hypot(p[1] - c[1]) - r).abs() - half,
            Shape::Line { a, b, half } => {
                let (bx, by) = (b[0] - a[0], b[1] - a[1]);
                let (px, py) = (p[0] - a[0], p[1] - a[1]);
                let l2 = bx * bx + by * by;
                let t = if l2 > 0.0 {
                    ((px * bx + py * by) / l2).clamp(0.0, 1.0)
                } else {
                    0.0
                };
                (px - t * bx).hypot(py - t * by) - half
            }
        }
    }

    /// Bounding box `[x0, y0, x1, y1]` in pixels (before antialiasing margin).
    fn bbox(&self) -> [f64; 4] {
        match *self {
            Shape::Rect { c, half, dir } => {
                let hx = half[0] * dir[0].abs() + half[1] * dir[1].abs();
                let hy = half[0] * dir[1].abs() + half[1] * dir[0].abs();
                [c[0] - hx, c[1] - hy, c[0] + hx, c[1] + hy]
            }
            Shape::Ellipse { c, ax, .. } => {
                let r = ax[0].max(ax[1]);
                [c[0] - r, c[1] - r, c[0] + r, c[1] + r]
            }
            Shape::Disc { c, r } => [c[0] - r, c[1] - r, c[0] + r, c[1] + r],
            Shape::Ring { c, r, half } => {
                let r = r + half;
                [c[0] - r, c[1] - r, c[0] + r, c[1] + r]
            }
            Shape::Line { a, b, half } => [
                a[0].min(b[0]) - half,
                a[1].min(b[1]) - half,
                a[0].max(b[0]) + half,
                a[1].max(b[1]) + half,
            ],
        }
    }
}

/// Paints `shape` with reflectance `value` and opacity `alpha` (antialiased by its signed
/// distance over one pixel).
fn paint(out: &mut [f32], w: usize, h: usize, shape: &Shape, value: f32, alpha: f32) {
    let [x0, y0, x1, y1] = shape.bbox();
    if !(x1 >= -1.0 && y1 >= -1.0 && x0 <= w as f64 && y0 <= h as f64) {
        return;
    }
    let xa = (x0 - 1.0).floor().max(0.0) as usize;
    let ya = (y0 - 1.0).floor().max(0.0) as usize;
    let xb = ((x1 + 1.0).ceil().max(0.0) as usize).min(w.saturating_sub(1));
    let yb = ((y1 + 1.0).ceil().max(0.0) as usize).min(h.saturating_sub(1));
    for y in ya..=yb {
        let row = &mut out[y * w..(y + 1) * w];
        for (x, px) in row.iter_mut().enumerate().take(xb + 1).skip(xa) {
            let d = shape.sdf([x as f64, y as f64]);
            let cover = (0.5 - d).clamp(0.0, 1.0) as f32 * alpha;
            if cover > 0.0 {
                *px += (value - *px) * cover;
            }
        }
    }
}

fn random_dir(rng: &mut Pcg64) -> [f64; 2] {
    let a: f64 = rng.gen_range(0.0..std::f64::consts::PI);
    [a.cos(), a.sin()]
}

/// The procedural clutter.
fn clutter(w: usize, h: usize, density: f64, seed: u64, out: &mut [f32]) {
    clutter_with(w, h, density, seed, out, None);
}

/// The procedural clutter; the round shapes drawn are appended to `round` if given.
fn clutter_with(
    w: usize,
    h: usize,
    density: f64,
    seed: u64,
    out: &mut [f32],
    mut round: Option<&mut Vec<RoundShape>>,
) {
    let mut note = |center_px: [f64; 2], a: f64, b: f64, kind: RoundKind| {
        if let Some(r) = round.as_deref_mut() {
            r.push(RoundShape {
                center_px,
                semi_axes_px: [a.max(b), a.min(b)],
                kind,
            });
        }
    };
    let mut rng = Pcg64::seed_from_u64(seed);
    let base: f64 = rng.gen_range(0.25..0.65);
    // Fractal value noise: octaves of halving cell size and falling amplitude.
    let scale = (w.max(h) as f64 / 640.0).max(0.05);
    let cells = [160.0, 80.0, 40.0, 20.0, 10.0, 5.0];
    let amp0: f64 = rng.gen_range(0.10..0.22);
    let octaves: Vec<(ValueNoise, f32)> = cells
        .iter()
        .enumerate()
        .map(|(i, &c)| {
            (
                ValueNoise::new(w, h, c * scale, &mut rng),
                (amp0 * 0.62f64.powi(i as i32)) as f32,
            )
        })
        .collect();
    // A linear gradient across the frame.
    let gdir = random_dir(&mut rng);
    let gamp: f64 = rng.gen_range(-0.15..0.15);
    let half_extent = (w as f64 / 2.0 * gdir[0].abs() + h as f64 / 2.0 * gdir[1].abs()).max(1.0);
    for y in 0..h {
        for x in 0..w {
            let (fx, fy) = (x as f64, y as f64);
            let u =
                ((fx - w as f64 / 2.0) * gdir[0] + (fy - h as f64 / 2.0) * gdir[1]) / half_extent;
            let mut v = (base + gamp * u) as f32;
            for (n, a) in &octaves {
                v += n.at(fx, fy) * a;
            }
            out[y * w + x] = v;
        }
    }
    // Shapes, painted over one another.
    let area_scale = (w * h) as f64 / (640.0 * 480.0);
    let count = (density * 60.0 * area_scale).round() as usize;
    let (fw, fh) = (w as f64, h as f64);
    let size = w.max(h) as f64;
    for _ in 0..count {
        let c = [
            rng.gen_range(-0.05 * fw..1.05 * fw),
            rng.gen_range(-0.05 * fh..1.05 * fh),
        ];
        let kind: f64 = rng.gen_range(0.0..1.0);
        let mut value = rng.gen_range(0.02f32..0.95);
        let alpha = if rng.gen_bool(0.8) {
            1.0
        } else {
            rng.gen_range(0.3f32..0.9)
        };
        let shape = if kind < 0.28 {
            let half = [
                rng.gen_range(0.01..0.18) * size,
                rng.gen_range(0.01..0.18) * size,
            ];
            let dir = if rng.gen_bool(0.5) {
                [1.0, 0.0]
            } else {
                random_dir(&mut rng)
            };
            Shape::Rect { c, half, dir }
        } else if kind < 0.45 {
            let ax = [
                rng.gen_range(0.01..0.12) * size,
                rng.gen_range(0.01..0.12) * size,
            ];
            note(c, ax[0], ax[1], RoundKind::Ellipse);
            Shape::Ellipse {
                c,
                ax,
                dir: random_dir(&mut rng),
            }
        } else if kind < 0.57 {
            // A black blob: a few overlapping discs.
            value = rng.gen_range(0.01f32..0.1);
            let r0 = rng.gen_range(0.01..0.06) * size;
            for _ in 0..rng.gen_range(2..6) {
                let cc = [c[0] + rng.gen_range(-r0..r0), c[1] + rng.gen_range(-r0..r0)];
                let r = r0 * rng.gen_range(0.4..1.0);
                note(cc, r, r, RoundKind::BlobDisc);
                paint(out, w, h, &Shape::Disc { c: cc, r }, value, alpha);
            }
            continue;
        } else if kind < 0.72 {
            // A cluster of small dark dots.
            value = rng.gen_range(0.02f32..0.25);
            let spread = rng.gen_range(0.02..0.12) * size;
            let r = rng.gen_range(1.2..7.0) * scale;
            for _ in 0..rng.gen_range(1..10) {
                let cc = [
                    c[0] + rng.gen_range(-spread..spread),
                    c[1] + rng.gen_range(-spread..spread),
                ];
                let rr = r * rng.gen_range(0.6..1.4);
                note(cc, rr, rr, RoundKind::Dot);
                paint(out, w, h, &Shape::Disc { c: cc, r: rr }, value, 1.0);
            }
            continue;
        } else if kind < 0.80 {
            let r = rng.gen_range(0.01..0.08) * size;
            let half = rng.gen_range(0.5..0.25 * r + 0.6);
            Shape::Ring { c, r, half }
        } else {
            let len = rng.gen_range(0.05..0.6) * size;
            let d = random_dir(&mut rng);
            let b = [c[0] + d[0] * len, c[1] + d[1] * len];
            let half = rng.gen_range(0.5..5.0) * scale;
            Shape::Line { a: c, b, half }
        };
        paint(out, w, h, &shape, value, alpha);
    }
    for v in out.iter_mut() {
        *v = v.clamp(0.0, 1.2);
    }
}

/// Most leaves one foliage frame draws.
const MAX_LEAVES: usize = 40_000;

/// The foliage texture: dark value noise, then leaves enough to cover the frame about twice
/// (each an ellipse of length `leaf * 0.6..1.4` and width a quarter to a half of that, in a
/// random direction, a random shade from deep shadow to sunlit).
fn foliage(w: usize, h: usize, leaf: f64, seed: u64, out: &mut [f32]) {
    let mut rng = Pcg64::seed_from_u64(seed);
    let noise = ValueNoise::new(w, h, (leaf * 3.0).max(4.0), &mut rng);
    let base: f32 = rng.gen_range(0.05..0.25);
    for y in 0..h {
        for x in 0..w {
            out[y * w + x] = base + 0.08 * noise.at(x as f64, y as f64);
        }
    }
    let leaf_area = std::f64::consts::PI * (leaf / 2.0) * (leaf / 2.0) * 0.375;
    let count = ((2.0 * (w * h) as f64 / leaf_area) as usize).min(MAX_LEAVES);
    let (fw, fh) = (w as f64, h as f64);
    for _ in 0..count {
        let c = [
            rng.gen_range(-0.02 * fw..1.02 * fw),
            rng.gen_range(-0.02 * fh..1.02 * fh),
        ];
        let length = leaf * rng.gen_range(0.6..1.4);
        let ax = [length / 2.0, length / 2.0 * rng.gen_range(0.25..0.5)];
        let value = rng.gen_range(0.04f32..0.8);
        paint(
            out,
            w,
            h,
            &Shape::Ellipse {
                c,
                ax,
                dir: random_dir(&mut rng),
            },
            value,
            1.0,
        );
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    fn filled(bg: &Background, seed: u64) -> Vec<f32> {
        let cam = Camera::default();
        let mut out = vec![0.0; cam.width * cam.height];
        bg.fill(&cam, seed, &mut out);
        out
    }

    #[test]
    fn flat_is_flat() {
        assert!(filled(&Background::Flat(0.3), 1)
            .iter()
            .all(|&v| v == 0.3f32));
    }

    #[test]
    fn clutter_is_deterministic_and_seeded() {
        let bg = Background::Clutter { density: 1.0 };
        let a = filled(&bg, 5);
        assert_eq!(a, filled(&bg, 5));
        assert_ne!(a, filled(&bg, 6));
        // It is textured: a real spread of levels.
        let mean = a.iter().sum::<f32>() / a.len() as f32;
        let var = a.iter().map(|v| (v - mean) * (v - mean)).sum::<f32>() / a.len() as f32;
        assert!(var.sqrt() > 0.05, "std {}", var.sqrt());
    }

    #[test]
    fn round_shapes_are_listed_without_changing_the_fill() {
        let bg = Background::Clutter { density: 2.0 };
        let cam = Camera::default();
        let shapes = bg.round_shapes(&cam, 9);
        assert!(shapes.iter().any(|s| s.kind == RoundKind::Dot));
        assert!(shapes.iter().any(|s| s.kind == RoundKind::Ellipse));
        assert_eq!(shapes, bg.round_shapes(&cam, 9));
        // Listing replays the same draws: the fill is unchanged.
        let out = filled(&bg, 9);
        let mut plain = vec![0.0; cam.width * cam.height];
        clutter(cam.width, cam.height, 2.0, 9, &mut plain);
        assert_eq!(out, plain);
        assert!(Background::Flat(0.5).round_shapes(&cam, 9).is_empty());
    }

    #[test]
    fn image_is_stretched() {
        let img = GrayImage::from_raw(2, 1, vec![0, 255]).unwrap_or_default();
        let bg = Background::Image(img);
        assert!(bg.validate().is_ok());
        let out = filled(&bg, 0);
        assert_eq!(out[0], 0.0);
        assert_eq!(out[639], 1.0);
        assert!(Background::Image(GrayImage::default()).validate().is_err());
    }

    #[test]
    fn patterns_and_foliage() {
        use crate::pattern::Lattice;
        let cam = Camera::default();
        let pattern = Pattern::facing(&cam, Lattice::Square, 20.0, 1.0);
        let bg = Background::Pattern {
            base: Box::new(Background::Flat(0.3)),
            pattern,
        };
        assert!(bg.validate().is_ok());
        let out = filled(&bg, 1);
        assert!((out[240 * 640 + 320] - 0.06).abs() < 1e-4);
        let bad = Background::Pattern {
            base: Box::new(Background::Clutter { density: -1.0 }),
            pattern,
        };
        assert!(bad.validate().is_err());
        let leaves = Background::Foliage { leaf_px: 12.0 };
        assert!(leaves.validate().is_ok());
        let a = filled(&leaves, 4);
        assert_eq!(a, filled(&leaves, 4));
        let mean = a.iter().sum::<f32>() / a.len() as f32;
        let var = a.iter().map(|v| (v - mean) * (v - mean)).sum::<f32>() / a.len() as f32;
        assert!(var.sqrt() > 0.1, "std {}", var.sqrt());
        assert!(Background::Foliage { leaf_px: 1.0 }.validate().is_err());
    }

    #[test]
    fn shape_distances() {
        let r = Shape::Rect {
            c: [0.0, 0.0],
            half: [2.0, 1.0],
            dir: [1.0, 0.0],
        };
        assert_eq!(r.sdf([3.0, 0.0]), 1.0);
        assert_eq!(r.sdf([0.0, 0.0]), -1.0);
        let l = Shape::Line {
            a: [0.0, 0.0],
            b: [10.0, 0.0],
            half: 1.0,
        };
        assert_eq!(l.sdf([5.0, 3.0]), 2.0);
        let e = Shape::Ellipse {
            c: [0.0, 0.0],
            ax: [4.0, 2.0],
            dir: [1.0, 0.0],
        };
        assert!(e.sdf([4.0, 0.0]).abs() < 1e-9 && e.sdf([0.0, 3.0]) > 0.0);
    }
}
