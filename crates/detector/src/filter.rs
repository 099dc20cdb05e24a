//! Candidate filters: which connected components may be one of the marker's black circles,
//! and where exactly each one is.
//!
//! Cheap tests first, on the component's moment sums alone: size bounds, not cut by the image
//! edge, the shape test (the thesis' bounding-box ratio, or by default the moment ellipse's
//! fill ratio, axis ratio and predicted bounding box). Then two tests on the grey levels: the
//! black-circle test (the mean of five samples inside is dark) and the white-surround test (a
//! ring of samples just outside is bright). Survivors are refined on the grey levels around
//! them (on demand, see [`refine`]): the centre becomes the darkness-weighted centroid (sub-pixel, and unbiased by blur),
//! and the ellipse is re-measured at the midpoint between the circle's own ink and paper
//! levels (a per-candidate threshold, as WhyCon does), independent of the frame's threshold.

use crate::geometry::{eig_sym2, is_positive, Sym2};
use crate::label::Blob;
use crate::{DetectorConfig, GrayView, ShapeMode};
use std::f64::consts::PI;

/// A blob that passed every filter: a probable black circle. As selected, it carries the
/// blob's own moments; [`refine`] re-measures it on the grey levels.
#[derive(Clone, Copy, Debug, PartialEq)]
pub struct Candidate {
    /// Centre (the blob's centroid; after [`refine`], the darkness-weighted centroid).
    pub center: [f64; 2],
    /// Covariance (xx, yy, xy) of the circle's elliptical image; a disc of diameter `D` has
    /// `D^2 / 16` on the diagonal.
    pub cov: Sym2,
    /// Area of the circle's image in pixels (after [`refine`], at the midpoint threshold).
    pub area: f64,
    /// Full major axis, pixels.
    pub major: f64,
    /// Full minor axis, pixels.
    pub minor: f64,
    /// Major axis angle, radians.
    pub angle: f64,
    /// Ink level (mean of the inner samples).
    pub ink: f64,
    /// Paper level (median of the surround ring).
    pub paper: f64,
    /// Darkness mass: the sum over the window of `paper - pixel` (grey levels x pixels).
    /// Blur spreads the darkness but keeps its sum, so `darkness / (paper - ink)` is the
    /// circle's area however blurred, given the true ink level.
    pub darkness: f64,
    /// Whether [`refine`] measured it.
    pub refined: bool,
}

impl Candidate {
    /// Equivalent diameter `sqrt(major * minor)`.
    pub fn diameter(&self) -> f64 {
        (self.major * self.minor).sqrt()
    }
}

/// Least (paper - ink) / paper of a candidate. Printed ink reflects under a third of the
/// light the paper does, and blur or glare rarely bring that under a quarter; texture specks
/// mostly differ from their surround by far less.
pub const MIN_RELATIVE_CONTRAST: f64 = 0.25;

/// Candidates with a semi-major axis up to this many pixels are refined when selected;
/// larger ones only when a hypothesis uses them.
pub const EAGER_REFINE_SEMI_AXIS: f64 = 8.0;

/// Radius of the refinement window, in units of the circle's radius. TL, the largest
/// circle, is only a third of its radius from the square's edge: a window reaching past it
/// would take in whatever lies behind an unbordered print and pull the centre towards it.
pub const WINDOW_SCALE: f64 = 1.25;

/// Radius of the white-surround ring, in units of the circle's radius (same reason).
pub const RING_SCALE: f64 = 1.35;

/// Number of samples on the surround ring.
const RING: usize = 16;

/// Most blobs that go on to the grey-level tests in one frame (they pass the size and shape
/// tests first): the filters' time budget. Past it (a dot lattice: thousands of round blobs)
/// only the largest are tested, in their frame order. eval-dev's frames need at most 729
/// (docs/detector.md, "Worst case").
pub const MAX_GREY_TESTS: usize = 1024;

/// Most candidates one frame hands on (recognition's work grows with the square of their
/// number): past it only the largest blobs that passed the grey-level tests are kept, and
/// only they are refined. eval-dev's frames have at most 176 (docs/detector.md, "Worst
/// case"), so none of them reaches it.
pub const MAX_CANDIDATES: usize = 256;

/// The candidate filter; holds precomputed bounds.
#[derive(Clone, Debug)]
pub struct CandidateFilter {
    cfg: DetectorConfig,
    /// Unit circle directions for the ring.
    dirs: [[f64; 2]; RING],
    /// The blobs of the frame that passed the size and shape tests, with their ellipse.
    shaped: Vec<(u32, Ellipse)>,
    /// How many blobs passed them in the last frame (before [`MAX_GREY_TESTS`]).
    shaped_count: usize,
    /// Scratch, in a crowded frame: the order the shaped blobs are tested in, as (sort key,
    /// place in `shaped`).
    order: Vec<(u64, u32)>,
    /// The blobs of the frame that passed the grey-level tests too: index, ellipse, (ink,
    /// paper).
    levelled: Vec<Levelled>,
    /// How many did in the last frame (at most [`MAX_CANDIDATES`]).
    levelled_count: usize,
}

/// A blob's moment ellipse, as the shape test measured it: semi-axes `a >= b`, the major
/// axis' angle, and that angle's cosine and sine (kept for the grey-level tests, which would
/// otherwise compute them again for each of up to [`MAX_GREY_TESTS`] blobs).
#[derive(Clone, Copy, Debug)]
struct Ellipse {
    a: f64,
    b: f64,
    angle: f64,
    cos: f64,
    sin: f64,
}

