//! The configuration sections of following: `[tracking]`, `[control]` and `[motors]`.
//!
//! `[tracking]` and `[control]` are flat tables of numbers, read key by key (an integer is
//! accepted where a number is asked), each range checked by the control crate's own rules;
//! `[motors]` is the motor crate's `MotorsConfig`, checked by its `validate`. Every problem
//! becomes a [`ConfigIssue`] naming its key, and all of them are reported.

use follower_control::{ControlConfig, TrackerConfig};
use follower_motor::config::MotorsConfig;

use follower_core::ConfigIssue;

/// Takes the numbers of `table` into `fields`, reporting unknown keys and values that are not
/// numbers against `section.key`.
fn read_numbers(
    table: toml::Table,
    section: &str,
    fields: &mut [(&'static str, &mut f64)],
    issues: &mut Vec<ConfigIssue>,
) {
    for (key, value) in table {
        let Some((_, slot)) = fields.iter_mut().find(|(k, _)| *k == key) else {
            let known: Vec<&str> = fields.iter().map(|(k, _)| *k).collect();
            issues.push(ConfigIssue::new(
                format!("{section}.{key}"),
                format!("unknown key (expected one of: {})", known.join(", ")),
            ));
            continue;
        };
        match value {
            toml::Value::Float(f) => **slot = f,
            toml::Value::Integer(i) => **slot = i as f64,
            other => issues.push(ConfigIssue::new(
                format!("{section}.{key}"),
                format!("must be a number, got {}", other.type_str()),
            )),
        }
    }
}

/// `[tracking]`.
pub fn tracking(table: toml::Table, issues: &mut Vec<ConfigIssue>) -> TrackerConfig {
    let mut c = TrackerConfig::default();
    let mut every = f64::from(c.full_frame_every);
    read_numbers(
        table,
        "tracking",
        &mut [
            ("lost_timeout_s", &mut c.lost_timeout_s),
            ("accel_px_s2", &mut c.accel_px_s2),
            ("accel_distance_m_s2", &mut c.accel_distance_m_s2),
            ("accel_bearing_deg_s2", &mut c.accel_bearing_deg_s2),
            ("sigma_center_px", &mut c.sigma_center_px),
            ("sigma_distance_frac", &mut c.sigma_distance_frac),
            ("sigma_bearing_deg", &mut c.sigma_bearing_deg),
            ("full_frame_every", &mut every),
            ("region_margin", &mut c.region_margin),
        ],
        issues,
    );
    if every.fract() != 0.0 || !(1.0..=10_000.0).contains(&every) {
        issues.push(ConfigIssue::new(
            "tracking.full_frame_every",
            format!("must be a whole number of frames in 1..=10000, got {every}"),
        ));
    } else {
        c.full_frame_every = every as u32;
    }
    // The tracker's own rules report the first bad key; that is enough here because every
    // key was read above (a second bad key shows on the next run).
    if let Err(e) = c.validate() {
        if !issues.iter().any(|i| i.key == e.key) {
            issues.push(ConfigIssue::new(e.key, e.problem));
        }
        return TrackerConfig::default();
    }
    c
}

/// Default control cycles per second.
pub const DEFAULT_RATE_HZ: f64 = 30.0;

/// `[control]`: the control law's settings and the control loop's rate (cycles per second).
pub fn control(table: toml::Table, issues: &mut Vec<ConfigIssue>) -> (ControlConfig, f64) {
    let mut c = ControlConfig::default();
    let mut rate = DEFAULT_RATE_HZ;
    read_numbers(
        table,
        "control",
        &mut [
            ("follow_distance_m", &mut c.follow_distance_m),
            ("min_distance_m", &mut c.min_distance_m),
            ("max_linear_m_s", &mut c.max_linear_m_s),
            ("max_angular_rad_s", &mut c.max_angular_rad_s),
            ("distance_kp", &mut c.distance.kp),
            ("distance_ki", &mut c.distance.ki),
            ("distance_kd", &mut c.distance.kd),
            ("heading_kp", &mut c.heading.kp),
            ("heading_ki", &mut c.heading.ki),
            ("heading_kd", &mut c.heading.kd),
            ("turn_in_place_deg", &mut c.turn_in_place_deg),
            ("search_after_s", &mut c.search_after_s),
            ("search_rad_s", &mut c.search_rad_s),
            ("search_max_s", &mut c.search_max_s),
            ("rate_hz", &mut rate),
        ],
        issues,
    );
    if !(rate.is_finite() && (1.0..=1000.0).contains(&rate)) {
        issues.push(ConfigIssue::new(
            "control.rate_hz",
            format!("must be a number of cycles per second in 1..=1000, got {rate}"),
        ));
        rate = DEFAULT_RATE_HZ;
    }
    if let Err(e) = c.validate() {
        if !issues.iter().any(|i| i.key == e.key) {
            issues.push(ConfigIssue::new(e.key, e.problem));
        }
        return (ControlConfig::default(), rate);
    }
    (c, rate)
}

/// `[motors]`.
pub fn motors(table: toml::Table, issues: &mut Vec<ConfigIssue>) -> MotorsConfig {
    let cfg: MotorsConfig = match toml::Value::Table(table).try_into() {
        Ok(c) => c,
        Err(e) => {
            issues.push(ConfigIssue::new("motors", e.message().to_string()));
            return MotorsConfig::default();
        }
    };
    let found = cfg.validate();
    if found.is_empty() {
        cfg
    } else {
        for i in found {
            issues.push(ConfigIssue::new(i.key.clone(), i.problem.to_string()));
        }
        MotorsConfig::default()
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    fn table(text: &str) -> toml::Table {
        toml::from_str(text).unwrap()
    }

    #[test]
    fn numbers_integers_unknown_keys_and_ranges() {
        let mut issues = Vec::new();
        let (c, rate) = control(
            table("follow_distance_m = 2\nheading_kp = 3.5\nrate_hz = 50\n"),
            &mut issues,
        );
        assert!(issues.is_empty(), "{issues:?}");
        assert_eq!(rate, 50.0);
        assert_eq!((c.follow_distance_m, c.heading.kp), (2.0, 3.5));
        let mut issues = Vec::new();
        control(
            table("follow = 1\nmax_linear_m_s = \"fast\"\nmin_distance_m = 5\n"),
            &mut issues,
        );
        let keys: Vec<&str> = issues.iter().map(|i| i.key.as_str()).collect();
        assert_eq!(
            keys,
            [
                "control.follow",
                "control.max_linear_m_s",
                "control.min_distance_m"
            ]
        );
        let mut issues = Vec::new();
        let t = tracking(
            table("full_frame_every = 5\nlost_timeout_s = 1\n"),
            &mut issues,
        );
        assert!(issues.is_empty(), "{issues:?}");
        assert_eq!((t.full_frame_every, t.lost_timeout_s), (5, 1.0));
        let mut issues = Vec::new();
        tracking(table("full_frame_every = 2.5\n"), &mut issues);
        assert_eq!(issues[0].key, "tracking.full_frame_every");
    }

    #[test]
    fn motors_are_the_motor_crates_rules() {
        let mut issues = Vec::new();
        let m = motors(
            table("driver = \"mock\"\nwheel_base_m = 0.2\n"),
            &mut issues,
        );
        assert!(issues.is_empty(), "{issues:?}");
        assert_eq!(m.wheel_base_m, 0.2);
        let mut issues = Vec::new();
        motors(table("driver = \"l298n\"\n"), &mut issues);
        assert!(
            issues.iter().all(|i| i.key.starts_with("motors")),
            "{issues:?}"
        );
        assert!(!issues.is_empty());
        let mut issues = Vec::new();
        motors(table("wheels = 3\n"), &mut issues);
        assert_eq!(issues[0].key, "motors");
        assert!(issues[0].problem.contains("wheels"), "{issues:?}");
    }
}
