//! The generator: a sample as a pure function of (recipe, seed, index), in memory.

use crate::appearance::{Appearance, DepthRuns, DepthRunsBuilder, DEPTH, PLANES_WITHOUT_NORMALS};
use crate::coco::Coco;
use crate::compose::{draw_layer, Added, Composite, Layer};
use crate::dist::{self, sample_rng, SampleRng};
use crate::flow::FlowDraw;
use crate::grid::{full_rect, Size};
use crate::outline::{self, Shape};
use crate::procedural;
use crate::project::Scratch;
use crate::recipe::Recipe;
use crate::source::Dataset;
use std::time::{Duration, Instant};

thread_local! {
    /// ProjectFlow's buffers, kept per worker thread from one sample to the next so that they
    /// are not allocated and page-faulted again for every sample (they never affect the output).
    static SCRATCH: std::cell::Cell<Scratch> = std::cell::Cell::default();
    /// The storage of the last sample's procedural images, for the next sample's, for the
    /// same reason ([`procedural::texture_in`] paints every value).
    static TEXTURE_BUFFERS: std::cell::Cell<Vec<Vec<f32>>> = std::cell::Cell::default();
    /// The last sample's masks, cleared, for the next sample's (see [`Shape::place`]).
    static MASK_BUFFERS: std::cell::Cell<Vec<Vec<f32>>> = std::cell::Cell::default();
}

/// Where static images come from.
pub enum Textures {
    Procedural,
    Dataset(Dataset),
}

/// Where outlines come from.
pub enum Outlines {
    Procedural,
    Coco { path: std::path::PathBuf, coco: Coco },
}

/// Everything a sample depends on besides its index.
pub struct Generator {
    pub recipe: Recipe,
    pub seed: u64,
    pub size: Size,
    pub textures: Textures,
    pub outlines: Outlines,
}

/// One generated sample with what was drawn for it.
pub struct Sample {
    pub index: u64,
    pub composite: Composite,
    pub report: Report,
}

/// The draws behind a sample (for checks and the card) and where its time went.
#[derive(Debug, Clone, Default)]
pub struct Report {
    /// Layers added on top of the first one.
    pub added_layers: u32,
    /// SampleRandomFlow() draws, first layer first.
    pub flows: Vec<FlowDraw>,
    /// Depth offset of each added layer.
    pub depth_offsets: Vec<u32>,
    pub times: StepTimes,
}

/// Time spent per step of one sample (measured only; never part of the output).
#[derive(Debug, Clone, Copy, Default)]
pub struct StepTimes {
    /// Drawing or loading the static images.
    pub textures: Duration,
    /// Drawing the outlines and placing them.
    pub outlines: Duration,
    /// SampleRandomFlow() and the two ProjectFlow() of each layer.
    pub flows: Duration,
    /// Mask warps, depth shifts and Merge() at the three frames.
    pub merge: Duration,
}

impl StepTimes {
    /// Component-wise sum.
    pub fn add(&mut self, other: &StepTimes) {
        self.textures += other.textures;
        self.outlines += other.outlines;
        self.flows += other.flows;
        self.merge += other.merge;
    }
}

impl Generator {
    /// Whether samples carry normals (only when the source frames do).
    pub fn has_normals(&self) -> bool {
        matches!(&self.textures, Textures::Dataset(d) if d.has_normals)
    }

    /// Sample `index`.
    pub fn sample(&self, index: u64) -> anyhow::Result<Sample> {
        self.sample_built(index, Composite::build)
    }

    /// [`Generator::sample`] with [`Composite::top`], for checks.
    pub fn sample_tracked(&self, index: u64) -> anyhow::Result<Sample> {
        self.sample_built(index, Composite::build_tracked)
    }

    fn sample_built(&self, index: u64, build: fn(&Layer, &[Added], Size) -> Composite) -> anyhow::Result<Sample> {
        self.with_layers(index, |first, added, mut report| {
            let clock = Instant::now();
            let composite = build(first, added, self.size);
            report.times.merge += clock.elapsed();
            Sample { index, composite, report }
        })
    }

    /// The composites of sample `index` after its first layer and after each added layer (for
    /// the progression pictures); the last one is the sample's.
    pub fn sample_steps(&self, index: u64) -> anyhow::Result<Vec<Composite>> {
        self.with_layers(index, |first, added, _| {
            (0..=added.len()).map(|n| Composite::build(first, &added[..n], self.size)).collect()
        })
    }

