//! Marker recognition: from circle candidates to an identified, verified marker.
//!
//! One "hypothesis, predict, verify" mechanism serves two, three and four circles:
//!
//! 1. **Pair test.** For two candidates, the ratio of their sizes (square root of the area
//!    ratio, which any affine view keeps) and their distance measured in the larger circle's
//!    own frame (the vector between them whitened by that circle's ellipse, so tilt and
//!    rotation cancel) are compared with the marker's pair table (docs/marker.md).
//! 2. **Hypothesis.** A matching pair with its roles fixes an affine map from marker units to
//!    the image: the larger circle's ellipse gives the map up to a rotation, the pair's
//!    direction gives the rotation. The map is a proper rotation times a stretch, so its
//!    orientation is the marker's: a mirrored marker cannot fit (the chirality check).
//! 3. **Prediction.** The other circles' positions and sizes follow; candidates there are
//!    taken, the map is refitted (least-squares affine from three, exact homography from
//!    four), and predictions repeat.
//! 4. **Verification.** Every circle the map puts fully inside the image must be there: a
//!    missed one is re-measured on the grey levels at its predicted place, and a white one
//!    rejects the hypothesis. All circles' sizes must agree with one scale; the marker's
//!    paper points must be bright; only the image edge may hide circles.
//!
//! With a circle classifier ([`crate::classifier::Classifier`]) given, every candidate is
//! judged the first time recognition would use it (as one of a matching pair, or as the
//! candidate nearest a predicted circle) and never used if judged a non-circle; each verdict
//! is kept for the frame ([`Recognizer::verdicts`]). The detections are those of filtering
//! every candidate through the classifier first, at the cost of judging only the few that
//! recognition reaches.

use crate::classifier::Classifier;
use crate::detection::{CircleObservation, Detection, Fit};
use crate::filter::{refine, Candidate, WINDOW_SCALE};
use crate::geometry::{
    apply_h, congruence, fit_affine, fit_homography4, inv2, invert3, is_positive, jacobian_h, mul2,
    norm, projected_circle_center, sub, sym2_pow, Affine, M2, P2,
};
use crate::grid::Grid;
use crate::marker::{clear_of_circles, for_each_paper_point, Role, PAIRS, PAPER_POINTS};
use crate::{DetectorConfig, GrayView};
use std::f64::consts::PI;

/// Largest distance, in marker units, between a predicted circle centre and a candidate
/// taken for it (first from the pair's map, then from the refitted one).
const MATCH_UNITS: f64 = 0.9;
const MATCH_UNITS_REFIT: f64 = 0.6;
/// Window of the re-measurement of a circle that the map predicts but no candidate
/// matched, in units of the predicted radius.
const RECOVER_WINDOW_SCALE: f64 = 1.5;
/// Where between a circle's ink and its paper a paper point must lie to count as bright.
const PAPER_LEVEL: f64 = 0.6;
/// Least distance, in marker units, between a paper sample and any circle's edge.
const PAPER_CLEARANCE: f64 = 0.45;
/// Smallest diameter, pixels, of either circle of a two-circle detection.
const MIN_TWO_CIRCLE_DIAMETER_PX: f64 = 8.0;
/// Relative tolerance on the whitened pair distance.
const PAIR_DISTANCE_TOL: f64 = 0.22;
/// Most pair hypotheses verified in one frame: the time budget of recognition. Pairs are
/// tried largest circle first, so the likeliest marker is verified first; a frame that
/// matches more pairs (a dot lattice, a perforated panel) keeps the best found within the
/// budget. The hypothesis that gave the detection came at most 19th on eval-dev's frames
/// and 38th on the hard set's positives (one eval-dev frame had 208 to verify before this
/// cap was lowered from 256; what came after its detection only competed with it, and lost);
/// docs/detector.md, "Worst case".
pub const MAX_HYPOTHESES: usize = 128;

/// Recognises the marker among candidates; holds scratch buffers between frames.
#[derive(Clone, Debug, Default)]
pub struct Recognizer {
    /// Candidate indices by decreasing area.
    order: Vec<u32>,
    /// Per candidate: inverse square root of its covariance (whitening) and square root.
    whiten: Vec<Option<(M2, M2)>>,
    /// Dense grid of paper points (marker units) and its scratch, built once.
    paper: PaperGrid,
    /// Per candidate: its refined measurement, once computed this frame (`Some(None)`:
    /// refinement failed).
    refined: Vec<Option<Option<Candidate>>>,
    /// Per candidate: the classifier's verdict, once judged this frame.
    verdicts: Verdicts,
    /// Hypotheses verified in the last frame.
    hypotheses: usize,
    /// The candidates' centres, bucketed for the searches near a point.
    grid: Grid,
    /// Per candidate: its place in `order`.
    rank: Vec<u32>,
    /// Scratch: a circle's possible partners (the pair search).
    partners: Vec<u32>,
    /// Scratch: the candidates near a predicted circle.
    pool: Vec<u32>,
}

/// The dense grid of paper points [`paper_evidence`] samples, with its scratch buffers.
#[derive(Clone, Debug, Default)]
struct PaperGrid {
    /// The points (marker units): [`PAPER_STEP`] apart, [`PAPER_CLEARANCE`] clear of the
    /// circles.
    points: Vec<[f64; 2]>,
    /// Neighbouring points (indices), one step apart along either axis.
    pairs: Vec<(u16, u16)>,
    /// Scratch: the grey level at each point (NaN out of view).
    levels: Vec<f64>,
}

impl PaperGrid {
    /// Builds the grid, once; its buffers then keep their size.
    fn ensure(&mut self) {
        if !self.points.is_empty() {
            return;
        }
        for_each_paper_point(PAPER_STEP, PAPER_CLEARANCE, |p| self.points.push(p));
        let pts = &self.points;
        for (i, p) in pts.iter().enumerate() {
            for (j, q) in pts.iter().enumerate().skip(i + 1) {
                let (dx, dy) = ((q[0] - p[0]).abs(), (q[1] - p[1]).abs());
                let one = |d: f64| (d - PAPER_STEP).abs() < 1e-6;
                if (one(dx) && dy < 1e-6) || (one(dy) && dx < 1e-6) {
                    self.pairs.push((i as u16, j as u16));
                }
            }
        }
        self.levels.reserve(self.points.len());
    }
}

/// Per-frame verdicts of the classifier on the candidates.
#[derive(Clone, Debug, Default)]
struct Verdicts {
    /// Per candidate: `None` not judged yet, `Some(true)` a circle, `Some(false)` not.
    v: Vec<Option<bool>>,
}

impl Verdicts {
    /// Whether candidate `m` may be used: always without a classifier, else by its verdict
    /// (judged now if not yet).
    fn usable(
        &mut self,
        judge: Option<&Classifier>,
        img: &GrayView<'_>,
        cands: &[Candidate],
        m: usize,
    ) -> bool {
        let Some(c) = judge else {
            return true;
        };
        *self.v[m].get_or_insert_with(|| c.is_circle(img, &cands[m]))
    }
}

/// A hypothesis being verified.
#[derive(Clone, Copy, Debug)]
struct Hypothesis {
    /// The circle measured for each role (a candidate, or one recovered from the grey levels).
    circles: [Option<Candidate>; 4],
    /// The candidate index taken for each role.
    taken: [Option<u32>; 4],
}

impl Hypothesis {
    fn count(&self) -> usize {
        self.circles.iter().flatten().count()
    }

    /// The circles measured, with their roles.
    fn seen(&self) -> impl Iterator<Item = (Role, Candidate)> + '_ {
        Role::ALL
            .into_iter()
            .filter_map(|r| self.circles[r.index()].map(|c| (r, c)))
    }

    /// The measured circle nearest to `p` (marker units).
    /// The first of equally near ones, as `Iterator::min_by` gives, but each distance
    /// computed once (min_by computed two a comparison: paper checks ask this for every
    /// paper point of every hypothesis they test).
    fn nearest(&self, p: P2) -> Option<Candidate> {
        let mut best: Option<(f64, Candidate)> = None;
        for (role, c) in self.seen() {
            let d = norm(sub(p, role.center()));
            if best.is_none_or(|(b, _)| d < b) {
                best = Some((d, c));
            }
        }
        best.map(|(_, c)| c)
    }

    /// Marker centres and measured image centres of the seen circles, in role order.
    fn correspondences(&self) -> ([P2; 4], [P2; 4], usize) {
        let (mut src, mut dst, mut n) = ([[0.0; 2]; 4], [[0.0; 2]; 4], 0);
        for (role, c) in self.seen() {
            src[n] = role.center();
            dst[n] = c.center;
            n += 1;
        }
        (src, dst, n)
    }
}

/// The grey level above which a paper point counts as bright, by circle `c`'s levels.
fn bright_level(c: &Candidate) -> f64 {
    c.ink + PAPER_LEVEL * (c.paper - c.ink)
}

