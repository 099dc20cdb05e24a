//! Binarisation: which pixels are dark enough to belong to a black circle.
//!
//! Two methods (see [`ThresholdMode`]):
//!
//! * **Otsu** (the thesis' `seed` mode): one global threshold from the histogram, taken on
//!   every second pixel of every second row (the histogram's shape, and so Otsu's threshold,
//!   hardly changes, at a quarter of the cost).
//! * **Adaptive** (default): the frame is cut into square tiles; each tile's threshold is the
//!   midpoint of the darkest and brightest pixel in its 3x3-tile neighbourhood (as AprilTag
//!   does), when that neighbourhood has at least `min_contrast` grey levels of contrast and
//!   at least a quarter of the 5x5-tile brightest level (so sensor noise inside a large dark
//!   area is not thresholded).
//!   Flat tiles (the inside of a large circle, a blank wall, faint texture) inherit the
//!   threshold of their nearest textured neighbours and are then wholly dark or wholly
//!   bright, so a large circle stays solid, a blank wall stays bright, and faint texture
//!   does not break into specks.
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

    /// Resizes to `width` x `height` without clearing: the pixels are unspecified (whatever
    /// the reused allocation held), for a caller that writes every word of every row (past the
    /// width too: those bits must end up zero).
    pub fn reshape(&mut self, width: usize, height: usize) {
        self.width = width;
        self.height = height;
        self.words = width.div_ceil(64);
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

    /// Every row's words, row after row (`words_per_row() * height()` of them).
    #[inline]
    pub fn words(&self) -> &[u64] {
        &self.data[..self.words * self.height]
    }

    /// Every row's words, row after row, mutable.
    #[inline]
    pub fn words_mut(&mut self) -> &mut [u64] {
        &mut self.data[..self.words * self.height]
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
        *w = pack_word_scalar(&row[start..end], &thr[start..end]);
    }
}

/// Packs `row[x] < thr[x]` into bits, 64 pixels per word: the hot loop of binarisation.
///
/// Full words go through a vector kernel where the target has one (SSE2 on x86_64, NEON on
/// aarch64: both are part of the baseline, so no run-time detection is needed), and through
/// [`pack64_portable`], which the compiler vectorises, on other targets (armv7, whose NEON
/// intrinsics are not stable Rust); the tail goes through the same kernel, padded. Words of
/// `out` past the row are cleared. The kernels are bit-exact with the scalar reference
/// ([`pack_less_than_scalar`], tested). Measured on the eval frames (640x480,
/// x86_64): the scalar loop took about 100 us a frame, which is why this kernel exists.
#[inline]
pub fn pack_less_than(row: &[u8], thr: &[u8], out: &mut [u64]) {
    let n = row.len().min(thr.len());
    let full = (n / 64).min(out.len());
    for ((w, p), t) in out[..full]
        .iter_mut()
        .zip(row.chunks_exact(64))
        .zip(thr.chunks_exact(64))
    {
        // (Always 64 bytes: `slice::as_chunks` would say so in the type, but it is newer
        // than the workspace's minimum Rust, 1.85.)
        if let (Ok(p), Ok(t)) = (p.try_into(), t.try_into()) {
            *w = pack64(p, t);
        }
    }
    if let Some((last, past)) = out[full..].split_first_mut() {
        // The row's last pixels, padded to a whole word with a threshold of 0 (no bit set
        // past the width) and packed by the vector kernel: the scalar loop took up to 63
        // pixels a row at several instructions each, a third of the tracked path's threshold
        // (its windows are no multiple of 64 wide: 176 thousand instructions a frame,
        // callgrind on eval-dev's sequence).
        let m = n - full * 64;
        let (mut p, mut t) = ([0u8; 64], [0u8; 64]);
        p[..m].copy_from_slice(&row[full * 64..n]);
        t[..m].copy_from_slice(&thr[full * 64..n]);
        *last = pack64(&p, &t);
        past.fill(0);
    }
}

/// 64 pixels of `p < t` as a bit mask, by the target's kernel.
#[inline(always)]
fn pack64(p: &[u8; 64], t: &[u8; 64]) -> u64 {
    #[cfg(target_arch = "x86_64")]
    {
        // SAFETY: SSE2 is part of the x86_64 baseline; `pack64_sse2` reads exactly 64 bytes
        // from each pointer, which both arrays hold.
        unsafe { pack64_sse2(p.as_ptr(), t.as_ptr()) }
    }
    #[cfg(target_arch = "aarch64")]
    {
        // SAFETY: NEON is part of the aarch64 baseline; `pack64_neon` reads exactly 64 bytes
        // from each pointer, which both arrays hold.
        unsafe { pack64_neon(p.as_ptr(), t.as_ptr()) }
    }
    #[cfg(not(any(target_arch = "x86_64", target_arch = "aarch64")))]
    {
        pack64_portable(p, t)
    }
}

/// Each bit's weight in its byte: pixel `i` of a 64-pixel word sets bit `i % 8` of byte
/// `i / 8`.
const BIT_OF_BYTE: [u8; 64] = {
    let mut w = [0u8; 64];
    let mut i = 0;
    while i < 64 {
        w[i] = 1 << (i % 8);
        i += 1;
    }
    w
};

