//! The camera in a frame's header, read back by OpenEXR's own `exrheader` (Debian's `openexr`
//! package; `.ci/run` installs it): the standard `worldToCamera` and `worldToNDC` with the
//! expected numbers, and the intrinsics. Skipped, with a note, where `exrheader` is missing.

use std::process::Command;

use quintet_contract::exr_write::{ExrWriter, FrameCamera};

/// The numbers of every line of `exrheader`'s block for `name` (the attribute's line and the
/// indented lines under it).
fn numbers(report: &str, name: &str) -> Vec<f64> {
    let mut lines = report.lines().skip_while(|l| !l.starts_with(&format!("{name} ")));
    let first = lines.next().unwrap_or_else(|| panic!("exrheader shows no {name}:\n{report}"));
    let after_type = first.split_once("):").map_or("", |(_, rest)| rest).to_string();
    let rest = lines.take_while(|l| l.starts_with(' ') || l.starts_with('\t') || l.starts_with('('));
    std::iter::once(after_type)
        .chain(rest.map(str::to_string))
        .flat_map(|l| {
            l.replace(['(', ')', ','], " ").split_whitespace().filter_map(|w| w.parse::<f64>().ok()).collect::<Vec<_>>()
        })
        .collect()
}

#[test]
fn exrheader_reads_the_frames_camera() {
    if Command::new("exrheader").arg("--help").output().is_err() {
        println!("note: exrheader (Debian package openexr) is not installed; the header test is skipped");
        return;
    }
    let focal = 4.0 / 30f64.to_radians().tan();
    // A camera at (1, 2, −3) looking along +z with up +y: camera x is world −x, y is world −y.
    let camera = FrameCamera {
        world_to_camera: [[-1.0, 0.0, 0.0, 1.0], [0.0, -1.0, 0.0, 2.0], [0.0, 0.0, 1.0, 3.0], [0.0, 0.0, 0.0, 1.0]],
        fx: focal,
        fy: focal,
        cx: 4.0,
        cy: 3.0,
        width: 8,
        height: 6,
    };
    let dir = tempfile::tempdir().unwrap();
    let path = dir.path().join("frame_0.exr");
    ExrWriter::new(8, 6).float("Z", &[1.0; 48]).camera(camera).write(&path).unwrap();
    let output = Command::new("exrheader").arg(&path).output().unwrap();
    assert!(output.status.success(), "exrheader failed: {}", String::from_utf8_lossy(&output.stderr));
    let report = String::from_utf8(output.stdout).unwrap();
    println!("{report}");
    // exrheader prints 6 significant digits. Row vectors, OpenEXR's camera y up: diag(−1, 1, 1) and the translation in the last row
    // (world y of the camera 2 → camera y up −2).
    let world_to_camera = [-1.0, 0.0, 0.0, 0.0, 0.0, 1.0, 0.0, 0.0, 0.0, 0.0, 1.0, 0.0, 1.0, -2.0, 3.0, 1.0];
    let close = |got: &[f64], want: &[f64]| {
        got.len() == want.len() && got.iter().zip(want).all(|(g, w)| (g - w).abs() <= 1e-5 * w.abs().max(1.0))
    };
    let got = numbers(&report, "worldToCamera");
    assert!(close(&got, &world_to_camera), "worldToCamera {got:?}");
    let (a, b) = (focal / 8.0, focal / 6.0);
    let world_to_ndc = [-a, 0.0, 0.0, 0.0, 0.0, -b, 0.0, 0.0, 0.5, 0.5, 0.0, 1.0, a + 1.5, 2.0 * b + 1.5, 1.0, 3.0];
    let got = numbers(&report, "worldToNDC");
    assert!(close(&got, &world_to_ndc), "worldToNDC {got:?}, expected {world_to_ndc:?}");
    for (name, value) in [("fx", focal), ("fy", focal), ("cx", 4.0), ("cy", 3.0), ("width", 8.0), ("height", 6.0)] {
        let got = numbers(&report, name);
        assert!(close(&got, &[value]), "{name} {got:?}, expected {value}");
    }
}
