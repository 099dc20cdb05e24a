//! `follower train`: fits the SVM + k-NN circle classifier on candidates harvested from the
//! scene renderer and writes the model file (`follower_detector::classifier::model`).
//!
//! Positives are the candidates (of both backends) that lie on a visible circle of a rendered
//! marker, and those of marker-free renders that lie on a single dark dot the clutter drew
//! (`follower_scene::Scene::background_round_shapes`), labelled by size subclass (diameter
//! under 10, 10 to 20, 20 to 35, 35 px and over). Negatives are the other candidates of the
//! marker-free renders; candidates near the centre of a clutter ellipse or of a disc of a
//! black blob are left out (they may rightly look round). The renders vary pose (tilt to 60
//! degrees, any roll), clutter density, paper and ink, noise, gain, contrast, offset,
//! vignetting, sharpening, motion blur to 15 px, defocus, gradients and light spots. At most
//! `--per-class` samples of each label are kept (the k-NN stage searches them all). One
//! linear SVM per subclass and one for non-circles (one-vs-rest, linfa-svm with a linear
//! kernel; the weights are read back as the decision function's gradient) give the decision
//! vectors the k-NN votes on. Validation uses renders of the next seed; on them the
//! operating point is chosen: the most circle votes of `k` that still keep `--recall` of
//! the validation circles (or one vote, if none does), stored in the model. Printed:
//! training and validation accuracy of SVM + k-NN, of one combined circle / non-circle SVM,
//! and of SVM voting (the largest decision wins), as the thesis' Table 2.2, then the share
//! of circles kept and non-circles removed, and the training time. Deterministic: the same
//! arguments write the same bytes (the shipped model: the defaults, about 40 to 80 s on 2
//! shared cores).
//!
//! Training needs linfa-svm, which is heavy to build; it is behind the `train` feature, so the
//! daemon and the test builds do not carry it: `cargo run --release -p follower --features
//! train -- train` (the inference side, in the detector crate, needs none of it).

use std::path::PathBuf;

use clap::Args;

use crate::error::CliError;

#[cfg(feature = "train")]
mod fit;

/// `follower train`.
#[derive(Debug, Args)]
pub struct TrainArgs {
    /// Where to write the model.
    #[arg(
        long,
        value_name = "FILE",
        default_value = "config/circle-classifier.bin"
    )]
    pub out: PathBuf,
    /// Rendered scenes with the marker (as many marker-free ones are rendered too).
    #[arg(long, value_name = "N", default_value_t = 120, value_parser = clap::value_parser!(u32).range(4..=5000))]
    pub scenes: u32,
    /// Seed of the scenes (validation uses the next seeds).
    #[arg(long, value_name = "S", default_value_t = 7)]
    pub seed: u64,
    /// Neighbours voting in the k-NN stage.
    #[arg(long, value_name = "K", default_value_t = 5, value_parser = clap::value_parser!(u32).range(1..=15))]
    pub k: u32,
    /// Share of the validation circles the classifier must keep; the model's circle-vote
    /// threshold is the strictest that does.
    #[arg(long, value_name = "R", default_value_t = 0.995)]
    pub recall: f64,
    /// Training vectors kept per label (non-circle and each size subclass): the k-NN stage
    /// searches them all for every candidate, so fewer is faster.
    #[arg(long, value_name = "N", default_value_t = 120, value_parser = clap::value_parser!(u32).range(8..=100000))]
    pub per_class: u32,
}

/// Runs `follower train`.
pub fn run(args: &TrainArgs) -> Result<(), CliError> {
    if !(args.recall > 0.0 && args.recall <= 1.0) {
        return Err(CliError::usage(format!(
            "--recall must be in (0, 1], got {}",
            args.recall
        )));
    }
    #[cfg(feature = "train")]
    {
        fit::run(args)
    }
    #[cfg(not(feature = "train"))]
    {
        let _ = args;
        Err(CliError::usage(
            "this follower was built without training (the `train` feature, which brings \
             linfa-svm): cargo run --release -p follower --features train -- train",
        ))
    }
}
