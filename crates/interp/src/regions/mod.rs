//! `quintet eval`'s error split by region of the scored frame: by its `surface_class`, and by
//! whether its motion to the frames the methods read carries the colour (`flow_to_J.reliable`).
//!
//! Geometric motion does not carry reflections, refraction or moving shadows, so every
//! classical method is expected to fail there; the split says whether that is where a method's
//! error is. Only the per-pixel measures split: PSNR of the squared error pooled over a
//! region's pixels and the mean absolute error. SSIM and ꟻLIP are windowed and LPIPS and VMAF
//! whole-image, so cutting them to a region would mix in its surroundings; they stay overall.
//! Errors are kept as sums, so frames and samples pool by adding: a region of a few pixels in
//! one frame weighs by its pixels, not as much as a whole frame.

mod report;

use quintet_contract::SurfaceClass;

use crate::image::Image;
use crate::metrics::psnr_of_mse;
use crate::quintuplet::Quintuplet;

pub use report::{markdown, regions_json, summary_json};

/// A set of pixels of a scored frame.
#[derive(Debug, Clone, Copy, PartialEq, Eq)]
pub enum Region {
    /// `flow_to_J.reliable` is 1 for every source frame J.
    Reliable,
    /// `flow_to_J.reliable` is 0 for some source frame J.
    Unreliable,
    /// The first hit is of this class (`surface_class`).
    Class(SurfaceClass),
}

impl Region {
    /// Every region, in the report's order: the two by reliability (which partition the
    /// frame), then the classes by code (which partition it too, but for codes the contract
    /// does not define).
    pub const ALL: [Region; 7] = [
        Region::Reliable,
        Region::Unreliable,
        Region::Class(SurfaceClass::Environment),
        Region::Class(SurfaceClass::Opaque),
        Region::Class(SurfaceClass::Specular),
        Region::Class(SurfaceClass::Transmissive),
        Region::Class(SurfaceClass::Emissive),
    ];

    /// The name in the JSON and the tables.
    pub fn name(self) -> &'static str {
        match self {
            Region::Reliable => "reliable",
            Region::Unreliable => "unreliable",
            Region::Class(class) => class.name(),
        }
    }

    /// The position in [`Region::ALL`].
    fn index(self) -> usize {
        match self {
            Region::Reliable => 0,
            Region::Unreliable => 1,
            Region::Class(class) => 2 + class.code() as usize,
        }
    }
}

/// The regions of each pixel of one scored frame.
#[derive(Debug, Clone)]
pub struct RegionMap {
    /// Per pixel: reliable, and the class (`None` for a code the contract does not define).
    pixels: Vec<(bool, Option<SurfaceClass>)>,
}

impl RegionMap {
    /// The regions of frame `k`: reliable where its `flow_to_J.reliable` is 1 for both
    /// `sources`. `None` when the frame lacks `surface_class` or one of those channels (a
    /// dataset written before them): no split, rather than a wrong one.
    pub fn of(quintuplet: &Quintuplet, k: usize, sources: [usize; 2]) -> Option<Self> {
        let frame = quintuplet.frame(k);
        let classes = frame.surface_class.as_ref()?;
        let [a, b] = sources.map(|j| frame.motion[j].as_ref().and_then(|m| m.reliable.as_ref()));
        let (a, b) = (a?.data(), b?.data());
        let pixels = classes
            .iter()
            .zip(a.iter().zip(b))
            .map(|(&code, (&a, &b))| (a > 0.5 && b > 0.5, SurfaceClass::from_code(code)))
            .collect();
        Some(Self { pixels })
    }
}

/// Squared and absolute error summed over a region's pixels (every channel).
#[derive(Debug, Clone, Copy, Default, PartialEq)]
struct Sum {
    pixels: u64,
    /// Channel values summed (3 per pixel), the denominator of the means.
    values: u64,
    squared: f64,
    absolute: f64,
}

impl Sum {
    fn add(&mut self, other: &Sum) {
        self.pixels += other.pixels;
        self.values += other.values;
        self.squared += other.squared;
        self.absolute += other.absolute;
    }
}

/// One method's error on every region of one or more scored frames.
#[derive(Debug, Clone, Copy, Default, PartialEq)]
pub struct RegionErrors {
    sums: [Sum; Region::ALL.len()],
}

impl RegionErrors {
    /// The error of `test` against `reference` (display-referred, of the map's frame) on
    /// each region of `map`.
    pub fn measure(map: &RegionMap, reference: &Image, test: &Image) -> Self {
        let mut errors = Self::default();
        let channels = reference.channels();
        let pixels = reference.data().chunks_exact(channels).zip(test.data().chunks_exact(channels));
        for (&(reliable, class), (r, t)) in map.pixels.iter().zip(pixels) {
            let mut pixel = Sum { pixels: 1, values: channels as u64, ..Sum::default() };
            for (&r, &t) in r.iter().zip(t) {
                let difference = f64::from(r) - f64::from(t);
                pixel.squared += difference * difference;
                pixel.absolute += difference.abs();
            }
            let by_reliability = if reliable { Region::Reliable } else { Region::Unreliable };
            errors.sums[by_reliability.index()].add(&pixel);
            if let Some(class) = class {
                errors.sums[Region::Class(class).index()].add(&pixel);
            }
        }
        errors
    }

