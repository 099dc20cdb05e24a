//! Scenarios of the closed-loop simulator: how long, how fast the camera runs, the robot's
//! physical parameters, the marker's path (waypoints walked at given speeds, with pauses),
//! and the intervals in which something hides the marker. A scenario is a TOML file (the
//! format is documented in `docs/simulation.md`); the shipped ones live under `scenarios/` at
//! the repository root and are embedded here, so [`Scenario::builtin`] works from any
//! directory.
//!
//! [`MarkerWalker`] moves the marker along the path in simulated time: it walks each leg in
//! a straight line at the leg's speed, then waits for the leg's pause; its walking direction
//! turns towards each new leg at most at `turn_rate_deg_s` (a person does not spin on the
//! spot), and the print faces either back along the walking direction (worn on a person's
//! back) or the robot (held towards it).

use serde::Deserialize;

use crate::robot::RobotParams;
use crate::world::{wrap_angle, CameraMount, MarkerPlacement, Pose2};
use crate::SimError;

/// The shipped scenarios: (name, TOML text).
pub const BUILTIN: [(&str, &str); 5] = [
    ("straight", include_str!("../../../scenarios/straight.toml")),
    ("turns", include_str!("../../../scenarios/turns.toml")),
    (
        "stop_and_go",
        include_str!("../../../scenarios/stop_and_go.toml"),
    ),
    (
        "occlusion",
        include_str!("../../../scenarios/occlusion.toml"),
    ),
    (
        "leave_view",
        include_str!("../../../scenarios/leave_view.toml"),
    ),
];

/// The scenario `follower sim` runs when none is named.
pub const DEFAULT_SCENARIO: &str = "straight";

/// Which way the marker's print faces.
#[derive(Clone, Copy, Debug, Default, PartialEq, Eq, Deserialize)]
#[serde(rename_all = "snake_case")]
pub enum Facing {
    /// Back along the walking direction: the marker is worn on the back of a walking person.
    #[default]
    Back,
    /// Always squarely towards the robot's camera: the marker is held towards it.
    Robot,
}

/// The robot's settings in a scenario; unset values come from the configuration (wheel base,
/// maximum wheel speed) or [`RobotParams::default`] and [`CameraMount::default`].
#[derive(Clone, Debug, Default, PartialEq, Deserialize)]
#[serde(deny_unknown_fields)]
pub struct RobotSection {
    /// Start position of the axle's midpoint, metres [default: (0, 0)].
    pub start: Option<[f64; 2]>,
    /// Start heading, degrees counter-clockwise from +x [default: 0].
    pub heading_deg: Option<f64>,
    /// Wheel base, metres [default: the configuration's `[motors] wheel_base_m`].
    pub wheel_base_m: Option<f64>,
    /// Wheel speed at full duty, m/s [default: `[motors] max_wheel_speed_m_s`].
    pub max_wheel_speed_m_s: Option<f64>,
    /// Motor time constant, seconds [default: 0.1].
    pub time_constant_s: Option<f64>,
    /// Relative wheel-speed noise (standard deviation) [default: 0.02].
    pub speed_noise: Option<f64>,
    /// Command latency, frames [default: 1].
    pub latency_frames: Option<usize>,
    /// Motor deadband, duty [default: 0].
    pub deadband_duty: Option<f64>,
    /// Per-wheel speed gain (left, right) [default: (1, 1)].
    pub wheel_gain: Option<[f64; 2]>,
    /// Camera ahead of the axle, metres [default: 0.08].
    pub camera_forward_m: Option<f64>,
    /// Camera height above the floor, metres [default: 0.25].
    pub camera_height_m: Option<f64>,
}

