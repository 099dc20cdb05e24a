//! The drive model and its fit: what the camera saw of a static marker while the robot drove
//! known duty, turned into each wheel's speed per duty, its deadband, the motor lag and the
//! command delay, and the wheel base.
//!
//! The model ([`DriveModel`]): a wheel given duty `d` (after the delay) heads for the speed
//! `slope * (|d| - deadband)` with the sign of `d` (zero inside the deadband) through a
//! first-order lag of time constant `lag_s`; unicycle kinematics move the axle's midpoint
//! (forward speed `(vl + vr) / 2`, turn rate `(vr - vl) / wheel_base`, positive left); the
//! camera sits `camera_forward_m` ahead of the axle on the centre line. A static marker seen
//! from a moving robot changes its horizontal range and bearing only because the robot
//! moves, so each [`Segment`] (a burst that starts at rest) predicts the range and bearing of
//! every frame from the rest observation before it and the duty commanded; [`fit`] adjusts
//! the model (Levenberg–Marquardt, residuals weighted by the rest frames' scatter) until the
//! predictions match what was seen. Segments are independent: an error in one does not
//! carry into the next, and the robot's drift between bursts does not matter.

use std::fmt;

use serde::Serialize;

/// Integration step of the prediction, seconds (the lag is integrated exactly; the step only
/// limits the error of the kinematics, well under a millimetre over a burst).
pub const STEP_S: f64 = 0.002;

/// A differential-drive robot's motors as the calibration measures them.
#[derive(Clone, Copy, Debug, PartialEq, Serialize)]
pub struct DriveModel {
    /// Wheel speed gained per unit of duty above the deadband, m/s (left, right).
    pub slope_m_s: [f64; 2],
    /// The largest duty that does not move the wheel (left, right).
    pub deadband: [f64; 2],
    /// Time constant of each wheel's first-order speed response, seconds.
    pub lag_s: f64,
    /// Pure delay from a command to the motors acting on it as the camera sees it (the
    /// frame's own latency included), seconds.
    pub delay_s: f64,
    /// Distance between the wheels' contact points, metres.
    pub wheel_base_m: f64,
}

impl DriveModel {
    /// The steady speed of wheel `side` (0 left, 1 right) at `duty`, m/s.
    pub fn wheel_speed(&self, side: usize, duty: f64) -> f64 {
        let magnitude = duty.abs().min(1.0);
        if magnitude <= self.deadband[side] {
            0.0
        } else {
            (self.slope_m_s[side] * (magnitude - self.deadband[side])).copysign(duty)
        }
    }

    /// The parameters as a vector: slope left, right, deadband left, right, lag, delay,
    /// wheel base.
    pub fn to_vec(self) -> [f64; 7] {
        [
            self.slope_m_s[0],
            self.slope_m_s[1],
            self.deadband[0],
            self.deadband[1],
            self.lag_s,
            self.delay_s,
            self.wheel_base_m,
        ]
    }

    /// The model of a parameter vector, each value clamped into its physical range.
    pub fn from_vec(p: &[f64; 7]) -> Self {
        Self {
            slope_m_s: [p[0].clamp(1e-3, 50.0), p[1].clamp(1e-3, 50.0)],
            deadband: [p[2].clamp(0.0, 0.95), p[3].clamp(0.0, 0.95)],
            lag_s: p[4].clamp(1e-3, 3.0),
            delay_s: p[5].clamp(0.0, 1.0),
            wheel_base_m: p[6].clamp(0.01, 3.0),
        }
    }
}

/// A duty command from `t_s` on, until the next one.
#[derive(Clone, Copy, Debug, PartialEq, Serialize)]
pub struct Command {
    /// When it was sent, seconds.
    pub t_s: f64,
    /// Duty (left, right), -1..=1.
    pub duty: [f64; 2],
}

/// What the camera saw of the marker in one frame.
#[derive(Clone, Copy, Debug, PartialEq, Serialize)]
pub struct Sample {
    /// When the frame was taken, seconds.
    pub t_s: f64,
    /// Horizontal distance from the camera to the marker's centre, metres.
    pub range_m: f64,
    /// Bearing of the marker's centre, degrees, positive to the right.
    pub bearing_deg: f64,
}