/// A blob that passed the size, shape and grey-level tests: its index, its moment ellipse,
/// and its (ink, paper) levels.
type Levelled = (u32, Ellipse, (f64, f64));

impl CandidateFilter {
    /// A filter for `cfg`.
    pub fn new(cfg: &DetectorConfig) -> Self {
        // The ring's directions in bit-reversed order (0, 8, 4, 12, 2, ...): each sample
        // halves the largest arc not yet seen, meant to show a dark side of the ring within
        // a few samples for the early refusal in `levels_along` (not measured against the
        // angle order). Only the sorted samples are used, so the order changes no result.
        let mut dirs = [[0.0; 2]; RING];
        for (i, d) in dirs.iter_mut().enumerate() {
            let k = (i as u32).reverse_bits() >> (32 - RING.trailing_zeros());
            let a = 2.0 * PI * f64::from(k) / RING as f64;
            *d = [a.cos(), a.sin()];
        }
        Self {
            cfg: *cfg,
            dirs,
            shaped: Vec::new(),
            shaped_count: 0,
            order: Vec::new(),
            levelled: Vec::new(),
            levelled_count: 0,
        }
    }

    /// The largest circle diameter considered in a frame of this size.
    pub fn max_diameter(&self, width: usize, height: usize) -> f64 {
        if self.cfg.max_diameter_px > 0.0 {
            self.cfg.max_diameter_px
        } else {
            0.5 * width.min(height) as f64
        }
    }

    /// Appends to `out` the candidates among `blobs` (found in `img`). `global_threshold` is
    /// the Otsu threshold in `Otsu` mode (the black-circle test compares with it), else unused.
    #[inline(never)] // a stage of its own in callgrind's counts (scripts/instructions.sh)
    pub fn select(
        &mut self,
        img: &GrayView<'_>,
        blobs: &[Blob],
        global_threshold: Option<u8>,
        out: &mut Vec<Candidate>,
    ) {
        let (w, h) = (img.width() as u32, img.height() as u32);
        let dmin = self.cfg.min_diameter_px;
        let dmax = self.max_diameter(img.width(), img.height());
        // Opening erodes small discs a little: allow half the nominal minimum area.
        let min_area = (0.5 * PI / 4.0 * dmin * dmin).max(4.0);
        let max_area = PI / 4.0 * dmax * dmax;
        self.shaped.clear();
        for (i, b) in blobs.iter().enumerate() {
            let area = b.area as f64;
            if area < min_area || area > max_area {
                continue;
            }
            if b.x_min == 0 || b.y_min == 0 || b.x_max + 1 >= w || b.y_max + 1 >= h {
                continue; // cut by the image edge: its moments are not a circle's
            }
            let Some(shape) = self.shape_ok(b) else {
                continue;
            };
            self.shaped.push((i as u32, shape));
        }
        self.shaped_count = self.shaped.len();
        self.levelled.clear();
        // A crowd: what is handed on is the MAX_CANDIDATES largest blobs that pass the
        // grey-level tests (largest first, ties in a scattered order), among the
        // MAX_GREY_TESTS largest that passed the size and shape tests. Testing the largest
        // first and stopping once MAX_CANDIDATES have passed finds those without testing the
        // rest: the same set as testing all and keeping the largest. Blobs of equal area (a
        // lattice's dots) are taken in a scattered order (a multiplicative hash of their
        // index), not in frame order: kept in frame order, the cap would keep one band of the
        // frame whole and drop the rest, and a phantom at the band's edge would lose the crowd
        // of candidates round it that `recognize` refuses it by (on the hard set, one lattice
        // frame did so). Below MAX_CANDIDATES (every frame of eval-dev but the crowded) all
        // are tested in frame order and no cap is reached.
        let crowd = self.shaped.len() > MAX_CANDIDATES;
        self.order.clear();
        if crowd {
            // Area descending, then the scattered order, packed in one integer key (the
            // hash is a bijection of the index, so keys are distinct and the order is the
            // one comparing the two fields gives); only the MAX_GREY_TESTS first are needed,
            // so they are selected before they are sorted. Sorting every blob with the two
            // lookups at each comparison took 0.84 M instructions a frame on the hard set's
            // slowest frames (callgrind, docs/detector.md "Worst case").
            self.order.extend(
                self.shaped
                    .iter()
                    .enumerate()
                    .map(|(pos, x)| (crowd_key(x.0, blobs[x.0 as usize].area), pos as u32)),
            );
            first_sorted(&mut self.order, MAX_GREY_TESTS);
        }
        let tested = if crowd {
            self.order.len()
        } else {
            self.shaped.len().min(MAX_GREY_TESTS)
        };
        for k in 0..tested {
            let (i, shape) = if crowd {
                self.shaped[self.order[k].1 as usize]
            } else {
                self.shaped[k]
            };
            let c = blobs[i as usize].centroid();
            let along = (shape.cos, shape.sin);
            if let Some(levels) =
                self.levels_along(img, c, (shape.a, shape.b), along, global_threshold)
            {
                self.levelled.push((i, shape, levels));
                if self.levelled.len() == MAX_CANDIDATES {
                    break;
                }
            }
        }
        if crowd {
            // Back to frame order, as below the caps.
            self.levelled.sort_unstable_by_key(|x| x.0);
        }
        self.levelled_count = self.levelled.len();
        for &(i, shape, levels) in &self.levelled {
            if let Some(c) = candidate(
                img,
                &blobs[i as usize],
                (shape.a, shape.b, shape.angle),
                levels,
            ) {
                out.push(c);
            }
        }
    }