impl Recognizer {
    /// Finds the best verified marker among `cands` in `img`, using only candidates that
    /// `judge`, if given, calls circles.
    pub fn recognize(
        &mut self,
        img: &GrayView<'_>,
        cands: &[Candidate],
        cfg: &DetectorConfig,
        judge: Option<&Classifier>,
    ) -> Option<Detection> {
        let n = cands.len();
        self.hypotheses = 0;
        self.verdicts.v.clear();
        self.verdicts.v.resize(n, None);
        if n < 2 {
            return None;
        }
        self.paper.ensure();
        self.order.clear();
        self.order.extend(0..n as u32);
        self.order
            .sort_unstable_by(|&a, &b| cands[b as usize].area.total_cmp(&cands[a as usize].area));
        self.refined.clear();
        self.refined.resize(n, None);
        self.whiten.clear();
        self.whiten.extend(
            cands
                .iter()
                .map(|c| Some((sym2_pow(c.cov, -0.5)?, sym2_pow(c.cov, 0.5)?))),
        );

        self.grid
            .build(cands.iter().map(|c| c.center), img.width(), img.height());
        self.rank.clear();
        self.rank.resize(n, 0);
        for (r, &k) in self.order.iter().enumerate() {
            self.rank[k as usize] = r as u32;
        }
        let mut partners = std::mem::take(&mut self.partners);
        let mut best: Option<(f64, Detection)> = None;
        let mut confident = None;
        'large: for ii in 0..n {
            let i = self.order[ii] as usize;
            let Some((wi, si)) = self.whiten[i] else {
                continue;
            };
            let ci = &cands[i];
            // The partners the distance test below can accept (within 3 diameters and 2 px,
            // a pixel's margin more), from the grid, in the order of decreasing area that
            // scanning every candidate took them in.
            partners.clear();
            let reach = 3.0 * ci.major + 2.0 + 1.0;
            if reach.is_finite() && ci.center.iter().all(|v| v.is_finite()) {
                self.grid.near(ci.center, reach, &mut partners);
                // Sorted as ranks (plain integers) and mapped back, rather than sorted by a
                // key looked up at every comparison: the same order (ranks are distinct), for
                // 50 k fewer instructions a frame on the hard set's slowest frames
                // (callgrind, docs/detector.md "Worst case").
                for j in partners.iter_mut() {
                    *j = self.rank[*j as usize];
                }
                partners.sort_unstable();
                for r in partners.iter_mut() {
                    *r = self.order[*r as usize];
                }
            } else {
                partners.extend_from_slice(&self.order);
            }
            for &j in &partners {
                let j = j as usize;
                if j == i {
                    continue;
                }
                let cj = &cands[j];
                let s = (cj.area / ci.area).sqrt();
                if !(0.4..=1.15).contains(&s) {
                    continue;
                }
                let v = sub(cj.center, ci.center);
                let dist = norm(v);
                if dist > 3.0 * ci.major + 2.0 || dist < 0.5 * ci.major {
                    continue;
                }
                // Distance over the larger circle's diameter, in its own (whitened) frame: a
                // disc of diameter D has covariance D^2/16, so |W v| = 4 dist / D.
                let q = norm(mul2(&wi, v)) / 4.0;
                let tol_s = 0.08 + 0.5 / cj.diameter().max(1.0);
                for p in &PAIRS {
                    if (s - p.diameter_ratio).abs() > tol_s
                        || (q / p.distance_over_large - 1.0).abs() > PAIR_DISTANCE_TOL
                    {
                        continue;
                    }
                    if !self.verdicts.usable(judge, img, cands, i) {
                        continue 'large;
                    }
                    if !self.verdicts.usable(judge, img, cands, j) {
                        break;
                    }
                    if self.hypotheses >= MAX_HYPOTHESES {
                        break 'large;
                    }
                    self.hypotheses += 1;
                    let Some((score, det)) = self.evaluate(
                        img,
                        cands,
                        cfg,
                        judge,
                        [(i, p.large), (j, p.small)],
                        (wi, si),
                    ) else {
                        continue;
                    };
                    if det.count() == 4 && det.confidence > 0.8 {
                        confident = Some(det);
                        break 'large;
                    }
                    if best.as_ref().is_none_or(|(b, _)| score > *b) {
                        best = Some((score, det));
                    }
                }
            }
        }
        self.partners = partners;
        confident.or(best.map(|(_, d)| d))
    }

    /// Hypotheses (matching pairs) verified in the last frame.
    pub fn hypotheses(&self) -> usize {
        self.hypotheses
    }

    /// The classifier's verdict on each candidate of the last frame: `None` where it was not
    /// judged (recognition did not reach it, or no classifier was given).
    pub fn verdicts(&self) -> &[Option<bool>] {
        &self.verdicts.v
    }

    /// Candidate `m` re-measured on the grey levels (cached for the frame).
    fn refine_candidate(
        &mut self,
        img: &GrayView<'_>,
        cands: &[Candidate],
        m: usize,
    ) -> Option<Candidate> {
        if let Some(r) = self.refined[m] {
            return r;
        }
        let c = &cands[m];
        if c.refined {
            return Some(*c);
        }
        let r = refine(
            img,
            c.center,
            (c.major / 2.0, c.minor / 2.0, c.angle),
            (c.ink, c.paper),
            WINDOW_SCALE,
        );
        self.refined[m] = Some(r);
        r
    }

    /// Builds and verifies the hypothesis "candidate `i` is `large`, `j` is `small`".
    fn evaluate(
        &mut self,
        img: &GrayView<'_>,
        cands: &[Candidate],
        cfg: &DetectorConfig,
        judge: Option<&Classifier>,
        [(i, large), (j, small)]: [(usize, Role); 2],
        (wi, si): (M2, M2),
    ) -> Option<(f64, Detection)> {
        let (ci, cj) = (&cands[i], &cands[j]);
        let mut h = Hypothesis {
            circles: [None; 4],
            taken: [None; 4],
        };
        h.circles[large.index()] = Some(*ci);
        h.taken[large.index()] = Some(i as u32);
        h.circles[small.index()] = Some(*cj);
        h.taken[small.index()] = Some(j as u32);
        let near = Near {
            grid: &self.grid,
            pool: &mut self.pool,
        };
        take_predicted(
            &mut h,
            cands,
            near,
            pair_affine(ci, cj, large, small, &wi, &si),
            ci.ink,
            &mut |m| self.verdicts.usable(judge, img, cands, m),
        )?;

        // Refine the circles taken (on the grey levels, sub-pixel) and refit the map.
        for role in Role::ALL {
            if let Some(m) = h.taken[role.index()] {
                h.circles[role.index()] = Some(self.refine_candidate(img, cands, m as usize)?);
            }
        }
        let map = match h.count() {
            2 => {
                let (ci, cj) = (h.circles[large.index()]?, h.circles[small.index()]?);
                let (wi, si) = (sym2_pow(ci.cov, -0.5)?, sym2_pow(ci.cov, 0.5)?);
                pair_affine(&ci, &cj, large, small, &wi, &si)
            }
            _ => fit_affine_roles(&h)?,
        };

        // Recover the circles that should be visible but were not candidates.
        let mut hom = final_map(&h, &map)?;
        let edge = recover_missing(img, &mut h, &hom)?;
        if edge.recovered {
            hom = final_map(&h, &fit_affine_roles(&h).unwrap_or(map))?;
        }
        let count = h.count();
        if count == 2 {
            if !cfg.allow_two_circles {
                return None;
            }
            two_circle_evidence(img, &h, &hom, large, small)?;
        }
        let size_dev = sizes_and_shapes(&h, &hom, cfg)?;
        if count == 4 {
            four_corner_test(&h)?;
        }
        let paper_frac = paper_evidence(img, &hom, &h, &edge, &mut self.paper)?;
        not_part_of_a_lattice(img, &hom, &h)?;
        not_in_a_crowd(cands, &hom, &h, (img.width() as f64, img.height() as f64))?;
        if count == 4 {
            hom = correct_perspective(&mut h, hom)?;
        }
        let det = into_detection(&h, hom, paper_frac, size_dev);
        Some((count as f64 + det.confidence, det))
    }
}

/// What the recovery of missing circles found about the image edge.
#[derive(Clone, Copy, Debug, Default)]
struct EdgeView {
    /// Roles whose circle the image edge cuts or hides.
    cut: [bool; 4],
    /// How many cut circles show a dark part in view.
    partly_seen: usize,
    /// Whether a circle was recovered from the grey levels.
    recovered: bool,
}

/// Where [`take_predicted`] looks for candidates: the frame's grid and a scratch list.
struct Near<'a> {
    grid: &'a Grid,
    pool: &'a mut Vec<u32>,
}

/// Predicts the circles `h` lacks through `map`, takes the nearest fitting candidates, and
/// refits; twice, the second time tighter. `ink` is the pair's larger circle's ink level
/// (blur greys the smaller circles, not the largest); only candidates `usable` accepts are
/// taken (it is asked only about fitting candidates that would be taken).
fn take_predicted(
    h: &mut Hypothesis,
    cands: &[Candidate],
    near: Near<'_>,
    mut map: Affine,
    ink: f64,
    usable: &mut impl FnMut(usize) -> bool,
) -> Option<()> {
    let mut tol = MATCH_UNITS;
    for _round in 0..2 {
        let inv = map.inv_linear()?;
        let det_a = map.det();
        if det_a <= 0.0 {
            return None;
        }
        // A candidate within `tol` marker units of a prediction is within `tol` times the
        // map's Frobenius norm (at least its operator norm) pixels of it on either axis:
        // with a margin against rounding, a test of two subtractions that skips nearly every
        // candidate of a crowded frame before the exact one.
        let a = map.a;
        let frobenius =
            (a[0][0] * a[0][0] + a[0][1] * a[0][1] + a[1][0] * a[1][0] + a[1][1] * a[1][1]).sqrt();
        let reach = tol * frobenius * 1.01 + 1.0;
        for role in Role::ALL {
            if h.circles[role.index()].is_some() {
                continue;
            }
            let pred = map.apply(role.center());
            let pred_area = PI * (role.diameter() / 2.0).powi(2) * det_a;
            let mut pick: Option<(f64, u32)> = None;
            // The candidates the axis test below can accept (a pixel's margin more), from
            // the grid; not in index order, so ties in `e` go to the lower index explicitly,
            // as the scan in index order gave them.
            near.pool.clear();
            if reach.is_finite() && pred[0].is_finite() && pred[1].is_finite() {
                near.grid.near(pred, reach + 1.0, near.pool);
            } else {
                near.pool.extend(0..cands.len() as u32);
            }
            for &m in near.pool.iter() {
                let (m, cm) = (m as usize, &cands[m as usize]);
                let d = sub(cm.center, pred);
                if d[0].abs() > reach || d[1].abs() > reach {
                    continue;
                }
                if h.taken.contains(&Some(m as u32)) {
                    continue;
                }
                let e = norm(mul2(&inv, d));
                if e > tol {
                    continue;
                }
                // Sizes by darkness: blur inflates a small circle's outline, not its
                // darkness.
                let ratio = cm.darkness / (cm.paper - ink).max(1.0) / pred_area;
                if !(0.5..=2.0).contains(&ratio) {
                    continue;
                }
                let better = pick.is_none_or(|(b, bm)| e < b || (e == b && (m as u32) < bm));
                if better && usable(m) {
                    pick = Some((e, m as u32));
                }
            }
            if let Some((_, m)) = pick {
                h.circles[role.index()] = Some(cands[m as usize]);
                h.taken[role.index()] = Some(m);
            }
        }
        if h.count() >= 3 {
            map = fit_affine_roles(h)?;
        }
        tol = MATCH_UNITS_REFIT;
    }
    Some(())
}

