//! The bursts of `follower calibrate drive` and the loop that drives them through a
//! [`DriveRig`], keeping the robot safe while it does.
//!
//! The plan: straight bursts forward at rising duties (from below a typical deadband up to
//! the configured maximum), then turns in place left and right and one wheel alone (each
//! side) at two turn rates. Each burst is: the duty for its duration, a pause at rest, the
//! opposite duty for as long (back towards where the burst started), and a rest. The
//! durations come from what the earlier bursts measured (a conservative guess before any):
//! a straight burst aims at [`PlanOptions::travel_m`] of travel, a turn at
//! [`PlanOptions::turn_deg`] of heading.
//!
//! Safety, checked on every frame while a wheel is driven: a burst ends early when the
//! marker comes nearer than [`Limits::min_distance_m`] plus the travel a stop still takes,
//! when the robot has moved [`Limits::max_travel_m`] from where the calibration started, or
//! when the marker's bearing passes [`Limits::max_bearing_deg`]; a marker unseen for
//! [`Limits::lost_s`], a camera or motor error, or an interruption ends the whole run with
//! an error (the caller stops the motors). Duty never exceeds [`Limits::max_duty`].

use anyhow::{anyhow, bail, Result};
use serde::Serialize;

use super::fit::{Command, DriveModel, Sample, Segment};
use super::{DriveRig, Frame};

/// The safety limits of a calibration run.
#[derive(Clone, Copy, Debug, PartialEq)]
pub struct Limits {
    /// The marker never comes nearer than this, metres.
    pub min_distance_m: f64,
    /// The robot never moves further than this from its start (along the line of sight),
    /// metres.
    pub max_travel_m: f64,
    /// The marker's bearing never passes this, degrees (it stays in view).
    pub max_bearing_deg: f64,
    /// The marker unseen for this long while driving ends the run, seconds.
    pub lost_s: f64,
    /// The largest duty sent (the configuration's `max_duty`).
    pub max_duty: f64,
}

/// How the bursts are sized.
#[derive(Clone, Copy, Debug, PartialEq)]
pub struct PlanOptions {
    /// The limits.
    pub limits: Limits,
    /// Rest before each burst, seconds (the motors settle; the rest frames give the start).
    pub rest_s: f64,
    /// Rest between a burst and its way back, seconds.
    pub pause_s: f64,
    /// Travel a straight burst aims at, metres.
    pub travel_m: f64,
    /// Heading change a turning burst aims at, degrees.
    pub turn_deg: f64,
    /// Camera ahead of the wheel axle, metres.
    pub camera_forward_m: f64,
}

impl PlanOptions {
    /// The default sizes within `limits`.
    pub fn new(limits: Limits, camera_forward_m: f64) -> Self {
        Self {
            limits,
            rest_s: 0.8,
            pause_s: 0.4,
            travel_m: 0.12,
            turn_deg: 7.0,
            camera_forward_m,
        }
    }
}

/// What a burst does.
#[derive(Clone, Copy, Debug, PartialEq, Eq, Serialize)]
#[serde(rename_all = "snake_case")]
pub enum Kind {
    /// Both wheels forward.
    Straight,
    /// Turn in place (left wheel back, right forward, or the other way).
    Spin,
    /// One wheel alone.
    Single,
}

/// One burst as it was driven.
#[derive(Clone, Debug, PartialEq, Serialize)]
pub struct Burst {
    /// What it did.
    pub kind: Kind,
    /// Duty of its first half (left, right); the way back is the opposite.
    pub duty: [f64; 2],
    /// How long the duty was held, seconds.
    pub out_s: f64,
    /// Why it ended before its planned duration, if it did.
    pub cut_short: Option<&'static str>,
    /// When it started and ended (the end of the rest after it), seconds.
    pub span_s: [f64; 2],
    /// Range travelled at the pause (positive towards the marker), metres.
    pub travel_m: f64,
    /// Bearing change at the pause, degrees.
    pub bearing_change_deg: f64,
}

