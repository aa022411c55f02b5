//! Numerical extremes: zero flow, flows larger than the image, empty and full masks, depth at 0
//! and 1e6, resolutions 1×1 and 4096×16. Nothing may become NaN or infinite.

use quintet_flowgen::appearance::{Appearance, DepthRuns, DEPTH};
use quintet_flowgen::channels::channels;
use quintet_flowgen::compose::{Added, Composite, Layer, FRAME_0, FRAME_1, FRAME_T};
use quintet_flowgen::exr_write::ExrEncoder;
use quintet_flowgen::flow::FlowDraw;
use quintet_flowgen::generator::{Generator, Outlines, Textures};
use quintet_flowgen::grid::{Flow, FlowPatch, Mask, Size, Window};
use quintet_flowgen::recipe::Recipe;

fn finite(c: &Composite) {
    for ch in channels(c) {
        assert!(ch.pixels.iter().all(|v| v.is_finite()), "{} has a non-finite value", ch.name);
    }
}

fn planes(size: Size, depth: f32) -> Vec<Vec<f32>> {
    (0..7)
        .map(|p| {
            if p == DEPTH {
                vec![depth; size.len()]
            } else {
                (0..size.len()).map(|i| ((i * (p + 3)) % 17) as f32 / 16.0).collect()
            }
        })
        .collect()
}

fn image(size: Size, depth: f32) -> Appearance {
    Appearance::from_planes(size, &planes(size, depth))
}

fn still() -> FlowDraw {
    FlowDraw { uniform: [0.0, 0.0], zoom: None, rotation: None, local: None }
}

fn layer(image: &Appearance, f0: Flow, f1: Flow) -> Layer<'_> {
    let flows_to_t = [FlowPatch::full(image.size, f0), FlowPatch::full(image.size, f1)];
    Layer { draw: still(), image, window: Window::full(image.size), flows_to_t }
}

