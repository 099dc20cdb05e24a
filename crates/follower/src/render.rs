//! `follower render`: a short synthetic sequence from the scene renderer (`follower-scene`):
//! the marker moving in a static cluttered room, PNG frames plus a `truth.jsonl` with the
//! exact ground truth of each frame (one [`TruthLine`] per frame: the evaluation set's field
//! names; an absent marker has `"center_px": null`) and an `index.jsonl` of timestamps (the
//! format `follower record` writes, so `follower run --dry-run` replays it at its pace).
//!
//! Two paths. `--path walk` (default) is described next. `--path follow` is the dry-run
//! sample (`samples/follow`, 10 frames per second, 7 s): the marker ahead at 1.6 m comes to
//! 1.2 m, moves to the right, is hidden for 0.3 s, comes back nearer, then leaves the view to
//! the left and stays away for the last second.
//!
//! The path, at 15 frames per second: the marker (0.096 m) crosses the view from left to
//! right (and back, for long sequences) while it approaches and recedes (0.6 to 1.5 m),
//! turns about its vertical axis (yaw up to 35 degrees), pitches and rolls a little; it moves
//! during each 1/60 s exposure, so it shows a few pixels of motion blur. No sensor noise (it
//! would make the PNG files several times larger), mild vignetting. Deterministic from
//! `--seed`.

use std::fs;
use std::path::Path;

use anyhow::Context;
use follower_scene::truth_line::TruthLine;
use follower_scene::{Background, Camera, Effects, MarkerPose, PlacedTarget, Rendered, Scene};
use image::codecs::png::{CompressionType, FilterType, PngEncoder};
use image::ImageEncoder;

use crate::cli::{RenderArgs, RenderPath};
use crate::error::CliError;

/// Side of the rendered marker, metres.
pub const MARKER_SIZE_M: f64 = 0.096;
/// Frames per second of the sequence (exposure blur is one third of a frame interval).
pub const FPS: f64 = 15.0;

/// Period of the walk, seconds: in half a period the marker crosses from one side of the view
/// to the other (the default 40 frames at 15 fps are about half a period).
pub const PERIOD_S: f64 = 5.4;
/// Exposure time, seconds: the marker moves during it (motion blur of a few pixels).
pub const EXPOSURE_S: f64 = 1.0 / 60.0;

/// The marker's pose at time `t_s` of the walk.
pub fn walk_pose(t_s: f64) -> MarkerPose {
    let phase = std::f64::consts::TAU * t_s / PERIOD_S;
    // Crosses from the left (phase 0) to the right (half a period) and back, approaching and
    // receding twice per period between 0.6 and 1.5 m.
    let bearing = -22.0 * phase.cos();
    let distance = 1.05 - 0.45 * (2.0 * phase).cos();
    MarkerPose::at(distance, bearing, 3.0 * (2.0 * phase).sin())
        .yaw(35.0 * phase.sin())
        .pitch(10.0 * (2.0 * phase).sin())
        .roll(12.0 * phase.sin())
}

/// Frames per second of the `follow` path.
pub const FOLLOW_FPS: f64 = 10.0;
/// Length of the `follow` path, seconds.
pub const FOLLOW_S: f64 = 7.0;
/// When the marker is hidden on the `follow` path, seconds.
pub const FOLLOW_HIDDEN_S: (f64, f64) = (3.5, 3.8);
/// From when the marker is out of view on the `follow` path, seconds.
pub const FOLLOW_GONE_S: f64 = 6.3;

/// The marker's pose at time `t_s` of the `follow` path (see the module docs), or `None`
/// while it is hidden.
pub fn follow_pose(t_s: f64) -> Option<MarkerPose> {
    if (FOLLOW_HIDDEN_S.0..FOLLOW_HIDDEN_S.1).contains(&t_s) {
        return None;
    }
    let lerp = |a: f64, b: f64, t0: f64, t1: f64| {
        let u = ((t_s - t0) / (t1 - t0)).clamp(0.0, 1.0);
        a + (b - a) * (0.5 - 0.5 * (std::f64::consts::PI * u).cos())
    };
    let (distance, bearing) = if t_s < 2.0 {
        (lerp(1.6, 1.2, 0.0, 2.0), 0.0)
    } else if t_s < 4.2 {
        (1.2, lerp(0.0, 18.0, 2.0, 3.5))
    } else if t_s < 5.5 {
        (lerp(1.2, 0.95, 4.2, 5.5), lerp(18.0, 5.0, 4.2, 5.5))
    } else {
        (0.95, lerp(5.0, -45.0, 5.5, FOLLOW_GONE_S))
    };
    Some(
        MarkerPose::at(distance, bearing, 2.0)
            .yaw(-0.6 * bearing)
            .roll(4.0 * (t_s * 1.3).sin()),
    )
}

impl RenderPath {
    /// Frames per second.
    pub fn fps(self) -> f64 {
        match self {
            RenderPath::Walk => FPS,
            RenderPath::Follow => FOLLOW_FPS,
        }
    }
}

