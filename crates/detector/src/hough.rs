//! The Hough backend: circle candidates from a gradient Hough transform on the grey levels,
//! the thesis' alternative to connected components (its reference \[40\] approach: a 2-D
//! accumulator of centres first, then a radius histogram per centre peak), made tolerant of
//! the ellipses that tilted circles image to, and fast.
//!
//! It runs on an image pyramid (the frame, then 2x2 box averages of it): level `l` looks for
//! circles whose half-chords are [`LEVEL_RMIN`]..=[`LEVEL_RMAX`] level pixels, i.e. about
//! `2^l` times that in the frame (level 0 from the configured least diameter up to
//! [`LEVEL0_RMAX`] only: level 1 sees the rest). Coarse levels halve the blur and the cost of
//! large circles, and every search stays short. Per level:
//!
//! 1. **Gradients.** 3x3 Sobel gradients in integers; an edge point is a pixel whose L1
//!    gradient magnitude reaches [`edge_threshold`], is a local maximum across the edge
//!    (non-maximum suppression in four directions) and has the contrast of printed ink
//!    across it ([`EDGE_RELATIVE_CONTRAST`]).
//! 2. **Centre votes along the gradient.** The marker's circles are dark on bright paper, so
//!    the gradient at their rim points away from the centre. Each edge point looks along its
//!    ray *against* the gradient, within a cone of [`CONE_DEG`], for the edge point on the
//!    far side of the dark disc whose gradient is most nearly opposite its own, and votes
//!    for the midpoint of the two if that midpoint is dark. A disc or an ellipse is centrally
//!    symmetric, and the points of an ellipse with opposite gradients are symmetric about its
//!    centre: so every rim point of a circle, of a tilted circle's ellipse and of a
//!    symmetrically blurred one votes for the same cell, where plain ray voting would smear
//!    an ellipse's votes along its major axis. The search reads edges bucketed by gradient
//!    direction (each edge also under its two neighbouring directions, so one bucket per
//!    cell row holds all a search reads) and by cell, with integer (Q14) arithmetic and
//!    without branches in its inner loop; ties go to the first edge in a fixed scan order.
//! 3. **Centre peaks.** Local maxima of the level's accumulator whose 3x3 sum reaches
//!    [`MIN_CENTER_VOTES`] and [`MIN_PEAK_SCORE`] per pixel of circumference; at most
//!    [`MAX_PEAKS`] strongest are kept.
//! 4. **Radius histograms.** The votes (kept in a list, no second search) that fell in each
//!    peak's 3x3 cells are counted by chord length; the band of chord lengths from `2b` to
//!    `2a` of an ellipse (axis ratio at least one half; three bins for a circle) with the most
//!    support against its circumference wins, if it holds [`MIN_SUPPORT`] of it. The centre
//!    is the mean midpoint of the peak's votes.
//!
//! The thresholds are relaxed for recall: every survivor then passes the same grey-level
//! tests as a connected component ([`CandidateFilter::levels`]) and is refined to a sub-pixel
//! centre by the same re-measurement ([`filter::refine`](crate::filter::refine)) on the frame
//! itself, twice (the second window shaped and centred by the first result), and recognition
//! treats it like any candidate. All buffers live in [`HoughFinder`] and are reused: no
//! allocation per frame once warm.

use std::f64::consts::PI;

use crate::filter::{refine, Candidate, CandidateFilter, WINDOW_SCALE};
use crate::{DetectorConfig, GrayView};

/// Least 3x3 votes of a centre peak per pixel of circumference (`2 pi r + 4`, `r` the mean
/// half-chord of its votes); a dark disc's rim gives about 1.
pub const MIN_PEAK_SCORE: f32 = 0.3;
/// Least 3x3 sum of centre votes at a peak.
pub const MIN_CENTER_VOTES: u32 = 6;
/// Most centre peaks examined per level and frame (the strongest).
pub const MAX_PEAKS: usize = 1024;
/// Least share of a circle's circumference (`pi (a + b)` edge points) whose votes must fall
/// in its radius band.
pub const MIN_SUPPORT: f64 = 0.3;
/// Least contrast, percent of the bright side, between the pixels two pixels either side
/// of an edge point along its gradient (a quarter for printed ink, relaxed for blur).
pub const EDGE_RELATIVE_CONTRAST: i32 = 20;
/// Least half-chord searched on the levels above the frame, level pixels.
pub const LEVEL_RMIN: i32 = 2;
/// Largest half-chord searched on every level, level pixels (the next level's range starts
/// at half of it in its own pixels, so consecutive levels overlap).
pub const LEVEL_RMAX: i32 = 9;
/// Largest half-chord searched on the frame itself (level 0), pixels. Level 1 searches
/// half-chords from [`LEVEL_RMIN`] of its pixels, twice that in the frame's: level 0 keeps the
/// small circles that no coarser level sees, and a pixel of overlap with level 1. (Searching
/// it up to [`LEVEL_RMAX`] as well found the same markers on eval-dev at 1.15 times the
/// whole backend's cost, measured before its other speed-ups: the frame has most of the
/// edges, and the longer chords make their walks and searches longer.)
pub const LEVEL0_RMAX: i32 = 2 * LEVEL_RMIN + 1;
/// Half-angle of the cone around the ray against the gradient in which the opposite edge
/// point is looked for, degrees: an ellipse of axis ratio `q` has its opposite point up to
/// `atan((1 - q^2) / 2q)` off the normal (37 degrees at `q` = 0.5).
pub const CONE_DEG: f64 = 40.0;
/// Most angle between one edge point's gradient and the reverse of its partner's, degrees.
pub const OPPOSITE_DEG: f64 = 30.0;
/// Side of the grid cells the edges are bucketed by, pixels.
const CELL: i32 = 8;
/// Most pyramid levels.
const MAX_LEVELS: usize = 6;
/// Gradient direction buckets (each 22.5 degrees); the partner search reads the opposite
/// bucket and its two neighbours.
const BINS: usize = 16;
/// Fixed-point shift of the unit vectors (Q14).
const Q: u32 = 14;

