//! The circle / non-circle classifier of the thesis (its Table 2.2): a candidate's patch,
//! resampled to [`PATCH`] x [`PATCH`] through the candidate's own ellipse (so a tilted circle
//! looks round) and normalised to zero mean and unit variance, plus three shape numbers, is
//! the feature vector; `t` linear SVMs (one per circle-size subclass and one for non-circles)
//! map it to a vector of `t` decision values; among its `k` nearest neighbours in the training
//! set's vectors (a kd-tree, [`kdtree`]), at least the model's `min_votes` circles make it a
//! circle (a majority in the thesis; `follower train` picks the count that keeps 99.5% of
//! its validation circles, so the stage drops non-circles without dropping real ones).
//!
//! In the detector it is asked lazily: recognition judges a candidate the first time it
//! would use it, and never uses a non-circle (see [`crate::recognize`]), which gives the
//! detections of filtering every candidate first at the cost of the few recognition reaches.
//!
//! Inference only: `follower train` fits the model and writes it ([`model`]). Classifying a
//! candidate allocates nothing (fixed-size arrays); the model is loaded once.

pub mod kdtree;
pub mod model;

use crate::filter::Candidate;
use crate::GrayView;
pub use model::{Model, ModelError};

/// Side of the resampled patch, samples.
pub const PATCH: usize = 7;
/// Length of a feature vector: the patch, then the axis ratio, the relative contrast and
/// the log2 of the diameter over 64.
pub const FEATURES: usize = PATCH * PATCH + 3;
/// Half-side of the patch, in units of the candidate's semi-axes.
pub const PATCH_SCALE: f64 = 1.6;
/// Most SVMs a model may hold.
pub const MAX_SVMS: usize = 8;
/// Most neighbours a model may vote with.
pub const MAX_K: usize = 15;

/// The feature vector of candidate `c` in `img`, or `None` when its patch leaves the image.
///
/// The patch is the image of a square under an affine map, so it lies inside the image when
/// its four corners do; the samples are then read without further checks, in `f32`, on the
/// grid's rows and columns stepped from one corner (measured: `benches/classifier.rs`).
pub fn features(img: &GrayView<'_>, c: &Candidate, out: &mut [f32; FEATURES]) -> Option<()> {
    let (a, b) = (0.5 * c.major * PATCH_SCALE, 0.5 * c.minor * PATCH_SCALE);
    if !(a.is_finite() && b.is_finite() && b > 0.0 && c.center.iter().all(|v| v.is_finite())) {
        return None;
    }
    let (sn, cs) = c.angle.sin_cos();
    let (u, v) = ([a * cs, a * sn], [-b * sn, b * cs]);
    let (w, h) = (img.width(), img.height());
    if w < 2 || h < 2 {
        return None;
    }
    let (wmax, hmax) = ((w - 1) as f64, (h - 1) as f64);
    for (s, t) in [(-1.0, -1.0), (1.0, -1.0), (-1.0, 1.0), (1.0, 1.0)] {
        let (x, y) = (
            c.center[0] + s * u[0] + t * v[0],
            c.center[1] + s * u[1] + t * v[1],
        );
        if !(x >= 0.0 && y >= 0.0 && x < wmax && y < hmax) {
            return None;
        }
    }
    let step = 2.0 / (PATCH - 1) as f64;
    let origin = [
        (c.center[0] - u[0] - v[0]) as f32,
        (c.center[1] - u[1] - v[1]) as f32,
    ];
    let di = [(step * u[0]) as f32, (step * u[1]) as f32];
    let dj = [(step * v[0]) as f32, (step * v[1]) as f32];
    let (xlast, ylast) = (w - 2, h - 2);
    let (mut sum, mut sum2) = (0.0f32, 0.0f32);
    for j in 0..PATCH {
        let (jf, row) = (j as f32, &mut out[j * PATCH..(j + 1) * PATCH]);
        let rx = origin[0] + jf * dj[0];
        let ry = origin[1] + jf * dj[1];
        for (i, o) in row.iter_mut().enumerate() {
            let (x, y) = (rx + i as f32 * di[0], ry + i as f32 * di[1]);
            // Inside by the corner test; the clamps only guard against rounding.
            let (x0, y0) = ((x as usize).min(xlast), (y as usize).min(ylast));
            let (fx, fy) = (x - x0 as f32, y - y0 as f32);
            let (r0, r1) = (&img.row(y0)[x0..x0 + 2], &img.row(y0 + 1)[x0..x0 + 2]);
            let top = f32::from(r0[0]) + fx * (f32::from(r0[1]) - f32::from(r0[0]));
            let bot = f32::from(r1[0]) + fx * (f32::from(r1[1]) - f32::from(r1[0]));
            let p = top + fy * (bot - top);
            *o = p;
            sum += p;
            sum2 += p * p;
        }
    }
    let n = (PATCH * PATCH) as f32;
    let mean = sum / n;
    let inv_sd = 1.0 / (sum2 / n - mean * mean).max(0.0).sqrt().max(1.0);
    for f in out.iter_mut().take(PATCH * PATCH) {
        *f = (*f - mean) * inv_sd;
    }
    let rel = if c.paper > 0.0 {
        (c.paper - c.ink) / c.paper
    } else {
        0.0
    };
    out[PATCH * PATCH] = (c.minor / c.major.max(1e-9)) as f32;
    out[PATCH * PATCH + 1] = rel as f32;
    out[PATCH * PATCH + 2] = ((c.diameter().max(1.0) / 64.0).log2()) as f32;
    Some(())
}

