//! Forwarding a camera's own MJPEG frames to the browser without encoding them again.
//!
//! A UVC camera in MJPEG mode sends each frame as a JPEG, but usually without its Huffman
//! tables: MJPEG (the AVI `MJPG` format the cameras follow) fixes the tables to the JPEG
//! standard's examples (ITU T.81 Annex K.3) and leaves them out. The capture decoder fills
//! them in; a browser does not, and shows nothing. [`with_huffman_tables`] gives the frame
//! as it came when it has a DHT segment before its scan, and otherwise the same bytes with
//! the standard tables inserted just before the scan (what FFmpeg's `mjpeg2jpeg` does).
//! That is a copy of the frame, far cheaper than decoding and encoding it (a Pi 3 takes
//! 25-45 ms to encode a 640 x 480 frame; this is a memory copy).

use std::borrow::Cow;

use crate::WebError;

/// The JPEG standard's example Huffman tables (ITU T.81 Annex K.3, tables K.3 to K.6), as
/// one DHT segment: marker, length, then for each table its class and id, its 16 code
/// counts and its values. The same tables the `image` crate's encoder writes and the MJPEG
/// decoders (zune-jpeg's `fill_default_mjpeg_tables`, FFmpeg) assume; a unit test checks
/// them against the encoder's.
const STANDARD_DHT: [u8; 2 + 2 + 4 * 17 + 12 + 12 + 162 + 162] = {
    const DC_LUMA_COUNTS: [u8; 16] = [0, 1, 5, 1, 1, 1, 1, 1, 1, 0, 0, 0, 0, 0, 0, 0];
    const DC_CHROMA_COUNTS: [u8; 16] = [0, 3, 1, 1, 1, 1, 1, 1, 1, 1, 1, 0, 0, 0, 0, 0];
    const DC_VALUES: [u8; 12] = [0, 1, 2, 3, 4, 5, 6, 7, 8, 9, 10, 11];
    const AC_LUMA_COUNTS: [u8; 16] = [0, 2, 1, 3, 3, 2, 4, 3, 5, 5, 4, 4, 0, 0, 1, 0x7d];
    const AC_LUMA_VALUES: [u8; 162] = [
        0x01, 0x02, 0x03, 0x00, 0x04, 0x11, 0x05, 0x12, 0x21, 0x31, 0x41, 0x06, 0x13, 0x51, 0x61,
        0x07, 0x22, 0x71, 0x14, 0x32, 0x81, 0x91, 0xa1, 0x08, 0x23, 0x42, 0xb1, 0xc1, 0x15, 0x52,
        0xd1, 0xf0, 0x24, 0x33, 0x62, 0x72, 0x82, 0x09, 0x0a, 0x16, 0x17, 0x18, 0x19, 0x1a, 0x25,
        0x26, 0x27, 0x28, 0x29, 0x2a, 0x34, 0x35, 0x36, 0x37, 0x38, 0x39, 0x3a, 0x43, 0x44, 0x45,
        0x46, 0x47, 0x48, 0x49, 0x4a, 0x53, 0x54, 0x55, 0x56, 0x57, 0x58, 0x59, 0x5a, 0x63, 0x64,
        0x65, 0x66, 0x67, 0x68, 0x69, 0x6a, 0x73, 0x74, 0x75, 0x76, 0x77, 0x78, 0x79, 0x7a, 0x83,
        0x84, 0x85, 0x86, 0x87, 0x88, 0x89, 0x8a, 0x92, 0x93, 0x94, 0x95, 0x96, 0x97, 0x98, 0x99,
        0x9a, 0xa2, 0xa3, 0xa4, 0xa5, 0xa6, 0xa7, 0xa8, 0xa9, 0xaa, 0xb2, 0xb3, 0xb4, 0xb5, 0xb6,
        0xb7, 0xb8, 0xb9, 0xba, 0xc2, 0xc3, 0xc4, 0xc5, 0xc6, 0xc7, 0xc8, 0xc9, 0xca, 0xd2, 0xd3,
        0xd4, 0xd5, 0xd6, 0xd7, 0xd8, 0xd9, 0xda, 0xe1, 0xe2, 0xe3, 0xe4, 0xe5, 0xe6, 0xe7, 0xe8,
        0xe9, 0xea, 0xf1, 0xf2, 0xf3, 0xf4, 0xf5, 0xf6, 0xf7, 0xf8, 0xf9, 0xfa,
    ];
    const AC_CHROMA_COUNTS: [u8; 16] = [0, 2, 1, 2, 4, 4, 3, 4, 7, 5, 4, 4, 0, 1, 2, 0x77];
    const AC_CHROMA_VALUES: [u8; 162] = [
        0x00, 0x01, 0x02, 0x03, 0x11, 0x04, 0x05, 0x21, 0x31, 0x06, 0x12, 0x41, 0x51, 0x07, 0x61,
        0x71, 0x13, 0x22, 0x32, 0x81, 0x08, 0x14, 0x42, 0x91, 0xa1, 0xb1, 0xc1, 0x09, 0x23, 0x33,
        0x52, 0xf0, 0x15, 0x62, 0x72, 0xd1, 0x0a, 0x16, 0x24, 0x34, 0xe1, 0x25, 0xf1, 0x17, 0x18,
        0x19, 0x1a, 0x26, 0x27, 0x28, 0x29, 0x2a, 0x35, 0x36, 0x37, 0x38, 0x39, 0x3a, 0x43, 0x44,
        0x45, 0x46, 0x47, 0x48, 0x49, 0x4a, 0x53, 0x54, 0x55, 0x56, 0x57, 0x58, 0x59, 0x5a, 0x63,
        0x64, 0x65, 0x66, 0x67, 0x68, 0x69, 0x6a, 0x73, 0x74, 0x75, 0x76, 0x77, 0x78, 0x79, 0x7a,
        0x82, 0x83, 0x84, 0x85, 0x86, 0x87, 0x88, 0x89, 0x8a, 0x92, 0x93, 0x94, 0x95, 0x96, 0x97,
        0x98, 0x99, 0x9a, 0xa2, 0xa3, 0xa4, 0xa5, 0xa6, 0xa7, 0xa8, 0xa9, 0xaa, 0xb2, 0xb3, 0xb4,
        0xb5, 0xb6, 0xb7, 0xb8, 0xb9, 0xba, 0xc2, 0xc3, 0xc4, 0xc5, 0xc6, 0xc7, 0xc8, 0xc9, 0xca,
        0xd2, 0xd3, 0xd4, 0xd5, 0xd6, 0xd7, 0xd8, 0xd9, 0xda, 0xe2, 0xe3, 0xe4, 0xe5, 0xe6, 0xe7,
        0xe8, 0xe9, 0xea, 0xf2, 0xf3, 0xf4, 0xf5, 0xf6, 0xf7, 0xf8, 0xf9, 0xfa,
    ];
    const LEN: usize = 2 + 2 + 4 * 17 + 12 + 12 + 162 + 162;
    let mut out = [0u8; LEN];
    out[0] = 0xff;
    out[1] = 0xc4;
    // The segment's length counts itself but not the marker: 418 = 0x01a2.
    out[2] = ((LEN - 2) >> 8) as u8;
    out[3] = (LEN - 2) as u8;
    let mut at = 4;
    // (class << 4 | id, counts, values): DC luma, DC chroma, AC luma, AC chroma.
    let tables: [(u8, &[u8; 16], &[u8]); 4] = [
        (0x00, &DC_LUMA_COUNTS, &DC_VALUES),
        (0x01, &DC_CHROMA_COUNTS, &DC_VALUES),
        (0x10, &AC_LUMA_COUNTS, &AC_LUMA_VALUES),
        (0x11, &AC_CHROMA_COUNTS, &AC_CHROMA_VALUES),
    ];
    let mut t = 0;
    while t < tables.len() {
        let (class_id, counts, values) = tables[t];
        out[at] = class_id;
        at += 1;
        let mut i = 0;
        while i < 16 {
            out[at] = counts[i];
            at += 1;
            i += 1;
        }
        let mut i = 0;
        while i < values.len() {
            out[at] = values[i];
            at += 1;
            i += 1;
        }
        t += 1;
    }
    assert!(at == LEN);
    out
};

