//! The warps are consistent with the flows; ProjectFlow and its hole filling behave.

use quintet_flowgen::compose::{Composite, FRAME_0, FRAME_1, FRAME_T, MIXED};
use quintet_flowgen::dist::sample_rng;
use quintet_flowgen::generator::{Generator, Outlines, Textures};
use quintet_flowgen::grid::{full_rect, Flow, Size, Window};
use quintet_flowgen::project::{fill_holes, project_both};
use quintet_flowgen::recipe::Recipe;

fn generator(size: Size) -> Generator {
    Generator {
        recipe: Recipe::default(),
        seed: 11,
        size,
        textures: Textures::Procedural,
        outlines: Outlines::Procedural,
    }
}

/// For frame `frame` (0 or 1) of a composite: over the pixels whose top layer (written with
/// alpha 1) is also on top at all four taps of `p + flow(p)` at t, the largest colour error
/// `|I(p) − bilinear(I_t, p + flow(p))|`, and the fraction of such pixels.
fn consistency(c: &Composite, frame: usize) -> (f32, f64) {
    let size = c.size;
    let flow = if frame == FRAME_0 { &c.flow_0_to_t } else { &c.flow_1_to_t };
    let window = Window::full(size);
    let (mut agree, mut worst) = (0usize, 0.0f32);
    let tops = c.top.as_ref().expect("a tracked composite");
    for i in 0..size.len() {
        let top = tops[frame][i];
        let (x, y) = ((i % size.w) as f32, (i / size.w) as f32);
        let taps = window.taps(x + flow.x[i], y + flow.y[i]);
        if top == MIXED || taps.indices().iter().any(|&j| tops[FRAME_T][j] != top) {
            continue;
        }
        agree += 1;
        for ch in 0..3 {
            worst = worst.max((c.frames[frame][ch][i] - taps.sample(&c.frames[FRAME_T][ch])).abs());
        }
    }
    (worst, agree as f64 / size.len() as f64)
}

#[test]
fn frames_0_and_1_are_backward_warps_of_t_where_the_top_layers_agree() {
    for (size, count) in [(Size { w: 512, h: 384 }, 4), (Size { w: 96, h: 64 }, 40)] {
        let g = generator(size);
        let (mut min_fraction, mut sum_fraction) = (1.0f64, 0.0);
        for index in 0..count {
            let sample = g.sample_tracked(index).unwrap();
            for frame in [FRAME_0, FRAME_1] {
                let (worst, fraction) = consistency(&sample.composite, frame);
                assert!(worst < 1e-5, "sample {index} frame {frame}: error {worst}");
                min_fraction = min_fraction.min(fraction);
                sum_fraction += fraction;
            }
        }
        println!(
            "{}x{}: {count} samples, I0/I1 = backwarp(It) exactly (max error < 1e-5) on the pixels where the top layers agree: \
             mean {:.1}% of pixels, min {:.1}%",
            size.w,
            size.h,
            100.0 * sum_fraction / (2 * count) as f64,
            100.0 * min_fraction
        );
    }
}

fn constant(n: usize, v: [f32; 2]) -> Flow {
    Flow { x: vec![v[0]; n], y: vec![v[1]; n] }
}

#[test]
fn project_flow_inverts_a_constant_flow() {
    let size = Size { w: 40, h: 30 };
    let fill = Recipe::default().hole_fill;
    for c in [[0.0, 0.0], [3.0, -2.0], [0.37, 0.81], [-12.5, 7.25], [39.9, 0.0], [1000.0, -800.0], [-1e6, 1e6]] {
        // ProjectFlow(−c) = c and ProjectFlow(c) = −c.
        let field = constant(size.len(), c);
        let both = project_both(&field, field.range(), size, [full_rect(size); 2], &fill, &mut Default::default());
        for (sign, projected, expected) in [(-1.0, &both[0].flow, c), (1.0, &both[1].flow, [-c[0], -c[1]])] {
            for i in 0..size.len() {
                assert!(
                    projected.x[i] == expected[0] && projected.y[i] == expected[1],
                    "flow {c:?}, sign {sign}: pixel {i} got ({}, {})",
                    projected.x[i],
                    projected.y[i]
                );
            }
        }
    }
}