/// Everything a run recorded.
#[derive(Clone, Debug, Default, PartialEq)]
pub struct Recording {
    /// Every frame.
    pub frames: Vec<Frame>,
    /// Every change of duty.
    pub commands: Vec<Command>,
    /// The bursts.
    pub bursts: Vec<Burst>,
    /// The rest observation each burst started from.
    pub starts: Vec<Sample>,
    /// Scatter of range and bearing over the rest frames (metres, degrees).
    pub rest_sigma: [f64; 2],
    /// The first estimate of the model (from the bursts' travel and turn alone), the fit's
    /// start.
    pub estimate: Option<DriveModel>,
}

impl Recording {
    /// The bursts as the fit's segments.
    pub fn segments(&self) -> Vec<Segment> {
        self.bursts
            .iter()
            .zip(&self.starts)
            .map(|(b, start)| {
                let [t0, t1] = b.span_s;
                Segment {
                    start: *start,
                    commands: self
                        .commands
                        .iter()
                        .filter(|c| c.t_s >= t0 - 1e-9 && c.t_s < t1)
                        .copied()
                        .collect(),
                    samples: self
                        .frames
                        .iter()
                        .filter(|f| f.t_s > t0 && f.t_s <= t1)
                        .filter_map(Frame::sample)
                        .collect(),
                }
            })
            .collect()
    }
}

/// The running estimate the plan sizes bursts with.
struct Estimate {
    /// (duty, speed m/s) of each straight burst.
    straight: Vec<(f64, f64)>,
    /// Wheel base estimates from the turns, metres.
    bases: Vec<f64>,
}

impl Estimate {
    /// Speed per duty and deadband: a line through the moving straight bursts; before two
    /// of them, a fast robot with no deadband (bursts come out short, never long).
    fn line(&self) -> (f64, f64) {
        let moving: Vec<(f64, f64)> = self
            .straight
            .iter()
            .copied()
            .filter(|p| p.1 > 0.01)
            .collect();
        match moving.len() {
            0 => (1.5, 0.0),
            1 => (moving[0].1 / moving[0].0, 0.0),
            n => {
                let n = n as f64;
                let mx = moving.iter().map(|p| p.0).sum::<f64>() / n;
                let my = moving.iter().map(|p| p.1).sum::<f64>() / n;
                let sxy: f64 = moving.iter().map(|p| (p.0 - mx) * (p.1 - my)).sum();
                let sxx: f64 = moving.iter().map(|p| (p.0 - mx).powi(2)).sum();
                let k = if sxx > 0.0 { sxy / sxx } else { my / mx };
                if !(k.is_finite() && k > 0.0) {
                    return (1.5, 0.0);
                }
                let deadband = (mx - my / k).clamp(0.0, 0.5);
                (k, deadband)
            }
        }
    }

    /// Steady wheel speed at `duty`, for planning (at least 2 cm/s).
    fn speed(&self, duty: f64) -> f64 {
        let (k, deadband) = self.line();
        (k * (duty - deadband)).max(0.02)
    }

    fn base(&self) -> f64 {
        if self.bases.is_empty() {
            // A narrow robot turns fast: the first turns come out short.
            0.1
        } else {
            self.bases.iter().sum::<f64>() / self.bases.len() as f64
        }
    }

    /// The duty that drives a wheel at `speed` m/s.
    fn duty_for(&self, speed: f64, max_duty: f64) -> f64 {
        let (k, deadband) = self.line();
        (deadband + speed / k).clamp(deadband + 0.03, max_duty)
    }

    fn model(&self) -> DriveModel {
        let (k, deadband) = self.line();
        DriveModel {
            slope_m_s: [k, k],
            deadband: [deadband, deadband],
            lag_s: 0.1,
            delay_s: 0.03,
            wheel_base_m: self.base(),
        }
    }
}

