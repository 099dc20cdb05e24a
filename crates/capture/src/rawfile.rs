//! A single-file raw grayscale recording, for long sessions (one file instead of tens of
//! thousands of images, no encoding cost while recording).
//!
//! Layout, all integers little-endian:
//!
//! ```text
//! header  (32 bytes)  magic "FLWRRAW\0", version u16 = 1, reserved u16 = 0,
//!                     width u32, height u32, reserved 12 bytes = 0
//! frame   (repeated)  marker "FRAM", seq u64, t_us u64, len u32, then len bytes of luma
//!                     (len = width * height)
//! index   (at close)  marker "INDX", count u64, then count x (seq u64, t_us u64, offset u64)
//!                     where offset is the frame record's position in the file
//! trailer (16 bytes)  index offset u64, "FLWRIDX\0"
//! ```
//!
//! The index lets a reader know the frame count and seek without scanning ([`RawSource::len`],
//! [`RawSource::seek`]). A file whose writer was killed has no index: it is scanned instead,
//! and replays up to its last whole frame (a partial last record is counted as dropped).

use std::fs::File;
use std::io::{self, BufReader, BufWriter, Read, Seek, SeekFrom, Write};
use std::path::{Path, PathBuf};
use std::time::Duration;

use crate::{CaptureError, Frame, FrameSource, RecordingProblem};

/// First bytes of a raw recording.
pub const MAGIC: [u8; 8] = *b"FLWRRAW\0";
/// Last bytes of a closed raw recording (after the index offset).
pub const TRAILER_MAGIC: [u8; 8] = *b"FLWRIDX\0";
/// Format version written and read.
pub const VERSION: u16 = 1;
/// Bytes of the file header.
pub const HEADER_LEN: u64 = 32;
/// Bytes of a frame record's header (marker, seq, t_us, len).
pub const RECORD_HEADER_LEN: u64 = 24;
const FRAME_MARKER: [u8; 4] = *b"FRAM";
const INDEX_MARKER: [u8; 4] = *b"INDX";
/// Largest frame side accepted in a header.
const MAX_SIDE: u32 = 16384;

/// True if the file at `path` starts with [`MAGIC`].
pub fn is_raw_recording(path: &Path) -> bool {
    let mut magic = [0u8; 8];
    File::open(path)
        .and_then(|mut f| f.read_exact(&mut magic))
        .is_ok()
        && magic == MAGIC
}

/// One entry of the index: where a frame's record starts.
#[derive(Clone, Copy, Debug, PartialEq, Eq)]
pub struct IndexEntry {
    /// The frame's sequence number.
    pub seq: u64,
    /// The frame's timestamp, microseconds.
    pub t_us: u64,
    /// Byte offset of the frame's record in the file.
    pub offset: u64,
}

/// Writes a raw recording. Call [`RawWriter::finish`] to write the index; a writer dropped
/// without it writes the index on a best-effort basis.
#[derive(Debug)]
pub struct RawWriter {
    out: Option<BufWriter<File>>,
    path: PathBuf,
    width: usize,
    height: usize,
    offset: u64,
    index: Vec<IndexEntry>,
}

impl RawWriter {
    /// Creates (or truncates) `path` for frames of `width` x `height`.
    pub fn create(
        path: impl Into<PathBuf>,
        width: usize,
        height: usize,
    ) -> Result<Self, CaptureError> {
        let path = path.into();
        let valid = |v: usize| (1..=MAX_SIDE as usize).contains(&v);
        if !valid(width) || !valid(height) {
            return Err(CaptureError::InvalidSetting {
                field: "width/height",
                problem: "a raw recording's frames must be 1..=16384 pixels a side",
            });
        }
        let err = |source| CaptureError::Write {
            path: path.clone(),
            source,
        };
        let file = File::create(&path).map_err(err)?;
        let mut out = BufWriter::with_capacity(1 << 20, file);
        let mut header = [0u8; HEADER_LEN as usize];
        header[..8].copy_from_slice(&MAGIC);
        header[8..10].copy_from_slice(&VERSION.to_le_bytes());
        header[12..16].copy_from_slice(&(width as u32).to_le_bytes());
        header[16..20].copy_from_slice(&(height as u32).to_le_bytes());
        out.write_all(&header).map_err(err)?;
        Ok(Self {
            out: Some(out),
            path,
            width,
            height,
            offset: HEADER_LEN,
            index: Vec::new(),
        })
    }