/// Least L1 Sobel magnitude `|gx| + |gy|` of an edge point: a sharp step of `c` grey
/// levels gives `4c` to `8c`; the threshold is `3 min_contrast`, relaxed for blur.
pub fn edge_threshold(cfg: &DetectorConfig) -> i32 {
    (3 * i32::from(cfg.min_contrast)).max(16)
}

/// An edge point of one level.
#[derive(Clone, Copy, Debug, Default)]
struct Edge {
    x: i32,
    y: i32,
    /// Unit vector against the gradient (towards the dark side), Q14.
    ux: i32,
    uy: i32,
    /// Grey level at the edge point: the midpoint of a pair must be darker than both.
    level: u8,
    /// Gradient direction bucket.
    bin: u8,
    /// Steps along the ray until it leaves the dark side (first pixel brighter than
    /// `level + margin`).
    exit: u8,
    /// Raster order of the edge's 8 x 8 block, then of the edge in it (`block * 64 + (y % 8)
    /// * 8 + x % 8`, set by [`HoughFinder::bucket`]): the partner search breaks ties by it.
    ord: u32,
    /// In [`HoughFinder::sorted`], which of the three direction buckets a search reads the
    /// edge's own is, 0 to 2 (the search's tie order).
    rank: u8,
}

/// A centre vote: the midpoint of two opposite edge points.
#[derive(Clone, Copy, Debug, Default)]
struct Vote {
    /// Accumulator cell.
    cell: u32,
    /// Midpoint, in half level pixels.
    x2: u32,
    y2: u32,
    /// Chord length, level pixels (rounded).
    chord: u16,
}

/// A centre peak of a level's accumulator.
#[derive(Clone, Copy, Debug, Default)]
struct Peak {
    cx: u32,
    cy: u32,
    /// 3x3 vote sum against the circumference at the votes' mean half-chord.
    score: f32,
}

/// Per peak: its votes' sums, filled from the vote list.
#[derive(Clone, Copy, Debug, Default)]
struct PeakSums {
    n: u32,
    x2: u64,
    y2: u64,
}

/// Counts of the last frame.
#[derive(Clone, Copy, Debug, Default, PartialEq, Eq)]
pub struct HoughStats {
    /// Edge points after non-maximum suppression, over all levels.
    pub edges: usize,
    /// Centre peaks examined, over all levels.
    pub peaks: usize,
}

/// One pyramid level's buffers.
#[derive(Clone, Debug, Default)]
struct Level {
    width: usize,
    height: usize,
    /// The level's image (empty for level 0, which is the frame itself).
    img: Vec<u8>,
    gx: Vec<i16>,
    gy: Vec<i16>,
    mag: Vec<u16>,
    /// Centre votes per cell, and their summed chord lengths.
    acc: Vec<u32>,
    acc_len: Vec<u32>,
    /// Per cell: 0, or 1 + the index of the peak whose 3x3 neighbourhood holds it.
    peak_map: Vec<u16>,
}

/// The Hough candidate finder; create once and reuse (its buffers grow to the largest frame
/// seen).
#[derive(Clone, Debug, Default)]
pub struct HoughFinder {
    width: usize,
    height: usize,
    levels: Vec<Level>,
    edges: Vec<Edge>,
    /// The edges bucketed by (direction bucket, grid cell), and the bucket starts. Each edge
    /// is in three buckets, its own direction bucket's and its two neighbours', so that one
    /// bucket holds what a search for a partner in that direction reads.
    sorted: Vec<Edge>,
    starts: Vec<u32>,
    votes: Vec<Vote>,
    peaks: Vec<Peak>,
    sums: Vec<PeakSums>,
    /// Per peak: votes by chord length `0..=2 LEVEL_RMAX + 1`, row-major.
    hist: Vec<u16>,
    /// Candidates before de-duplication, with their support.
    found: Vec<(f64, Candidate)>,
    stats: HoughStats,
    /// Cosines of [`CONE_DEG`] and [`OPPOSITE_DEG`], Q14.
    cos_cone: i64,
    /// Rotations by plus and minus [`CONE_DEG`] (cos, sin), Q14.
    cone: [[i32; 2]; 2],
    cos_opposite: i64,
}

/// The flag of a cell's chord sum that [`HoughFinder::find_peaks`] sets on the cells it has
/// looked at.
const SEEN: u32 = 1 << 31;

/// Chord-length bins of the radius histograms.
const NBINS: usize = 2 * LEVEL_RMAX as usize + 2;

impl HoughFinder {
    /// Counts of the last call to [`HoughFinder::find`].
    pub fn stats(&self) -> HoughStats {
        self.stats
    }

    /// Appends to `out` the circle candidates of `img` (refined, de-duplicated), found with
    /// the size bounds and grey-level tests of `filter` and `cfg`.
    #[inline(never)] // a stage of its own in callgrind's counts (scripts/instructions.sh)
    pub fn find(
        &mut self,
        img: &GrayView<'_>,
        cfg: &DetectorConfig,
        filter: &CandidateFilter,
        out: &mut Vec<Candidate>,
    ) {
        self.stats = HoughStats::default();
        let (w, h) = (img.width(), img.height());
        if w < 8 || h < 8 || w > usize::from(u16::MAX) || h > usize::from(u16::MAX) {
            return;
        }
        let dmax = filter.max_diameter(w, h);
        let rmin = (cfg.min_diameter_px / 2.0).max(1.0);
        let rmax = (dmax / 2.0).max(rmin + 1.0);
        // Levels until the largest radius is covered (the levels' images at least 16 px).
        let mut nlevels = 1;
        while nlevels < MAX_LEVELS
            && f64::from(LEVEL_RMAX) * f64::from(1u32 << (nlevels - 1)) < rmax
            && (w >> nlevels) >= 16
            && (h >> nlevels) >= 16
        {
            nlevels += 1;
        }
        self.resize(img, nlevels);
        let scale = |v: f64| (v * f64::from(1 << Q)).round() as i64;
        self.cos_cone = scale(CONE_DEG.to_radians().cos());
        self.cos_opposite = scale(OPPOSITE_DEG.to_radians().cos());
        let (sn, cs) = CONE_DEG.to_radians().sin_cos();
        self.cone = [
            [scale(cs) as i32, scale(sn) as i32],
            [scale(cs) as i32, -scale(sn) as i32],
        ];
        self.found.clear();
        let threshold = edge_threshold(cfg);
        let margin = cfg.min_contrast / 2;
        for l in 0..nlevels {
            let lo = if l == 0 {
                // Tilted circles of the least size have half-chords down to half of it.
                ((0.5 * rmin).floor() as i32).max(1)
            } else {
                LEVEL_RMIN
            };
            let mut level = std::mem::take(&mut self.levels[l]);
            let limg = std::mem::take(&mut level.img);
            let view = if l == 0 {
                Ok(*img)
            } else {
                GrayView::new(&limg, level.width, level.height)
            };
            if let Ok(view) = view {
                gradients(&view, &mut level);
                let hi = if l == 0 { LEVEL0_RMAX } else { LEVEL_RMAX };
                self.edge_points(&view, &level, threshold, margin, hi);
                self.stats.edges += self.edges.len();
                self.bucket(&level);
                self.vote(&view, &mut level, lo, hi);
                self.find_peaks(&mut level);
                self.stats.peaks += self.peaks.len();
                self.radius_histograms(&mut level);
                self.candidates(img, cfg, filter, l, lo);
                // Unmark the peaks and clear the voted cells for the next frame (cheaper
                // than clearing the maps).
                for p in &self.peaks {
                    mark(&mut level.peak_map, level.width, p, 0);
                }
                for v in &self.votes {
                    level.acc[v.cell as usize] = 0;
                    level.acc_len[v.cell as usize] = 0;
                }
            }
            level.img = limg;
            self.levels[l] = level;
        }
        self.dedupe(out);
    }