/// One burst, from rest: the rest observation it starts from, the duty sent, the frames.
#[derive(Clone, Debug, PartialEq, Serialize)]
pub struct Segment {
    /// The robot at rest before the burst (averaged over the rest frames); its time is the
    /// burst's start.
    pub start: Sample,
    /// The commands from the start on, in time order.
    pub commands: Vec<Command>,
    /// The frames that saw the marker during and after the burst, in time order.
    pub samples: Vec<Sample>,
}

/// Wraps an angle into `(-pi, pi]`.
fn wrap(a: f64) -> f64 {
    let tau = std::f64::consts::TAU;
    let w = a.rem_euclid(tau);
    if w > std::f64::consts::PI {
        w - tau
    } else {
        w
    }
}

/// The range and bearing `model` predicts for each of `segment`'s samples, with the camera
/// `camera_forward_m` ahead of the axle.
pub fn predict(model: &DriveModel, segment: &Segment, camera_forward_m: f64) -> Vec<[f64; 2]> {
    let f = camera_forward_m;
    // The robot starts at the origin heading along +x; the marker is where the rest
    // observation puts it (bearing positive right is clockwise, towards -y).
    let sight = -segment.start.bearing_deg.to_radians();
    let r0 = segment.start.range_m;
    let marker = [f + r0 * sight.cos(), r0 * sight.sin()];
    let (mut x, mut y, mut th) = (0.0f64, 0.0f64, 0.0f64);
    let mut v = [0.0f64; 2];
    let mut t = segment.start.t_s;
    let commands = &segment.commands;
    let delay = model.delay_s;
    // Index of the command in effect (sent at least `delay` ago), if any.
    let mut active: Option<usize> = None;
    while let Some(next) = commands.get(active.map_or(0, |i| i + 1)) {
        if next.t_s + delay <= t {
            active = Some(active.map_or(0, |i| i + 1));
        } else {
            break;
        }
    }
    let mut out = Vec::with_capacity(segment.samples.len());
    for s in &segment.samples {
        while t < s.t_s - 1e-12 {
            let next_change = commands
                .get(active.map_or(0, |i| i + 1))
                .map_or(f64::INFINITY, |c| c.t_s + delay);
            let h = STEP_S.min(s.t_s - t).min(next_change - t).max(1e-9);
            let duty = active.map_or([0.0; 2], |i| commands[i].duty);
            let decay = (-h / model.lag_s).exp();
            // The mean speed over the step, exact for a first-order response to a constant
            // target, and the speed at its end.
            let mut mean = [0.0; 2];
            for side in 0..2 {
                let target = model.wheel_speed(side, duty[side]);
                mean[side] = target + (v[side] - target) * model.lag_s / h * (1.0 - decay);
                v[side] = target + (v[side] - target) * decay;
            }
            let forward = (mean[0] + mean[1]) / 2.0;
            let turn = (mean[1] - mean[0]) / model.wheel_base_m;
            let mid = th + turn * h / 2.0;
            x += forward * h * mid.cos();
            y += forward * h * mid.sin();
            th += turn * h;
            t += h;
            if t >= next_change - 1e-12 {
                active = Some(active.map_or(0, |i| i + 1));
            }
        }
        let cam = [x + f * th.cos(), y + f * th.sin()];
        let d = [marker[0] - cam[0], marker[1] - cam[1]];
        let range = d[0].hypot(d[1]);
        let bearing = -wrap(d[1].atan2(d[0]) - th).to_degrees();
        out.push([range, bearing]);
    }
    out
}

/// How to weigh and place the observations.
#[derive(Clone, Copy, Debug, PartialEq)]
pub struct FitOptions {
    /// Camera ahead of the wheel axle, metres.
    pub camera_forward_m: f64,
    /// Scatter of the range at rest, metres (the residuals' unit).
    pub range_sigma_m: f64,
    /// Scatter of the bearing at rest, degrees.
    pub bearing_sigma_deg: f64,
}

