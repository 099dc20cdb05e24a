//! # follower-capture
//!
//! Frame sources for `follower`: every source delivers tightly packed 8-bit grayscale
//! [`Frame`]s, each with a sequence number and a timestamp, through one trait,
//! [`FrameSource`], and fails with one typed error, [`CaptureError`].
//!
//! | module | job |
//! |---|---|
//! | [`v4l2`] (cargo feature `v4l2`, on by default) | V4L2 devices (USB UVC webcams, the legacy Pi camera stack): mmap streaming, GREY/YUYV/NV12/YU12/MJPEG; device listing for `follower cameras` |
//! | [`picam`] | the Pi camera on current Raspberry Pi OS through `rpicam-vid --codec yuv420 -o -` |
//! | [`files`] | a directory of PNG/JPEG/PGM frames, with the timestamps of its `index.jsonl` |
//! | [`rawfile`] | a single-file raw grayscale recording with an index, for long sessions |
//! | [`record`] | writing any source to disk (a frame directory with `index.jsonl`, or a raw file) |
//! | [`pace`] | replaying a recording at its recorded timestamps or at a fixed rate |
//! | [`reconnect`] | reopening a source that vanished, with capped exponential backoff |
//! | [`latest`] | latest-frame-wins hand-off from a capture thread to a consumer |
//! | [`convert`] | camera pixel formats to grayscale |
//! | [`spec`] | `v4l:/dev/videoN`, `picam`, `frames:DIR` source names and opening them |
//!
//! Reading is allocation-free once started: [`FrameSource::read_into`] fills a frame the
//! consumer reuses, and [`latest::LatestFrame`] swaps buffers instead of copying or
//! allocating ([`FrameSource::next_frame`] is the allocating convenience). The exceptions are
//! decoders that allocate inside (PNG/JPEG files, MJPEG frames); see each module.
//!
//! ```no_run
//! use follower_capture::{files::DirSource, Frame, FrameSource};
//! let mut source = DirSource::open("samples/walk")?;
//! let mut frame = Frame::default();
//! loop {
//!     match source.read_into(&mut frame) {
//!         Ok(()) => println!("frame {} is {}x{}", frame.seq, frame.width, frame.height),
//!         Err(e) if e.is_end_of_stream() => break,
//!         Err(e) => return Err(e),
//!     }
//! }
//! # Ok::<(), follower_capture::CaptureError>(())
//! ```

pub mod convert;
mod error;
pub mod files;
pub mod latest;
pub mod pace;
pub mod picam;
pub mod rawfile;
pub mod reconnect;
pub mod record;
pub mod spec;
#[cfg(feature = "v4l2")]
pub mod v4l2;

use std::time::Duration;

pub use error::{CaptureError, RecordingProblem};

/// One 8-bit grayscale frame, row-major and tightly packed (`data.len() == width *
/// height`).
#[derive(Clone, Debug, Default, PartialEq, Eq)]
pub struct Frame {
    /// Width in pixels.
    pub width: usize,
    /// Height in pixels.
    pub height: usize,
    /// `width * height` luma bytes, row after row, no padding.
    pub data: Vec<u8>,
    /// Sequence number given by the source, counting from 0 (a live source skips the numbers
    /// of frames it dropped).
    pub seq: u64,
    /// Time of the frame relative to the source's start. Sources without a clock (files on
    /// disk without an index) derive it from `seq` and a nominal frame interval.
    pub timestamp: Duration,
    /// The camera's own JPEG of this frame when it came as MJPEG (exactly the bytes it sent,
    /// Huffman tables or not), else empty. The live view forwards it instead of encoding
    /// `data` again; the buffer is reused like `data`.
    pub jpeg: Vec<u8>,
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
            jpeg: Vec::new(),
        })
    }

    /// Sets the size to `width` x `height` and the buffer to `width * height` bytes. The
    /// buffer keeps its capacity, so this allocates only when the frame grows. Pixel values
    /// are left as they were (new bytes are 0). Callers check that `width * height` does not
    /// overflow.
    pub fn reshape(&mut self, width: usize, height: usize) {
        self.width = width;
        self.height = height;
        self.data.resize(width * height, 0);
    }
}

/// Anything that produces grayscale frames: cameras, child processes, recordings.
pub trait FrameSource {
    /// Reads the next frame into `frame`, reusing its buffer (no allocation once the buffer
    /// has the frame's size). On error `frame` may hold anything. A finite source that has
    /// run out returns [`CaptureError::EndOfStream`] (see [`CaptureError::is_end_of_stream`]).
    fn read_into(&mut self, frame: &mut Frame) -> Result<(), CaptureError>;

    /// The next frame in a new buffer (a convenience over [`FrameSource::read_into`]).
    fn next_frame(&mut self) -> Result<Frame, CaptureError> {
        let mut frame = Frame::default();
        self.read_into(&mut frame)?;
        Ok(frame)
    }

    /// Frames the source received but dropped so far (truncated, of the wrong size,
    /// undecodable).
    fn dropped_frames(&self) -> u64 {
        0
    }
}

impl<S: FrameSource + ?Sized> FrameSource for Box<S> {
    fn read_into(&mut self, frame: &mut Frame) -> Result<(), CaptureError> {
        (**self).read_into(frame)
    }

    fn next_frame(&mut self) -> Result<Frame, CaptureError> {
        (**self).next_frame()
    }

    fn dropped_frames(&self) -> u64 {
        (**self).dropped_frames()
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
    fn reshape_keeps_capacity() {
        let mut f = Frame::default();
        f.reshape(4, 4);
        assert_eq!(f.data.len(), 16);
        let cap = f.data.capacity();
        let ptr = f.data.as_ptr();
        f.reshape(2, 3);
        f.reshape(4, 4);
        assert_eq!((f.width, f.height, f.data.len()), (4, 4, 16));
        assert_eq!((f.data.capacity(), f.data.as_ptr()), (cap, ptr));
    }
}
