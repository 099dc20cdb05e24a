//! `[tracking]` and `[control]`: the tracker's and the control law's numbers (an integer is
//! a number), each range checked by the control crate's own rules, and the control loop's
//! rate.

use follower_control::track::MAX_CONFIRM_FRAMES;
use follower_control::{ControlConfig, TrackerConfig};

use super::reader::Section;

/// Default control cycles per second.
pub const DEFAULT_RATE_HZ: f64 = 30.0;

/// Reads `[tracking]`.
pub(super) fn tracking(s: &mut Section<'_>) -> TrackerConfig {
    let mut c = TrackerConfig::default();
    s.set("lost_timeout_s", &mut c.lost_timeout_s);
    s.set("accel_px_s2", &mut c.accel_px_s2);
    s.set("accel_distance_m_s2", &mut c.accel_distance_m_s2);
    s.set("accel_bearing_deg_s2", &mut c.accel_bearing_deg_s2);
    s.set("sigma_center_px", &mut c.sigma_center_px);
    s.set("sigma_distance_frac", &mut c.sigma_distance_frac);
    s.set("sigma_bearing_deg", &mut c.sigma_bearing_deg);
    if let Some(every) = s.checked(
        "full_frame_every",
        |n: f64| n.fract() == 0.0 && (1.0..=10_000.0).contains(&n),
        |n| format!("must be a whole number of frames in 1..=10000, got {n}"),
    ) {
        c.full_frame_every = every as u32;
    }
    s.set("region_margin", &mut c.region_margin);
    s.set("start_confidence", &mut c.start_confidence);
    for (key, value) in [
        ("confirm_detections", &mut c.confirm_detections),
        ("confirm_frames", &mut c.confirm_frames),
    ] {
        if let Some(n) = s.checked(
            key,
            |n: f64| n.fract() == 0.0 && (1.0..=f64::from(MAX_CONFIRM_FRAMES)).contains(&n),
            |n| format!("must be a whole number in 1..={MAX_CONFIRM_FRAMES}, got {n}"),
        ) {
            *value = n as u32;
        }
    }
    s.push(c.issues());
    c
}

/// Reads `[control]`: the control law's settings and the control loop's rate (cycles per
/// second).
pub(super) fn control(s: &mut Section<'_>) -> (ControlConfig, f64) {
    let mut c = ControlConfig::default();
    s.set("follow_distance_m", &mut c.follow_distance_m);
    s.set("min_distance_m", &mut c.min_distance_m);
    s.set("max_linear_m_s", &mut c.max_linear_m_s);
    s.set("max_angular_rad_s", &mut c.max_angular_rad_s);
    s.set("distance_kp", &mut c.distance.kp);
    s.set("distance_ki", &mut c.distance.ki);
    s.set("distance_kd", &mut c.distance.kd);
    s.set("heading_kp", &mut c.heading.kp);
    s.set("heading_ki", &mut c.heading.ki);
    s.set("heading_kd", &mut c.heading.kd);
    s.set("turn_in_place_deg", &mut c.turn_in_place_deg);
    s.set("search_after_s", &mut c.search_after_s);
    s.set("search_rad_s", &mut c.search_rad_s);
    s.set("search_max_s", &mut c.search_max_s);
    if let Some(b) = s.named("close_behaviour") {
        c.close_behaviour = b;
    }
    s.set("back_away_max_m_s", &mut c.back_away_max_m_s);
    s.set("feed_forward", &mut c.feed_forward);
    s.set("coast_s", &mut c.coast_s);
    let rate = s
        .checked(
            "rate_hz",
            |r: f64| (1.0..=1000.0).contains(&r),
            |r| format!("must be a number of cycles per second in 1..=1000, got {r}"),
        )
        .unwrap_or(DEFAULT_RATE_HZ);
    s.push(c.issues());
    (c, rate)
}

#[cfg(test)]
mod tests {
    use crate::config::tests::{keys, texts};
    use crate::config::Config;

    #[test]
    fn numbers_integers_unknown_keys_and_ranges() {
        let c = Config::parse(
            "[control]\nfollow_distance_m = 2\nheading_kp = 3.5\nrate_hz = 50\n\
             [tracking]\nfull_frame_every = 5\nlost_timeout_s = 1\n",
            "t",
        )
        .unwrap();
        assert_eq!(c.control_rate_hz, 50.0);
        assert_eq!(
            (c.control.follow_distance_m, c.control.heading.kp),
            (2.0, 3.5)
        );
        assert_eq!(
            (c.tracking.full_frame_every, c.tracking.lost_timeout_s),
            (5, 1.0)
        );
        assert_eq!(
            keys("[control]\nfollow = 1\nmax_linear_m_s = \"fast\"\nmin_distance_m = 5\n"),
            [
                "control.follow",
                "control.max_linear_m_s",
                "control.min_distance_m"
            ]
        );
        let c = Config::parse(
            "[control]\nclose_behaviour = \"hold\"\nback_away_max_m_s = 0.1\nfeed_forward = 0\n",
            "t",
        )
        .unwrap();
        assert_eq!(
            c.control.close_behaviour,
            follower_control::CloseBehaviour::Hold
        );
        assert_eq!(
            (c.control.back_away_max_m_s, c.control.feed_forward),
            (0.1, 0.0)
        );
        assert_eq!(
            texts(
                "[control]\nclose_behaviour = \"flee\"\nback_away_max_m_s = -1\nfeed_forward = 3\n"
            ),
            [
                "control.close_behaviour: must be \"back_away\" or \"hold\", got \"flee\"",
                "control.back_away_max_m_s: must be a number in 0..=10, got -1",
                "control.feed_forward: must be a number in 0..=2, got 3",
            ]
        );
        assert_eq!(
            keys("[tracking]\nfull_frame_every = 2.5\n"),
            ["tracking.full_frame_every"]
        );
        let c = Config::parse(
            "[tracking]\nstart_confidence = 0.6\nconfirm_detections = 3\nconfirm_frames = 4\n",
            "t",
        )
        .unwrap();
        assert_eq!(
            (
                c.tracking.start_confidence,
                c.tracking.confirm_detections,
                c.tracking.confirm_frames
            ),
            (0.6, 3, 4)
        );
        assert_eq!(
            keys(
                "[tracking]\nconfirm_detections = 1.5\nconfirm_frames = 2\nstart_confidence = 2\n"
            ),
            ["tracking.confirm_detections", "tracking.start_confidence"]
        );
        // Every range problem, not only the first.
        assert_eq!(
            texts("[tracking]\nlost_timeout_s = -1\nregion_margin = 0\n[control]\nrate_hz = 0\nsearch_rad_s = 11\n"),
            [
                "tracking.lost_timeout_s: must be a number in 0..=60, got -1",
                "tracking.region_margin: must be a number in 0.1..=20, got 0",
                "control.rate_hz: must be a number of cycles per second in 1..=1000, got 0",
                "control.search_rad_s: must be a number in 0..=10, got 11",
            ]
        );
    }
}