    /// The file written.
    pub fn path(&self) -> &Path {
        &self.path
    }

    /// Frames written so far.
    pub fn frames(&self) -> u64 {
        self.index.len() as u64
    }

    /// Appends `frame`, which must be of the recording's size.
    pub fn write(&mut self, frame: &Frame) -> Result<(), CaptureError> {
        let expected = self.width * self.height;
        if (frame.width, frame.height) != (self.width, self.height) || frame.data.len() != expected
        {
            return Err(CaptureError::FrameSize {
                expected,
                got: frame.data.len(),
            });
        }
        let t_us = u64::try_from(frame.timestamp.as_micros()).unwrap_or(u64::MAX);
        let path = &self.path;
        let err = |source| CaptureError::Write {
            path: path.clone(),
            source,
        };
        let out = self.out.as_mut().ok_or_else(|| err(closed()))?;
        let mut head = [0u8; RECORD_HEADER_LEN as usize];
        head[..4].copy_from_slice(&FRAME_MARKER);
        head[4..12].copy_from_slice(&frame.seq.to_le_bytes());
        head[12..20].copy_from_slice(&t_us.to_le_bytes());
        head[20..24].copy_from_slice(&(expected as u32).to_le_bytes());
        out.write_all(&head).map_err(err)?;
        out.write_all(&frame.data).map_err(err)?;
        self.index.push(IndexEntry {
            seq: frame.seq,
            t_us,
            offset: self.offset,
        });
        self.offset += RECORD_HEADER_LEN + expected as u64;
        Ok(())
    }

    /// Pushes buffered frames to the file (not the index).
    pub fn flush(&mut self) -> Result<(), CaptureError> {
        let path = &self.path;
        match self.out.as_mut() {
            Some(out) => out.flush().map_err(|source| CaptureError::Write {
                path: path.clone(),
                source,
            }),
            None => Ok(()),
        }
    }

    /// Writes the index and trailer, flushes and syncs the file. Returns the frame count.
    pub fn finish(mut self) -> Result<u64, CaptureError> {
        self.finish_inner()
    }

    fn finish_inner(&mut self) -> Result<u64, CaptureError> {
        let Some(mut out) = self.out.take() else {
            return Ok(self.frames());
        };
        let path = self.path.clone();
        let err = |source| CaptureError::Write {
            path: path.clone(),
            source,
        };
        out.write_all(&INDEX_MARKER).map_err(err)?;
        out.write_all(&(self.index.len() as u64).to_le_bytes())
            .map_err(err)?;
        for e in &self.index {
            out.write_all(&e.seq.to_le_bytes()).map_err(err)?;
            out.write_all(&e.t_us.to_le_bytes()).map_err(err)?;
            out.write_all(&e.offset.to_le_bytes()).map_err(err)?;
        }
        out.write_all(&self.offset.to_le_bytes()).map_err(err)?;
        out.write_all(&TRAILER_MAGIC).map_err(err)?;
        let file = out.into_inner().map_err(|e| err(e.into_error()))?;
        file.sync_all().map_err(err)?;
        Ok(self.frames())
    }
}

impl Drop for RawWriter {
    fn drop(&mut self) {
        // Best effort: a writer dropped without `finish` (an error path) still leaves an
        // indexed file; without the index it would still replay by scanning.
        let _ = self.finish_inner();
    }
}

fn closed() -> io::Error {
    io::Error::other("the recording is already finished")
}

/// Replays a raw recording as a [`FrameSource`], reading each frame straight into the
/// caller's buffer (no allocation per frame).
///
/// Frames keep their recorded `seq` and timestamps; a looping source adds one recording's
/// length (last seq + 1, duration plus one frame interval) per pass.
#[derive(Debug)]
pub struct RawSource {
    input: BufReader<File>,
    path: PathBuf,
    width: usize,
    height: usize,
    index: Vec<IndexEntry>,
    indexed: bool,
    next: usize,
    pass: u64,
    looping: bool,
    dropped: u64,
}

