//! A population of simulated robots for robustness runs (`follower sim --population N`,
//! docs/simulation.md): each robot is drawn, from a seed, out of the ranges real small
//! robots fall in, and the scenarios shipped for the population (`scenarios/population/`)
//! exercise walkers up to 1.4 m/s, starts, stops, turns, side steps and an occlusion.
//!
//! A drawn robot has a true physical model ([`RobotParams`]) and a frame rate; what a user
//! would measure of it and write into `[motors]` is [`DrawnRobot::measured`]: the wheel base,
//! the top speed, the deadband and the lag, but not the per-wheel gain error, which no user
//! knows. [`Spread`] summarises one metric over the population.

use follower_core::stats::quantile_sorted;
use rand::{Rng, SeedableRng};
use rand_pcg::Pcg64;

use crate::robot::RobotParams;
use crate::scenario::Scenario;
use crate::SimError;

/// The scenarios of the population runs: (name, TOML text).
pub const SCENARIOS: [(&str, &str); 6] = [
    (
        "walk_away",
        include_str!("../../../scenarios/population/walk_away.toml"),
    ),
    (
        "stop_and_go_fast",
        include_str!("../../../scenarios/population/stop_and_go.toml"),
    ),
    (
        "brisk",
        include_str!("../../../scenarios/population/brisk.toml"),
    ),
    (
        "s_curve",
        include_str!("../../../scenarios/population/s_curve.toml"),
    ),
    (
        "side_steps",
        include_str!("../../../scenarios/population/side_steps.toml"),
    ),
    (
        "occlusion_1s",
        include_str!("../../../scenarios/population/occlusion.toml"),
    ),
];

/// The population's scenarios, parsed.
pub fn scenarios() -> Result<Vec<Scenario>, SimError> {
    SCENARIOS
        .iter()
        .map(|(name, text)| Scenario::from_toml(text, name))
        .collect()
}

/// The ranges robots are drawn from (uniformly).
pub mod ranges {
    /// Motor lag (first-order time constant), seconds.
    pub const LAG_S: (f64, f64) = (0.03, 0.2);
    /// Relative speed gain error of each wheel (independently).
    pub const GAIN_ERROR: f64 = 0.10;
    /// Motor deadband, duty.
    pub const DEADBAND: (f64, f64) = (0.0, 0.15);
    /// Wheel speed at full duty, m/s.
    pub const TOP_SPEED_M_S: (f64, f64) = (0.3, 1.2);
    /// Camera frame rate, frames per second.
    pub const FPS: (f64, f64) = (15.0, 30.0);
    /// Wheel base, metres.
    pub const WHEEL_BASE_M: (f64, f64) = (0.12, 0.25);
}

/// One drawn robot.
#[derive(Clone, Copy, Debug, PartialEq)]
pub struct DrawnRobot {
    /// Its index in the population.
    pub index: usize,
    /// The true physical model.
    pub params: RobotParams,
    /// The camera's frame rate.
    pub fps: f64,
}

/// What a user measures of a robot and writes into `[motors]`.
#[derive(Clone, Copy, Debug, PartialEq)]
pub struct Measured {
    /// `wheel_base_m`.
    pub wheel_base_m: f64,
    /// `max_wheel_speed_m_s` (and `[control] max_linear_m_s`).
    pub max_wheel_speed_m_s: f64,
    /// `min_duty`: the deadband.
    pub min_duty: f64,
    /// `lag_s`.
    pub lag_s: f64,
}

impl DrawnRobot {
    /// Robot `index` of the population drawn from `seed` (the same pair gives the same
    /// robot whatever the population's size).
    pub fn draw(seed: u64, index: usize) -> Self {
        let mut rng = Pcg64::seed_from_u64(follower_scene::sub_seed(seed, index as u64));
        let mut within = |(lo, hi): (f64, f64)| rng.gen_range(lo..=hi);
        let lag = within(ranges::LAG_S);
        let deadband = within(ranges::DEADBAND);
        let top = within(ranges::TOP_SPEED_M_S);
        let fps = within(ranges::FPS).round();
        let base = within(ranges::WHEEL_BASE_M);
        let g = ranges::GAIN_ERROR;
        let gains = [within((1.0 - g, 1.0 + g)), within((1.0 - g, 1.0 + g))];
        Self {
            index,
            params: RobotParams {
                wheel_base_m: base,
                max_wheel_speed_m_s: top,
                time_constant_s: lag,
                deadband_duty: deadband,
                wheel_gain: gains,
                ..RobotParams::default()
            },
            fps,
        }
    }

    /// What the user of this robot measures (everything but the gain error).
    pub fn measured(&self) -> Measured {
        Measured {
            wheel_base_m: self.params.wheel_base_m,
            max_wheel_speed_m_s: self.params.max_wheel_speed_m_s,
            min_duty: self.params.deadband_duty,
            lag_s: self.params.time_constant_s,
        }
    }

    /// `scenario` run by this robot: its physical model and its camera's frame rate.
    pub fn apply(&self, scenario: &Scenario) -> Scenario {
        let mut s = scenario.clone();
        let p = self.params;
        s.fps = Some(self.fps);
        s.robot.wheel_base_m = Some(p.wheel_base_m);
        s.robot.max_wheel_speed_m_s = Some(p.max_wheel_speed_m_s);
        s.robot.time_constant_s = Some(p.time_constant_s);
        s.robot.deadband_duty = Some(p.deadband_duty);
        s.robot.wheel_gain = Some(p.wheel_gain);
        s.robot.speed_noise = Some(p.speed_noise);
        s.robot.latency_frames = Some(p.latency_frames);
        s
    }
}

