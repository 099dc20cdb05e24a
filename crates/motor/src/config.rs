//! The `[motors]` table of `follower.toml` as typed settings ([`MotorsConfig`]; the runtime's
//! configuration reader fills them from the file), a [`MotorsConfig::validate`] that lists
//! every problem as a [`ConfigIssue`] named by its full key (`motors.left.pwm_pin`), and
//! [`MotorsConfig::build`] that turns a valid table into the guard settings, the mixer and the
//! pin plan. `docs/wiring.md` documents every key, with one block per board (those blocks are
//! parsed by the runtime's configuration tests).

use std::time::Duration;

pub use follower_core::ConfigIssue;

use crate::plan::{
    Board, PinPlan, PlanIssue, PlanProblem, PlanRequest, PlanWarning, PwmLayout, PwmMode, SidePins,
};
use crate::safety::GuardConfig;
use crate::shaping::{DutyRange, Mixer, ShapingConfig, SlewLimiter};
use crate::StopMode;

/// Which backend drives the motors.
#[derive(Clone, Copy, Debug, Default, PartialEq, Eq, serde::Deserialize)]
#[serde(rename_all = "lowercase")]
pub enum DriverKind {
    /// The recording mock (no hardware): the default, so a config without `[motors]` never
    /// moves anything.
    #[default]
    Mock,
    /// An L298N board.
    L298n,
    /// A TB6612FNG board.
    Tb6612fng,
    /// A DRV8833 board.
    Drv8833,
}

impl DriverKind {
    /// The board, or None for the mock.
    pub fn board(self) -> Option<Board> {
        match self {
            DriverKind::Mock => None,
            DriverKind::L298n => Some(Board::L298n),
            DriverKind::Tb6612fng => Some(Board::Tb6612fng),
            DriverKind::Drv8833 => Some(Board::Drv8833),
        }
    }
}

/// Which GPIO backend opens the pins of a board (`[motors] backend`).
#[derive(Clone, Copy, Debug, Default, PartialEq, Eq, serde::Deserialize)]
#[serde(rename_all = "lowercase")]
pub enum Backend {
    /// The GPIO character device (`gpiochip`, uAPI v2) and the kernel's PWM sysfs: any Pi
    /// and any other Linux board (cargo feature `gpiocdev`).
    #[default]
    Gpiocdev,
    /// rppal: `/dev/gpiomem` and the Pi's PWM sysfs; Raspberry Pi only (cargo feature
    /// `rppal`).
    Rppal,
}

impl std::fmt::Display for Backend {
    fn fmt(&self, f: &mut std::fmt::Formatter<'_>) -> std::fmt::Result {
        f.write_str(match self {
            Backend::Gpiocdev => "gpiocdev",
            Backend::Rppal => "rppal",
        })
    }
}

/// The default `gpiochip`: the header's GPIO controller on the Pi 1-4, and on the Pi 5 (RP1)
/// with current Raspberry Pi OS kernels (earlier ones: `/dev/gpiochip4`; see `docs/wiring.md`).
pub const DEFAULT_GPIOCHIP: &str = "/dev/gpiochip0";

/// The Raspberry Pi model, for its PWM pin mapping.
#[derive(Clone, Copy, Debug, Default, PartialEq, Eq, serde::Deserialize)]
#[serde(rename_all = "lowercase")]
pub enum PiModel {
    /// Detected at run time; checked against the Pi 2/3/4 rules (the stricter ones) when
    /// validating without hardware.
    #[default]
    Auto,
    /// Pi 2 (BCM2836/7).
    Pi2,
    /// Pi 3, Zero 2 W (BCM2837).
    Pi3,
    /// Pi 4, Pi 400, CM4 (BCM2711).
    Pi4,
    /// Pi 5, Pi 500, CM5 (BCM2712 + RP1).
    Pi5,
}

impl PiModel {
    /// The PWM layout, or None for `auto`.
    pub fn layout(self) -> Option<PwmLayout> {
        match self {
            PiModel::Auto => None,
            PiModel::Pi2 | PiModel::Pi3 | PiModel::Pi4 => Some(PwmLayout::Bcm283x),
            PiModel::Pi5 => Some(PwmLayout::Rp1),
        }
    }
}

