//! The command's files: the contract's EXR layout, determinism across --jobs, resuming,
//! the card, and the --source and --coco readers.

use quintet_flowgen::cli::{run, FlowgenArgs};
use quintet_flowgen::coco::{decode_compressed_counts, Coco};
use quintet_flowgen::grid::Size;
use std::path::{Path, PathBuf};

fn args(out: &Path, count: u64) -> FlowgenArgs {
    FlowgenArgs {
        out: Some(out.to_path_buf()),
        count,
        start: 0,
        seed: 9,
        source: None,
        coco: None,
        resolution: Size { w: 64, h: 48 },
        jobs: Some(1),
        recipe: None,
        stream: false,
        timings: false,
    }
}

fn read_exr(path: &Path) -> exr::prelude::FlatImage {
    exr::prelude::read_all_flat_layers_from_file(path).unwrap()
}

fn sample_files(out: &Path) -> Vec<PathBuf> {
    let mut files: Vec<PathBuf> = std::fs::read_dir(out.join("samples")).unwrap().map(|e| e.unwrap().path()).collect();
    files.sort();
    files
}

#[test]
fn files_follow_the_contract() {
    let dir = tempfile::tempdir().unwrap();
    run(&args(dir.path(), 3)).unwrap();
    let files = sample_files(dir.path());
    let names: Vec<_> = files.iter().map(|f| f.file_name().unwrap().to_string_lossy().into_owned()).collect();
    assert_eq!(names, ["000000.exr", "000001.exr", "000002.exr"]);
    let meta = exr::meta::MetaData::read_from_file(&files[0], false).unwrap();
    assert_eq!(meta.headers.len(), 1);
    let header = &meta.headers[0];
    assert_eq!(header.compression, exr::compression::Compression::ZIP16);
    assert_eq!(header.blocks, exr::meta::BlockDescription::ScanLines);
    assert_eq!((header.own_attributes.layer_position.0, header.own_attributes.layer_position.1), (0, 0));
    let mut expected = vec![];
    for f in ["0", "t", "1"] {
        for c in ["R", "G", "B"] {
            expected.push((format!("I{f}.{c}"), "F16"));
            expected.push((format!("A{f}.albedo.{c}"), "F16"));
        }
        expected.push((format!("A{f}.Z"), "F32"));
    }
    for f in ["0", "1"] {
        expected.push((format!("flow_{f}_to_t.X"), "F32"));
        expected.push((format!("flow_{f}_to_t.Y"), "F32"));
    }
    expected.push(("mask_t".into(), "F16"));
    expected.sort();
    let actual: Vec<(String, &str)> = header
        .channels
        .list
        .iter()
        .map(|c| {
            (c.name.to_string(), if c.sample_type == exr::meta::attribute::SampleType::F16 { "F16" } else { "F32" })
        })
        .collect();
    assert_eq!(actual, expected);

    let card: serde_json::Value =
        serde_json::from_str(&std::fs::read_to_string(dir.path().join("flowset.json")).unwrap()).unwrap();
    assert_eq!(card["seed"], 9);
    assert_eq!(card["resolution"], serde_json::json!([64, 48]));
    assert_eq!(card["count"], 3);
    assert_eq!(card["recipe"]["added_layers"]["max"], 15);

    // The file holds the in-memory sample (half channels rounded to half).
    let generator_sample = quintet_flowgen::generator::Generator {
        recipe: Default::default(),
        seed: 9,
        size: Size { w: 64, h: 48 },
        textures: quintet_flowgen::generator::Textures::Procedural,
        outlines: quintet_flowgen::generator::Outlines::Procedural,
    }
    .sample(1)
    .unwrap();
    let image = read_exr(&files[1]);
    for ch in quintet_flowgen::channels::channels(&generator_sample.composite) {
        let stored = image.layer_data[0].channel_data.list.iter().find(|c| c.name.to_string() == ch.name).unwrap();
        for (a, b) in stored.sample_data.values_as_f32().zip(ch.pixels) {
            assert!((a - b).abs() <= 1e-3 * (1.0 + b.abs()), "{}: {a} vs {b}", ch.name);
        }
    }
}