/// 64 pixels of `p < t` as a bit mask, in plain Rust the compiler vectorises: one
/// compare-and-mask loop over the 64 lanes (each lane keeps its pixel's bit of its byte,
/// [`BIT_OF_BYTE`]), then each 8 lanes summed into their byte (the bits are disjoint, so the
/// sum is their OR): the two 4-lane halves added, and the 4 bytes of that summed by one
/// multiplication into the top byte.
///
/// This is armv7's kernel (with `+neon`: NEON compares and masks 16 lanes an instruction):
/// counted under qemu (`scripts/pi-instructions.sh --target armv7`, 48 eval-dev frames), the
/// threshold stage took 4,633 thousand instructions a frame with [`pack_less_than_scalar`]
/// there, which LLVM vectorises two pixels at a time (about 11 instructions a pixel), and
/// 1,384 with this one (380 thousand in the packing, about 1.2 a pixel with the call). It is
/// bit-exact with the scalar reference, tested on every target.
///
/// ```
/// # use follower_detector::threshold::pack64_portable;
/// let mut p = [200u8; 64];
/// let t = [100u8; 64];
/// p[0] = 0; // dark: 0 < 100
/// p[9] = 99;
/// p[63] = 50;
/// assert_eq!(pack64_portable(&p, &t), 1 | 1 << 9 | 1 << 63);
/// ```
#[inline]
pub fn pack64_portable(p: &[u8; 64], t: &[u8; 64]) -> u64 {
    let mut m = [0u8; 64];
    for i in 0..64 {
        m[i] = if p[i] < t[i] { BIT_OF_BYTE[i] } else { 0 };
    }
    let mut w = 0u64;
    for (b, g) in m.chunks_exact(8).enumerate() {
        let lo = u32::from_le_bytes([g[0], g[1], g[2], g[3]]);
        let hi = u32::from_le_bytes([g[4], g[5], g[6], g[7]]);
        // Disjoint bits: the byte-wise sums never carry, and the multiplication adds the
        // four bytes (at most 255) into the top one.
        let byte = (lo + hi).wrapping_mul(0x0101_0101) >> 24;
        w |= u64::from(byte) << (8 * b);
    }
    w
}

/// Up to 64 pixels of `p < t` as a bit mask (the scalar reference for one word).
fn pack_word_scalar(p: &[u8], t: &[u8]) -> u64 {
    let mut m = 0u64;
    for (i, (&p, &t)) in p.iter().zip(t).take(64).enumerate() {
        m |= u64::from(p < t) << i;
    }
    m
}

/// 64 bytes of `p < t` as a bit mask (SSE2).
///
/// # Safety
/// `p` and `t` must be valid for reading 64 bytes.
#[cfg(target_arch = "x86_64")]
#[inline]
unsafe fn pack64_sse2(p: *const u8, t: *const u8) -> u64 {
    use std::arch::x86_64::*;
    let mut out = 0u64;
    for i in 0..4 {
        // SAFETY: the caller guarantees 64 readable bytes; unaligned loads are allowed.
        let (a, b) = unsafe {
            (
                _mm_loadu_si128(p.add(16 * i) as *const __m128i),
                _mm_loadu_si128(t.add(16 * i) as *const __m128i),
            )
        };
        // a >= b  <=>  max(a, b) == a (unsigned), so a < b is its complement.
        let ge = _mm_cmpeq_epi8(_mm_max_epu8(a, b), a);
        let lt = !(_mm_movemask_epi8(ge) as u32) & 0xFFFF;
        out |= u64::from(lt) << (16 * i);
    }
    out
}

/// 64 bytes of `p < t` as a bit mask (NEON).
///
/// # Safety
/// `p` and `t` must be valid for reading 64 bytes.
#[cfg(target_arch = "aarch64")]
#[inline]
unsafe fn pack64_neon(p: *const u8, t: *const u8) -> u64 {
    use std::arch::aarch64::*;
    const W: [u8; 16] = [1, 2, 4, 8, 16, 32, 64, 128, 1, 2, 4, 8, 16, 32, 64, 128];
    let mut out = 0u64;
    // SAFETY: the caller guarantees 64 readable bytes; W is 16 bytes.
    unsafe {
        let weights = vld1q_u8(W.as_ptr());
        for i in 0..4 {
            let a = vld1q_u8(p.add(16 * i));
            let b = vld1q_u8(t.add(16 * i));
            let m = vandq_u8(vcltq_u8(a, b), weights);
            // Horizontal adds of each half give one byte of bits per half.
            let lo = u64::from(vaddv_u8(vget_low_u8(m)));
            let hi = u64::from(vaddv_u8(vget_high_u8(m)));
            out |= (lo | (hi << 8)) << (16 * i);
        }
    }
    out
}

/// Binarises frames; holds the per-tile buffers between frames.
#[derive(Clone, Debug, Default)]
pub struct Thresholder {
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
    /// Whether each tile's threshold was measured (not inherited).
    measured: Vec<bool>,
    /// Tile extremes over 3x3-tile neighbourhoods, the 5x5-tile maximum, and scratch.
    nmin: Vec<u8>,
    nmax: Vec<u8>,
    wmax: Vec<u8>,
    scratch: Vec<u8>,
    /// [`tile_extremes_folded`]'s two levels of pairs (the ARM targets' tile loop).
    #[cfg(any(target_arch = "arm", target_arch = "aarch64"))]
    fold_a: Vec<u8>,
    #[cfg(any(target_arch = "arm", target_arch = "aarch64"))]
    fold_b: Vec<u8>,
}

