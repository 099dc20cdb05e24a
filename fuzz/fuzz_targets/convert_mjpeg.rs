//! The MJPEG camera converter (`follower_capture::convert`, zune-jpeg to luma): a JPEG of a
//! negotiated size, decoded twice into one reused frame; see `convert_common.rs` for the
//! input's layout (the stride is ignored for MJPEG).
#![no_main]

use libfuzzer_sys::fuzz_target;

include!("convert_common.rs");

fuzz_target!(|data: &[u8]| convert_one(PixelFormat::Mjpeg, data));
