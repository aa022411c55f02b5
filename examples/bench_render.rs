//! Render-time benchmark: colour at several spp and the auxiliary buffers, per scene and per
//! Mitsuba variant or the Blender backend (`--variants llvm_ad_rgb,blender`), medians of
//! several warm runs (the first, which compiles kernels, is reported separately), and the
//! median scene build (the backend's load of the scene, paid by every job). Prints a Markdown
//! table for `docs/benchmarks.md`.
//!
//! cargo run --release --example bench_render -- [--runs N] [--spp 16,64,256]
//!     [--resolution 320x195] [--variants llvm_ad_rgb,scalar_rgb,blender] SCENE.json…

use std::time::Instant;

use anyhow::{Context, Result};
use quintet::render::mitsuba::mitsuba_variant::{self, MitsubaVariant};
use quintet::render::{Blender, ColorPass, Mitsuba, Renderer, Request};

fn median(mut values: Vec<f64>) -> f64 {
    values.sort_by(f64::total_cmp);
    values[values.len() / 2]
}

fn main() -> Result<()> {
    let mut args = std::env::args().skip(1);
    let (mut runs, mut spps, mut resolution, mut variants, mut scenes) = (
        3usize,
        vec![16u32, 64, 256],
        (320u32, 195u32),
        vec!["llvm_ad_rgb".to_string(), "scalar_rgb".to_string()],
        Vec::new(),
    );
    while let Some(arg) = args.next() {
        let mut value = || args.next().context("a flag needs a value");
        match arg.as_str() {
            "--runs" => runs = value()?.parse()?,
            "--spp" => spps = value()?.split(',').map(str::parse).collect::<Result<_, _>>()?,
            "--resolution" => {
                resolution = quintet::commands::parse_resolution(&value()?).map_err(anyhow::Error::msg)?
            }
            "--variants" => variants = value()?.split(',').map(str::to_owned).collect(),
            scene => scenes.push(std::path::PathBuf::from(scene)),
        }
    }
    println!("| scene | variant | pass | first run (s) | median of {runs} warm runs (s) | scene build median (s) |");
    println!("|---|---|---|---|---|---|");
    for name in &variants {
        let mut renderer = if name == "blender" {
            Box::new(Blender::start()?) as Box<dyn Renderer>
        } else {
            let libllvm = mitsuba_variant::find_libllvm();
            let chosen = MitsubaVariant { name: name.clone(), libllvm, note: String::new() };
            Box::new(Mitsuba::start_mitsuba_variant(chosen)?)
        };
        for path in &scenes {
            let scene = quintet::commands::load_scene(path, Some(resolution))?;
            let passes = spps
                .iter()
                .map(|&spp| {
                    (
                        format!("colour {spp} spp"),
                        Request { color: Some(ColorPass { spp, seed: 0 }), auxiliary: false, ..Request::default() },
                    )
                })
                .chain(std::iter::once((
                    "auxiliary".to_string(),
                    Request { color: None, auxiliary: true, ..Request::default() },
                )));
            for (label, request) in passes {
                let (mut times, mut loads) = (Vec::new(), Vec::new());
                for _ in 0..=runs {
                    let start = Instant::now();
                    let rendered = renderer.render(&scene, request)?;
                    loads.push(rendered.seconds.load);
                    let pass =
                        rendered.seconds.color.or(rendered.seconds.auxiliary).unwrap_or(start.elapsed().as_secs_f64());
                    times.push(pass);
                }
                let first = times.remove(0);
                println!(
                    "| {} | {name} | {label} | {first:.3} | {:.3} | {:.3} |",
                    scene.name,
                    median(times),
                    median(loads)
                );
            }
        }
    }
    Ok(())
}
