//! Lighting, blur, noise and exposure, applied to the scene's reflectance map in linear light
//! and quantised to 8 bits at the end.
//!
//! The order, with `L` the linear value (1.0 = white paper under unit light):
//!
//! 1. lighting on the scene: `L = L * gradient * shadow + spot`;
//! 2. optics: motion blur, then defocus;
//! 3. sensor: vignetting, `DN = 255 * gain * L`, Gaussian noise with variance
//!    `noise_sigma² + noise_shot * DN`;
//! 4. processing: unsharp-mask sharpening, contrast about mid-grey
//!    `DN = 128 + contrast * (DN - 128)`, `DN += offset`, then clamping to 0..255 and rounding.
//!
//! Kernels (documented approximations):
//!
//! * motion blur: a box of `length_px` along `angle_deg`, sampled every pixel or less with
//!   bilinear interpolation (edges clamped);
//! * defocus: a uniform disc (pillbox) of `defocus_radius_px`, each tap weighted by the
//!   fraction of its pixel the disc covers (up to radius 8 px); larger radii use three
//!   separable box passes with the same variance (`r² / 4`), a Gaussian-like approximation;
//! * sharpening: `I + sharpen * (I - B3(I))` with the 3 x 3 binomial blur `B3`.

use rand::Rng;
use rand::SeedableRng;
use rand_pcg::Pcg64;

use super::{Camera, SceneError};

/// Linear motion blur.
#[derive(Clone, Copy, Debug, PartialEq)]
pub struct MotionBlur {
    /// Length of the smear, pixels.
    pub length_px: f64,
    /// Its direction, degrees from the image x axis towards +y (down).
    pub angle_deg: f64,
}

/// A hard shadow edge: the half-plane on the normal's side of a line is darkened.
#[derive(Clone, Copy, Debug, PartialEq)]
pub struct Shadow {
    /// A point of the edge, pixels.
    pub point_px: [f64; 2],
    /// Direction of the edge's normal pointing into the shadow, degrees from +x towards +y.
    pub angle_deg: f64,
    /// Light left in the shadow (0 = black, 1 = no shadow).
    pub factor: f64,
    /// Width of the smooth transition (smoothstep) across the edge, pixels.
    pub penumbra_px: f64,
}

/// A bright (or, with a negative amplitude, dark) Gaussian light spot added to the scene.
#[derive(Clone, Copy, Debug, PartialEq)]
pub struct LightSpot {
    /// Centre, pixels.
    pub center_px: [f64; 2],
    /// Standard deviation of the Gaussian, pixels.
    pub radius_px: f64,
    /// Added linear value at the centre (1.0 = white paper).
    pub amplitude: f64,
}

/// A linear illumination gradient across the frame.
#[derive(Clone, Copy, Debug, PartialEq)]
pub struct Gradient {
    /// Direction of increasing light, degrees from +x towards +y.
    pub angle_deg: f64,
    /// Illumination is `1 + amplitude * u`, `u` running from -1 to 1 across the frame along
    /// the direction (clamped at 0).
    pub amplitude: f64,
}

/// Every optional degradation; [`Effects::none`] (the default) is a perfect camera.
#[derive(Clone, Copy, Debug, PartialEq)]
pub struct Effects {
    /// Camera or scene motion blur.
    pub motion_blur: Option<MotionBlur>,
    /// Defocus disc radius, pixels (0 = sharp).
    pub defocus_radius_px: f64,
    /// Read noise standard deviation, in 8-bit levels.
    pub noise_sigma: f64,
    /// Shot noise: variance added per level of signal (variance = sigma² + shot * DN).
    pub noise_shot: f64,
    /// Exposure gain (1 = white paper at 255 * its reflectance).
    pub gain: f64,
    /// Added to every pixel after contrast, in 8-bit levels.
    pub offset: f64,
    /// Contrast about level 128 (1 = unchanged).
    pub contrast: f64,
    /// Illumination gradient.
    pub gradient: Option<Gradient>,
    /// Hard shadow edge.
    pub shadow: Option<Shadow>,
    /// Light spot.
    pub spot: Option<LightSpot>,
    /// Vignetting: light falls as `1 - vignetting * (r / r_corner)²` from the principal
    /// point, so the corners get `1 - vignetting`.
    pub vignetting: f64,
    /// Unsharp-mask amount (0 = none).
    pub sharpen: f64,
}