/// Looks for every circle `h` lacks where `hom` puts it. One fully inside the image must be
/// there: it is re-measured on the grey levels, or the hypothesis is refused (`None`). One
/// cut by the image edge must be dark where it is in view.
fn recover_missing(
    img: &GrayView<'_>,
    h: &mut Hypothesis,
    hom: &[[f64; 3]; 3],
) -> Option<EdgeView> {
    let (ink, paper) = levels(h);
    let mut edge = EdgeView::default();
    for role in Role::ALL {
        if h.circles[role.index()].is_some() {
            continue;
        }
        let pred = apply_h(hom, role.center());
        let j = jacobian_h(hom, role.center());
        let rho = role.diameter() / 2.0;
        let (sa, sb, ang) = disc_ellipse(&j, rho)?;
        let margin = sa + 2.0;
        let inside = pred[0] - margin >= 0.0
            && pred[1] - margin >= 0.0
            && pred[0] + margin <= img.width() as f64 - 1.0
            && pred[1] + margin <= img.height() as f64 - 1.0;
        if !inside {
            edge.cut[role.index()] = true;
            // Cut by the image edge: what part of it is in view must be dark.
            let (mut in_view, mut dark) = (0, 0);
            for k in 0..9 {
                let (cs, sn) = if k == 0 {
                    (0.0, 0.0)
                } else {
                    let t = (k - 1) as f64 * PI / 4.0;
                    (0.55 * t.cos(), 0.55 * t.sin())
                };
                let u = [role.center()[0] + cs * rho, role.center()[1] + sn * rho];
                if let Some(v) = sample_mapped(img, hom, u) {
                    in_view += 1;
                    if v < ink + 0.5 * (paper - ink) {
                        dark += 1;
                    }
                }
            }
            if in_view > 0 {
                if (dark as f64) < 0.75 * in_view as f64 {
                    return None;
                }
                edge.partly_seen += 1;
            }
            continue;
        }
        // It must be there: dark at the predicted centre, and, measured on the grey levels
        // in a wider window (the prediction is approximate), holding at least half the
        // darkness of a circle of the predicted size (blur does not change that sum).
        // Blur greys a circle's centre the more, the smaller the circle: the seen circles
        // tell how much (each one's contrast against the darkest's), and a smaller missing
        // circle is expected greyer in proportion to its size.
        // Judged against the paper round it, not the seen circles' paper: a shadow edge
        // across the marker darkens paper and ink alike on one side, and leaves the circle
        // there out of the candidates (its shadowed paper falls below a threshold taken
        // from the lit side).
        let (ink, paper) = local_levels(img, hom, role, (ink, paper))?;
        let depth = expected_depth(h, role);
        if img.sample(pred[0], pred[1])? > paper - 0.5 * depth * (paper - ink) {
            return None;
        }
        let got = refine(img, pred, (sa, sb, ang), (ink, paper), RECOVER_WINDOW_SCALE)?;
        let expected = PI * sa * sb * (paper - ink);
        if got.darkness < 0.5 * expected {
            return None;
        }
        let inv = inv2(&j)?;
        if norm(mul2(&inv, sub(got.center, pred))) > MATCH_UNITS_REFIT {
            return None;
        }
        h.circles[role.index()] = Some(got);
        edge.recovered = true;
    }
    Some(edge)
}

/// Least share of the seen circles' paper level the paper round a missing circle may keep:
/// a shadow leaves 20 % of the light or more; darker than that is not the marker's paper.
const MIN_LOCAL_LIGHT: f64 = 0.2;

/// Paper round a missing circle keeping more than this share of the seen circles' paper
/// level is not in a shadow: blur and vignetting darken a ring that much, and the seen
/// levels judge the circle.
const MAX_SHADOW_LIGHT: f64 = 0.8;

/// Largest distance, as a share of the local paper-to-ink contrast (plus [`RING_NOISE`]),
/// from the ring's lower quartile at which a ring point still counts as shadowed paper.
const MAX_RING_SPREAD: f64 = 0.35;

/// Grey levels of sensor noise allowed on the shadowed paper's level.
const RING_NOISE: f64 = 6.0;

/// Least share of a missing circle's ring that must be shadowed paper or lit paper for the
/// ring to count as a shadow's (the rest: penumbra where the edge crosses the ring).
const MIN_TWO_LEVEL_SHARE: f64 = 0.8;

/// Ink and paper levels at the missing circle `role`: the paper is the lower quartile of 16
/// points on a ring 0.4 units outside the circle (on the marker's paper, clear of every
/// other circle), and the ink is the seen circles' ink scaled by the same light. The lower
/// quartile, not the median, so that a circle a shadow edge cuts in two is measured against
/// its shadowed paper: its lit paper is then above the midpoint too, and only its ink is
/// dark. The seen levels where the ring is mostly out of view or not clearly darker than them.
fn local_levels(
    img: &GrayView<'_>,
    hom: &[[f64; 3]; 3],
    role: Role,
    (ink, paper): (f64, f64),
) -> Option<(f64, f64)> {
    const RING: usize = 16;
    let rho = role.diameter() / 2.0 + 0.4;
    let c = role.center();
    let mut ring = [0.0f64; RING];
    let mut n = 0;
    for k in 0..RING {
        let t = k as f64 * 2.0 * PI / RING as f64;
        let u = [c[0] + rho * t.cos(), c[1] + rho * t.sin()];
        // Half a unit clear of the paper's edge, where a print without margin meets the
        // background and blur darkens it.
        if !(0.5..=7.5).contains(&u[0]) || !(0.5..=7.5).contains(&u[1]) {
            continue;
        }
        if let Some(v) = sample_mapped(img, hom, u) {
            ring[n] = v;
            n += 1;
        }
    }
    if n < RING / 3 {
        return Some((ink, paper));
    }
    let ring = &mut ring[..n];
    ring.sort_unstable_by(f64::total_cmp);
    let local = ring[n / 4];
    let light = local / paper.max(1.0);
    if light > MAX_SHADOW_LIGHT {
        return Some((ink, paper));
    }
    let local_ink = ink * light;
    if light < MIN_LOCAL_LIGHT || !is_positive(local - local_ink) {
        return None;
    }
    // A shadow leaves two levels on the ring: the shadowed paper, even, and the lit paper
    // where the shadow's edge cuts the ring, with at most a few points of penumbra between.
    // A ring that takes other levels (dots of a lattice, texture or noise round a phantom)
    // is not shadowed paper, and keeps the seen levels.
    let spread = MAX_RING_SPREAD * (local - local_ink) + RING_NOISE;
    let two_level = ring
        .iter()
        .filter(|&&v| (v - local).abs() <= spread || v >= MAX_SHADOW_LIGHT * paper)
        .count();
    // And the darkest ring points (but one: the paper's edge may darken one where the
    // print has no margin) lie close to the quartile: noise spreads them.
    if (two_level as f64) < MIN_TWO_LEVEL_SHARE * n as f64
        || ring[1] < local - MAX_RING_SPREAD * (local - local_ink)
    {
        return Some((ink, paper));
    }
    Some((local_ink, local))
}

/// The grey level at the image of marker point `u` through `hom`, if it is in the frame.
fn sample_mapped(img: &GrayView<'_>, hom: &[[f64; 3]; 3], u: [f64; 2]) -> Option<f64> {
    let q = apply_h(hom, u);
    img.sample(q[0], q[1])
}

/// Where a regular dot pattern would continue the four circles, marker units: one step of
/// the circles' own spacing (4 units) beyond each, along the square's sides.
const LATTICE_STEPS: [[f64; 2]; 8] = [
    [-2.0, 2.0],
    [2.0, -2.0],
    [6.0, -2.0],
    [10.0, 2.0],
    [10.0, 6.0],
    [6.0, 10.0],
    [2.0, 10.0],
    [-2.0, 6.0],
];

/// Radius, marker units, of the ring round a continuation point that must be bright for a
/// dark point there to count as a dot: clear of a dot of the largest circle's size (1.5)
/// and of the pattern's next dots (4 units away).
const LATTICE_RING: f64 = 2.0;

/// Refuses four (three, two) circles that are one cell of a regular pattern of dots: a
/// lattice's dots (a speaker grille, a perforated panel, polka dots) can be measured into
/// the marker's size ratios, and one cell of it has paper between its four dots. The
/// marker's paper ends 2 units beyond its circles, so the pattern's next dots, 4 units on,
/// lie outside it: where most of the eight places a lattice would continue to hold a dark
/// dot with a bright ring round it, the circles are the pattern's, not the marker's. A
/// marker on a plain dark background is no dot there (its ring is dark too).
fn not_part_of_a_lattice(img: &GrayView<'_>, hom: &[[f64; 3]; 3], h: &Hypothesis) -> Option<()> {
    let (ink, paper) = levels(h);
    let mid = ink + 0.5 * (paper - ink);
    let (mut in_view, mut dots) = (0, 0);
    for p in LATTICE_STEPS {
        let Some(centre) = sample_mapped(img, hom, p) else {
            continue;
        };
        let mut ring_seen = 0;
        let mut ring_bright = 0;
        for k in 0..8 {
            let t = k as f64 * PI / 4.0;
            let u = [p[0] + LATTICE_RING * t.cos(), p[1] + LATTICE_RING * t.sin()];
            if let Some(v) = sample_mapped(img, hom, u) {
                ring_seen += 1;
                if v > mid {
                    ring_bright += 1;
                }
            }
        }
        if ring_seen < 6 {
            continue;
        }
        in_view += 1;
        if centre < mid && ring_bright >= 6 {
            dots += 1;
        }
    }
    if in_view >= 4 && 2 * dots > in_view {
        return None;
    }
    Some(())
}