/// `out` = the extreme (`op`: min or max) of `src` over each tile's 3x3 neighbourhood, for a
/// `tx` x `ty` grid, in two separable passes through `tmp`.
fn extreme3x3<F: Fn(u8, u8) -> u8 + Copy>(
    src: &[u8],
    out: &mut Vec<u8>,
    tmp: &mut Vec<u8>,
    tx: usize,
    ty: usize,
    op: F,
) {
    tmp.clear();
    tmp.extend_from_slice(src);
    for r in 0..ty {
        let row = r * tx..(r + 1) * tx;
        neighbour3(&src[row.clone()], &mut tmp[row], op);
    }
    out.clear();
    out.extend_from_slice(tmp);
    for r in 0..ty {
        let row = r * tx..(r + 1) * tx;
        for adj in [r.wrapping_sub(1), r + 1] {
            if adj < ty {
                let a = adj * tx..(adj + 1) * tx;
                for (o, &v) in out[row.clone()].iter_mut().zip(&tmp[a]) {
                    *o = op(*o, v);
                }
            }
        }
    }
}

/// `out[i] = op(row[i - 1], row[i], row[i + 1])` (neighbours past the ends ignored); `out`
/// must start as a copy of `row`.
fn neighbour3<F: Fn(u8, u8) -> u8>(row: &[u8], out: &mut [u8], op: F) {
    let n = row.len();
    if n < 2 {
        return;
    }
    for (o, &v) in out[1..].iter_mut().zip(&row[..n - 1]) {
        *o = op(*o, v);
    }
    for (o, &v) in out[..n - 1].iter_mut().zip(&row[1..]) {
        *o = op(*o, v);
    }
}

impl Thresholder {
    /// Binarises `img` into `out` (set = dark) and returns the global threshold (Otsu) or the
    /// mean of the measured tile thresholds (adaptive).
    #[inline(never)] // a stage of its own in callgrind's counts (scripts/instructions.sh)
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
            column_extremes(img, y0..y1, &mut self.colmin, &mut self.colmax);
            let row = tyi * tx..(tyi + 1) * tx;
            #[cfg(any(target_arch = "arm", target_arch = "aarch64"))]
            if ts == 8 {
                let (a, b) = (&mut self.fold_a, &mut self.fold_b);
                tile_extremes_folded(&self.colmin, &mut self.tmin[row.clone()], a, b, u8::min);
                tile_extremes_folded(&self.colmax, &mut self.tmax[row], a, b, u8::max);
                continue;
            }
            #[cfg(target_arch = "x86_64")]
            if ts == 8 {
                tile_extremes8_sse2::<false>(&self.colmin, &mut self.tmin[row.clone()]);
                tile_extremes8_sse2::<true>(&self.colmax, &mut self.tmax[row]);
                continue;
            }
            tile_extremes(&self.colmin, &mut self.tmin[row.clone()], ts, u8::min, 255);
            tile_extremes(&self.colmax, &mut self.tmax[row], ts, u8::max, 0);
        }

        // 2. Threshold from the 3x3-tile neighbourhood where it has contrast; the 5x5-tile
        //    maximum is the local paper level the contrast is judged against.
        extreme3x3(
            &self.tmin,
            &mut self.nmin,
            &mut self.scratch,
            tx,
            ty,
            u8::min,
        );
        extreme3x3(
            &self.tmax,
            &mut self.nmax,
            &mut self.scratch,
            tx,
            ty,
            u8::max,
        );
        extreme3x3(
            &self.nmax,
            &mut self.wmax,
            &mut self.scratch,
            tx,
            ty,
            u8::max,
        );
        let (sum, n) = measure_tiles(
            &mut self.thr,
            &mut self.valid,
            &self.nmin,
            &self.nmax,
            &self.wmax,
            cfg.min_contrast.max(1),
        );

        // 3. Flat tiles inherit from measured neighbours: a forward sweep (from the left and
        //    above), then a backward one (from the right and below).
        self.measured.clone_from(&self.valid);
        fill_flat_tiles(&mut self.thr, &mut self.valid, tx, ty);
        settle_flat_tiles(&mut self.thr, &self.measured, &self.nmin, &self.nmax);

        // 4. Compare every pixel with its tile's threshold.
        self.thr_row.resize(w, 0);
        for tyi in 0..ty {
            expand_tiles(&self.thr[tyi * tx..(tyi + 1) * tx], &mut self.thr_row, ts);
            let y0 = tyi * ts;
            for y in y0..(y0 + ts).min(h) {
                pack_less_than(img.row(y), &self.thr_row, out.row_mut(y));
            }
        }
        sum.checked_div(n).unwrap_or(0) as u8
    }
}

/// Step 2 of the adaptive threshold: each tile whose 3x3-tile neighbourhood has contrast
/// (`nmax - nmin` at least `mc`, and at least a quarter of the 5x5-tile maximum `wmax`) gets
/// the midpoint threshold and `valid`; the others get 0 and stay invalid. Returns the sum and
/// the count of the thresholds set.
///
/// Contrast, absolute and relative to the local paper level: no marker circle is fainter than
/// a quarter of its paper (see `filter::MIN_RELATIVE_CONTRAST`), while sensor noise inside a
/// large dark area is, and must not punch holes in it.
///
/// Branch-free, so that the compiler vectorises it: with a branch per tile, this loop, the
/// flat tiles' loop ([`settle_flat_tiles`]) and the rest of `Thresholder::adaptive`'s own
/// code took 198 thousand instructions a frame (41 a tile), and 55 thousand branch-free
/// (x86_64, callgrind on 8 eval-dev frames). The same values as the branching form (tested).
fn measure_tiles(
    thr: &mut [u8],
    valid: &mut [bool],
    nmin: &[u8],
    nmax: &[u8],
    wmax: &[u8],
    mc: u8,
) -> (u64, u64) {
    for ((((t, v), &mn), &mx), &wide) in thr
        .iter_mut()
        .zip(valid.iter_mut())
        .zip(nmin)
        .zip(nmax)
        .zip(wmax)
    {
        // nmax >= nmin: the maximum and minimum over the same tiles.
        let d = mx.wrapping_sub(mn);
        // `&`, not `&&`: both sides are cheap, and a branch would stop the vectorisation.
        let ok = (d >= mc) & (4 * u16::from(d) >= u16::from(wide));
        // At most 255 where `ok` (mx > mn then).
        let th = ((u16::from(mn) + u16::from(mx)) / 2 + 1) as u8;
        *t = if ok { th } else { 0 };
        *v = ok;
    }
    // Thresholds of unmeasured tiles are 0, so the sum over all is the sum over the measured.
    // u32 lanes (u64 ones cost 15 thousand instructions a frame more), in chunks that cannot
    // overflow them: 2^24 tiles of at most 255.
    const CHUNK: usize = 1 << 24;
    let sum = thr.chunks(CHUNK).fold(0u64, |s, c| {
        s + u64::from(c.iter().map(|&t| u32::from(t)).sum::<u32>())
    });
    let n = valid.chunks(CHUNK).fold(0u64, |s, c| {
        s + u64::from(c.iter().map(|&v| u32::from(v)).sum::<u32>())
    });
    (sum, n)
}

