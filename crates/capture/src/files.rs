//! Recorded frames from disk: PNG, JPEG and PGM/PNM files decoded to 8-bit grayscale.
//!
//! The format is recognised from the file's content, not its name. Colour images are
//! converted to luma (the `image` crate's Rec. 709 weights), 16-bit images are scaled to
//! 8 bits, and an alpha channel is dropped.
//!
//! [`DirSource`] replays a directory of frames sorted by name; a directory written by
//! `follower record` ([`crate::record`]) also holds [`INDEX_FILE`], whose recorded sequence
//! numbers and timestamps the replay keeps.

use std::collections::HashMap;
use std::fs;
use std::io::Cursor;
use std::path::{Path, PathBuf};
use std::time::Duration;

use crate::{CaptureError, Frame, FrameSource};

/// File extensions (lower case) that [`list_frames`] takes from a directory.
pub const IMAGE_EXTENSIONS: [&str; 7] = ["png", "jpg", "jpeg", "pgm", "pnm", "ppm", "pbm"];

/// Nominal frame interval that [`DirSource`] uses for timestamps by default (30 fps).
pub const DEFAULT_FRAME_INTERVAL: Duration = Duration::from_nanos(33_333_333);

/// Decodes the image file at `path` to an 8-bit grayscale [`Frame`] (`seq` 0, timestamp 0).
pub fn load_gray(path: impl AsRef<Path>) -> Result<Frame, CaptureError> {
    let path = path.as_ref();
    let bytes = fs::read(path).map_err(|source| CaptureError::Io {
        path: path.to_path_buf(),
        source,
    })?;
    decode_gray(&bytes, path)
}

/// Decodes an in-memory PNG, JPEG or PNM image to an 8-bit grayscale [`Frame`]; `path` only
/// names the data in errors.
pub fn decode_gray(bytes: &[u8], path: &Path) -> Result<Frame, CaptureError> {
    let decode_err = |source| CaptureError::Decode {
        path: path.to_path_buf(),
        source,
    };
    let reader = image::ImageReader::new(Cursor::new(bytes))
        .with_guessed_format()
        .map_err(|e| decode_err(image::ImageError::IoError(e)))?;
    if reader.format().is_none() {
        return Err(decode_err(image::ImageError::Unsupported(
            image::error::UnsupportedError::from_format_and_kind(
                image::error::ImageFormatHint::Unknown,
                image::error::UnsupportedErrorKind::Format(image::error::ImageFormatHint::Unknown),
            ),
        )));
    }
    let luma = reader.decode().map_err(decode_err)?.into_luma8();
    let (width, height) = (luma.width() as usize, luma.height() as usize);
    Ok(Frame {
        width,
        height,
        data: luma.into_raw(),
        seq: 0,
        timestamp: Duration::ZERO,
        jpeg: Vec::new(),
    })
}

/// True if `path`'s extension is one of [`IMAGE_EXTENSIONS`] (case-insensitive).
pub fn has_image_extension(path: &Path) -> bool {
    path.extension()
        .and_then(|e| e.to_str())
        .is_some_and(|e| IMAGE_EXTENSIONS.iter().any(|x| x.eq_ignore_ascii_case(e)))
}

/// Expands `path` into frame files: a file (or anything that is not a directory) is returned
/// as itself, whatever its name; a directory gives its regular files with an image extension
/// ([`IMAGE_EXTENSIONS`]), sorted by file name, not recursing into subdirectories. An empty
/// directory gives an empty list.
///
/// Fails with [`CaptureError::Io`] if `path` does not exist or the directory cannot be read.
pub fn list_frames(path: impl AsRef<Path>) -> Result<Vec<PathBuf>, CaptureError> {
    let path = path.as_ref();
    let io_err = |source| CaptureError::Io {
        path: path.to_path_buf(),
        source,
    };
    let meta = fs::metadata(path).map_err(io_err)?;
    if !meta.is_dir() {
        return Ok(vec![path.to_path_buf()]);
    }
    let mut files = Vec::new();
    for entry in fs::read_dir(path).map_err(io_err)? {
        let entry = entry.map_err(io_err)?;
        let file = entry.path();
        // Follow symlinks: a link to an image counts as an image.
        if has_image_extension(&file) && fs::metadata(&file).is_ok_and(|m| m.is_file()) {
            files.push(file);
        }
    }
    files.sort_by(|a, b| a.file_name().cmp(&b.file_name()));
    Ok(files)
}