    /// Sizes the levels for `img` and fills the pyramid's images.
    fn resize(&mut self, img: &GrayView<'_>, nlevels: usize) {
        let (w, h) = (img.width(), img.height());
        if (self.width, self.height) != (w, h) || self.levels.len() != nlevels {
            self.width = w;
            self.height = h;
            self.levels.resize_with(nlevels, Level::default);
            for (l, lv) in self.levels.iter_mut().enumerate() {
                let (lw, lh) = (w >> l, h >> l);
                let n = lw * lh;
                lv.width = lw;
                lv.height = lh;
                if l > 0 {
                    zeroed(&mut lv.img, n);
                }
                zeroed(&mut lv.gx, n);
                zeroed(&mut lv.gy, n);
                zeroed(&mut lv.mag, n);
                zeroed(&mut lv.acc, n);
                zeroed(&mut lv.acc_len, n);
                zeroed(&mut lv.peak_map, n);
            }
        }
        for l in 1..nlevels {
            let (done, rest) = self.levels.split_at_mut(l);
            let dst = &mut rest[0];
            let (dw, dh) = (dst.width, dst.height);
            for y in 0..dh {
                let (r0, r1): (&[u8], &[u8]) = if l == 1 {
                    (img.row(2 * y), img.row(2 * y + 1))
                } else {
                    let src = &done[l - 1];
                    let sw = src.width;
                    (
                        &src.img[2 * y * sw..(2 * y + 1) * sw],
                        &src.img[(2 * y + 1) * sw..(2 * y + 2) * sw],
                    )
                };
                let row = &mut dst.img[y * dw..(y + 1) * dw];
                for (x, d) in row.iter_mut().enumerate() {
                    let s = u32::from(r0[2 * x])
                        + u32::from(r0[2 * x + 1])
                        + u32::from(r1[2 * x])
                        + u32::from(r1[2 * x + 1]);
                    *d = ((s + 2) >> 2) as u8;
                }
            }
        }
    }

    /// Edge points: magnitude at least `threshold`, a maximum across the edge, and printed
    /// ink's contrast across it, and a ray that leaves the dark side within the longest chord
    /// of half-chords up to `hi`.
    fn edge_points(&mut self, img: &GrayView<'_>, lv: &Level, threshold: i32, margin: u8, hi: i32) {
        self.edges.clear();
        let max_chord = 2 * hi + 3;
        let w = lv.width;
        // `threshold` is at most 3 * 255.
        let t = threshold.clamp(0, i32::from(u16::MAX)) as u16;
        for y in 2..lv.height.saturating_sub(2) {
            let o = y * w;
            let row = img.row(y);
            // Rows y - 1, y, y + 1 of the magnitudes (for the maximum across the edge) and
            // y - 2, y, y + 2 of the image (for the contrast), by the step's dy + 1.
            let mags = [
                &lv.mag[o - w..o],
                &lv.mag[o..o + w],
                &lv.mag[o + w..o + 2 * w],
            ];
            let rows = [img.row(y - 2), row, img.row(y + 2)];
            let (gxr, gyr) = (&lv.gx[o..o + w], &lv.gy[o..o + w]);
            // Pixels at the threshold, 64 at a time as a bit mask (a branch per pixel
            // mispredicts on texture, where a quarter of the pixels reach it).
            let mut x0 = 2;
            while x0 < w - 2 {
                let end = (x0 + 64).min(w - 2);
                let mut mask = 0u64;
                let chunk = &mags[1][x0..end];
                let mut chunks = chunk.chunks_exact(16);
                for (c, m16) in chunks.by_ref().enumerate() {
                    // 16 at a time: compilers turn this into a vector compare and a movemask.
                    let mut bits = 0u16;
                    for (k, &m) in m16.iter().enumerate() {
                        bits |= u16::from(m >= t) << k;
                    }
                    mask |= u64::from(bits) << (16 * c);
                }
                let done = chunk.len() - chunks.remainder().len();
                for (k, &m) in chunks.remainder().iter().enumerate() {
                    mask |= u64::from(m >= t) << (done + k);
                }
                // The pixels that pass the cheap tests, compacted without a branch (a
                // quarter of them pass, in no pattern a branch predictor could learn).
                let mut kept = [0u16; 64];
                let mut nkept = 0;
                while mask != 0 {
                    let k = mask.trailing_zeros() as usize;
                    let x = x0 + k;
                    mask &= mask - 1;
                    let m = mags[1][x];
                    let (gx, gy) = (i32::from(gxr[x]), i32::from(gyr[x]));
                    let (ax, ay) = (gx.abs(), gy.abs());
                    // Neighbours across the edge (tan(22.5 deg) ~ 106 / 256), and the step
                    // (qx, qy) towards the dark side.
                    let (sx, sy) = (-gx.signum(), -gy.signum());
                    let qx = if ax * 256 < ay * 106 { 0 } else { sx };
                    let qy = if ay * 256 < ax * 106 { 0 } else { sy };
                    let (xa, xb) = (
                        (x as isize - qx as isize) as usize,
                        (x as isize + qx as isize) as usize,
                    );
                    let (ra, rb) = ((1 - qy) as usize, (1 + qy) as usize);
                    let (ma, mb) = (mags[ra][xa], mags[rb][xb]);
                    // Relative contrast across the edge, two pixels either side: printed
                    // ink is far darker than its paper, texture mostly is not.
                    let (xd, xbr) = (
                        (x as isize + 2 * qx as isize) as usize,
                        (x as isize - 2 * qx as isize) as usize,
                    );
                    let (dark, bright) = (i32::from(rows[rb][xd]), i32::from(rows[ra][xbr]));
                    let keep = (m >= ma)
                        & (m > mb)
                        & ((bright - dark) * 100 >= EDGE_RELATIVE_CONTRAST * bright)
                        & (bright - dark >= i32::from(margin));
                    kept[nkept] = k as u16;
                    nkept += usize::from(keep);
                }
                for &k in &kept[..nkept] {
                    let x = x0 + usize::from(k);
                    let (gx, gy) = (i32::from(gxr[x]), i32::from(gyr[x]));
                    let (ux, uy) = unit(-gx, -gy);
                    // The ray must leave the dark side within the longest chord searched:
                    // the rims of larger dark regions are another level's or none.
                    let Some(exit) =
                        ray_exit(img, x, y, ux, uy, row[x].saturating_add(margin), max_chord)
                    else {
                        continue;
                    };
                    self.edges.push(Edge {
                        x: x as i32,
                        y: y as i32,
                        ux,
                        uy,
                        level: row[x],
                        bin: direction_bin(ux, uy),
                        exit,
                        ord: 0,
                        rank: 0,
                    });
                }
                x0 = end;
            }
        }
    }

