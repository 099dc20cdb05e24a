//! The YUYV camera converter (`follower_capture::convert`): `Converter` on one buffer of a
//! negotiated size and stride (twice, into one reused frame), and the plane function with
//! layouts of the full `usize` range; see `convert_common.rs` for the input's layout.
#![no_main]

use libfuzzer_sys::fuzz_target;

include!("convert_common.rs");

fuzz_target!(|data: &[u8]| convert_one(PixelFormat::Yuyv, data));