    /// Blobs of the last frame that passed the grey-level tests (at most [`MAX_CANDIDATES`]:
    /// a crowded frame's tests stop there).
    pub fn levelled_count(&self) -> usize {
        self.levelled_count
    }

    /// Blobs of the last frame that passed the size and shape tests (before the cap of
    /// [`MAX_GREY_TESTS`]).
    pub fn shaped_count(&self) -> usize {
        self.shaped_count
    }

    /// The shape test; returns the moment ellipse if it passes.
    fn shape_ok(&self, b: &Blob) -> Option<Ellipse> {
        let cov = b.covariance();
        let (l1, l2, angle) = eig_sym2(cov);
        let (c, s) = (angle.cos(), angle.sin());
        if !is_positive(l2) {
            return None;
        }
        let (a, bb) = (2.0 * l1.sqrt(), 2.0 * l2.sqrt());
        let area = b.area as f64;
        let (bw, bh) = (f64::from(b.width()), f64::from(b.height()));
        // Pixelisation makes small blobs look less round: loosen by about a pixel.
        let slack = 1.0 / a.max(1.0);
        match self.cfg.shape {
            ShapeMode::BoundingBox => {
                let r = bw / bh;
                if !((0.9..=1.1).contains(&r) || (bw - bh).abs() <= 1.0) {
                    return None;
                }
            }
            ShapeMode::Ellipse => {
                if bb / a < self.cfg.min_axis_ratio - slack {
                    return None;
                }
                let fill = area / (PI * a * bb);
                let tol = 0.1 + 0.6 * slack;
                if !(1.0 - tol..=1.0 + tol).contains(&fill) {
                    return None;
                }
                // The ellipse's own bounding box must match the blob's.
                let hx = 2.0 * (a * a * c * c + bb * bb * s * s).sqrt();
                let hy = 2.0 * (a * a * s * s + bb * bb * c * c).sqrt();
                let tol = 0.12 + 1.5 / a.max(1.0);
                if (bw / hx - 1.0).abs() > tol || (bh / hy - 1.0).abs() > tol {
                    return None;
                }
                // Boxy shapes: any ellipse fills at most pi/4 of its bounding box, a square
                // or a bar all of it (smaller blobs are let through: the opening squares them).
                if bb >= 8.0 && area > 0.9 * bw * bh {
                    return None;
                }
            }
        }
        Some(Ellipse {
            a,
            b: bb,
            angle,
            cos: c,
            sin: s,
        })
    }

    /// The black-circle and white-surround tests of an ellipse centred on `c` with semi-axes
    /// `a >= bb` at `angle`: the mean of five samples inside (the ink level) must be dark
    /// against the median of a ring of samples just outside (the paper level), by
    /// `min_contrast` and [`MIN_RELATIVE_CONTRAST`], and three quarters of the ring must be
    /// brighter than their midpoint. Returns `(ink, paper)`.
    pub fn levels(
        &self,
        img: &GrayView<'_>,
        c: [f64; 2],
        (a, bb, angle): (f64, f64, f64),
        global_threshold: Option<u8>,
    ) -> Option<(f64, f64)> {
        self.levels_along(
            img,
            c,
            (a, bb),
            (angle.cos(), angle.sin()),
            global_threshold,
        )
    }

    /// [`Self::levels`] with the major axis given by its cosine and sine.
    fn levels_along(
        &self,
        img: &GrayView<'_>,
        c: [f64; 2],
        (a, bb): (f64, f64),
        (cs, sn): (f64, f64),
        global_threshold: Option<u8>,
    ) -> Option<(f64, f64)> {
        let (u, v) = ([cs, sn], [-sn, cs]);
        let at = |s: f64, t: f64| [c[0] + s * u[0] + t * v[0], c[1] + s * u[1] + t * v[1]];
        // Black-circle test: mean of five samples inside.
        let mut ink = 0.0;
        for (s, t) in [(0.0, 0.0), (0.4, 0.0), (-0.4, 0.0), (0.0, 0.4), (0.0, -0.4)] {
            let p = at(s * a, t * bb);
            ink += img.sample(p[0], p[1])? / 5.0;
        }
        // White-surround ring just outside the ellipse.
        // Points past the image edge are skipped; three quarters of the ring must be seen.
        let mut ring = [0.0; RING];
        let mut n = 0;
        let (ra, rb) = (RING_SCALE * a + 0.7, RING_SCALE * bb + 0.7);
        // A ring that passes has at most a quarter of its samples (n / 4 <= RING / 4) below
        // its midpoint `mid` below, and `mid` is at least `ink + 0.375 min_contrast` (the
        // contrast test) and at least `7/6 ink` (the relative contrast test: paper >= 4/3
        // ink). So once more than RING / 4 samples are below both bounds the ring cannot
        // pass: it is refused there, without the rest of its samples (the margin keeps
        // rounding from ever refusing a ring the full test would pass).
        let floor = (ink + 0.375 * f64::from(self.cfg.min_contrast)).max(ink * (7.0 / 6.0))
            * (1.0 - 1e-9)
            - 1e-9;
        let mut below = 0;
        for d in &self.dirs {
            let p = at(ra * d[0], rb * d[1]);
            if let Some(v) = img.sample(p[0], p[1]) {
                ring[n] = v;
                n += 1;
                if v < floor {
                    below += 1;
                    if below > RING / 4 {
                        return None;
                    }
                }
            }
        }
        if n < RING * 3 / 4 {
            return None;
        }
        let ring = &mut ring[..n];
        insertion_sort(ring);
        let paper = 0.5 * (ring[(n - 1) / 2] + ring[n / 2]);
        let contrast = paper - ink;
        if contrast < 0.75 * f64::from(self.cfg.min_contrast)
            || contrast < MIN_RELATIVE_CONTRAST * paper
        {
            return None;
        }
        if let Some(t) = global_threshold {
            if ink > f64::from(t) {
                return None;
            }
        }
        let mid = ink + 0.5 * contrast;
        // At least 3/4 of the ring must be brighter than the midpoint.
        if ring[n / 4] < mid {
            return None;
        }
        Some((ink, paper))
    }
}

