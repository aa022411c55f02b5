//! `quintet view` in a real browser: a tiny dataset generated with the real Mitsuba and
//! evaluated, its gallery written (and rewritten incrementally), then every page opened in
//! headless Chromium: every picture loads (the pages' own self-check, read back from
//! `--dump-dom`), the console stays silent, and the screenshots are not blank. A 10,000-sample
//! overview is measured too: its size, element count and load time in the browser. The
//! browser checks skip with a note only where no Chromium can be found (`$QUINTET_CHROMIUM`,
//! else `chromium`, `chromium-browser` or `google-chrome` on the PATH; `.ci/run` installs
//! Debian's `chromium`).

mod common;

use std::collections::BTreeMap;
use std::path::{Path, PathBuf};
use std::process::Command;

use quintet::view::input::Dataset;
use quintet::view::state::SampleSummary;

fn quintet() -> Command {
    Command::new(env!("CARGO_BIN_EXE_quintet"))
}

fn run(command: &mut Command) -> String {
    let output = command.output().unwrap();
    let (stdout, stderr) = (String::from_utf8_lossy(&output.stdout), String::from_utf8_lossy(&output.stderr));
    assert!(output.status.success(), "{command:?} failed:\n{stdout}\n{stderr}");
    stdout.into_owned()
}

/// The browser, or `None` with a note.
fn chromium() -> Option<PathBuf> {
    if let Some(path) = std::env::var_os("QUINTET_CHROMIUM") {
        return Some(PathBuf::from(path));
    }
    let found = ["chromium", "chromium-browser", "google-chrome"].iter().find_map(|name| {
        std::env::split_paths(&std::env::var_os("PATH").unwrap_or_default())
            .map(|dir| dir.join(name))
            .find(|p| p.is_file())
    });
    if found.is_none() {
        eprintln!(
            "note: no chromium found (apt-get install chromium, or set QUINTET_CHROMIUM); browser checks skipped"
        );
    }
    found
}

/// What headless Chromium made of a page: the DOM after `load` and the console lines.
struct Loaded {
    dom: String,
    console: Vec<String>,
}

impl Loaded {
    /// A `data-…` attribute of `<body>`, as the pages' self-check set it.
    fn body_data(&self, name: &str) -> String {
        let key = format!("data-{name}=\"");
        let start = self.dom.find(&key).unwrap_or_else(|| panic!("no {key} in the DOM")) + key.len();
        self.dom[start..].split('"').next().unwrap().to_owned()
    }
}

fn headless(browser: &Path, profile: &Path) -> Command {
    let mut command = Command::new(browser);
    command.args(["--headless", "--disable-gpu", "--no-sandbox", "--hide-scrollbars", "--no-first-run"]);
    command.arg(format!("--user-data-dir={}", profile.display()));
    command
}

/// Loads `page` and dumps its DOM. `settle`: in a window tall enough for every lazy thumbnail
/// of a small gallery to be in view, with virtual time for the page to finish (so no timing).
fn load(browser: &Path, profile: &Path, page: &Path, settle: bool) -> Loaded {
    let mut command = headless(browser, profile);
    command.args(["--enable-logging=stderr", "--v=0", "--dump-dom"]);
    if settle {
        command.args(["--virtual-time-budget=10000", "--window-size=1280,10000"]);
    }
    let output = command.arg(url(page)).output().unwrap();
    let stderr = String::from_utf8_lossy(&output.stderr);
    assert!(output.status.success(), "chromium failed on {}:\n{stderr}", page.display());
    let console = stderr.lines().filter(|l| l.contains(":CONSOLE")).map(str::to_owned).collect();
    Loaded { dom: String::from_utf8_lossy(&output.stdout).into_owned(), console }
}

fn url(page: &Path) -> String {
    format!("file://{}", page.canonicalize().unwrap().display())
}

/// Screenshots `page` and returns the picture.
fn screenshot(browser: &Path, profile: &Path, page: &Path, png: &Path, size: (u32, u32)) -> image::RgbImage {
    let status = headless(browser, profile)
        .arg(format!("--screenshot={}", png.display()))
        .arg(format!("--window-size={},{}", size.0, size.1))
        .arg("--virtual-time-budget=10000")
        .arg(url(page))
        .stderr(std::process::Stdio::null())
        .status()
        .unwrap();
    assert!(status.success());
    image::open(png).unwrap().to_rgb8()
}

/// Variance of the grey level over the picture (0 for a blank page).
fn variance(image: &image::RgbImage) -> f64 {
    let grey: Vec<f64> = image.pixels().map(|p| p.0.iter().map(|&c| c as f64).sum::<f64>() / 3.0).collect();
    let mean = grey.iter().sum::<f64>() / grey.len() as f64;
    grey.iter().map(|g| (g - mean).powi(2)).sum::<f64>() / grey.len() as f64
}