    /// Counting sort of the edges by (direction bucket, grid cell of [`CELL`] pixels), each
    /// edge into its own direction bucket and both neighbours.
    fn bucket(&mut self, lv: &Level) {
        let (gw, gh) = grid_size(lv);
        let ncells = gw * gh;
        let n = BINS * ncells + 1;
        self.starts.clear();
        self.starts.resize(n, 0);
        // The tie order: 8 x 8 blocks in raster order, raster order in each.
        let bw = lv.width.div_ceil(8) as u32;
        for e in &mut self.edges {
            let (x, y) = (e.x as u32, e.y as u32);
            e.ord = (((y / 8) * bw + x / 8) << 6) | ((y % 8) << 3) | (x % 8);
            for k in near_buckets(e, gw, ncells) {
                self.starts[k + 1] += 1;
            }
        }
        let mut total = 0;
        for s in &mut self.starts {
            total += *s;
            *s = total;
        }
        self.sorted.clear();
        self.sorted.resize(3 * self.edges.len(), Edge::default());
        // `starts[k]` walks through bucket k, then holds its end: the start of k + 1.
        for e in &self.edges {
            // A search for partners in direction bucket `o` reads buckets `o - 1`, `o`,
            // `o + 1` in that order: the edge's copy in bucket `bin + d` is read in place
            // `1 - d`.
            for (k, rank) in near_buckets(e, gw, ncells).into_iter().zip([2, 1, 0]) {
                let s = &mut self.starts[k];
                self.sorted[*s as usize] = Edge { rank, ..*e };
                *s += 1;
            }
        }
        // Shift back: bucket k is now starts[k - 1]..starts[k].
        self.starts.copy_within(0..n - 1, 1);
        self.starts[0] = 0;
    }

    /// Every edge votes for the midpoint between it and its partner: the edge on the far
    /// side of the dark disc, `2 lo..=2 hi` away within the cone around its ray against the
    /// gradient, whose gradient is most nearly opposite.
    fn vote(&mut self, img: &GrayView<'_>, lv: &mut Level, lo: i32, hi: i32) {
        self.votes.clear();
        // The accumulator is all zeros here: cleared by the previous frame's `find` (or new).
        let (gw, gh) = grid_size(lv);
        let (dmin, dmax) = (2 * lo, 2 * hi);
        let (cos_cone2, cos_opp) = (self.cos_cone * self.cos_cone, self.cos_opposite);
        let w = lv.width;
        let bw = lv.width.div_ceil(8) as i32;
        for p in &self.edges {
            // An ellipse's point opposite P is `exit` to 1.85 `exit` away (axis ratio 1/2),
            // the ray's exit `exit` along P's normal chord.
            let t = i32::from(p.exit);
            let lo_d = dmin.max(t - 3);
            let hi_d = dmax.min((19 * t) / 10 + 2);
            if lo_d > hi_d {
                continue;
            }
            let (dmin2, dmax2) = (lo_d * lo_d, hi_d * hi_d);
            // The cells the cone's sector of distances `lo_d..=hi_d` can reach.
            let ([x0, y0], [x1, y1]) = sector_box(p, lo_d, hi_d, self.cone);
            let (x0, x1) = ((x0.max(0) / CELL), (x1 / CELL).min(gw as i32 - 1));
            let (y0, y1) = ((y0.max(0) / CELL), (y1 / CELL).min(gh as i32 - 1));
            if x0 > x1 || y0 > y1 {
                continue;
            }
            let opposite = (usize::from(p.bin) + BINS / 2) % BINS;
            // The most opposite partner: the least key of (dot product of the gradients,
            // Q28; direction bucket from `opposite - 1` to `opposite + 1`; `ord`), i.e. the
            // first of the most opposite in the order of a scan of those three buckets one
            // after the other. The tests are combined without branches (they pass about
            // half of the time, which branches would mispredict).
            let mut best = i64::MAX;
            let opp_max = (-cos_opp << Q) as i32;
            let (pux, puy) = (p.ux, p.uy);
            for gy in y0..=y1 {
                let row = (opposite * gh + gy as usize) * gw;
                let (s, e) = (
                    self.starts[row + x0 as usize] as usize,
                    self.starts[row + x1 as usize + 1] as usize,
                );
                for q in &self.sorted[s..e] {
                    // In i32: the box's cells are within a few dozen pixels of P.
                    let (dx, dy) = (q.x - p.x, q.y - p.y);
                    let d2 = dx * dx + dy * dy;
                    // Along the ray, within the cone (both sides Q14).
                    let along = dx * pux + dy * puy;
                    // Opposite gradients: u_p . u_q <= -cos(OPPOSITE_DEG), Q28.
                    let dot = pux * q.ux + puy * q.uy;
                    let ok = (d2 >= dmin2)
                        & (d2 <= dmax2)
                        & (along > 0)
                        & (i64::from(along) * i64::from(along) >= cos_cone2 * i64::from(d2))
                        & (dot <= opp_max);
                    // |dot| < 2^29 (unit vectors), so the key's fields do not overlap.
                    let key = (i64::from(dot) << 34) | (i64::from(q.rank) << 32) | i64::from(q.ord);
                    best = best.min(if ok { key } else { i64::MAX });
                }
            }
            if best == i64::MAX {
                continue;
            }
            // The partner, from its key.
            let ord = (best & 0xffff_ffff) as u32;
            let (block, within) = ((ord >> 6) as i32, (ord & 63) as i32);
            let q = Edge {
                x: block % bw * 8 + (within & 7),
                y: block / bw * 8 + (within >> 3),
                level: img.row((block / bw * 8 + (within >> 3)) as usize)
                    [(block % bw * 8 + (within & 7)) as usize],
                ..Edge::default()
            };
            let (x2, y2) = ((p.x + q.x) as u32, (p.y + q.y) as u32);
            let (mx, my) = ((x2 / 2) as usize, (y2 / 2) as usize);
            // The midpoint must be darker than both rims.
            if img.row(my)[mx] > p.level.min(q.level) {
                continue;
            }
            let (dx, dy) = (q.x - p.x, q.y - p.y);
            let chord = round_sqrt((dx * dx + dy * dy) as u32) as u16;
            let i = my * w + mx;
            lv.acc[i] += 1;
            lv.acc_len[i] += u32::from(chord);
            self.votes.push(Vote {
                cell: i as u32,
                x2,
                y2,
                chord,
            });
        }
    }