/// How far beyond the marker's paper, marker units, [`not_in_a_crowd`] looks for dots: a
/// lattice's next dots lie 2 units outside the paper (4 from the circles), a jittered
/// pattern's up to a unit either side of that.
const CROWD_REACH: f64 = 3.0;

/// Diameters, marker units, of a candidate that counts as a dot like the marker's circles:
/// from two thirds of the smallest (1.5) to four thirds of the largest (3).
const CROWD_DIAMETER: (f64, f64) = (1.0, 4.0);

/// More dots than this round the marker and its circles are taken for one cell of a pattern.
/// A square lattice in view puts 12 in the band, a hexagonal one about 10. Real clutter puts
/// fewer: the most seen round a true marker in the development frames is 6 (letters of a
/// printed box the marker lies on), so the limit stays at 6, not lower; at 4 it would take
/// away 60 % of the lattice phantoms, and those markers with them. Where the image edge cuts
/// the band, the limit is this share of it (rounded up) for the share in view: a pattern's
/// cell at the edge shows only part of its crowd.
const MAX_CROWD: usize = 6;

/// [`MAX_CROWD`] for a marker seen by two circles only (the others beyond the image edge):
/// half the evidence, so it must stand clearer of dots like its circles. Two circles and
/// paper at the image edge are what a polka-dot print offers most often: on `--seed 77`'s
/// marker-free frames, 20 of the 50 false alarms were two-circle ones (polka 24 of 50); at 2
/// they are 11 (polka 15), and the cut profile (markers across the image edge) keeps 381 of
/// its 382; on `--seed 80` (checked after) 39 -> 33 false alarms, the cut profile 384 -> 384
/// (docs/detector.md, "Generalization check").
const MAX_CROWD_TWO: usize = 2;

/// The share of the band round the paper ([`not_in_a_crowd`]'s, `lo..hi` marker units,
/// sampled at the centres of its 1-unit cells) that `hom` puts inside the image, in front
/// of the camera (the side of the plane's vanishing line the marker's centre is on).
fn band_in_view(hom: &[[f64; 3]; 3], (lo, hi): (f64, f64), (width, height): (f64, f64)) -> f64 {
    let depth = |u: [f64; 2]| hom[2][0] * u[0] + hom[2][1] * u[1] + hom[2][2];
    let front = depth(crate::marker::MARKER_CENTER).signum();
    let paper = 0.0..=crate::marker::MARKER_SIDE_UNITS;
    let (mut cells, mut seen) = (0usize, 0usize);
    let n = (hi - lo).round() as usize;
    for iy in 0..n {
        for ix in 0..n {
            let u = [lo + 0.5 + ix as f64, lo + 0.5 + iy as f64];
            if paper.contains(&u[0]) && paper.contains(&u[1]) {
                continue;
            }
            cells += 1;
            let q = apply_h(hom, u);
            let inside = (0.0..=width).contains(&q[0]) && (0.0..=height).contains(&q[1]);
            if depth(u).signum() == front && inside {
                seen += 1;
            }
        }
    }
    seen as f64 / cells.max(1) as f64
}

/// Refuses circles that sit in a crowd of dots like them: the candidates (other than the
/// circles taken) whose centres map into the band [`CROWD_REACH`] units wide round the
/// marker's paper and whose size there is a circle's ([`CROWD_DIAMETER`]). It is the lattice
/// test ([`not_part_of_a_lattice`]) for patterns that are not regular, polka dots whose
/// places and sizes are jittered: it asks where the dots are, not whether they are where a
/// lattice would put them. Candidates the map sends beyond the horizon (the other side of
/// the plane's vanishing line) are not on the marker's plane and do not count. `size` is the
/// image's (width, height): where its edge cuts the band, the limit shrinks with the share
/// in view ([`MAX_CROWD`]).
fn not_in_a_crowd(
    cands: &[Candidate],
    hom: &[[f64; 3]; 3],
    h: &Hypothesis,
    size: (f64, f64),
) -> Option<()> {
    let inv = invert3(hom)?;
    let w = |p: P2| inv[2][0] * p[0] + inv[2][1] * p[1] + inv[2][2];
    let side = w(apply_h(hom, crate::marker::MARKER_CENTER)).signum();
    let (lo, hi) = (-CROWD_REACH, crate::marker::MARKER_SIDE_UNITS + CROWD_REACH);
    let mut crowd = 0;
    for (k, c) in cands.iter().enumerate() {
        if h.taken.contains(&Some(k as u32)) || w(c.center).signum() != side {
            continue;
        }
        let u = apply_h(&inv, c.center);
        let near = (lo..=hi).contains(&u[0]) && (lo..=hi).contains(&u[1]);
        let paper = 0.0..=crate::marker::MARKER_SIDE_UNITS;
        let on_paper = paper.contains(&u[0]) && paper.contains(&u[1]);
        if !near || on_paper {
            continue;
        }
        let j = jacobian_h(hom, u);
        let det_j = j[0][0] * j[1][1] - j[0][1] * j[1][0];
        if !is_positive(det_j) {
            continue;
        }
        let d = c.diameter() / det_j.sqrt();
        if !(CROWD_DIAMETER.0..=CROWD_DIAMETER.1).contains(&d) {
            continue;
        }
        crowd += 1;
    }
    if crowd == 0 {
        return Some(());
    }
    // At most MAX_CROWD: the share is at most 1.
    let most = if h.count() == 2 {
        MAX_CROWD_TWO
    } else {
        MAX_CROWD
    };
    let limit = (most as f64 * band_in_view(hom, (lo, hi), size)).ceil() as usize;
    (crowd <= limit).then_some(())
}

/// How far past the smaller circle's edge, marker units, [`two_circle_evidence`] sums its
/// darkness: clear of every other circle and of the paper's edge (BR, BL and TR are 2 units
/// or more from both).
const TWO_CIRCLE_REACH: f64 = 0.6;

/// Where, marker units past the smaller circle's edge, [`two_circle_evidence`] takes its
/// paper level: just outside the summed window, still on the paper (TR's ring reaches
/// within 0.05 units of the paper's edge).
const TWO_CIRCLE_RING: f64 = 0.7;

/// The extra evidence two circles need, the weakest case (a dot grid seen in perspective
/// offers many pairs): both large enough to be measured well (two small dots are common in
/// clutter and say little), and a size ratio close to the table's.
///
/// The smaller circle's darkness is summed again, in a window [`TWO_CIRCLE_REACH`] units
/// past its edge where `hom` puts it, against the paper on a ring just outside that
/// ([`TWO_CIRCLE_RING`]): blur spreads a small circle's darkness past the refinement's
/// window (1.25 times its radius) and its paper ring (1.35 times) lies in the spread, so
/// both its darkness and its paper come out short, and the more, the smaller the circle
/// (eval-dev's `seq_034` and `seq_041`, a marker leaving the view at 67 px a frame: its
/// BL circle at 0.81 and 0.75 of the area its TL circle's implies; 0.96 of it measured so).
/// The wide measurement counts only where the smaller circle is the more stretched, as blur
/// leaves it.
fn two_circle_evidence(
    img: &GrayView<'_>,
    h: &Hypothesis,
    hom: &[[f64; 3]; 3],
    large: Role,
    small: Role,
) -> Option<()> {
    let (cl, cs) = (h.circles[large.index()]?, h.circles[small.index()]?);
    if cs.diameter() < MIN_TWO_CIRCLE_DIAMETER_PX {
        return None;
    }
    let ink = cl.ink.min(cs.ink);
    let area = |c: &Candidate| c.darkness / (c.paper - ink).max(1.0);
    let table = small.diameter() / large.diameter();
    let tol = 0.07 + 0.3 / cs.diameter().max(1.0);
    let s = (area(&cs) / area(&cl)).sqrt() / table;
    if (s - 1.0).abs() <= tol {
        return Some(());
    }
    // Blur stretches the smaller circle the more (its stretch grows as 1 / D^2): without
    // that sign of it, a short darkness is the dot's own (two-circle phantoms at the image
    // edge, a random disc and a mirrored print's on seeds 77 and 80, have the larger "circle"
    // the more stretched).
    let ratio = |c: &Candidate| c.major / c.minor.max(1e-9);
    if ratio(&cs) <= ratio(&cl) {
        return None;
    }
    let wide = wide_darkness(img, hom, small, &cs, ink)?;
    let s_wide = (wide / area(&cl)).sqrt() / table;
    ((s_wide - 1.0).abs() <= tol).then_some(())
}