/// A fitted model and how well it explains the frames.
#[derive(Clone, Debug, PartialEq, Serialize)]
pub struct DriveFit {
    /// The model.
    pub model: DriveModel,
    /// One-sigma uncertainty of each parameter, in [`DriveModel::to_vec`]'s order (from the
    /// Jacobian, scaled by the residuals: noise only, not model error).
    pub sigma: [f64; 7],
    /// Root-mean-square range residual, metres.
    pub rms_range_m: f64,
    /// Root-mean-square bearing residual, degrees.
    pub rms_bearing_deg: f64,
    /// Frames used.
    pub samples: usize,
    /// Levenberg–Marquardt iterations of the best start.
    pub iterations: usize,
}

/// Why a fit failed.
#[derive(Clone, Debug, PartialEq)]
pub enum FitError {
    /// Fewer frames than a fit needs.
    TooFewSamples(usize),
    /// The normal equations are singular: some parameter is not determined by the bursts.
    Singular,
}

impl fmt::Display for FitError {
    fn fmt(&self, f: &mut fmt::Formatter<'_>) -> fmt::Result {
        match self {
            FitError::TooFewSamples(n) => write!(f, "{n} frames saw the marker: too few to fit"),
            FitError::Singular => f.write_str(
                "the bursts do not determine every parameter (singular normal equations)",
            ),
        }
    }
}

impl std::error::Error for FitError {}

/// The weighted residuals of `p` over all segments.
fn residuals(p: &[f64; 7], segments: &[Segment], opts: &FitOptions, out: &mut Vec<f64>) {
    out.clear();
    let model = DriveModel::from_vec(p);
    for seg in segments {
        for (pred, s) in predict(&model, seg, opts.camera_forward_m)
            .iter()
            .zip(&seg.samples)
        {
            out.push((pred[0] - s.range_m) / opts.range_sigma_m);
            out.push((pred[1] - s.bearing_deg) / opts.bearing_sigma_deg);
        }
    }
}

fn cost(r: &[f64]) -> f64 {
    r.iter().map(|v| v * v).sum::<f64>() / 2.0
}

/// Solves `a x = b` (Gaussian elimination with partial pivoting); `None` when singular.
fn solve(mut a: [[f64; 7]; 7], mut b: [f64; 7]) -> Option<[f64; 7]> {
    for col in 0..7 {
        let pivot = (col..7).max_by(|&i, &j| a[i][col].abs().total_cmp(&a[j][col].abs()))?;
        if a[pivot][col].abs() < 1e-300 {
            return None;
        }
        a.swap(col, pivot);
        b.swap(col, pivot);
        let pivot_row = a[col];
        for row in col + 1..7 {
            let k = a[row][col] / pivot_row[col];
            for (x, p) in a[row].iter_mut().zip(&pivot_row).skip(col) {
                *x -= k * p;
            }
            b[row] -= k * b[col];
        }
    }
    let mut x = [0.0; 7];
    for row in (0..7).rev() {
        let s: f64 = (row + 1..7).map(|c| a[row][c] * x[c]).sum();
        x[row] = (b[row] - s) / a[row][row];
    }
    x.iter().all(|v| v.is_finite()).then_some(x)
}

/// Finite-difference steps per parameter.
const STEPS: [f64; 7] = [1e-4, 1e-4, 1e-5, 1e-5, 1e-5, 1e-5, 1e-5];

