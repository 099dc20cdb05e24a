//! `follower check-config FILE`: exit 0 for a valid file; otherwise one
//! `error: <key>: <problem>` line per problem (all of them) and exit 2.

use follower_pose::PoseModel;

use crate::cli::CheckConfigArgs;
use crate::error::CliError;
use follower_runtime::config::Config;

/// Runs `follower check-config`.
pub fn run(args: &CheckConfigArgs) -> Result<(), CliError> {
    let config = Config::load(&args.file)
        .map_err(|issues| CliError::Usage(issues.iter().map(ToString::to_string).collect()))?;
    let camera = match config.camera {
        Some(c) => format!(
            "camera {}x{} fx {} fy {} cx {} cy {} k1 {} k2 {}",
            c.width,
            c.height,
            c.intrinsics.fx,
            c.intrinsics.fy,
            c.intrinsics.cx,
            c.intrinsics.cy,
            c.distortion[0],
            c.distortion[1]
        ),
        None => "camera from flags or per-frame defaults".to_string(),
    };
    let (threshold, shape) = (config.detector.threshold, config.detector.shape);
    let pose = match &config.pose {
        PoseModel::Geometric => "pose geometric".to_string(),
        PoseModel::Thesis(t) => format!(
            "pose thesis with k {} px m and {}",
            t.k_px_m,
            match &t.bearing_table {
                Some(table) => format!("a {}-point bearing table", table.points().len()),
                None => "bearing atan(dx / fx)".to_string(),
            }
        ),
    };
    let motors = format!("{:?}", config.motors.driver).to_lowercase();
    crate::output::print_line(&format!(
        "{}: ok (detector preset {} with threshold {threshold}, shape {shape}; marker {} m; {camera}; {pose}; follow {} m, stop under {} m, lost after {} s; motors {motors})",
        args.file.display(),
        config.preset.name(),
        config.marker_size_m,
        config.control.follow_distance_m,
        config.control.min_distance_m,
        config.tracking.lost_timeout_s,
    ))?;
    Ok(())
}
