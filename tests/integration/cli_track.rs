//! `follower detect --track`: the daemon's tracker over a rendered sequence. A frame where the
//! marker is hidden is reported from the prediction, close to where the marker really was;
//! once the marker has left the image nothing is reported.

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