/// The Jacobian of the residuals (central differences), as `J^T J` and `J^T r`.
fn normal_equations(
    p: &[f64; 7],
    r: &[f64],
    segments: &[Segment],
    opts: &FitOptions,
) -> ([[f64; 7]; 7], [f64; 7]) {
    let mut columns: Vec<Vec<f64>> = Vec::with_capacity(7);
    let (mut plus, mut minus) = (Vec::new(), Vec::new());
    for (i, step) in STEPS.iter().enumerate() {
        let mut hi = *p;
        let mut lo = *p;
        hi[i] += step;
        lo[i] -= step;
        // The difference over the clamped values, so a bound halves the step, not the slope.
        let hi = DriveModel::from_vec(&hi).to_vec();
        let lo = DriveModel::from_vec(&lo).to_vec();
        let width = hi[i] - lo[i];
        if width <= 0.0 {
            columns.push(vec![0.0; r.len()]);
            continue;
        }
        residuals(&hi, segments, opts, &mut plus);
        residuals(&lo, segments, opts, &mut minus);
        columns.push(
            plus.iter()
                .zip(&minus)
                .map(|(a, b)| (a - b) / width)
                .collect(),
        );
    }
    let mut jtj = [[0.0; 7]; 7];
    let mut jtr = [0.0; 7];
    for i in 0..7 {
        for j in i..7 {
            let s: f64 = columns[i].iter().zip(&columns[j]).map(|(a, b)| a * b).sum();
            jtj[i][j] = s;
            jtj[j][i] = s;
        }
        jtr[i] = columns[i].iter().zip(r).map(|(a, b)| a * b).sum();
    }
    (jtj, jtr)
}

/// Where one descent ended: the parameters, the cost, the iterations and the last normal
/// matrix.
type Descent = ([f64; 7], f64, usize, [[f64; 7]; 7]);

/// One Levenberg–Marquardt descent from `start`.
fn descend(start: [f64; 7], segments: &[Segment], opts: &FitOptions) -> Descent {
    let mut p = DriveModel::from_vec(&start).to_vec();
    let mut r = Vec::new();
    residuals(&p, segments, opts, &mut r);
    let mut c = cost(&r);
    let mut lambda = 1e-3;
    let mut trial = Vec::new();
    let mut iterations = 0;
    let (mut jtj, mut jtr) = normal_equations(&p, &r, segments, opts);
    while iterations < 200 {
        iterations += 1;
        let mut a = jtj;
        for (i, row) in a.iter_mut().enumerate() {
            row[i] += lambda * jtj[i][i].max(1e-12);
        }
        let Some(delta) = solve(a, jtr.map(|v| -v)) else {
            break;
        };
        let mut q = p;
        for i in 0..7 {
            q[i] += delta[i];
        }
        let q = DriveModel::from_vec(&q).to_vec();
        residuals(&q, segments, opts, &mut trial);
        let cq = cost(&trial);
        if cq < c {
            let gain = (c - cq) / c.max(1e-300);
            p = q;
            c = cq;
            std::mem::swap(&mut r, &mut trial);
            lambda = (lambda / 3.0).max(1e-9);
            (jtj, jtr) = normal_equations(&p, &r, segments, opts);
            if gain < 1e-10 {
                break;
            }
        } else {
            lambda *= 4.0;
            if lambda > 1e8 {
                break;
            }
        }
    }
    (p, c, iterations, jtj)
}

/// Fits the model to `segments`, starting from `initial` and from variations of its
/// deadbands, lag and delay (the deadband's kink and the lag/delay trade-off have local
/// minima); keeps the best.
pub fn fit(
    segments: &[Segment],
    initial: &DriveModel,
    opts: &FitOptions,
) -> Result<DriveFit, FitError> {
    let n: usize = segments.iter().map(|s| s.samples.len()).sum();
    if n < 20 {
        return Err(FitError::TooFewSamples(n));
    }
    let base = initial.to_vec();
    let mut starts = vec![base];
    for (deadband, lag, delay) in [(0.0, 0.05, 0.0), (0.1, 0.15, 0.05), (0.05, 0.1, 0.02)] {
        let mut s = base;
        s[2] = deadband;
        s[3] = deadband;
        s[4] = lag;
        s[5] = delay;
        starts.push(s);
    }
    let mut best: Option<Descent> = None;
    for s in starts {
        let found = descend(s, segments, opts);
        if best.as_ref().is_none_or(|b| found.1 < b.1) {
            best = Some(found);
        }
    }
    let Some((p, c, iterations, jtj)) = best else {
        return Err(FitError::Singular);
    };
    let model = DriveModel::from_vec(&p);
    let dof = (2 * n).saturating_sub(7).max(1) as f64;
    let scale = 2.0 * c / dof;
    let mut sigma = [0.0; 7];
    for (i, s) in sigma.iter_mut().enumerate() {
        let mut e = [0.0; 7];
        e[i] = 1.0;
        let column = solve(jtj, e).ok_or(FitError::Singular)?;
        *s = (column[i].max(0.0) * scale).sqrt();
    }
    let mut r = Vec::new();
    residuals(&p, segments, opts, &mut r);
    let rms = |offset: usize, unit: f64| {
        let v: Vec<f64> = r.iter().skip(offset).step_by(2).map(|x| x * unit).collect();
        (v.iter().map(|x| x * x).sum::<f64>() / v.len().max(1) as f64).sqrt()
    };
    Ok(DriveFit {
        model,
        sigma,
        rms_range_m: rms(0, opts.range_sigma_m),
        rms_bearing_deg: rms(1, opts.bearing_sigma_deg),
        samples: n,
        iterations,
    })
}

