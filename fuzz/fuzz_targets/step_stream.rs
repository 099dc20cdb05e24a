//! `follower step`'s stream parser and lockstep pipeline (`follower_runtime::bridge`): the
//! input is the stdin stream itself (16-byte headers of width, height and timestamp, then
//! the pixels), run with the default settings; whatever it holds, the bridge answers with
//! JSON lines and ends with a stop line and `Ok` or a typed error.
#![no_main]

use follower_fuzz::default_settings;
use follower_runtime::bridge::bridge;
use libfuzzer_sys::fuzz_target;

fuzz_target!(|data: &[u8]| {
    let mut input = data;
    let mut out = Vec::new();
    let _ = bridge(default_settings(), &mut input, &mut out);
    assert!(
        out.ends_with(b"\"stop\":true}\n"),
        "the last line is not a stop: {:?}",
        String::from_utf8_lossy(&out[out.len().saturating_sub(200)..])
    );
});