/// The end of step 3: a flat tile (not `measured`) holds no edge, so it is wholly dark (the
/// inside of a large circle: threshold 255) or wholly bright (0), by where its level (the
/// midpoint of `nmin` and `nmax`) lies against the threshold it inherited. Texture too faint
/// to threshold so stays out of the labelling instead of splitting into thousands of specks.
/// Branch-free, as [`measure_tiles`].
fn settle_flat_tiles(thr: &mut [u8], measured: &[bool], nmin: &[u8], nmax: &[u8]) {
    for (((t, &m), &mn), &mx) in thr.iter_mut().zip(measured).zip(nmin).zip(nmax) {
        let mid = (u16::from(mn) + u16::from(mx)) / 2;
        let flat = if mid < u16::from(*t) { 255 } else { 0 };
        *t = if m { *t } else { flat };
    }
}

/// Lanes of [`column_extremes`]' strips: four SSE2 or NEON registers of bytes, so eight hold
/// a strip's minima and maxima (32 lanes, two registers each: 186 thousand instructions a
/// frame in this loop on x86_64 against 133, callgrind on 8 eval-dev frames; armv7's
/// threshold stage 1,173 against 908 under qemu, 48 frames).
const STRIP: usize = 64;

/// `colmin[x]` and `colmax[x]`: the darkest and brightest level of column `x` over `rows`
/// of `img` (at least one row).
///
/// Strip by strip of [`STRIP`] columns, the strip's running extremes stay in registers down
/// all the rows (a fixed-width loop the compiler vectorises, on every target), and are
/// stored once: updating whole rows of extremes in memory, row after row, made the whole
/// threshold 1,034 thousand instructions a frame against 998 (callgrind on 48 of eval-dev's
/// frames, docs/detector.md "Instruction counts").
fn column_extremes(
    img: &GrayView<'_>,
    rows: std::ops::Range<usize>,
    colmin: &mut [u8],
    colmax: &mut [u8],
) {
    let w = img.width();
    let strips = w / STRIP;
    for k in 0..strips {
        strip_extremes::<STRIP>(img, rows.clone(), k * STRIP, colmin, colmax);
    }
    // A half strip where one fits: a tracked window's width is no multiple of 64, and the
    // per-column loop below costs more than a strip (a small gain: the tracked path's
    // threshold took 504.8 thousand instructions a frame without it, 503.1 with it,
    // callgrind on eval-dev's sequence).
    let mut done = strips * STRIP;
    if w - done >= STRIP / 2 {
        strip_extremes::<{ STRIP / 2 }>(img, rows.clone(), done, colmin, colmax);
        done += STRIP / 2;
    }
    // The columns past the last strip.
    let rest = done..w;
    colmin[rest.clone()].fill(u8::MAX);
    colmax[rest.clone()].fill(0);
    for y in rows {
        let r = &img.row(y)[rest.clone()];
        for ((mn, mx), &p) in colmin[rest.clone()]
            .iter_mut()
            .zip(&mut colmax[rest.clone()])
            .zip(r)
        {
            *mn = (*mn).min(p);
            *mx = (*mx).max(p);
        }
    }
}

/// [`column_extremes`] of the `N` columns from `x0` (which must lie inside the image): the
/// running extremes in registers down the rows, stored once.
#[inline(always)]
fn strip_extremes<const N: usize>(
    img: &GrayView<'_>,
    rows: std::ops::Range<usize>,
    x0: usize,
    colmin: &mut [u8],
    colmax: &mut [u8],
) {
    let cols = x0..x0 + N;
    let mut mn = [u8::MAX; N];
    let mut mx = [0u8; N];
    for y in rows {
        let r: &[u8; N] = match img.row(y)[cols.clone()].try_into() {
            Ok(r) => r,
            Err(_) => continue, // never: the range is N columns long
        };
        for i in 0..N {
            mn[i] = mn[i].min(r[i]);
            mx[i] = mx[i].max(r[i]);
        }
    }
    colmin[cols.clone()].copy_from_slice(&mn);
    colmax[cols].copy_from_slice(&mx);
}

