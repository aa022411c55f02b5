//! `quintet export`: a generated dataset in the layout another tool reads. Each format is a
//! module of its own behind [`Format`], the command's `--format`; every one reads the dataset
//! through [`source`], which checks each file against the sha256 its sample.json records.

pub mod flow;
pub mod source;
pub mod webdataset;

use std::path::PathBuf;

use anyhow::Result;

/// The layouts `quintet export` writes.
#[derive(Debug, Clone, Copy, PartialEq, Eq, clap::ValueEnum)]
pub enum Format {
    /// Tar shards, one set per split, for the `webdataset` package and `quintet.shards`: a key
    /// per sample holding its sample.json and EXR frames unchanged.
    Webdataset,
    /// Middlebury `.flo` files (float32, `PIEH`), one per sample and frame pair.
    Flo,
    /// KITTI 2015 flow PNGs (16-bit RGB: u·64 + 2¹⁵, v·64 + 2¹⁵, valid), one per sample and pair.
    Kitti,
    /// Colour PFM files (float32 u, v, 0; rows from the bottom), one per sample and pair.
    Pfm,
}

/// Options of `quintet export`.
#[derive(Debug, Clone)]
pub struct ExportOptions {
    /// The dataset folder (finalized: manifest.jsonl and dataset.json).
    pub dataset: PathBuf,
    /// The export's folder.
    pub out: PathBuf,
    pub format: Format,
    /// Where a shard ends (`webdataset`).
    pub shard_limits: webdataset::ShardLimits,
    /// The frame pairs K:J whose flow to write (`flo`, `kitti`, `pfm`); `None`: every flow each
    /// sample carries.
    pub pairs: Option<Vec<flow::Pair>>,
}

/// Exports the dataset; `progress` gets a line per file written. Returns the summary to print.
pub fn export(options: &ExportOptions, progress: &mut dyn FnMut(&str)) -> Result<String> {
    let format = match options.format {
        Format::Webdataset => {
            if options.pairs.is_some() {
                anyhow::bail!("--pairs is for --format flo, kitti or pfm; webdataset shards carry every frame whole");
            }
            return webdataset::export(&options.dataset, &options.out, options.shard_limits, progress);
        }
        Format::Flo => flow::FlowFormat::Flo,
        Format::Kitti => flow::FlowFormat::Kitti,
        Format::Pfm => flow::FlowFormat::Pfm,
    };
    flow::export(&options.dataset, &options.out, format, options.pairs.as_deref(), progress)
}