/// Sorts a ring's samples (at most [`RING`], never NaN) ascending in the order of
/// `f64::total_cmp`. `sort_unstable_by` took about 940 instructions a ring (callgrind on
/// eval-dev's frames); this sort's own count was not taken apart from the early refusal's
/// (the two together: filters 941 -> 755 thousand instructions a frame).
fn insertion_sort(v: &mut [f64]) {
    for i in 1..v.len() {
        let x = v[i];
        let mut j = i;
        while j > 0 && v[j - 1].total_cmp(&x).is_gt() {
            v[j] = v[j - 1];
            j -= 1;
        }
        v[j] = x;
    }
}

/// The candidate of a blob that passed the black-circle and white-surround tests with
/// `(ink, paper)`: it keeps the blob's moments (the recogniser refines only the circles of the
/// hypotheses it verifies), except a small one, refined now.
fn candidate(
    img: &GrayView<'_>,
    b: &Blob,
    (a, bb, angle): (f64, f64, f64),
    (ink, paper): (f64, f64),
) -> Option<Candidate> {
    let c = b.centroid();
    if a <= EAGER_REFINE_SEMI_AXIS {
        // Small blobs lose most to the opening and the tile threshold, and cost little to
        // re-measure: refine them now, so the pair tests see their true shape.
        return refine(img, c, (a, bb, angle), (ink, paper), WINDOW_SCALE);
    }
    Some(Candidate {
        center: c,
        cov: b.covariance(),
        area: b.area as f64,
        major: 2.0 * a,
        minor: 2.0 * bb,
        angle,
        ink,
        paper,
        darkness: b.area as f64 * (paper - ink),
        refined: false,
    })
}

/// The order a crowd's blobs are tested in, as one integer: area descending, then blob index
/// `i` in a scattered order (a multiplicative hash, a bijection of `u32`, so no two blobs
/// share a key).
fn crowd_key(i: u32, area: u64) -> u64 {
    let area = area.min(u64::from(u32::MAX));
    ((u64::from(u32::MAX) - area) << 32) | u64::from(i.wrapping_mul(0x9e37_79b1))
}

/// Keeps the `n` smallest of `v` (distinct keys), sorted: the prefix a full sort would give,
/// with the rest only partitioned away.
fn first_sorted<T: Ord>(v: &mut Vec<T>, n: usize) {
    if v.len() > n {
        if let Some(last) = n.checked_sub(1) {
            v.select_nth_unstable(last);
        }
        v.truncate(n);
    }
    v.sort_unstable();
}

/// `x.ceil()` as a usize, for the window bounds of [`refine`]: 0 for a negative `x` or a NaN,
/// saturating past `usize::MAX` (as `x.ceil() as usize` is), without libm's `ceil` call.
fn ceil_usize(x: f64) -> usize {
    let t = x as usize;
    if (t as f64) < x {
        t.saturating_add(1)
    } else {
        t
    }
}

/// The sums [`refine`] accumulates over its window: darkness-weighted (`sw`, the weight
/// `(paper - pixel) / contrast` clamped at 0, and its first moments) and, over the pixels
/// darker than the midpoint, the count and the first and second moments.
#[derive(Clone, Copy, Debug, Default)]
struct Sums {
    paper: f64,
    inv_contrast: f64,
    mid: f64,
    sw: f64,
    swx: f64,
    swy: f64,
    n: f64,
    sx: f64,
    sy: f64,
    sxx: f64,
    syy: f64,
    sxy: f64,
}

impl Sums {
    /// The candidate the sums measure, for a window centred on `c` sampled every `step`
    /// pixels, with ink level `ink` (the paper level is the sums' own): `None` with fewer
    /// than 3 dark pixels, no darkness, or a degenerate ellipse.
    fn candidate(&self, c: [f64; 2], step: usize, ink: f64) -> Option<Candidate> {
        let Sums {
            paper,
            sw,
            swx,
            swy,
            n,
            sx,
            sy,
            sxx,
            syy,
            sxy,
            ..
        } = *self;
        if n < 3.0 || sw <= 0.0 {
            return None;
        }
        let (mx, my) = (sx / n, sy / n);
        let cell = (step * step) as f64;
        let cov = [
            sxx / n - mx * mx + cell / 12.0,
            syy / n - my * my + cell / 12.0,
            sxy / n - mx * my,
        ];
        let (l1, l2, ang) = eig_sym2(cov);
        if !is_positive(l2) {
            return None;
        }
        Some(Candidate {
            center: [c[0] + swx / sw, c[1] + swy / sw],
            cov,
            darkness: sw * cell * (paper - ink),
            area: n * cell,
            major: 4.0 * l1.sqrt(),
            minor: 4.0 * l2.sqrt(),
            angle: ang,
            ink,
            paper,
            refined: true,
        })
    }