/// `out[t]` = the extreme (`op`, starting from `init`) of the `ts` columns of tile `t` in
/// `cols` (the last tile may be narrower). The default 8 px tiles take a fixed-width loop the
/// compiler unrolls; a dynamic-width fold per tile cost about 35 instructions a tile.
#[inline(always)]
fn tile_extremes(cols: &[u8], out: &mut [u8], ts: usize, op: fn(u8, u8) -> u8, init: u8) {
    if ts == 8 {
        let full = cols.chunks_exact(8);
        let rest = full.remainder();
        let n = full.len();
        for (t, c) in out.iter_mut().zip(full) {
            let m01 = op(c[0], c[1]);
            let m23 = op(c[2], c[3]);
            let m45 = op(c[4], c[5]);
            let m67 = op(c[6], c[7]);
            *t = op(op(m01, m23), op(m45, m67));
        }
        if let Some(t) = out.get_mut(n) {
            *t = rest.iter().copied().fold(init, op);
        }
    } else {
        for (t, c) in out.iter_mut().zip(cols.chunks(ts)) {
            *t = c.iter().copied().fold(init, op);
        }
    }
}

/// [`tile_extremes`] for 8 px tiles on x86_64 (`MAX`: maxima, else minima), 16 tiles at a
/// time in SSE2: each 16 bytes (two tiles) folded onto their first byte of each 8 by three
/// shift-and-extreme steps, then 8 such registers packed into one of 16 tile extremes. The
/// tiles past the last group of 16 take [`tile_extremes`]. The fixed-width loop took about 13
/// instructions a tile and side (callgrind, 8 eval-dev frames); same values (tested).
#[cfg(target_arch = "x86_64")]
fn tile_extremes8_sse2<const MAX: bool>(cols: &[u8], out: &mut [u8]) {
    use std::arch::x86_64::*;
    let mut groups = 0;
    for (src, dst) in cols.chunks_exact(128).zip(out.chunks_exact_mut(16)) {
        // SAFETY: SSE2 is part of the x86_64 baseline. Load i reads bytes 16 i to 16 i + 15
        // of the 128-byte chunk `src` (i < 8), the store the 16 bytes of the 16-byte chunk
        // `dst`; unaligned loads and stores are allowed.
        unsafe {
            let op = |a: __m128i, b: __m128i| {
                if MAX {
                    _mm_max_epu8(a, b)
                } else {
                    _mm_min_epu8(a, b)
                }
            };
            // Byte 0 and byte 8 of the result: the extreme of bytes 0-7 and of 8-15. The
            // shifts fill with zeros, which only reach the bytes that are dropped.
            let fold = |i: usize| {
                let x = _mm_loadu_si128(src.as_ptr().add(16 * i) as *const __m128i);
                let x = op(x, _mm_srli_epi16(x, 8));
                let x = op(x, _mm_srli_epi32(x, 16));
                let x = op(x, _mm_srli_epi64(x, 32));
                _mm_and_si128(x, _mm_set1_epi64x(0xFF))
            };
            // Each u64 lane holds one tile's extreme (at most 255): two signed 32-bit packs
            // make 16-bit lanes of 8 tiles, an unsigned 16-bit pack bytes of 16.
            let lo = _mm_packs_epi32(
                _mm_packs_epi32(fold(0), fold(1)),
                _mm_packs_epi32(fold(2), fold(3)),
            );
            let hi = _mm_packs_epi32(
                _mm_packs_epi32(fold(4), fold(5)),
                _mm_packs_epi32(fold(6), fold(7)),
            );
            _mm_storeu_si128(dst.as_mut_ptr() as *mut __m128i, _mm_packus_epi16(lo, hi));
        }
        groups += 1;
    }
    let done = 16 * groups;
    if MAX {
        tile_extremes(&cols[8 * done..], &mut out[done..], 8, u8::max, 0);
    } else {
        tile_extremes(&cols[8 * done..], &mut out[done..], 8, u8::min, 255);
    }
}

/// [`tile_extremes`] for 8 px tiles as three levels of pairs (`a` and `b` hold the first
/// two; they grow to the widest row once): each level one loop of `op(v[2i], v[2i + 1])`,
/// which NEON does 16 pairs an instruction (a de-interleaving load and one `vmin` or `vmax`).
/// The ARM targets' only: x86_64 does not vectorise these loops, and its fixed-width loop is
/// cheaper there. Counted under qemu (`scripts/pi-instructions.sh`, 48 eval-dev frames), it
/// took the threshold stage from 1,384 to 1,173 thousand instructions a frame on armv7 (the
/// fixed-width loop: about 28 instructions a tile and side there) and from 945 to 809 on
/// aarch64. Same values as [`tile_extremes`] (tested on every target).
#[cfg_attr(
    not(any(target_arch = "arm", target_arch = "aarch64")),
    allow(dead_code)
)]
#[inline(always)]
fn tile_extremes_folded<F: Fn(u8, u8) -> u8 + Copy>(
    cols: &[u8],
    out: &mut [u8],
    a: &mut Vec<u8>,
    b: &mut Vec<u8>,
    op: F,
) {
    let full = (cols.len() / 8).min(out.len());
    if a.len() < 4 * full {
        a.resize(4 * full, 0);
        b.resize(2 * full, 0);
    }
    let (a, b) = (&mut a[..4 * full], &mut b[..2 * full]);
    for (o, p) in a.iter_mut().zip(cols[..8 * full].chunks_exact(2)) {
        *o = op(p[0], p[1]);
    }
    for (o, p) in b.iter_mut().zip(a.chunks_exact(2)) {
        *o = op(p[0], p[1]);
    }
    for (o, p) in out[..full].iter_mut().zip(b.chunks_exact(2)) {
        *o = op(p[0], p[1]);
    }
    if let (Some(t), Some((&first, rest))) = (out.get_mut(full), cols[8 * full..].split_first()) {
        *t = rest.iter().fold(first, |m, &v| op(m, v));
    }
}