/// The duties of the straight bursts.
const STRAIGHT_DUTIES: [f64; 8] = [0.1, 0.15, 0.2, 0.3, 0.45, 0.65, 0.85, 1.0];
/// The turn rates of the turning bursts, rad/s.
const TURN_RATES: [f64; 2] = [0.6, 1.2];
/// Frames averaged for a rest observation.
const REST_FRAMES: usize = 8;

/// How a stretch of constant duty ended.
struct Held {
    /// When the duty was first sent.
    from_s: f64,
    /// Why it ended before its duration, if it did.
    cut: Option<&'static str>,
}

struct Runner<'a> {
    rig: &'a mut dyn DriveRig,
    opts: PlanOptions,
    rec: Recording,
    home: Sample,
    last_seen_s: f64,
}

impl Runner<'_> {
    /// Sends `duty` every frame for `duration_s` (until a limit trips, when `watch`).
    fn hold(&mut self, duty: [f64; 2], duration_s: f64, watch: bool) -> Result<Held> {
        let mut from_s: Option<f64> = None;
        loop {
            if self.rig.interrupted() {
                bail!("interrupted");
            }
            let t = self.rig.send(duty)?;
            if self.rec.commands.last().is_none_or(|c| c.duty != duty) {
                self.rec.commands.push(Command { t_s: t, duty });
            }
            let from = *from_s.get_or_insert(t);
            let frame = self.rig.next_frame()?;
            let t_frame = frame.t_s;
            let seen = frame.sample();
            self.rec.frames.push(frame);
            match seen {
                Some(_) => self.last_seen_s = t_frame,
                None if t_frame - self.last_seen_s > self.opts.limits.lost_s => {
                    bail!(
                        "the marker was out of sight for {:.2} s: stopped (keep it 1-1.5 m \
                         ahead, facing the robot, evenly lit)",
                        t_frame - self.last_seen_s
                    );
                }
                None => {}
            }
            if watch {
                if let Some(s) = seen {
                    if let Some(why) = self.tripped(&s, duty) {
                        return Ok(Held {
                            from_s: from,
                            cut: Some(why),
                        });
                    }
                }
            }
            if t_frame - from >= duration_s - 1e-6 {
                return Ok(Held {
                    from_s: from,
                    cut: None,
                });
            }
        }
    }

    /// Which limit `s` trips while driving `duty`, if any.
    fn tripped(&self, s: &Sample, duty: [f64; 2]) -> Option<&'static str> {
        let l = self.opts.limits;
        let speed = self.estimate().speed(duty[0].abs().max(duty[1].abs()));
        // What a stop still travels: a conservative lag and delay of 0.25 s.
        let coast = speed * 0.25;
        let approaching = duty[0] + duty[1] > 0.0;
        if approaching && s.range_m < l.min_distance_m + coast {
            return Some("near the minimum distance");
        }
        if (self.home.range_m - s.range_m).abs() > l.max_travel_m - coast.min(l.max_travel_m / 2.0)
        {
            return Some("travel limit");
        }
        if s.bearing_deg.abs() > l.max_bearing_deg {
            return Some("bearing limit");
        }
        None
    }

    fn estimate(&self) -> Estimate {
        let mut e = Estimate {
            straight: Vec::new(),
            bases: Vec::new(),
        };
        for b in &self.rec.bursts {
            match b.kind {
                Kind::Straight if b.out_s > 0.0 => {
                    e.straight.push((b.duty[0], b.travel_m / b.out_s))
                }
                _ => {}
            }
        }
        for (b, start) in self.rec.bursts.iter().zip(&self.rec.starts) {
            if b.kind == Kind::Straight || b.bearing_change_deg.abs() < 0.5 {
                continue;
            }
            // The heading change: the bearing change scaled from the camera to the axle.
            let r = start.range_m;
            let turned =
                b.bearing_change_deg.abs().to_radians() * r / (r + self.opts.camera_forward_m);
            let wheels: f64 = b.duty.iter().map(|d| self.estimate_speed(&e, *d)).sum();
            // Spin: w = 2 v / b; one wheel: w = v / b; either way b = (sum of the wheels'
            // speeds) t / heading change.
            let base = wheels * b.out_s / turned;
            if base.is_finite() && base > 0.02 {
                e.bases.push(base);
            }
        }
        e
    }

    fn estimate_speed(&self, e: &Estimate, duty: f64) -> f64 {
        let (k, deadband) = e.line();
        (k * (duty.abs() - deadband)).max(0.0)
    }

    /// The mean of the last rest frames (the ones that saw the marker).
    fn rest_observation(&self, t_s: f64) -> Result<Sample> {
        let seen: Vec<Sample> = self
            .rec
            .frames
            .iter()
            .rev()
            .take(REST_FRAMES)
            .filter_map(Frame::sample)
            .collect();
        if seen.len() < REST_FRAMES / 2 {
            bail!("the marker is not in sight at rest: stopped");
        }
        let n = seen.len() as f64;
        Ok(Sample {
            t_s,
            range_m: seen.iter().map(|s| s.range_m).sum::<f64>() / n,
            bearing_deg: seen.iter().map(|s| s.bearing_deg).sum::<f64>() / n,
        })
    }

    /// Adds the scatter of the last rest frames around their mean to `acc` (sums of squares
    /// and count).
    fn rest_scatter(&self, acc: &mut [f64; 3]) {
        let seen: Vec<Sample> = self
            .rec
            .frames
            .iter()
            .rev()
            .take(REST_FRAMES)
            .filter_map(Frame::sample)
            .collect();
        if seen.len() < 3 {
            return;
        }
        let n = seen.len() as f64;
        let mr = seen.iter().map(|s| s.range_m).sum::<f64>() / n;
        let mb = seen.iter().map(|s| s.bearing_deg).sum::<f64>() / n;
        for s in &seen {
            acc[0] += (s.range_m - mr).powi(2);
            acc[1] += (s.bearing_deg - mb).powi(2);
        }
        acc[2] += n - 1.0;
    }

    /// One burst: `duty` for `out_s`, the pause, back, the rest.
    fn burst(&mut self, kind: Kind, duty: [f64; 2], out_s: f64) -> Result<()> {
        let start = self.rest_observation(self.rig.now())?;
        let out = self.hold(duty, out_s, true)?;
        let pause = self.hold([0.0; 2], self.opts.pause_s, false)?;
        let held_s = pause.from_s - out.from_s;
        let settled = self.rest_observation(pause.from_s)?;
        self.hold([-duty[0], -duty[1]], held_s, true)?;
        let rest = self.hold([0.0; 2], self.opts.rest_s, false)?;
        let end = self.rec.frames.last().map_or(rest.from_s, |f| f.t_s);
        self.rec.starts.push(Sample {
            t_s: out.from_s,
            ..start
        });
        self.rec.bursts.push(Burst {
            kind,
            duty,
            out_s: held_s,
            cut_short: out.cut,
            span_s: [out.from_s, end],
            travel_m: start.range_m - settled.range_m,
            bearing_change_deg: settled.bearing_deg - start.bearing_deg,
        });
        Ok(())
    }
}

