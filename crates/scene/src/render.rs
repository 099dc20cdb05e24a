//! Rasterising a scene into an 8-bit frame.
//!
//! 1. The background fills a linear reflectance map (`f32` per pixel).
//! 2. Each target is drawn over it by inverse homography: a pixel centre is mapped back to
//!    target units, where paper and discs are tested exactly. The pixel's footprint on the
//!    target is bounded through the local Jacobian of that map; a pixel whose footprint is
//!    farther than that bound from every paper and disc edge is uniform and takes one sample,
//!    the others (edge pixels) take 4 x 4 subsamples, each mapped exactly (box filter over
//!    the pixel). Subsamples that miss the paper see what was there before.
//!    A moving target is drawn at one instant per pixel of travel (up to 128) during the
//!    exposure, averaged.
//! 3. [`super::effects`] lights, blurs, adds noise and quantises.

use super::math::{self, Mat3};
use super::{effects, sub_seed, Camera, GrayImage, MarkerPose, PlacedTarget, Scene};

/// Subsamples per side for edge pixels.
const SUPERSAMPLE: usize = 4;

/// Most instants averaged for a moving target.
const MAX_INSTANTS: usize = 128;

/// How far (pixels) the paper's corners move between `pt.pose` and `end`, at most; a corner
/// behind the camera at either end counts as a long way.
fn travel_px(cam: &Camera, pt: &PlacedTarget, end: &MarkerPose) -> f64 {
    let [x0, y0, x1, y1] = pt.target.paper_rect();
    [[x0, y0], [x1, y0], [x1, y1], [x0, y1], pt.target.anchor]
        .iter()
        .map(|&c| {
            match (
                cam.project(pt.point_m(&pt.pose, c)),
                cam.project(pt.point_m(end, c)),
            ) {
                (Some(a), Some(b)) => (a[0] - b[0]).hypot(a[1] - b[1]),
                _ => MAX_INSTANTS as f64,
            }
        })
        .fold(0.0, f64::max)
}

/// Renders `scene` (see the module docs). An invalid camera yields an empty 0 x 0 image;
/// invalid targets are skipped.
pub(crate) fn render_image(scene: &Scene) -> GrayImage {
    let cam = &scene.camera;
    if cam.validate().is_err() {
        return GrayImage::default();
    }
    let (w, h) = (cam.width, cam.height);
    let mut buf = vec![0.0f32; w * h];
    scene
        .background
        .fill(cam, sub_seed(scene.seed, 1), &mut buf);
    for pt in &scene.targets {
        if pt.validate().is_err() {
            continue;
        }
        draw_placed(&mut buf, cam, pt);
    }
    let e = &scene.effects;
    effects::apply_lighting(e, cam, &mut buf);
    effects::apply_blur(e, w, h, &mut buf);
    let data = effects::apply_sensor(e, cam, sub_seed(scene.seed, 2), &mut buf);
    GrayImage {
        width: w,
        height: h,
        data,
    }
}

/// Draws one placed target (averaged over the exposure if it moves).
fn draw_placed(buf: &mut [f32], cam: &Camera, pt: &PlacedTarget) {
    let Some(end) = pt.motion_to else {
        if let Some(layer) = TargetLayer::new(cam, pt, &pt.pose) {
            layer.draw(buf, None, 1.0);
        }
        return;
    };
    // Instants: one per pixel of the farthest-moving paper corner's travel, 2..=128.
    let n = (travel_px(cam, pt, &end).ceil() as usize + 1).clamp(2, MAX_INSTANTS);
    let base = buf.to_vec();
    let mut acc = vec![0.0f32; buf.len()];
    let weight = 1.0 / n as f32;
    for i in 0..n {
        let s = (i as f64 + 0.5) / n as f64;
        let pose = pt.pose.lerp(&end, s);
        if let Some(layer) = TargetLayer::new(cam, pt, &pose) {
            layer.draw(&mut acc, Some(&base), weight);
        }
    }
    for (b, a) in buf.iter_mut().zip(&acc) {
        *b += a;
    }
}

/// One target at one pose, ready to rasterise.
struct TargetLayer<'a> {
    pt: &'a PlacedTarget,
    hinv: Mat3,
    rect: [f64; 4],
    bbox: [usize; 4],
    width: usize,
    paper: f32,
    ink: f32,
}