/// One leg of the marker's path.
#[derive(Clone, Copy, Debug, PartialEq, Deserialize)]
#[serde(deny_unknown_fields)]
pub struct Leg {
    /// Where the leg ends, metres (the same point as the previous one: a pause only).
    pub to: [f64; 2],
    /// Walking speed along it, m/s.
    pub speed_m_s: f64,
    /// Wait this long at its end, seconds [default: 0].
    #[serde(default)]
    pub pause_s: f64,
}

/// The marker in a scenario.
#[derive(Clone, Debug, PartialEq, Deserialize)]
#[serde(deny_unknown_fields)]
pub struct MarkerSection {
    /// Start position of the print's centre, metres.
    pub start: [f64; 2],
    /// Height of the print's centre above the floor, metres [default: 0.25].
    pub height_m: Option<f64>,
    /// Which way the print faces [default: back].
    #[serde(default)]
    pub facing: Facing,
    /// Initial walking direction, degrees [default: towards the first leg's end].
    pub heading_deg: Option<f64>,
    /// Fastest change of walking direction, degrees per second [default: 90].
    pub turn_rate_deg_s: Option<f64>,
    /// Wait this long before the first leg, seconds [default: 0].
    #[serde(default)]
    pub start_pause_s: f64,
    /// The legs, walked in order; after the last the marker stands still.
    #[serde(default)]
    pub legs: Vec<Leg>,
}

/// An interval of simulated time during which the marker is hidden (not rendered).
#[derive(Clone, Copy, Debug, PartialEq, Deserialize)]
#[serde(deny_unknown_fields)]
pub struct Occlusion {
    /// Start, seconds.
    pub start_s: f64,
    /// End, seconds (exclusive).
    pub end_s: f64,
}

/// A simulation scenario.
#[derive(Clone, Debug, PartialEq, Deserialize)]
#[serde(deny_unknown_fields)]
pub struct Scenario {
    /// Name (the built-in name, or the file's stem when read from a file) [default: set by
    /// the loader].
    #[serde(default)]
    pub name: String,
    /// One line on what the scenario shows.
    #[serde(default)]
    pub description: String,
    /// Simulated time, seconds.
    pub duration_s: f64,
    /// Camera frame rate (the simulation's time step is one frame) [default: 30].
    pub fps: Option<f64>,
    /// Seed of every random choice (background, sensor noise, wheel noise) [default: 1].
    pub seed: Option<u64>,
    /// The distance error counts from the first frame within 10 % of the follow distance, or
    /// from this time at the latest, seconds [default: 2].
    pub settle_s: Option<f64>,
    /// The robot.
    #[serde(default)]
    pub robot: RobotSection,
    /// The marker and its path.
    pub marker: MarkerSection,
    /// When the marker is hidden.
    #[serde(default)]
    pub occlusions: Vec<Occlusion>,
}

/// Largest simulated duration, seconds (an hour).
pub const MAX_DURATION_S: f64 = 3600.0;

fn finite_in(key: &str, v: f64, lo: f64, hi: f64) -> Result<(), SimError> {
    if v.is_finite() && (lo..=hi).contains(&v) {
        Ok(())
    } else {
        Err(SimError::new(
            key,
            format!("must be in {lo}..={hi}, got {v}"),
        ))
    }
}

fn finite_point(key: &str, p: [f64; 2]) -> Result<(), SimError> {
    for v in p {
        finite_in(key, v, -1e4, 1e4)?;
    }
    Ok(())
}

impl Scenario {
    /// Parses and checks the TOML text of a scenario called `name` (used when the text sets
    /// no name).
    pub fn from_toml(text: &str, name: &str) -> Result<Self, SimError> {
        let mut s: Scenario = toml::from_str(text)?;
        if s.name.is_empty() {
            s.name = name.to_string();
        }
        s.validate()?;
        Ok(s)
    }

    /// The shipped scenario called `name`.
    pub fn builtin(name: &str) -> Result<Self, SimError> {
        match BUILTIN.iter().find(|(n, _)| *n == name) {
            Some((n, text)) => Self::from_toml(text, n),
            None => Err(SimError::UnknownScenario {
                name: name.to_string(),
                known: BUILTIN.map(|(n, _)| n).join(", "),
            }),
        }
    }