#[test]
fn output_is_byte_identical_whatever_the_jobs_and_ranges() {
    let (a, b) = (tempfile::tempdir().unwrap(), tempfile::tempdir().unwrap());
    run(&args(a.path(), 6)).unwrap();
    let mut parallel = args(b.path(), 4);
    parallel.jobs = Some(2);
    parallel.start = 2;
    run(&parallel).unwrap();
    let mut rest = args(b.path(), 2);
    rest.jobs = Some(2);
    run(&rest).unwrap();
    let (fa, fb) = (sample_files(a.path()), sample_files(b.path()));
    assert_eq!(fa.len(), 6);
    assert_eq!(fb.len(), 6);
    for (x, y) in fa.iter().zip(&fb) {
        assert_eq!(std::fs::read(x).unwrap(), std::fs::read(y).unwrap(), "{} differs", x.display());
    }
    let card: serde_json::Value =
        serde_json::from_str(&std::fs::read_to_string(b.path().join("flowset.json")).unwrap()).unwrap();
    assert_eq!(card["ranges"], serde_json::json!([[0, 6]]));
    assert_eq!(
        std::fs::read(a.path().join("flowset.json")).unwrap(),
        std::fs::read(b.path().join("flowset.json")).unwrap()
    );
}

#[test]
fn rerun_resumes_and_refuses_a_different_data_set() {
    let dir = tempfile::tempdir().unwrap();
    run(&args(dir.path(), 3)).unwrap();
    let files = sample_files(dir.path());
    let original = std::fs::read(&files[1]).unwrap();
    std::fs::remove_file(&files[1]).unwrap();
    std::fs::write(&files[2], b"kept as is: existing samples are skipped").unwrap();
    run(&args(dir.path(), 3)).unwrap();
    assert_eq!(std::fs::read(&files[1]).unwrap(), original);
    assert_eq!(std::fs::read(&files[2]).unwrap(), b"kept as is: existing samples are skipped");

    let mut other = args(dir.path(), 3);
    other.seed = 10;
    let err = run(&other).unwrap_err().to_string();
    assert!(err.contains("different data set"), "{err}");
}

