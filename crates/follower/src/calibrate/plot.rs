//! The calibration plots (PNG), drawn with plotters into an RGB buffer and written with the
//! `image` crate. Text uses DejaVu Sans, bundled under `assets/` with its licence (the
//! Bitstream Vera licence, which allows redistribution), so nothing depends on system fonts.

use std::path::Path;

use anyhow::{anyhow, Context as _, Result};
use follower_pose::calibrate::{IntrinsicsFit, ThesisFit};
use plotters::prelude::*;

const W: u32 = 1200;
const H: u32 = 560;

use crate::font::register;

/// Draws into a `W` x `H` buffer with `f`, then saves it as PNG at `path`.
fn draw(
    path: &Path,
    f: impl FnOnce(DrawingArea<BitMapBackend<'_>, plotters::coord::Shift>) -> Result<()>,
) -> Result<()> {
    register()?;
    let mut buf = vec![0u8; (W * H * 3) as usize];
    {
        let root = BitMapBackend::with_buffer(&mut buf, (W, H)).into_drawing_area();
        root.fill(&WHITE).map_err(|e| anyhow!("{e}"))?;
        f(root.clone())?;
        root.present().map_err(|e| anyhow!("{e}"))?;
    }
    let img = image::RgbImage::from_raw(W, H, buf).ok_or_else(|| anyhow!("bad buffer size"))?;
    img.save(path).context("cannot write the PNG")
}

/// A named, coloured set of (measured, fitted) points.
type Series<'a> = (&'a str, RGBColor, Vec<(f64, f64)>);

