//! The recording reader of image directories (`follower_capture::files::DirSource`): an
//! `index.jsonl` and two frame files written into a scratch directory, opened, and replayed
//! once through and then looping (the recorded seq and timestamps kept, the image files
//! decoded from their content: PNG, JPEG or PNM).
//!
//! Input: the index's length and the first image's length (u16 each), the index text, the
//! first image (`000000.pgm`), the second image (`000001.png`, the rest).
#![no_main]

use std::sync::OnceLock;

use follower_capture::files::{DirSource, INDEX_FILE};
use follower_capture::{CaptureError, Frame, FrameSource};
use follower_fuzz::{scratch_dir, Bytes};
use libfuzzer_sys::fuzz_target;

fuzz_target!(|data: &[u8]| {
    static DIR: OnceLock<std::path::PathBuf> = OnceLock::new();
    let dir = DIR.get_or_init(|| scratch_dir("recording_dir"));
    let mut r = Bytes::new(data);
    let (index_len, first_len) = (usize::from(r.u16()), usize::from(r.u16()));
    let index = r.take(index_len);
    let first = r.take(first_len);
    let second = r.rest();
    for (name, bytes) in [
        (INDEX_FILE, index),
        ("000000.pgm", first),
        ("000001.png", second),
    ] {
        if let Err(e) = std::fs::write(dir.join(name), bytes) {
            panic!("cannot write the scratch file {name}: {e}");
        }
    }
    for looping in [false, true] {
        let Ok(source) = DirSource::open(dir) else {
            return;
        };
        let mut source = source.looping(looping);
        let mut frame = Frame::default();
        for _ in 0..5 {
            match source.read_into(&mut frame) {
                Ok(()) => assert_eq!(frame.data.len(), frame.width * frame.height),
                Err(CaptureError::EndOfStream { .. }) => break,
                Err(_) => {}
            }
        }
    }
});
