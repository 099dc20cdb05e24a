//! Binarisation: which pixels are dark enough to belong to a black circle.
//!
//! Two methods (see [`ThresholdMode`](crate::ThresholdMode)):
//!
//! * **Otsu** (the thesis' `seed` mode): one global threshold from the histogram, taken on
//!   every second pixel of every second row (the histogram's shape, and so Otsu's threshold,
//!   hardly changes, at a quarter of the cost).
//! * **Adaptive** (default): the frame is cut into square tiles; each tile's threshold is the
//!   midpoint of the darkest and brightest pixel in its 3x3-tile neighbourhood, when that
//!   neighbourhood has at least `min_contrast` grey levels of contrast (as AprilTag does).
//!   Flat tiles (the inside of a large circle, a blank wall) inherit the threshold of their
//!   nearest textured neighbours, so a large circle stays solid and a blank wall stays bright.
//!   A shadow edge or a bright lamp only moves the thresholds of the tiles it touches.
//!
//! The result is a [`BitImage`]: one bit per pixel, set for dark pixels, 64 pixels per word,
//! which the opening and the labelling process a word at a time.

use crate::{DetectorConfig, GrayView, ThresholdMode};

/// A binary image packed 64 pixels per `u64` (bit `i` of word `k` of a row is pixel
/// `64 * k + i`). Bits past the width are always zero.
#[derive(Clone, Debug, Default)]
pub struct BitImage {
    width: usize,
    height: usize,
    words: usize,
    data: Vec<u64>,
}

impl BitImage {
    /// Resizes to `width` x `height` (all pixels clear), reusing the allocation.
    pub fn reset(&mut self, width: usize, height: usize) {
        self.width = width;
        self.height = height;
        self.words = width.div_ceil(64);
        self.data.clear();
        self.data.resize(self.words * height, 0);
    }

    /// Width in pixels.
    pub fn width(&self) -> usize {
        self.width
    }

    /// Height in pixels.
    pub fn height(&self) -> usize {
        self.height
    }

    /// Words per row.
    pub fn words_per_row(&self) -> usize {
        self.words
    }

    /// Row `y`'s words.
    #[inline]
    pub fn row(&self, y: usize) -> &[u64] {
        &self.data[y * self.words..(y + 1) * self.words]
    }

    /// Row `y`'s words, mutable.
    #[inline]
    pub fn row_mut(&mut self, y: usize) -> &mut [u64] {
        &mut self.data[y * self.words..(y + 1) * self.words]
    }

    /// Whether pixel (`x`, `y`) is set.
    #[inline]
    pub fn get(&self, x: usize, y: usize) -> bool {
        self.row(y)[x / 64] >> (x % 64) & 1 == 1
    }

    /// Sets pixel (`x`, `y`).
    #[inline]
    pub fn set(&mut self, x: usize, y: usize) {
        let w = self.words;
        self.data[y * w + x / 64] |= 1 << (x % 64);
    }

    /// Number of set pixels.
    pub fn count_ones(&self) -> usize {
        self.data.iter().map(|w| w.count_ones() as usize).sum()
    }
}

/// Otsu's threshold of a 256-bin histogram: the largest grey level `t` of the dark class
/// (pixels `<= t`) that maximises the between-class variance. A flat histogram gives 0.
///
/// ```
/// use follower_detector::threshold::otsu_from_histogram;
/// let mut h = [0u32; 256];
/// h[20] = 100; // ink
/// h[200] = 300; // paper
/// let t = otsu_from_histogram(&h);
/// assert!((20..200).contains(&t));
/// ```
pub fn otsu_from_histogram(hist: &[u32; 256]) -> u8 {
    let total: f64 = hist.iter().map(|&c| f64::from(c)).sum();
    if total == 0.0 {
        return 0;
    }
    let sum_all: f64 = hist
        .iter()
        .enumerate()
        .map(|(i, &c)| i as f64 * f64::from(c))
        .sum();
    let (mut w0, mut sum0) = (0.0, 0.0);
    let (mut best, mut best_t) = (-1.0, 0u8);
    for (t, &c) in hist.iter().enumerate() {
        w0 += f64::from(c);
        sum0 += t as f64 * f64::from(c);
        let w1 = total - w0;
        if w0 == 0.0 {
            continue;
        }
        if w1 == 0.0 {
            break;
        }
        let m0 = sum0 / w0;
        let m1 = (sum_all - sum0) / w1;
        let between = w0 * w1 * (m0 - m1) * (m0 - m1);
        if between > best {
            best = between;
            best_t = t as u8;
        }
    }
    best_t
}