impl Default for Effects {
    fn default() -> Self {
        Self::none()
    }
}

impl Effects {
    /// No degradation at all.
    pub fn none() -> Self {
        Self {
            motion_blur: None,
            defocus_radius_px: 0.0,
            noise_sigma: 0.0,
            noise_shot: 0.0,
            gain: 1.0,
            offset: 0.0,
            contrast: 1.0,
            gradient: None,
            shadow: None,
            spot: None,
            vignetting: 0.0,
            sharpen: 0.0,
        }
    }

    /// Mild, typical camera degradations: read noise 2 levels, shot noise 0.04, vignetting
    /// 0.2.
    pub fn typical() -> Self {
        Self::none().noise(2.0).shot_noise(0.04).vignetting(0.2)
    }

    /// With motion blur of `length_px` along `angle_deg`.
    pub fn motion_blur(mut self, length_px: f64, angle_deg: f64) -> Self {
        self.motion_blur = Some(MotionBlur {
            length_px,
            angle_deg,
        });
        self
    }

    /// With defocus of disc radius `radius_px`.
    pub fn defocus(mut self, radius_px: f64) -> Self {
        self.defocus_radius_px = radius_px;
        self
    }

    /// With Gaussian read noise of `sigma` levels.
    pub fn noise(mut self, sigma: f64) -> Self {
        self.noise_sigma = sigma;
        self
    }

    /// With shot noise of variance `k * DN`.
    pub fn shot_noise(mut self, k: f64) -> Self {
        self.noise_shot = k;
        self
    }

    /// With exposure gain `gain`.
    pub fn gain(mut self, gain: f64) -> Self {
        self.gain = gain;
        self
    }

    /// With `offset` levels added.
    pub fn offset(mut self, offset: f64) -> Self {
        self.offset = offset;
        self
    }

    /// With contrast `contrast` about level 128.
    pub fn contrast(mut self, contrast: f64) -> Self {
        self.contrast = contrast;
        self
    }

    /// With an illumination gradient.
    pub fn gradient(mut self, amplitude: f64, angle_deg: f64) -> Self {
        self.gradient = Some(Gradient {
            angle_deg,
            amplitude,
        });
        self
    }

    /// With a shadow edge through `point_px`, darkening the side `angle_deg` points to by
    /// `factor`, with a `penumbra_px` wide transition.
    pub fn shadow(
        mut self,
        point_px: [f64; 2],
        angle_deg: f64,
        factor: f64,
        penumbra_px: f64,
    ) -> Self {
        self.shadow = Some(Shadow {
            point_px,
            angle_deg,
            factor,
            penumbra_px,
        });
        self
    }

    /// With a light spot of `amplitude` at `center_px` (Gaussian, `radius_px` sigma).
    pub fn spot(mut self, center_px: [f64; 2], radius_px: f64, amplitude: f64) -> Self {
        self.spot = Some(LightSpot {
            center_px,
            radius_px,
            amplitude,
        });
        self
    }

    /// With vignetting `v` (corners get `1 - v` of the light).
    pub fn vignetting(mut self, v: f64) -> Self {
        self.vignetting = v;
        self
    }

    /// With unsharp masking of `amount`.
    pub fn sharpen(mut self, amount: f64) -> Self {
        self.sharpen = amount;
        self
    }