    /// Checks every value; the error names the key.
    pub fn validate(&self) -> Result<(), SimError> {
        finite_in("duration_s", self.duration_s, 0.0, MAX_DURATION_S)?;
        if self.duration_s <= 0.0 {
            return Err(SimError::new("duration_s", "must be above 0"));
        }
        finite_in("fps", self.fps(), 1.0, 1000.0)?;
        finite_in("settle_s", self.settle_s(), 0.0, MAX_DURATION_S)?;
        let r = &self.robot;
        if let Some(p) = r.start {
            finite_point("robot.start", p)?;
        }
        finite_in("robot.heading_deg", r.heading_deg.unwrap_or(0.0), -1e4, 1e4)?;
        finite_in(
            "robot.camera_forward_m",
            r.camera_forward_m.unwrap_or(0.0),
            -5.0,
            5.0,
        )?;
        finite_in(
            "robot.camera_height_m",
            r.camera_height_m.unwrap_or(0.25),
            0.0,
            10.0,
        )?;
        // The rest of the robot is checked with the configuration's defaults filled in.
        self.robot_params(0.15, 0.5).validate()?;
        let m = &self.marker;
        finite_point("marker.start", m.start)?;
        finite_in("marker.height_m", m.height_m.unwrap_or(0.25), 0.0, 10.0)?;
        finite_in(
            "marker.heading_deg",
            m.heading_deg.unwrap_or(0.0),
            -1e4,
            1e4,
        )?;
        finite_in(
            "marker.turn_rate_deg_s",
            m.turn_rate_deg_s.unwrap_or(90.0),
            1.0,
            1e5,
        )?;
        finite_in("marker.start_pause_s", m.start_pause_s, 0.0, MAX_DURATION_S)?;
        for (i, leg) in m.legs.iter().enumerate() {
            finite_point(&format!("marker.legs[{i}].to"), leg.to)?;
            finite_in(
                &format!("marker.legs[{i}].speed_m_s"),
                leg.speed_m_s,
                1e-3,
                20.0,
            )?;
            finite_in(
                &format!("marker.legs[{i}].pause_s"),
                leg.pause_s,
                0.0,
                MAX_DURATION_S,
            )?;
        }
        for (i, o) in self.occlusions.iter().enumerate() {
            finite_in(
                &format!("occlusions[{i}].start_s"),
                o.start_s,
                0.0,
                MAX_DURATION_S,
            )?;
            finite_in(
                &format!("occlusions[{i}].end_s"),
                o.end_s,
                0.0,
                MAX_DURATION_S,
            )?;
            if o.end_s <= o.start_s {
                return Err(SimError::new(
                    format!("occlusions[{i}].end_s"),
                    format!("must be after start_s ({}), got {}", o.start_s, o.end_s),
                ));
            }
        }
        Ok(())
    }

    /// Frames per second.
    pub fn fps(&self) -> f64 {
        self.fps.unwrap_or(30.0)
    }

    /// The seed.
    pub fn seed(&self) -> u64 {
        self.seed.unwrap_or(1)
    }

    /// When the distance error counts from at the latest, seconds.
    pub fn settle_s(&self) -> f64 {
        self.settle_s.unwrap_or(2.0)
    }

    /// Number of simulated frames (steps).
    pub fn frames(&self) -> usize {
        // Validated: duration and fps are finite and bounded, so this fits.
        (self.duration_s * self.fps()).round().max(1.0) as usize
    }

