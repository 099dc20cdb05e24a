//! The configuration file (`follower_runtime::config::Config::parse`, as `--config` reads
//! it), then what the commands build from an accepted one: the settings, the detector, the
//! pose estimator, the guidance (tracker, control law, motor setup), and two frames through
//! the lockstep pipeline. A classifier model path in the file is replaced by the built-in
//! model (the fuzzer must not read arbitrary files).
#![no_main]

use std::time::Duration;

use follower_detector::GrayView;
use follower_fuzz::rendered_frames;
use follower_runtime::config::Config;
use follower_runtime::pipeline::{lockstep, Guidance, Perception};
use follower_runtime::{Overrides, Settings};
use libfuzzer_sys::fuzz_target;

fuzz_target!(|data: &[u8]| {
    let Ok(text) = std::str::from_utf8(data) else {
        return;
    };
    let Ok(mut config) = Config::parse(text, "fuzz.toml") else {
        return;
    };
    config.classifier.model = None;
    let Ok(setup) = Settings::new(config, None, &Overrides::default()) else {
        return;
    };
    let frame = &rendered_frames()[0];
    let (w, h) = (frame.width, frame.height);
    let _ = setup.estimator(w, h);
    let mut warned = false;
    setup.check_frame_size(w, h, &mut warned);
    let (Ok(mut perception), Ok(mut guidance)) = (Perception::new(&setup), Guidance::new(&setup))
    else {
        return;
    };
    let mut shaper = guidance.shaper();
    let Ok(view) = GrayView::new(&frame.data, w, h) else {
        return;
    };
    for t_ms in [0, 33, 66, 1000] {
        let _ = lockstep(
            &mut perception,
            &mut guidance,
            &mut shaper,
            &view,
            Duration::from_millis(t_ms),
        );
    }
});