    /// Checks every value for finiteness and sensible ranges.
    pub fn validate(&self) -> Result<(), SceneError> {
        let bad = |key: &str, v: f64, what: &str| {
            SceneError::new(format!("effects.{key}"), format!("must be {what}, got {v}"))
        };
        let nonneg = |key: &str, v: f64| {
            if v.is_finite() && v >= 0.0 {
                Ok(())
            } else {
                Err(bad(key, v, "finite and >= 0"))
            }
        };
        let finite = |key: &str, v: f64| {
            if v.is_finite() {
                Ok(())
            } else {
                Err(bad(key, v, "finite"))
            }
        };
        if let Some(m) = &self.motion_blur {
            if !(m.length_px.is_finite() && (0.0..=200.0).contains(&m.length_px)) {
                return Err(bad("motion_blur.length_px", m.length_px, "in 0..=200"));
            }
            finite("motion_blur.angle_deg", m.angle_deg)?;
        }
        if !(self.defocus_radius_px.is_finite() && (0.0..=100.0).contains(&self.defocus_radius_px))
        {
            return Err(bad(
                "defocus_radius_px",
                self.defocus_radius_px,
                "in 0..=100",
            ));
        }
        nonneg("noise_sigma", self.noise_sigma)?;
        nonneg("noise_shot", self.noise_shot)?;
        nonneg("gain", self.gain)?;
        finite("offset", self.offset)?;
        finite("contrast", self.contrast)?;
        if let Some(g) = &self.gradient {
            finite("gradient.angle_deg", g.angle_deg)?;
            finite("gradient.amplitude", g.amplitude)?;
        }
        if let Some(s) = &self.shadow {
            finite("shadow.point_px", s.point_px[0])?;
            finite("shadow.point_px", s.point_px[1])?;
            finite("shadow.angle_deg", s.angle_deg)?;
            nonneg("shadow.factor", s.factor)?;
            nonneg("shadow.penumbra_px", s.penumbra_px)?;
        }
        if let Some(s) = &self.spot {
            finite("spot.center_px", s.center_px[0])?;
            finite("spot.center_px", s.center_px[1])?;
            if !(s.radius_px.is_finite() && s.radius_px > 0.0) {
                return Err(bad("spot.radius_px", s.radius_px, "positive"));
            }
            finite("spot.amplitude", s.amplitude)?;
        }
        if !(self.vignetting.is_finite() && (0.0..=1.0).contains(&self.vignetting)) {
            return Err(bad("vignetting", self.vignetting, "in 0..=1"));
        }
        nonneg("sharpen", self.sharpen)?;
        Ok(())
    }
}

/// `v` if finite, else `default`.
fn fin(v: f64, default: f64) -> f64 {
    if v.is_finite() {
        v
    } else {
        default
    }
}

/// Applies lighting (gradient, shadow, spot) to the linear map `buf`.
pub(crate) fn apply_lighting(e: &Effects, cam: &Camera, buf: &mut [f32]) {
    let (w, h) = (cam.width, cam.height);
    if e.gradient.is_none() && e.shadow.is_none() && e.spot.is_none() {
        return;
    }
    let grad = e.gradient.map(|g| {
        let (s, c) = fin(g.angle_deg, 0.0).to_radians().sin_cos();
        let half = (w as f64 / 2.0 * c.abs() + h as f64 / 2.0 * s.abs()).max(1.0);
        (c / half, s / half, fin(g.amplitude, 0.0))
    });
    let shadow = e.shadow.map(|s| {
        let (sn, cs) = fin(s.angle_deg, 0.0).to_radians().sin_cos();
        (s, cs, sn)
    });
    for y in 0..h {
        for x in 0..w {
            let (fx, fy) = (x as f64, y as f64);
            let mut light = 1.0;
            if let Some((gx, gy, a)) = grad {
                let u = (fx - w as f64 / 2.0) * gx + (fy - h as f64 / 2.0) * gy;
                light *= (1.0 + a * u).max(0.0);
            }
            if let Some((s, cs, sn)) = shadow {
                let d = (fx - fin(s.point_px[0], 0.0)) * cs + (fy - fin(s.point_px[1], 0.0)) * sn;
                let p = fin(s.penumbra_px, 0.0).max(1e-6);
                let t = (d / p + 0.5).clamp(0.0, 1.0);
                let t = t * t * (3.0 - 2.0 * t);
                light *= 1.0 + (fin(s.factor, 1.0).max(0.0) - 1.0) * t;
            }
            let mut add = 0.0;
            if let Some(s) = &e.spot {
                let r = fin(s.radius_px, 1.0).max(1e-6);
                let (dx, dy) = (fx - fin(s.center_px[0], 0.0), fy - fin(s.center_px[1], 0.0));
                add = fin(s.amplitude, 0.0) * (-0.5 * (dx * dx + dy * dy) / (r * r)).exp();
            }
            let v = &mut buf[y * w + x];
            *v = (f64::from(*v) * light + add) as f32;
        }
    }
}