    /// Adds the pixel of level `p` at (`dx`, `dy`) from the window's centre.
    #[inline(always)]
    fn add(&mut self, dx: f64, dy: f64, p: u8) {
        let i = f64::from(p);
        let wgt = ((self.paper - i) * self.inv_contrast).max(0.0);
        self.sw += wgt;
        self.swx += wgt * dx;
        self.swy += wgt * dy;
        if i < self.mid {
            self.n += 1.0;
            self.sx += dx;
            self.sy += dy;
            self.sxx += dx * dx;
            self.syy += dy * dy;
            self.sxy += dx * dy;
        }
    }
}

/// Re-measures a circle around `c` on the grey levels: darkness-weighted centroid, darkness
/// mass, and the ellipse of the pixels darker than the midpoint of `ink` and
/// `paper`, within an elliptical
/// window `scale` times the ellipse with semi-axes `a`, `b` (plus half a pixel);
/// [`WINDOW_SCALE`] for a circle the labelling found.
pub fn refine(
    img: &GrayView<'_>,
    c: [f64; 2],
    (a, b, angle): (f64, f64, f64),
    (ink, paper): (f64, f64),
    scale: f64,
) -> Option<Candidate> {
    let contrast = paper - ink;
    if !is_positive(contrast) {
        return None;
    }
    let (wa, wb) = (scale * a + 0.5, scale * b + 0.5);
    let (cs, sn) = (angle.cos(), angle.sin());
    let ext = wa; // wa >= wb
                  // `floor` and `ceil` are libm calls on x86_64 (no SSE4.1 in its baseline): truncation
                  // and `ceil_usize` give the same integers for the values here, clamped at 0 as before.
    let x0 = (c[0] - ext).max(0.0) as usize;
    let y0 = (c[1] - ext).max(0.0) as usize;
    let x1 = ceil_usize(c[0] + ext).min(img.width().saturating_sub(1));
    let y1 = ceil_usize(c[1] + ext).min(img.height().saturating_sub(1));
    let (inv_a2, inv_b2) = (1.0 / (wa * wa), 1.0 / (wb * wb));
    let mut sums = Sums {
        paper,
        inv_contrast: 1.0 / contrast,
        mid: ink + 0.5 * contrast,
        ..Sums::default()
    };
    // Large circles are sampled on a coarser grid: a few hundred samples fix the centroid
    // and the moments of a large ellipse as well as every pixel would, at a fraction of the
    // cost (the window of a 100 px circle holds 20 000 pixels).
    let step = ((b / 8.0) as usize).clamp(1, 8);
    // The window's span on a row, for `dy`: the roots of the quadratic in `dx` that the
    // window test below is, widened by a pixel (so every pixel that passes the exact test
    // is inside it whatever the rounding; the test still decides). Scanning only the span
    // instead of the bounding box skips a fifth of a circle's box and more of a tilted
    // ellipse's: the same pixels in the same order, so the same sums to the bit.
    let qa = cs * cs * inv_a2 + sn * sn * inv_b2;
    let qb = 2.0 * cs * sn * (inv_a2 - inv_b2);
    let qc = sn * sn * inv_a2 + cs * cs * inv_b2;
    for y in (y0..=y1).step_by(step) {
        let row = img.row(y);
        let dy = y as f64 - c[1];
        let (b1, c1) = (qb * dy, qc * dy * dy - 1.0);
        let half = (b1 * b1 - 4.0 * qa * c1).max(0.0).sqrt() / (2.0 * qa);
        let mid_dx = -b1 / (2.0 * qa);
        let (lo, hi) = (c[0] + mid_dx - half - 1.0, c[0] + mid_dx + half + 1.0);
        // The first column of the step grid from x0 at or after `lo`, and the last at or
        // before `hi`, within x0..=x1.
        let first = if lo > x0 as f64 {
            x0 + ceil_usize((lo - x0 as f64) / step as f64) * step
        } else {
            x0
        };
        let last = if hi < x1 as f64 {
            hi.max(0.0) as usize
        } else {
            x1
        };
        let Some(span) = row.get(first..=last.min(x1)) else {
            continue;
        };
        // The pixels a whole pixel inside both roots pass the window test whatever the
        // rounding (the quadratic is at most -qa there, where rounding moves it by 1e-15):
        // they are summed without it. Those outside are tested. The same pixels in the same
        // order as testing every one, so the same sums to the bit; 11 % fewer instructions
        // in refinement on the hard set's slow frames (callgrind).
        let points = span.len().div_ceil(step);
        let grid = |x: f64| (x - first as f64) / step as f64;
        let inner_lo = ceil_usize(grid(lo + 2.0)).min(points);
        let g_hi = grid(hi - 2.0);
        let inner_hi = if g_hi >= 0.0 {
            (g_hi as usize).saturating_add(1).clamp(inner_lo, points)
        } else {
            inner_lo
        };
        let at = |k: usize| (first + k * step) as f64 - c[0];
        let tested = |k: usize| {
            let dx = at(k);
            let (s, t) = (dx * cs + dy * sn, -dx * sn + dy * cs);
            s * s * inv_a2 + t * t * inv_b2 <= 1.0
        };
        for k in 0..inner_lo {
            if tested(k) {
                sums.add(at(k), dy, span[k * step]);
            }
        }
        if step == 1 {
            for (k, &p) in span[inner_lo..inner_hi].iter().enumerate() {
                sums.add(at(inner_lo + k), dy, p);
            }
        } else {
            for k in inner_lo..inner_hi {
                sums.add(at(k), dy, span[k * step]);
            }
        }
        for k in inner_hi..points {
            if tested(k) {
                sums.add(at(k), dy, span[k * step]);
            }
        }
    }
    sums.candidate(c, step, ink)
}

