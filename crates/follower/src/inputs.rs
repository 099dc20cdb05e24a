//! The PATH arguments of `detect` and `bench`, expanded into frames in order, and the
//! frames' times when they are tracked as one sequence.

use std::collections::HashMap;
use std::path::{Path, PathBuf};
use std::time::Duration;

use follower_capture::files::{list_frames, read_index, IndexEntry};
use follower_capture::CaptureError;

use crate::error::CliError;

/// One frame to process, or an input that could not be listed (reported as its own
/// `"found": false` line so that the output still has one line per input).
#[derive(Debug)]
pub enum Input {
    /// An image file (it may still fail to decode).
    File(PathBuf),
    /// A path that could not be listed.
    Unlisted {
        /// The path as given.
        path: PathBuf,
        /// Why.
        error: CaptureError,
    },
}

impl Input {
    /// The `frame` value of this input's output line: the file name without folders.
    pub fn frame_name(&self) -> String {
        match self {
            Input::File(p) | Input::Unlisted { path: p, .. } => frame_name(p),
        }
    }
}

/// The file name of `path` without folders (the whole path if it has no file name).
pub fn frame_name(path: &Path) -> String {
    path.file_name().map_or_else(
        || path.display().to_string(),
        |n| n.to_string_lossy().into_owned(),
    )
}

/// Expands `paths` in argument order, each directory into its image files sorted by name.
/// Warnings (an empty directory) go to stderr. Fails with a usage error, listing every
/// reason, only if no path at all could be listed.
pub fn expand(paths: &[PathBuf]) -> Result<Vec<Input>, CliError> {
    let mut inputs = Vec::new();
    let mut listed = 0usize;
    for path in paths {
        match list_frames(path) {
            Ok(files) => {
                listed += 1;
                if files.is_empty() {
                    eprintln!("warning: no image files in {}", path.display());
                }
                inputs.extend(files.into_iter().map(Input::File));
            }
            Err(error) => inputs.push(Input::Unlisted {
                path: path.clone(),
                error,
            }),
        }
    }
    if listed == 0 {
        let mut lines: Vec<String> = inputs
            .iter()
            .filter_map(|i| match i {
                Input::Unlisted { error, .. } => Some(error.to_string()),
                Input::File(_) => None,
            })
            .collect();
        lines.push("none of the given paths could be read".to_string());
        return Err(CliError::Usage(lines));
    }
    Ok(inputs)
}

/// Frames per second assumed for tracked frames without a recorded timestamp (`detect
/// --track`, and `bench --track` unless `--fps` says).
pub const DEFAULT_FPS: u32 = 30;

/// The times of tracked input frames: a frame's recorded timestamp when its folder has an
/// `index.jsonl` entry for it (`follower record`, `follower render`), else its position in
/// the inputs times a nominal frame interval.
pub struct FrameTimes {
    interval: Duration,
    /// Per folder: its recording index by frame file name, once read (`None`: it has none).
    indexes: HashMap<PathBuf, Option<HashMap<String, IndexEntry>>>,
}

impl FrameTimes {
    /// Frame times with `interval` between frames that have no recorded timestamp.
    pub fn new(interval: Duration) -> Self {
        Self {
            interval,
            indexes: HashMap::new(),
        }
    }

    /// The time of the `i`-th input frame, at `path`.
    pub fn time(&mut self, path: &Path, i: usize) -> Duration {
        self.recorded(path)
            .unwrap_or_else(|| self.interval * u32::try_from(i).unwrap_or(u32::MAX))
    }

    /// The recorded timestamp of the frame at `path`, if its folder's index has one.
    pub fn recorded(&mut self, path: &Path) -> Option<Duration> {
        let dir = path.parent()?;
        let file = path.file_name().and_then(|f| f.to_str())?;
        let index = self
            .indexes
            .entry(dir.to_path_buf())
            .or_insert_with(|| read_index(dir).ok().flatten());
        index
            .as_ref()
            .and_then(|m| m.get(file))
            .map(|e| Duration::from_micros(e.t_us))
    }
}