#[test]
fn the_gallery_opens_in_a_browser_with_every_picture() {
    let dir = tempfile::tempdir().unwrap();
    let recipe = common::recipe_file(dir.path(), 1, (48, 30), 4, "");
    let data = dir.path().join("data");
    let stdout = run(quintet().arg("generate").arg("--recipe").arg(&recipe).arg("--out").arg(&data));
    assert!(stdout.contains(&format!("run `quintet view {}`", data.display())), "{stdout}");
    run(quintet().arg("eval").arg(&data).arg("--out").arg(data.join("eval")).args(["--methods", "blend,aux-mv"]));

    let stdout = run(quintet().arg("view").arg(&data));
    let gallery = data.join("gallery");
    assert!(stdout.contains("2 sample page(s) written, 0 unchanged"), "{stdout}");
    assert!(stdout.contains("eval report"), "{stdout}");
    let manifest = quintet_interp::eval::read_manifest(&data).unwrap();
    let eval_ids: Vec<&str> = manifest.iter().filter(|e| e.split == "eval").map(|e| e.id.as_str()).collect();
    assert_eq!(eval_ids.len(), 1);
    for entry in &manifest {
        let page = gallery.join("samples").join(&entry.id);
        for file in ["index.html", "thumb.png", "colour_0.png", "id_4.png", "flow_0_to_4.png", "visible_4_to_0.png"] {
            assert!(page.join(file).is_file(), "{}", page.join(file).display());
        }
        let html = std::fs::read_to_string(page.join("index.html")).unwrap();
        assert_eq!(html.contains("eval.png"), entry.split == "eval", "{}", entry.id);
    }

    // The same inputs: the same files, nothing rewritten; a touched sample.json with the same
    // bytes is still unchanged; a sample that left the manifest is removed.
    let before = std::fs::read(gallery.join("index.html")).unwrap();
    let touched = data.join(&manifest[0].path).join("sample.json");
    std::fs::write(&touched, std::fs::read(&touched).unwrap()).unwrap();
    let stdout = run(quintet().arg("view").arg(&data));
    assert!(stdout.contains("0 sample page(s) written, 2 unchanged, 0 removed"), "{stdout}");
    assert_eq!(std::fs::read(gallery.join("index.html")).unwrap(), before);
    let state = common::json(&gallery.join("state.json"));
    assert_eq!(state["last_run"]["kept"], 2);
    std::fs::create_dir_all(gallery.join("samples/gone-0000")).unwrap();
    let stdout = run(quintet().arg("view").arg(&data));
    assert!(stdout.contains("0 sample page(s) written, 2 unchanged, 1 removed"), "{stdout}");
    assert!(!gallery.join("samples/gone-0000").exists());

    // Another folder and an explicit eval report.
    let elsewhere = dir.path().join("elsewhere");
    let stdout =
        run(quintet().arg("view").arg(&data).arg("--out").arg(&elsewhere).arg("--eval").arg(data.join("eval")));
    assert!(stdout.contains("2 sample page(s) written"), "{stdout}");
    assert_eq!(std::fs::read(elsewhere.join("index.html")).unwrap(), before, "the output is a function of the inputs");

    let Some(browser) = chromium() else { return };
    let profile = dir.path().join("chromium-profile");
    let index = gallery.join("index.html");
    let mut pages = vec![index.clone()];
    pages.extend(manifest.iter().map(|e| gallery.join("samples").join(&e.id).join("index.html")));
    for page in &pages {
        let loaded = load(&browser, &profile, page, true);
        assert!(loaded.console.is_empty(), "{}: console: {:#?}", page.display(), loaded.console);
        assert_eq!(loaded.body_data("broken-images"), "0", "{}: pictures that did not load", page.display());
        assert_eq!(loaded.body_data("pending-images"), "0", "{}: pictures not loaded yet", page.display());
        let images = loaded.dom.matches("<img").count();
        let expected = if page == &index { manifest.len() } else { 5 * 5 + 2 * 20 + 2 };
        assert!(images >= expected, "{}: {images} pictures, expected at least {expected}", page.display());
    }
    let shots = [(&pages[0], (1000, 800)), (&pages[1], (1000, 1100))];
    for (i, (page, size)) in shots.iter().enumerate() {
        let shot = screenshot(&browser, &profile, page, &dir.path().join(format!("shot-{i}.png")), *size);
        assert_eq!(shot.dimensions(), *size);
        let v = variance(&shot);
        assert!(v > 100.0, "{}: the screenshot is blank (grey variance {v:.1})", page.display());
    }
}