impl RawSource {
    /// Opens `path`: reads the header and the index (or scans the frames of a file without
    /// one).
    pub fn open(path: impl Into<PathBuf>) -> Result<Self, CaptureError> {
        let path = path.into();
        let io_err = |source| CaptureError::Io {
            path: path.clone(),
            source,
        };
        let bad = |problem| CaptureError::BadRecording {
            path: path.clone(),
            problem,
        };
        let file = File::open(&path).map_err(io_err)?;
        let file_len = file.metadata().map_err(io_err)?.len();
        let mut input = BufReader::with_capacity(1 << 20, file);
        let mut header = [0u8; HEADER_LEN as usize];
        read_full(&mut input, &mut header)
            .map_err(io_err)?
            .then_some(())
            .ok_or_else(|| bad(RecordingProblem::BadMagic))?;
        if header[..8] != MAGIC {
            return Err(bad(RecordingProblem::BadMagic));
        }
        let version = u16::from_le_bytes([header[8], header[9]]);
        if version != VERSION {
            return Err(bad(RecordingProblem::UnsupportedVersion(version)));
        }
        let width = u32::from_le_bytes(le4(&header[12..16]));
        let height = u32::from_le_bytes(le4(&header[16..20]));
        if !(1..=MAX_SIDE).contains(&width) || !(1..=MAX_SIDE).contains(&height) {
            return Err(bad(RecordingProblem::BadFrameSize));
        }
        let (width, height) = (width as usize, height as usize);
        let mut s = Self {
            input,
            path: path.clone(),
            width,
            height,
            index: Vec::new(),
            indexed: false,
            next: 0,
            pass: 0,
            looping: false,
            dropped: 0,
        };
        match s.read_index(file_len).map_err(io_err)? {
            Some(index) => {
                s.index = index;
                s.indexed = true;
            }
            None => s.index = s.scan(file_len).map_err(io_err)?,
        }
        s.seek_record(0).map_err(io_err)?;
        Ok(s)
    }

    /// Reads the trailer and the index, if the file has a valid one.
    fn read_index(&mut self, file_len: u64) -> io::Result<Option<Vec<IndexEntry>>> {
        if file_len < HEADER_LEN + 16 + 12 {
            return Ok(None);
        }
        self.input.seek(SeekFrom::Start(file_len - 16))?;
        let mut trailer = [0u8; 16];
        self.input.read_exact(&mut trailer)?;
        if trailer[8..] != TRAILER_MAGIC {
            return Ok(None);
        }
        let at = u64::from_le_bytes(le8(&trailer[..8]));
        // Checked: the offset is outside data, and may be any number.
        if at < HEADER_LEN || at.checked_add(12).is_none_or(|end| end > file_len - 16) {
            return Ok(None);
        }
        self.input.seek(SeekFrom::Start(at))?;
        let mut head = [0u8; 12];
        self.input.read_exact(&mut head)?;
        let count = u64::from_le_bytes(le8(&head[4..12]));
        if head[..4] != INDEX_MARKER || count.checked_mul(24) != Some(file_len - 16 - at - 12) {
            return Ok(None);
        }
        let mut index = Vec::with_capacity(count as usize);
        let mut entry = [0u8; 24];
        for _ in 0..count {
            self.input.read_exact(&mut entry)?;
            index.push(IndexEntry {
                seq: u64::from_le_bytes(le8(&entry[..8])),
                t_us: u64::from_le_bytes(le8(&entry[8..16])),
                offset: u64::from_le_bytes(le8(&entry[16..24])),
            });
        }
        let record_len = RECORD_HEADER_LEN + (self.width * self.height) as u64;
        if index
            .iter()
            .any(|e| e.offset < HEADER_LEN || e.offset.saturating_add(record_len) > at)
        {
            return Ok(None);
        }
        Ok(Some(index))
    }