/// Name of the timestamp index that `follower record` writes beside the frames.
pub const INDEX_FILE: &str = "index.jsonl";

/// One line of [`INDEX_FILE`]: `{"seq": 0, "t_us": 0, "file": "000000.pgm"}`.
#[derive(Clone, Debug, PartialEq, Eq, serde::Serialize, serde::Deserialize)]
pub struct IndexEntry {
    /// The frame's sequence number.
    pub seq: u64,
    /// The frame's timestamp, microseconds from the recording's start.
    pub t_us: u64,
    /// The frame's file name, without folders.
    pub file: String,
}

/// Reads `dir`'s [`INDEX_FILE`], if there is one, keyed by file name. Lines that are not
/// index entries (a half-written last line of a killed recorder) are skipped.
pub fn read_index(dir: &Path) -> Result<Option<HashMap<String, IndexEntry>>, CaptureError> {
    let path = dir.join(INDEX_FILE);
    let text = match fs::read_to_string(&path) {
        Ok(t) => t,
        Err(e) if e.kind() == std::io::ErrorKind::NotFound => return Ok(None),
        Err(source) => return Err(CaptureError::Io { path, source }),
    };
    let entries = text
        .lines()
        .filter_map(|l| serde_json::from_str::<IndexEntry>(l).ok())
        .map(|e| (e.file.clone(), e))
        .collect();
    Ok(Some(entries))
}

/// A [`FrameSource`] over a list of image files, decoded one by one as they are asked for.
///
/// Timing: a file listed in the directory's [`INDEX_FILE`] (a recording made by `follower
/// record`) keeps its recorded `seq` and timestamp; otherwise frames are numbered from 0 in
/// order and get timestamps `seq * interval`. A looping source goes on counting: each pass
/// adds one recording's length (its last seq + 1, and its duration plus one frame interval).
/// A file that fails to decode is reported as an error for that call; the next call moves on
/// to the next file.
///
/// Decoding a PNG or JPEG allocates inside the `image` crate; this source is for replays, not
/// for the allocation-free camera path.
#[derive(Debug, Clone)]
pub struct DirSource {
    files: Vec<PathBuf>,
    /// Recorded (seq, timestamp) of each file found in the index.
    recorded: Vec<Option<(u64, Duration)>>,
    /// (seq, timestamp) of each file in the first pass: recorded, or nominal.
    timing: Vec<(u64, Duration)>,
    next: usize,
    pass: u64,
    looping: bool,
    interval: Duration,
}

impl DirSource {
    /// A source over `files` in the given order, with nominal timing. Fails with
    /// [`CaptureError::NoFrames`] if the list is empty (`origin` names it in the error).
    pub fn new(files: Vec<PathBuf>, origin: impl Into<PathBuf>) -> Result<Self, CaptureError> {
        if files.is_empty() {
            return Err(CaptureError::NoFrames {
                path: origin.into(),
            });
        }
        let mut s = Self {
            files,
            recorded: Vec::new(),
            timing: Vec::new(),
            next: 0,
            pass: 0,
            looping: false,
            interval: DEFAULT_FRAME_INTERVAL,
        };
        s.retime();
        Ok(s)
    }

    /// A source over [`list_frames`]`(path)`, timed by the directory's [`INDEX_FILE`] when it
    /// has one.
    pub fn open(path: impl AsRef<Path>) -> Result<Self, CaptureError> {
        let path = path.as_ref();
        let mut s = Self::new(list_frames(path)?, path)?;
        if path.is_dir() {
            if let Some(index) = read_index(path)? {
                s.set_index(&index);
            }
        }
        Ok(s)
    }

    /// Takes the recorded (seq, timestamp) of each file found in `index`.
    fn set_index(&mut self, index: &HashMap<String, IndexEntry>) {
        self.recorded = self
            .files
            .iter()
            .map(|file| {
                let name = file.file_name()?.to_str()?;
                index
                    .get(name)
                    .map(|e| (e.seq, Duration::from_micros(e.t_us)))
            })
            .collect();
        self.retime();
    }

