//! `follower marker`: a print-accurate SVG of the four-circle marker.
//!
//! Sizes are in millimetres: the document's `width`/`height` carry `mm` and the `viewBox` is
//! in millimetres, so a viewer or printer at 100% scale reproduces the marker exactly. The
//! white square (`id="square"`) is `size_mm` on a side; the circles (`id="TL"` ...) follow
//! the marker's geometry (`follower_core::marker`, docs/marker.md) with unit = size / 8. A thin grey cut line runs [`CUT_GAP_MM`] outside
//! the square, so that cutting along it leaves a white border; crop marks beyond the cut line
//! extend the square's edges (white on white shows no edge), and below them a scale bar as
//! long as the square's side and a note say what the print must measure.

use std::fmt::Write as _;
use std::path::PathBuf;

use anyhow::Context;
use follower_detector::marker::{CIRCLES, MARKER_SIDE_UNITS};

use crate::cli::MarkerArgs;
use crate::error::CliError;

/// Gap between the white square and the cut line, millimetres.
pub const CUT_GAP_MM: f64 = 4.0;
/// Page margin around the cut line, millimetres (room for the crop marks).
pub const MARGIN_MM: f64 = 6.0;
/// Length of a crop mark, millimetres (it starts 1 mm beyond the cut line).
pub const CROP_MARK_MM: f64 = 3.0;
/// Font size of the notes, millimetres.
pub const FONT_MM: f64 = 2.8;

/// Formats a length in millimetres: at most 4 decimals, trailing zeros dropped.
pub fn mm(x: f64) -> String {
    let s = format!("{x:.4}");
    let s = s.trim_end_matches('0').trim_end_matches('.');
    if s == "-0" {
        "0".to_string()
    } else {
        s.to_string()
    }
}

/// Checks a marker side in millimetres.
pub fn validate_size(size_mm: f64) -> Result<(), String> {
    if size_mm.is_finite() && size_mm > 0.0 {
        Ok(())
    } else {
        Err(format!(
            "--size-mm: must be a positive, finite number of millimetres, got {size_mm}"
        ))
    }
}

