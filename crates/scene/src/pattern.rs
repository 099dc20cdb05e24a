//! Regular dot patterns on a plane seen in perspective: dot lattices (speaker grilles),
//! perforated panels and polka dots, the marker-free scenes most likely to look like a set of
//! circles to a detector.
//!
//! A [`Pattern`] is a plane at a [`MarkerPose`] (its origin is the pose's anchor, its axes the
//! pose's target axes) carrying dots at the points of a [`Lattice`] of pitch `pitch_m`,
//! optionally limited to a rectangular panel. [`Background::Pattern`](crate::Background)
//! draws it over another background. Each pixel centre is mapped back onto the plane by the
//! inverse homography; the nearest dots (the lattice point's neighbours, so per-dot jitter is
//! honoured) give a signed distance, which antialiases the dot edge over the pixel's
//! footprint. Where a dot is smaller than a pixel the pattern fades to its mean level (what a
//! real sensor integrates), so far, dense lattices do not alias into moiré that no camera
//! would show.

use super::math::{self, Mat3};
use super::{Camera, MarkerPose, SceneError};

/// The arrangement of the dots.
#[derive(Clone, Copy, Debug, PartialEq, Eq)]
pub enum Lattice {
    /// Rows and columns at the pitch.
    Square,
    /// Hexagonal: rows `pitch * sqrt(3) / 2` apart, every other row shifted by half a pitch
    /// (the densest packing: most speaker grilles and perforated sheets).
    Hex,
    /// The square lattice turned by 45 degrees in its plane.
    Diamond,
}

impl Lattice {
    /// Every lattice, in a fixed order.
    pub const ALL: [Lattice; 3] = [Lattice::Square, Lattice::Hex, Lattice::Diamond];

    /// Its name: `square`, `hex`, `diamond`.
    pub fn name(self) -> &'static str {
        match self {
            Lattice::Square => "square",
            Lattice::Hex => "hex",
            Lattice::Diamond => "diamond",
        }
    }

    /// Area of one lattice cell in pitch² (1 for square lattices, `sqrt(3) / 2` for hex).
    fn cell_area(self) -> f64 {
        match self {
            Lattice::Hex => 3f64.sqrt() / 2.0,
            _ => 1.0,
        }
    }
}

/// Dots at the points of a lattice on a plane (see the module docs).
#[derive(Clone, Copy, Debug, PartialEq)]
pub struct Pattern {
    /// The arrangement.
    pub lattice: Lattice,
    /// Where the plane's origin is and how the plane is turned (yaw = pitch = 0: facing the
    /// camera).
    pub pose: MarkerPose,
    /// Distance between neighbouring dots, metres.
    pub pitch_m: f64,
    /// Dot diameter as a fraction of the pitch (0..1; above 1 neighbours merge).
    pub dot: f64,
    /// Reflectance of the dots (0..1.5).
    pub dot_level: f64,
    /// Reflectance between the dots (0..1.5).
    pub ground_level: f64,
    /// Random displacement of each dot, fraction of the pitch (0..=0.3), from the scene's seed.
    pub jitter: f64,
    /// Random relative spread of each dot's diameter (0..=0.5): diameter times `1 +- spread`.
    pub size_jitter: f64,
    /// Half width and half height of the panel carrying the dots, metres, centred on the
    /// origin; `None`: the plane is unbounded.
    pub half_extent_m: Option<[f64; 2]>,
}

impl Pattern {
    /// A `lattice` of dots `pitch_px` apart (at the anchor, when facing the camera), the plane's
    /// origin `distance_m` straight ahead, facing the camera; dots of `dot` x pitch, black
    /// (0.06) on white paper (0.85); no jitter; unbounded.
    pub fn facing(camera: &Camera, lattice: Lattice, pitch_px: f64, distance_m: f64) -> Self {
        Self {
            lattice,
            pose: MarkerPose::facing(distance_m),
            pitch_m: pitch_px * distance_m / camera.fx.max(1e-9),
            dot: 0.5,
            dot_level: super::DEFAULT_INK,
            ground_level: super::DEFAULT_PAPER,
            jitter: 0.0,
            size_jitter: 0.0,
            half_extent_m: None,
        }
    }