/// Motion blur then defocus.
pub(crate) fn apply_blur(e: &Effects, w: usize, h: usize, buf: &mut Vec<f32>) {
    if let Some(m) = &e.motion_blur {
        let len = fin(m.length_px, 0.0).clamp(0.0, 200.0);
        if len > 0.05 {
            *buf = motion_blur(buf, w, h, len, fin(m.angle_deg, 0.0));
        }
    }
    let r = fin(e.defocus_radius_px, 0.0).clamp(0.0, 100.0);
    if r > 0.05 {
        *buf = if r <= 8.0 {
            disc_blur(buf, w, h, r)
        } else {
            box_blur3(buf, w, h, r / 2.0)
        };
    }
}

fn bilinear_clamped(src: &[f32], w: usize, h: usize, x: f64, y: f64) -> f32 {
    let x = x.clamp(0.0, (w - 1) as f64);
    let y = y.clamp(0.0, (h - 1) as f64);
    // Clamped to >= 0: truncation is the floor.
    let (x0, y0) = (x as usize, y as usize);
    let (x1, y1) = ((x0 + 1).min(w - 1), (y0 + 1).min(h - 1));
    let (tx, ty) = ((x - x0 as f64) as f32, (y - y0 as f64) as f32);
    let a = src[y0 * w + x0] * (1.0 - tx) + src[y0 * w + x1] * tx;
    let b = src[y1 * w + x0] * (1.0 - tx) + src[y1 * w + x1] * tx;
    a * (1.0 - ty) + b * ty
}

fn motion_blur(src: &[f32], w: usize, h: usize, len: f64, angle_deg: f64) -> Vec<f32> {
    let (s, c) = angle_deg.to_radians().sin_cos();
    let taps = len.ceil() as usize + 1;
    let offsets: Vec<(f64, f64)> = (0..taps)
        .map(|i| {
            let t = (i as f64 / (taps - 1) as f64 - 0.5) * len;
            (t * c, t * s)
        })
        .collect();
    let inv = 1.0 / taps as f32;
    let mut out = vec![0.0f32; w * h];
    for y in 0..h {
        for x in 0..w {
            let mut acc = 0.0f32;
            for &(dx, dy) in &offsets {
                acc += bilinear_clamped(src, w, h, x as f64 + dx, y as f64 + dy);
            }
            out[y * w + x] = acc * inv;
        }
    }
    out
}

/// Pillbox blur: each tap weighted by the area of its pixel inside the disc (8 x 8
/// subsamples), normalised.
fn disc_blur(src: &[f32], w: usize, h: usize, r: f64) -> Vec<f32> {
    let k = (r + 0.5).ceil() as i64;
    let mut taps: Vec<(i64, i64, f32)> = Vec::new();
    let n = 8;
    for dy in -k..=k {
        for dx in -k..=k {
            let mut inside = 0;
            for sy in 0..n {
                for sx in 0..n {
                    let px = dx as f64 + (sx as f64 + 0.5) / n as f64 - 0.5;
                    let py = dy as f64 + (sy as f64 + 0.5) / n as f64 - 0.5;
                    if px * px + py * py <= r * r {
                        inside += 1;
                    }
                }
            }
            if inside > 0 {
                taps.push((dx, dy, inside as f32));
            }
        }
    }
    if taps.is_empty() {
        // A disc smaller than the subsample spacing covers no subsample: it is no blur.
        return src.to_vec();
    }
    let total: f32 = taps.iter().map(|t| t.2).sum();
    for t in &mut taps {
        t.2 /= total;
    }
    let mut out = vec![0.0f32; w * h];
    let (wi, hi) = (w as i64, h as i64);
    for y in 0..hi {
        for x in 0..wi {
            let mut acc = 0.0f32;
            if x >= k && y >= k && x + k < wi && y + k < hi {
                for &(dx, dy, wt) in &taps {
                    acc += src[((y + dy) * wi + x + dx) as usize] * wt;
                }
            } else {
                for &(dx, dy, wt) in &taps {
                    let xx = (x + dx).clamp(0, wi - 1);
                    let yy = (y + dy).clamp(0, hi - 1);
                    acc += src[(yy * wi + xx) as usize] * wt;
                }
            }
            out[(y * wi + x) as usize] = acc;
        }
    }
    out
}