    /// The robot's parameters, with the configuration's wheel base and maximum wheel speed
    /// where the scenario sets none.
    pub fn robot_params(&self, wheel_base_m: f64, max_wheel_speed_m_s: f64) -> RobotParams {
        let d = RobotParams::default();
        let r = &self.robot;
        RobotParams {
            wheel_base_m: r.wheel_base_m.unwrap_or(wheel_base_m),
            max_wheel_speed_m_s: r.max_wheel_speed_m_s.unwrap_or(max_wheel_speed_m_s),
            time_constant_s: r.time_constant_s.unwrap_or(d.time_constant_s),
            speed_noise: r.speed_noise.unwrap_or(d.speed_noise),
            latency_frames: r.latency_frames.unwrap_or(d.latency_frames),
            deadband_duty: r.deadband_duty.unwrap_or(d.deadband_duty),
            wheel_gain: r.wheel_gain.unwrap_or(d.wheel_gain),
        }
    }

    /// Where the robot starts.
    pub fn robot_start(&self) -> Pose2 {
        let [x, y] = self.robot.start.unwrap_or([0.0, 0.0]);
        Pose2::new(x, y, self.robot.heading_deg.unwrap_or(0.0).to_radians())
    }

    /// Where the camera sits on the robot.
    pub fn camera_mount(&self) -> CameraMount {
        let d = CameraMount::default();
        CameraMount {
            forward_m: self.robot.camera_forward_m.unwrap_or(d.forward_m),
            height_m: self.robot.camera_height_m.unwrap_or(d.height_m),
        }
    }

    /// Whether an occlusion hides the marker at `t_s`.
    pub fn occluded(&self, t_s: f64) -> bool {
        self.occlusions
            .iter()
            .any(|o| t_s >= o.start_s && t_s < o.end_s)
    }
}

/// The marker moving along a scenario's path.
#[derive(Clone, Debug)]
pub struct MarkerWalker {
    legs: Vec<Leg>,
    facing: Facing,
    height_m: f64,
    turn_rate_rad_s: f64,
    position: [f64; 2],
    /// Current walking direction, radians.
    heading_rad: f64,
    /// Index of the leg being walked (or paused at the end of); `legs.len()` when done. A
    /// start pause is an extra first leg of no length.
    leg: usize,
    /// Pause left before walking on, seconds.
    pause_left_s: f64,
    /// Whether the current leg has been walked (and its pause is under way).
    arrived: bool,
    speed_m_s: f64,
}

impl MarkerWalker {
    /// The marker at the start of `scenario`'s path.
    pub fn new(scenario: &Scenario) -> Self {
        let m = &scenario.marker;
        let first_dir = m
            .legs
            .iter()
            .map(|l| [l.to[0] - m.start[0], l.to[1] - m.start[1]])
            .find(|d| d[0].hypot(d[1]) > 1e-9)
            .map_or(0.0, |d| d[1].atan2(d[0]));
        // A start pause is a leg of no length at the start.
        let mut legs = Vec::with_capacity(m.legs.len() + 1);
        if m.start_pause_s > 0.0 {
            legs.push(Leg {
                to: m.start,
                speed_m_s: 1.0,
                pause_s: m.start_pause_s,
            });
        }
        legs.extend_from_slice(&m.legs);
        Self {
            legs,
            facing: m.facing,
            height_m: m.height_m.unwrap_or(0.25),
            turn_rate_rad_s: m.turn_rate_deg_s.unwrap_or(90.0).to_radians(),
            position: m.start,
            heading_rad: m.heading_deg.map_or(first_dir, f64::to_radians),
            leg: 0,
            pause_left_s: 0.0,
            arrived: false,
            speed_m_s: 0.0,
        }
    }

    /// The marker's walking direction, radians.
    pub fn heading_rad(&self) -> f64 {
        self.heading_rad
    }

    /// The marker's current walking speed, m/s (0 while pausing or done).
    pub fn speed_m_s(&self) -> f64 {
        self.speed_m_s
    }