/// Drives the plan through `rig`: the bursts, each logged to `progress`; the motors are
/// left stopped only if it succeeds (the caller stops them either way).
pub fn run(
    rig: &mut dyn DriveRig,
    opts: &PlanOptions,
    progress: &mut dyn FnMut(&Burst),
) -> Result<Recording> {
    let l = opts.limits;
    let mut runner = Runner {
        rig,
        opts: *opts,
        rec: Recording::default(),
        home: Sample {
            t_s: 0.0,
            range_m: 0.0,
            bearing_deg: 0.0,
        },
        last_seen_s: 0.0,
    };
    let t0 = runner.rig.now();
    runner.last_seen_s = t0;
    runner.hold([0.0; 2], opts.rest_s, false)?;
    let now = runner.rig.now();
    runner.home = runner.rest_observation(now)?;
    let home = runner.home;
    if home.range_m < l.min_distance_m + l.max_travel_m + 0.1 {
        bail!(
            "the marker is {:.2} m away: put it at least {:.2} m ahead (1-1.5 m)",
            home.range_m,
            l.min_distance_m + l.max_travel_m + 0.1
        );
    }
    if home.bearing_deg.abs() > l.max_bearing_deg / 2.0 {
        bail!(
            "the marker is {:.1} deg off the robot's axis: turn the robot towards it (within \
             {:.1} deg)",
            home.bearing_deg,
            l.max_bearing_deg / 2.0
        );
    }
    let mut scatter = [0.0; 3];
    runner.rest_scatter(&mut scatter);
    for duty in STRAIGHT_DUTIES
        .iter()
        .copied()
        .filter(|d| *d <= l.max_duty + 1e-9)
    {
        let e = runner.estimate();
        let out_s = (opts.travel_m / (1.2 * e.speed(duty))).clamp(0.15, 0.8);
        runner.burst(Kind::Straight, [duty, duty], out_s)?;
        runner.rest_scatter(&mut scatter);
        if let Some(b) = runner.rec.bursts.last() {
            progress(b);
        }
    }
    let turn = opts.turn_deg.to_radians();
    for rate in TURN_RATES {
        for (kind, sign) in [
            (Kind::Spin, 1.0),
            (Kind::Spin, -1.0),
            (Kind::Single, 1.0),
            (Kind::Single, -1.0),
        ] {
            let e = runner.estimate();
            let base = e.base();
            // Spin: w = 2 v / b; one wheel: w = v / b.
            let (speed, duty) = match kind {
                Kind::Spin => {
                    let d = e.duty_for(rate * base / 2.0, l.max_duty);
                    (e.speed(d), [-sign * d, sign * d])
                }
                _ => {
                    let d = e.duty_for(rate * base, l.max_duty);
                    let duty = if sign > 0.0 { [0.0, d] } else { [d, 0.0] };
                    (e.speed(d), duty)
                }
            };
            let w = match kind {
                Kind::Spin => 2.0 * speed / base,
                _ => speed / base,
            };
            let out_s = (turn / (1.2 * w)).clamp(0.1, 0.6);
            runner.burst(kind, duty, out_s)?;
            runner.rest_scatter(&mut scatter);
            if let Some(b) = runner.rec.bursts.last() {
                progress(b);
            }
        }
    }
    runner.rig.send([0.0; 2])?;
    let e = runner.estimate();
    let mut rec = runner.rec;
    let dof = scatter[2].max(1.0);
    rec.rest_sigma = [
        (scatter[0] / dof).sqrt().max(5e-4),
        (scatter[1] / dof).sqrt().max(0.01),
    ];
    rec.estimate = Some(e.model());
    if rec.bursts.is_empty() {
        return Err(anyhow!("no burst within max_duty {}", l.max_duty));
    }
    Ok(rec)
}