/// Measured-against-fitted scatter with the identity line.
fn panel(
    area: &DrawingArea<BitMapBackend<'_>, plotters::coord::Shift>,
    title: &str,
    x_label: &str,
    y_label: &str,
    series: &[Series<'_>],
) -> Result<()> {
    let all = series
        .iter()
        .flat_map(|s| s.2.iter())
        .flat_map(|p| [p.0, p.1]);
    let (lo, hi) = super::drive::svg::span(all);
    let mut chart = ChartBuilder::on(area)
        .caption(title, ("sans-serif", 22))
        .margin(16)
        .x_label_area_size(44)
        .y_label_area_size(64)
        .build_cartesian_2d(lo..hi, lo..hi)
        .map_err(|e| anyhow!("{e}"))?;
    chart
        .configure_mesh()
        .x_desc(x_label)
        .y_desc(y_label)
        .label_style(("sans-serif", 15))
        .draw()
        .map_err(|e| anyhow!("{e}"))?;
    chart
        .draw_series(LineSeries::new([(lo, lo), (hi, hi)], BLACK.mix(0.4)))
        .map_err(|e| anyhow!("{e}"))?
        .label("measured = fitted")
        .legend(|(x, y)| PathElement::new([(x, y), (x + 18, y)], BLACK.mix(0.4)));
    for (name, color, pts) in series {
        let c = *color;
        chart
            .draw_series(pts.iter().map(|&p| Circle::new(p, 4, c.filled())))
            .map_err(|e| anyhow!("{e}"))?
            .label(*name)
            .legend(move |(x, y)| Circle::new((x + 9, y), 4, c.filled()));
    }
    chart
        .configure_series_labels()
        .position(SeriesLabelPosition::UpperLeft)
        .background_style(WHITE.mix(0.85))
        .border_style(BLACK.mix(0.3))
        .label_font(("sans-serif", 15))
        .draw()
        .map_err(|e| anyhow!("{e}"))?;
    Ok(())
}

/// Two panels: distance measured vs `k / d`, bearing measured vs `atan(dx / fx)` and the
/// table's leave-one-out prediction.
pub fn thesis(fit: &ThesisFit, path: &Path) -> Result<()> {
    draw(path, |root| {
        let (left, right) = root.split_horizontally(W / 2);
        let dist: Vec<(f64, f64)> = fit
            .residuals
            .iter()
            .map(|r| (r.distance_m, r.fitted_distance_m))
            .collect();
        panel(
            &left,
            &format!("Distance D = k / d (k = {:.3} px m)", fit.model.k_px_m),
            "measured distance (m)",
            "fitted distance (m)",
            &[("k / d", BLUE, dist)],
        )?;
        let atan: Vec<(f64, f64)> = fit
            .residuals
            .iter()
            .map(|r| (r.bearing_deg, r.atan_bearing_deg))
            .collect();
        let table: Vec<(f64, f64)> = fit
            .residuals
            .iter()
            .filter_map(|r| r.table_bearing_deg.map(|t| (r.bearing_deg, t)))
            .collect();
        panel(
            &right,
            &format!("Bearing (fx = {:.1} px)", fit.fx_px),
            "measured bearing (deg)",
            "fitted bearing (deg)",
            &[
                ("atan(dx / fx)", BLUE, atan),
                ("table, leave-one-out", RED, table),
            ],
        )
    })
}

/// Two panels: each view's RMS reprojection error (bars), and every centre's residual
/// vector (detected minus predicted, pixels).
pub fn intrinsics(fit: &IntrinsicsFit, path: &Path) -> Result<()> {
    draw(path, |root| {
        let (left, right) = root.split_horizontally(W / 2);
        let n = fit.views.len();
        let ymax = fit.views.iter().map(|v| v.rms_px).fold(1e-3, f64::max) * 1.15;
        let mut chart = ChartBuilder::on(&left)
            .caption(
                format!("Reprojection error per view (RMS {:.3} px)", fit.rms_px),
                ("sans-serif", 22),
            )
            .margin(16)
            .x_label_area_size(44)
            .y_label_area_size(64)
            .build_cartesian_2d(-0.5..(n as f64 - 0.5), 0.0..ymax)
            .map_err(|e| anyhow!("{e}"))?;
        chart
            .configure_mesh()
            .x_desc("view (input order)")
            .y_desc("RMS centre error (px)")
            .x_labels(n.min(20))
            .x_label_formatter(&|x| format!("{}", x.round()))
            .label_style(("sans-serif", 15))
            .draw()
            .map_err(|e| anyhow!("{e}"))?;
        chart
            .draw_series(fit.views.iter().enumerate().map(|(i, v)| {
                let x = i as f64;
                Rectangle::new(
                    [(x - 0.35, 0.0), (x + 0.35, v.rms_px)],
                    BLUE.mix(0.7).filled(),
                )
            }))
            .map_err(|e| anyhow!("{e}"))?;
        let pts: Vec<(f64, f64)> = fit
            .views
            .iter()
            .flat_map(|v| v.residuals_px.iter().map(|e| (e[0], e[1])))
            .collect();
        let m = pts
            .iter()
            .map(|p| p.0.abs().max(p.1.abs()))
            .fold(1e-3, f64::max)
            * 1.15;
        let k = fit.camera.intrinsics;
        let mut chart = ChartBuilder::on(&right)
            .caption(
                format!(
                    "Centre residuals (fx {:.1}, fy {:.1}, k1 {:.3})",
                    k.fx, k.fy, fit.camera.k1
                ),
                ("sans-serif", 22),
            )
            .margin(16)
            .x_label_area_size(44)
            .y_label_area_size(64)
            .build_cartesian_2d(-m..m, -m..m)
            .map_err(|e| anyhow!("{e}"))?;
        chart
            .configure_mesh()
            .x_desc("x error, detected - fitted (px)")
            .y_desc("y error (px)")
            .label_style(("sans-serif", 15))
            .draw()
            .map_err(|e| anyhow!("{e}"))?;
        chart
            .draw_series(pts.iter().map(|&p| Circle::new(p, 3, RED.filled())))
            .map_err(|e| anyhow!("{e}"))?;
        Ok(())
    })
}