    /// Walks the frame records of a file without an index, up to the last whole one.
    fn scan(&mut self, file_len: u64) -> io::Result<Vec<IndexEntry>> {
        let frame_len = (self.width * self.height) as u64;
        let mut index = Vec::new();
        let mut at = HEADER_LEN;
        let mut head = [0u8; RECORD_HEADER_LEN as usize];
        loop {
            self.input.seek(SeekFrom::Start(at))?;
            let whole = read_full(&mut self.input, &mut head)?;
            let remaining = file_len.saturating_sub(at);
            if remaining >= 4 && head[..4] == INDEX_MARKER {
                // An index without its trailer: the frames before it are all there.
                break;
            }
            if !whole {
                if remaining > 0 {
                    // A partial record header: the last frame was cut off.
                    self.dropped += 1;
                }
                break;
            }
            if head[..4] != FRAME_MARKER {
                break;
            }
            let len = u64::from(u32::from_le_bytes(le4(&head[20..24])));
            if len != frame_len || at + RECORD_HEADER_LEN + len > file_len {
                // A truncated last frame (or a corrupt record): it and what follows are lost.
                self.dropped += 1;
                break;
            }
            index.push(IndexEntry {
                seq: u64::from_le_bytes(le8(&head[4..12])),
                t_us: u64::from_le_bytes(le8(&head[12..20])),
                offset: at,
            });
            at += RECORD_HEADER_LEN + len;
        }
        Ok(index)
    }

    fn seek_record(&mut self, i: usize) -> io::Result<()> {
        let at = self.index.get(i).map_or(HEADER_LEN, |e| e.offset);
        self.input.seek(SeekFrom::Start(at))?;
        self.next = i;
        Ok(())
    }

    /// Starts again from the first frame after the last one, for ever.
    pub fn looping(mut self, looping: bool) -> Self {
        self.looping = looping;
        self
    }

    /// Frame size of the recording.
    pub fn size(&self) -> (usize, usize) {
        (self.width, self.height)
    }

    /// Whole frames in the recording.
    pub fn len(&self) -> usize {
        self.index.len()
    }

    /// True if the recording holds no whole frame.
    pub fn is_empty(&self) -> bool {
        self.index.is_empty()
    }

    /// True if the file was closed properly (its index was read, not rebuilt by a scan).
    pub fn was_indexed(&self) -> bool {
        self.indexed
    }

    /// The recording's index (seq, timestamp and offset of every whole frame).
    pub fn index(&self) -> &[IndexEntry] {
        &self.index
    }

    /// Makes frame number `i` (0-based position, not seq) the next one read.
    pub fn seek(&mut self, i: usize) -> Result<(), CaptureError> {
        let i = i.min(self.index.len());
        self.seek_record(i).map_err(|source| CaptureError::Io {
            path: self.path.clone(),
            source,
        })
    }

    fn period(&self) -> (u64, Duration) {
        let n = self.index.len();
        let (first, last) = (self.index[0], self.index[n - 1]);
        let span = last.t_us.saturating_sub(first.t_us);
        let step = if n > 1 { span / (n as u64 - 1) } else { 33_333 };
        (
            last.seq.saturating_sub(first.seq).saturating_add(1),
            Duration::from_micros(span.saturating_add(step)),
        )
    }
}

impl FrameSource for RawSource {
    fn read_into(&mut self, frame: &mut Frame) -> Result<(), CaptureError> {
        if self.next >= self.index.len() {
            if !self.looping || self.index.is_empty() {
                return Err(CaptureError::EndOfStream {
                    frames: self.pass * self.index.len() as u64 + self.next as u64,
                });
            }
            self.pass += 1;
            self.seek(0)?;
        }
        let entry = self.index[self.next];
        let path = &self.path;
        let io_err = |source| CaptureError::Io {
            path: path.clone(),
            source,
        };
        let mut head = [0u8; RECORD_HEADER_LEN as usize];
        self.input.read_exact(&mut head).map_err(io_err)?;
        if head[..4] != FRAME_MARKER {
            return Err(CaptureError::BadRecording {
                path: self.path.clone(),
                problem: RecordingProblem::CorruptRecord,
            });
        }
        frame.reshape(self.width, self.height);
        self.input.read_exact(&mut frame.data).map_err(io_err)?;
        self.next += 1;
        let (period_seq, period_t) = self.period();
        // Saturating: the file is outside data, and may hold any numbers.
        frame.seq = entry
            .seq
            .saturating_add(self.pass.saturating_mul(period_seq));
        frame.timestamp = Duration::from_micros(entry.t_us)
            .saturating_add(period_t.saturating_mul(u32::try_from(self.pass).unwrap_or(u32::MAX)));
        Ok(())
    }

