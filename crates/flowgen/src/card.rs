//! `flowset.json`: the data set's card — the recipe as resolved, seed, resolution, channels,
//! sources, and which index ranges the directory holds.

use crate::channels::layout;
use crate::generator::{Generator, Outlines, Textures};
use crate::recipe::Recipe;
use anyhow::{bail, Context};
use quintet_contract::{FLOWSET_FORMAT, FLOWSET_VERSION};
use serde::{Deserialize, Serialize};
use std::path::Path;

/// The card's contents.
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize)]
pub struct Card {
    pub format: String,
    pub version: u32,
    pub seed: u64,
    pub resolution: [usize; 2],
    pub recipe: Recipe,
    pub channels: Vec<ChannelEntry>,
    pub sources: Sources,
    /// Half-open index ranges `[start, end)` generated into this directory, sorted, disjoint.
    pub ranges: Vec<[u64; 2]>,
    /// Number of indices covered by `ranges`.
    pub count: u64,
}

/// A channel of the sample files.
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize)]
pub struct ChannelEntry {
    pub name: String,
    #[serde(rename = "type")]
    pub storage: String,
}

/// The static images and outlines the samples are drawn from.
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize)]
pub struct Sources {
    /// `"procedural"` or the `--source` data set directory.
    pub textures: String,
    /// Source frames (relative to `textures`) in draw order; empty when procedural.
    pub texture_frames: Vec<String>,
    /// `"procedural"` or the `--coco` instances file.
    pub outlines: String,
    /// Usable COCO annotations; 0 when procedural.
    pub outline_annotations: usize,
}

impl Card {
    /// The card of `generator` covering `[start, end)`.
    pub fn new(generator: &Generator, start: u64, end: u64) -> Card {
        let (textures, texture_frames) = match &generator.textures {
            Textures::Procedural => ("procedural".to_string(), Vec::new()),
            Textures::Dataset(d) => {
                (d.root.display().to_string(), d.frames.iter().map(|f| f.display().to_string()).collect())
            }
        };
        let (outlines, outline_annotations) = match &generator.outlines {
            Outlines::Procedural => ("procedural".to_string(), 0),
            Outlines::Coco { path, coco } => (path.display().to_string(), coco.annotations.len()),
        };
        let channels = layout(generator.has_normals())
            .into_iter()
            .map(|(name, storage)| ChannelEntry { name, storage: storage.pixel_type().name().into() })
            .collect();
        let mut card = Card {
            format: FLOWSET_FORMAT.into(),
            version: FLOWSET_VERSION,
            seed: generator.seed,
            resolution: [generator.size.w, generator.size.h],
            recipe: generator.recipe.clone(),
            channels,
            sources: Sources { textures, texture_frames, outlines, outline_annotations },
            ranges: Vec::new(),
            count: 0,
        };
        card.add_range(start, end);
        card
    }

    /// Merges `[start, end)` into the covered ranges.
    fn add_range(&mut self, start: u64, end: u64) {
        if start < end {
            self.ranges.push([start, end]);
        }
        self.ranges.sort();
        let mut merged: Vec<[u64; 2]> = Vec::new();
        for r in self.ranges.drain(..) {
            match merged.last_mut() {
                Some(last) if r[0] <= last[1] => last[1] = last[1].max(r[1]),
                _ => merged.push(r),
            }
        }
        self.count = merged.iter().map(|r| r[1] - r[0]).sum();
        self.ranges = merged;
    }

    /// Writes the card to `dir/flowset.json`, merging the ranges of a card already there, which
    /// must describe the same data set (same everything but the ranges).
    pub fn write_merged(mut self, dir: &Path) -> anyhow::Result<()> {
        let path = dir.join("flowset.json");
        if path.exists() {
            let text = std::fs::read_to_string(&path).with_context(|| format!("cannot read {}", path.display()))?;
            let old: Card = serde_json::from_str(&text)
                .with_context(|| format!("{} is not a flowgen card; use another --out", path.display()))?;
            let same = Card { ranges: Vec::new(), count: 0, ..old.clone() }
                == Card { ranges: Vec::new(), count: 0, ..self.clone() };
            if !same {
                bail!(
                    "{} describes a different data set (seed, resolution, recipe or sources differ); \
                     use another --out, or the same options as before to resume",
                    path.display()
                );
            }
            for r in old.ranges {
                self.add_range(r[0], r[1]);
            }
        }
        let text = serde_json::to_string_pretty(&self)? + "\n";
        crate::files::write_atomic(&path, text.as_bytes())
    }
}