    /// Draws the layers of sample `index` (all of Algorithm 1 but the merges) and hands them to
    /// `finish` with the draws and times so far.
    fn with_layers<R>(&self, index: u64, finish: impl FnOnce(&Layer, &[Added], Report) -> R) -> anyhow::Result<R> {
        let recipe = &self.recipe;
        let size = self.size;
        let mut rng = sample_rng(self.seed, index);
        let mut times = StepTimes::default();
        let clock = Instant::now();
        let (images, depth_runs) = self.draw_images(&mut rng)?;
        times.textures = clock.elapsed();
        let clock = Instant::now();
        let shapes = self.draw_shapes(&mut rng)?;
        times.outlines = clock.elapsed();
        let added_layers = dist::int(&mut rng, recipe.added_layers.min, recipe.added_layers.max);

        let clock = Instant::now();
        let pick = dist::index(&mut rng, images.len());
        let mut scratch = SCRATCH.take();
        let first =
            draw_layer(&mut rng, recipe, size, &images[pick]).project([full_rect(size); 2], recipe, &mut scratch);
        times.flows += clock.elapsed();
        let mut flows = vec![first.draw.clone()];
        let mut depth_offsets = Vec::new();
        let mut added = Vec::new();
        let mut mask_buffers = MASK_BUFFERS.take();
        for id in 1..=added_layers {
            let clock = Instant::now();
            let pick_image = dist::index(&mut rng, images.len());
            let drawn = draw_layer(&mut rng, recipe, size, &images[pick_image]);
            times.flows += clock.elapsed();
            let clock = Instant::now();
            let pick = dist::index(&mut rng, shapes.len());
            let buffer = mask_buffers.pop().unwrap_or_default();
            let mask_t = shapes[pick].place(&mut rng, recipe, size, buffer);
            times.outlines += clock.elapsed();
            // The projections come after the mask is placed (they draw nothing), so that they
            // are computed only where the layer's masks can be non-zero.
            let clock = Instant::now();
            let need = drawn.reach(mask_t.bounds, &recipe.hole_fill);
            let layer = drawn.project(need, recipe, &mut scratch);
            times.flows += clock.elapsed();
            let offset = dist::int(&mut rng, 0, recipe.depth_offset_max);
            let clock = Instant::now();
            let depth_shift = depth_runs[pick_image].window_max(&layer.window) + offset as f32;
            times.merge += clock.elapsed();
            flows.push(layer.draw.clone());
            depth_offsets.push(offset);
            added.push(Added { layer, id: id as u16, mask_t, depth_shift });
        }
        SCRATCH.set(scratch);
        let result = finish(&first, &added, Report { added_layers, flows, depth_offsets, times });
        mask_buffers.extend(added.into_iter().map(|layer| layer.mask_t.cleared(size)));
        MASK_BUFFERS.set(mask_buffers);
        drop(first);
        if let Textures::Procedural = self.textures {
            TEXTURE_BUFFERS.set(images.into_iter().map(|image| image.data).collect());
        }
        Ok(result)
    }

    /// The sample's pool of static images, each at least a quarter larger than the output in
    /// both directions (procedural) or the source frame (data set), so layers take random crops;
    /// with the [`DepthRuns`] of each for windows of the output's width.
    fn draw_images(&self, rng: &mut SampleRng) -> anyhow::Result<(Vec<Appearance>, Vec<DepthRuns>)> {
        let (n, run_width) = (self.recipe.textures_per_sample as usize, self.size.w);
        match &self.textures {
            Textures::Procedural => {
                let pool = Size { w: self.size.w + self.size.w / 4, h: self.size.h + self.size.h / 4 };
                let mut buffers = TEXTURE_BUFFERS.take();
                let mut draw = || {
                    // The runs take each row as it is painted, while it is in cache.
                    let mut runs = DepthRunsBuilder::new(pool, run_width);
                    let image = procedural::texture_in(rng, pool, buffers.pop().unwrap_or_default(), |row| {
                        runs.add_row(row.chunks_exact(PLANES_WITHOUT_NORMALS).map(|pixel| pixel[DEPTH]))
                    });
                    (image, runs.finish())
                };
                Ok((0..n).map(|_| draw()).unzip())
            }
            Textures::Dataset(dataset) => {
                let mut draw = || -> anyhow::Result<(Appearance, DepthRuns)> {
                    let image = dataset.load(
                        dist::index(rng, dataset.frames.len()),
                        self.size,
                        self.recipe.environment_depth,
                    )?;
                    let runs = DepthRuns::new(&image, run_width);
                    Ok((image, runs))
                };
                let pairs = (0..n).map(|_| draw()).collect::<anyhow::Result<Vec<_>>>()?;
                Ok(pairs.into_iter().unzip())
            }
        }
    }

    /// The sample's pool of outlines.
    fn draw_shapes(&self, rng: &mut SampleRng) -> anyhow::Result<Vec<Shape>> {
        let n = self.recipe.outlines_per_sample as usize;
        match &self.outlines {
            Outlines::Procedural => Ok((0..n).map(|_| outline::procedural(rng)).collect()),
            Outlines::Coco { coco, .. } => {
                (0..n).map(|_| coco.annotations[dist::index(rng, coco.annotations.len())].shape()).collect()
            }
        }
    }
}