/// The scene of frame `i` of `path`: the marker (if in view) over `background`, moving
/// during the exposure.
pub fn path_scene(path: RenderPath, background: &Background, i: usize, seed: u64) -> Scene {
    let t = i as f64 / path.fps();
    let marker = match path {
        RenderPath::Walk => Some(
            PlacedTarget::marker(walk_pose(t), MARKER_SIZE_M).moving_to(walk_pose(t + EXPOSURE_S)),
        ),
        RenderPath::Follow => follow_pose(t).map(|p| {
            let end = follow_pose(t + EXPOSURE_S).unwrap_or(p);
            PlacedTarget::marker(p, MARKER_SIZE_M).moving_to(end)
        }),
    };
    let mut scene = Scene::new(Camera::default())
        .with_background(background.clone())
        .with_effects(Effects::none().vignetting(0.2))
        .with_seed(seed.wrapping_add(i as u64 + 1));
    if let Some(m) = marker {
        scene = scene.with_target(m);
    }
    scene
}

fn truth_line(name: String, t: f64, frame: &Rendered) -> TruthLine {
    match frame.marker() {
        Some(m) => TruthLine::of_marker(name, Some(t), m),
        None => TruthLine::absent(name, Some(t), MARKER_SIZE_M),
    }
}

fn save_png(path: &Path, img: &follower_scene::GrayImage) -> anyhow::Result<()> {
    let (w, h) = (u32::try_from(img.width)?, u32::try_from(img.height)?);
    let buf = image::GrayImage::from_raw(w, h, img.data.clone())
        .context("rendered image has an inconsistent size")?;
    let file =
        fs::File::create(path).with_context(|| format!("cannot create {}", path.display()))?;
    // Best compression: the bundled samples should stay small.
    let encoder = PngEncoder::new_with_quality(
        std::io::BufWriter::new(file),
        CompressionType::Best,
        FilterType::Adaptive,
    );
    encoder
        .write_image(&buf, w, h, image::ExtendedColorType::L8)
        .with_context(|| format!("cannot write {}", path.display()))
}

/// Runs `follower render`.
pub fn run(args: &RenderArgs) -> Result<(), CliError> {
    let out = &args.out;
    fs::create_dir_all(out)
        .with_context(|| format!("cannot create {}", out.display()))
        .map_err(CliError::Runtime)?;
    // One static room for the whole sequence: render the clutter once, then use it as a
    // photograph behind the marker (the per-frame seed then only varies the noise).
    let room = Scene::new(Camera::default())
        .with_background(Background::Clutter { density: 1.0 })
        .with_seed(args.seed)
        .render()
        .image;
    let background = Background::Image(room);
    let path = args.path;
    let count = match (path, args.count) {
        (RenderPath::Follow, None) => (FOLLOW_S * FOLLOW_FPS).round() as usize,
        (_, Some(n)) => n as usize,
        (RenderPath::Walk, None) => 40,
    };
    let truth_path = out.join("truth.jsonl");
    let index_path = out.join(follower_capture::files::INDEX_FILE);
    let mut truth = Vec::new();
    let mut index = Vec::new();
    for i in 0..count {
        let t = i as f64 / path.fps();
        let frame = path_scene(path, &background, i, args.seed).render();
        let name = format!("{i:04}.png");
        save_png(&out.join(&name), &frame.image).map_err(CliError::Runtime)?;
        let line = serde_json::to_string(&truth_line(name.clone(), t, &frame))
            .context("serialising truth")
            .map_err(CliError::Runtime)?;
        truth.extend_from_slice(line.as_bytes());
        truth.push(b'\n');
        let entry = follower_capture::files::IndexEntry {
            seq: i as u64,
            t_us: (t * 1e6).round() as u64,
            file: name,
        };
        let line = serde_json::to_string(&entry)
            .context("serialising the index")
            .map_err(CliError::Runtime)?;
        index.extend_from_slice(line.as_bytes());
        index.push(b'\n');
    }
    for (p, bytes) in [(&truth_path, truth), (&index_path, index)] {
        fs::write(p, bytes)
            .with_context(|| format!("cannot write {}", p.display()))
            .map_err(CliError::Runtime)?;
    }
    eprintln!(
        "render: wrote {count} frames and truth.jsonl to {}",
        out.display()
    );
    Ok(())
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn the_walk_stays_in_front_of_the_camera() {
        for i in 0..200 {
            let p = walk_pose(i as f64 / 20.0);
            assert!((0.6 - 1e-9..=1.5 + 1e-9).contains(&p.distance_m));
            assert!(p.bearing_deg.abs() <= 22.0 + 1e-9);
            assert!(p.validate().is_ok());
        }
    }

    #[test]
    fn frames_are_deterministic_and_hold_the_marker() {
        let bg = Background::Clutter { density: 1.0 };
        let a = path_scene(RenderPath::Walk, &bg, 3, 9).render();
        let b = path_scene(RenderPath::Walk, &bg, 3, 9).render();
        assert_eq!(a, b);
        let truth = truth_line("x.png".into(), 0.2, &a);
        assert!(truth.present);
        assert_eq!(truth.circles.len(), 4);
    }
}