    /// Pools `other` (more frames of the same method) into these.
    pub fn add(&mut self, other: &RegionErrors) {
        self.sums.iter_mut().zip(&other.sums).for_each(|(sum, other)| sum.add(other));
    }

    /// The pixels of `region`.
    pub fn pixels(&self, region: Region) -> u64 {
        self.sums[region.index()].pixels
    }

    /// Every pixel scored: the reliable and the unreliable ones.
    pub fn total_pixels(&self) -> u64 {
        self.pixels(Region::Reliable) + self.pixels(Region::Unreliable)
    }

    /// PSNR of the MSE over `region`'s pixels (`inf` for no error, as for identical images);
    /// `None` for a region with no pixels.
    pub fn psnr(&self, region: Region) -> Option<f64> {
        mean(self.sums[region.index()], |s| s.squared).map(psnr_of_mse)
    }

    /// PSNR over every pixel scored, pooled the same way.
    pub fn total_psnr(&self) -> Option<f64> {
        mean(self.total(), |s| s.squared).map(psnr_of_mse)
    }

    /// Mean absolute error per channel value over `region`; `None` for no pixels.
    pub fn mae(&self, region: Region) -> Option<f64> {
        mean(self.sums[region.index()], |s| s.absolute)
    }

    /// Mean absolute error over every pixel scored.
    pub fn total_mae(&self) -> Option<f64> {
        mean(self.total(), |s| s.absolute)
    }

    /// The share of the squared error over every pixel that lies in `region`; `None` where
    /// there is no error at all.
    pub fn squared_share(&self, region: Region) -> Option<f64> {
        let total = self.total().squared;
        (total > 0.0).then(|| self.sums[region.index()].squared / total)
    }

    fn total(&self) -> Sum {
        let mut total = self.sums[Region::Reliable.index()];
        total.add(&self.sums[Region::Unreliable.index()]);
        total
    }
}

/// `of(sum)` per channel value; `None` for no pixels.
fn mean(sum: Sum, of: fn(&Sum) -> f64) -> Option<f64> {
    (sum.values > 0).then(|| of(&sum) / sum.values as f64)
}

#[cfg(test)]
mod tests {
    use super::*;
    use crate::synthetic::Scene;

    #[test]
    fn regions_partition_the_frame_and_pool_by_adding() {
        let quintuplet = Scene::reflecting_planes(40, 24, 2.0).quintuplet();
        let map = RegionMap::of(&quintuplet, 2, [0, 4]).unwrap();
        let reference = quintuplet.frame(2).color.clone();
        let mut test = reference.clone();
        test.data_mut().iter_mut().for_each(|v| *v += 0.1);
        let once = RegionErrors::measure(&map, &reference, &test);
        assert_eq!(once.total_pixels(), 40 * 24);
        let classes: u64 = SurfaceClass::ALL.iter().map(|&c| once.pixels(Region::Class(c))).sum();
        assert_eq!(classes, 40 * 24);
        assert!(once.pixels(Region::Unreliable) > 0 && once.pixels(Region::Reliable) > 0);
        assert_eq!(once.pixels(Region::Unreliable), once.pixels(Region::Class(SurfaceClass::Specular)));
        // A uniform error of 0.1: 20 dB on every region, and 0.1 absolute.
        for region in [Region::Reliable, Region::Unreliable] {
            assert!((once.psnr(region).unwrap() - 20.0).abs() < 1e-4, "{region:?}");
            assert!((once.mae(region).unwrap() - 0.1).abs() < 1e-6);
        }
        assert_eq!(once.psnr(Region::Class(SurfaceClass::Emissive)), None);
        let mut twice = once;
        twice.add(&once);
        assert_eq!(twice.pixels(Region::Reliable), 2 * once.pixels(Region::Reliable));
        assert!((twice.psnr(Region::Reliable).unwrap() - 20.0).abs() < 1e-4);
        let exact = RegionErrors::measure(&map, &reference, &reference);
        assert_eq!(exact.psnr(Region::Reliable), Some(f64::INFINITY));
        assert_eq!(exact.squared_share(Region::Unreliable), None);
    }

    #[test]
    fn no_split_without_the_channels() {
        let quintuplet = Scene::reflecting_planes(40, 24, 2.0).quintuplet();
        let mut frames = quintuplet.clone().into_frames();
        frames[2].motion[4].as_mut().unwrap().reliable = None;
        let without_reliable = Quintuplet::new(frames).unwrap();
        assert!(RegionMap::of(&without_reliable, 2, [0, 4]).is_none());
        let mut frames = quintuplet.into_frames();
        frames[2].surface_class = None;
        assert!(RegionMap::of(&Quintuplet::new(frames).unwrap(), 2, [0, 4]).is_none());
    }
}