/// The overview of a 10,000-sample dataset (manifest and card only; no thumbnails, which
/// load from disk as the page needs them): its size and element count, and in the browser the
/// time from navigation to `load`.
#[test]
fn a_ten_thousand_sample_overview_stays_small_and_fast() {
    let scenes = ["kitchen", "living-room", "study", "bathroom"];
    let manifest: Vec<quintet_contract::ManifestEntry> = (0..10_000u32)
        .map(|i| {
            let scene = scenes[i as usize % scenes.len()];
            let id = format!("{scene}-{:04}", i / scenes.len() as u32);
            quintet_contract::ManifestEntry {
                camera_path: "move_camera".into(),
                contract_version: quintet_contract::CONTRACT_VERSION,
                path: quintet_contract::sample_path(&id),
                id,
                scene: scene.into(),
                split: if scene == "study" { "eval" } else { "train" }.into(),
                variant: i / scenes.len() as u32,
            }
        })
        .collect();
    use quintet_contract::records::{Counts, DatasetCard, Generator, RendererInfo, Splits};
    let strings = |names: &[&str]| names.iter().map(|s| s.to_string()).collect::<Vec<String>>();
    let card = DatasetCard {
        contract_version: quintet_contract::CONTRACT_VERSION,
        conventions: BTreeMap::new(),
        counts: Counts {
            planned: 12000,
            accepted: 10000,
            rejected: 2000,
            rejected_by_reason: BTreeMap::from([
                ("too_little_motion".into(), 1500),
                ("camera_path_crosses_surface".into(), 500),
            ]),
        },
        format: "quintuplet/1".into(),
        generator: Generator { name: "quintet".into(), version: env!("CARGO_PKG_VERSION").into() },
        recipe: serde_json::json!({"name": "large", "resolution": [1280, 780], "spp": 1024, "frames": 5}),
        renderer: RendererInfo {
            backend: "mitsuba".into(),
            backend_version: "3.9.1".into(),
            variant: "llvm_ad_rgb".into(),
        },
        renderer_messages: Vec::new(),
        scene_warnings: BTreeMap::new(),
        seed: 7,
        self_check: None,
        split: Splits { eval: strings(&["study"]), train: strings(&["kitchen", "living-room", "bathroom"]) },
    };
    let summaries: BTreeMap<String, SampleSummary> = manifest
        .iter()
        .map(|e| {
            let summary = SampleSummary {
                seconds_per_frame: vec![30.0, 20.0, 20.5, 21.0, 19.5],
                resolution: [1280, 780],
                max_flow_px: 12.0,
            };
            (e.id.clone(), summary)
        })
        .collect();
    let dataset = Dataset { dir: PathBuf::from("large"), card, manifest, eval: None };
    let html = quintet::view::overview::page(&dataset, &summaries);
    let tags = html.matches('<').count();
    eprintln!("10,000-sample overview: {} bytes, {tags} tags in the file", html.len());
    assert!(html.len() < 1_000_000, "{} bytes", html.len());
    assert!(tags < 1_000, "{tags} tags: the grid must not be in the file");

    let Some(browser) = chromium() else { return };
    let dir = tempfile::tempdir().unwrap();
    let page = dir.path().join("index.html");
    std::fs::write(&page, &html).unwrap();
    std::fs::write(dir.path().join("style.css"), quintet::view::html::STYLE).unwrap();
    // The best of three loads, against an empty page's: this machine may be busy with other
    // tests, and `load` counts from navigation, the browser's own start-up of the page included.
    let empty = dir.path().join("empty.html");
    std::fs::write(&empty, quintet::view::html::page("empty", "", "")).unwrap();
    let profile = dir.path().join("chromium-profile");
    let best = |page: &Path| -> (f64, Loaded) {
        let mut best = (f64::INFINITY, None);
        for _ in 0..3 {
            let loaded = load(&browser, &profile, page, false);
            assert!(loaded.console.is_empty(), "console: {:#?}", loaded.console);
            best.0 = f64::min(best.0, loaded.body_data("load-ms").parse().unwrap());
            best.1 = Some(loaded);
        }
        (best.0, best.1.unwrap())
    };
    let (empty_ms, _) = best(&empty);
    let (load_ms, loaded) = best(&page);
    let elements: usize = loaded.body_data("elements").parse().unwrap();
    let tiles = loaded.dom.matches("class=\"tile\"").count();
    eprintln!(
        "10,000-sample overview in {}: {elements} elements, {tiles} tiles, `load` {load_ms} ms after navigation \
         (an empty page: {empty_ms} ms)",
        browser.display()
    );
    assert_eq!(tiles, quintet::view::overview::PER_PAGE);
    assert!(elements < 2_000, "{elements} elements");
    assert!(load_ms - empty_ms < 1_000.0, "the overview took {load_ms} ms to load, an empty page {empty_ms} ms");
}