/// Three separable box passes approximating a Gaussian of standard deviation `sigma`.
fn box_blur3(src: &[f32], w: usize, h: usize, sigma: f64) -> Vec<f32> {
    // Three boxes of width 2k+1 have variance 3 * ((2k+1)² - 1) / 12 = k(k+1).
    let k = ((-1.0 + (1.0 + 4.0 * sigma * sigma).sqrt()) / 2.0)
        .round()
        .max(1.0) as usize;
    let mut a = src.to_vec();
    let mut b = vec![0.0f32; w * h];
    for _ in 0..3 {
        box_pass(&a, &mut b, w, h, k, true);
        box_pass(&b, &mut a, w, h, k, false);
    }
    a
}

fn box_pass(src: &[f32], dst: &mut [f32], w: usize, h: usize, k: usize, horizontal: bool) {
    let (n, lines) = if horizontal { (w, h) } else { (h, w) };
    let idx = |line: usize, i: usize| {
        if horizontal {
            line * w + i
        } else {
            i * w + line
        }
    };
    let inv = 1.0 / (2 * k + 1) as f32;
    for line in 0..lines {
        for i in 0..n {
            let mut acc = 0.0f32;
            for d in 0..=2 * k {
                let j = (i + d).saturating_sub(k).min(n - 1);
                acc += src[idx(line, j)];
            }
            dst[idx(line, i)] = acc * inv;
        }
    }
}

/// Sensor and processing: vignetting, gain, noise, sharpening, contrast, offset, quantising.
pub(crate) fn apply_sensor(e: &Effects, cam: &Camera, seed: u64, buf: &mut [f32]) -> Vec<u8> {
    let (w, h) = (cam.width, cam.height);
    let gain = fin(e.gain, 1.0).max(0.0) * 255.0;
    let vig = fin(e.vignetting, 0.0).clamp(0.0, 1.0);
    let (cx, cy) = (fin(cam.cx, w as f64 / 2.0), fin(cam.cy, h as f64 / 2.0));
    let corner2 = [
        (0.0, 0.0),
        (w as f64, 0.0),
        (0.0, h as f64),
        (w as f64, h as f64),
    ]
    .iter()
    .map(|(x, y)| (x - cx).powi(2) + (y - cy).powi(2))
    .fold(1.0f64, f64::max);
    let read2 = fin(e.noise_sigma, 0.0).max(0.0).powi(2);
    let shot = fin(e.noise_shot, 0.0).max(0.0);
    let noisy = read2 > 0.0 || shot > 0.0;
    let mut rng = Pcg64::seed_from_u64(seed);
    let mut spare: Option<f64> = None;
    let mut normal = |rng: &mut Pcg64| -> f64 {
        if let Some(z) = spare.take() {
            return z;
        }
        // Box-Muller: two independent standard normals from two uniforms.
        let u1: f64 = 1.0 - rng.gen::<f64>();
        let u2: f64 = rng.gen::<f64>();
        let r = (-2.0 * u1.ln()).sqrt();
        let (s, c) = (std::f64::consts::TAU * u2).sin_cos();
        spare = Some(r * s);
        r * c
    };
    for y in 0..h {
        for x in 0..w {
            let v = &mut buf[y * w + x];
            let mut dn = f64::from(*v) * gain;
            if vig > 0.0 {
                let r2 = (x as f64 - cx).powi(2) + (y as f64 - cy).powi(2);
                dn *= 1.0 - vig * r2 / corner2;
            }
            if noisy {
                let sigma = (read2 + shot * dn.max(0.0)).sqrt();
                dn += sigma * normal(&mut rng);
            }
            *v = dn as f32;
        }
    }
    let amount = fin(e.sharpen, 0.0).max(0.0) as f32;
    if amount > 0.0 {
        let blurred = binomial3(buf, w, h);
        for (v, b) in buf.iter_mut().zip(&blurred) {
            *v += amount * (*v - b);
        }
    }
    let contrast = fin(e.contrast, 1.0);
    let offset = fin(e.offset, 0.0);
    buf.iter()
        .map(|&v| {
            let dn = 128.0 + contrast * (f64::from(v) - 128.0) + offset;
            dn.clamp(0.0, 255.0).round() as u8
        })
        .collect()
}