/// Expands one row of tile thresholds to one threshold per pixel (`row`'s length is the
/// width; the last tile may be narrower).
#[inline(always)]
fn expand_tiles(tiles: &[u8], row: &mut [u8], ts: usize) {
    if ts == 8 {
        let mut chunks = row.chunks_exact_mut(8);
        for (c, &t) in (&mut chunks).zip(tiles) {
            c.copy_from_slice(&[t; 8]);
        }
        let n = row.len() / 8;
        if let (Some(&t), rest) = (tiles.get(n), &mut row[n * 8..]) {
            rest.fill(t);
        }
    } else {
        for (c, &t) in row.chunks_mut(ts).zip(tiles) {
            c.fill(t);
        }
    }
}

/// Gives each tile without a threshold of its own (`valid` false) the mean threshold of its
/// known neighbours: a forward sweep from the left and above, then a backward sweep from the
/// right and below, so a flat region takes the threshold of the textured tiles around it.
fn fill_flat_tiles(thr: &mut [u8], valid: &mut [bool], tx: usize, ty: usize) {
    // A row whose tiles are all known has nothing to inherit: it is skipped whole (a
    // branch-free check the compiler vectorises). After the forward sweep that is most rows.
    let known = |valid: &[bool], tyi: usize| {
        valid[tyi * tx..(tyi + 1) * tx]
            .iter()
            .fold(true, |all, &v| all & v)
    };
    for tyi in 0..ty {
        if known(valid, tyi) {
            continue;
        }
        for txi in 0..tx {
            let i = tyi * tx + txi;
            inherit(
                thr,
                valid,
                i,
                [(txi > 0).then(|| i - 1), (tyi > 0).then(|| i - tx)],
            );
        }
    }
    for tyi in (0..ty).rev() {
        if known(valid, tyi) {
            continue;
        }
        for txi in (0..tx).rev() {
            let i = tyi * tx + txi;
            inherit(
                thr,
                valid,
                i,
                [
                    (txi + 1 < tx).then(|| i + 1),
                    (tyi + 1 < ty).then(|| i + tx),
                ],
            );
        }
    }
}

/// One step of [`fill_flat_tiles`]' sweeps: tile `i`, if unknown, takes the mean threshold of
/// its known `neighbours` (if any) and becomes known.
#[inline(always)]
fn inherit(thr: &mut [u8], valid: &mut [bool], i: usize, neighbours: [Option<usize>; 2]) {
    if valid[i] {
        return;
    }
    let (mut s, mut c) = (0u16, 0u16);
    for n in neighbours.into_iter().flatten() {
        if valid[n] {
            s += u16::from(thr[n]);
            c += 1;
        }
    }
    if let Some(t) = s.checked_div(c) {
        thr[i] = t as u8;
        valid[i] = true;
    }
}

#[cfg(test)]
mod tests {
    use super::*;
    use proptest::prelude::*;

    proptest! {
        #![proptest_config(ProptestConfig { cases: 200, rng_seed: proptest::test_runner::RngSeed::Fixed(3), ..ProptestConfig::default() })]
        #[test]
        fn vector_kernel_is_bit_exact(row in proptest::collection::vec(any::<u8>(), 0..400), seed in any::<u8>()) {
            let thr: Vec<u8> = row.iter().enumerate().map(|(i, _)| seed.wrapping_add((i * 37) as u8)).collect();
            let words = row.len().div_ceil(64);
            // One word more than the row needs, and every word dirty: all are written.
            let mut a = vec![u64::MAX; words + 1];
            let mut b = vec![0u64; words];
            pack_less_than(&row, &thr, &mut a);
            pack_less_than_scalar(&row, &thr, &mut b);
            prop_assert_eq!(a[words], 0);
            prop_assert_eq!(&a[..words], &b[..]);
        }

        /// The portable kernel (armv7's), checked on every target: thresholds at, one above
        /// and one below each pixel, and anywhere, with the extremes 0 and 255 drawn often.
        #[test]
        fn portable_kernel_is_bit_exact(
            px in proptest::collection::vec(prop_oneof![Just(0u8), Just(255u8), any::<u8>()], 64),
            offsets in proptest::collection::vec(prop_oneof![Just(0i16), Just(1), Just(-1), -255i16..=255], 64),
        ) {
            let thr: Vec<u8> = px.iter().zip(&offsets).map(|(&p, &o)| (i16::from(p) + o).clamp(0, 255) as u8).collect();
            let (Ok(p), Ok(t)) = (<&[u8; 64]>::try_from(&px[..]), <&[u8; 64]>::try_from(&thr[..])) else {
                panic!("64 pixels drawn");
            };
            prop_assert_eq!(pack64_portable(p, t), pack_word_scalar(&px, &thr));
        }
    }

    /// Steps 2 and 3's tile loops as first written (a branch per tile), the reference for
    /// [`measure_tiles`] and [`settle_flat_tiles`].
    fn measure_and_settle_reference(
        nmin: &[u8],
        nmax: &[u8],
        wmax: &[u8],
        inherited: &[u8],
        mc: u8,
    ) -> (Vec<u8>, Vec<bool>, u64, u64) {
        let mut thr = vec![0u8; nmin.len()];
        let mut valid = vec![false; nmin.len()];
        let (mut sum, mut n) = (0u64, 0u64);
        for i in 0..nmin.len() {
            let (mn, mx, wide) = (nmin[i], nmax[i], wmax[i]);
            if mx - mn >= mc && 4 * u16::from(mx - mn) >= u16::from(wide) {
                let th = ((u16::from(mn) + u16::from(mx)) / 2 + 1) as u8;
                thr[i] = th;
                valid[i] = true;
                sum += u64::from(th);
                n += 1;
            }
        }
        let mut settled = thr.clone();
        for i in 0..nmin.len() {
            if !valid[i] {
                let mid = (u16::from(nmin[i]) + u16::from(nmax[i])) / 2;
                settled[i] = if mid < u16::from(inherited[i]) {
                    255
                } else {
                    0
                };
            }
        }
        (settled, valid, sum, n)
    }