/// The area (darkness over contrast against `ink`) of circle `c`, role `role`, summed in a
/// window round its centre [`TWO_CIRCLE_REACH`] units past its edge at the scale and shape
/// `hom` gives there, against the median of 16 points on a ring [`TWO_CIRCLE_RING`] units
/// past its edge; `None` where the ring is out of view or not brighter than `ink`.
fn wide_darkness(
    img: &GrayView<'_>,
    hom: &[[f64; 3]; 3],
    role: Role,
    c: &Candidate,
    ink: f64,
) -> Option<f64> {
    const RING: usize = 16;
    let rho = role.diameter() / 2.0;
    let j = jacobian_h(hom, role.center());
    let mut ring = [0.0f64; RING];
    let r = rho + TWO_CIRCLE_RING;
    for (k, v) in ring.iter_mut().enumerate() {
        let t = k as f64 * 2.0 * PI / RING as f64;
        let d = mul2(&j, [r * t.cos(), r * t.sin()]);
        *v = img.sample(c.center[0] + d[0], c.center[1] + d[1])?;
    }
    ring.sort_unstable_by(f64::total_cmp);
    let paper = 0.5 * (ring[RING / 2 - 1] + ring[RING / 2]);
    if !is_positive(paper - ink) {
        return None;
    }
    let window = disc_ellipse(&j, rho + TWO_CIRCLE_REACH)?;
    let got = refine(img, c.center, window, (ink, paper), 1.0)?;
    Some(got.darkness / (paper - ink))
}

/// The image of a disc of `radius` marker units through the local map `j`, as the semi-axes
/// (major first) and major-axis angle of the ellipse with the same second moments: what
/// [`refine`] takes as the circle it re-measures. `None` for a degenerate map.
fn disc_ellipse(j: &M2, radius: f64) -> Option<(f64, f64, f64)> {
    // The disc's covariance (radius^2 / 4 on the diagonal) through the map.
    let cov = congruence(j, [radius * radius / 4.0, radius * radius / 4.0, 0.0]);
    let (l1, l2, ang) = crate::geometry::eig_sym2(cov);
    if !is_positive(l2) {
        return None;
    }
    Some((2.0 * l1.sqrt(), 2.0 * l2.sqrt(), ang))
}

/// Checks that the marker is not too small to have been seen, that every circle's size
/// agrees with one scale (but for the darkness blur takes from the smaller circles:
/// [`blur_loss`]) and that its ellipse has the shape the map predicts, but for the stretch one
/// motion blur gives all the circles. Returns the largest size deviation as a fraction of its
/// tolerance.
fn sizes_and_shapes(h: &Hypothesis, hom: &[[f64; 3]; 3], cfg: &DetectorConfig) -> Option<f64> {
    let count = h.count();
    // A marker whose smallest circle would be under the smallest diameter considered is too
    // small to have been seen: specks in clutter, not a marker.
    let j = jacobian_h(hom, Role::BR.center());
    let det_j = j[0][0] * j[1][1] - j[0][1] * j[1][0];
    if !is_positive(det_j) || Role::BR.diameter() * det_j.sqrt() < cfg.min_diameter_px {
        return None;
    }
    // Sizes come from the darkness, which blur spreads without changing its sum: the area is
    // the darkness over the marker's ink contrast (the darkest circle's, as blur greys a
    // small circle's centre).
    let ink_m = h
        .circles
        .iter()
        .flatten()
        .map(|c| c.ink)
        .fold(f64::INFINITY, f64::min);
    let mut logs = [0.0; 4];
    let mut diam = [0.0; 4];
    let mut ells = [[0.0; 2]; 4];
    let mut nl = 0;
    for role in Role::ALL {
        let Some(c) = h.circles[role.index()] else {
            continue;
        };
        let j = jacobian_h(hom, role.center());
        let det_j = j[0][0] * j[1][1] - j[0][1] * j[1][0];
        if det_j <= 0.0 {
            return None; // mirrored or folded
        }
        let rho = role.diameter() / 2.0;
        let pred_area = PI * rho * rho * det_j;
        let area = c.darkness / (c.paper - ink_m).max(1.0);
        if !is_positive(area) {
            return None;
        }
        logs[nl] = (area / pred_area).ln();
        // Tolerances follow the size the map predicts, not the measured one, which a wrong
        // hypothesis may have found far too small.
        diam[nl] = 2.0 * (pred_area / PI).sqrt();
        // The circle's ellipse whitened by the map: a disc's is round.
        let m = congruence(&inv2(&j)?, c.cov);
        let trace = m[0] + m[1];
        if !is_positive(trace) || !is_positive(m[0] * m[1] - m[2] * m[2]) {
            return None;
        }
        ells[nl] = [(m[0] - m[1]) / trace, 2.0 * m[2] / trace];
        nl += 1;
    }
    // Each whitened ellipse is round, but for the stretch that one blur gives every circle:
    // motion blur stretches all of them along its direction, and a circle the more, the
    // smaller it is (here: in proportion to 1 / D^2). A circle is judged after taking out
    // the common stretch the other circles show (the least-squares fit of their ellipticities
    // to `g / D^2`), so that no circle explains its own shape; a phantom's blobs are out of
    // round in directions and amounts of their own, which no common stretch explains. Two
    // circles (the weakest case) get no such allowance and a stricter limit.
    let stretch = |d: f64| 1.0 / (d * d).max(1.0);
    // The limit on the axis ratio, `r0 + r1 / D`.
    let (r0, r1) = if count == 2 { (1.15, 2.0) } else { (1.5, 4.0) };
    let (mut num, mut den) = ([0.0; 2], 0.0);
    for (e, &d) in ells[..nl].iter().zip(&diam[..nl]) {
        let w = stretch(d);
        num = [num[0] + w * e[0], num[1] + w * e[1]];
        den += w * w;
    }
    for (e, &d) in ells[..nl].iter().zip(&diam[..nl]) {
        let w = stretch(d);
        let (others, rest) = ([num[0] - w * e[0], num[1] - w * e[1]], den - w * w);
        let g = if count > 2 && is_positive(rest) {
            [others[0] / rest, others[1] / rest]
        } else {
            [0.0; 2]
        };
        let left = norm([e[0] - g[0] * w, e[1] - g[1] * w]);
        // The axis ratio's limit as an ellipticity, (a^2 - b^2) / (a^2 + b^2).
        let ratio = r0 + r1 / d.max(1.0);
        if left > (ratio * ratio - 1.0) / (ratio * ratio + 1.0) {
            return None;
        }
    }
    let mean_log = logs[..nl].iter().sum::<f64>() / nl as f64;
    let loss = blur_loss(h, ink_m, &logs[..nl], &diam[..nl], mean_log);
    let mut size_dev: f64 = 0.0;
    for ((log, d), lost) in logs[..nl].iter().zip(&diam[..nl]).zip(loss) {
        // Log-area tolerance: 0.18 for measurement and perspective, plus a pixel of diameter
        // error (log area error 2/D per pixel, halved: errors are rarely a full pixel on
        // every circle).
        let allowed = 0.18 + 1.2 / d.max(1.0);
        let dev = (log - lost - mean_log).abs();
        if dev > allowed {
            return None;
        }
        size_dev = size_dev.max(dev / allowed);
    }
    Some(size_dev)
}

/// A circle whose contrast is under this share of the darkest circle's has its centre
/// greyed: the marker is blurred by more than that circle's size.
const GREYED_DEPTH: f64 = 0.85;

/// What blur takes from each circle's log area, to be taken out before the size test: the
/// least-squares fit of the four circles' log areas (`logs`, about their mean `mean_log`) to
/// a common loss in proportion to `1 / D` (`diam`: the diameters the map predicts), never a
/// gain; zero unless all four are seen and BR, the smallest, is greyed (by [`GREYED_DEPTH`]
/// against the darkest ink `ink_m`).
///
/// Blur and defocus spread a circle's darkness past the window that measures it, and lose
/// the more of it the smaller the circle: the lost ring is the circle's outline times the
/// spread, a share of its area in proportion to `1 / D`. Sharp circles (a polka-dot print's,
/// a lattice's) keep their full contrast and get no such allowance.
fn blur_loss(h: &Hypothesis, ink_m: f64, logs: &[f64], diam: &[f64], mean_log: f64) -> [f64; 4] {
    let mut loss = [0.0; 4];
    if logs.len() != 4 || diam.len() != 4 {
        return loss;
    }
    // Blur greys a circle's centre once it is longer than the circle is wide: BR, the
    // smallest, first and most.
    let greyed = h.circles[Role::BR.index()]
        .is_some_and(|c| c.paper - c.ink < GREYED_DEPTH * (c.paper - ink_m));
    if !greyed {
        return loss;
    }
    let x = [0, 1, 2, 3].map(|k| 1.0 / diam[k].max(1.0));
    let mean_x = x.iter().sum::<f64>() / 4.0;
    let (mut sxy, mut sxx) = (0.0, 0.0);
    for (xi, yi) in x.iter().zip(logs) {
        sxy += (xi - mean_x) * (yi - mean_log);
        sxx += (xi - mean_x) * (xi - mean_x);
    }
    if !is_positive(sxx) {
        return loss;
    }
    let slope = (sxy / sxx).min(0.0);
    for (l, xi) in loss.iter_mut().zip(x) {
        *l = slope * (xi - mean_x);
    }
    loss
}

/// The four-corner test: the affine residual of the four centres stays small (perspective
/// bends a square only so much).
fn four_corner_test(h: &Hypothesis) -> Option<()> {
    let aff = fit_affine_roles(h)?;
    let inv = aff.inv_linear()?;
    for role in Role::ALL {
        let c = h.circles[role.index()]?;
        let e = norm(mul2(&inv, sub(c.center, aff.apply(role.center()))));
        if e > 0.6 {
            return None;
        }
    }
    Some(())
}