    /// Recomputes each file's timing: recorded if known, else one interval after the
    /// previous file (or `i * interval` from the start).
    fn retime(&mut self) {
        self.timing.clear();
        let mut prev: Option<(u64, Duration)> = None;
        for i in 0..self.files.len() {
            let recorded = self.recorded.get(i).copied().flatten();
            let t = match (recorded, prev) {
                (Some(r), _) => r,
                (None, Some((s, t))) => (s.saturating_add(1), t.saturating_add(self.interval)),
                (None, None) => (i as u64, self.interval.saturating_mul(i as u32)),
            };
            self.timing.push(t);
            prev = Some(t);
        }
    }

    /// Starts again from the first file after the last one, for ever.
    pub fn looping(mut self, looping: bool) -> Self {
        self.looping = looping;
        self
    }

    /// Nominal time between frames, used for files without an index entry (default
    /// [`DEFAULT_FRAME_INTERVAL`]).
    pub fn with_interval(mut self, interval: Duration) -> Self {
        self.interval = interval;
        self.retime();
        self
    }

    /// The files served, in order.
    pub fn files(&self) -> &[PathBuf] {
        &self.files
    }

    /// Seq and duration of one pass, for looping.
    fn period(&self) -> (u64, Duration) {
        let n = self.timing.len();
        let (first_seq, first_t) = self.timing[0];
        let (last_seq, last_t) = self.timing[n - 1];
        let step = if n > 1 {
            last_t.saturating_sub(first_t) / (n as u32 - 1).max(1)
        } else {
            self.interval
        };
        (
            last_seq.saturating_sub(first_seq).saturating_add(1),
            last_t.saturating_sub(first_t).saturating_add(step),
        )
    }
}

