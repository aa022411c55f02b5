//! Micro-benchmark of the warps (docs/benchmarks.md): the bilinear sampling of a layer's
//! 7-channel pixels along its flow, alone, and the whole first layer's composite (the warps at
//! frames 0 and 1, the copy at t, the composite's allocation), at 512×384; best of 30 runs.
//!
//! `cargo run --release -p quintet-flowgen --example warp_bench`

use quintet_flowgen::compose::{draw_layer, Composite, Layer};
use quintet_flowgen::dist::sample_rng;
use quintet_flowgen::grid::{coord, full_rect, Size};
use quintet_flowgen::recipe::Recipe;

fn best_of_30(mut run: impl FnMut()) -> f64 {
    (0..30)
        .map(|_| {
            let clock = std::time::Instant::now();
            run();
            clock.elapsed().as_secs_f64()
        })
        .fold(f64::MAX, f64::min)
}

fn main() {
    let size = Size { w: 512, h: 384 };
    let recipe = Recipe::default();
    let mut rng = sample_rng(1, 2);
    let image = quintet_flowgen::procedural::texture(&mut rng, Size { w: 640, h: 480 });
    let first: Layer =
        draw_layer(&mut rng, &recipe, size, &image).project([full_rect(size); 2], &recipe, &mut Default::default());
    let flow = &first.flows_to_t[0].flow;
    let mut row = vec![0.0f32; 7 * size.w];
    let sampling = best_of_30(|| {
        for y in 0..size.h {
            for x in 0..size.w {
                let i = y * size.w + x;
                let taps = first.window.taps(coord(x) + flow.x[i], coord(y) + flow.y[i]);
                for (c, v) in taps.sample_pixel::<7>(&image.data).into_iter().enumerate() {
                    row[c * size.w + x] = v;
                }
            }
            std::hint::black_box(&row);
        }
    });
    println!("sampling: {:.2} ms, {:.1} ns per pixel", sampling * 1e3, sampling * 1e9 / size.len() as f64);
    let build = best_of_30(|| {
        std::hint::black_box(Composite::build(&first, &[], size));
    });
    println!("first layer: {:.2} ms, {:.1} ns per pixel and frame", build * 1e3, build * 1e9 / (3 * size.len()) as f64);
}