#[test]
fn hole_filling_terminates_fills_everything_and_touches_no_known_pixel() {
    let size = Size { w: 300, h: 200 };
    let fill = Recipe::default().hole_fill;
    // Almost everything a hole: one known pixel in a corner, then a sparse scatter.
    for known_pixels in [vec![0usize], vec![size.len() - 1], (0..size.len()).step_by(997).collect::<Vec<_>>()] {
        let mut known = vec![false; size.len()];
        let mut flow = Flow::zeros(size.len());
        for &i in &known_pixels {
            known[i] = true;
            flow.x[i] = i as f32 * 0.01;
            flow.y[i] = -(i as f32) * 0.02;
        }
        let before = flow.clone();
        fill_holes(&mut flow, &mut known, size, &fill, &mut Default::default(), || [0.0, 0.0]);
        assert!(known.iter().all(|&k| k));
        assert!(flow.x.iter().chain(&flow.y).all(|v| v.is_finite()));
        for &i in &known_pixels {
            assert_eq!((flow.x[i], flow.y[i]), (before.x[i], before.y[i]), "known pixel {i} changed");
        }
    }
}

#[test]
fn hole_filling_matches_the_plain_repeated_gaussian() {
    // The bucketed passes give exactly what repeating the masked Gaussian until done gives.
    let size = Size { w: 37, h: 23 };
    let fill = Recipe::default().hole_fill;
    let mut known: Vec<bool> = (0..size.len()).map(|i| (i * 7919) % 61 == 0).collect();
    let mut flow = Flow {
        x: (0..size.len()).map(|i| (i % 13) as f32).collect(),
        y: (0..size.len()).map(|i| (i % 7) as f32).collect(),
    };
    let (mut reference, mut reference_known) = (flow.clone(), known.clone());
    let r = 5i64;
    let g = |d: i64| (-(d * d) as f64 / (2.0 * 121.0)).exp();
    while reference_known.iter().any(|&k| !k) {
        let mut next = reference.clone();
        let mut next_known = reference_known.clone();
        for y in 0..size.h as i64 {
            for x in 0..size.w as i64 {
                let i = (y * size.w as i64 + x) as usize;
                if reference_known[i] {
                    continue;
                }
                let (mut sx, mut sy, mut sw) = (0.0, 0.0, 0.0);
                for dy in -r..=r {
                    for dx in -r..=r {
                        let (xx, yy) = (x + dx, y + dy);
                        if xx < 0 || yy < 0 || xx >= size.w as i64 || yy >= size.h as i64 {
                            continue;
                        }
                        let j = (yy * size.w as i64 + xx) as usize;
                        if reference_known[j] {
                            let w = g(dx) * g(dy);
                            sx += w * reference.x[j] as f64;
                            sy += w * reference.y[j] as f64;
                            sw += w;
                        }
                    }
                }
                if sw > 0.0 {
                    next.x[i] = (sx / sw) as f32;
                    next.y[i] = (sy / sw) as f32;
                    next_known[i] = true;
                }
            }
        }
        (reference, reference_known) = (next, next_known);
    }
    fill_holes(&mut flow, &mut known, size, &fill, &mut Default::default(), || [0.0, 0.0]);
    for i in 0..size.len() {
        assert!((flow.x[i] - reference.x[i]).abs() < 1e-3 && (flow.y[i] - reference.y[i]).abs() < 1e-3, "pixel {i}");
    }
}

#[test]
fn project_flow_of_huge_flows_is_finite_and_complete() {
    let size = Size { w: 64, h: 48 };
    let fill = Recipe::default().hole_fill;
    // Each pixel flies far away, most out of the image: almost everything is a hole.
    let g = Flow {
        x: (0..size.len()).map(|i| ((i * 37) % 101) as f32 * 50.0 - 2500.0).collect(),
        y: (0..size.len()).map(|i| ((i * 53) % 89) as f32 * 40.0 - 1800.0).collect(),
    };
    for p in project_both(&g, g.range(), size, [full_rect(size); 2], &fill, &mut Default::default()) {
        assert!(p.flow.x.iter().chain(&p.flow.y).all(|v| v.is_finite()));
    }
}