    /// Local maxima of the accumulator with enough votes around them; the strongest
    /// [`MAX_PEAKS`].
    fn find_peaks(&mut self, lv: &mut Level) {
        self.peaks.clear();
        let (w, h) = (lv.width, lv.height);
        let (acc, acc_len) = (&lv.acc, &mut lv.acc_len);
        // Only the voted cells can be peaks: each is looked at once, at its first vote
        // (`SEEN` marks it in its chord sum, which never reaches that bit).
        for vote in &self.votes {
            let i = vote.cell as usize;
            let (x, y) = (i % w, i / w);
            if acc_len[i] & SEEN != 0 || x < 1 || y < 1 || x + 1 >= w || y + 1 >= h {
                continue;
            }
            acc_len[i] |= SEEN;
            let v = acc[i];
            // Ties go to the first in raster order.
            let before = [i - w - 1, i - w, i - w + 1, i - 1];
            let after = [i + 1, i + w - 1, i + w, i + w + 1];
            if before.iter().any(|&j| acc[j] >= v) || after.iter().any(|&j| acc[j] > v) {
                continue;
            }
            let (mut sum, mut sum_len) = (v, u64::from(acc_len[i] & !SEEN));
            for &j in before.iter().chain(after.iter()) {
                sum += acc[j];
                sum_len += u64::from(acc_len[j] & !SEEN);
            }
            if sum < MIN_CENTER_VOTES {
                continue;
            }
            let r = 0.5 * sum_len as f32 / sum as f32;
            let score = sum as f32 / (2.0 * std::f32::consts::PI * r + 4.0);
            if score >= MIN_PEAK_SCORE {
                self.peaks.push(Peak {
                    cx: x as u32,
                    cy: y as u32,
                    score,
                });
            }
        }
        // Raster order, as a scan of the accumulator would give them (the choices below
        // break ties by position).
        self.peaks.sort_unstable_by_key(|p| (p.cy, p.cx));
        if self.peaks.len() > MAX_PEAKS {
            self.peaks
                .select_nth_unstable_by(MAX_PEAKS - 1, |a, b| b.score.total_cmp(&a.score));
            self.peaks.truncate(MAX_PEAKS);
        }
    }

    /// The votes in each peak's 3x3 cells, counted by chord length, and their mean midpoint.
    fn radius_histograms(&mut self, lv: &mut Level) {
        // Weakest first, so that the strongest peak owns the cells peaks share.
        self.peaks
            .sort_unstable_by(|a, b| a.score.total_cmp(&b.score));
        for (k, p) in self.peaks.iter().enumerate() {
            mark(&mut lv.peak_map, lv.width, p, k as u16 + 1);
        }
        self.hist.clear();
        self.hist.resize(self.peaks.len() * NBINS, 0);
        self.sums.clear();
        self.sums.resize(self.peaks.len(), PeakSums::default());
        for v in &self.votes {
            let id = lv.peak_map[v.cell as usize];
            if id == 0 {
                continue;
            }
            let k = usize::from(id) - 1;
            let c = &mut self.hist[k * NBINS + usize::from(v.chord).min(NBINS - 1)];
            *c = c.saturating_add(1);
            let s = &mut self.sums[k];
            s.n += 1;
            s.x2 += u64::from(v.x2);
            s.y2 += u64::from(v.y2);
        }
    }