#[cfg(test)]
mod tests {
    use super::*;
    use crate::label::Labeler;
    use crate::testutil::{level, Sheet};
    use crate::threshold::{BitImage, Thresholder};
    use follower_scene::{Disc, GrayImage, Target};

    /// [`CandidateFilter::levels`] as it was first written: the ring sampled whole in angle
    /// order and sorted, no early refusal. The reference the faster one must equal.
    fn reference_levels(
        cfg: &DetectorConfig,
        img: &GrayView<'_>,
        c: [f64; 2],
        (a, bb, angle): (f64, f64, f64),
        global_threshold: Option<u8>,
    ) -> Option<(f64, f64)> {
        let (cs, sn) = (angle.cos(), angle.sin());
        let (u, v) = ([cs, sn], [-sn, cs]);
        let at = |s: f64, t: f64| [c[0] + s * u[0] + t * v[0], c[1] + s * u[1] + t * v[1]];
        let mut ink = 0.0;
        for (s, t) in [(0.0, 0.0), (0.4, 0.0), (-0.4, 0.0), (0.0, 0.4), (0.0, -0.4)] {
            let p = at(s * a, t * bb);
            ink += img.sample(p[0], p[1])? / 5.0;
        }
        let mut ring = Vec::new();
        let (ra, rb) = (RING_SCALE * a + 0.7, RING_SCALE * bb + 0.7);
        for i in 0..RING {
            let t = 2.0 * PI * i as f64 / RING as f64;
            let p = at(ra * t.cos(), rb * t.sin());
            if let Some(v) = img.sample(p[0], p[1]) {
                ring.push(v);
            }
        }
        let n = ring.len();
        if n < RING * 3 / 4 {
            return None;
        }
        ring.sort_unstable_by(f64::total_cmp);
        let paper = 0.5 * (ring[(n - 1) / 2] + ring[n / 2]);
        let contrast = paper - ink;
        if contrast < 0.75 * f64::from(cfg.min_contrast) || contrast < MIN_RELATIVE_CONTRAST * paper
        {
            return None;
        }
        if let Some(t) = global_threshold {
            if ink > f64::from(t) {
                return None;
            }
        }
        (ring[n / 4] >= ink + 0.5 * contrast).then_some((ink, paper))
    }

    #[test]
    fn the_ring_test_with_its_early_refusal_equals_the_whole_ring_sorted() {
        // Random grey frames with dark discs and bright and dark blotches, random ellipses
        // round random centres (many near the edge), both threshold modes: the same
        // verdict and levels, to the bit.
        let (w, h) = (64usize, 48usize);
        let mut s = 0x2545_f491_4f6c_dd1du64;
        let mut next = move || {
            s ^= s << 13;
            s ^= s >> 7;
            s ^= s << 17;
            s
        };
        let (mut passed, mut refused) = (0, 0);
        for frame in 0..60 {
            let base = 40 + (next() % 200) as i64;
            let spots: Vec<(f64, f64, f64, i64)> = (0..6)
                .map(|_| {
                    (
                        (next() % w as u64) as f64,
                        (next() % h as u64) as f64,
                        2.0 + (next() % 9) as f64,
                        (next() % 256) as i64 - base,
                    )
                })
                .collect();
            let px: Vec<u8> = (0..w * h)
                .map(|i| {
                    let (x, y) = ((i % w) as f64, (i / w) as f64);
                    let mut v = base + (next() % 9) as i64 - 4;
                    for &(cx, cy, r, d) in &spots {
                        if (x - cx).powi(2) + (y - cy).powi(2) < r * r {
                            v += d;
                        }
                    }
                    v.clamp(0, 255) as u8
                })
                .collect();
            let img = GrayView::new(&px, w, h).unwrap();
            for cfg in [DetectorConfig::default(), DetectorConfig::seed()] {
                let f = CandidateFilter::new(&cfg);
                for k in 0..80 {
                    let c = if k < 40 {
                        let (cx, cy, _, _) = spots[k % spots.len()];
                        [cx + (next() % 100) as f64 / 100.0, cy]
                    } else {
                        [
                            (next() % 6400) as f64 / 100.0,
                            (next() % 4800) as f64 / 100.0,
                        ]
                    };
                    let a = 1.0 + (next() % 1000) as f64 / 100.0;
                    let bb = a * (0.3 + (next() % 70) as f64 / 100.0);
                    let angle = (next() % 628) as f64 / 100.0;
                    let global = (frame % 2 == 0).then_some((next() % 256) as u8);
                    let got = f.levels(&img, c, (a, bb, angle), global);
                    let want = reference_levels(&cfg, &img, c, (a, bb, angle), global);
                    assert_eq!(
                        got, want,
                        "frame {frame}, ellipse {k}: {c:?} {a} {bb} {angle}"
                    );
                    if got.is_some() {
                        passed += 1;
                    } else {
                        refused += 1;
                    }
                }
            }
        }
        // Both verdicts drawn often enough to mean something.
        assert!(
            passed > 200 && refused > 2000,
            "{passed} passed, {refused} refused"
        );
    }