#[cfg(test)]
mod tests {
    use super::*;
    use crate::calibrate::drive::Sighting;

    /// A robot without lag whose wheels run at `k * duty`, the camera on the axle, the
    /// marker `range` ahead; blind from `blind_from_s` on.
    struct FakeRig {
        t: f64,
        pose: [f64; 3],
        duty: [f64; 2],
        k: f64,
        base: f64,
        marker: [f64; 2],
        blind_from_s: f64,
        nearest_m: f64,
    }

    impl FakeRig {
        fn new(k: f64, range: f64) -> Self {
            Self {
                t: 0.0,
                pose: [0.0; 3],
                duty: [0.0; 2],
                k,
                base: 0.15,
                marker: [range, 0.0],
                blind_from_s: f64::INFINITY,
                nearest_m: range,
            }
        }
    }

    impl DriveRig for FakeRig {
        fn now(&self) -> f64 {
            self.t
        }
        fn send(&mut self, duty: [f64; 2]) -> Result<f64> {
            self.duty = duty;
            Ok(self.t)
        }
        fn next_frame(&mut self) -> Result<Frame> {
            let dt = 1.0 / 30.0;
            let [l, r] = self.duty.map(|d| d * self.k);
            let [x, y, th] = &mut self.pose;
            *x += (l + r) / 2.0 * dt * th.cos();
            *y += (l + r) / 2.0 * dt * th.sin();
            *th += (r - l) / self.base * dt;
            self.t += dt;
            let d = [self.marker[0] - *x, self.marker[1] - *y];
            let range = d[0].hypot(d[1]);
            self.nearest_m = self.nearest_m.min(range);
            let seen = (self.t < self.blind_from_s).then(|| Sighting {
                distance_m: range,
                bearing_deg: -(d[1].atan2(d[0]) - *th).to_degrees(),
                elevation_deg: 0.0,
            });
            Ok(Frame { t_s: self.t, seen })
        }
        fn stop(&mut self) -> Result<()> {
            self.duty = [0.0; 2];
            Ok(())
        }
    }