/// One motor's pins (`[motors.left]`, `[motors.right]`).
#[derive(Clone, Copy, Debug, Default, PartialEq, Eq)]
pub struct SideConfig {
    /// L298N ENA/ENB or TB6612FNG PWMA/PWMB (BCM number).
    pub pwm_pin: Option<u32>,
    /// IN1/IN3, AIN1/BIN1 (BCM number; a PWM input on the DRV8833).
    pub in1_pin: Option<u32>,
    /// IN2/IN4, AIN2/BIN2 (BCM number; a PWM input on the DRV8833).
    pub in2_pin: Option<u32>,
    /// Reverse this motor (wired or mounted the other way round).
    pub invert: bool,
}

/// The `[motors]` table. Every key has a default; see `docs/wiring.md`.
#[derive(Clone, Debug, PartialEq)]
pub struct MotorsConfig {
    /// Backend: `mock`, `l298n`, `tb6612fng`, `drv8833`.
    pub driver: DriverKind,
    /// GPIO backend for a board: `gpiocdev` (default) or `rppal`.
    pub backend: Backend,
    /// The GPIO character device of the `gpiocdev` backend; pin numbers are its line
    /// offsets (BCM numbers on a Pi).
    pub gpiochip: std::path::PathBuf,
    /// `auto`, `pi2`, `pi3`, `pi4`, `pi5`.
    pub pi_model: PiModel,
    /// `auto` (hardware where possible), `hardware`, `software`.
    pub pwm: PwmMode,
    /// PWM frequency, Hz.
    pub pwm_frequency_hz: f64,
    /// `coast` or `brake`.
    pub stop_mode: StopMode,
    /// Dead-man timeout, ms.
    pub timeout_ms: u64,
    /// Ramp step period, ms.
    pub tick_ms: u64,
    /// Time at zero when a wheel reverses, ms.
    pub reversal_dwell_ms: u64,
    /// Deadband compensation: the smallest duty that moves a wheel, 0..max_duty.
    pub min_duty: f64,
    /// Maximum duty, 0..=1.
    pub max_duty: f64,
    /// Ramp limit, duty per second (infinite: no ramp; absent: `max_accel_m_s2 /
    /// max_wheel_speed_m_s`, the robot's acceleration limit as a duty rate).
    pub slew_per_s: Option<f64>,
    /// The robot's acceleration limit, m/s² per wheel: the default ramp, and what the
    /// control law plans its starts with.
    pub max_accel_m_s2: f64,
    /// The braking limit, m/s² per wheel: how fast the ramp lets a wheel slow down, and the
    /// braking the control law plans with (absent: [`BRAKE_OVER_ACCEL`] times
    /// `max_accel_m_s2`; never below it).
    pub max_decel_m_s2: Option<f64>,
    /// Motor lag: the time constant of a wheel's first-order speed response to a duty step,
    /// seconds (the control law's model of its own speed).
    pub lag_s: f64,
    /// Distance between the wheels' contact points, m.
    pub wheel_base_m: f64,
    /// Wheel speed at full duty, m/s.
    pub max_wheel_speed_m_s: f64,
    /// TB6612FNG STBY (BCM number).
    pub standby_pin: Option<u32>,
    /// Left motor.
    pub left: SideConfig,
    /// Right motor.
    pub right: SideConfig,
}

impl Default for MotorsConfig {
    fn default() -> Self {
        Self {
            driver: DriverKind::Mock,
            backend: Backend::Gpiocdev,
            gpiochip: std::path::PathBuf::from(DEFAULT_GPIOCHIP),
            pi_model: PiModel::Auto,
            pwm: PwmMode::Auto,
            pwm_frequency_hz: 1000.0,
            stop_mode: StopMode::Coast,
            timeout_ms: 250,
            tick_ms: 10,
            reversal_dwell_ms: 20,
            min_duty: 0.0,
            max_duty: 1.0,
            slew_per_s: None,
            max_accel_m_s2: DEFAULT_MAX_ACCEL_M_S2,
            max_decel_m_s2: None,
            lag_s: DEFAULT_LAG_S,
            wheel_base_m: 0.15,
            max_wheel_speed_m_s: 0.5,
            standby_pin: None,
            left: SideConfig::default(),
            right: SideConfig::default(),
        }
    }
}