    /// Checks every value for finiteness and range.
    pub fn validate(&self) -> Result<(), SceneError> {
        let bad = |key: &str, what: String| SceneError::new(format!("pattern.{key}"), what);
        self.pose.validate().map_err(|e| e.within("pattern"))?;
        if !(self.pitch_m.is_finite() && self.pitch_m > 0.0) {
            return Err(bad(
                "pitch_m",
                format!("must be positive, got {}", self.pitch_m),
            ));
        }
        if !(self.dot.is_finite() && (0.0..=2.0).contains(&self.dot)) {
            return Err(bad("dot", format!("must be in 0..=2, got {}", self.dot)));
        }
        for (key, v) in [
            ("dot_level", self.dot_level),
            ("ground_level", self.ground_level),
        ] {
            if !(v.is_finite() && (0.0..=1.5).contains(&v)) {
                return Err(bad(key, format!("must be in 0..=1.5, got {v}")));
            }
        }
        if !(self.jitter.is_finite() && (0.0..=0.3).contains(&self.jitter)) {
            return Err(bad(
                "jitter",
                format!("must be in 0..=0.3, got {}", self.jitter),
            ));
        }
        if !(self.size_jitter.is_finite() && (0.0..=0.5).contains(&self.size_jitter)) {
            return Err(bad(
                "size_jitter",
                format!("must be in 0..=0.5, got {}", self.size_jitter),
            ));
        }
        if let Some([hx, hy]) = self.half_extent_m {
            if !(hx.is_finite() && hy.is_finite() && hx > 0.0 && hy > 0.0) {
                return Err(bad(
                    "half_extent_m",
                    format!("must be positive, got [{hx}, {hy}]"),
                ));
            }
        }
        Ok(())
    }

    /// The homography from plane metres `(s, t, 1)` to homogeneous pixels: `K [R e1 | R e2 | t]`.
    fn homography(&self, camera: &Camera) -> Mat3 {
        let r = self.pose.rotation();
        let t = self.pose.translation();
        let m = [
            [r[0][0], r[0][1], t[0]],
            [r[1][0], r[1][1], t[1]],
            [r[2][0], r[2][1], t[2]],
        ];
        math::mul(&camera.matrix(), &m)
    }

    /// Draws the pattern over `out` (`width * height` of `camera`, already holding what lies
    /// behind the panel); per-dot jitter comes from `seed`. An invalid pattern draws nothing.
    pub fn draw(&self, camera: &Camera, seed: u64, out: &mut [f32]) {
        let (w, h) = (camera.width, camera.height);
        if out.len() != w * h || self.validate().is_err() {
            return;
        }
        let Some(hinv) = math::inverse(&self.homography(camera)) else {
            return;
        };
        let pitch = self.pitch_m;
        let radius = self.dot / 2.0;
        let fill = (std::f64::consts::PI * radius * radius / self.lattice.cell_area()).min(1.0);
        let (dot_v, ground_v) = (self.dot_level, self.ground_level);
        let mean = ground_v + (dot_v - ground_v) * fill;
        for y in 0..h {
            for x in 0..w {
                let (fx, fy) = (x as f64, y as f64);
                let q = math::mul_vec(&hinv, [fx, fy, 1.0]);
                if q[2] <= 0.0 {
                    continue;
                }
                let (s, t) = (q[0] / q[2], q[1] / q[2]);
                // Plane metres per pixel: the square root of the Jacobian's determinant.
                let sx = (hinv[0][0] - s * hinv[2][0]) / q[2];
                let sy = (hinv[0][1] - s * hinv[2][1]) / q[2];
                let tx = (hinv[1][0] - t * hinv[2][0]) / q[2];
                let ty = (hinv[1][1] - t * hinv[2][1]) / q[2];
                let rho = (sx * ty - sy * tx).abs().sqrt().max(1e-12);
                let panel = match self.half_extent_m {
                    Some([hx, hy]) => {
                        let d = (s.abs() - hx).max(t.abs() - hy);
                        (0.5 - d / rho).clamp(0.0, 1.0)
                    }
                    None => 1.0,
                };
                if panel <= 0.0 {
                    continue;
                }
                let rho_u = rho / pitch;
                let (u, v) = (s / pitch, t / pitch);
                // Sharp dots while the pixel is under half a dot across, the mean level once
                // it spans a whole dot, a blend between.
                let fade = if radius > 0.0 {
                    (rho_u / radius - 1.0).clamp(0.0, 1.0)
                } else {
                    1.0
                };
                let sharp = if fade < 1.0 {
                    let sd = self.signed_distance(u, v, seed);
                    let cover = (0.5 - sd / rho_u).clamp(0.0, 1.0);
                    ground_v + (dot_v - ground_v) * cover
                } else {
                    mean
                };
                let value = sharp + (mean - sharp) * fade;
                let px = &mut out[y * w + x];
                *px += ((value as f32) - *px) * panel as f32;
            }
        }
    }