    fn options() -> PlanOptions {
        PlanOptions::new(
            Limits {
                min_distance_m: 0.5,
                max_travel_m: 0.3,
                max_bearing_deg: 15.0,
                lost_s: 0.3,
                max_duty: 1.0,
            },
            0.0,
        )
    }

    #[test]
    fn a_fast_robot_stays_within_the_limits_and_comes_back() {
        // 3 m/s at full duty: faster than the plan's first guess.
        let mut rig = FakeRig::new(3.0, 1.0);
        let rec = run(&mut rig, &options(), &mut |_| {}).unwrap();
        assert_eq!(rec.bursts.len(), 16);
        assert!(rig.nearest_m > 0.5 + 0.2, "{}", rig.nearest_m);
        // Back where it started (no lag, no noise: to the fake's Euler steps), heading
        // included.
        assert!(rig.pose.iter().all(|v| v.abs() < 1e-3), "{:?}", rig.pose);
        for b in &rec.bursts {
            assert!(
                b.travel_m < 0.3 && b.bearing_change_deg.abs() < 15.0,
                "{b:?}"
            );
        }
        // Each burst's segment starts with its duty and ends stopped.
        let segments = rec.segments();
        for (s, b) in segments.iter().zip(&rec.bursts) {
            assert_eq!(s.commands.first().map(|c| c.duty), Some(b.duty));
            assert_eq!(s.commands.last().map(|c| c.duty), Some([0.0; 2]));
        }
        assert!(rec
            .commands
            .iter()
            .all(|c| c.duty.iter().all(|d| d.abs() <= 1.0)));
    }

    #[test]
    fn a_burst_is_cut_short_at_the_travel_limit() {
        // 1.5 m/s, planned for 12 cm of travel, but max_travel 0.1 m less the coast.
        let mut rig = FakeRig::new(1.5, 1.2);
        let mut opts = options();
        opts.limits.max_travel_m = 0.1;
        let rec = run(&mut rig, &opts, &mut |_| {}).unwrap();
        assert!(
            rec.bursts
                .iter()
                .any(|b| b.cut_short == Some("travel limit")),
            "{:?}",
            rec.bursts
        );
        assert!(
            rec.bursts.iter().all(|b| b.travel_m <= 0.1),
            "{:?}",
            rec.bursts
        );
    }

    #[test]
    fn a_lost_marker_or_a_bad_start_ends_the_run() {
        let mut rig = FakeRig::new(1.0, 1.2);
        rig.blind_from_s = 3.0;
        let e = run(&mut rig, &options(), &mut |_| {}).unwrap_err();
        assert!(e.to_string().contains("out of sight"), "{e}");
        let mut near = FakeRig::new(1.0, 0.7);
        let e = run(&mut near, &options(), &mut |_| {}).unwrap_err();
        assert!(e.to_string().contains("at least 0.90 m"), "{e}");
        let mut aside = FakeRig::new(1.0, 1.2);
        aside.marker = [1.2, -0.3];
        let e = run(&mut aside, &options(), &mut |_| {}).unwrap_err();
        assert!(e.to_string().contains("off the robot's axis"), "{e}");
    }
}