    #[test]
    fn insertion_sort_sorts_as_total_cmp_does() {
        let mut s = 7u64;
        for len in 0..=RING {
            for _ in 0..50 {
                let mut v: Vec<f64> = (0..len)
                    .map(|_| {
                        s = s
                            .wrapping_mul(6364136223846793005)
                            .wrapping_add(1442695040888963407);
                        f64::from((s >> 56) as u8) * 0.5
                    })
                    .collect();
                let mut want = v.clone();
                want.sort_unstable_by(f64::total_cmp);
                insertion_sort(&mut v);
                assert_eq!(v, want);
            }
        }
    }

    /// [`refine`] as it was first written, testing every pixel of the row span against the
    /// window: the reference the faster one (inner pixels summed untested) must equal to the
    /// bit.
    fn reference_refine(
        img: &GrayView<'_>,
        c: [f64; 2],
        (a, b, angle): (f64, f64, f64),
        (ink, paper): (f64, f64),
        scale: f64,
    ) -> Option<Candidate> {
        let contrast = paper - ink;
        if !is_positive(contrast) {
            return None;
        }
        let (wa, wb) = (scale * a + 0.5, scale * b + 0.5);
        let (cs, sn) = (angle.cos(), angle.sin());
        let x0 = (c[0] - wa).floor().max(0.0) as usize;
        let y0 = (c[1] - wa).floor().max(0.0) as usize;
        let x1 = ((c[0] + wa).ceil() as usize).min(img.width().saturating_sub(1));
        let y1 = ((c[1] + wa).ceil() as usize).min(img.height().saturating_sub(1));
        let (inv_a2, inv_b2) = (1.0 / (wa * wa), 1.0 / (wb * wb));
        let mut sums = Sums {
            paper,
            inv_contrast: 1.0 / contrast,
            mid: ink + 0.5 * contrast,
            ..Sums::default()
        };
        let step = ((b / 8.0).floor() as usize).clamp(1, 8);
        let qa = cs * cs * inv_a2 + sn * sn * inv_b2;
        let qb = 2.0 * cs * sn * (inv_a2 - inv_b2);
        let qc = sn * sn * inv_a2 + cs * cs * inv_b2;
        for y in (y0..=y1).step_by(step) {
            let row = img.row(y);
            let dy = y as f64 - c[1];
            let (b1, c1) = (qb * dy, qc * dy * dy - 1.0);
            let half = (b1 * b1 - 4.0 * qa * c1).max(0.0).sqrt() / (2.0 * qa);
            let mid_dx = -b1 / (2.0 * qa);
            let (lo, hi) = (c[0] + mid_dx - half - 1.0, c[0] + mid_dx + half + 1.0);
            let first = if lo > x0 as f64 {
                x0 + ((lo - x0 as f64) / step as f64).ceil() as usize * step
            } else {
                x0
            };
            let last = if hi < x1 as f64 {
                hi.max(0.0) as usize
            } else {
                x1
            };
            let Some(span) = row.get(first..=last.min(x1)) else {
                continue;
            };
            for (k, &p) in span.iter().step_by(step).enumerate() {
                let dx = (first + k * step) as f64 - c[0];
                let (s, t) = (dx * cs + dy * sn, -dx * sn + dy * cs);
                if s * s * inv_a2 + t * t * inv_b2 <= 1.0 {
                    sums.add(dx, dy, p);
                }
            }
        }
        sums.candidate(c, step, ink)
    }

    #[test]
    fn refine_equals_the_reference_to_the_bit() {
        // Fixed-seed random frames and windows: small and large (coarse grid), round and
        // flat, at every angle, inside the frame and cut by its edges.
        let mut rng = crate::testutil::XorShift(0x2545_f491_4f6c_dd1d);
        let mut unit = move || rng.unit();
        let (w, h) = (160, 120);
        let px: Vec<u8> = (0..w * h).map(|i| ((i * 7919) % 251) as u8).collect();
        let img = GrayView::new(&px, w, h).unwrap();
        let mut compared = 0;
        for _ in 0..4000 {
            let c = [unit() * 180.0 - 10.0, unit() * 140.0 - 10.0];
            let a = 0.5 + unit() * 70.0;
            let b = a * (0.1 + 0.9 * unit());
            let angle = (unit() - 0.5) * 2.0 * PI;
            let ink = unit() * 100.0;
            let paper = ink + 1.0 + unit() * 150.0;
            let scale = if unit() < 0.5 { WINDOW_SCALE } else { 2.0 };
            let got = refine(&img, c, (a, b, angle), (ink, paper), scale);
            let want = reference_refine(&img, c, (a, b, angle), (ink, paper), scale);
            let bits = |r: Option<Candidate>| {
                r.map(|r| {
                    [
                        r.center[0],
                        r.center[1],
                        r.cov[0],
                        r.cov[1],
                        r.cov[2],
                        r.area,
                        r.darkness,
                    ]
                    .map(f64::to_bits)
                })
            };
            assert_eq!(
                bits(got),
                bits(want),
                "at {c:?}, axes {a} {b}, angle {angle}"
            );
            compared += usize::from(want.is_some());
        }
        assert!(compared > 3000, "only {compared} windows measured anything");
    }