/// Histogram of every second pixel of every second row.
fn subsampled_histogram(img: &GrayView<'_>, hist: &mut [u32; 256]) {
    *hist = [0; 256];
    for y in (0..img.height()).step_by(2) {
        for &p in img.row(y).iter().step_by(2) {
            hist[p as usize] += 1;
        }
    }
}

/// Packs `row[x] < thr[x]` into bits, 64 pixels per word (scalar reference kernel).
///
/// `thr` and `row` must have the same length; `out` must hold `len.div_ceil(64)` words.
pub fn pack_less_than_scalar(row: &[u8], thr: &[u8], out: &mut [u64]) {
    for (k, w) in out.iter_mut().enumerate() {
        let start = k * 64;
        let end = (start + 64).min(row.len());
        let mut m = 0u64;
        for (i, (&p, &t)) in row[start..end].iter().zip(&thr[start..end]).enumerate() {
            m |= u64::from(p < t) << i;
        }
        *w = m;
    }
}

/// Packs `row[x] < thr[x]` into bits, 64 pixels per word: the hot loop of binarisation.
///
/// Full words are handled 64 pixels at a time in a form the compiler turns into vector
/// compares; the tail goes through the scalar kernel. Bit-exact with
/// [`pack_less_than_scalar`] (tested).
#[inline]
pub fn pack_less_than(row: &[u8], thr: &[u8], out: &mut [u64]) {
    let full = row.len() / 64;
    for (k, w) in out.iter_mut().enumerate().take(full) {
        let p: &[u8; 64] = match row[k * 64..k * 64 + 64].try_into() {
            Ok(p) => p,
            Err(_) => return,
        };
        let t: &[u8; 64] = match thr[k * 64..k * 64 + 64].try_into() {
            Ok(t) => t,
            Err(_) => return,
        };
        let mut lo = 0u32;
        let mut hi = 0u32;
        for i in 0..32 {
            lo |= u32::from(p[i] < t[i]) << i;
            hi |= u32::from(p[i + 32] < t[i + 32]) << i;
        }
        *w = u64::from(lo) | (u64::from(hi) << 32);
    }
    if full < out.len() {
        pack_less_than_scalar(&row[full * 64..], &thr[full * 64..], &mut out[full..]);
    }
}

/// Binarises frames; holds the per-tile buffers between frames.
#[derive(Clone, Debug, Default)]
pub struct Thresholder {
    tiles_x: usize,
    tiles_y: usize,
    tile: usize,
    /// Per-tile minimum and maximum.
    tmin: Vec<u8>,
    tmax: Vec<u8>,
    /// Per-tile threshold (0 = nothing dark) and whether it is known (measured or inherited).
    thr: Vec<u8>,
    valid: Vec<bool>,
    /// Column-wise min/max over one tile row, and the expanded per-pixel threshold row.
    colmin: Vec<u8>,
    colmax: Vec<u8>,
    thr_row: Vec<u8>,
}

impl Thresholder {
    /// Binarises `img` into `out` (set = dark) and returns the global threshold (Otsu) or the
    /// mean of the measured tile thresholds (adaptive).
    pub fn binarize(&mut self, img: &GrayView<'_>, cfg: &DetectorConfig, out: &mut BitImage) -> u8 {
        let (w, h) = (img.width(), img.height());
        out.reset(w, h);
        if w == 0 || h == 0 {
            return 0;
        }
        match cfg.threshold {
            ThresholdMode::Otsu => {
                let mut hist = [0u32; 256];
                subsampled_histogram(img, &mut hist);
                let t = otsu_from_histogram(&hist);
                // Dark means `p <= t`, i.e. `p < t + 1`.
                self.thr_row.clear();
                self.thr_row.resize(w, t.saturating_add(1));
                for y in 0..h {
                    pack_less_than(img.row(y), &self.thr_row, out.row_mut(y));
                }
                t
            }
            ThresholdMode::Adaptive => self.adaptive(img, cfg, out),
        }
    }