    proptest! {
        #![proptest_config(ProptestConfig { cases: 300, rng_seed: proptest::test_runner::RngSeed::Fixed(11), ..ProptestConfig::default() })]
        #[test]
        fn branch_free_tile_loops_equal_the_branching_ones(
            tiles in proptest::collection::vec((any::<u8>(), any::<u8>(), any::<u8>(), any::<u8>()), 0..200),
            mc in 1u8..=255,
        ) {
            // nmin <= nmax <= wmax, as the 3x3 and 5x5 extremes are.
            let nmin: Vec<u8> = tiles.iter().map(|t| t.0.min(t.1)).collect();
            let nmax: Vec<u8> = tiles.iter().map(|t| t.0.max(t.1)).collect();
            let wmax: Vec<u8> = tiles.iter().zip(&nmax).map(|(t, &mx)| mx.max(t.2)).collect();
            let inherited: Vec<u8> = tiles.iter().map(|t| t.3).collect();
            let (want_thr, want_valid, want_sum, want_n) = measure_and_settle_reference(&nmin, &nmax, &wmax, &inherited, mc);
            let mut thr = vec![7u8; tiles.len()];
            let mut valid = vec![true; tiles.len()];
            let (sum, n) = measure_tiles(&mut thr, &mut valid, &nmin, &nmax, &wmax, mc);
            prop_assert_eq!((sum, n), (want_sum, want_n));
            prop_assert_eq!(&valid, &want_valid);
            // What fill_flat_tiles leaves in the unmeasured tiles, then settled.
            for (t, (&v, &inh)) in thr.iter_mut().zip(valid.iter().zip(&inherited)) {
                if !v {
                    *t = inh;
                }
            }
            settle_flat_tiles(&mut thr, &valid, &nmin, &nmax);
            prop_assert_eq!(thr, want_thr);
        }
    }

    /// `fill_flat_tiles` as first written: every tile visited in both sweeps, no row
    /// skipped.
    fn fill_flat_tiles_reference(thr: &mut [u8], valid: &mut [bool], tx: usize, ty: usize) {
        for tyi in 0..ty {
            for txi in 0..tx {
                let i = tyi * tx + txi;
                inherit(
                    thr,
                    valid,
                    i,
                    [(txi > 0).then(|| i - 1), (tyi > 0).then(|| i - tx)],
                );
            }
        }
        for tyi in (0..ty).rev() {
            for txi in (0..tx).rev() {
                let i = tyi * tx + txi;
                let next = [
                    (txi + 1 < tx).then(|| i + 1),
                    (tyi + 1 < ty).then(|| i + tx),
                ];
                inherit(thr, valid, i, next);
            }
        }
    }

    proptest! {
        #![proptest_config(ProptestConfig { cases: 300, rng_seed: proptest::test_runner::RngSeed::Fixed(13), ..ProptestConfig::default() })]
        #[test]
        fn filling_flat_tiles_skips_known_rows_without_changing_a_tile(
            tx in 1usize..12,
            ty in 1usize..10,
            // How often a tile is known: none, few, most, all.
            density in prop_oneof![Just(0u8), Just(20), Just(200), Just(255)],
            seed in any::<u64>(),
        ) {
            let mut state = seed | 1;
            let mut next = move || { state ^= state << 13; state ^= state >> 7; state ^= state << 17; state };
            let n = tx * ty;
            let mut valid: Vec<bool> = (0..n).map(|_| (next() % 256) < u64::from(density) || density == 255).collect();
            // Whole known rows now and then, as most rows of a frame are.
            for tyi in 0..ty {
                if next() % 3 == 0 {
                    valid[tyi * tx..(tyi + 1) * tx].fill(true);
                }
            }
            let thr: Vec<u8> = (0..n).map(|_| next() as u8).collect();
            let (mut t1, mut v1) = (thr.clone(), valid.clone());
            let (mut t2, mut v2) = (thr, valid);
            fill_flat_tiles(&mut t1, &mut v1, tx, ty);
            fill_flat_tiles_reference(&mut t2, &mut v2, tx, ty);
            prop_assert_eq!(t1, t2);
            prop_assert_eq!(v1, v2);
        }
    }

    #[test]
    fn portable_kernel_sets_each_bit_alone() {
        for i in 0..64 {
            let mut p = [128u8; 64];
            p[i] = 127;
            assert_eq!(pack64_portable(&p, &[128u8; 64]), 1u64 << i, "pixel {i}");
        }
        assert_eq!(pack64_portable(&[0u8; 64], &[1u8; 64]), u64::MAX);
        assert_eq!(pack64_portable(&[255u8; 64], &[255u8; 64]), 0);
    }