#[test]
fn bad_input_gives_clear_errors() {
    let dir = tempfile::tempdir().unwrap();
    let recipe = dir.path().join("recipe.json");
    std::fs::write(&recipe, r#"{"zoom": {"probability": 1.5, "factor_std": 0.2}}"#).unwrap();
    let mut a = args(&dir.path().join("out"), 1);
    a.recipe = Some(recipe.clone());
    let err = format!("{:#}", run(&a).unwrap_err());
    assert!(err.contains("zoom.probability") && err.contains("[0, 1]"), "{err}");
    std::fs::write(&recipe, r#"{"zooom": {}}"#).unwrap();
    let err = format!("{:#}", run(&a).unwrap_err());
    assert!(err.contains("zooom"), "{err}");
    let mut a = args(&dir.path().join("out"), 1);
    a.source = Some(dir.path().join("missing"));
    let err = format!("{:#}", run(&a).unwrap_err());
    assert!(err.contains("--source") && err.contains("quintet generate"), "{err}");
    let mut a = args(&dir.path().join("out"), 1);
    a.coco = Some(recipe);
    let err = format!("{:#}", run(&a).unwrap_err());
    assert!(err.contains("--coco"), "{err}");
}

/// Writes a frame in the format of `quintet generate`: half R,G,B, albedo, normal; float Z.
fn write_source_frame(path: &Path, w: usize, h: usize, seed: usize) {
    use exr::prelude::*;
    let half_channel = |name: &str, f: &dyn Fn(usize) -> f32| {
        AnyChannel::new(name, FlatSamples::F16((0..w * h).map(|i| f16::from_f32(f(i))).collect()))
    };
    let mut list = vec![
        half_channel("R", &|i| ((i + seed) % 7) as f32 / 7.0),
        half_channel("G", &|i| ((i * 3) % 11) as f32 / 11.0),
        half_channel("B", &|_| 0.25),
        half_channel("albedo.R", &|_| 0.5),
        half_channel("albedo.G", &|i| (i % 2) as f32),
        half_channel("albedo.B", &|_| 0.75),
        half_channel("normal.X", &|_| 0.0),
        half_channel("normal.Y", &|_| 0.0),
        half_channel("normal.Z", &|_| 1.0),
        AnyChannel::new(
            "Z",
            FlatSamples::F32(
                (0..w * h).map(|i| if i % 5 == 0 { f32::INFINITY } else { 3.0 + (i % 9) as f32 }).collect(),
            ),
        ),
    ];
    list.sort_by(|a, b| a.name.cmp(&b.name));
    let layer =
        Layer::new((w, h), LayerAttributes::named(""), Encoding::FAST_LOSSLESS, AnyChannels { list: list.into() });
    Image::from_layer(layer).write().to_file(path).unwrap();
}

#[test]
fn source_dataset_frames_feed_the_layers_with_normals() {
    let dir = tempfile::tempdir().unwrap();
    let source = dir.path().join("dataset");
    for (id, (w, h)) in [("a", (80, 60)), ("b", (30, 20))] {
        std::fs::create_dir_all(source.join("samples").join(id)).unwrap();
        for k in 0..2 {
            write_source_frame(&source.join("samples").join(id).join(format!("frame_{k}.exr")), w, h, k);
        }
    }
    let out = dir.path().join("out");
    let mut a = args(&out, 4);
    a.source = Some(source);
    run(&a).unwrap();
    let card: serde_json::Value =
        serde_json::from_str(&std::fs::read_to_string(out.join("flowset.json")).unwrap()).unwrap();
    assert_eq!(card["sources"]["texture_frames"].as_array().unwrap().len(), 4);
    for file in sample_files(&out) {
        let image = read_exr(&file);
        let names: Vec<String> = image.layer_data[0].channel_data.list.iter().map(|c| c.name.to_string()).collect();
        for n in ["A0.normal.X", "At.normal.Y", "A1.normal.Z"] {
            assert!(names.iter().any(|m| m == n), "{n} missing in {names:?}");
        }
        for ch in &image.layer_data[0].channel_data.list {
            assert!(ch.sample_data.values_as_f32().all(|v| v.is_finite()), "{}", ch.name);
        }
    }
}

/// COCO's `rleToString` (maskApi.c), to check the decoder against.
fn encode_counts(counts: &[u64]) -> String {
    let mut s = String::new();
    for i in 0..counts.len() {
        let mut x = counts[i] as i64;
        if i > 2 {
            x -= counts[i - 2] as i64;
        }
        let mut more = true;
        while more {
            let mut c = x & 0x1f;
            x >>= 5;
            more = if c & 0x10 != 0 { x != -1 } else { x != 0 };
            if more {
                c |= 0x20;
            }
            s.push((c as u8 + 48) as char);
        }
    }
    s
}

#[test]
fn coco_segmentations_of_every_kind_are_read() {
    let counts = vec![5u64, 3, 120, 47, 2, 1000, 33, 0, 4, 90];
    let encoded = encode_counts(&counts);
    assert_eq!(decode_compressed_counts(&encoded).unwrap(), counts);
    // Worked by hand: '5' '2' '2' are 5, 2, 2; from the fourth count on, the value two places
    // before is added: '0' gives 0 + 2, '3' gives 3 + 2.
    assert_eq!(decode_compressed_counts("52203").unwrap(), vec![5, 2, 2, 2, 5]);
    assert!(decode_compressed_counts("5 ").is_err());

    let dir = tempfile::tempdir().unwrap();
    let json = dir.path().join("instances.json");
    // 10×10 mask (column-major): a 3×4 block at x 2..5, y 3..7 => per column [3 bg, 4 fg, 3 bg].
    let plain: Vec<u64> = {
        let mut runs = vec![23u64];
        for _ in 0..2 {
            runs.extend([4, 6]);
        }
        runs.extend([4, 53]);
        runs
    };
    let text = serde_json::json!({
        "info": {}, "images": [{"id": 1}], "categories": [],
        "annotations": [
            {"id": 1, "segmentation": [[10.0, 10.0, 50.0, 12.0, 30.0, 40.0]], "iscrowd": 0},
            {"id": 2, "segmentation": {"counts": plain, "size": [10, 10]}, "iscrowd": 1},
            {"id": 3, "segmentation": {"counts": encode_counts(&plain), "size": [10, 10]}, "iscrowd": 1},
            {"id": 4, "segmentation": [[1.0, 2.0]], "iscrowd": 0}
        ]
    });
    std::fs::write(&json, text.to_string()).unwrap();
    let coco = Coco::open(&json).unwrap();
    assert_eq!(coco.annotations.len(), 3, "the degenerate polygon is dropped");
    let shapes: Vec<_> = coco.annotations.iter().map(|a| a.shape().unwrap()).collect();
    assert_eq!(shapes[1], shapes[2]);
    let quintet_flowgen::outline::Shape::Bitmap { size, coverage } = &shapes[1] else { panic!("RLE gives a bitmap") };
    assert_eq!((size.w, size.h), (3 + 2, 4 + 2));
    assert_eq!(coverage.iter().sum::<f32>(), 12.0);

    let out = dir.path().join("out");
    let mut a = args(&out, 3);
    a.coco = Some(json);
    run(&a).unwrap();
    assert_eq!(sample_files(&out).len(), 3);
}
