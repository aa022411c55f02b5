//! `quintet export`: a generated dataset in the layout another tool reads. Each format is a
//! module of its own behind [`Format`], the command's `--format`; every one reads the dataset
//! through [`source`], which checks each file against the sha256 its sample.json records.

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
}

/// Exports the dataset; `progress` gets a line per file written. Returns the summary to print.
pub fn export(options: &ExportOptions, progress: &mut dyn FnMut(&str)) -> Result<String> {
    match options.format {
        Format::Webdataset => webdataset::export(&options.dataset, &options.out, options.shard_limits, progress),
    }
}
