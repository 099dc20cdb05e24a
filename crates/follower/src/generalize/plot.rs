//! The SVG plots of `follower generalize --plots DIR`, written as plain SVG text (no
//! plotting backend needed for vector output): one detection-rate curve per axis, with the
//! Wilson 95% interval of each bin, and the confidence reliability diagram.

use std::fmt::Write as _;

const W: f64 = 640.0;
const H: f64 = 400.0;
const LEFT: f64 = 64.0;
const RIGHT: f64 = 24.0;
const TOP: f64 = 40.0;
const BOTTOM: f64 = 56.0;

/// The Wilson score interval (95%) of `k` successes in `n` trials.
pub fn wilson(k: usize, n: usize) -> (f64, f64) {
    if n == 0 {
        return (0.0, 1.0);
    }
    let (k, n) = (k as f64, n as f64);
    let z = 1.96f64;
    let p = k / n;
    let denom = 1.0 + z * z / n;
    let centre = (p + z * z / (2.0 * n)) / denom;
    let half = z * (p * (1.0 - p) / n + z * z / (4.0 * n * n)).sqrt() / denom;
    ((centre - half).max(0.0), (centre + half).min(1.0))
}

fn esc(s: &str) -> String {
    s.replace('&', "&amp;")
        .replace('<', "&lt;")
        .replace('>', "&gt;")
}

/// A plot frame: axes, grid and labels, with the x mapping.
struct Frame {
    svg: String,
    x0: f64,
    x1: f64,
    log: bool,
}

impl Frame {
    fn new(title: &str, xlabel: &str, ylabel: &str, x0: f64, x1: f64, log: bool) -> Self {
        let mut svg = String::new();
        let _ = write!(
            svg,
            "<svg xmlns=\"http://www.w3.org/2000/svg\" width=\"{W}\" height=\"{H}\" \
             viewBox=\"0 0 {W} {H}\" font-family=\"DejaVu Sans, sans-serif\" font-size=\"12\">\n\
             <rect width=\"{W}\" height=\"{H}\" fill=\"white\"/>\n\
             <text x=\"{}\" y=\"22\" text-anchor=\"middle\" font-size=\"14\">{}</text>\n\
             <text x=\"{}\" y=\"{}\" text-anchor=\"middle\">{}</text>\n\
             <text x=\"16\" y=\"{}\" text-anchor=\"middle\" transform=\"rotate(-90 16 {})\">{}</text>\n",
            W / 2.0,
            esc(title),
            LEFT + (W - LEFT - RIGHT) / 2.0,
            H - 12.0,
            esc(xlabel),
            TOP + (H - TOP - BOTTOM) / 2.0,
            TOP + (H - TOP - BOTTOM) / 2.0,
            esc(ylabel),
        );
        let f = Self { svg, x0, x1, log };
        let mut f = f;
        for i in 0..=5 {
            let v = f64::from(i) / 5.0;
            let y = f.y(v);
            let _ = writeln!(
                f.svg,
                "<line x1=\"{LEFT}\" y1=\"{y:.1}\" x2=\"{:.1}\" y2=\"{y:.1}\" stroke=\"#ddd\"/>\
                 <text x=\"{:.1}\" y=\"{:.1}\" text-anchor=\"end\">{v:.1}</text>",
                W - RIGHT,
                LEFT - 6.0,
                y + 4.0
            );
        }
        let _ = writeln!(
            f.svg,
            "<rect x=\"{LEFT}\" y=\"{TOP}\" width=\"{:.1}\" height=\"{:.1}\" fill=\"none\" stroke=\"black\"/>",
            W - LEFT - RIGHT,
            H - TOP - BOTTOM
        );
        f
    }

    fn x(&self, v: f64) -> f64 {
        let t = if self.log {
            (v.ln() - self.x0.ln()) / (self.x1.ln() - self.x0.ln())
        } else {
            (v - self.x0) / (self.x1 - self.x0)
        };
        LEFT + t * (W - LEFT - RIGHT)
    }

    fn y(&self, v: f64) -> f64 {
        TOP + (1.0 - v) * (H - TOP - BOTTOM)
    }

    fn x_tick(&mut self, v: f64) {
        let x = self.x(v);
        let label = if v.fract() == 0.0 {
            format!("{v:.0}")
        } else {
            format!("{v}")
        };
        let _ = writeln!(
            self.svg,
            "<line x1=\"{x:.1}\" y1=\"{:.1}\" x2=\"{x:.1}\" y2=\"{:.1}\" stroke=\"black\"/>\
             <text x=\"{x:.1}\" y=\"{:.1}\" text-anchor=\"middle\">{label}</text>",
            H - BOTTOM,
            H - BOTTOM + 5.0,
            H - BOTTOM + 18.0
        );
    }

    fn finish(mut self) -> String {
        self.svg.push_str("</svg>\n");
        self.svg
    }
}

/// One bin of a curve: its edges, detected and frames.
pub struct Bin {
    /// Lower edge.
    pub lo: f64,
    /// Upper edge.
    pub hi: f64,
    /// Frames detected.
    pub detected: usize,
    /// Frames.
    pub frames: usize,
}