fn binomial3(src: &[f32], w: usize, h: usize) -> Vec<f32> {
    let mut tmp = vec![0.0f32; w * h];
    for y in 0..h {
        for x in 0..w {
            let l = src[y * w + x.saturating_sub(1)];
            let r = src[y * w + (x + 1).min(w - 1)];
            tmp[y * w + x] = 0.25 * l + 0.5 * src[y * w + x] + 0.25 * r;
        }
    }
    let mut out = vec![0.0f32; w * h];
    for y in 0..h {
        for x in 0..w {
            let u = tmp[y.saturating_sub(1) * w + x];
            let d = tmp[(y + 1).min(h - 1) * w + x];
            out[y * w + x] = 0.25 * u + 0.5 * tmp[y * w + x] + 0.25 * d;
        }
    }
    out
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn tiny_defocus_is_no_blur() {
        // Radii below the subsample spacing once gave an all-zero (black) frame.
        let (w, h) = (12, 9);
        let img: Vec<f32> = (0..w * h).map(|i| (i % 7) as f32 / 7.0).collect();
        for r in [0.01, 0.06, 0.0868] {
            assert_eq!(disc_blur(&img, w, h, r), img);
        }
    }

    #[test]
    fn blurs_preserve_flat_images_and_mass() {
        let (w, h) = (40, 30);
        let flat = vec![0.5f32; w * h];
        for out in [
            motion_blur(&flat, w, h, 5.0, 30.0),
            disc_blur(&flat, w, h, 2.5),
            box_blur3(&flat, w, h, 6.0),
        ] {
            assert!(out.iter().all(|v| (v - 0.5).abs() < 1e-5));
        }
        // A single bright pixel spreads but keeps its total (away from the edges).
        let mut dot = vec![0.0f32; w * h];
        dot[15 * w + 20] = 1.0;
        for out in [
            motion_blur(&dot, w, h, 4.0, 0.0),
            disc_blur(&dot, w, h, 3.0),
        ] {
            let sum: f32 = out.iter().sum();
            assert!((sum - 1.0).abs() < 1e-4, "sum {sum}");
            assert!(out[15 * w + 20] < 0.5);
        }
        // Horizontal motion blur leaves other rows alone.
        let out = motion_blur(&dot, w, h, 4.0, 0.0);
        assert_eq!(out[14 * w + 20], 0.0);
        assert!(out[15 * w + 22] > 0.0);
    }

    #[test]
    fn sensor_chain() {
        let cam = Camera::new(8, 8, 10.0);
        let mut buf = vec![0.5f32; 64];
        let out = apply_sensor(&Effects::none(), &cam, 0, &mut buf);
        assert!(out.iter().all(|&v| v == 128)); // 127.5 rounds to 128
        let mut buf = vec![0.5f32; 64];
        let out = apply_sensor(&Effects::none().gain(2.0), &cam, 0, &mut buf);
        assert!(out.iter().all(|&v| v == 255));
        let mut buf = vec![0.2f32; 64];
        let out = apply_sensor(
            &Effects::none().contrast(0.5).offset(-10.0),
            &cam,
            0,
            &mut buf,
        );
        // 51 -> 128 + 0.5 * (51 - 128) - 10 = 79.5 -> 80
        assert!(out.iter().all(|&v| v == 80), "{:?}", out[0]);
        let mut buf = vec![0.5f32; 64];
        let out = apply_sensor(&Effects::none().vignetting(0.5), &cam, 0, &mut buf);
        assert!(out[0] < out[4 * 8 + 4]);
    }

    #[test]
    fn shadow_and_gradient() {
        let cam = Camera::new(20, 10, 10.0);
        let mut buf = vec![1.0f32; 200];
        apply_lighting(
            &Effects::none().shadow([10.0, 0.0], 0.0, 0.25, 2.0),
            &cam,
            &mut buf,
        );
        assert_eq!(buf[5 * 20 + 2], 1.0);
        assert_eq!(buf[5 * 20 + 18], 0.25);
        assert!((buf[5 * 20 + 10] - 0.625).abs() < 1e-6);
        let mut buf = vec![1.0f32; 200];
        apply_lighting(&Effects::none().gradient(0.5, 0.0), &cam, &mut buf);
        assert!(buf[0] < buf[19]);
        assert!(Effects::none().validate().is_ok() && Effects::typical().validate().is_ok());
        assert!(Effects::none().vignetting(2.0).validate().is_err());
    }
}