    /// Where the marker is and which way its print faces, for a robot camera at `camera`
    /// (used when the print faces the robot).
    pub fn placement(&self, camera: [f64; 2]) -> MarkerPlacement {
        let facing_rad = match self.facing {
            Facing::Back => wrap_angle(self.heading_rad + std::f64::consts::PI),
            Facing::Robot => {
                let d = [camera[0] - self.position[0], camera[1] - self.position[1]];
                if d[0].hypot(d[1]) > 1e-9 {
                    d[1].atan2(d[0])
                } else {
                    wrap_angle(self.heading_rad + std::f64::consts::PI)
                }
            }
        };
        MarkerPlacement {
            position: self.position,
            height_m: self.height_m,
            facing_rad,
        }
    }

    /// Moves the marker on by `dt_s` seconds.
    pub fn step(&mut self, dt_s: f64) {
        if !(dt_s.is_finite() && dt_s > 0.0) {
            return;
        }
        let mut left = dt_s;
        let mut walked = 0.0;
        // Bounded: each pass either uses up the time or finishes a leg or a pause.
        for _ in 0..=(2 * self.legs.len() + 2) {
            if left <= 0.0 {
                break;
            }
            let Some(leg) = self.legs.get(self.leg).copied() else {
                break;
            };
            if self.arrived {
                let wait = self.pause_left_s.min(left);
                self.pause_left_s -= wait;
                left -= wait;
                if self.pause_left_s <= 0.0 {
                    self.leg += 1;
                    self.arrived = false;
                }
                continue;
            }
            let d = [leg.to[0] - self.position[0], leg.to[1] - self.position[1]];
            let remaining = d[0].hypot(d[1]);
            let target_heading = if remaining > 1e-9 {
                d[1].atan2(d[0])
            } else {
                self.heading_rad
            };
            self.turn_towards(target_heading, left);
            let reach = leg.speed_m_s * left;
            if reach >= remaining {
                self.position = leg.to;
                left -= remaining / leg.speed_m_s;
                walked += remaining;
                self.arrived = true;
                self.pause_left_s = leg.pause_s;
            } else {
                self.position = [
                    self.position[0] + d[0] / remaining * reach,
                    self.position[1] + d[1] / remaining * reach,
                ];
                walked += reach;
                left = 0.0;
            }
        }
        self.speed_m_s = walked / dt_s;
    }