#[test]
fn sparse_mask_warp_equals_the_plain_warp() {
    use quintet_flowgen::grid::{backwarp, backwarp_sparse_row, nonzero_bounds};
    let size = Size { w: 50, h: 40 };
    let mask: Vec<f32> = (0..size.len())
        .map(|i| if (10..20).contains(&(i % 50)) && (5..30).contains(&(i / 50)) { 0.5 } else { 0.0 })
        .collect();
    let bounds = nonzero_bounds(&mask, size, full_rect(size));
    assert_eq!(bounds, [10, 5, 20, 30]);
    for (fx, fy) in [(0.0, 0.0), (3.3, -2.7), (-60.0, 10.0), (0.5, 100.0)] {
        let flow = Flow {
            x: (0..size.len()).map(|i| fx + (i % 7) as f32 * 0.3).collect(),
            y: (0..size.len()).map(|i| fy - (i % 5) as f32 * 0.4).collect(),
        };
        let window = Window::full(size);
        let mut sparse = vec![0.0; size.len()];
        for (y, out) in sparse.chunks_exact_mut(size.w).enumerate() {
            let row = y * size.w..(y + 1) * size.w;
            let positive =
                backwarp_sparse_row(&mask, window, bounds, [&flow.x[row.clone()], &flow.y[row]], [0, y], out);
            let first = out.iter().position(|&v| v > 0.0);
            let last = out.iter().rposition(|&v| v > 0.0);
            assert_eq!(positive, first.zip(last).map(|(first, last)| first..last + 1), "row {y}");
        }
        assert_eq!(sparse, backwarp(&mask, window, &flow, size));
    }
}

/// The random flows of layers `0..n` of sample `index` at `size`, with the recipe `recipe`.
fn drawn_flows(recipe: &Recipe, size: Size, index: u64, n: usize) -> Vec<Flow> {
    let mut rng = sample_rng(7, index);
    (0..n).map(|_| quintet_flowgen::flow::draw(&mut rng, recipe, size).render(size).0).collect()
}

#[test]
fn projections_on_a_rectangle_equal_the_whole_frame_ones_there() {
    // The added layers' ProjectFlow is computed only where their masks can reach: bit for bit
    // what the whole frame gives, including the hole filling near the frame's borders.
    let fill = Recipe::default().hole_fill;
    let mut huge = Recipe::default();
    huge.uniform_magnitude.scale = 300.0;
    huge.zoom.probability = 1.0;
    let mut scratch = Default::default();
    let mut state = 12345u64;
    let mut next = |n: usize| {
        state = state.wrapping_mul(6364136223846793005).wrapping_add(1442695040888963407);
        ((state >> 33) % n as u64) as usize
    };
    let bits = |f: &Flow| f.x.iter().chain(&f.y).map(|v| v.to_bits()).collect::<Vec<_>>();
    for (recipe, size) in [(Recipe::default(), Size { w: 160, h: 120 }), (huge, Size { w: 96, h: 64 })] {
        for index in 0..12 {
            for field in drawn_flows(&recipe, size, index, 3) {
                let whole = project_both(&field, field.range(), size, [full_rect(size); 2], &fill, &mut scratch);
                let rect = |next: &mut dyn FnMut(usize) -> usize| {
                    let (x0, y0) = (next(size.w), next(size.h));
                    [x0, y0, x0 + 1 + next(size.w - x0), y0 + 1 + next(size.h - y0)]
                };
                let need = [rect(&mut next), rect(&mut next)];
                let parts = project_both(&field, field.range(), size, need, &fill, &mut scratch);
                for (k, (part, whole)) in parts.iter().zip(&whole).enumerate() {
                    assert_eq!(part.rect, need[k]);
                    let [x0, y0, x1, y1] = need[k];
                    let mut expected = Flow::zeros(0);
                    for y in y0..y1 {
                        let [fx, fy] = whole.row(y, x0..x1);
                        expected.x.extend_from_slice(fx);
                        expected.y.extend_from_slice(fy);
                    }
                    assert!(bits(&part.flow) == bits(&expected), "sample {index}, projection {k} on {:?}", need[k]);
                }
            }
        }
    }
}

