//! The plot of `follower calibrate drive --plot`: an SVG written as text (no plotting
//! library, so the robot's build draws it too). Three panels over the run's time: the
//! marker's range and bearing as observed (dots) and as the fitted model predicts them
//! (lines, one per burst), and the duty sent to each wheel.

use std::fmt::Write as _;

use super::fit::{predict, DriveFit, Segment};

const W: f64 = 1200.0;
const PANEL_H: f64 = 220.0;
const LEFT: f64 = 80.0;
const RIGHT: f64 = 20.0;
const TOP: f64 = 40.0;
const GAP: f64 = 50.0;

/// One panel's coordinate map.
struct Panel {
    top: f64,
    t: (f64, f64),
    y: (f64, f64),
}

impl Panel {
    fn x(&self, t: f64) -> f64 {
        LEFT + (t - self.t.0) / (self.t.1 - self.t.0) * (W - LEFT - RIGHT)
    }

    fn y(&self, v: f64) -> f64 {
        self.top + PANEL_H - (v - self.y.0) / (self.y.1 - self.y.0) * PANEL_H
    }

    /// The frame, the title and a few ticks on each axis.
    fn axes(&self, out: &mut String, title: &str, unit: &str) {
        let _ = writeln!(
            out,
            r##"<rect x="{LEFT}" y="{:.1}" width="{:.1}" height="{PANEL_H}" fill="none" stroke="#888"/>"##,
            self.top,
            W - LEFT - RIGHT
        );
        let _ = writeln!(
            out,
            r#"<text x="{LEFT}" y="{:.1}" font-size="15">{title}</text>"#,
            self.top - 8.0
        );
        for i in 0..=4 {
            let v = self.y.0 + (self.y.1 - self.y.0) * f64::from(i) / 4.0;
            let y = self.y(v);
            let _ = writeln!(
                out,
                r##"<line x1="{:.1}" y1="{y:.1}" x2="{LEFT}" y2="{y:.1}" stroke="#888"/><text x="{:.1}" y="{:.1}" font-size="12" text-anchor="end">{v:.3}{unit}</text>"##,
                LEFT - 5.0,
                LEFT - 8.0,
                y + 4.0
            );
        }
        for i in 0..=10 {
            let t = self.t.0 + (self.t.1 - self.t.0) * f64::from(i) / 10.0;
            let x = self.x(t);
            let _ = writeln!(
                out,
                r##"<line x1="{x:.1}" y1="{:.1}" x2="{x:.1}" y2="{:.1}" stroke="#888"/><text x="{x:.1}" y="{:.1}" font-size="12" text-anchor="middle">{t:.1} s</text>"##,
                self.top + PANEL_H,
                self.top + PANEL_H + 5.0,
                self.top + PANEL_H + 18.0
            );
        }
    }
}

/// The smallest and largest of `values`, padded by 8 % of their range (at least 0.001) so no
/// point lies on a plot's frame; (0, 1) when there is no finite value.
pub(in crate::calibrate) fn span(values: impl Iterator<Item = f64>) -> (f64, f64) {
    let (lo, hi) = values.fold((f64::INFINITY, f64::NEG_INFINITY), |(a, b), v| {
        (a.min(v), b.max(v))
    });
    if !(lo.is_finite() && hi.is_finite()) {
        return (0.0, 1.0);
    }
    let pad = ((hi - lo) * 0.08).max(1e-3);
    (lo - pad, hi + pad)
}

/// The plot of `fit` over `segments`, as SVG text.
pub fn plot(fit: &DriveFit, segments: &[Segment], camera_forward_m: f64) -> String {
    let predicted: Vec<Vec<[f64; 2]>> = segments
        .iter()
        .map(|s| predict(&fit.model, s, camera_forward_m))
        .collect();
    let times = segments
        .iter()
        .flat_map(|s| std::iter::once(s.start.t_s).chain(s.samples.iter().map(|p| p.t_s)));
    let t = span(times);
    let h = TOP + 3.0 * (PANEL_H + GAP);
    let mut out = String::new();
    let _ = writeln!(
        out,
        r#"<svg xmlns="http://www.w3.org/2000/svg" width="{W}" height="{h}" viewBox="0 0 {W} {h}" font-family="sans-serif">"#
    );
    let _ = writeln!(out, r#"<rect width="100%" height="100%" fill="white"/>"#);
    let m = &fit.model;
    let _ = writeln!(
        out,
        r#"<text x="{LEFT}" y="20" font-size="16">follower calibrate drive: slope {:.3} / {:.3} m/s per duty, deadband {:.3} / {:.3}, lag {:.3} s, delay {:.3} s, wheel base {:.3} m (dots: observed, lines: fitted)</text>"#,
        m.slope_m_s[0],
        m.slope_m_s[1],
        m.deadband[0],
        m.deadband[1],
        m.lag_s,
        m.delay_s,
        m.wheel_base_m
    );
    for (k, (title, unit)) in [
        ("Range to the marker", " m"),
        ("Bearing of the marker", "°"),
    ]
    .iter()
    .enumerate()
    {
        let values = segments.iter().flat_map(|s| s.samples.iter()).map(|s| {
            if k == 0 {
                s.range_m
            } else {
                s.bearing_deg
            }
        });
        let panel = Panel {
            top: TOP + k as f64 * (PANEL_H + GAP),
            t,
            y: span(values),
        };
        panel.axes(&mut out, title, unit);
        for (seg, pred) in segments.iter().zip(&predicted) {
            for s in &seg.samples {
                let v = if k == 0 { s.range_m } else { s.bearing_deg };
                let _ = writeln!(
                    out,
                    r##"<circle cx="{:.1}" cy="{:.1}" r="1.8" fill="#1f5fbf"/>"##,
                    panel.x(s.t_s),
                    panel.y(v)
                );
            }
            let points: Vec<String> = seg
                .samples
                .iter()
                .zip(pred)
                .map(|(s, p)| format!("{:.1},{:.1}", panel.x(s.t_s), panel.y(p[k])))
                .collect();
            let _ = writeln!(
                out,
                r##"<polyline points="{}" fill="none" stroke="#d03020" stroke-width="1.2"/>"##,
                points.join(" ")
            );
        }
    }
    let panel = Panel {
        top: TOP + 2.0 * (PANEL_H + GAP),
        t,
        y: (-1.05, 1.05),
    };
    panel.axes(&mut out, "Duty sent (blue: left, red: right)", "");
    for (side, colour) in [(0, "#1f5fbf"), (1, "#d03020")] {
        for seg in segments {
            let end = seg.samples.last().map_or(seg.start.t_s, |s| s.t_s);
            let mut points = Vec::new();
            for (i, c) in seg.commands.iter().enumerate() {
                let next = seg.commands.get(i + 1).map_or(end, |n| n.t_s);
                let y = panel.y(c.duty[side]);
                points.push(format!("{:.1},{y:.1}", panel.x(c.t_s)));
                points.push(format!("{:.1},{y:.1}", panel.x(next)));
            }
            let _ = writeln!(
                out,
                r#"<polyline points="{}" fill="none" stroke="{colour}" stroke-width="1.2"/>"#,
                points.join(" ")
            );
        }
    }
    out.push_str("</svg>\n");
    out
}