    /// Each peak's best radius band, then the grey-level tests and the refinement on the
    /// frame.
    fn candidates(
        &mut self,
        img: &GrayView<'_>,
        cfg: &DetectorConfig,
        filter: &CandidateFilter,
        level: usize,
        lo: i32,
    ) {
        let dmin = cfg.min_diameter_px;
        let dmax = filter.max_diameter(img.width(), img.height());
        let s = f64::from(1u32 << level);
        let lo = 2 * lo as usize;
        for k in 0..self.peaks.len() {
            let sums = self.sums[k];
            if sums.n == 0 {
                continue;
            }
            let hist = &self.hist[k * NBINS..(k + 1) * NBINS];
            let Some((score, chord)) = best_band(hist, lo) else {
                continue;
            };
            // Edge points sit on the rim's pixels, half a pixel inside it on average.
            let r = 0.5 * (chord + 1.0) * s;
            if !(dmin..=dmax).contains(&(2.0 * r)) {
                continue;
            }
            // Mean midpoint, level pixels, to frame pixels (a level pixel's centre is the
            // centre of its 2^l x 2^l frame pixels).
            let n = f64::from(sums.n);
            let to_frame = |v2: u64| s * (0.5 * v2 as f64 / n) + 0.5 * (s - 1.0);
            let c = [to_frame(sums.x2), to_frame(sums.y2)];
            let Some(cand) = measure(img, cfg, filter, c, r) else {
                continue;
            };
            let d = cand.diameter();
            if !(dmin..=dmax).contains(&d) || !(0.5..=1.6).contains(&(d / (2.0 * r))) {
                continue;
            }
            self.found.push((score, cand));
        }
    }

    /// Best-supported first, dropping candidates on the same circle as a better one.
    fn dedupe(&mut self, out: &mut Vec<Candidate>) {
        self.found.sort_unstable_by(|a, b| b.0.total_cmp(&a.0));
        let start = out.len();
        for &(_, c) in &self.found {
            let d = c.diameter();
            let dup = out[start..].iter().any(|o| {
                let (dx, dy) = (o.center[0] - c.center[0], o.center[1] - c.center[1]);
                let od = o.diameter();
                (dx * dx + dy * dy).sqrt() < 0.3 * d.max(od) && (0.7..=1.4).contains(&(d / od))
            });
            if !dup {
                out.push(c);
            }
        }
    }
}

/// Clears `v` to `n` zeros (keeping its allocation when it is large enough).
fn zeroed<T: Copy + Default>(v: &mut Vec<T>, n: usize) {
    v.clear();
    v.resize(n, T::default());
}

/// Sobel gradients of a level and their L1 magnitude; the border rows and columns stay 0.
fn gradients(img: &GrayView<'_>, lv: &mut Level) {
    let w = lv.width;
    for y in 1..lv.height - 1 {
        let (r0, r1, r2) = (img.row(y - 1), img.row(y), img.row(y + 1));
        let o = y * w;
        let gx = &mut lv.gx[o..o + w];
        let gy = &mut lv.gy[o..o + w];
        let mag = &mut lv.mag[o..o + w];
        let rows = r0.windows(3).zip(r1.windows(3)).zip(r2.windows(3));
        let out = gx[1..w - 1]
            .iter_mut()
            .zip(gy[1..w - 1].iter_mut())
            .zip(mag[1..w - 1].iter_mut());
        for (((a, b), c), ((gx, gy), mag)) in rows.zip(out) {
            let p = |r: &[u8], i: usize| i32::from(r[i]);
            let sx = (p(a, 2) + 2 * p(b, 2) + p(c, 2)) - (p(a, 0) + 2 * p(b, 0) + p(c, 0));
            let sy = (p(c, 0) + 2 * p(c, 1) + p(c, 2)) - (p(a, 0) + 2 * p(a, 1) + p(a, 2));
            // |sx|, |sy| <= 1020: they fit i16, their sum u16.
            *gx = sx as i16;
            *gy = sy as i16;
            *mag = (sx.unsigned_abs() + sy.unsigned_abs()) as u16;
        }
    }
}

/// The unit vector of `(x, y)` (not both 0), Q14.
///
/// IEEE square root, division and product (exact on every target), rounded half away from
/// zero by hand: `f64::round` is a library call where the CPU has no rounding instruction
/// (armv7, older x86_64).
fn unit(x: i32, y: i32) -> (i32, i32) {
    let s = f64::from(1u32 << Q) / f64::from(x * x + y * y).sqrt();
    let round = |v: f64| (v + 0.5f64.copysign(v)) as i32;
    (round(f64::from(x) * s), round(f64::from(y) * s))
}

/// `sqrt(n)` rounded to the nearest integer, in integers: `c = isqrt(n)`, plus one when
/// `n > c^2 + c` (`(c + 1/2)^2 = c^2 + c + 1/4` is never an integer, so there are no ties).
fn round_sqrt(n: u32) -> u32 {
    let c = n.isqrt();
    c + u32::from(n > c * c + c)
}

/// Steps from pixel `(x, y)` along the unit vector `(ux, uy)` (Q14) until the first pixel
/// brighter than `stop`, if within `max` steps and the image.
fn ray_exit(
    img: &GrayView<'_>,
    x: usize,
    y: usize,
    ux: i32,
    uy: i32,
    stop: u8,
    max: i32,
) -> Option<u8> {
    let half = 1i32 << (Q - 1);
    let (mut px, mut py) = (((x as i32) << Q) + half, ((y as i32) << Q) + half);
    let (w, h) = (img.width() as u32, img.height() as u32);
    // The pixels along a segment stay inside the image when both ends do: then no step
    // needs the bounds test.
    let (ex, ey) = (((px + max * ux) >> Q) as u32, ((py + max * uy) >> Q) as u32);
    if ex < w && ey < h {
        for t in 1..=max {
            px += ux;
            py += uy;
            if img.row((py >> Q) as usize)[(px >> Q) as usize] > stop {
                return Some(t as u8);
            }
        }
        return None;
    }
    for t in 1..=max {
        px += ux;
        py += uy;
        let (xi, yi) = ((px >> Q) as u32, (py >> Q) as u32);
        if xi >= w || yi >= h {
            return None;
        }
        if img.row(yi as usize)[xi as usize] > stop {
            return Some(t as u8);
        }
    }
    None
}

/// The direction bucket of a unit vector (Q14), `0..BINS`: bucket `k` holds the angles
/// `-180 + 22.5 k` to `-180 + 22.5 (k + 1)` degrees.
fn direction_bin(ux: i32, uy: i32) -> u8 {
    // tan(22.5 deg) ~ 106 / 256: which half of its octant the vector is in.
    let (ax, ay) = (ux.abs(), uy.abs());
    // Angle in 0..90 degrees of (ax, ay), in 22.5-degree steps.
    let q = if ay * 256 < ax * 106 {
        0
    } else if ay < ax {
        1
    } else if ax * 256 >= ay * 106 {
        2
    } else {
        3
    };
    // Unfold the quadrant: angles from 0 counterclockwise (y down is still "positive").
    let step = match (ux >= 0, uy >= 0) {
        (true, true) => q,
        (false, true) => 7 - q,
        (false, false) => 8 + q,
        (true, false) => 15 - q,
    };
    // Bucket 8 starts at angle 0.
    ((step + 8) % BINS as i32) as u8
}

