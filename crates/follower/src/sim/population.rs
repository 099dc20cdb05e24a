//! `follower sim --population N`: the control law's robustness over robots it was not tuned
//! on (docs/simulation.md). `N` robots are drawn from `follower_sim::population`'s ranges
//! (seeded by `--seed`); each runs every population scenario through the same closed loop as
//! `follower sim` (rendered frames, the real detector, tracker, law and shaper), with the
//! configuration a user writes after measuring that robot: `[motors] wheel_base_m`,
//! `max_wheel_speed_m_s`, `min_duty` (the deadband) and `lag_s`, and `[control]
//! max_linear_m_s` = the top speed; the per-wheel gain error stays unknown to it. The runs
//! are spread over the machine's cores. The result is one JSON object: per scenario, the
//! spread (median, p90, max) of the mean absolute distance deviation in % of the follow
//! distance, of the closest distance reached and of the re-acquisition time, with the robots
//! slower than the scenario's walker reported apart.

use std::sync::atomic::{AtomicUsize, Ordering};
use std::sync::Mutex;

use follower_runtime::Settings;
use follower_sim::population::{self, DrawnRobot, Spread};
use follower_sim::scenario::Scenario;
use serde::Serialize;

use super::{simulate, Run};
use crate::error::CliError;

/// A finished job: robot index, scenario index, the run.
type JobResult = (usize, usize, Result<Run, CliError>);

/// One robot's run of one scenario.
#[derive(Clone, Debug, Serialize)]
pub struct RobotRun {
    /// The scenario's name.
    pub scenario: String,
    /// The robot's index.
    pub robot: usize,
    /// Its top speed, m/s.
    pub top_speed_m_s: f64,
    /// Its lag, seconds.
    pub lag_s: f64,
    /// Its deadband, duty.
    pub deadband: f64,
    /// Its wheel gains.
    pub wheel_gain: [f64; 2],
    /// Its wheel base, metres.
    pub wheel_base_m: f64,
    /// Its frame rate.
    pub fps: f64,
    /// Its straight-line top speed over the scenario's walker's (its slower wheel's speed
    /// at full duty; `null` where the walker does not recede).
    pub speed_reserve: Option<f64>,
    /// Whether it is at least as fast as the scenario's walker (a reserve of at least 1).
    pub keeps_up: bool,
    /// Mean absolute distance deviation, % of the follow distance.
    pub mean_error_pct: f64,
    /// Closest distance reached, metres.
    pub min_distance_m: f64,
    /// Longest re-acquisition, seconds.
    pub reacquire_s: f64,
}

/// The spreads of one group of robots in one scenario.
#[derive(Clone, Debug, Serialize)]
pub struct Group {
    /// How many robots.
    pub robots: usize,
    /// Mean absolute distance deviation, % of the follow distance.
    pub mean_error_pct: Option<Spread>,
    /// Closest distance reached, metres.
    pub min_distance_m: Option<Spread>,
    /// Longest re-acquisition after the marker reappeared, seconds.
    pub reacquire_s: Option<Spread>,
}

impl Group {
    fn of(runs: &[&RobotRun]) -> Self {
        let get =
            |f: fn(&RobotRun) -> f64| Spread::of(&runs.iter().map(|r| f(r)).collect::<Vec<_>>());
        Self {
            robots: runs.len(),
            mean_error_pct: get(|r| r.mean_error_pct),
            min_distance_m: get(|r| r.min_distance_m),
            reacquire_s: get(|r| r.reacquire_s),
        }
    }
}

/// One scenario's result.
#[derive(Clone, Debug, Serialize)]
pub struct ScenarioResult {
    /// Its name.
    pub scenario: String,
    /// Its walker's top speed, m/s.
    pub walker_m_s: f64,
    /// The robots at least as fast as the walker (their slower wheel's top speed).
    pub keeps_up: Group,
    /// Of those, the robots fast enough to close a gap as well: at least
    /// `follower_sim::population::FAST_ENOUGH_RESERVE` (1.2) times the walker's speed.
    pub fast_enough: Group,
    /// The robots slower than the walker (no controller keeps their distance).
    pub too_slow: Group,
}

