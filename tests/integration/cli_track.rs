//! `follower detect --track`: the daemon's tracker over a rendered sequence. A frame where the
//! marker is hidden is reported from the prediction, close to where the marker really was;
//! once the marker has left the image nothing is reported. A detection the tracker does not
//! act on (tentative, or a phantom away from the track) is not reported as found.

use follower_scene::{Background, Effects, MarkerPose, Scene};

use crate::scenes::{pose_at_pixel, Case};
use crate::{json_lines, run, stderr};

fn save(img: &follower_scene::GrayImage, path: &std::path::Path) {
    image::GrayImage::from_raw(img.width as u32, img.height as u32, img.data.clone())
        .expect("a full buffer")
        .save(path)
        .expect("write a png");
}

#[test]
fn track_predicts_through_a_hidden_frame_and_lets_go_off_the_edge() {
    let dir = tempfile::tempdir().unwrap();
    // The marker at 1 m crosses to the right at 20 px per frame (30 fps) and leaves the image.
    let hidden = 6;
    let mut truth = Vec::new();
    for i in 0..28usize {
        let u = 300.0 + 20.0 * i as f64;
        let pose: MarkerPose = pose_at_pixel(1.0, u, 240.0).yaw(10.0);
        let case = Case::marker(pose)
            .effects(Effects::typical())
            .seed(40 + i as u64);
        let frame = if i == hidden {
            // The same room without the marker (the marker hidden for one frame).
            Scene::default()
                .with_background(Background::Clutter { density: 1.0 })
                .with_effects(Effects::typical())
                .with_seed(40 + i as u64)
                .render()
        } else {
            case.scene().render()
        };
        // The truth without rendering the frame again.
        let t = case.scene().truth().into_iter().find(|t| t.genuine);
        truth.push(t.expect("the marker's truth").center_px);
        save(&frame.image, &dir.path().join(format!("{i:03}.png")));
    }
    let o = run([
        "detect".as_ref(),
        "--track".as_ref(),
        dir.path().as_os_str(),
    ]);
    assert!(o.status.success(), "{}", stderr(&o));
    let lines = json_lines(&o);
    assert_eq!(lines.len(), 28);
    let line = &lines[hidden];
    assert_eq!(line["found"], true, "{line}");
    assert_eq!(line["tracked"], "predicted", "{line}");
    assert_eq!(line["circles"], serde_json::json!([]));
    let c = &line["center_px"];
    let err = (c[0].as_f64().unwrap() - truth[hidden][0])
        .hypot(c[1].as_f64().unwrap() - truth[hidden][1]);
    assert!(err < 3.0, "prediction {err:.2} px off: {line}");
    for (i, (line, t)) in lines.iter().zip(&truth).enumerate() {
        // The square is about 58 px wide at 1 m: past u = 640 + 29 all of it is out.
        if t[0] > 670.0 {
            // Gone: neither detected nor predicted.
            assert_eq!(line["found"], false, "frame {i}: {line}");
        } else if t[0] < 560.0 && i != hidden {
            // Whole marker in view: detected.
            assert_eq!(line["tracked"], "detected", "frame {i}: {line}");
        }
    }
    assert!(
        lines.iter().any(|l| l["tracked"] == "lost"),
        "the track is lost at the end"
    );
}

/// The frames of [`phantom_and_marker`]: what is in each.
#[derive(Clone, Copy, Debug, PartialEq)]
enum Shot {
    /// The phantom alone: the marker far to the left at 2.9 m (a false detection, as the
    /// tracker sees one: elsewhere, at another range).
    Phantom,
    /// Nothing.
    Empty,
    /// The marker walking right at 1 m, at `u` px.
    Marker(f64),
}

#[test]
fn track_reports_tentative_detections_unfound_and_a_phantom_among_the_markers_as_predicted() {
    let dir = tempfile::tempdir().unwrap();
    let frames = dir.path().join("frames");
    std::fs::create_dir(&frames).unwrap();
    use Shot::*;
    let shots: Vec<Shot> = [Phantom, Empty, Empty]
        .into_iter()
        .chain((0..7).map(|i| Marker(300.0 + 8.0 * f64::from(i))))
        .chain([Phantom])
        .chain((8..11).map(|i| Marker(300.0 + 8.0 * f64::from(i))))
        .chain([Empty])
        .collect();
    for (i, shot) in shots.iter().enumerate() {
        let scene = match shot {
            Phantom => Case::marker(pose_at_pixel(2.9, 80.0, 200.0)).scene(),
            Empty => Scene::default().with_background(Background::Clutter { density: 1.0 }),
            Marker(u) => Case::marker(pose_at_pixel(1.0, *u, 240.0)).scene(),
        };
        save(
            &scene.with_seed(60 + i as u64).render().image,
            &frames.join(format!("{i:03}.png")),
        );
    }
    // Every detection weak: a track needs two consistent detections within three frames.
    let plain = json_lines(&run(["detect".as_ref(), frames.as_os_str()]));
    for (line, shot) in plain.iter().zip(&shots) {
        assert_eq!(line["found"], *shot != Empty, "{line}");
        if *shot != Empty {
            let c = line["confidence"].as_f64().unwrap();
            assert!(c < 1.0, "a confidence below 1 to be above: {line}");
        }
    }
    let config = dir.path().join("weak.toml");
    std::fs::write(&config, "[tracking]\nstart_confidence = 1.0\n").unwrap();
    let o = run([
        "detect".as_ref(),
        "--track".as_ref(),
        "--config".as_ref(),
        config.as_os_str(),
        frames.as_os_str(),
    ]);
    assert!(o.status.success(), "{}", stderr(&o));
    let lines = json_lines(&o);
    assert_eq!(lines.len(), shots.len());
    let tracked: Vec<&str> = lines
        .iter()
        .map(|l| l["tracked"].as_str().unwrap())
        .collect();
    let mut expected = vec!["tentative", "lost", "lost", "tentative"];
    expected.extend(["detected"; 6]);
    expected.push("predicted");
    expected.extend(["detected"; 3]);
    expected.push("predicted");
    assert_eq!(tracked, expected);
    for (i, line) in lines.iter().enumerate() {
        // found exactly for the frames the tracker acts on.
        let acted = matches!(tracked[i], "detected" | "predicted");
        assert_eq!(line["found"], acted, "frame {i}: {line}");
        // A detection the tracker did not act on is flagged; nothing else is.
        let ignored = matches!(i, 0 | 3 | 10);
        assert_eq!(line.get("ignored").is_some(), ignored, "frame {i}: {line}");
    }
    // The phantom frame among the marker's is the marker's prediction, not the phantom.
    let c = &lines[10]["center_px"];
    assert!(
        (c[0].as_f64().unwrap() - (300.0 + 8.0 * 7.0)).abs() < 3.0,
        "{}",
        lines[10]
    );
    assert_eq!(lines[0]["center_px"], serde_json::Value::Null);
}