/// Grid cells (of [`CELL`] pixels) across and down a level.
fn grid_size(lv: &Level) -> (usize, usize) {
    let c = CELL as usize;
    (lv.width.div_ceil(c), lv.height.div_ceil(c))
}

/// The three buckets of an edge: its grid cell (of a grid `gw` cells wide, `ncells` in all)
/// in its direction bucket and in the two neighbouring ones.
fn near_buckets(e: &Edge, gw: usize, ncells: usize) -> [usize; 3] {
    let cell = (e.y / CELL) as usize * gw + (e.x / CELL) as usize;
    let b = usize::from(e.bin);
    [BINS - 1, 0, 1].map(|d| ((b + d) % BINS) * ncells + cell)
}

/// The bounding box, pixels, of the points `lo..=hi` from edge `p` in the cone around its
/// ray whose edge directions (Q14, rotated by plus and minus the half-angle) are `cone`.
fn sector_box(p: &Edge, lo: i32, hi: i32, cone: [[i32; 2]; 2]) -> ([i32; 2], [i32; 2]) {
    let cos_cone = cone[0][0];
    let rot = |r: [i32; 2]| {
        [
            (p.ux * r[0] - p.uy * r[1]) >> Q,
            (p.ux * r[1] + p.uy * r[0]) >> Q,
        ]
    };
    let (a, b) = (rot(cone[0]), rot(cone[1]));
    let one = 1 << Q;
    let mut lo_b = [0i32; 2];
    let mut hi_b = [0i32; 2];
    for axis in 0..2 {
        let u = [p.ux, p.uy][axis];
        let (ea, eb) = (a[axis], b[axis]);
        // Extremes of the direction component over the cone: at its edges, or +-1 where
        // the cone contains the axis direction.
        let mut mn = ea.min(eb);
        let mut mx = ea.max(eb);
        if u >= cos_cone {
            mx = one;
        }
        if u <= -cos_cone {
            mn = -one;
        }
        let c = [p.x, p.y][axis];
        let r_mn = if mn < 0 { hi } else { lo };
        let r_mx = if mx > 0 { hi } else { lo };
        lo_b[axis] = c + ((r_mn * mn) >> Q) - 1;
        hi_b[axis] = c + ((r_mx * mx + one - 1) >> Q) + 1;
    }
    (lo_b, hi_b)
}

/// Sets the 3x3 cells of peak `p` in its level's map to `id`.
fn mark(map: &mut [u16], w: usize, p: &Peak, id: u16) {
    for y in p.cy - 1..=p.cy + 1 {
        let row = y as usize * w;
        map[row + p.cx as usize - 1..=row + p.cx as usize + 1].fill(id);
    }
}

/// The band of chord bins `lo..=hi` of `hist` (from `min_chord`, at least 3 bins: one
/// either side of a circle's chord; `hi <= 2 lo + 2`: axis ratio about one half or more)
/// with the most support against the circumference `pi (lo + hi) / 2` of the ellipse it
/// spans; returns its score and its mean chord length.
fn best_band(hist: &[u16], min_chord: usize) -> Option<(f64, f64)> {
    let mut best: Option<(f64, f64)> = None;
    for lo in min_chord.saturating_sub(1).max(1)..hist.len() {
        let (mut support, mut moment) = (0u32, 0u32);
        for (hi, &c) in hist.iter().enumerate().skip(lo).take(lo + 3) {
            support += u32::from(c);
            moment += u32::from(c) * hi as u32;
            if hi < lo + 2 {
                continue;
            }
            let circ = 0.25 * PI * (lo + hi) as f64 * 2.0;
            let s = f64::from(support);
            if s < MIN_SUPPORT * circ || support < 5 {
                continue;
            }
            let score = s / (circ + 4.0);
            if best.is_none_or(|b| score > b.0) {
                best = Some((score, f64::from(moment) / s));
            }
        }
    }
    best
}

/// Grey-level tests and two refinements of a circle of radius `r` around `c`; then the
/// refined ellipse must be round enough and fill its own area.
fn measure(
    img: &GrayView<'_>,
    cfg: &DetectorConfig,
    filter: &CandidateFilter,
    c: [f64; 2],
    r: f64,
) -> Option<Candidate> {
    let levels = filter.levels(img, c, (r, r, 0.0), None)?;
    let first = refine(img, c, (r, r, 0.0), levels, WINDOW_SCALE)?;
    let (a, b) = (0.5 * first.major, 0.5 * first.minor);
    if !(a.is_finite() && b.is_finite() && a <= 2.0 * r) {
        return None;
    }
    let levels = filter.levels(img, first.center, (a, b, first.angle), None)?;
    let k = refine(img, first.center, (a, b, first.angle), levels, WINDOW_SCALE)?;
    let slack = 2.0 / k.major.max(2.0);
    if k.minor / k.major < cfg.min_axis_ratio - slack {
        return None;
    }
    let fill = k.area / (PI / 4.0 * k.major * k.minor);
    if !(0.7 - slack..=1.3 + slack).contains(&fill) {
        return None;
    }
    Some(k)
}

#[cfg(test)]
mod tests {
    use super::*;
    use crate::testutil::Sheet;
    use follower_scene::{Effects, GrayImage};

    fn find(c: &GrayImage) -> Vec<Candidate> {
        let cfg = DetectorConfig {
            backend: crate::Backend::Hough,
            ..DetectorConfig::default()
        };
        let mut out = Vec::new();
        HoughFinder::default().find(&c.view(), &cfg, &CandidateFilter::new(&cfg), &mut out);
        out
    }