/// The whole population's result.
#[derive(Clone, Debug, Serialize)]
pub struct Report {
    /// Robots drawn.
    pub robots: usize,
    /// The population's seed.
    pub seed: u64,
    /// The follow distance, metres.
    pub follow_distance_m: f64,
    /// The minimum distance, metres.
    pub min_allowed_m: f64,
    /// Per scenario.
    pub scenarios: Vec<ScenarioResult>,
}

/// `setup` as the user of `robot` configures it.
pub fn configured(setup: &Settings, robot: &DrawnRobot) -> Settings {
    let m = robot.measured();
    let mut s = setup.clone();
    s.motors.wheel_base_m = m.wheel_base_m;
    s.motors.max_wheel_speed_m_s = m.max_wheel_speed_m_s;
    s.motors.min_duty = m.min_duty;
    s.motors.lag_s = m.lag_s;
    s.control.max_linear_m_s = m.max_wheel_speed_m_s;
    s
}

fn robot_run(robot: &DrawnRobot, scenario: &Scenario, run: &Run, follow: f64) -> RobotRun {
    let p = robot.params;
    // Four decimals: far below what the simulation resolves, and the report stays readable
    // (the spreads are taken of these rounded values). A value that is not finite stays so.
    let r4 = |x: f64| follower_core::stats::round(x, 4).unwrap_or(x);
    let straight = population::straight_top_speed(&p);
    RobotRun {
        scenario: scenario.name.clone(),
        robot: robot.index,
        top_speed_m_s: r4(p.max_wheel_speed_m_s),
        lag_s: r4(p.time_constant_s),
        deadband: r4(p.deadband_duty),
        wheel_gain: p.wheel_gain.map(r4),
        wheel_base_m: r4(p.wheel_base_m),
        fps: r4(robot.fps),
        speed_reserve: Some(population::speed_reserve(scenario, straight))
            .filter(|r| r.is_finite())
            .map(r4),
        keeps_up: population::keeps_up(scenario, straight),
        mean_error_pct: r4(run.metrics.mean_distance_error_m.unwrap_or(f64::NAN) / follow * 100.0),
        min_distance_m: r4(run.metrics.min_distance_m),
        reacquire_s: r4(run.metrics.reacquire_s),
    }
}

/// Runs `robots` robots drawn from `seed` through every population scenario on `threads`
/// threads; returns the report, every robot's runs, and the first robot's run of the first
/// scenario (for the plot).
pub fn run(
    setup: &Settings,
    robots: usize,
    seed: u64,
    threads: usize,
) -> Result<(Report, Vec<RobotRun>, Option<Run>), CliError> {
    let scenarios = population::scenarios().map_err(CliError::usage)?;
    let drawn: Vec<DrawnRobot> = (0..robots).map(|i| DrawnRobot::draw(seed, i)).collect();
    let jobs: Vec<(usize, usize)> = (0..robots)
        .flat_map(|r| (0..scenarios.len()).map(move |s| (r, s)))
        .collect();
    let next = AtomicUsize::new(0);
    let results: Mutex<Vec<JobResult>> = Mutex::new(Vec::new());
    std::thread::scope(|scope| {
        for _ in 0..threads.max(1) {
            scope.spawn(|| loop {
                let i = next.fetch_add(1, Ordering::Relaxed);
                let Some(&(r, s)) = jobs.get(i) else { break };
                let robot = &drawn[r];
                let run = simulate(&configured(setup, robot), robot.apply(&scenarios[s]));
                if let Ok(mut all) = results.lock() {
                    all.push((r, s, run));
                }
            });
        }
    });
    let mut done = results
        .into_inner()
        .map_err(|_| CliError::Runtime(anyhow::anyhow!("a population worker panicked")))?;
    done.sort_by_key(|(r, s, _)| (*s, *r));
    let follow = setup.control.follow_distance_m;
    let mut runs = Vec::new();
    let mut example = None;
    for (r, s, run) in done {
        let run = run?;
        runs.push((s, robot_run(&drawn[r], &scenarios[s], &run, follow)));
        if (r, s) == (0, 0) {
            example = Some(run);
        }
    }
    let results = scenarios
        .iter()
        .enumerate()
        .map(|(i, sc)| {
            let of = |keep: &dyn Fn(&RobotRun) -> bool| {
                let group: Vec<&RobotRun> = runs
                    .iter()
                    .filter(|(s, r)| *s == i && keep(r))
                    .map(|(_, r)| r)
                    .collect();
                Group::of(&group)
            };
            let fast_enough = |r: &RobotRun| {
                r.speed_reserve
                    .is_none_or(|v| v >= population::FAST_ENOUGH_RESERVE)
            };
            ScenarioResult {
                scenario: sc.name.clone(),
                walker_m_s: population::walker_top_speed(sc),
                keeps_up: of(&|r| r.keeps_up),
                fast_enough: of(&|r| r.keeps_up && fast_enough(r)),
                too_slow: of(&|r| !r.keeps_up),
            }
        })
        .collect();
    Ok((
        Report {
            robots,
            seed,
            follow_distance_m: follow,
            min_allowed_m: setup.control.min_distance_m,
            scenarios: results,
        },
        runs.into_iter().map(|(_, r)| r).collect(),
        example,
    ))
}