#[cfg(test)]
mod tests {
    use super::*;
    use rand::{Rng, SeedableRng};
    use rand_pcg::Pcg64;

    fn robot() -> DriveModel {
        DriveModel {
            slope_m_s: [0.58, 0.66],
            deadband: [0.08, 0.06],
            lag_s: 0.09,
            delay_s: 0.04,
            wheel_base_m: 0.16,
        }
    }

    /// A burst at `duty` for `on_s`, stopped, and frames every `dt` until `end_s`.
    fn burst(start: Sample, duty: [f64; 2], on_s: f64, end_s: f64, dt: f64) -> Segment {
        let t0 = start.t_s;
        let samples = (1..)
            .map(|k| t0 + k as f64 * dt)
            .take_while(|t| *t <= t0 + end_s)
            .map(|t| Sample {
                t_s: t,
                range_m: 0.0,
                bearing_deg: 0.0,
            })
            .collect();
        Segment {
            start,
            commands: vec![
                Command { t_s: t0, duty },
                Command {
                    t_s: t0 + on_s,
                    duty: [0.0, 0.0],
                },
                Command {
                    t_s: t0 + on_s + 0.4,
                    duty: [-duty[0], -duty[1]],
                },
                Command {
                    t_s: t0 + 2.0 * on_s + 0.4,
                    duty: [0.0, 0.0],
                },
            ],
            samples,
        }
    }

    #[test]
    fn a_straight_burst_follows_the_first_order_step_response() {
        // Equal wheels, no delay, marker dead ahead: the range shrinks by the integral of
        // v (1 - exp(-t / tau)), that is v (t - tau (1 - exp(-t / tau))).
        let model = DriveModel {
            slope_m_s: [0.5, 0.5],
            deadband: [0.0, 0.0],
            lag_s: 0.1,
            delay_s: 0.0,
            wheel_base_m: 0.15,
        };
        let start = Sample {
            t_s: 2.0,
            range_m: 1.2,
            bearing_deg: 0.0,
        };
        let seg = burst(start, [0.6, 0.6], 0.5, 0.5, 0.05);
        let pred = predict(&model, &seg, 0.08);
        for (p, s) in pred.iter().zip(&seg.samples) {
            let t = s.t_s - 2.0;
            let travel = 0.3 * (t - 0.1 * (1.0 - (-t / 0.1f64).exp()));
            assert!((p[0] - (1.2 - travel)).abs() < 1e-9, "{t}: {p:?}");
            assert!(p[1].abs() < 1e-12);
        }
    }

    #[test]
    fn a_turn_in_place_sees_the_bearing_of_the_heading_change() {
        // Spin left at 0.1 m/s per wheel, no lag to speak of: heading +0.2 / 0.15 rad/s for
        // 0.3 s; the camera 0.08 m ahead of the axle sees the marker at the angle of the
        // marker from the camera's new position.
        let model = DriveModel {
            slope_m_s: [0.5, 0.5],
            deadband: [0.0, 0.0],
            lag_s: 1e-3,
            delay_s: 0.0,
            wheel_base_m: 0.15,
        };
        let start = Sample {
            t_s: 0.0,
            range_m: 1.0,
            bearing_deg: 0.0,
        };
        let mut seg = burst(start, [-0.2, 0.2], 0.3, 0.3, 0.3);
        seg.commands.truncate(2);
        let p = predict(&model, &seg, 0.08)[0];
        // The lag loses tau of the 0.3 s.
        let th: f64 = 0.2 / 0.15 * (0.3 - 1e-3);
        let cam = [0.08 * th.cos(), 0.08 * th.sin()];
        let d = [1.08 - cam[0], -cam[1]];
        let expected = -(d[1].atan2(d[0]) - th).to_degrees();
        assert!((p[1] - expected).abs() < 0.05, "{p:?} vs {expected}");
        assert!((p[0] - d[0].hypot(d[1])).abs() < 1e-3);
    }