#[test]
fn a_layer_reach_holds_every_non_zero_of_its_warped_masks() {
    use quintet_flowgen::compose::draw_layer;
    use quintet_flowgen::grid::backwarp;
    let size = Size { w: 128, h: 96 };
    let recipe = Recipe::default();
    let mut outside = 0;
    for index in 0..40 {
        let mut rng = sample_rng(3, index);
        let image = quintet_flowgen::procedural::texture(&mut rng, size);
        let shape = quintet_flowgen::outline::procedural(&mut rng);
        let drawn = draw_layer(&mut rng, &recipe, size, &image);
        let mask = shape.place(&mut rng, &recipe, size, Vec::new());
        let reach = drawn.reach(mask.bounds, &recipe.hole_fill);
        let layer = drawn.project([full_rect(size); 2], &recipe, &mut Default::default());
        for (flow, [x0, y0, x1, y1]) in layer.flows_to_t.iter().zip(reach) {
            let warped = backwarp(&mask.alpha, Window::full(size), &flow.flow, size);
            for (i, &a) in warped.iter().enumerate() {
                let (x, y) = (i % size.w, i / size.w);
                if a != 0.0 && !((x0..x1).contains(&x) && (y0..y1).contains(&y)) {
                    outside += 1;
                }
            }
        }
    }
    assert_eq!(outside, 0, "warped mask pixels outside the layer's reach");
}

#[test]
fn a_composite_built_band_by_band_and_culled_equals_adding_the_layers_one_by_one() {
    use quintet_flowgen::appearance::DepthRuns;
    use quintet_flowgen::compose::{draw_layer, Added};
    let size = Size { w: 100, h: 70 };
    let recipe = Recipe::default();
    let mut rng = sample_rng(9, 0);
    let image = quintet_flowgen::procedural::texture(&mut rng, size);
    let first =
        draw_layer(&mut rng, &recipe, size, &image).project([full_rect(size); 2], &recipe, &mut Default::default());
    let added: Vec<Added> = (1..=8)
        .map(|id| {
            let shape = quintet_flowgen::outline::procedural(&mut rng);
            let drawn = draw_layer(&mut rng, &recipe, size, &image);
            let mask_t = shape.place(&mut rng, &recipe, size, Vec::new());
            let need = drawn.reach(mask_t.bounds, &recipe.hole_fill);
            let layer = drawn.project(need, &recipe, &mut Default::default());
            let depth_shift = DepthRuns::new(&image, size.w).window_max(&layer.window) + id as f32;
            Added { layer, id, mask_t, depth_shift }
        })
        .collect();
    let built = Composite::build_tracked(&first, &added, size);
    let mut one_by_one = Composite::build_tracked(&first, &[], size);
    for layer in &added {
        one_by_one.add(layer);
    }
    let values = |c: &Composite| {
        let planes = c.frames.iter().flatten().chain([
            &c.flow_0_to_t.x,
            &c.flow_0_to_t.y,
            &c.flow_1_to_t.x,
            &c.flow_1_to_t.y,
            &c.mask_t,
        ]);
        planes.flat_map(|p| p.iter().copied()).collect::<Vec<f32>>()
    };
    // The build skips what a layer above covers wholly, which may change only a zero's sign.
    let (built_values, added_values) = (values(&built), values(&one_by_one));
    let differing = built_values.iter().zip(&added_values).filter(|(a, b)| a.to_bits() != b.to_bits());
    assert!(differing.clone().all(|(&a, &b)| a == 0.0 && b == 0.0), "values differ");
    assert_eq!(built.top, one_by_one.top);
    // The test has layers that cover others wholly, so the skipping is exercised.
    assert!(built.top.iter().flatten().flatten().any(|&id| id > 1));
    // Untracked, the same values.
    assert_eq!(values(&Composite::build(&first, &added, size)), built_values);
}