    fn adaptive(&mut self, img: &GrayView<'_>, cfg: &DetectorConfig, out: &mut BitImage) -> u8 {
        let (w, h) = (img.width(), img.height());
        let ts = cfg.tile_size;
        let (tx, ty) = (w.div_ceil(ts), h.div_ceil(ts));
        self.tiles_x = tx;
        self.tiles_y = ty;
        self.tile = ts;
        for v in [&mut self.tmin, &mut self.tmax, &mut self.thr] {
            v.clear();
            v.resize(tx * ty, 0);
        }
        self.valid.clear();
        self.valid.resize(tx * ty, false);
        self.colmin.resize(w, 0);
        self.colmax.resize(w, 0);

        // 1. Tile minima and maxima: column-wise over the tile's rows (vectorises), then
        //    across each tile's columns.
        for tyi in 0..ty {
            let y0 = tyi * ts;
            let y1 = (y0 + ts).min(h);
            self.colmin.copy_from_slice(img.row(y0));
            self.colmax.copy_from_slice(img.row(y0));
            for y in y0 + 1..y1 {
                let r = img.row(y);
                for ((mn, mx), &p) in self.colmin.iter_mut().zip(self.colmax.iter_mut()).zip(r) {
                    *mn = (*mn).min(p);
                    *mx = (*mx).max(p);
                }
            }
            for txi in 0..tx {
                let x0 = txi * ts;
                let x1 = (x0 + ts).min(w);
                let mn = self.colmin[x0..x1].iter().copied().min().unwrap_or(255);
                let mx = self.colmax[x0..x1].iter().copied().max().unwrap_or(0);
                self.tmin[tyi * tx + txi] = mn;
                self.tmax[tyi * tx + txi] = mx;
            }
        }

        // 2. Threshold from the 3x3-tile neighbourhood where it has contrast.
        let (mut sum, mut n) = (0u64, 0u64);
        for tyi in 0..ty {
            for txi in 0..tx {
                let (mut mn, mut mx) = (255u8, 0u8);
                for ny in tyi.saturating_sub(1)..(tyi + 2).min(ty) {
                    for nx in txi.saturating_sub(1)..(txi + 2).min(tx) {
                        mn = mn.min(self.tmin[ny * tx + nx]);
                        mx = mx.max(self.tmax[ny * tx + nx]);
                    }
                }
                let i = tyi * tx + txi;
                if mx - mn >= cfg.min_contrast.max(1) {
                    let t = ((u16::from(mn) + u16::from(mx)) / 2 + 1) as u8;
                    self.thr[i] = t;
                    self.valid[i] = true;
                    sum += u64::from(t);
                    n += 1;
                }
            }
        }

        // 3. Flat tiles inherit from measured neighbours: a forward sweep (from the left and
        //    above), then a backward one (from the right and below).
        self.fill_flat_tiles();

        // 4. Compare every pixel with its tile's threshold.
        self.thr_row.resize(w, 0);
        for tyi in 0..ty {
            for txi in 0..tx {
                let x0 = txi * ts;
                let x1 = (x0 + ts).min(w);
                let t = self.thr[tyi * tx + txi];
                self.thr_row[x0..x1].fill(t);
            }
            let y0 = tyi * ts;
            for y in y0..(y0 + ts).min(h) {
                pack_less_than(img.row(y), &self.thr_row, out.row_mut(y));
            }
        }
        if n == 0 {
            0
        } else {
            (sum / n) as u8
        }
    }

    fn fill_flat_tiles(&mut self) {
        let (tx, ty) = (self.tiles_x, self.tiles_y);
        for tyi in 0..ty {
            for txi in 0..tx {
                let i = tyi * tx + txi;
                if self.valid[i] {
                    continue;
                }
                let (mut s, mut c) = (0u16, 0u16);
                if txi > 0 && self.valid[i - 1] {
                    s += u16::from(self.thr[i - 1]);
                    c += 1;
                }
                if tyi > 0 && self.valid[i - tx] {
                    s += u16::from(self.thr[i - tx]);
                    c += 1;
                }
                if c > 0 {
                    self.thr[i] = (s / c) as u8;
                    self.valid[i] = true;
                }
            }
        }
        for tyi in (0..ty).rev() {
            for txi in (0..tx).rev() {
                let i = tyi * tx + txi;
                if self.valid[i] {
                    continue;
                }
                let (mut s, mut c) = (0u16, 0u16);
                if txi + 1 < tx && self.valid[i + 1] {
                    s += u16::from(self.thr[i + 1]);
                    c += 1;
                }
                if tyi + 1 < ty && self.valid[i + tx] {
                    s += u16::from(self.thr[i + tx]);
                    c += 1;
                }
                if c > 0 {
                    self.thr[i] = (s / c) as u8;
                    self.valid[i] = true;
                }
            }
        }
    }
}