    #[test]
    fn discs_are_found_at_their_sub_pixel_centres() {
        let discs = [
            (50.3, 40.7, 24.0),
            (140.6, 52.2, 9.0),
            (100.25, 105.5, 40.0),
        ];
        let drawn: Vec<_> = discs.iter().map(|&(x, y, d)| ([x, y], d)).collect();
        let c = Sheet::new(200, 150, 90)
            .paper([10.0, 10.0, 190.0, 140.0], 220, &drawn, 25)
            .image();
        let found = find(&c);
        for &(x, y, d) in &discs {
            let k = found
                .iter()
                .find(|k| (k.center[0] - x).hypot(k.center[1] - y) < 0.5)
                .unwrap_or_else(|| panic!("disc at ({x}, {y}) d {d} not found in {found:?}"));
            assert!(
                (k.diameter() / d - 1.0).abs() < 0.05,
                "{d}: {}",
                k.diameter()
            );
        }
        assert_eq!(found.len(), discs.len(), "{found:?}");
    }

    #[test]
    fn the_integer_rounded_root_is_the_rounded_root() {
        for n in 0..200_000u32 {
            let want = f64::from(n).sqrt().round() as u32;
            assert_eq!(round_sqrt(n), want, "{n}");
        }
    }

    #[test]
    fn unit_vectors_round_as_f64_round_does() {
        for x in (-1020..=1020).step_by(3) {
            for y in (-1020..=1020).step_by(5) {
                if x == 0 && y == 0 {
                    continue;
                }
                let s = f64::from(1u32 << Q) / f64::from(x * x + y * y).sqrt();
                let want = (
                    (f64::from(x) * s).round() as i32,
                    (f64::from(y) * s).round() as i32,
                );
                assert_eq!(unit(x, y), want, "({x}, {y})");
            }
        }
    }

    /// The walk with a bounds test at every step.
    fn ray_exit_checked(
        img: &GrayView<'_>,
        (x, y): (usize, usize),
        (ux, uy): (i32, i32),
        stop: u8,
        max: i32,
    ) -> Option<u8> {
        let half = 1i32 << (Q - 1);
        let (mut px, mut py) = (((x as i32) << Q) + half, ((y as i32) << Q) + half);
        for t in 1..=max {
            px += ux;
            py += uy;
            let (xi, yi) = (px >> Q, py >> Q);
            if xi < 0 || yi < 0 || xi >= img.width() as i32 || yi >= img.height() as i32 {
                return None;
            }
            if img.get(xi as usize, yi as usize) > stop {
                return Some(t as u8);
            }
        }
        None
    }

    #[test]
    fn ray_walks_agree_with_the_bounds_tested_walk_inside_and_at_the_border() {
        // A dark disc on a frame textured by noise, and rays from everywhere in every
        // direction.
        let c = Sheet::new(48, 40, 200)
            .paper([-1.0, -1.0, 49.0, 41.0], 170, &[([20.0, 18.0], 20.0)], 20)
            .effects(Effects::none().noise(25.0))
            .image();
        let img = c.view();
        let mut exits = 0;
        for y in 0..img.height() {
            for x in 0..img.width() {
                for k in 0..24 {
                    let a = f64::from(k) * PI / 12.0 + 0.1;
                    let u = unit((1e4 * a.cos()) as i32, (1e4 * a.sin()) as i32);
                    let stop = img.get(x, y).saturating_add(10);
                    let want = ray_exit_checked(&img, (x, y), u, stop, 21);
                    assert_eq!(
                        ray_exit(&img, x, y, u.0, u.1, stop, 21),
                        want,
                        "{x} {y} {k}"
                    );
                    exits += usize::from(want.is_some());
                }
            }
        }
        assert!(exits > 1000, "{exits}");
    }

    #[test]
    fn a_reused_finder_answers_as_a_new_one() {
        // The accumulator is cleared by the votes of each frame and the peak map by its
        // peaks: nothing of one frame may leak into the next.
        let whole = [-1.0, -1.0, 161.0, 121.0];
        let a = Sheet::new(160, 120, 210)
            .paper(
                whole,
                210,
                &[
                    ([40.3, 50.2], 14.0),
                    ([110.6, 60.1], 30.0),
                    ([80.0, 95.0], 6.0),
                ],
                30,
            )
            .image();
        let b = Sheet::new(160, 120, 210)
            .paper(whole, 210, &[([70.0, 55.0], 16.0)], 30)
            .image();
        let cfg = DetectorConfig {
            backend: crate::Backend::Hough,
            ..DetectorConfig::default()
        };
        let filter = CandidateFilter::new(&cfg);
        let run = |f: &mut HoughFinder, c: &GrayImage| {
            let mut out = Vec::new();
            f.find(&c.view(), &cfg, &filter, &mut out);
            out
        };
        let fresh_a = run(&mut HoughFinder::default(), &a);
        let fresh_b = run(&mut HoughFinder::default(), &b);
        assert_eq!(fresh_a.len(), 3, "{fresh_a:?}");
        assert_eq!(fresh_b.len(), 1, "{fresh_b:?}");
        let mut f = HoughFinder::default();
        for _ in 0..2 {
            for (c, want) in [(&a, &fresh_a), (&b, &fresh_b)] {
                let got = run(&mut f, c);
                assert_eq!(format!("{got:?}"), format!("{want:?}"));
            }
        }
    }

    #[test]
    fn direction_buckets_follow_the_angle() {
        for k in 0..720 {
            // Half a degree apart, off the buckets' edges.
            let a = -PI + (f64::from(k) + 0.25) * PI / 360.0;
            let (ux, uy) = unit((1e4 * a.cos()) as i32, (1e4 * a.sin()) as i32);
            let want = ((a + PI) / (2.0 * PI) * BINS as f64).floor() as u8;
            assert_eq!(direction_bin(ux, uy), want, "{}", a.to_degrees());
        }
    }

    #[test]
    fn a_blank_or_tiny_frame_gives_nothing_and_a_bright_disc_is_ignored() {
        assert!(find(&Sheet::new(100, 80, 200).image()).is_empty());
        assert!(find(&Sheet::new(7, 7, 0).image()).is_empty());
        // A white disc on grey: its gradient points inwards, it gets no dark-centre votes.
        let c = Sheet::new(100, 80, 60)
            .paper([-1.0, -1.0, 101.0, 81.0], 60, &[([50.0, 40.0], 30.0)], 230)
            .image();
        assert!(find(&c).is_empty());
    }
}
