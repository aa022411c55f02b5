//! Prints the Mitsuba `load_dict` dictionary that quintet's Mitsuba backend renders for a Tungsten
//! scene (as JSON; matrices as rows, which the worker turns into transforms), and its approximations
//! on stderr. For looking at a translation, or rendering it by hand with Mitsuba's Python:
//!
//! `cargo run --release --example mitsuba_dict -- SCENE.json [VARIANT [WIDTH HEIGHT]] > dict.json`
//!
//! VARIANT (default `llvm_ad_rgb`) matters where the translation depends on it (the scalar
//! variants get Mitsuba's own plastics); mesh and curve files are written under the system's
//! temporary directory, where the dictionary refers to them.

use std::path::Path;

fn main() {
    let args: Vec<String> = std::env::args().skip(1).collect();
    let Some(scene_file) = args.first() else {
        eprintln!("usage: mitsuba_dict SCENE.json [VARIANT [WIDTH HEIGHT]]");
        std::process::exit(2);
    };
    let variant = args.get(1).map_or("llvm_ad_rgb", String::as_str);
    let mut scene = quintet::scene::load(Path::new(scene_file)).expect("cannot load the scene");
    if let (Some(w), Some(h)) = (args.get(2), args.get(3)) {
        scene.camera.resolution = (w.parse().expect("WIDTH"), h.parse().expect("HEIGHT"));
    }
    let assets = std::env::temp_dir().join("quintet-mitsuba-dict");
    let translation = quintet::render::mitsuba::translate(&scene, &assets, variant);
    for asset in &translation.assets {
        asset.write().expect("cannot write a mesh or curve file");
    }
    println!("{}", serde_json::to_string_pretty(&translation.dict).unwrap());
    for line in &translation.approximations {
        eprintln!("approximated: {line}");
    }
}