/// Where the frame's first scan starts (its SOS marker), and whether a DHT segment came
/// before it. Errors name what is wrong with the stream's header.
fn scan_start(jpeg: &[u8]) -> Result<(usize, bool), WebError> {
    let bad = |problem| WebError::CameraJpeg { problem };
    if jpeg.get(..2) != Some(&[0xff, 0xd8]) {
        return Err(bad("it does not start with a JPEG start-of-image marker"));
    }
    let mut at = 2;
    let mut has_dht = false;
    loop {
        let Some(&[ff, marker]) = jpeg.get(at..at + 2) else {
            return Err(bad("its header ends before its scan"));
        };
        if ff != 0xff {
            return Err(bad("a header segment does not start with a marker"));
        }
        match marker {
            // Fill bytes before a marker.
            0xff => at += 1,
            0xda => return Ok((at, has_dht)),
            // Markers without a length (TEM, RSTn, SOI, EOI) have no business in a header.
            0x01 | 0xd0..=0xd9 => return Err(bad("a stand-alone marker in its header")),
            _ => {
                let Some(&[hi, lo]) = jpeg.get(at + 2..at + 4) else {
                    return Err(bad("its header ends inside a segment"));
                };
                let len = usize::from(u16::from_be_bytes([hi, lo]));
                if len < 2 {
                    return Err(bad("a header segment shorter than its own length field"));
                }
                has_dht |= marker == 0xc4;
                at += 2 + len;
            }
        }
    }
}

