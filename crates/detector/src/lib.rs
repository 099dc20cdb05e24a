//! # follower-detector
//!
//! Finds the four-circle marker of `follower` in an 8-bit grayscale frame. Pure and
//! synchronous: no I/O, no threads, and no allocation per frame once warm (every buffer lives
//! in the [`Detector`] and is reused).
//!
//! The pipeline, one module per stage:
//!
//! 1. [`threshold`]: dark pixels by a global Otsu threshold (the thesis' `seed` mode) or by a
//!    local per-tile threshold (default), packed one bit per pixel;
//! 2. [`morphology`]: 3x3 opening on the bit rows, which splits circles joined by blur;
//! 3. [`label`]: 8-connected components over pixel runs, accumulating each blob's area,
//!    bounding box and first and second moments in the same pass;
//! 4. [`filter`]: size, shape (bounding-box ratio or moment ellipse), black-circle and
//!    white-surround tests, and sub-pixel refinement on the grey levels (darkness-weighted
//!    centre, blur-proof darkness sum, ellipse at the circle's own midpoint threshold);
//! 5. [`recognize`]: pair hypotheses from the marker's pair table (docs/marker.md), prediction of the other
//!    circles through the fitted map, verification, chirality, role assignment.
//!
//! Beside them: [`geometry`] (the small fixed-size maps recognition fits), [`grid`] (the
//! candidates' centres bucketed, for recognition's searches near a point) and the output type
//! ([`Detection`]). The marker's geometry ([`marker`]), the input image ([`GrayView`]) and the
//! camera intrinsics ([`Intrinsics`]) come from `follower-core`, re-exported here. `docs/detector.md` explains the
//! method, the settings and the measured figures.
//!
//! ```
//! use follower_detector::{Detector, DetectorConfig, GrayView};
//! let mut detector = Detector::new(DetectorConfig::default()).unwrap();
//! let blank = vec![200u8; 64 * 48];
//! let frame = GrayView::new(&blank, 64, 48).unwrap();
//! assert!(detector.detect(&frame).is_none());
//! ```

#![warn(missing_docs)]

pub mod classifier;
pub mod config;
pub mod detection;
pub mod error;
pub mod filter;
pub mod geometry;
pub mod grid;
pub mod hough;
pub mod label;
pub mod morphology;
pub mod recognize;
pub mod threshold;

#[cfg(test)]
mod testutil;

pub use config::{Backend, ClassifierChoice, DetectorConfig, ShapeMode, ThresholdMode};
pub use detection::{CircleObservation, Detection, Fit};
pub use error::UnknownName;
// The shared vocabulary lives in `follower-core`; re-exported so that a user of the detector
// alone names one crate.
pub use follower_core::{image, marker, pinhole};
pub use follower_core::{ConfigIssue, GrayView, ImageError, Intrinsics, Role};

use filter::{Candidate, CandidateFilter};
use label::Labeler;
use recognize::Recognizer;
use threshold::BitImage;

/// Largest frame side, pixels, the detector works on; larger frames give no detection
/// (the moment sums are exact 64-bit integers up to this size).
pub const MAX_SIDE: usize = 16384;

/// Most candidates recognition considers in one frame: past it (a dot lattice, a perforated
/// panel: thousands of dark round blobs) only the largest are kept, since recognition's work
/// grows with the square of their number (the filter keeps them before refining, the Hough
/// backend's after). eval-dev's frames have at most 176 (docs/detector.md, "Worst case");
/// with [`recognize::MAX_HYPOTHESES`] this bounds a frame's time.
pub use filter::MAX_CANDIDATES;

/// Counts from the last frame, for diagnostics and benchmarks.
#[derive(Clone, Copy, Debug, Default, PartialEq)]
pub struct FrameStats {
    /// The global threshold used (Otsu mode) or the mean local threshold (adaptive mode).
    pub threshold: u8,
    /// Runs of dark pixels after the opening.
    pub runs: usize,
    /// Connected components found.
    pub blobs: usize,
    /// Blobs that passed the size and shape tests (before the cap of
    /// [`filter::MAX_GREY_TESTS`]; zero with the Hough backend).
    pub shaped: usize,
    /// Blobs that passed every candidate filter (Hough backend: the candidates it found),
    /// before the cap of [`MAX_CANDIDATES`].
    pub candidates: usize,
    /// Pair hypotheses recognition verified.
    pub hypotheses: usize,
    /// Candidates the classifier judged (recognition asks it about the ones it would use).
    pub judged: usize,
    /// Of them, judged non-circles (and not used).
    pub rejected: usize,
    /// Hough backend: edge points and centre peaks (zero with connected components).
    pub hough: hough::HoughStats,
}

/// The marker detector. Create once, call [`Detector::detect`] per frame: its buffers grow to
/// the largest frame seen and are then reused.
#[derive(Debug)]
pub struct Detector {
    config: DetectorConfig,
    thresholder: threshold::Thresholder,
    bits: BitImage,
    opened: BitImage,
    open_buf: morphology::OpenBuffers,
    labeler: Labeler,
    filter: CandidateFilter,
    candidates: Vec<Candidate>,
    recognizer: Recognizer,
    hough: hough::HoughFinder,
    classifier: Option<classifier::Classifier>,
    stats: FrameStats,
}