    fn series(truth: &DriveModel, noise: f64, seed: u64) -> Vec<Segment> {
        let mut rng = Pcg64::seed_from_u64(seed);
        let dt = 1.0 / 30.0;
        let mut segments = Vec::new();
        let mut t = 1.0;
        let bursts: [([f64; 2], f64); 10] = [
            ([0.1, 0.1], 0.5),
            ([0.2, 0.2], 0.5),
            ([0.4, 0.4], 0.4),
            ([0.7, 0.7], 0.3),
            ([1.0, 1.0], 0.25),
            ([-0.25, 0.25], 0.3),
            ([0.25, -0.25], 0.3),
            ([0.35, 0.0], 0.3),
            ([0.0, 0.35], 0.3),
            ([0.15, 0.15], 0.5),
        ];
        for (duty, on) in bursts {
            let start = Sample {
                t_s: t,
                range_m: 1.2,
                bearing_deg: 1.0,
            };
            let mut seg = burst(start, duty, on, 2.0 * on + 1.2, dt);
            let pred = predict(truth, &seg, 0.08);
            for (s, p) in seg.samples.iter_mut().zip(pred) {
                s.range_m = p[0] + noise * 0.002 * (rng.gen::<f64>() - 0.5) * 3.46;
                s.bearing_deg = p[1] + noise * 0.05 * (rng.gen::<f64>() - 0.5) * 3.46;
            }
            t += 2.0 * on + 1.5;
            segments.push(seg);
        }
        segments
    }

    #[test]
    fn the_fit_recovers_a_known_robot_from_noisy_frames() {
        let truth = robot();
        let segments = series(&truth, 1.0, 7);
        let initial = DriveModel {
            slope_m_s: [0.5, 0.5],
            deadband: [0.03, 0.03],
            lag_s: 0.15,
            delay_s: 0.0,
            wheel_base_m: 0.12,
        };
        let opts = FitOptions {
            camera_forward_m: 0.08,
            range_sigma_m: 0.002,
            bearing_sigma_deg: 0.05,
        };
        let fit = fit(&segments, &initial, &opts).unwrap();
        let m = fit.model;
        for side in 0..2 {
            let top = m.wheel_speed(side, 1.0) / truth.wheel_speed(side, 1.0);
            assert!((top - 1.0).abs() < 0.01, "{m:?}");
            assert!(
                (m.deadband[side] - truth.deadband[side]).abs() < 0.005,
                "{m:?}"
            );
        }
        assert!((m.lag_s - truth.lag_s).abs() < 0.005, "{m:?}");
        assert!((m.delay_s - truth.delay_s).abs() < 0.005, "{m:?}");
        assert!(
            (m.wheel_base_m / truth.wheel_base_m - 1.0).abs() < 0.01,
            "{m:?}"
        );
        assert!(
            fit.rms_range_m < 0.002 && fit.rms_bearing_deg < 0.05,
            "{fit:?}"
        );
        assert!(fit.sigma.iter().all(|s| s.is_finite()), "{fit:?}");
    }

    #[test]
    fn too_few_frames_are_refused() {
        let segments = series(&robot(), 0.0, 1);
        let short = vec![Segment {
            samples: segments[0].samples[..5].to_vec(),
            ..segments[0].clone()
        }];
        let opts = FitOptions {
            camera_forward_m: 0.08,
            range_sigma_m: 0.002,
            bearing_sigma_deg: 0.05,
        };
        assert_eq!(
            fit(&short, &robot(), &opts),
            Err(FitError::TooFewSamples(5))
        );
    }
}