/// The default `max_accel_m_s2`: a small robot's wheels reach 0.5 m/s in 1/6 s; with the
/// default 0.5 m/s wheels, a default ramp of 6 duty per second (stop to full in 5 commands at
/// 30 Hz instead of one).
pub const DEFAULT_MAX_ACCEL_M_S2: f64 = 3.0;

/// The default braking limit over the acceleration limit: a wheel may slow down twice as
/// fast as it speeds up (slowing down is never the less safe way; a safety stop skips the
/// ramp altogether).
pub const BRAKE_OVER_ACCEL: f64 = 2.0;

/// The default `lag_s`: a small geared DC motor's speed time constant.
pub const DEFAULT_LAG_S: f64 = 0.1;

/// The table name every key is reported under.
pub const TABLE: &str = "motors";

/// A pin-plan problem as an issue of the table, its key and the other keys it names given
/// the table prefix.
fn plan_issue(i: PlanIssue) -> ConfigIssue {
    let problem = match i.problem {
        PlanProblem::Reused { bcm, other } => {
            format!("BCM {bcm} is already used as {TABLE}.{other}")
        }
        PlanProblem::SharedChannel {
            bcm,
            other,
            other_bcm,
            channel,
        } => format!("BCM {bcm} and {TABLE}.{other}: BCM {other_bcm} share PWM channel {channel}"),
        p => p.to_string(),
    };
    ConfigIssue::new(i.key.to_string(), problem).within(TABLE)
}

/// Everything a valid `[motors]` table yields.
#[derive(Clone, Debug, PartialEq)]
pub struct MotorSetup {
    /// Dead-man, tick and shaping for [`crate::MotorGuard::spawn`].
    pub guard: GuardConfig,
    /// Mixing of (linear, angular) velocities.
    pub mixer: Mixer,
    /// The pin plan, None for the mock.
    pub plan: Option<PinPlan>,
}

impl MotorSetup {
    /// The plan's warnings, as full keys and texts (boot-high pins, software-PWM fallbacks).
    pub fn warnings(&self) -> Vec<(String, PlanWarning)> {
        self.plan
            .iter()
            .flat_map(|p| p.warnings())
            .map(|w| {
                let key = match w {
                    PlanWarning::BootHigh { key, .. }
                    | PlanWarning::SoftwareFallback { key, .. } => *key,
                };
                (format!("{TABLE}.{key}"), *w)
            })
            .collect()
    }
}

fn finite_positive(v: f64) -> bool {
    v.is_finite() && v > 0.0
}

impl MotorsConfig {
    /// The ramp, duty per second: `slew_per_s`, or the acceleration limit as a duty rate.
    pub fn ramp_per_s(&self) -> f64 {
        self.slew_per_s
            .unwrap_or(self.max_accel_m_s2 / self.max_wheel_speed_m_s)
    }

    /// The acceleration the robot can follow, m/s²: `max_accel_m_s2`, or less when the ramp
    /// (`slew_per_s`) is slower.
    pub fn accel_m_s2(&self) -> f64 {
        self.max_accel_m_s2
            .min(self.ramp_per_s() * self.max_wheel_speed_m_s)
    }

    /// The braking limit over the acceleration limit (`max_decel_m_s2 / max_accel_m_s2`, or
    /// [`BRAKE_OVER_ACCEL`]); at least 1.
    fn brake_ratio(&self) -> f64 {
        self.max_decel_m_s2
            .map_or(BRAKE_OVER_ACCEL, |d| d / self.max_accel_m_s2)
            .max(1.0)
    }