    fn dropped_frames(&self) -> u64 {
        self.dropped
    }
}

/// Reads all of `buf`; `Ok(false)` if the input ended first (what was there is in `buf`).
fn read_full(r: &mut impl Read, buf: &mut [u8]) -> io::Result<bool> {
    let mut filled = 0;
    while filled < buf.len() {
        match r.read(&mut buf[filled..]) {
            Ok(0) => return Ok(false),
            Ok(n) => filled += n,
            Err(e) if e.kind() == io::ErrorKind::Interrupted => {}
            Err(e) => return Err(e),
        }
    }
    Ok(true)
}

fn le4(b: &[u8]) -> [u8; 4] {
    [b[0], b[1], b[2], b[3]]
}

fn le8(b: &[u8]) -> [u8; 8] {
    [b[0], b[1], b[2], b[3], b[4], b[5], b[6], b[7]]
}

#[cfg(test)]
mod tests {
    use super::*;

    fn frame(seq: u64, t_ms: u64, w: usize, h: usize) -> Frame {
        let data = (0..w * h)
            .map(|i| (i as u64 * 7 + seq * 13) as u8)
            .collect();
        Frame::new(w, h, data, seq, Duration::from_millis(t_ms)).unwrap()
    }

    fn write_recording(path: &Path, n: u64) -> Vec<Frame> {
        let mut w = RawWriter::create(path, 5, 3).unwrap();
        let frames: Vec<Frame> = (0..n).map(|i| frame(i * 2, i * 40, 5, 3)).collect();
        for f in &frames {
            w.write(f).unwrap();
        }
        assert_eq!(w.finish().unwrap(), n);
        frames
    }

    fn read_all(src: &mut RawSource) -> Vec<Frame> {
        let mut out = Vec::new();
        let mut f = Frame::default();
        loop {
            match src.read_into(&mut f) {
                Ok(()) => out.push(f.clone()),
                Err(e) if e.is_end_of_stream() => return out,
                Err(e) => panic!("{e}"),
            }
        }
    }

    #[test]
    fn round_trips_bit_exactly_with_index_and_seek() {
        let dir = tempfile::tempdir().unwrap();
        let p = dir.path().join("r.raw");
        let frames = write_recording(&p, 4);
        assert!(is_raw_recording(&p));
        let mut src = RawSource::open(&p).unwrap();
        assert!(src.was_indexed());
        assert_eq!((src.size(), src.len()), ((5, 3), 4));
        assert_eq!(read_all(&mut src), frames);
        src.seek(2).unwrap();
        assert_eq!(src.next_frame().unwrap(), frames[2]);
        assert_eq!(src.dropped_frames(), 0);
    }

    #[test]
    fn a_killed_writer_still_replays_up_to_the_last_whole_frame() {
        let dir = tempfile::tempdir().unwrap();
        let p = dir.path().join("r.raw");
        let frames = write_recording(&p, 4);
        // Cut the index off, and half of the last frame.
        let bytes = std::fs::read(&p).unwrap();
        let cut = HEADER_LEN as usize + 3 * (RECORD_HEADER_LEN as usize + 15) + 30;
        std::fs::write(&p, &bytes[..cut]).unwrap();
        let mut src = RawSource::open(&p).unwrap();
        assert!(!src.was_indexed());
        assert_eq!(read_all(&mut src), frames[..3]);
        assert_eq!(src.dropped_frames(), 1);
        // Only the header: no frames at all.
        std::fs::write(&p, &bytes[..HEADER_LEN as usize]).unwrap();
        let mut src = RawSource::open(&p).unwrap();
        assert!(src.is_empty());
        assert!(src.next_frame().unwrap_err().is_end_of_stream());
    }