impl<'a> TargetLayer<'a> {
    fn new(cam: &Camera, pt: &'a PlacedTarget, pose: &MarkerPose) -> Option<Self> {
        let h = pt.homography(cam, pose);
        let hinv = math::inverse(&h)?;
        let rect = pt.target.paper_rect();
        let corners = [
            [rect[0], rect[1]],
            [rect[2], rect[1]],
            [rect[2], rect[3]],
            [rect[0], rect[3]],
        ];
        let (w, hgt) = (cam.width as f64, cam.height as f64);
        let mut b = [
            f64::INFINITY,
            f64::INFINITY,
            f64::NEG_INFINITY,
            f64::NEG_INFINITY,
        ];
        let mut all_front = true;
        let mut any_front = false;
        for c in corners {
            let q = math::mul_vec(&h, [c[0], c[1], 1.0]);
            if q[2] > 0.0 {
                any_front = true;
                let (x, y) = (q[0] / q[2], q[1] / q[2]);
                b = [b[0].min(x), b[1].min(y), b[2].max(x), b[3].max(y)];
            } else {
                all_front = false;
            }
        }
        if !any_front {
            return None;
        }
        if !all_front {
            // Part of the paper is behind the camera: its image is unbounded.
            b = [0.0, 0.0, w, hgt];
        }
        if b[2] < -1.0 || b[3] < -1.0 || b[0] > w || b[1] > hgt {
            return None;
        }
        let clamp = |v: f64, hi: f64| v.clamp(0.0, hi) as usize;
        let bbox = [
            clamp((b[0] - 1.0).floor(), w - 1.0),
            clamp((b[1] - 1.0).floor(), hgt - 1.0),
            clamp((b[2] + 1.0).ceil(), w - 1.0),
            clamp((b[3] + 1.0).ceil(), hgt - 1.0),
        ];
        Some(Self {
            pt,
            hinv,
            rect,
            bbox,
            width: cam.width,
            paper: pt.target.paper.clamp(0.0, 1.5) as f32,
            ink: pt.target.ink.clamp(0.0, 1.5) as f32,
        })
    }

    /// Target coordinates of pixel position (x, y), or `None` behind the camera.
    #[inline]
    fn to_target(&self, x: f64, y: f64) -> Option<[f64; 3]> {
        let q = math::mul_vec(&self.hinv, [x, y, 1.0]);
        (q[2] > 0.0).then(|| [q[0] / q[2], q[1] / q[2], q[2]])
    }

    /// Reflectance at target point (s, t), or `None` off the paper.
    #[inline]
    fn value_at(&self, s: f64, t: f64) -> Option<f32> {
        let r = &self.rect;
        if !(s >= r[0] && s <= r[2] && t >= r[1] && t <= r[3]) {
            return None;
        }
        let ink = self.pt.target.discs.iter().any(|d| {
            let (dx, dy) = (s - d.center[0], t - d.center[1]);
            let rad = d.diameter / 2.0;
            dx * dx + dy * dy <= rad * rad
        });
        Some(if ink { self.ink } else { self.paper })
    }

    /// The pixel's value, `under` being what lies beneath the paper.
    fn shade(&self, x: f64, y: f64, under: f32) -> f32 {
        if let Some([s, t, wq]) = self.to_target(x, y) {
            // Jacobian of pixel -> target at the centre: d(s)/dx = (H'[0][0] - s H'[2][0]) / w'.
            let hi = &self.hinv;
            let sx = (hi[0][0] - s * hi[2][0]) / wq;
            let sy = (hi[0][1] - s * hi[2][1]) / wq;
            let tx = (hi[1][0] - t * hi[2][0]) / wq;
            let ty = (hi[1][1] - t * hi[2][1]) / wq;
            // Half the pixel's footprint, with a margin for the second-order terms.
            let rho = 0.5 * (sx.abs() + sy.abs()).hypot(tx.abs() + ty.abs()) * 1.25 + 1e-9;
            if let Some(v) = self.uniform_value(s, t, rho) {
                return v.unwrap_or(under);
            }
        }
        // Edge pixel (or partly behind the camera): supersample.
        let n = SUPERSAMPLE;
        let mut acc = 0.0f32;
        for j in 0..n {
            let yy = y + (j as f64 + 0.5) / n as f64 - 0.5;
            for i in 0..n {
                let xx = x + (i as f64 + 0.5) / n as f64 - 0.5;
                acc += self
                    .to_target(xx, yy)
                    .and_then(|[s, t, _]| self.value_at(s, t))
                    .unwrap_or(under);
            }
        }
        acc / (n * n) as f32
    }

    /// If every point within `rho` of (s, t) has the same value: `Some(Some(v))` on the paper,
    /// `Some(None)` off it; `None` if an edge is that close.
    #[inline]
    fn uniform_value(&self, s: f64, t: f64, rho: f64) -> Option<Option<f32>> {
        let r = &self.rect;
        let inside = (s - r[0]).min(r[2] - s).min(t - r[1]).min(r[3] - t);
        if inside < -rho {
            return Some(None);
        }
        if inside <= rho {
            return None;
        }
        let mut ink = false;
        for d in &self.pt.target.discs {
            let rad = d.diameter / 2.0;
            let (dx, dy) = (s - d.center[0], t - d.center[1]);
            let reach = rad + rho;
            let d2 = dx * dx + dy * dy;
            if d2 > reach * reach {
                continue;
            }
            let dist = d2.sqrt() - rad;
            if dist.abs() <= rho {
                return None;
            }
            ink = true;
        }
        Some(Some(if ink { self.ink } else { self.paper }))
    }

    /// Draws into `out`: directly (`base = None`, weight 1), or adds `weight * (value - base)`
    /// for one instant of a moving target.
    fn draw(&self, out: &mut [f32], base: Option<&[f32]>, weight: f32) {
        let [x0, y0, x1, y1] = self.bbox;
        for y in y0..=y1 {
            for x in x0..=x1 {
                let i = y * self.width + x;
                match base {
                    None => {
                        let under = out[i];
                        out[i] = self.shade(x as f64, y as f64, under);
                    }
                    Some(b) => {
                        let under = b[i];
                        out[i] += weight * (self.shade(x as f64, y as f64, under) - under);
                    }
                }
            }
        }
    }
}
