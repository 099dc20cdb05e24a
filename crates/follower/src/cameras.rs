//! `follower cameras [--json] [--dir DIR]`: the V4L2 video nodes (`/dev/video*`), each with
//! its driver and card, whether it is a capture node, and its formats and frame sizes (with
//! the frame rates of each discrete size). Formats follower reads are marked. With no devices
//! it says so and exits 0. The Pi camera on current Raspberry Pi OS has no capture node of its
//! own (its nodes are the ISP's, not capture devices): use `--source picam`.

use std::fmt::Write as _;
use std::path::Path;

use anyhow::Context;
use follower_capture::v4l2::{list_devices_in, DeviceInfo, FrameSizeInfo};
use serde_json::{json, Value};

use crate::cli::CamerasArgs;
use crate::error::CliError;

/// Runs `follower cameras`.
pub fn run(args: &CamerasArgs) -> Result<(), CliError> {
    let dir = args.dir.as_deref().unwrap_or(Path::new("/dev"));
    let devices = list_devices_in(dir).map_err(CliError::usage)?;
    let text = if args.json {
        let list: Vec<Value> = devices.iter().map(device_json).collect();
        serde_json::to_string_pretty(&list).context("serialising the device list")? + "\n"
    } else {
        human(&devices, dir)
    };
    crate::output::print_line(text.trim_end_matches('\n'))
}

fn size_text(s: &FrameSizeInfo) -> String {
    match s {
        FrameSizeInfo::Discrete { width, height, fps } => {
            let rates: Vec<String> = fps.iter().map(|f| format!("{}", (f * 100.0).round() / 100.0)).collect();
            if rates.is_empty() {
                format!("{width}x{height}")
            } else {
                format!("{width}x{height} @ {} fps", rates.join("/"))
            }
        }
        FrameSizeInfo::Range {
            min_width,
            max_width,
            step_width,
            min_height,
            max_height,
            step_height,
        } => format!(
            "{min_width}..{max_width} (step {step_width}) x {min_height}..{max_height} (step {step_height})"
        ),
    }
}

fn human(devices: &[DeviceInfo], dir: &Path) -> String {
    if devices.is_empty() {
        return format!(
            "no V4L2 video devices in {} (for the Pi camera on current Raspberry Pi OS use --source picam)\n",
            dir.display()
        );
    }
    let mut out = String::new();
    for d in devices {
        let _ = write!(out, "{}", d.path.display());
        if let (Some(driver), Some(card)) = (&d.driver, &d.card) {
            let _ = write!(out, ": {card} (driver {driver}");
            if let Some(bus) = &d.bus {
                let _ = write!(out, ", {bus}");
            }
            out.push(')');
        }
        if let Some(e) = &d.error {
            let _ = write!(out, " [error: {e}]");
        } else if !d.capture {
            out.push_str(" [not a capture node]");
        }
        out.push('\n');
        for f in &d.formats {
            let mark = if f.usable {
                ""
            } else {
                " (not read by follower)"
            };
            let _ = writeln!(out, "  {} {}{mark}", f.fourcc, f.description);
            for s in &f.sizes {
                let _ = writeln!(out, "    {}", size_text(s));
            }
        }
    }
    out
}

fn device_json(d: &DeviceInfo) -> Value {
    let formats: Vec<Value> = d
        .formats
        .iter()
        .map(|f| {
            let sizes: Vec<Value> = f
                .sizes
                .iter()
                .map(|s| match s {
                    FrameSizeInfo::Discrete { width, height, fps } => {
                        json!({"width": width, "height": height, "fps": fps})
                    }
                    FrameSizeInfo::Range {
                        min_width,
                        max_width,
                        step_width,
                        min_height,
                        max_height,
                        step_height,
                    } => json!({
                        "min_width": min_width, "max_width": max_width, "step_width": step_width,
                        "min_height": min_height, "max_height": max_height, "step_height": step_height,
                    }),
                })
                .collect();
            json!({"fourcc": f.fourcc, "description": f.description, "usable": f.usable, "sizes": sizes})
        })
        .collect();
    json!({
        "path": d.path.display().to_string(),
        "driver": d.driver,
        "card": d.card,
        "bus": d.bus,
        "capture": d.capture,
        "formats": formats,
        "error": d.error,
    })
}
