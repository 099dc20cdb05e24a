//! Writes the fuzz targets' seed corpora into `fuzz/seeds/<target>/` (docs/testing.md):
//! small frames rendered by `follower-scene` and frames of `samples/walk` shrunk to 48 x 36,
//! laid out as each target reads its input, the sections of `config/follower.toml`, a raw
//! and an image-directory recording, and a cut-down copy of the built-in classifier model.
//! Every seed stays a few KB. Deterministic: running it again rewrites the same bytes.
//!
//! ```text
//! cargo run --release --manifest-path fuzz/Cargo.toml --example seeds
//! ```

use std::fs;
use std::path::{Path, PathBuf};
use std::time::Duration;

use anyhow_free::Result;
use follower_capture::files::load_gray;
use follower_capture::rawfile::RawWriter;
use follower_capture::Frame;
use follower_detector::classifier::model::Model;
use follower_detector::{Detector, DetectorConfig, GrayView};
use follower_fuzz::{render, rendered_frames, RenderedFrame};
use follower_runtime::settings::BUILTIN_MODEL;

/// Errors of the generator: any, as text.
mod anyhow_free {
    /// The generator's result.
    pub type Result<T> = std::result::Result<T, Box<dyn std::error::Error>>;
}

/// A small rendered frame of the marker (`size`, scene `i`), filling about half of the
/// frame.
fn small(size: (usize, usize), i: u64) -> RenderedFrame {
    let poses = [
        [0.2, 0.0, 0.0, 0.0, 0.0],
        [0.26, 8.0, -4.0, 35.0, 30.0],
        [0.22, -5.0, 3.0, -20.0, 200.0],
    ];
    render(size, i, poses[i as usize % poses.len()], (i % 3) as u8)
}

/// `samples/walk/NNNN.png` shrunk to 48 x 36.
fn sample(root: &Path, name: &str) -> Result<RenderedFrame> {
    let f = load_gray(root.join("samples/walk").join(name))?;
    let img =
        image::GrayImage::from_raw(f.width as u32, f.height as u32, f.data).ok_or("sample size")?;
    let small = image::imageops::resize(&img, 48, 36, image::imageops::FilterType::Triangle);
    Ok(RenderedFrame {
        width: 48,
        height: 36,
        data: small.into_raw(),
        center: [32.0, 24.0],
    })
}

fn u16le(v: usize) -> [u8; 2] {
    (v as u16).to_le_bytes()
}

fn write(dir: &Path, name: &str, bytes: &[u8]) -> Result<()> {
    fs::create_dir_all(dir)?;
    fs::write(dir.join(name), bytes)?;
    Ok(())
}