/// An added layer whose depth shift is its largest depth plus `offset`, as the generator sets it.
fn added(layer: Layer<'_>, id: u16, mask_t: Mask, offset: f32) -> Added<'_> {
    let depth_shift = DepthRuns::new(layer.image, layer.window.size.w).window_max(&layer.window) + offset;
    Added { layer, id, mask_t, depth_shift }
}

fn generator(recipe: Recipe, size: Size) -> Generator {
    Generator { recipe, seed: 5, size, textures: Textures::Procedural, outlines: Outlines::Procedural }
}

#[test]
fn zero_flow_keeps_every_frame_equal() {
    let size = Size { w: 20, h: 10 };
    let (a, b) = (image(size, 3.0), image(size, 1.0));
    let mut c = Composite::build(&layer(&a, Flow::zeros(size.len()), Flow::zeros(size.len())), &[], size);
    let mask: Vec<f32> = (0..size.len()).map(|i| (i % 5) as f32 / 4.0).collect();
    c.add(&added(layer(&b, Flow::zeros(size.len()), Flow::zeros(size.len())), 1, Mask::new(mask, size), 0.0));
    assert_eq!(c.frames[FRAME_0], c.frames[FRAME_T]);
    assert_eq!(c.frames[FRAME_1], c.frames[FRAME_T]);
    assert!(c.flow_0_to_t.x.iter().chain(&c.flow_1_to_t.y).all(|&v| v == 0.0));
    finite(&c);
}

#[test]
fn flows_larger_than_the_image_stay_finite() {
    let mut recipe = Recipe::default();
    recipe.uniform_magnitude.scale = 5000.0;
    recipe.local.magnitude.scale = 3000.0;
    recipe.zoom.probability = 1.0;
    recipe.zoom.factor_std = 5.0;
    for size in [Size { w: 64, h: 48 }, Size { w: 7, h: 3 }] {
        let g = generator(recipe.clone(), size);
        for index in 0..10 {
            finite(&g.sample(index).unwrap().composite);
        }
    }
}

#[test]
fn empty_and_full_masks() {
    let size = Size { w: 16, h: 12 };
    let (a, b) = (image(size, 2.0), image(Size { w: 16, h: 12 }, 0.5));
    let shift = |n: usize| Flow { x: vec![1.5; n], y: vec![-0.5; n] };
    let mut c = Composite::build_tracked(&layer(&a, shift(size.len()), shift(size.len())), &[], size);
    let before = c.clone();
    c.add(&added(layer(&b, shift(size.len()), shift(size.len())), 1, Mask::new(vec![0.0; size.len()], size), 4.0));
    for f in [FRAME_0, FRAME_T, FRAME_1] {
        for p in 0..7 {
            let expected: Vec<f32> =
                before.frames[f][p].iter().map(|v| if p == DEPTH { v + 0.5 + 4.0 } else { *v }).collect();
            assert_eq!(c.frames[f][p], expected, "empty mask changed frame {f} plane {p}");
        }
    }
    assert_eq!(c.mask_t, vec![0.0; size.len()]);
    c.add(&added(
        layer(&b, Flow::zeros(size.len()), Flow::zeros(size.len())),
        2,
        Mask::new(vec![1.0; size.len()], size),
        0.0,
    ));
    for f in [FRAME_0, FRAME_T, FRAME_1] {
        assert_eq!(c.frames[f], planes(size, 0.5), "a full mask leaves only the new layer at frame {f}");
        assert!(c.top.as_ref().expect("tracked")[f].iter().all(|&t| t == 2));
    }
    finite(&c);
}

#[test]
fn depth_at_zero_and_at_a_million() {
    let size = Size { w: 8, h: 8 };
    for depth in [0.0f32, 1e6] {
        let (a, b) = (image(size, depth), image(size, depth));
        let zero = || Flow::zeros(size.len());
        let mut c = Composite::build(&layer(&a, zero(), zero()), &[], size);
        for id in 1..=15 {
            let mask = Mask::new((0..size.len()).map(|i| (i % 2) as f32).collect(), size);
            c.add(&added(layer(&b, zero(), zero()), id, mask, 20.0));
        }
        finite(&c);
        // The newest layer is in front: where it covers, depth is the layer's; elsewhere farther.
        for (i, &z) in c.frames[FRAME_T][DEPTH].iter().enumerate() {
            if i % 2 == 1 {
                assert_eq!(z, depth);
            } else {
                assert!(z >= depth + 15.0 * (depth + 20.0) * 0.999, "pixel {i}: {z}");
            }
        }
    }
}

#[test]
fn tiny_and_extreme_resolutions() {
    for size in [Size { w: 1, h: 1 }, Size { w: 4096, h: 16 }, Size { w: 1, h: 300 }] {
        let g = generator(Recipe::default(), size);
        for index in 0..3 {
            let sample = g.sample(index).unwrap();
            finite(&sample.composite);
            let mut bytes = Vec::new();
            let length = ExrEncoder::default().encode(size, &channels(&sample.composite), &mut bytes);
            bytes.truncate(length);
            use exr::prelude::*;
            let image = read()
                .no_deep_data()
                .largest_resolution_level()
                .all_channels()
                .first_valid_layer()
                .all_attributes()
                .from_buffered(std::io::Cursor::new(bytes))
                .unwrap();
            assert_eq!((image.layer_data.size.0, image.layer_data.size.1), (size.w, size.h));
            // The file holds the sample's values (also when a block is stored uncompressed,
            // as at 1×1 where zlib cannot win).
            for ch in channels(&sample.composite) {
                let stored = image.layer_data.channel_data.list.iter().find(|c| c.name.to_string() == ch.name).unwrap();
                for (a, &b) in stored.sample_data.values_as_f32().zip(ch.pixels) {
                    assert!(a.is_finite() && (a - b).abs() <= 1e-3 * (1.0 + b.abs()), "{}: {a} vs {b}", ch.name);
                }
            }
        }
    }
}
