//! `follower marker`: the SVG must print the marker at its exact size and geometry.

use std::collections::HashMap;

use crate::{run, stderr, stdout};

/// The marker of docs/marker.md: (id, centre in units, diameter in units).
const GEOMETRY: [(&str, [f64; 2], f64); 4] = [
    ("TL", [2.0, 2.0], 3.0),
    ("TR", [6.0, 2.0], 2.5),
    ("BR", [6.0, 6.0], 1.5),
    ("BL", [2.0, 6.0], 2.0),
];

/// The attributes of every element named `tag`, in document order.
fn elements(svg: &str, tag: &str) -> Vec<HashMap<String, String>> {
    let open = format!("<{tag} ");
    svg.match_indices(&open)
        .map(|(start, _)| {
            let body = &svg[start + open.len()..];
            let body = &body[..body.find('>').expect("tag closes")];
            let mut attrs = HashMap::new();
            let mut rest = body;
            while let Some(eq) = rest.find("=\"") {
                let name = rest[..eq].trim().to_string();
                let after = &rest[eq + 2..];
                let end = after.find('"').expect("attribute closes");
                attrs.insert(name, after[..end].to_string());
                rest = &after[end + 1..];
            }
            attrs
        })
        .collect()
}

fn num(attrs: &HashMap<String, String>, key: &str) -> f64 {
    attrs[key]
        .trim_end_matches("mm")
        .parse()
        .unwrap_or_else(|e| panic!("{key}={:?}: {e}", attrs[key]))
}

fn check_geometry(svg: &str, size_mm: f64) {
    let root = &elements(svg, "svg")[0];
    assert!(
        root["width"].ends_with("mm") && root["height"].ends_with("mm"),
        "{root:?}"
    );
    let view: Vec<f64> = root["viewBox"]
        .split_whitespace()
        .map(|v| v.parse().unwrap())
        .collect();
    assert_eq!(view[..2], [0.0, 0.0]);
    assert!(
        (view[2] - num(root, "width")).abs() < 1e-9,
        "viewBox is in mm"
    );
    assert!(
        (view[3] - num(root, "height")).abs() < 1e-9,
        "viewBox is in mm"
    );

    let rects = elements(svg, "rect");
    let square = rects.iter().find(|r| r["id"] == "square").expect("square");
    let (x0, y0) = (num(square, "x"), num(square, "y"));
    assert!((num(square, "width") - size_mm).abs() < 1e-3);
    assert!((num(square, "height") - size_mm).abs() < 1e-3);
    assert_eq!(square["fill"].to_lowercase(), "#ffffff");

    let unit = size_mm / 8.0;
    let circles = elements(svg, "circle");
    assert_eq!(circles.len(), 4);
    for (id, [u, v], d) in GEOMETRY {
        let c = circles.iter().find(|c| c["id"] == id).expect(id);
        assert!((num(c, "cx") - (x0 + u * unit)).abs() < 1e-3, "{id} cx");
        assert!((num(c, "cy") - (y0 + v * unit)).abs() < 1e-3, "{id} cy");
        assert!((num(c, "r") - d * unit / 2.0).abs() < 1e-3, "{id} r");
        assert_eq!(c["fill"].to_lowercase(), "#000000");
    }

    // A thin cut line a few mm outside the square, on every side.
    let cut = rects
        .iter()
        .find(|r| r["id"] == "cut-line")
        .expect("cut line");
    let gap = x0 - num(cut, "x");
    assert!((2.0..=10.0).contains(&gap), "gap {gap}");
    assert!((y0 - num(cut, "y") - gap).abs() < 1e-3);
    assert!((num(cut, "width") - (size_mm + 2.0 * gap)).abs() < 1e-3);
    assert!((num(cut, "height") - (size_mm + 2.0 * gap)).abs() < 1e-3);
    assert!(num(cut, "stroke-width") <= 0.3);
    assert_eq!(cut["fill"], "none");
    // Everything lies on the page.
    assert!(num(cut, "x") > 0.0 && num(cut, "x") + num(cut, "width") < view[2]);

    let size = if size_mm.fract() == 0.0 {
        format!("{size_mm:.0}")
    } else {
        size_mm.to_string()
    };
    assert!(svg.contains(&format!("follower marker {size} mm")), "{svg}");
    assert!(
        svg.contains(&format!("check this side measures {size} mm")),
        "{svg}"
    );
}

#[test]
fn default_marker_is_96_mm_with_the_design_geometry() {
    let o = run(["marker"]);
    assert!(o.status.success(), "{}", stderr(&o));
    check_geometry(&stdout(&o), 96.0);
}

#[test]
fn marker_150_mm_to_a_file() {
    let dir = tempfile::tempdir().unwrap();
    let out = dir.path().join("m.svg");
    let o = run([
        "marker".as_ref(),
        "--size-mm".as_ref(),
        "150".as_ref(),
        "--out".as_ref(),
        out.as_os_str(),
    ]);
    assert!(o.status.success(), "{}", stderr(&o));
    assert!(o.stdout.is_empty(), "the SVG goes to the file only");
    check_geometry(&std::fs::read_to_string(&out).unwrap(), 150.0);
}

#[test]
fn explicit_96_and_fractional_sizes() {
    let o = run(["marker", "--size-mm", "96"]);
    check_geometry(&stdout(&o), 96.0);
    let o = run(["marker", "--size-mm", "62.5"]);
    check_geometry(&stdout(&o), 62.5);
}

#[test]
fn bad_sizes_are_refused() {
    for bad in ["0", "-10", "nan", "inf", "abc"] {
        let o = run(["marker", "--size-mm", bad]);
        assert_eq!(o.status.code(), Some(2), "{bad}");
        assert!(o.stdout.is_empty());
        assert!(stderr(&o).contains("size-mm"), "{bad}: {}", stderr(&o));
    }
}