/// An SVG plot of one run: the true distance over time against the follow distance and the
/// minimum distance, the frames where the marker was not visible shaded.
pub fn svg(run: &Run, title: &str, follow_m: f64, min_m: f64) -> String {
    let (w, h, pad) = (800.0, 400.0, 50.0);
    let points: Vec<(f64, f64, bool)> = run
        .trace
        .iter()
        .filter_map(|l| l.distance_m.map(|d| (l.t_s, d, l.in_view && !l.occluded)))
        .collect();
    let t1 = points.last().map_or(1.0, |p| p.0).max(1e-3);
    let d1 = points.iter().map(|p| p.1).fold(follow_m * 1.5, f64::max);
    let x = |t: f64| pad + t / t1 * (w - 2.0 * pad);
    let y = |d: f64| h - pad - d / d1 * (h - 2.0 * pad);
    let mut out = format!(
        "<svg xmlns=\"http://www.w3.org/2000/svg\" width=\"{w}\" height=\"{h}\" viewBox=\"0 0 {w} {h}\">\n\
         <rect width=\"{w}\" height=\"{h}\" fill=\"white\"/>\n\
         <text x=\"{pad}\" y=\"25\" font-family=\"sans-serif\" font-size=\"14\">{title}</text>\n"
    );
    for (t, _, visible) in &points {
        if !visible {
            out += &format!(
                "<rect x=\"{:.1}\" y=\"{pad}\" width=\"{:.1}\" height=\"{:.1}\" fill=\"#eee\"/>\n",
                x(*t),
                (w - 2.0 * pad) * run.dt_s / t1,
                h - 2.0 * pad
            );
        }
    }
    for (d, colour, label) in [(follow_m, "#2a2", "follow"), (min_m, "#c22", "minimum")] {
        out += &format!(
            "<line x1=\"{pad}\" y1=\"{0:.1}\" x2=\"{1:.1}\" y2=\"{0:.1}\" stroke=\"{colour}\" stroke-dasharray=\"4 4\"/>\n\
             <text x=\"{2:.1}\" y=\"{3:.1}\" font-family=\"sans-serif\" font-size=\"11\" fill=\"{colour}\">{label} {d} m</text>\n",
            y(d),
            w - pad,
            w - pad - 90.0,
            y(d) - 4.0
        );
    }
    let path: Vec<String> = points
        .iter()
        .map(|(t, d, _)| format!("{:.1},{:.1}", x(*t), y(*d)))
        .collect();
    out += &format!(
        "<polyline fill=\"none\" stroke=\"#24c\" stroke-width=\"1.5\" points=\"{}\"/>\n",
        path.join(" ")
    );
    out += &format!(
        "<line x1=\"{pad}\" y1=\"{0}\" x2=\"{1}\" y2=\"{0}\" stroke=\"black\"/>\n\
         <line x1=\"{pad}\" y1=\"{pad}\" x2=\"{pad}\" y2=\"{0}\" stroke=\"black\"/>\n\
         <text x=\"{2}\" y=\"{3}\" font-family=\"sans-serif\" font-size=\"11\">time, s (0 to {t1:.1})</text>\n\
         <text x=\"5\" y=\"{4}\" font-family=\"sans-serif\" font-size=\"11\">distance, m (0 to {d1:.2})</text>\n</svg>\n",
        h - pad,
        w - pad,
        w / 2.0 - 40.0,
        h - pad + 30.0,
        pad - 10.0
    );
    out
}