/// The camera's JPEG `jpeg` as a browser can show it: as it is when it carries Huffman
/// tables before its scan, else with the standard tables (ITU T.81 Annex K.3) inserted right
/// before the scan. A stream whose header cannot be walked is a
/// [`WebError::CameraJpeg`] (the capture side decoded it, so that would be a camera whose
/// JPEG our walk misreads: the stream then falls back to encoding the grey frame).
pub fn with_huffman_tables(jpeg: &[u8]) -> Result<Cow<'_, [u8]>, WebError> {
    let (scan, has_dht) = scan_start(jpeg)?;
    if has_dht {
        return Ok(Cow::Borrowed(jpeg));
    }
    let mut out = Vec::with_capacity(jpeg.len() + STANDARD_DHT.len());
    out.extend_from_slice(&jpeg[..scan]);
    out.extend_from_slice(&STANDARD_DHT);
    out.extend_from_slice(&jpeg[scan..]);
    Ok(Cow::Owned(out))
}

#[cfg(test)]
mod tests {
    use super::*;

    fn jpeg_rgb(w: u32, h: u32) -> Vec<u8> {
        let img = image::RgbImage::from_fn(w, h, |x, y| {
            image::Rgb([(x * 7) as u8, (y * 5) as u8, ((x + y) * 3) as u8])
        });
        let mut out = Vec::new();
        image::codecs::jpeg::JpegEncoder::new_with_quality(&mut out, 85)
            .encode_image(&img)
            .unwrap();
        out
    }

    /// The header's segments, as (marker, whole segment bytes), up to the scan.
    fn segments(jpeg: &[u8]) -> Vec<(u8, Vec<u8>)> {
        let mut at = 2;
        let mut out = Vec::new();
        while jpeg[at + 1] != 0xda {
            let len = usize::from(u16::from_be_bytes([jpeg[at + 2], jpeg[at + 3]]));
            out.push((jpeg[at + 1], jpeg[at..at + 2 + len].to_vec()));
            at += 2 + len;
        }
        out
    }

    /// Each Huffman table of the DHT segments of `jpeg`: (class and id, counts, values).
    fn tables(jpeg: &[u8]) -> Vec<(u8, Vec<u8>, Vec<u8>)> {
        let mut out = Vec::new();
        for (_, seg) in segments(jpeg).into_iter().filter(|(m, _)| *m == 0xc4) {
            let mut at = 4;
            while at < seg.len() {
                let counts = seg[at + 1..at + 17].to_vec();
                let n: usize = counts.iter().map(|&c| usize::from(c)).sum();
                out.push((seg[at], counts, seg[at + 17..at + 17 + n].to_vec()));
                at += 17 + n;
            }
        }
        out.sort();
        out
    }

    /// `jpeg` with its DHT segments cut out, as a UVC camera sends it.
    fn without_tables(jpeg: &[u8]) -> Vec<u8> {
        let mut out = jpeg[..2].to_vec();
        let segs = segments(jpeg);
        let header_len: usize = 2 + segs.iter().map(|(_, s)| s.len()).sum::<usize>();
        for (m, s) in segs {
            if m != 0xc4 {
                out.extend_from_slice(&s);
            }
        }
        out.extend_from_slice(&jpeg[header_len..]);
        out
    }

    #[test]
    fn the_standard_tables_are_the_ones_the_image_encoder_writes() {
        // The `image` crate's encoder writes Annex K's tables (four for a colour image):
        // an independent copy of the standard to check ours against.
        let encoded = jpeg_rgb(48, 32);
        let mut ours = vec![0xff, 0xd8];
        ours.extend_from_slice(&STANDARD_DHT);
        ours.extend_from_slice(&[0xff, 0xda]);
        assert_eq!(tables(&ours), tables(&encoded));
        assert_eq!(tables(&ours).len(), 4);
    }

    #[test]
    fn a_frame_with_tables_goes_through_untouched() {
        let encoded = jpeg_rgb(48, 32);
        let out = with_huffman_tables(&encoded).unwrap();
        assert!(matches!(out, Cow::Borrowed(_)));
        assert_eq!(&*out, &encoded[..]);
    }

    #[test]
    fn a_camera_frame_without_tables_gets_them_and_decodes_to_the_same_pixels() {
        let encoded = jpeg_rgb(48, 32);
        let camera = without_tables(&encoded);
        assert!(tables(&camera).is_empty());
        let out = with_huffman_tables(&camera).unwrap();
        assert_eq!(out.len(), camera.len() + STANDARD_DHT.len());
        assert_eq!(tables(&out), tables(&encoded));
        // The DHT sits right before the scan, after every other header segment.
        let segs = segments(&out);
        assert_eq!(segs.last().map(|(m, _)| *m), Some(0xc4));
        let decode = |b: &[u8]| image::load_from_memory(b).unwrap().to_rgb8().into_raw();
        assert_eq!(decode(&out), decode(&encoded));
    }

    #[test]
    fn a_header_that_cannot_be_walked_is_a_typed_error() {
        let encoded = jpeg_rgb(16, 16);
        for bad in [
            &b""[..],
            &b"\xff\xd9"[..],
            &b"\xff\xd8\xff\xe0\x00"[..],
            &b"\xff\xd8\x00\x00"[..],
            &b"\xff\xd8\xff\xe0\x00\x01"[..],
            &b"\xff\xd8\xff\xd0"[..],
            &encoded[..20],
        ] {
            let e = with_huffman_tables(bad).unwrap_err();
            assert!(matches!(e, WebError::CameraJpeg { .. }), "{bad:?}: {e:?}");
        }
    }
}