impl FrameSource for DirSource {
    fn read_into(&mut self, frame: &mut Frame) -> Result<(), CaptureError> {
        if self.next >= self.files.len() {
            if !self.looping {
                let frames = self.pass * self.files.len() as u64 + self.next as u64;
                return Err(CaptureError::EndOfStream { frames });
            }
            self.next = 0;
            self.pass += 1;
        }
        let i = self.next;
        self.next += 1;
        let (period_seq, period_t) = self.period();
        let (seq, t) = self.timing[i];
        let mut decoded = load_gray(&self.files[i])?;
        std::mem::swap(&mut frame.data, &mut decoded.data);
        frame.width = decoded.width;
        frame.height = decoded.height;
        // Saturating: an index is outside data, and may hold any numbers.
        frame.seq = seq.saturating_add(self.pass.saturating_mul(period_seq));
        frame.timestamp =
            t.saturating_add(period_t.saturating_mul(u32::try_from(self.pass).unwrap_or(u32::MAX)));
        Ok(())
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    fn write_png_gray(path: &Path, w: u32, h: u32, f: impl Fn(u32, u32) -> u8) {
        image::GrayImage::from_fn(w, h, |x, y| image::Luma([f(x, y)]))
            .save(path)
            .unwrap();
    }

    #[test]
    fn decodes_gray_png() {
        let dir = tempfile::tempdir().unwrap();
        let p = dir.path().join("a.png");
        write_png_gray(&p, 5, 3, |x, y| (x * 10 + y) as u8);
        let f = load_gray(&p).unwrap();
        assert_eq!((f.width, f.height), (5, 3));
        assert_eq!(f.data.len(), 15);
        assert_eq!(f.data[5 + 4], 41);
    }

    #[test]
    fn decodes_pgm_and_converts_colour_to_luma() {
        let dir = tempfile::tempdir().unwrap();
        let pgm = dir.path().join("b.pgm");
        fs::write(&pgm, b"P5\n3 2\n255\n\x00\x10\x20\x30\x40\xff").unwrap();
        let f = load_gray(&pgm).unwrap();
        assert_eq!((f.width, f.height), (3, 2));
        assert_eq!(f.data, vec![0, 0x10, 0x20, 0x30, 0x40, 0xff]);

        let rgb = dir.path().join("c.png");
        image::RgbImage::from_fn(2, 1, |x, _| {
            if x == 0 {
                image::Rgb([255, 255, 255])
            } else {
                image::Rgb([0, 255, 0])
            }
        })
        .save(&rgb)
        .unwrap();
        let f = load_gray(&rgb).unwrap();
        assert_eq!(f.data[0], 255);
        // Pure green is bright but not white in luma.
        assert!((150..=200).contains(&f.data[1]), "{}", f.data[1]);
    }

    #[test]
    fn format_comes_from_content_not_name() {
        let dir = tempfile::tempdir().unwrap();
        let p = dir.path().join("really_a_png.jpg");
        write_png_gray(&p, 2, 2, |_, _| 7);
        assert_eq!(load_gray(&p).unwrap().data, vec![7; 4]);
    }

    #[test]
    fn missing_and_corrupt_files_are_structured_errors() {
        let dir = tempfile::tempdir().unwrap();
        let missing = dir.path().join("nope.png");
        let e = load_gray(&missing).unwrap_err();
        assert!(matches!(e, CaptureError::Io { .. }), "{e:?}");
        assert_eq!(e.path(), Some(missing.as_path()));

        let corrupt = dir.path().join("bad.png");
        fs::write(&corrupt, b"\x89PNG\r\n\x1a\nthis is not really a png").unwrap();
        let e = load_gray(&corrupt).unwrap_err();
        assert!(matches!(e, CaptureError::Decode { .. }), "{e:?}");

        let text = dir.path().join("text.png");
        fs::write(&text, b"hello").unwrap();
        let e = load_gray(&text).unwrap_err();
        assert!(matches!(e, CaptureError::Decode { .. }), "{e:?}");
        assert!(e.to_string().contains("text.png"));
    }

    #[test]
    fn lists_directories_sorted_by_name_images_only() {
        let dir = tempfile::tempdir().unwrap();
        for name in ["b.png", "a.PGM", "c.jpeg", "notes.txt", "truth.jsonl"] {
            fs::write(dir.path().join(name), b"x").unwrap();
        }
        fs::create_dir(dir.path().join("sub.png")).unwrap();
        let names: Vec<_> = list_frames(dir.path())
            .unwrap()
            .iter()
            .map(|p| p.file_name().unwrap().to_string_lossy().into_owned())
            .collect();
        assert_eq!(names, ["a.PGM", "b.png", "c.jpeg"]);

        // A file is itself, whatever its extension.
        let txt = dir.path().join("notes.txt");
        assert_eq!(list_frames(&txt).unwrap(), vec![txt]);

        let empty = tempfile::tempdir().unwrap();
        assert!(list_frames(empty.path()).unwrap().is_empty());
        assert!(matches!(
            list_frames(dir.path().join("missing")),
            Err(CaptureError::Io { .. })
        ));
    }

    #[test]
    fn dir_source_serves_in_order_then_ends_or_loops() {
        let dir = tempfile::tempdir().unwrap();
        write_png_gray(&dir.path().join("01.png"), 2, 2, |_, _| 1);
        write_png_gray(&dir.path().join("02.png"), 2, 2, |_, _| 2);
        fs::write(dir.path().join("03.png"), b"corrupt").unwrap();

        let mut src = DirSource::open(dir.path()).unwrap();
        let a = src.next_frame().unwrap();
        let b = src.next_frame().unwrap();
        assert_eq!((a.data[0], a.seq, a.timestamp), (1, 0, Duration::ZERO));
        assert_eq!(
            (b.data[0], b.seq, b.timestamp),
            (2, 1, DEFAULT_FRAME_INTERVAL)
        );
        assert!(matches!(src.next_frame(), Err(CaptureError::Decode { .. })));
        let end = src.next_frame().unwrap_err();
        assert!(end.is_end_of_stream(), "{end:?}");

        let mut src = DirSource::open(dir.path())
            .unwrap()
            .looping(true)
            .with_interval(Duration::from_millis(100));
        let seqs: Vec<_> = (0..7)
            .filter_map(|_| src.next_frame().ok())
            .map(|f| (f.data[0], f.seq, f.timestamp.as_millis()))
            .collect();
        assert_eq!(
            seqs,
            [
                (1, 0, 0),
                (2, 1, 100),
                (1, 3, 300),
                (2, 4, 400),
                (1, 6, 600)
            ]
        );

        let empty = tempfile::tempdir().unwrap();
        assert!(matches!(
            DirSource::open(empty.path()),
            Err(CaptureError::NoFrames { .. })
        ));
    }
}