    #[test]
    fn a_corrupt_index_falls_back_to_a_scan_or_a_typed_error() {
        let dir = tempfile::tempdir().unwrap();
        let p = dir.path().join("r.raw");
        let frames = write_recording(&p, 3);
        let mut bytes = std::fs::read(&p).unwrap();
        let n = bytes.len();
        // The index's first entry points past the end: the index is not trusted.
        let first_offset = n - 16 - 3 * 24 + 16;
        bytes[first_offset..first_offset + 8].copy_from_slice(&u64::MAX.to_le_bytes());
        std::fs::write(&p, &bytes).unwrap();
        let mut src = RawSource::open(&p).unwrap();
        assert!(!src.was_indexed());
        assert_eq!(read_all(&mut src), frames);
        // An entry pointing into a frame's pixels: reading it is a typed error, not garbage.
        bytes[first_offset..first_offset + 8].copy_from_slice(&(HEADER_LEN + 4).to_le_bytes());
        std::fs::write(&p, &bytes).unwrap();
        let mut src = RawSource::open(&p).unwrap();
        assert!(matches!(
            src.next_frame(),
            Err(CaptureError::BadRecording {
                problem: RecordingProblem::CorruptRecord,
                ..
            })
        ));
    }

    /// Found by the `recording_raw` fuzz target: a trailer whose index offset is near
    /// `u64::MAX` overflowed `offset + 12` (a panic with overflow checks; without them a
    /// wrapped sum that sent the reader seeking past the end, and the whole recording failed
    /// to open). Now the index is not trusted and the frames are scanned.
    #[test]
    fn a_trailer_offset_near_u64_max_falls_back_to_a_scan() {
        let dir = tempfile::tempdir().unwrap();
        let p = dir.path().join("r.raw");
        let frames = write_recording(&p, 3);
        let mut bytes = std::fs::read(&p).unwrap();
        let n = bytes.len();
        for offset in [u64::MAX, u64::MAX - 11, u64::MAX - 5] {
            bytes[n - 16..n - 8].copy_from_slice(&offset.to_le_bytes());
            std::fs::write(&p, &bytes).unwrap();
            let mut src = RawSource::open(&p).unwrap();
            assert!(!src.was_indexed());
            assert_eq!(read_all(&mut src), frames);
        }
    }

    #[test]
    fn looping_keeps_counting() {
        let dir = tempfile::tempdir().unwrap();
        let p = dir.path().join("r.raw");
        write_recording(&p, 2); // seqs 0, 2 at 0 and 40 ms
        let mut src = RawSource::open(&p).unwrap().looping(true);
        let got: Vec<(u64, u128)> = (0..5)
            .map(|_| {
                let f = src.next_frame().unwrap();
                (f.seq, f.timestamp.as_millis())
            })
            .collect();
        assert_eq!(got, [(0, 0), (2, 40), (3, 80), (5, 120), (6, 160)]);
    }

    #[test]
    fn bad_files_are_typed_errors() {
        let dir = tempfile::tempdir().unwrap();
        let p = dir.path().join("bad.raw");
        std::fs::write(&p, b"hello").unwrap();
        assert!(matches!(
            RawSource::open(&p),
            Err(CaptureError::BadRecording {
                problem: RecordingProblem::BadMagic,
                ..
            })
        ));
        let mut header = [0u8; 32];
        header[..8].copy_from_slice(&MAGIC);
        header[8] = 9;
        std::fs::write(&p, header).unwrap();
        assert!(matches!(
            RawSource::open(&p),
            Err(CaptureError::BadRecording {
                problem: RecordingProblem::UnsupportedVersion(9),
                ..
            })
        ));
        header[8] = 1;
        std::fs::write(&p, header).unwrap();
        assert!(matches!(
            RawSource::open(&p),
            Err(CaptureError::BadRecording {
                problem: RecordingProblem::BadFrameSize,
                ..
            })
        ));
        assert!(matches!(
            RawSource::open(dir.path().join("missing.raw")),
            Err(CaptureError::Io { .. })
        ));
        let mut w = RawWriter::create(dir.path().join("w.raw"), 4, 4).unwrap();
        assert!(matches!(
            w.write(&frame(0, 0, 5, 3)),
            Err(CaptureError::FrameSize { .. })
        ));
        assert!(RawWriter::create(dir.path().join("z.raw"), 0, 4).is_err());
    }
}