/// One linear SVM's decision value for `f`: `w` holds its [`FEATURES`] weights, then its
/// bias. Training (`follower train`) and inference share it, so the k-NN's training vectors
/// are the very numbers inference computes.
pub fn svm_decision(w: &[f32], f: &[f32; FEATURES]) -> f32 {
    let mut s = w[FEATURES];
    for (wi, fi) in w[..FEATURES].iter().zip(f.iter()) {
        s += wi * fi;
    }
    s
}

/// A loaded classifier: the model with its kd-tree built.
#[derive(Clone, Debug)]
pub struct Classifier {
    model: Model,
    tree: kdtree::KdTree,
}

impl Classifier {
    /// Builds the kd-tree of `model`'s training vectors.
    pub fn new(model: Model) -> Self {
        let tree = kdtree::KdTree::build(&model.vectors, model.svms);
        Self { model, tree }
    }

    /// The model.
    pub fn model(&self) -> &Model {
        &self.model
    }

    /// The SVMs' decision values for `f` (the first `svms` entries of `out`).
    pub fn decisions(&self, f: &[f32; FEATURES], out: &mut [f32; MAX_SVMS]) {
        let m = &self.model;
        for (w, o) in m.weights.chunks_exact(FEATURES + 1).zip(out.iter_mut()) {
            *o = svm_decision(w, f);
        }
    }

    /// Circle or not, by the k nearest training vectors to the decisions of `f`: at least
    /// the model's `min_votes` of them are circles.
    pub fn classify_features(&self, f: &[f32; FEATURES]) -> bool {
        self.circle_votes(f) >= self.model.min_votes
    }

    /// How many of the `k` nearest training vectors to the decisions of `f` are circles
    /// (`follower train` chooses the model's `min_votes` from these counts).
    pub fn circle_votes(&self, f: &[f32; FEATURES]) -> usize {
        let mut d = [0.0f32; MAX_SVMS];
        self.decisions(f, &mut d);
        let mut best = [(f32::INFINITY, 0u32); MAX_K];
        let k = self.model.k.min(MAX_K);
        self.tree.nearest(&d[..self.model.svms], &mut best[..k]);
        best[..k]
            .iter()
            .filter(|(dist, i)| dist.is_finite() && self.model.labels[*i as usize] != 0)
            .count()
    }

    /// Whether candidate `c` of `img` is a circle; a candidate whose patch leaves the image
    /// is kept (the classifier cannot judge it).
    pub fn is_circle(&self, img: &GrayView<'_>, c: &Candidate) -> bool {
        let mut f = [0.0f32; FEATURES];
        match features(img, c, &mut f) {
            Some(()) => self.classify_features(&f),
            None => true,
        }
    }
}
