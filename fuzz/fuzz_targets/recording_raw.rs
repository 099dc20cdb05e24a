//! The raw single-file recording reader (`follower_capture::rawfile::RawSource`): the input
//! is the file (header, frame records, index, trailer), written to a scratch file, opened
//! (the index read, or the records scanned), replayed looping, and sought.
#![no_main]

use std::sync::OnceLock;

use follower_capture::rawfile::RawSource;
use follower_capture::{Frame, FrameSource};
use follower_fuzz::scratch_dir;
use libfuzzer_sys::fuzz_target;

fuzz_target!(|data: &[u8]| {
    static PATH: OnceLock<std::path::PathBuf> = OnceLock::new();
    let path = PATH.get_or_init(|| scratch_dir("recording_raw").join("recording.raw"));
    if let Err(e) = std::fs::write(path, data) {
        panic!("cannot write the scratch file: {e}");
    }
    let Ok(source) = RawSource::open(path) else {
        return;
    };
    let mut source = source.looping(true);
    let (w, h) = source.size();
    let n = source.len();
    let mut frame = Frame::default();
    for i in 0..6 {
        if source.read_into(&mut frame).is_ok() {
            assert_eq!((frame.width, frame.height), (w, h));
            assert_eq!(frame.data.len(), w * h);
        }
        if i == 3 {
            let _ = source.seek(n.saturating_sub(1));
        }
    }
    let _ = source.dropped_frames();
});