/// The marker's ink must stand out from its paper, its paper points must be bright (the 13
/// fixed points, then the dense `grid`, which also sees where the paper ends), the paper
/// must be plain ([`plain_paper`]), and where the image edge hides circles the paper must
/// reach that edge. Returns the bright fraction of the grid.
fn paper_evidence(
    img: &GrayView<'_>,
    hom: &[[f64; 3]; 3],
    h: &Hypothesis,
    edge: &EdgeView,
    grid: &mut PaperGrid,
) -> Option<f64> {
    let count = h.count();
    let rel = h
        .circles
        .iter()
        .flatten()
        .map(|c| (c.paper - c.ink) / c.paper.max(1.0) / count as f64)
        .sum::<f64>();
    let strong = count > 2 || edge.partly_seen > 0;
    if rel < if strong { 0.35 } else { 0.45 } {
        return None;
    }
    let need = if strong { 0.8 } else { 0.97 };
    let (seen, bright) = paper_check(h, &PAPER_POINTS, |_, p| sample_mapped(img, hom, p))?;
    if seen < 4 || (bright as f64) < need * seen as f64 {
        return None;
    }
    let levels = &mut grid.levels;
    levels.clear();
    levels.extend(
        grid.points
            .iter()
            .map(|&p| sample_mapped(img, hom, p).unwrap_or(f64::NAN)),
    );
    let (grid_seen, grid_bright) = paper_check(h, &grid.points, |i, _| {
        Some(levels[i]).filter(|v| !v.is_nan())
    })?;
    let need = if count == 2 { 0.97 } else { 0.85 };
    if grid_seen < 20 || (grid_bright as f64) < need * grid_seen as f64 {
        return None;
    }
    plain_paper(h, grid)?;
    // Circles hidden by the image edge: the paper must reach that edge, all the way from
    // every seen circle towards them, and along the edge itself.
    if edge.cut.iter().any(|&c| c) {
        let (seen, bright) = paper_along_border(img, hom, h)?;
        if seen > 0 && (bright as f64) < 0.9 * seen as f64 {
            return None;
        }
    }
    for to in Role::ALL.iter().filter(|r| edge.cut[r.index()]) {
        for from in Role::ALL.iter().filter(|r| h.circles[r.index()].is_some()) {
            let (seen, bright) = paper_on_segment(img, hom, h, *from, *to)?;
            if seen > 0 && (bright as f64) < 0.9 * seen as f64 {
                return None;
            }
        }
    }
    Some(grid_bright as f64 / grid_seen as f64)
}

/// Step, marker units, of the dense grid of paper points.
const PAPER_STEP: f64 = 0.4;

/// Most the median level difference between neighbouring paper points may be, as a
/// fraction of the circles' contrast (paper minus ink). On the confident four-circle views
/// of true markers it stays under 0.055 (`follower generalize --seed 79`: 464, blur,
/// noise, JPEG, shadows and dark frames included) and 0.065 (eval-dev: 114); behind 17 of
/// seed 77's 20 foliage phantoms, the roughest hypothesis that passed measured over 0.12.
/// No setting was chosen on the default seed.
const MAX_PAPER_ROUGHNESS: f64 = 0.12;

/// The marker's paper is plain: neighbouring paper points differ by little next to the
/// circles' contrast (texture, foliage, a printed pattern between four dark blobs do not).
/// A shadow's edge, a gradient and noise move few neighbours' difference far: the median
/// is kept. Judges the levels [`paper_evidence`] left in `grid.levels`: the median is at
/// most the limit exactly when more than half the differences are, which one pass counts
/// (no sort).
fn plain_paper(h: &Hypothesis, grid: &PaperGrid) -> Option<()> {
    let (ink, paper) = levels(h);
    let limit = MAX_PAPER_ROUGHNESS * (paper - ink).max(1.0);
    let (mut n, mut within) = (0usize, 0usize);
    for &(a, b) in &grid.pairs {
        let d = (grid.levels[a as usize] - grid.levels[b as usize]).abs();
        if d.is_finite() {
            n += 1;
            within += usize::from(d <= limit);
        }
    }
    // Too little paper in view to judge: the other tests still do.
    (n < 10 || within > n / 2).then_some(())
}

/// With four circles the map is a homography, and perspective moves each ellipse's centre
/// off the image of its circle's centre: takes that offset out of the measured centres and
/// refits (twice: the offset depends on the map a little). Returns the refitted map; the
/// circles' centres become the images of the circles' centres.
fn correct_perspective(h: &mut Hypothesis, mut hom: [[f64; 3]; 3]) -> Option<[[f64; 3]; 3]> {
    let offset = |hom: &[[f64; 3]; 3], role: Role| -> Option<P2> {
        let e = projected_circle_center(hom, role.center(), role.diameter() / 2.0)?;
        Some(sub(e, apply_h(hom, role.center())))
    };
    for _ in 0..2 {
        let mut dst = [[0.0; 2]; 4];
        for role in Role::ALL {
            let c = h.circles[role.index()]?;
            dst[role.index()] = sub(c.center, offset(&hom, role)?);
        }
        hom = fit_homography4(&Role::ALL.map(|r| r.center()), &dst)?;
    }
    for role in Role::ALL {
        let o = offset(&hom, role)?;
        if let Some(c) = h.circles[role.index()].as_mut() {
            c.center = sub(c.center, o);
        }
    }
    Some(hom)
}

/// The detection of a verified hypothesis.
fn into_detection(h: &Hypothesis, hom: [[f64; 3]; 3], paper_frac: f64, size_dev: f64) -> Detection {
    let count = h.count();
    let mut rss = 0.0;
    let mut circles = [None; 4];
    for role in Role::ALL {
        if let Some(c) = h.circles[role.index()] {
            let d = sub(c.center, apply_h(&hom, role.center()));
            rss += d[0] * d[0] + d[1] * d[1];
            circles[role.index()] = Some(CircleObservation {
                role,
                center: c.center,
                diameter_px: c.diameter(),
                major_px: c.major,
                minor_px: c.minor,
                angle_rad: c.angle,
            });
        }
    }
    Detection {
        circles,
        center_px: apply_h(&hom, crate::marker::MARKER_CENTER),
        homography: hom,
        fit: match count {
            4 => Fit::FourCircles,
            3 => Fit::ThreeCircles,
            _ => Fit::TwoCircles,
        },
        confidence: (count as f64 / 4.0) * paper_frac * (1.0 - 0.5 * size_dev),
        residual_px: (rss / count as f64).sqrt(),
    }
}

/// The affine map from marker units to the image fixed by circle `ci` (role `large`), whose
/// ellipse gives the map up to a rotation, and circle `cj` (role `small`), whose direction
/// gives the rotation. `wi` and `si` are `ci.cov^(-1/2)` and `ci.cov^(1/2)`.
fn pair_affine(
    ci: &Candidate,
    cj: &Candidate,
    large: Role,
    small: Role,
    wi: &M2,
    si: &M2,
) -> Affine {
    let rho = large.diameter() / 2.0;
    let du = sub(small.center(), large.center());
    let w = mul2(wi, sub(cj.center, ci.center));
    let rot = w[1].atan2(w[0]) - du[1].atan2(du[0]);
    let (c, s) = (rot.cos(), rot.sin());
    let r = [[c, -s], [s, c]];
    // A disc of radius rho (covariance rho^2/4) maps to cov = A (rho^2/4) A^T, so
    // A = (2 / rho) cov^(1/2) R.
    let k = 2.0 / rho;
    let mut a = [[0.0; 2]; 2];
    for (srow, arow) in si.iter().zip(a.iter_mut()) {
        for (col, v) in arow.iter_mut().enumerate() {
            *v = k * (srow[0] * r[0][col] + srow[1] * r[1][col]);
        }
    }
    let au = mul2(&a, large.center());
    Affine {
        a,
        t: [ci.center[0] - au[0], ci.center[1] - au[1]],
    }
}

/// Counts the paper points (marker units) that fall in the image and those that are bright;
/// `level_at(i, point)` is the grey level of the `i`-th point, `None` out of view. `None` if
/// the hypothesis has no circle.
fn paper_check(
    h: &Hypothesis,
    points: &[[f64; 2]],
    mut level_at: impl FnMut(usize, [f64; 2]) -> Option<f64>,
) -> Option<(usize, usize)> {
    // Bright means above 60% of the way from the nearest seen circle's ink to its paper.
    // When the circles' paper levels differ much (a shadow across the marker, which darkens
    // the paper round some circles only), the darkest circle's levels judge every point: a
    // point on the shadowed side must not be judged by a lit circle.
    let circles = || h.circles.iter().flatten();
    let lowest = circles().map(bright_level).fold(f64::INFINITY, f64::min);
    let (pmin, pmax) = circles().fold((f64::INFINITY, 0.0f64), |(a, b), c| {
        (a.min(c.paper), b.max(c.paper))
    });
    if !lowest.is_finite() {
        return None;
    }
    let shadowed = pmax > 1.3 * pmin;
    let (mut seen, mut bright) = (0, 0);
    for (i, &p) in points.iter().enumerate() {
        let Some(v) = level_at(i, p) else {
            continue;
        };
        let level = if shadowed {
            lowest
        } else {
            bright_level(&h.nearest(p)?)
        };
        seen += 1;
        if v > level {
            bright += 1;
        }
    }
    Some((seen, bright))
}

/// Samples the paper on the segment from circle `from` to circle `to` (marker units), away
/// from every circle, as far as the image shows it: (points in view, bright points).
fn paper_on_segment(
    img: &GrayView<'_>,
    hom: &[[f64; 3]; 3],
    h: &Hypothesis,
    from: Role,
    to: Role,
) -> Option<(usize, usize)> {
    let c = h.circles[from.index()]?;
    let (a, b) = (from.center(), to.center());
    let (mut seen, mut bright) = (0, 0);
    const STEPS: usize = 40;
    for k in 0..=STEPS {
        let t = k as f64 / STEPS as f64;
        let p = [a[0] + t * (b[0] - a[0]), a[1] + t * (b[1] - a[1])];
        if !clear_of_circles(p, PAPER_CLEARANCE) {
            continue;
        }
        let Some(v) = sample_mapped(img, hom, p) else {
            break; // past the image edge
        };
        seen += 1;
        if v > bright_level(&c) {
            bright += 1;
        }
    }
    Some((seen, bright))
}

