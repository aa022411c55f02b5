//! `quintet metrics` and `quintet interp` through their library entry points.

use clap::Parser;
use quintet_interp::cli::{run_interp, run_metrics, InterpArgs, MetricsArgs};
use quintet_interp::display::load_display_image;
use quintet_interp::exr_io::{write_color, ExrWriter};
use quintet_interp::image::Image;
use quintet_interp::synthetic::Scene;

#[derive(Parser)]
struct Metrics {
    #[command(flatten)]
    args: MetricsArgs,
}

#[derive(Parser)]
struct Interp {
    #[command(flatten)]
    args: InterpArgs,
}

#[test]
fn interp_writes_frame_and_metrics_compare_it() {
    let dir = tempfile::tempdir().unwrap();
    let sample = dir.path().join("sample");
    std::fs::create_dir(&sample).unwrap();
    let quintuplet = Scene::occluding_planes(48, 32, 2.0).quintuplet();
    quintuplet.save(&sample).unwrap();
    let out = dir.path().join("aux.exr");
    let interp = Interp::try_parse_from([
        "interp",
        sample.to_str().unwrap(),
        "--method",
        "aux-mv",
        "--keys",
        "0,4",
        "--frame",
        "2",
        "--out",
        out.to_str().unwrap(),
    ])
    .unwrap();
    run_interp(&interp.args).unwrap();
    let interpolated = load_display_image(&out).unwrap();
    assert_eq!((interpolated.width(), interpolated.height()), (48, 32));

    let truth = dir.path().join("truth.exr");
    write_color(&truth, &quintuplet.frame(2).color).unwrap();
    for extra in [None, Some("--json")] {
        let mut argv = vec!["metrics", truth.to_str().unwrap(), out.to_str().unwrap()];
        argv.extend(extra);
        run_metrics(&Metrics::try_parse_from(argv).unwrap().args).unwrap();
    }
}

#[test]
fn interp_defaults_and_bad_keys() {
    let parsed = Interp::try_parse_from(["interp", "dir", "--out", "x.exr"]).unwrap().args;
    assert_eq!((parsed.keys.as_slice(), parsed.frame, parsed.method.name()), (&[0, 4][..], 2, "aux-mv"));
    assert!(Interp::try_parse_from(["interp", "dir", "--keys", "0,1,2", "--out", "x.exr"]).is_err());
}

#[test]
fn metrics_report_size_mismatch_and_missing_channels() {
    let dir = tempfile::tempdir().unwrap();
    let (small, large, red) = (dir.path().join("s.exr"), dir.path().join("l.exr"), dir.path().join("r.exr"));
    write_color(&small, &Image::new(4, 4, 3)).unwrap();
    write_color(&large, &Image::new(5, 4, 3)).unwrap();
    ExrWriter::new(4, 4).half("R", &[0.0; 16]).write(&red).unwrap();
    let run = |a: &std::path::Path, b: &std::path::Path| {
        let args = Metrics::try_parse_from(["metrics", a.to_str().unwrap(), b.to_str().unwrap()]).unwrap().args;
        format!("{:#}", run_metrics(&args).unwrap_err())
    };
    let mismatch = run(&small, &large);
    assert!(mismatch.contains("reference is 4x4, test is 5x4"), "{mismatch}");
    let missing = run(&small, &red);
    assert!(missing.contains("r.exr") && missing.contains("missing channel `G`"), "{missing}");
    let unsupported = run(&small, &dir.path().join("x.jpg"));
    assert!(unsupported.contains("unsupported image type"), "{unsupported}");
}
