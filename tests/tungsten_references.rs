//! quintet's Mitsuba backend against Tungsten's own renders (`../shared/references/`): each
//! reference scene rendered at the reference's resolution, compared the way the references'
//! README says (a 4×4 box downsample of both images, the sRGB curve clamped to [0, 1], PSNR; and
//! the mean radiance per channel of the full images).
//!
//! The default run is the Cornell box, the material test (coats), the Cornell box in rough
//! plastic, in Oren–Nayar and in Phong, and the three skydomes at 64 spp; set
//! `QUINTET_REFERENCES=all` for every reference (or a part of their names, e.g. `skydome`) and
//! `QUINTET_REFERENCE_SPP=N` for another spp, `QUINTET_REFERENCE_SEED=K` for another sampler seed
//! (default 1; the seed Mitsuba's `render` is given), `QUINTET_REFERENCE_BACKEND=blender` for the
//! Blender backend (figures only: the thresholds are the Mitsuba backend's),
//! `QUINTET_REFERENCE_ROOT=DIR` for references laid out as `../shared/references/` elsewhere.
//! The figures are printed as one table row per scene; `docs/benchmarks.md` holds them.

mod common;

use std::path::{Path, PathBuf};
use std::time::Instant;

use common::compare::{downsampled_srgb_mse, psnr_of};
use common::{channels, floats};
use quintet::render::{ColorPass, Request};

/// A reference: its folder under `references/`, and the scene file it renders.
struct Reference {
    name: String,
    scene: PathBuf,
    image: PathBuf,
}

fn shared() -> PathBuf {
    Path::new(env!("CARGO_MANIFEST_DIR")).join("../shared")
}

/// `../shared/references/`, or `QUINTET_REFERENCE_ROOT`: a folder laid out the same way, e.g.
/// Tungsten renders of changed scenes made with the references' `render.sh`.
fn reference_root() -> PathBuf {
    std::env::var_os("QUINTET_REFERENCE_ROOT").map_or_else(|| shared().join("references"), PathBuf::from)
}

fn references(filter: Option<&str>) -> Vec<Reference> {
    let root = reference_root();
    let mut found: Vec<Reference> = [
        ("cornell-box", shared().join("scenes/cornell-box/scene.json")),
        ("spaceship", shared().join("scenes/spaceship/scene.json")),
        ("materialtest", shared().join("scenes/materialtest/materialtest.json")),
    ]
    .into_iter()
    .map(|(name, scene)| Reference { name: name.into(), scene, image: root.join(name).join("tungsten.exr") })
    .collect();
    for group in ["bounces", "plastic", "bsdfs", "skydome"] {
        let mut folders: Vec<PathBuf> =
            std::fs::read_dir(root.join(group)).into_iter().flatten().flatten().map(|e| e.path()).collect();
        folders.sort();
        for folder in folders {
            let name = format!("{group}/{}", folder.file_name().unwrap().to_string_lossy());
            found.push(Reference { name, scene: folder.join("scene.json"), image: folder.join("tungsten.exr") });
        }
    }
    found.retain(|r| r.scene.is_file() && r.image.is_file());
    match filter {
        Some("all") => {}
        Some(part) => found.retain(|r| r.name.contains(part)),
        None => found.retain(|r| DEFAULT.iter().any(|d| r.name.starts_with(d))),
    }
    found
}

/// The references of the default run.
const DEFAULT: [&str; 6] = ["cornell-box", "materialtest", "plastic/", "bsdfs/oren_nayar", "bsdfs/phong", "skydome/"];

/// RGB of an EXR, row by row.
fn read_rgb(path: &Path) -> (usize, usize, Vec<[f32; 3]>) {
    let meta = exr::meta::MetaData::read_from_file(path, false).unwrap();
    let size = meta.headers[0].layer_size;
    let frame = channels(path);
    let [r, g, b] = ["R", "G", "B"].map(|c| floats(&frame[c]));
    (size.0, size.1, (0..r.len()).map(|i| [r[i], g[i], b[i]]).collect())
}