/// Samples the image's border rows and columns (one pixel in) where the marker's paper
/// should be: inside the white square, clear of every circle. (points there, bright points).
fn paper_along_border(
    img: &GrayView<'_>,
    hom: &[[f64; 3]; 3],
    h: &Hypothesis,
) -> Option<(usize, usize)> {
    let inv = crate::geometry::invert3(hom)?;
    let (w, hgt) = (img.width() as f64, img.height() as f64);
    let (mut seen, mut bright) = (0, 0);
    let mut visit = |x: f64, y: f64| -> Option<()> {
        let u = apply_h(&inv, [x, y]);
        if !(u[0] >= 0.2 && u[0] <= 7.8 && u[1] >= 0.2 && u[1] <= 7.8) {
            return Some(());
        }
        if !clear_of_circles(u, PAPER_CLEARANCE) {
            return Some(());
        }
        let v = img.sample(x, y)?;
        seen += 1;
        if v > bright_level(&h.nearest(u)?) {
            bright += 1;
        }
        Some(())
    };
    let mut x = 1.0;
    while x < w - 1.0 {
        visit(x, 1.0)?;
        visit(x, hgt - 2.0)?;
        x += 2.0;
    }
    let mut y = 1.0;
    while y < hgt - 1.0 {
        visit(1.0, y)?;
        visit(w - 2.0, y)?;
        y += 2.0;
    }
    Some((seen, bright))
}

/// How dark, at the least, as a fraction of the full ink contrast, the centre of the missing
/// circle `role` is expected to be: the smallest seen circle's fraction, scaled by the size
/// ratio when the missing circle is smaller (a circle's centre greys as blur grows past its
/// size).
fn expected_depth(h: &Hypothesis, role: Role) -> f64 {
    let ink = h.seen().map(|(_, c)| c.ink).fold(f64::INFINITY, f64::min);
    let Some((small_role, small)) = h
        .seen()
        .min_by(|a, b| a.0.diameter().total_cmp(&b.0.diameter()))
    else {
        return 1.0;
    };
    let full = small.paper - ink;
    if !is_positive(full) {
        return 1.0;
    }
    // A centre stays at full depth while the blur is shorter than the circle: a seen circle
    // at full depth bounds the blur by its own size, and a smaller circle may be greyed by
    // up to their size ratio.
    let depth = ((small.paper - small.ink) / full).clamp(0.0, 1.0);
    let scale = (role.diameter() / small_role.diameter()).min(1.0);
    (depth * scale).clamp(0.3, 1.0)
}

/// Mean ink and paper levels of a hypothesis' circles.
fn levels(h: &Hypothesis) -> (f64, f64) {
    let (mut ink, mut paper, mut n) = (0.0, 0.0, 0.0);
    for c in h.circles.iter().flatten() {
        ink += c.ink;
        paper += c.paper;
        n += 1.0;
    }
    (ink / n, paper / n)
}

/// Least-squares affine map from the roles' marker centres to the circles' image centres.
fn fit_affine_roles(h: &Hypothesis) -> Option<Affine> {
    let (src, dst, n) = h.correspondences();
    fit_affine(&src[..n], &dst[..n])
}

/// The homography of four circles, or the affine map as a homography.
fn final_map(h: &Hypothesis, aff: &Affine) -> Option<[[f64; 3]; 3]> {
    match h.correspondences() {
        (src, dst, 4) => fit_homography4(&src, &dst),
        _ => Some(aff.to_homography()),
    }
}

#[cfg(test)]
mod tests {
    use follower_scene::{GrayImage, Target};

    use crate::marker::{Role, CIRCLES};
    use crate::testutil::{marker, Sheet};
    use crate::{Detector, DetectorConfig, Fit};

    /// A disc of radius 8 px (ink 40 on paper 200) smeared 14 px along x: the refinement's
    /// window (1.25 times the radius) and its paper ring miss part of the smear, so its
    /// darkness over the contrast comes out short of the disc's area; the two-circle check's
    /// wide window (0.6 units past the edge, paper 0.7 units out) gets the area back within
    /// 4 %. The area is the drawn disc's, pi 8^2.
    #[test]
    fn the_wide_window_finds_a_smeared_circles_darkness() {
        use crate::filter::{refine, WINDOW_SCALE};
        use crate::GrayView;
        let (w, h, r, blur) = (96usize, 80usize, 8.0f64, 14.0f64);
        let c = [48.0, 40.0];
        let px: Vec<u8> = (0..w * h)
            .map(|i| {
                let (x, y) = ((i % w) as f64, (i / w) as f64);
                // The share of a 14 px segment along x (60 samples) inside the disc.
                let inside = (0..60)
                    .filter(|k| {
                        let dx = x + (f64::from(*k) + 0.5) / 60.0 * blur - blur / 2.0 - c[0];
                        dx * dx + (y - c[1]) * (y - c[1]) <= r * r
                    })
                    .count() as f64
                    / 60.0;
                (200.0 - 160.0 * inside).round() as u8
            })
            .collect();
        let img = GrayView::new(&px, w, h).unwrap();
        // The map that puts BL (diameter 2 units) at `c` with a radius of 8 px.
        let unit = r / (Role::BL.diameter() / 2.0);
        let b = Role::BL.center();
        let hom = [
            [unit, 0.0, c[0] - unit * b[0]],
            [0.0, unit, c[1] - unit * b[1]],
            [0.0, 0.0, 1.0],
        ];
        let area = std::f64::consts::PI * r * r;
        // As the candidate was first measured: its own window and a paper level in the smear.
        let first = refine(&img, c, (r, r, 0.0), (40.0, 190.0), WINDOW_SCALE).unwrap();
        let first_area = first.darkness / (190.0 - 40.0);
        assert!(first_area < 0.93 * area, "{first_area} of {area}");
        let wide = super::wide_darkness(&img, &hom, Role::BL, &first, 40.0).unwrap();
        assert!((wide / area - 1.0).abs() < 0.04, "{wide} of {area}");
    }

    #[test]
    fn nearest_is_the_first_of_the_nearest_seen_circles() {
        // Every subset of the circles seen, points on a fine grid over the marker and past it
        // (many exactly as near two centres as each other): the circle `min_by` over the
        // distances picks, the first of equals.
        let (full, _) = stretched(|_| [0.0; 3]);
        for mask in 0u32..16 {
            let mut h = super::Hypothesis {
                circles: [None; 4],
                taken: [None; 4],
            };
            for role in Role::ALL {
                if mask >> role.index() & 1 == 1 {
                    h.circles[role.index()] = full.circles[role.index()];
                }
            }
            for i in -10..=30 {
                for j in -10..=30 {
                    let p = [f64::from(i) * 0.5 - 1.0, f64::from(j) * 0.5 - 1.0];
                    let want = h
                        .seen()
                        .min_by(|a, b| {
                            super::norm(super::sub(p, a.0.center()))
                                .total_cmp(&super::norm(super::sub(p, b.0.center())))
                        })
                        .map(|(_, c)| c);
                    assert_eq!(h.nearest(p), want, "mask {mask:04b}, {p:?}");
                }
            }
        }
    }

    fn detect(img: &GrayImage) -> Option<crate::Detection> {
        Detector::new(DetectorConfig::default())
            .ok()?
            .detect(&img.view())
    }

    /// A four-circle hypothesis at 10 px a unit, each circle a disc of its size whose
    /// covariance gains `stretch(role)` (xx, yy, xy, px^2), with its darkness a disc's.
    fn stretched(stretch: impl Fn(Role) -> [f64; 3]) -> (super::Hypothesis, [[f64; 3]; 3]) {
        let hom = [[10.0, 0.0, 100.0], [0.0, 10.0, 100.0], [0.0, 0.0, 1.0]];
        let mut h = super::Hypothesis {
            circles: [None; 4],
            taken: [None; 4],
        };
        for role in Role::ALL {
            let r = 5.0 * role.diameter();
            let b = stretch(role);
            let cov = [r * r / 4.0 + b[0], r * r / 4.0 + b[1], b[2]];
            let (l1, l2, angle) = crate::geometry::eig_sym2(cov);
            let c = role.center();
            h.circles[role.index()] = Some(crate::filter::Candidate {
                center: [100.0 + 10.0 * c[0], 100.0 + 10.0 * c[1]],
                cov,
                area: std::f64::consts::PI * r * r,
                major: 4.0 * l1.sqrt(),
                minor: 4.0 * l2.sqrt(),
                angle,
                ink: 20.0,
                paper: 220.0,
                darkness: std::f64::consts::PI * r * r * 200.0,
                refined: true,
            });
        }
        (h, hom)
    }

    #[test]
    fn the_stretch_of_one_blur_is_taken_out_of_the_shape_test() {
        let cfg = DetectorConfig::default();
        let shapes = |stretch: &dyn Fn(Role) -> [f64; 3]| {
            let (h, hom) = stretched(stretch);
            super::sizes_and_shapes(&h, &hom, &cfg).is_some()
        };
        // Round circles pass.
        assert!(shapes(&|_| [0.0; 3]));
        // One blur along x adds the same 36 px^2 to every circle: BR (15 px) comes out 1.89
        // times as long as wide, over the 1.77 a lone circle of its size may be; the others'
        // stretch (TL 1.28, TR 1.39, BL 1.56 along the same axis) explains it.
        assert!(shapes(&|_| [36.0, 0.0, 0.0]));
        // BR alone so stretched, the others round: no blur explains it.
        assert!(!shapes(&|r| if r == Role::BR {
            [36.0, 0.0, 0.0]
        } else {
            [0.0; 3]
        }));
        // BR stretched across the others' blur (1.56 times, which a lone circle may be):
        // refused, as no one blur stretches circles two ways.
        assert!(!shapes(&|r| if r == Role::BR {
            [0.0, 20.0, 0.0]
        } else {
            [36.0, 0.0, 0.0]
        }));
        // The same BR among round circles: as out of round as a lone circle may be.
        assert!(shapes(&|r| if r == Role::BR {
            [0.0, 20.0, 0.0]
        } else {
            [0.0; 3]
        }));
    }