    /// Signed distance (pitch units, negative inside) from plane point (`u`, `v`) (pitch
    /// units) to the nearest dot, among the lattice point nearest and its neighbours.
    fn signed_distance(&self, u: f64, v: f64, seed: u64) -> f64 {
        let row = 3f64.sqrt() / 2.0;
        // The point in the lattice's own coordinates, and how to place lattice point (i, j).
        let (a, b) = match self.lattice {
            Lattice::Square => (u, v),
            Lattice::Diamond => (
                (u + v) * std::f64::consts::FRAC_1_SQRT_2,
                (v - u) * std::f64::consts::FRAC_1_SQRT_2,
            ),
            Lattice::Hex => {
                let j = v / row;
                (u - 0.5 * j, j)
            }
        };
        let place = |i: f64, j: f64| -> [f64; 2] {
            match self.lattice {
                Lattice::Square | Lattice::Diamond => [i, j],
                Lattice::Hex => [i + 0.5 * j, j * row],
            }
        };
        // The query point in the same frame as `place` gives.
        let p = match self.lattice {
            Lattice::Square => [u, v],
            Lattice::Diamond => [a, b],
            Lattice::Hex => [u, v],
        };
        let (i0, j0) = (a.round(), b.round());
        let mut best = f64::INFINITY;
        for dj in -1..=1 {
            for di in -1..=1 {
                let (i, j) = (i0 + f64::from(di), j0 + f64::from(dj));
                let mut c = place(i, j);
                let mut r = self.dot / 2.0;
                if self.jitter > 0.0 || self.size_jitter > 0.0 {
                    let [h1, h2, h3] = cell_hash(i as i64, j as i64, seed);
                    c[0] += self.jitter * (2.0 * h1 - 1.0);
                    c[1] += self.jitter * (2.0 * h2 - 1.0);
                    r *= 1.0 + self.size_jitter * (2.0 * h3 - 1.0);
                }
                let (dx, dy) = (p[0] - c[0], p[1] - c[1]);
                best = best.min((dx * dx + dy * dy).sqrt() - r);
            }
        }
        best
    }
}

/// Three uniforms in 0..1 for lattice cell (`i`, `j`) under `seed`.
fn cell_hash(i: i64, j: i64, seed: u64) -> [f64; 3] {
    let base = super::sub_seed(seed, (i as u64).wrapping_mul(0x1F1F_1F1F) ^ (j as u64));
    let unit = |k: u64| (super::sub_seed(base, k) >> 11) as f64 / (1u64 << 53) as f64;
    [unit(1), unit(2), unit(3)]
}

#[cfg(test)]
mod tests {
    use super::*;

    fn drawn(p: &Pattern) -> Vec<f32> {
        let cam = Camera::default();
        let mut out = vec![0.5f32; cam.width * cam.height];
        p.draw(&cam, 3, &mut out);
        out
    }