/// The SVG document of a marker whose white square is `size_mm` on a side.
pub fn marker_svg(size_mm: f64) -> Result<String, String> {
    validate_size(size_mm)?;
    let s = size_mm;
    let unit = s / MARKER_SIDE_UNITS;
    let size = mm(s);
    let note1 = format!("follower marker {size} mm \u{2014} print at 100% (no fit-to-page)");
    let note2 = format!("check this side measures {size} mm; keep the white border; do not mirror");
    // Rough width of a line of sans-serif text: 0.55 em per character.
    let text_w = note1.chars().count().max(note2.chars().count()) as f64 * 0.55 * FONT_MM;
    let cut = s + 2.0 * CUT_GAP_MM;
    let width = (cut + 2.0 * MARGIN_MM).max(text_w + 2.0 * MARGIN_MM);
    let x0 = (width - s) / 2.0;
    let y0 = MARGIN_MM + CUT_GAP_MM;
    let bar_y = y0 + s + CUT_GAP_MM + 1.0 + CROP_MARK_MM + 2.5;
    let height = bar_y + 2.0 + 3.0 * FONT_MM * 1.3 + MARGIN_MM;

    let mut svg = String::with_capacity(2048);
    let w = &mut svg;
    // Writing into a String cannot fail.
    let _ = writeln!(w, r#"<?xml version="1.0" encoding="UTF-8"?>"#);
    let _ = writeln!(
        w,
        r#"<svg xmlns="http://www.w3.org/2000/svg" version="1.1" width="{}mm" height="{}mm" viewBox="0 0 {} {}">"#,
        mm(width),
        mm(height),
        mm(width),
        mm(height)
    );
    let _ = writeln!(
        w,
        "  <title>follower marker, {size} mm square, unit {} mm</title>",
        mm(unit)
    );
    let _ = writeln!(
        w,
        r##"  <rect id="page" x="0" y="0" width="{}" height="{}" fill="#ffffff"/>"##,
        mm(width),
        mm(height)
    );
    let _ = writeln!(
        w,
        r##"  <rect id="cut-line" x="{}" y="{}" width="{}" height="{}" fill="none" stroke="#999999" stroke-width="0.2" stroke-dasharray="2 1"/>"##,
        mm(x0 - CUT_GAP_MM),
        mm(y0 - CUT_GAP_MM),
        mm(cut),
        mm(cut)
    );
    let _ = writeln!(
        w,
        r##"  <rect id="square" x="{}" y="{}" width="{size}" height="{size}" fill="#ffffff"/>"##,
        mm(x0),
        mm(y0)
    );
    for c in CIRCLES {
        let _ = writeln!(
            w,
            r##"  <circle id="{}" cx="{}" cy="{}" r="{}" fill="#000000"/>"##,
            c.role.name(),
            mm(x0 + c.center[0] * unit),
            mm(y0 + c.center[1] * unit),
            mm(c.diameter * unit / 2.0)
        );
    }
    // Crop marks: the square's edges extended beyond the cut line, so that the side can be
    // measured on the print (white on white shows no edge) and nothing dark touches the marker.
    let _ = writeln!(
        w,
        r##"  <g id="crop-marks" stroke="#666666" stroke-width="0.2" fill="none">"##
    );
    let (near, far) = (CUT_GAP_MM + 1.0, CUT_GAP_MM + 1.0 + CROP_MARK_MM);
    for (cx, sx) in [(x0, -1.0), (x0 + s, 1.0)] {
        for (cy, sy) in [(y0, -1.0), (y0 + s, 1.0)] {
            let _ = writeln!(
                w,
                r#"    <line x1="{}" y1="{}" x2="{}" y2="{}"/>"#,
                mm(cx + sx * near),
                mm(cy),
                mm(cx + sx * far),
                mm(cy)
            );
            let _ = writeln!(
                w,
                r#"    <line x1="{}" y1="{}" x2="{}" y2="{}"/>"#,
                mm(cx),
                mm(cy + sy * near),
                mm(cx),
                mm(cy + sy * far)
            );
        }
    }
    let _ = writeln!(w, "  </g>");
    // Scale bar: exactly the square's side, with end ticks.
    let _ = writeln!(
        w,
        r##"  <g id="scale-bar" stroke="#000000" stroke-width="0.2" fill="none">"##
    );
    let _ = writeln!(
        w,
        r#"    <line x1="{}" y1="{}" x2="{}" y2="{}"/>"#,
        mm(x0),
        mm(bar_y),
        mm(x0 + s),
        mm(bar_y)
    );
    for x in [x0, x0 + s] {
        let _ = writeln!(
            w,
            r#"    <line x1="{}" y1="{}" x2="{}" y2="{}"/>"#,
            mm(x),
            mm(bar_y - 1.5),
            mm(x),
            mm(bar_y + 1.5)
        );
    }
    let _ = writeln!(w, "  </g>");
    let text = |w: &mut String, y: f64, body: &str| {
        let _ = writeln!(
            w,
            r##"  <text x="{}" y="{}" font-family="sans-serif" font-size="{}" text-anchor="middle" fill="#444444">{body}</text>"##,
            mm(width / 2.0),
            mm(y),
            mm(FONT_MM)
        );
    };
    text(w, bar_y + 1.0 + FONT_MM, &format!("{size} mm"));
    text(w, bar_y + 1.0 + FONT_MM * 2.3, &note1);
    text(w, bar_y + 1.0 + FONT_MM * 3.6, &note2);
    let _ = writeln!(w, "</svg>");
    Ok(svg)
}

/// Runs `follower marker`.
pub fn run(args: &MarkerArgs) -> Result<(), CliError> {
    let svg = marker_svg(args.size_mm).map_err(CliError::usage)?;
    match &args.out {
        Some(path) => write_file(path, &svg),
        None => {
            use std::io::Write;
            let mut out = std::io::stdout().lock();
            out.write_all(svg.as_bytes())
                .and_then(|()| out.flush())
                .map_err(crate::output::io_error)
        }
    }
}

fn write_file(path: &PathBuf, svg: &str) -> Result<(), CliError> {
    std::fs::write(path, svg)
        .with_context(|| format!("cannot write {}", path.display()))
        .map_err(CliError::Runtime)?;
    eprintln!("wrote {}", path.display());
    Ok(())
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn lengths_are_formatted_compactly() {
        assert_eq!(mm(96.0), "96");
        assert_eq!(mm(23.4375), "23.4375");
        assert_eq!(mm(0.2), "0.2");
        assert_eq!(mm(-0.00001), "0");
    }

    #[test]
    fn rejects_bad_sizes() {
        for bad in [0.0, -5.0, f64::NAN, f64::INFINITY] {
            assert!(marker_svg(bad).is_err());
        }
    }

    #[test]
    fn circles_follow_the_design_geometry() {
        let svg = marker_svg(96.0).unwrap();
        assert!(svg.contains(r#"<circle id="TL""#));
        assert!(svg.contains(r#"r="18""#)); // TL: 3 units of 12 mm, radius 18 mm
        assert!(svg.contains(r#"r="15""#)); // TR: 2.5 units
        assert!(svg.contains(r#"r="9""#)); // BR: 1.5 units
        assert!(svg.contains(r#"r="12""#)); // BL: 2 units
        assert!(svg.contains(r#"width="96" height="96""#));
    }
}