    #[test]
    fn the_darkness_blur_takes_from_small_circles_is_taken_out_of_the_size_test() {
        let cfg = DetectorConfig::default();
        // At 10 px a unit the diameters are TL 30, TR 25, BR 15 and BL 20 px. Each circle's
        // darkness is a disc's times exp(k / D): k = -18 is what a blur that loses a ring in
        // proportion to the outline leaves (TL 55 %, BR 30 %), so BR's log area lies 0.35
        // below the four's mean, over the 0.18 + 1.2 / 15 = 0.26 a circle of its size may.
        let sizes = |k: f64, br_ink: f64| {
            let (mut h, hom) = stretched(|_| [0.0; 3]);
            for role in Role::ALL {
                if let Some(c) = h.circles[role.index()].as_mut() {
                    c.darkness *= (k / (10.0 * role.diameter())).exp();
                    if role == Role::BR {
                        c.ink = br_ink;
                    }
                }
            }
            super::sizes_and_shapes(&h, &hom, &cfg).is_some()
        };
        // Full darkness passes, greyed or not.
        assert!(sizes(0.0, 20.0));
        assert!(sizes(0.0, 100.0));
        // The blur's loss, with BR's centre greyed to 60 % of the contrast: a blurred marker.
        assert!(sizes(-18.0, 100.0));
        // The same loss with every circle at full contrast: no blur greys them, no allowance.
        assert!(!sizes(-18.0, 20.0));
        // Small circles darker than their size, greyed or not: blur never adds darkness.
        assert!(!sizes(18.0, 100.0));
        assert!(!sizes(18.0, 20.0));
    }

    #[test]
    fn every_roll_assigns_every_role() {
        for roll in [0.0, 37.0, 90.0, 145.0, 180.0, -100.0, -30.0] {
            // 14 px per unit, centred at (160, 120): the marker centre (4, 4) lands there.
            let frame = Sheet::new(320, 240, 90)
                .turned(marker(), 14.0, [0.0, 0.0, roll])
                .render();
            let truth = frame.marker().expect("the marker's truth");
            let d = detect(&frame.image).unwrap_or_else(|| panic!("roll {roll}: not found"));
            assert_eq!(d.fit, Fit::FourCircles, "roll {roll}");
            for spec in CIRCLES {
                let seen = d
                    .circle(spec.role)
                    .unwrap_or_else(|| panic!("{:?}", spec.role));
                let want = truth.circles[spec.role.index()].center_px;
                let err = (seen.center[0] - want[0]).hypot(seen.center[1] - want[1]);
                assert!(err < 0.15, "roll {roll} {:?}: {err} px", spec.role);
                let d_true = 14.0 * spec.diameter;
                assert!(
                    (seen.diameter_px / d_true - 1.0).abs() < 0.05,
                    "roll {roll}"
                );
            }
            assert!((d.center_px[0] - 160.0).abs() < 0.1 && (d.center_px[1] - 120.0).abs() < 0.1);
        }
    }

    #[test]
    fn a_mirrored_marker_and_wrong_diameters_are_refused() {
        let mut swapped = [0.0; 4];
        for c in CIRCLES {
            swapped[c.role.index()] = match c.role {
                Role::TR => 1.5,
                Role::BR => 2.5,
                _ => c.diameter,
            };
        }
        for (name, target) in [
            ("mirrored", Target::mirrored_marker()),
            ("equal", Target::equal_square()),
            ("swapped", Target::ratios(&swapped)),
        ] {
            let m = marker();
            let target = target.with_margin(1.0).with_paper(m.paper).with_ink(m.ink);
            let img = Sheet::new(320, 240, 90)
                .turned(target, 14.0, [0.0, 0.0, 12.0])
                .image();
            let mut det = Detector::new(DetectorConfig::default()).expect("defaults validate");
            assert!(det.detect(&img.view()).is_none(), "{name} detected");
            // Refused by recognition: every disc was a candidate.
            assert_eq!(det.candidates().len(), 4, "{name}");
        }
    }

    /// The crowd test: dots like the circles in the band round the paper, away from the
    /// places a lattice would continue, are allowed up to six (a marker on a printed box
    /// has letters round it) and refuse the circles from seven on.
    #[test]
    fn a_crowd_of_dots_round_the_paper_refuses_the_circles() {
        // 8 px per unit, the marker's corner (its unit (0, 0)) at pixel (120, 80); its paper
        // reaches a unit beyond the square, the dots (2 units across) begin a unit beyond it.
        let (scale, origin) = (8.0, [120.0, 80.0]);
        let at = |u: [f64; 2]| [origin[0] + scale * u[0], origin[1] + scale * u[1]];
        let band = [
            [-2.0, 4.0],
            [10.0, 4.0],
            [4.0, -2.0],
            [4.0, 10.0],
            [-2.0, -2.0],
            [10.0, 10.0],
            [10.0, -2.0],
            [-2.0, 10.0],
        ];
        for (n, expect_found) in [(0, true), (6, true), (7, false), (8, false)] {
            let found = marker_among_dots((scale, origin), &band[..n]);
            assert_eq!(found.is_some(), expect_found, "{n} dots round the paper");
            if let Some(d) = found {
                let c = at([4.0, 4.0]);
                assert!((d.center_px[0] - c[0]).hypot(d.center_px[1] - c[1]) < 0.5);
            }
        }
    }

    /// The marker at `scale` px per unit, its corner (unit (0, 0)) at pixel `origin`, on a
    /// 360 x 260 sheet of paper 220 with dots of ink 20, 2 units across, at `dots` (marker
    /// units): what the detector finds.
    fn marker_among_dots(
        (scale, origin): (f64, [f64; 2]),
        dots: &[[f64; 2]],
    ) -> Option<crate::Detection> {
        let at = |u: [f64; 2]| [origin[0] + scale * u[0], origin[1] + scale * u[1]];
        let dots: Vec<_> = dots.iter().map(|&u| (at(u), 2.0 * scale)).collect();
        let img = Sheet::new(360, 260, 90)
            .paper([0.0, 0.0, 360.0, 260.0], 220, &dots, 20)
            .placed(marker(), scale, origin)
            .image();
        detect(&img)
    }

    /// The crowd test at the image edge: a marker whose band reaches out of the image (its
    /// corner 4 px from the left edge: the band's two left columns of cells, 28 of its 132,
    /// are outside, so the limit is ceil(6 x 104 / 132) = 5) is refused from six dots on,
    /// which a marker in full view keeps.
    #[test]
    fn a_crowd_at_the_image_edge_counts_for_the_band_in_view() {
        let (scale, origin) = (8.0, [4.0, 80.0]);
        let at = |u: [f64; 2]| [origin[0] + scale * u[0], origin[1] + scale * u[1]];
        // In the band's part in view, clear of the places a lattice would continue.
        let band = [
            [10.0, 4.0],
            [4.0, -2.0],
            [4.0, 10.0],
            [10.0, -2.0],
            [10.0, 10.0],
            [7.5, 10.0],
        ];
        for (n, expect_found) in [(0, true), (5, true), (6, false)] {
            let found = marker_among_dots((scale, origin), &band[..n]);
            assert_eq!(found.is_some(), expect_found, "{n} dots round the paper");
            if let Some(d) = found {
                assert_eq!(d.fit, Fit::FourCircles);
                let c = at([4.0, 4.0]);
                assert!((d.center_px[0] - c[0]).hypot(d.center_px[1] - c[1]) < 0.5);
            }
        }
    }

    /// The plain-paper test: the marker's paper given a texture of 4 px blocks, every one
    /// still brighter than the paper test's level (ink 20, paper 220: 140), is refused once
    /// the neighbouring points' median difference passes 0.12 of the contrast (24 levels);
    /// a faint one (noise, JPEG blocks) is not.
    #[test]
    fn textured_paper_refuses_the_circles() {
        let (scale, origin) = (10.0, [110.0, 70.0]);
        for (amplitude, expect_found) in [(0.0, true), (8.0, true), (50.0, false)] {
            let mut img = Sheet::new(320, 240, 90)
                .placed(marker(), scale, origin)
                .image();
            let mut rng = crate::testutil::XorShift(0x5eed_1234);
            let blocks: Vec<f64> = (0..80 * 60).map(|_| rng.unit() * 2.0 - 1.0).collect();
            for y in 0..img.height {
                for x in 0..img.width {
                    let u = [
                        (x as f64 - origin[0]) / scale,
                        (y as f64 - origin[1]) / scale,
                    ];
                    let v = &mut img.data[y * img.width + x];
                    if (0.0..8.0).contains(&u[0]) && (0.0..8.0).contains(&u[1]) && *v >= 200 {
                        let t = blocks[(y / 4) * 80 + x / 4] * amplitude;
                        *v = (f64::from(*v) + t).clamp(0.0, 255.0) as u8;
                    }
                }
            }
            let found = detect(&img);
            assert_eq!(
                found.is_some(),
                expect_found,
                "texture of +-{amplitude} levels"
            );
            if let Some(d) = found {
                assert_eq!(d.fit, Fit::FourCircles);
                let c = [origin[0] + 4.0 * scale, origin[1] + 4.0 * scale];
                assert!((d.center_px[0] - c[0]).hypot(d.center_px[1] - c[1]) < 0.5);
            }
        }
    }

    #[test]
    fn a_marker_cut_by_the_edge_is_found_by_two_circles() {
        // 14 px per unit, the marker's corner at (-56, 60): TL and BL outside the left edge,
        // TR and BR (35 and 21 px) remain, the centre (4, 4) at (0, 116).
        let img = Sheet::new(320, 240, 90)
            .placed(marker(), 14.0, [-56.0, 60.0])
            .image();
        let d = detect(&img).expect("cut marker found");
        assert_eq!(d.fit, Fit::TwoCircles);
        assert!(d.circle(Role::TR).is_some() && d.circle(Role::BR).is_some());
        assert!(d.center_px[0].hypot(d.center_px[1] - 116.0) < 1.0);
    }
}