fn main() -> Result<()> {
    let root = PathBuf::from(env!("CARGO_MANIFEST_DIR")).join("..");
    let seeds = root.join("fuzz/seeds");
    let frames = [
        small((48, 36), 0),
        small((48, 36), 1),
        small((48, 36), 2),
        sample(&root, "0000.png")?,
        sample(&root, "0020.png")?,
    ];

    // The frames the detector targets start from: say which ones the default detector finds
    // the marker in (the recognition stages are fuzzed only from frames that reach them).
    let mut detector = Detector::new(DetectorConfig::default())?;
    for (name, f) in rendered_frames()
        .iter()
        .enumerate()
        .map(|(i, f)| (format!("rendered_frames()[{i}]"), f))
        .chain(
            frames
                .iter()
                .enumerate()
                .map(|(i, f)| (format!("seed frame {i}"), f)),
        )
    {
        let view = GrayView::new(&f.data, f.width, f.height)?;
        let found = detector
            .detect(&view)
            .map(|d| d.circles.iter().flatten().count());
        println!(
            "{name} ({}x{}): marker circles found: {found:?}",
            f.width, f.height
        );
    }

    // detector_bytes: flags, tuning, width, height, padding, window, pixels. Both backends,
    // with and without the classifier, with and without a window around the middle.
    let dir = seeds.join("detector_bytes");
    for (i, f) in frames.iter().enumerate() {
        for flags in [0x00u8, 0x83] {
            let mut s = vec![flags, 0x01];
            s.extend(u16le(f.width));
            s.extend(u16le(f.height));
            s.push(0);
            for v in [16, 8, 32, 32] {
                s.extend(u16le(v));
            }
            s.extend(&f.data);
            write(&dir, &format!("frame{i}-flags{flags:02x}"), &s)?;
        }
    }

    // detector_rendered: scene, flags, tuning, window, edits.
    let dir = seeds.join("detector_rendered");
    for scene in 0..8u8 {
        for flags in [0x00u8, 0x01, 0x82, 0x83] {
            let mut s = vec![scene, flags, 0x01, 0, 0, 80, 60];
            s.extend([0, 0x10, 0x20, 255, 2, 0x00, 0x30, 40, 3, 0x80, 0x25, 0]);
            write(&dir, &format!("scene{scene}-flags{flags:02x}"), &s)?;
        }
    }

    // step_stream: 48 x 36 frames a frame period apart (a rendered walk and a sample), and
    // one stream cut inside its second frame.
    let dir = seeds.join("step_stream");
    let step_frames = [small((48, 36), 0), small((48, 36), 1)];
    let mut stream = Vec::new();
    for (i, f) in step_frames.iter().enumerate() {
        stream.extend((f.width as u32).to_le_bytes());
        stream.extend((f.height as u32).to_le_bytes());
        stream.extend((i as u64 * 33_333).to_le_bytes());
        stream.extend(&f.data);
    }
    write(&dir, "two-frames", &stream)?;
    write(&dir, "cut", &stream[..stream.len() - 100])?;

    // config_file: each section of the shipped configuration, and the whole file.
    let dir = seeds.join("config_file");
    let text = fs::read_to_string(root.join("config/follower.toml"))?;
    let mut section = String::new();
    let mut n = 0;
    for line in text.lines() {
        if line.starts_with('[') && !section.trim().is_empty() {
            write(&dir, &format!("section{n}"), section.as_bytes())?;
            n += 1;
            section.clear();
        }
        if !line.trim_start().starts_with('#') {
            section.push_str(line);
            section.push('\n');
        }
    }
    write(&dir, &format!("section{n}"), section.as_bytes())?;

    // convert_*: mode, width, height, stride padding, buffer; from a 32 x 24 frame.
    let f = small((32, 24), 1);
    let (w, h) = (f.width, f.height);
    let header = |pad: usize| {
        let mut s = vec![0u8];
        s.extend(u16le(w));
        s.extend(u16le(h));
        s.extend(u16le(pad));
        s
    };
    let padded = |bpp: usize, pad: usize, luma: &dyn Fn(usize, usize) -> u8| {
        let mut out = Vec::new();
        for y in 0..h {
            for x in 0..w {
                out.push(luma(x, y));
                if bpp == 2 {
                    out.push(128);
                }
            }
            out.extend(std::iter::repeat_n(0, pad));
        }
        out
    };
    let luma = |x: usize, y: usize| f.data[y * w + x];
    for pad in [0, 8] {
        let mut s = header(pad);
        s.extend(padded(1, pad, &luma));
        write(&seeds.join("convert_grey"), &format!("pad{pad}"), &s)?;
        let mut s = header(pad);
        s.extend(padded(2, pad, &luma));
        write(&seeds.join("convert_yuyv"), &format!("pad{pad}"), &s)?;
        for (which, chroma) in [
            (0u8, (w + pad) * h.div_ceil(2)),
            (1, (w + pad) / 2 * h.div_ceil(2) * 2),
        ] {
            let mut s = vec![which];
            s.extend(header(pad));
            s.extend(padded(1, pad, &luma));
            s.extend(std::iter::repeat_n(128, chroma));
            write(
                &seeds.join("convert_planar"),
                &format!("fmt{which}-pad{pad}"),
                &s,
            )?;
        }
    }
    let img = image::GrayImage::from_raw(w as u32, h as u32, f.data.clone()).ok_or("size")?;
    for quality in [50u8, 90] {
        let mut jpeg = Vec::new();
        image::codecs::jpeg::JpegEncoder::new_with_quality(&mut jpeg, quality)
            .encode_image(&img)?;
        let mut s = header(0);
        s.extend(&jpeg);
        write(&seeds.join("convert_mjpeg"), &format!("q{quality}"), &s)?;
    }

    // recording_dir: index length, first image length, index, a PGM, a PNG.
    let dir = seeds.join("recording_dir");
    let small16 = small((16, 12), 2);
    let mut pgm = format!("P5\n{} {}\n255\n", small16.width, small16.height).into_bytes();
    pgm.extend(&small16.data);
    let mut png = Vec::new();
    image::GrayImage::from_raw(16, 12, small16.data.clone())
        .ok_or("size")?
        .write_to(&mut std::io::Cursor::new(&mut png), image::ImageFormat::Png)?;
    let index = "{\"seq\": 4, \"t_us\": 133332, \"file\": \"000000.pgm\"}\n{\"seq\": 5, \"t_us\": 166665, \"file\": \"000001.png\"}\n{\"seq\": 6, \"t_";
    let mut s = Vec::new();
    s.extend(u16le(index.len()));
    s.extend(u16le(pgm.len()));
    s.extend(index.as_bytes());
    s.extend(&pgm);
    s.extend(&png);
    write(&dir, "index-pgm-png", &s)?;

    // recording_raw: a closed (indexed) recording of three 16 x 12 frames, and the same cut
    // in its last frame (no index: scanned).
    let dir = seeds.join("recording_raw");
    fs::create_dir_all(&dir)?;
    let path = dir.join("indexed");
    let mut writer = RawWriter::create(&path, 16, 12)?;
    for i in 0..3u64 {
        let frame = Frame::new(
            16,
            12,
            small((16, 12), i).data,
            i,
            Duration::from_micros(i * 33_333),
        )
        .ok_or("size")?;
        writer.write(&frame)?;
    }
    writer.finish()?;
    let bytes = fs::read(&path)?;
    write(&dir, "cut", &bytes[..32 + 2 * (24 + 192) + 50])?;

    // classifier_model: the built-in model with its training set cut to 24 vectors.
    let model = Model::from_bytes(BUILTIN_MODEL)?;
    let keep = 24.min(model.labels.len());
    let cut = Model {
        vectors: model.vectors[..keep * model.svms].to_vec(),
        labels: model.labels[..keep].to_vec(),
        ..model
    };
    cut.validate()?;
    write(
        &seeds.join("classifier_model"),
        "builtin-24",
        &cut.to_bytes(),
    )?;
    Ok(())
}