/// The detection-rate curve of one axis: a point per bin at its middle (geometric middle on a
/// log axis) with its Wilson interval, joined by a line; the bin edges as ticks.
pub fn curve(title: &str, xlabel: &str, bins: &[Bin], log: bool) -> String {
    let (Some(first), Some(last)) = (bins.first(), bins.last()) else {
        return Frame::new(title, xlabel, "detection rate", 0.0, 1.0, false).finish();
    };
    let mut f = Frame::new(title, xlabel, "detection rate", first.lo, last.hi, log);
    for b in bins {
        f.x_tick(b.lo);
    }
    f.x_tick(last.hi);
    let mut points = Vec::new();
    for b in bins.iter().filter(|b| b.frames > 0) {
        let mid = if log {
            (b.lo * b.hi).sqrt()
        } else {
            (b.lo + b.hi) / 2.0
        };
        let (lo, hi) = wilson(b.detected, b.frames);
        let rate = b.detected as f64 / b.frames as f64;
        let x = f.x(mid);
        let _ = writeln!(
            f.svg,
            "<line x1=\"{x:.1}\" y1=\"{:.1}\" x2=\"{x:.1}\" y2=\"{:.1}\" stroke=\"#1f77b4\" \
             stroke-width=\"1.5\"/>",
            f.y(lo),
            f.y(hi)
        );
        points.push((x, f.y(rate), b.detected, b.frames));
    }
    let path: Vec<String> = points
        .iter()
        .map(|(x, y, _, _)| format!("{x:.1},{y:.1}"))
        .collect();
    let _ = writeln!(
        f.svg,
        "<polyline points=\"{}\" fill=\"none\" stroke=\"#1f77b4\" stroke-width=\"2\"/>",
        path.join(" ")
    );
    for (x, y, k, n) in points {
        let _ = writeln!(
            f.svg,
            "<circle cx=\"{x:.1}\" cy=\"{y:.1}\" r=\"3.5\" fill=\"#1f77b4\"><title>{k}/{n}</title></circle>"
        );
    }
    f.finish()
}

/// One confidence bin: its edges, detections and how many were right.
pub struct CalBin {
    /// Lower edge.
    pub lo: f64,
    /// Upper edge.
    pub hi: f64,
    /// Detections with a confidence in the bin.
    pub count: usize,
    /// Of them, true detections.
    pub correct: usize,
}

/// The reliability diagram: fraction correct against confidence, with the diagonal of a
/// calibrated confidence and each bin's count written above its point.
pub fn calibration(title: &str, bins: &[CalBin]) -> String {
    let mut f = Frame::new(
        title,
        "detector confidence",
        "fraction of detections correct",
        0.0,
        1.0,
        false,
    );
    for i in 0..=10 {
        f.x_tick(f64::from(i) / 10.0);
    }
    let _ = writeln!(
        f.svg,
        "<line x1=\"{:.1}\" y1=\"{:.1}\" x2=\"{:.1}\" y2=\"{:.1}\" stroke=\"#999\" stroke-dasharray=\"4 4\"/>",
        f.x(0.0),
        f.y(0.0),
        f.x(1.0),
        f.y(1.0)
    );
    for b in bins.iter().filter(|b| b.count > 0) {
        let x = f.x((b.lo + b.hi) / 2.0);
        let (lo, hi) = wilson(b.correct, b.count);
        let y = f.y(b.correct as f64 / b.count as f64);
        let _ = writeln!(
            f.svg,
            "<line x1=\"{x:.1}\" y1=\"{:.1}\" x2=\"{x:.1}\" y2=\"{:.1}\" stroke=\"#d62728\" stroke-width=\"1.5\"/>\
             <circle cx=\"{x:.1}\" cy=\"{y:.1}\" r=\"4\" fill=\"#d62728\"/>\
             <text x=\"{x:.1}\" y=\"{:.1}\" text-anchor=\"middle\" font-size=\"10\">{}</text>",
            f.y(lo),
            f.y(hi),
            (f.y(hi) - 6.0).max(TOP + 10.0),
            b.count
        );
    }
    f.finish()
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn wilson_brackets_the_rate() {
        let (lo, hi) = wilson(40, 40);
        assert!(hi == 1.0 && lo > 0.9 && lo < 0.92, "{lo}");
        let (lo, hi) = wilson(20, 40);
        assert!(lo < 0.5 && hi > 0.5 && (0.5 - lo - (hi - 0.5)).abs() < 1e-12);
        assert_eq!(wilson(0, 0), (0.0, 1.0));
    }

    #[test]
    fn plots_are_svg() {
        let bins = [
            Bin {
                lo: 6.0,
                hi: 8.0,
                detected: 1,
                frames: 4,
            },
            Bin {
                lo: 8.0,
                hi: 12.0,
                detected: 4,
                frames: 4,
            },
        ];
        let s = curve("TL size", "TL <px>", &bins, true);
        assert!(s.starts_with("<svg") && s.ends_with("</svg>\n"));
        assert!(s.contains("TL &lt;px&gt;") && s.contains("<polyline"));
        let c = calibration(
            "calibration",
            &[CalBin {
                lo: 0.5,
                hi: 0.6,
                count: 3,
                correct: 2,
            }],
        );
        assert!(c.contains("<circle"));
    }
}