    proptest! {
        #![proptest_config(ProptestConfig { cases: 200, rng_seed: proptest::test_runner::RngSeed::Fixed(5), ..ProptestConfig::default() })]
        #[test]
        fn fixed_width_tile_loops_match_the_general_ones(cols in proptest::collection::vec(any::<u8>(), 1..600)) {
            let tiles = cols.len().div_ceil(8);
            for (op, init) in [(u8::min as fn(u8, u8) -> u8, 255u8), (u8::max, 0)] {
                let mut fast = vec![0u8; tiles];
                tile_extremes(&cols, &mut fast, 8, op, init);
                let slow: Vec<u8> = cols.chunks(8).map(|c| c.iter().copied().fold(init, op)).collect();
                let (mut a, mut b) = (Vec::new(), Vec::new());
                let mut folded = vec![0u8; tiles];
                tile_extremes_folded(&cols, &mut folded, &mut a, &mut b, op);
                prop_assert_eq!(&fast, &slow);
                prop_assert_eq!(&folded, &slow);
                #[cfg(target_arch = "x86_64")]
                {
                    let mut sse2 = vec![0u8; tiles];
                    if init == 0 {
                        tile_extremes8_sse2::<true>(&cols, &mut sse2);
                    } else {
                        tile_extremes8_sse2::<false>(&cols, &mut sse2);
                    }
                    prop_assert_eq!(&sse2, &slow);
                }
            }
            let mut row = vec![0u8; cols.len()];
            expand_tiles(&cols[..tiles], &mut row, 8);
            let want: Vec<u8> = (0..cols.len()).map(|x| cols[x / 8]).collect();
            prop_assert_eq!(row, want);
        }
    }

    proptest! {
        #![proptest_config(ProptestConfig { cases: 100, rng_seed: proptest::test_runner::RngSeed::Fixed(9), ..ProptestConfig::default() })]
        #[test]
        fn column_extremes_match_a_fold_down_each_column(w in 1usize..150, h in 1usize..10, seed in any::<u64>()) {
            let mut s = seed | 1;
            let px: Vec<u8> = (0..w * h).map(|_| { s ^= s << 13; s ^= s >> 7; s ^= s << 17; (s >> 24) as u8 }).collect();
            let img = GrayView::new(&px, w, h).unwrap();
            for y0 in 0..h {
                let (mut mn, mut mx) = (vec![7u8; w], vec![7u8; w]);
                column_extremes(&img, y0..h, &mut mn, &mut mx);
                for x in 0..w {
                    let col = (y0..h).map(|y| px[y * w + x]);
                    prop_assert_eq!(mn[x], col.clone().min().unwrap());
                    prop_assert_eq!(mx[x], col.max().unwrap());
                }
            }
        }
    }

    #[test]
    fn otsu_splits_two_levels() {
        let mut h = [0u32; 256];
        h[30] = 500;
        h[31] = 500;
        h[180] = 1000;
        let t = otsu_from_histogram(&h);
        assert!((31..180).contains(&t), "{t}");
        assert_eq!(otsu_from_histogram(&[0; 256]), 0);
    }

    fn frame(w: usize, h: usize, f: impl Fn(usize, usize) -> u8) -> Vec<u8> {
        (0..w * h).map(|i| f(i % w, i / w)).collect()
    }

    #[test]
    fn adaptive_keeps_a_large_disc_solid_and_a_blank_wall_bright() {
        // A 120 px disc (far larger than the 24 px tile neighbourhood) on a gradient.
        let (w, h) = (320, 240);
        let px = frame(w, h, |x, y| {
            let d = ((x as f64 - 160.0).powi(2) + (y as f64 - 120.0).powi(2)).sqrt();
            if d < 60.0 {
                20
            } else {
                (120 + x / 4) as u8
            }
        });
        let img = GrayView::new(&px, w, h).unwrap();
        let mut t = Thresholder::default();
        let mut bits = BitImage::default();
        t.binarize(&img, &DetectorConfig::default(), &mut bits);
        for (x, y) in [(160, 120), (110, 120), (200, 150), (160, 65)] {
            assert!(bits.get(x, y), "disc pixel ({x}, {y}) not dark");
        }
        for (x, y) in [(10, 10), (300, 220), (20, 200), (160, 190)] {
            assert!(!bits.get(x, y), "wall pixel ({x}, {y}) dark");
        }
    }

    #[test]
    fn adaptive_follows_a_shadow_edge() {
        // Paper 200 | shadowed paper 90, with dots of ink 30 | 12 on both sides.
        let (w, h) = (256, 128);
        let px = frame(w, h, |x, y| {
            let lit = x < 128;
            let dot = ((x % 32) as i32 - 16).pow(2) + ((y % 32) as i32 - 16).pow(2) < 36;
            match (lit, dot) {
                (true, true) => 30,
                (true, false) => 200,
                (false, true) => 12,
                (false, false) => 90,
            }
        });
        let img = GrayView::new(&px, w, h).unwrap();
        let mut t = Thresholder::default();
        let mut bits = BitImage::default();
        t.binarize(&img, &DetectorConfig::default(), &mut bits);
        assert!(
            bits.get(16, 16) && bits.get(176, 48),
            "dots on both sides are dark"
        );
        assert!(
            !bits.get(8, 8) && !bits.get(200, 8),
            "paper on both sides is bright"
        );
        // The global threshold would lose the shadowed paper to the dark class.
        t.binarize(&img, &DetectorConfig::seed(), &mut bits);
        assert!(bits.get(200, 8));
    }

    #[test]
    fn tiny_and_empty_frames() {
        let mut t = Thresholder::default();
        let mut bits = BitImage::default();
        for (w, h) in [(0, 0), (1, 1), (1, 9), (65, 1), (3, 2)] {
            let px = vec![7u8; w * h];
            let img = GrayView::new(&px, w, h).unwrap();
            for cfg in [DetectorConfig::default(), DetectorConfig::seed()] {
                t.binarize(&img, &cfg, &mut bits);
                assert_eq!((bits.width(), bits.height()), (w, h));
            }
        }
    }
}