fn mean_radiance(image: &[[f32; 3]]) -> [f64; 3] {
    std::array::from_fn(|c| image.iter().map(|p| f64::from(p[c])).sum::<f64>() / image.len() as f64)
}

/// Renders every reference and prints its row; returns (name, PSNR, radiance ratios).
fn compare(filter: Option<&str>, spp: u32, seed: u32, blender: bool) -> Vec<(String, f64, [f64; 3])> {
    let mut rows = Vec::new();
    println!("| reference | resolution | spp | PSNR (dB) | mean radiance / Tungsten's (R, G, B) | colour pass, s |");
    for reference in references(filter) {
        let (width, height, tungsten) = read_rgb(&reference.image);
        let mut scene = quintet::scene::load(&reference.scene).unwrap();
        scene.camera.resolution = (width as u32, height as u32);
        let request = Request { color: Some(ColorPass { spp, seed }), ..Request::default() };
        let start = Instant::now();
        let rendered = if blender {
            common::blender().expect("the Blender backend was asked for").render(&scene, request)
        } else {
            common::mitsuba().render(&scene, request)
        }
        .unwrap();
        let seconds = rendered.seconds.color.unwrap_or(start.elapsed().as_secs_f64());
        let ours = rendered.buffers.color.unwrap();
        let db = psnr_of(downsampled_srgb_mse(width, height, &ours, &tungsten));
        let (m, t) = (mean_radiance(&ours), mean_radiance(&tungsten));
        let ratio: [f64; 3] = std::array::from_fn(|c| m[c] / t[c].max(1e-12));
        println!(
            "| {} | {width}×{height} | {spp} | {db:.2} | {:.3}, {:.3}, {:.3} | {seconds:.1} |",
            reference.name, ratio[0], ratio[1], ratio[2]
        );
        rows.push((reference.name, db, ratio));
    }
    rows
}

/// At 64 spp, each within Tungsten's own noise and its mean radiance within 2 %: the Cornell box
/// (whose light quad is Tungsten's `null` BSDF, and whose file asks for the `tent` filter and
/// stratified samples) ≥ 46 dB, Tungsten's own 64-spp render being 50.4 dB from its reference;
/// the material test (a smooth coat over rough copper) ≥ 43 dB, Tungsten's own 44.7; the Cornell
/// box in rough plastic of albedo 0.8 ≥ 45 dB, in Oren–Nayar and in Phong ≥ 44 dB. The skydomes (Hosek–Wilkie skies without a solar
/// disc) ≥ 28 dB and within 15 %.
#[test]
fn renders_as_tungsten_renders() {
    let filter = std::env::var("QUINTET_REFERENCES").ok();
    let spp = std::env::var("QUINTET_REFERENCE_SPP").ok().and_then(|v| v.parse().ok()).unwrap_or(64);
    let seed = std::env::var("QUINTET_REFERENCE_SEED").ok().and_then(|v| v.parse().ok()).unwrap_or(1);
    let blender = std::env::var("QUINTET_REFERENCE_BACKEND").is_ok_and(|b| b == "blender");
    let rows = compare(filter.as_deref(), spp, seed, blender);
    if rows.is_empty() {
        eprintln!("note: ../shared/references/ is not here; nothing to compare");
    }
    for (name, db, ratio) in rows.iter().filter(|_| spp >= 64 && !blender) {
        let (least_db, radiance) = match name.as_str() {
            "cornell-box" => (46.0, 0.02),
            "materialtest" => (43.0, 0.02),
            "plastic/cornell_rough_plastic" => (45.0, 0.02),
            "bsdfs/oren_nayar" | "bsdfs/phong" => (44.0, 0.02),
            sky if sky.starts_with("skydome/") => (28.0, 0.15),
            _ => continue,
        };
        assert!(*db >= least_db, "{name}: {db:.2} dB");
        assert!(ratio.iter().all(|r| (r - 1.0).abs() < radiance), "{name}: mean radiance {ratio:?}");
    }
}