    /// The ramp where a wheel slows down, duty per second: the ramp times the braking ratio.
    pub fn brake_per_s(&self) -> f64 {
        self.ramp_per_s() * self.brake_ratio()
    }

    /// The braking the robot can follow, m/s²: [`MotorsConfig::accel_m_s2`] times the
    /// braking ratio.
    pub fn decel_m_s2(&self) -> f64 {
        self.accel_m_s2() * self.brake_ratio()
    }

    /// Every problem in the table (empty when valid), checked against the Pi model's PWM
    /// rules (`auto`: the Pi 2/3/4 rules, which are the stricter).
    pub fn validate(&self) -> Vec<ConfigIssue> {
        match self.build(self.pi_model.layout().unwrap_or(PwmLayout::Bcm283x)) {
            Ok(_) => Vec::new(),
            Err(issues) => issues,
        }
    }

    /// The guard settings, mixer and pin plan for a Pi with `layout` (for `pi_model =
    /// "auto"`, pass the detected one), or every problem found.
    pub fn build(&self, layout: PwmLayout) -> Result<MotorSetup, Vec<ConfigIssue>> {
        let mut issues = Vec::new();
        let mut bad =
            |key: &str, text: &str| issues.push(ConfigIssue::new(key, text).within(TABLE));
        if !(1..=10_000).contains(&self.timeout_ms) {
            bad("timeout_ms", "must be 1..=10000 ms");
        }
        if !(1..=100).contains(&self.tick_ms) || self.tick_ms >= self.timeout_ms.max(1) {
            bad("tick_ms", "must be 1..=100 ms and below timeout_ms");
        }
        if self.reversal_dwell_ms > 1000 {
            bad("reversal_dwell_ms", "must be at most 1000 ms");
        }
        let max_ok = finite_positive(self.max_duty) && self.max_duty <= 1.0;
        if !max_ok {
            bad("max_duty", "must be above 0 and at most 1");
        }
        if !(self.min_duty >= 0.0 && (!max_ok || self.min_duty < self.max_duty)) {
            bad("min_duty", "must be at least 0 and below max_duty");
        }
        if self.slew_per_s.is_some_and(|s| s.is_nan() || s <= 0.0) {
            bad(
                "slew_per_s",
                "must be a positive number of duty per second, or inf for no ramp (omit it for max_accel_m_s2 / max_wheel_speed_m_s)",
            );
        }
        if !(finite_positive(self.max_accel_m_s2) && self.max_accel_m_s2 <= 100.0) {
            bad(
                "max_accel_m_s2",
                "must be a number of m/s² above 0 and at most 100",
            );
        }
        if let Some(d) = self.max_decel_m_s2 {
            if !(finite_positive(d) && d <= 100.0 && d >= self.max_accel_m_s2) {
                bad(
                    "max_decel_m_s2",
                    "must be a number of m/s² at least max_accel_m_s2 and at most 100 (omit it for twice max_accel_m_s2)",
                );
            }
        }
        if !(self.lag_s.is_finite() && (0.0..=2.0).contains(&self.lag_s)) {
            bad("lag_s", "must be a number of seconds in 0..=2");
        }
        if !finite_positive(self.wheel_base_m) {
            bad("wheel_base_m", "must be a positive number of metres");
        }
        if !finite_positive(self.max_wheel_speed_m_s) {
            bad("max_wheel_speed_m_s", "must be a positive number of m/s");
        }
        if self.gpiochip.as_os_str().is_empty() {
            bad(
                "gpiochip",
                "must be the path of a GPIO character device, e.g. /dev/gpiochip0",
            );
        }

        let plan = match self.driver.board() {
            None => None,
            Some(board) => {
                let side = |s: &SideConfig| SidePins {
                    pwm: s.pwm_pin,
                    in1: s.in1_pin,
                    in2: s.in2_pin,
                    invert: s.invert,
                };
                let request = PlanRequest {
                    board,
                    left: side(&self.left),
                    right: side(&self.right),
                    standby: self.standby_pin,
                    pwm: self.pwm,
                    layout,
                    frequency_hz: self.pwm_frequency_hz,
                    stop_mode: self.stop_mode,
                };
                match PinPlan::new(&request) {
                    Ok(plan) => Some(plan),
                    Err(plan_issues) => {
                        issues.extend(plan_issues.into_iter().map(plan_issue));
                        None
                    }
                }
            }
        };
        let range = DutyRange::new(self.min_duty, self.max_duty);
        let mixer = Mixer::new(self.wheel_base_m, self.max_wheel_speed_m_s).ok();
        match (range, mixer) {
            (Some(range), Some(mixer)) if issues.is_empty() => Ok(MotorSetup {
                guard: GuardConfig {
                    timeout: Duration::from_millis(self.timeout_ms),
                    tick: Duration::from_millis(self.tick_ms),
                    shaping: ShapingConfig {
                        slew: SlewLimiter::with_brake(self.ramp_per_s(), self.brake_per_s()),
                        range,
                        reversal_dwell: Duration::from_millis(self.reversal_dwell_ms),
                    },
                },
                mixer,
                plan,
            }),
            _ => Err(issues),
        }
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    fn texts(c: &MotorsConfig) -> Vec<String> {
        c.validate().iter().map(ToString::to_string).collect()
    }

    fn pins(pwm: Option<u32>, in1: u32, in2: Option<u32>) -> SideConfig {
        SideConfig {
            pwm_pin: pwm,
            in1_pin: Some(in1),
            in2_pin: in2,
            invert: false,
        }
    }

    #[test]
    fn defaults_are_a_valid_mock() {
        let c = MotorsConfig::default();
        assert!(c.validate().is_empty());
        let setup = c.build(PwmLayout::Bcm283x).unwrap();
        assert_eq!(setup.plan, None);
        assert_eq!(setup.guard.timeout, Duration::from_millis(250));
        assert!(setup.warnings().is_empty());
        // The default ramp is the acceleration limit over the top wheel speed: 3 / 0.5.
        // Braking is twice as fast.
        assert_eq!(setup.guard.shaping.slew, SlewLimiter::with_brake(6.0, 12.0));
        assert_eq!((c.accel_m_s2(), c.decel_m_s2()), (3.0, 6.0));
        let hard = MotorsConfig {
            max_decel_m_s2: Some(9.0),
            ..MotorsConfig::default()
        };
        assert_eq!((hard.brake_per_s(), hard.decel_m_s2()), (18.0, 9.0));
        // A slower explicit ramp is the acceleration the robot can follow: 2 * 0.5 m/s.
        let slow = MotorsConfig {
            slew_per_s: Some(2.0),
            ..MotorsConfig::default()
        };
        assert_eq!((slow.accel_m_s2(), slow.decel_m_s2()), (1.0, 2.0));
    }

    #[test]
    fn shared_channel_is_reported_with_both_keys() {
        let c = MotorsConfig {
            driver: DriverKind::L298n,
            pwm: PwmMode::Hardware,
            left: pins(Some(12), 23, Some(24)),
            right: pins(Some(18), 25, Some(26)),
            ..MotorsConfig::default()
        };
        assert_eq!(
            texts(&c),
            ["motors.right.pwm_pin: BCM 18 and motors.left.pwm_pin: BCM 12 share PWM channel 0"]
        );
        // Fine on a Pi 5, where 12 and 18 are separate channels.
        let mut pi5 = c.clone();
        pi5.pi_model = PiModel::Pi5;
        assert!(pi5.validate().is_empty());
        // In auto mode it falls back to software PWM, with a warning.
        let mut auto = c.clone();
        auto.pwm = PwmMode::Auto;
        let setup = auto.build(PwmLayout::Bcm283x).unwrap();
        let w = setup.warnings();
        assert_eq!(w.len(), 1);
        assert_eq!(w[0].0, "motors.right.pwm_pin");
    }

    #[test]
    fn every_bad_value_is_listed() {
        let c = MotorsConfig {
            driver: DriverKind::Tb6612fng,
            timeout_ms: 0,
            tick_ms: 500,
            max_duty: 1.5,
            min_duty: -0.1,
            slew_per_s: Some(0.0),
            max_accel_m_s2: 0.0,
            max_decel_m_s2: Some(f64::INFINITY),
            lag_s: f64::NAN,
            wheel_base_m: -1.0,
            pwm_frequency_hz: 0.0,
            left: pins(Some(12), 5, Some(5)),
            right: pins(Some(13), 20, None),
            ..MotorsConfig::default()
        };
        assert_eq!(
            texts(&c),
            [
                "motors.timeout_ms: must be 1..=10000 ms",
                "motors.tick_ms: must be 1..=100 ms and below timeout_ms",
                "motors.max_duty: must be above 0 and at most 1",
                "motors.min_duty: must be at least 0 and below max_duty",
                "motors.slew_per_s: must be a positive number of duty per second, or inf for no ramp (omit it for max_accel_m_s2 / max_wheel_speed_m_s)",
                "motors.max_accel_m_s2: must be a number of m/s² above 0 and at most 100",
                "motors.max_decel_m_s2: must be a number of m/s² at least max_accel_m_s2 and at most 100 (omit it for twice max_accel_m_s2)",
                "motors.lag_s: must be a number of seconds in 0..=2",
                "motors.wheel_base_m: must be a positive number of metres",
                "motors.right.in2_pin: required by the TB6612FNG",
                "motors.standby_pin: required by the TB6612FNG",
                "motors.pwm_frequency_hz: must be a number of Hz above 0 and at most 100000",
                "motors.left.in2_pin: BCM 5 is already used as motors.left.in1_pin",
            ]
        );
    }

    #[test]
    fn backend_and_gpiochip_keys() {
        let c = MotorsConfig::default();
        assert_eq!(c.backend, Backend::Gpiocdev);
        assert_eq!(c.gpiochip, std::path::Path::new("/dev/gpiochip0"));
        assert_eq!(Backend::Rppal.to_string(), "rppal");
        let c = MotorsConfig {
            gpiochip: std::path::PathBuf::new(),
            ..MotorsConfig::default()
        };
        assert_eq!(
            texts(&c),
            ["motors.gpiochip: must be the path of a GPIO character device, e.g. /dev/gpiochip0"]
        );
    }

    #[test]
    fn build_carries_every_setting() {
        let c = MotorsConfig {
            driver: DriverKind::Drv8833,
            stop_mode: StopMode::Brake,
            pwm_frequency_hz: 20000.0,
            timeout_ms: 300,
            tick_ms: 5,
            reversal_dwell_ms: 40,
            min_duty: 0.25,
            max_duty: 0.9,
            slew_per_s: Some(3.0),
            max_decel_m_s2: Some(4.5),
            wheel_base_m: 0.2,
            max_wheel_speed_m_s: 0.5,
            left: pins(None, 12, Some(13)),
            right: SideConfig {
                invert: true,
                ..pins(None, 20, Some(21))
            },
            ..MotorsConfig::default()
        };
        let s = c.build(PwmLayout::Bcm283x).unwrap();
        assert_eq!(s.guard.timeout, Duration::from_millis(300));
        assert_eq!(s.guard.tick, Duration::from_millis(5));
        assert_eq!(s.guard.shaping.reversal_dwell, Duration::from_millis(40));
        assert_eq!(s.guard.shaping.range, DutyRange::new(0.25, 0.9).unwrap());
        // Braking at 4.5 m/s² over the default 3 m/s²: 1.5 times the ramp.
        assert_eq!(s.guard.shaping.slew, SlewLimiter::with_brake(3.0, 4.5));
        assert_eq!(s.mixer, Mixer::new(0.2, 0.5).unwrap());
        let plan = s.plan.unwrap();
        assert_eq!(plan.board(), Board::Drv8833);
        assert_eq!(plan.stop_mode(), StopMode::Brake);
        assert_eq!(plan.frequency_hz(), 20000.0);
        assert!(plan.inverted(crate::Side::Right));
        assert!(!plan.inverted(crate::Side::Left));
    }
}