/// The fastest walking speed of a scenario's marker, m/s.
pub fn walker_top_speed(scenario: &Scenario) -> f64 {
    scenario
        .marker
        .legs
        .iter()
        .map(|l| l.speed_m_s)
        .fold(0.0, f64::max)
}

/// The speed a drawn robot really reaches driving straight at full duty, m/s: its slower
/// wheel's (the top speed times the smaller wheel gain), which is what its configured top
/// speed promises less the gain error its user does not know.
pub fn straight_top_speed(p: &RobotParams) -> f64 {
    p.max_wheel_speed_m_s * p.wheel_gain[0].min(p.wheel_gain[1])
}

/// How much faster than `scenario`'s walker a robot of top speed `robot_m_s` can drive along
/// the line of sight: the ratio of the two speeds (infinite where the walker does not
/// recede: side steps are walked across the line of sight, with the marker facing the robot).
pub fn speed_reserve(scenario: &Scenario, robot_m_s: f64) -> f64 {
    let walker = walker_top_speed(scenario);
    if scenario.marker.facing == crate::scenario::Facing::Robot || walker <= 0.0 {
        f64::INFINITY
    } else {
        robot_m_s / walker
    }
}

/// Whether a robot of top speed `robot_m_s` can keep up with `scenario`'s walker along the
/// line of sight (a speed reserve of at least 1). Side steps are walked across the line of
/// sight, so a scenario whose marker faces the robot counts as within reach of every robot.
pub fn keeps_up(scenario: &Scenario, robot_m_s: f64) -> bool {
    speed_reserve(scenario, robot_m_s) >= 1.0
}

/// The speed reserve from which a robot counts as fast enough for a scenario, not merely as
/// fast as its walker: 20 % more than the walker. Keeping up is not enough to close the gap
/// that a start, a turn or an occlusion opens: the robot closes it at its surplus speed
/// only, so at a 5 % reserve (0.025 m/s behind a 0.5 m/s walker) the 0.3 m a one-second
/// occlusion opens takes 12 s to close, and at 20 % 3 s.
pub const FAST_ENOUGH_RESERVE: f64 = 1.2;

/// The spread of one metric over a population: median, 90th percentile, extremes.
#[derive(Clone, Copy, Debug, PartialEq, serde::Serialize)]
pub struct Spread {
    /// How many values.
    pub n: usize,
    /// Smallest.
    pub min: f64,
    /// Median.
    pub median: f64,
    /// 90th percentile (nearest rank).
    pub p90: f64,
    /// Largest.
    pub max: f64,
}

impl Spread {
    /// The spread of `values` (non-finite ones dropped); `None` when there are none.
    pub fn of(values: &[f64]) -> Option<Self> {
        let mut v: Vec<f64> = values.iter().copied().filter(|x| x.is_finite()).collect();
        if v.is_empty() {
            return None;
        }
        v.sort_by(f64::total_cmp);
        Some(Self {
            n: v.len(),
            min: v[0],
            median: quantile_sorted(&v, 0.5),
            p90: quantile_sorted(&v, 0.9),
            max: v[v.len() - 1],
        })
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn robots_are_drawn_within_the_ranges_and_reproducibly() {
        for i in 0..200 {
            let r = DrawnRobot::draw(7, i);
            assert_eq!(r, DrawnRobot::draw(7, i));
            let p = r.params;
            assert!(p.validate().is_ok());
            assert!((0.03..=0.2).contains(&p.time_constant_s));
            assert!((0.0..=0.15).contains(&p.deadband_duty));
            assert!((0.3..=1.2).contains(&p.max_wheel_speed_m_s));
            assert!((15.0..=30.0).contains(&r.fps));
            assert!(p.wheel_gain.iter().all(|g| (0.9..=1.1).contains(g)));
            let m = r.measured();
            assert_eq!((m.min_duty, m.lag_s), (p.deadband_duty, p.time_constant_s));
        }
        assert_ne!(DrawnRobot::draw(7, 0), DrawnRobot::draw(8, 0));
    }

    #[test]
    fn scenarios_parse_and_the_fast_walker_is_told_apart() {
        let all = scenarios().unwrap();
        assert_eq!(all.len(), SCENARIOS.len());
        let brisk = all.iter().find(|s| s.name == "brisk").unwrap();
        assert_eq!(walker_top_speed(brisk), 1.4);
        assert!(!keeps_up(brisk, 1.2) && keeps_up(brisk, 1.4));
        assert!((speed_reserve(brisk, 1.68) - 1.2).abs() < 1e-12);
        let side = all.iter().find(|s| s.name == "side_steps").unwrap();
        assert!(keeps_up(side, 0.3));
        let r = DrawnRobot::draw(1, 3);
        let s = r.apply(brisk);
        assert_eq!(s.fps(), r.fps);
        assert_eq!(s.robot_params(0.15, 0.5), r.params);
    }

    #[test]
    fn spread_by_nearest_rank() {
        let v: Vec<f64> = (1..=10).map(f64::from).collect();
        let s = Spread::of(&v).unwrap();
        assert_eq!(
            (s.n, s.min, s.median, s.p90, s.max),
            (10, 1.0, 5.0, 9.0, 10.0)
        );
        assert_eq!(Spread::of(&[f64::NAN]), None);
        assert_eq!(Spread::of(&[2.0]).unwrap().p90, 2.0);
    }
}