impl Detector {
    /// A detector with validated settings; the error is the first bad one
    /// ([`DetectorConfig::issues`] lists them all).
    pub fn new(config: DetectorConfig) -> Result<Self, ConfigIssue> {
        config.validate()?;
        Ok(Self {
            config,
            thresholder: threshold::Thresholder::default(),
            bits: BitImage::default(),
            opened: BitImage::default(),
            open_buf: morphology::OpenBuffers::default(),
            labeler: Labeler::default(),
            filter: CandidateFilter::new(&config),
            candidates: Vec::new(),
            recognizer: Recognizer::default(),
            hough: hough::HoughFinder::default(),
            classifier: None,
            stats: FrameStats::default(),
        })
    }

    /// Judges the candidates of every frame with `classifier` (the thesis' SVM + k-NN circle
    /// classifier): recognition uses none it calls a non-circle, and asks it only about the
    /// candidates it would use ([`Detector::verdicts`]); `None` turns it off.
    pub fn set_classifier(&mut self, classifier: Option<classifier::Classifier>) {
        self.classifier = classifier;
    }

    /// The settings in use.
    pub fn config(&self) -> &DetectorConfig {
        &self.config
    }

    /// Counts from the last call to [`Detector::detect`].
    pub fn stats(&self) -> FrameStats {
        self.stats
    }

    /// The circle candidates of the last frame (after every filter).
    pub fn candidates(&self) -> &[Candidate] {
        &self.candidates
    }

    /// Finds the marker in `frame`, or `None`. Never panics, whatever the size or content;
    /// frames smaller than 8 x 8 or with a side over [`MAX_SIDE`] give `None`.
    #[inline(never)] // a stage of its own in callgrind's counts (scripts/instructions.sh)
    pub fn detect(&mut self, frame: &GrayView<'_>) -> Option<Detection> {
        self.stats = FrameStats::default();
        self.candidates.clear();
        if frame.width() < 8 || frame.height() < 8 {
            return None;
        }
        if frame.width() > MAX_SIDE || frame.height() > MAX_SIDE {
            return None;
        }
        match self.config.backend {
            Backend::ConnectedComponents => self.cc_candidates(frame),
            Backend::Hough => {
                self.hough
                    .find(frame, &self.config, &self.filter, &mut self.candidates);
                self.stats.hough = self.hough.stats();
            }
        }
        self.stats.candidates = match self.config.backend {
            Backend::ConnectedComponents => self.filter.levelled_count(),
            Backend::Hough => self.candidates.len(),
        };
        if self.candidates.len() > MAX_CANDIDATES {
            // The time budget: recognition's work grows with the square of the candidates.
            // Keep the largest (recognition tries them first, largest first, anyway).
            self.candidates
                .select_nth_unstable_by(MAX_CANDIDATES, |a, b| b.area.total_cmp(&a.area));
            self.candidates.truncate(MAX_CANDIDATES);
        }
        let found = self.recognizer.recognize(
            frame,
            &self.candidates,
            &self.config,
            self.classifier.as_ref(),
        );
        self.stats.hypotheses = self.recognizer.hypotheses();
        let verdicts = self.recognizer.verdicts();
        self.stats.judged = verdicts.iter().filter(|v| v.is_some()).count();
        self.stats.rejected = verdicts.iter().filter(|v| **v == Some(false)).count();
        found
    }

    /// The classifier's verdict on each of [`Detector::candidates`] in the last frame:
    /// `None` where it was not judged (no classifier, or recognition did not need it).
    pub fn verdicts(&self) -> &[Option<bool>] {
        self.recognizer.verdicts()
    }

    /// Connected-component candidates: threshold, opening, labelling, filters.
    fn cc_candidates(&mut self, frame: &GrayView<'_>) {
        self.stats.threshold = self
            .thresholder
            .binarize(frame, &self.config, &mut self.bits);
        let bits = if self.config.opening {
            morphology::open3x3_with(&self.bits, &mut self.opened, &mut self.open_buf);
            &self.opened
        } else {
            &self.bits
        };
        self.labeler.label(bits);
        self.stats.runs = self.labeler.run_count();
        self.stats.blobs = self.labeler.blobs().len();
        let global = match self.config.threshold {
            ThresholdMode::Otsu => Some(self.stats.threshold),
            ThresholdMode::Adaptive => None,
        };
        self.filter
            .select(frame, self.labeler.blobs(), global, &mut self.candidates);
        self.stats.shaped = self.filter.shaped_count();
    }
}

#[cfg(test)]
mod budget_tests {
    use super::*;

    /// A lattice of 2,120 round dark dots (radius 3 px, every 12 px) on white: far more
    /// candidates than the budget allows.
    #[test]
    fn a_dot_lattice_is_cut_to_the_budget() {
        let (w, h) = (640, 480);
        let px: Vec<u8> = (0..w * h)
            .map(|i| {
                let (x, y) = ((i % w) as i64, (i / w) as i64);
                let (dx, dy) = ((x % 12) - 6, (y % 12) - 6);
                if dx * dx + dy * dy <= 9 {
                    20
                } else {
                    210
                }
            })
            .collect();
        let frame = GrayView::new(&px, w, h).unwrap();
        let mut d = Detector::new(DetectorConfig::default()).unwrap();
        let _ = d.detect(&frame);
        let s = d.stats();
        assert!(s.shaped > filter::MAX_GREY_TESTS, "{s:?}");
        // The grey-level tests stop once the cap's worth of candidates passed them.
        assert_eq!(s.candidates, MAX_CANDIDATES, "{s:?}");
        assert_eq!(d.candidates().len(), MAX_CANDIDATES);
        assert!(s.hypotheses <= recognize::MAX_HYPOTHESES, "{s:?}");
    }
}