    fn turn_towards(&mut self, target: f64, dt_s: f64) {
        let diff = wrap_angle(target - self.heading_rad);
        let max = self.turn_rate_rad_s * dt_s;
        self.heading_rad = wrap_angle(self.heading_rad + diff.clamp(-max, max));
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    fn scenario(text: &str) -> Result<Scenario, SimError> {
        Scenario::from_toml(text, "test")
    }

    const WALK: &str = r#"
        duration_s = 10
        [marker]
        start = [1, 0]
        turn_rate_deg_s = 90
        legs = [
            { to = [2, 0], speed_m_s = 0.5, pause_s = 1 },
            { to = [2, 1], speed_m_s = 0.25 },
        ]
    "#;

    #[test]
    fn every_builtin_scenario_parses() {
        for (name, _) in BUILTIN {
            let s = Scenario::builtin(name).unwrap();
            assert_eq!(s.name, name);
            assert!(!s.description.is_empty(), "{name} needs a description");
            assert!(s.frames() > 0);
        }
        assert!(matches!(
            Scenario::builtin("nope"),
            Err(SimError::UnknownScenario { .. })
        ));
    }

    #[test]
    fn the_walker_walks_pauses_and_turns_gradually() {
        let s = scenario(WALK).unwrap();
        assert_eq!((s.fps(), s.seed(), s.frames()), (30.0, 1, 300));
        let mut w = MarkerWalker::new(&s);
        assert!(w.heading_rad().abs() < 1e-12);
        let at = |w: &MarkerWalker| w.placement([0.0, 0.0]).position;
        // 2 s at 0.5 m/s: at the end of leg 0 (2, 0).
        for _ in 0..16 {
            w.step(0.125);
        }
        assert!((at(&w)[0] - 2.0).abs() < 1e-12);
        // Pausing for 1 s.
        for _ in 0..7 {
            w.step(0.125);
        }
        assert!((at(&w)[0] - 2.0).abs() < 1e-12 && at(&w)[1].abs() < 1e-12);
        assert_eq!(w.speed_m_s(), 0.0);
        w.step(0.125);
        // Then north at 0.25 m/s, turning at 90 deg/s: after 0.5 s, 45 degrees.
        for _ in 0..4 {
            w.step(0.125);
        }
        assert!((w.heading_rad().to_degrees() - 45.0).abs() < 1e-6);
        assert!((at(&w)[1] - 0.125).abs() < 1e-9);
        // Facing back: the print looks against the walking direction.
        let p = w.placement([0.0, 0.0]);
        assert!(
            (wrap_angle(p.facing_rad - w.heading_rad()).abs() - std::f64::consts::PI).abs() < 1e-9
        );
        // Long after: standing at the last point.
        for _ in 0..100 {
            w.step(0.1);
        }
        assert!((at(&w)[0] - 2.0).abs() < 1e-9 && (at(&w)[1] - 1.0).abs() < 1e-9);
    }

    #[test]
    fn a_start_pause_and_facing_the_robot() {
        let s = scenario(
            r#"
            duration_s = 5
            [marker]
            start = [1, 0]
            facing = "robot"
            start_pause_s = 1.0
            legs = [{ to = [2, 0], speed_m_s = 1.0 }]
        "#,
        )
        .unwrap();
        let mut w = MarkerWalker::new(&s);
        w.step(0.5);
        assert_eq!(w.placement([0.0, 0.0]).position, [1.0, 0.0]);
        w.step(1.0);
        assert!((w.placement([0.0, 0.0]).position[0] - 1.5).abs() < 1e-9);
        // The print looks at the camera, wherever it is.
        let p = w.placement([1.5, 3.0]);
        assert!((p.facing_rad - std::f64::consts::FRAC_PI_2).abs() < 1e-9);
    }

    #[test]
    fn occlusions_and_bad_scenarios() {
        let s = scenario(&format!(
            "{WALK}\n[[occlusions]]\nstart_s = 2\nend_s = 2.5\n"
        ))
        .unwrap();
        assert!(!s.occluded(1.99) && s.occluded(2.0) && s.occluded(2.4) && !s.occluded(2.5));
        for (text, key) in [
            ("duration_s = 0\n[marker]\nstart = [1, 0]\n", "duration_s"),
            ("duration_s = 5\nfps = 0\n[marker]\nstart = [1, 0]\n", "fps"),
            (
                "duration_s = 5\n[robot]\ntime_constant_s = -1\n[marker]\nstart = [1, 0]\n",
                "robot.time_constant_s",
            ),
            (
                "duration_s = 5\n[marker]\nstart = [1, 0]\nlegs = [{ to = [2, 0], speed_m_s = 0 }]\n",
                "marker.legs[0].speed_m_s",
            ),
            (
                "duration_s = 5\n[marker]\nstart = [1, 0]\n[[occlusions]]\nstart_s = 2\nend_s = 1\n",
                "occlusions[0].end_s",
            ),
        ] {
            match scenario(text) {
                Err(SimError::Invalid(issue)) => assert_eq!(issue.key, key),
                other => panic!("{key}: {other:?}"),
            }
        }
        // Unknown keys and broken TOML are parse errors naming the problem.
        let e = scenario("duration_s = 5\nspeed = 3\n[marker]\nstart = [1, 0]\n").unwrap_err();
        assert!(matches!(e, SimError::Parse { .. }) && e.to_string().contains("speed"));
        assert!(matches!(
            scenario("duration_s = ["),
            Err(SimError::Parse { .. })
        ));
    }
}
