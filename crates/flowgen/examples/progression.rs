//! Renders the pictures of docs/flowgen.md: one sample's layer stack, layer by layer.
//! Each row: I_t, mask_t of the layer just added, I_0, flow_0_to_t and flow_1_to_t in the
//! Middlebury colour coding (Baker et al. 2011), all flows scaled by the final frame's largest
//! flow so rows compare.
//!
//! `cargo run --release -p quintet-flowgen --example progression -- docs/flowgen 3`

use quintet_flowgen::compose::{Composite, FRAME_0, FRAME_T};
use quintet_flowgen::generator::{Generator, Outlines, Textures};
use quintet_flowgen::grid::{Flow, Size};
use quintet_flowgen::recipe::Recipe;

fn main() -> anyhow::Result<()> {
    let mut args = std::env::args().skip(1);
    let out = std::path::PathBuf::from(args.next().unwrap_or_else(|| "docs/flowgen".into()));
    let index: u64 = args.next().map_or(Ok(3), |s| s.parse())?;
    let size = Size { w: 256, h: 192 };
    let generator = Generator {
        recipe: Recipe::default(),
        seed: 1,
        size,
        textures: Textures::Procedural,
        outlines: Outlines::Procedural,
    };
    let steps = generator.sample_steps(index)?;
    let last = steps.last().expect("at least one layer");
    let scale = [&last.flow_0_to_t, &last.flow_1_to_t]
        .iter()
        .flat_map(|f| f.x.iter().zip(&f.y).map(|(x, y)| x.hypot(*y)))
        .fold(1e-6f32, f32::max);

    let panels = 5;
    let mut picture = image::RgbImage::new((size.w * panels) as u32, (size.h * steps.len()) as u32);
    for (row, c) in steps.iter().enumerate() {
        let tiles: [Box<dyn Fn(usize) -> [u8; 3]>; 5] = [
            Box::new(|i| colour(c, FRAME_T, i)),
            Box::new(|i| [(c.mask_t[i].clamp(0.0, 1.0) * 255.0) as u8; 3]),
            Box::new(|i| colour(c, FRAME_0, i)),
            Box::new(|i| middlebury(&c.flow_0_to_t, i, scale)),
            Box::new(|i| middlebury(&c.flow_1_to_t, i, scale)),
        ];
        for (p, tile) in tiles.iter().enumerate() {
            for y in 0..size.h {
                for x in 0..size.w {
                    let px = tile(y * size.w + x);
                    picture.put_pixel((p * size.w + x) as u32, (row * size.h + y) as u32, image::Rgb(px));
                }
            }
        }
    }
    std::fs::create_dir_all(&out)?;
    let path = out.join("progression.png");
    picture.save(&path)?;
    let wheel = image::RgbImage::from_raw(128, 128, quintet_contract::flow_colour::legend(128)).expect("128 × 128 RGB");
    wheel.save(out.join("colour-wheel.png"))?;
    println!(
        "wrote {} ({} rows: first layer + {} added), flow scale {scale:.1} px",
        path.display(),
        steps.len(),
        steps.len() - 1
    );
    Ok(())
}

/// The linear colour of pixel `i` at `frame`, sRGB-encoded.
fn colour(c: &Composite, frame: usize, i: usize) -> [u8; 3] {
    let srgb = |v: f32| {
        let v = v.clamp(0.0, 1.0);
        let s = if v <= 0.0031308 { 12.92 * v } else { 1.055 * v.powf(1.0 / 2.4) - 0.055 };
        (s * 255.0 + 0.5) as u8
    };
    [srgb(c.frames[frame][0][i]), srgb(c.frames[frame][1][i]), srgb(c.frames[frame][2][i])]
}

/// The Middlebury flow colour of pixel `i` (quintet's one flow colouring,
/// `quintet_contract::flow_colour`; saturation: magnitude / `scale`).
fn middlebury(flow: &Flow, i: usize, scale: f32) -> [u8; 3] {
    quintet_contract::flow_colour::middlebury([flow.x[i], flow.y[i]], scale)
}
