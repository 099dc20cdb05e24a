//! `follower detect`: one JSON line per frame on stdout, in input order.
//!
//! With `--track` the inputs are one video sequence: the tracker of the daemon follows the
//! marker from frame to frame, the detector searches the window the tracker suggests (the
//! whole frame when that fails), the previous pose breaks mirror-pose ties, and `found` is
//! true only for the frames the daemon would act on:
//!
//! - `"tracked": "detected"`: the detection the track took (started, confirmed or followed);
//! - `"tracked": "predicted"`: no detection the track took (none, or one it did not act on)
//!   while the track is fresh (seen within `tracking.lost_timeout_s`) and predicted inside
//!   the image: reported from the prediction, no circles;
//! - `"tracked": "tentative"`, `found: false`: a detection with no track to act on, not yet
//!   confident or confirmed (`tracking.start_confidence`, `tracking.confirm_detections`);
//! - `"tracked": "lost"`, `found: false`: nothing.
//!
//! A frame whose detection the tracker did not act on also carries `"ignored": true`. Frame
//! times come from the folder's `index.jsonl` when `follower record` wrote one, else from a
//! nominal 30 frames per second.

use std::time::Duration;

use follower_capture::files::load_gray;
use follower_control::{Outcome, TrackState, Tracker};
use follower_detector::GrayView;

use crate::cli::DetectArgs;
use crate::error::CliError;
use crate::inputs::{expand, FrameTimes, Input};
use crate::output::JsonLines;
use crate::report::{ErrorLine, FrameLine};
use follower_runtime::pipeline::{observation, Perception};

/// Frame interval assumed for `--track` when the frames carry no timestamps (the recordings'
/// own default: a 30 fps frame period).
pub const NOMINAL_INTERVAL: Duration = follower_capture::files::DEFAULT_FRAME_INTERVAL;

/// Runs `follower detect`.
pub fn run(args: &DetectArgs) -> Result<(), CliError> {
    let setup = args.detector.settings()?;
    let mut perception = Perception::new(&setup)?;
    let mut tracker = if args.detector.track {
        Some(Tracker::new(setup.tracking).map_err(CliError::usage)?)
    } else {
        None
    };
    let inputs = expand(&args.paths)?;
    let mut times = FrameTimes::new(NOMINAL_INTERVAL);
    let mut out = JsonLines::stdout();
    let mut warned = false;
    for (i, input) in inputs.iter().enumerate() {
        let name = input.frame_name();
        let path = match input {
            Input::File(path) => path,
            Input::Unlisted { error, .. } => {
                out.write(&ErrorLine::new(&name, error))?;
                continue;
            }
        };
        let frame = match load_gray(path) {
            Ok(frame) => frame,
            Err(e) => {
                out.write(&ErrorLine::new(&name, e))?;
                continue;
            }
        };
        let view = match GrayView::new(&frame.data, frame.width, frame.height) {
            Ok(view) => view,
            Err(e) => {
                out.write(&ErrorLine::new(&name, e))?;
                continue;
            }
        };
        setup.check_frame_size(frame.width, frame.height, &mut warned);
        let Some(tracker) = tracker.as_mut() else {
            let look = perception.look(&view, None)?;
            let seen = look.seen.as_ref().map(|s| (&s.detection, &s.estimate));
            out.write(&FrameLine::new(&name, seen, look.latency_us))?;
            continue;
        };
        // Only tracking needs the frame's time (and so its folder's index.jsonl).
        let t = times.time(path, i);
        let region = tracker.region(t, frame.width, frame.height);
        let look = perception.look(&view, region)?;
        let outcome = match &look.seen {
            Some(seen) => Some(tracker.observe(&observation(seen, t))),
            None => {
                tracker.miss();
                None
            }
        };
        if let (Some(seen), true) = (&look.seen, outcome.is_some_and(Outcome::accepted)) {
            let mut line = FrameLine::new(
                &name,
                Some((&seen.detection, &seen.estimate)),
                look.latency_us,
            );
            line.tracked = Some(TrackState::Detected.name());
            out.write(&line)?;
            continue;
        }
        let ignored = outcome.is_some();
        let predicted = tracker.estimate(t).filter(|e| {
            let [u, v] = e.center_px;
            (0.0..frame.width as f64).contains(&u) && (0.0..frame.height as f64).contains(&v)
        });
        let mut line = match predicted {
            Some(e) => FrameLine::predicted(&name, &e, look.latency_us),
            None => {
                let mut line = FrameLine::new(&name, None, look.latency_us);
                line.tracked = Some(match tracker.state(t) {
                    TrackState::Tentative => TrackState::Tentative.name(),
                    _ => TrackState::Lost.name(),
                });
                line
            }
        };
        line.ignored = ignored;
        out.write(&line)?;
    }
    out.flush()
}
