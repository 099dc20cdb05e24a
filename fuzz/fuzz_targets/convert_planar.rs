//! The planar 4:2:0 camera converters NV12 and YU12 (`follower_capture::convert`): the first
//! byte picks one, then as `convert_common.rs` says.
#![no_main]

use libfuzzer_sys::fuzz_target;

include!("convert_common.rs");

fuzz_target!(|data: &[u8]| {
    let Some((&which, rest)) = data.split_first() else {
        return;
    };
    let format = if which & 1 == 0 {
        PixelFormat::Nv12
    } else {
        PixelFormat::Yu12
    };
    convert_one(format, rest);
});