    /// The crowd's integer order is the order of the two-field comparison it replaced (area
    /// descending, then the scattered index ascending), and the selected prefix is a full
    /// sort's: fixed-seed random areas, many of them equal (a lattice's dots).
    #[test]
    fn crowd_order_is_the_two_field_order() {
        let mut rng = crate::testutil::XorShift(0x9e37_79b9_7f4a_7c15);
        for len in [0usize, 1, 5, 300, 1500, 3000] {
            let blobs: Vec<(u32, u64)> = (0..len)
                .map(|k| (k as u32 * 3 + 1, 10 + (rng.unit() * 40.0) as u64))
                .collect();
            let mut want = blobs.clone();
            let scatter = |i: u32| i.wrapping_mul(0x9e37_79b1);
            want.sort_by(|x, y| y.1.cmp(&x.1).then(scatter(x.0).cmp(&scatter(y.0))));
            want.truncate(MAX_GREY_TESTS);
            let mut got: Vec<(u64, u32)> = blobs
                .iter()
                .enumerate()
                .map(|(pos, &(i, area))| (crowd_key(i, area), pos as u32))
                .collect();
            first_sorted(&mut got, MAX_GREY_TESTS);
            let got: Vec<(u32, u64)> = got.iter().map(|&(_, pos)| blobs[pos as usize]).collect();
            assert_eq!(got, want, "{len} blobs");
        }
    }

    fn candidates(c: &GrayImage, cfg: &DetectorConfig) -> Vec<Candidate> {
        let view = c.view();
        let mut bits = BitImage::default();
        Thresholder::default().binarize(&view, cfg, &mut bits);
        let mut l = Labeler::default();
        l.label(&bits);
        let mut out = Vec::new();
        CandidateFilter::new(cfg).select(&view, l.blobs(), None, &mut out);
        out
    }

    /// The white patch (level 220) of [`one`]'s frames, pixels.
    const PATCH: [f64; 4] = [20.0, 15.0, 100.0, 85.0];

    /// One shape, drawn by `shape`, on a white patch in a 120 x 100 grey (90) frame.
    fn one(shape: impl FnOnce(Sheet) -> Sheet) -> GrayImage {
        shape(Sheet::new(120, 100, 90).paper(PATCH, 220, &[], 0)).image()
    }

    /// One disc of level `ink` on the white patch.
    fn disc(center: [f64; 2], diameter: f64, ink: u8) -> GrayImage {
        one(|s| s.paper(PATCH, 220, &[(center, diameter)], ink))
    }

    /// One dark (20) rectangle `[x0, y0, x1, y1]` on the white patch.
    fn rect(r: [f64; 4]) -> GrayImage {
        one(|s| s.paper(r, 20, &[], 0))
    }

    #[test]
    fn a_disc_is_a_candidate_at_its_sub_pixel_centre() {
        for (cx, cy, d) in [(60.3, 50.7, 20.0), (55.5, 44.25, 7.0), (61.0, 52.0, 34.0)] {
            let c = disc([cx, cy], d, 20);
            let cands = candidates(&c, &DetectorConfig::default());
            assert_eq!(cands.len(), 1, "disc {d}");
            // Small ones are refined when selected; refine the others here.
            let k = refine(
                &c.view(),
                cands[0].center,
                (cands[0].major / 2.0, cands[0].minor / 2.0, cands[0].angle),
                (cands[0].ink, cands[0].paper),
                WINDOW_SCALE,
            )
            .expect("refines");
            assert!(
                (k.center[0] - cx).abs() < 0.05 && (k.center[1] - cy).abs() < 0.05,
                "{d}"
            );
            assert!(
                (k.diameter() / d - 1.0).abs() < 0.03,
                "{d}: {}",
                k.diameter()
            );
            // The darkness sum is the disc's area times its contrast.
            let area = std::f64::consts::PI * d * d / 4.0;
            assert!((k.darkness / (200.0 * area) - 1.0).abs() < 0.08, "{d}");
        }
    }

    #[test]
    fn squares_faint_blobs_and_thin_bars_are_not_candidates() {
        let cfg = DetectorConfig::default();
        let square = rect([50.0, 40.0, 70.0, 60.0]);
        assert!(candidates(&square, &cfg).is_empty(), "square");
        let bar = rect([30.0, 48.0, 90.0, 52.0]);
        assert!(candidates(&bar, &cfg).is_empty(), "bar");
        // Ink at 85% of the paper's brightness: too faint for printed ink.
        let faint = disc([60.0, 50.0], 20.0, 187);
        assert!(candidates(&faint, &cfg).is_empty(), "faint");
    }

    #[test]
    fn seed_mode_needs_a_facing_circle_and_default_takes_a_tilted_one() {
        // An ellipse with axis ratio 0.6: a 24 px circle pitched by acos(0.6) = 53 degrees
        // about its centre (60, 50), the frame's principal point, on paper as white as the
        // patch.
        let circle = Target::custom(
            [30.0, 30.0],
            vec![Disc {
                center: [15.0, 15.0],
                diameter: 24.0,
                role: None,
            }],
        )
        .with_paper(level(220))
        .with_ink(level(20));
        let tilted = one(|s| s.turned(circle, 1.0, [0.0, 0.6f64.acos().to_degrees(), 0.0]));
        assert_eq!(candidates(&tilted, &DetectorConfig::default()).len(), 1);
        assert!(candidates(&tilted, &DetectorConfig::seed()).is_empty());
    }
}
