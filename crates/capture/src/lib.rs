//! # follower-capture
//!
//! Frame sources for `follower`: every source hands out owned, tightly packed 8-bit grayscale
//! [`Frame`]s through one trait, [`FrameSource`].
//!
//! What exists today is only what is real today:
//!
//! - [`files`]: recorded frames from disk. [`files::load_gray`] decodes one PNG, JPEG or
//!   PGM/PNM file to 8-bit grayscale (colour images are converted to luma),
//!   [`files::list_frames`] expands a file or a directory into its image files sorted by
//!   name, and [`files::DirSource`] serves such a list as a [`FrameSource`], optionally
//!   looping.
//!
//! **Not here yet:** V4L2 devices (USB UVC webcams, the legacy Pi camera stack), the Pi camera
//! through the libcamera tools' raw output, pixel-format conversion from camera formats, and
//! reconnection when a device vanishes all arrive with the later camera-capture issue. Nothing
//! in this crate talks to a camera yet.
//!
//! ```no_run
//! use follower_capture::{files::DirSource, FrameSource};
//! let mut source = DirSource::open("samples/walk")?;
//! loop {
//!     match source.next_frame() {
//!         Ok(frame) => println!("frame {} is {}x{}", frame.seq, frame.width, frame.height),
//!         Err(e) if e.is_end_of_stream() => break,
//!         Err(e) => return Err(e),
//!     }
//! }
//! # Ok::<(), follower_capture::CaptureError>(())
//! ```

pub mod files;

use std::path::PathBuf;
use std::time::Duration;

use thiserror::Error;

/// One owned 8-bit grayscale frame, row-major and tightly packed (`data.len() == width *
/// height`).
#[derive(Clone, Debug, PartialEq, Eq)]
pub struct Frame {
    /// Width in pixels.
    pub width: usize,
    /// Height in pixels.
    pub height: usize,
    /// `width * height` luma bytes, row after row, no padding.
    pub data: Vec<u8>,
    /// Sequence number given by the source, counting from 0.
    pub seq: u64,
    /// Time of the frame relative to the source's start. Sources without a clock (files on
    /// disk) derive it from `seq` and a nominal frame interval.
    pub timestamp: Duration,
}

impl Frame {
    /// A frame from packed luma bytes; `None` unless `data.len() == width * height`.
    pub fn new(
        width: usize,
        height: usize,
        data: Vec<u8>,
        seq: u64,
        timestamp: Duration,
    ) -> Option<Self> {
        (width.checked_mul(height) == Some(data.len())).then_some(Self {
            width,
            height,
            data,
            seq,
            timestamp,
        })
    }
}

/// Anything that produces frames: recorded files today, cameras later.
pub trait FrameSource {
    /// The next frame. A finite source that has run out returns
    /// [`CaptureError::EndOfStream`] (see [`CaptureError::is_end_of_stream`]).
    fn next_frame(&mut self) -> Result<Frame, CaptureError>;
}

impl<S: FrameSource + ?Sized> FrameSource for Box<S> {
    fn next_frame(&mut self) -> Result<Frame, CaptureError> {
        (**self).next_frame()
    }
}

/// Why a frame could not be had.
#[derive(Debug, Error)]
pub enum CaptureError {
    /// A file or directory could not be read.
    #[error("cannot read {}: {source}", path.display())]
    Io {
        /// The file or directory.
        path: PathBuf,
        /// The operating system's error.
        #[source]
        source: std::io::Error,
    },
    /// A file was read but is not a decodable PNG, JPEG or PNM image.
    #[error("cannot decode {}: {source}", path.display())]
    Decode {
        /// The file.
        path: PathBuf,
        /// The decoder's error.
        #[source]
        source: image::ImageError,
    },
    /// A source was given no frames at all (an empty directory, an empty list).
    #[error("no image frames in {}", path.display())]
    NoFrames {
        /// The file or directory that yielded nothing.
        path: PathBuf,
    },
    /// A finite source has handed out its last frame.
    #[error("end of stream after {frames} frames")]
    EndOfStream {
        /// How many frames the source produced.
        frames: u64,
    },
}

impl CaptureError {
    /// True for [`CaptureError::EndOfStream`]: the source ended normally.
    pub fn is_end_of_stream(&self) -> bool {
        matches!(self, CaptureError::EndOfStream { .. })
    }

    /// The file or directory the error is about, if any.
    pub fn path(&self) -> Option<&std::path::Path> {
        match self {
            CaptureError::Io { path, .. }
            | CaptureError::Decode { path, .. }
            | CaptureError::NoFrames { path } => Some(path),
            CaptureError::EndOfStream { .. } => None,
        }
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn frame_new_checks_the_buffer_length() {
        assert!(Frame::new(3, 2, vec![0; 6], 0, Duration::ZERO).is_some());
        assert!(Frame::new(3, 2, vec![0; 5], 0, Duration::ZERO).is_none());
        assert!(Frame::new(usize::MAX, 2, vec![], 0, Duration::ZERO).is_none());
    }

    #[test]
    fn errors_name_their_path() {
        let e = CaptureError::NoFrames {
            path: PathBuf::from("some/dir"),
        };
        assert_eq!(e.to_string(), "no image frames in some/dir");
        assert_eq!(e.path(), Some(std::path::Path::new("some/dir")));
        assert!(CaptureError::EndOfStream { frames: 3 }.is_end_of_stream());
    }
}