    #[test]
    fn a_facing_square_lattice_puts_dots_at_the_pitch() {
        let cam = Camera::default();
        // 20 px pitch, dots of 10 px, the plane's origin on the principal point.
        let p = Pattern::facing(&cam, Lattice::Square, 20.0, 1.0);
        let out = drawn(&p);
        let at = |x: usize, y: usize| out[y * cam.width + x];
        // Lattice points at (320 + 20 i, 240 + 20 j) are ink; cell centres between are paper.
        for (x, y) in [(320, 240), (340, 240), (300, 260), (420, 140)] {
            assert!((at(x, y) - 0.06).abs() < 1e-4, "({x}, {y}): {}", at(x, y));
        }
        for (x, y) in [(330, 250), (310, 230), (410, 150)] {
            assert!((at(x, y) - 0.85).abs() < 1e-4, "({x}, {y}): {}", at(x, y));
        }
        // The mean over whole cells is the mean level: pi r² of each unit cell is ink.
        let (mut sum, mut n) = (0.0f64, 0);
        for y in 230..430 {
            for x in 230..430 {
                sum += f64::from(at(x, y));
                n += 1;
            }
        }
        let fill = std::f64::consts::PI * 0.25 * 0.25;
        let want = 0.85 + (0.06 - 0.85) * fill;
        assert!((sum / n as f64 - want).abs() < 0.005, "{}", sum / n as f64);
    }

    #[test]
    fn hex_rows_are_offset_and_diamond_is_turned() {
        let cam = Camera::default();
        let out = drawn(&Pattern::facing(&cam, Lattice::Hex, 20.0, 1.0));
        let at = |o: &[f32], x: f64, y: f64| o[y.round() as usize * cam.width + x.round() as usize];
        let row = 20.0 * 3f64.sqrt() / 2.0;
        // Row 1 is shifted by half a pitch: (330, 240 + row) is a dot, (320, 240 + row) is not.
        assert!(at(&out, 330.0, 240.0 + row) < 0.1);
        assert!(at(&out, 320.0, 240.0 + row) > 0.8);
        let out = drawn(&Pattern::facing(&cam, Lattice::Diamond, 20.0, 1.0));
        let d = 20.0 * std::f64::consts::FRAC_1_SQRT_2;
        // Neighbours along the diagonals; (340, 240) is a cell centre of the turned lattice.
        assert!(at(&out, 320.0 + d, 240.0 + d) < 0.1);
        assert!(at(&out, 320.0 + 2.0 * d, 240.0) < 0.1);
        assert!(at(&out, 330.0, 240.0) > 0.8);
    }

    #[test]
    fn panels_jitter_and_far_lattices() {
        let cam = Camera::default();
        let mut p = Pattern::facing(&cam, Lattice::Square, 20.0, 1.0);
        // A panel 100 px across (50 px half width at 1 m: 50 / 604 m).
        let half = 50.0 / 604.0;
        p.half_extent_m = Some([half, half]);
        let out = drawn(&p);
        assert_eq!(out[240 * cam.width + 100], 0.5);
        assert!((out[240 * cam.width + 320] - 0.06).abs() < 1e-4);
        // Jitter is deterministic per seed and moves the dots.
        p.half_extent_m = None;
        p.jitter = 0.2;
        p.size_jitter = 0.3;
        let a = drawn(&p);
        assert_eq!(a, drawn(&p));
        assert_ne!(a, drawn(&Pattern { jitter: 0.0, ..p }));
        // Dots of a fifth of a pixel: the plain mean level everywhere, no aliasing.
        let far = Pattern::facing(&cam, Lattice::Hex, 0.4, 1.0);
        let out = drawn(&far);
        let lo = out.iter().copied().fold(f32::INFINITY, f32::min);
        let hi = out.iter().copied().fold(f32::NEG_INFINITY, f32::max);
        assert!(hi - lo < 1e-4, "{lo}..{hi}");
        assert!(Pattern { dot: -1.0, ..far }.validate().is_err());
        assert!(Pattern { jitter: 0.5, ..far }.validate().is_err());
    }
}
