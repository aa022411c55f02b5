//! The one reader of both products' EXR files (quintuplet frames, flow set sources): a
//! single-part scanline EXR whose channels are looked up by name, with the guards that make
//! any file safe to open (`tests/fuzz_readers.rs`, docs/fuzzing.md): a header promising more
//! pixels than the file can hold and deep data are refused before decoding, and a decoder
//! panic on a malformed file is an error.

use std::collections::BTreeMap;
use std::path::{Path, PathBuf};

use anyhow::{bail, Context, Result};
use exr::prelude::{read, FlatSamples, ReadChannels, ReadLayers};
use half::f16;

/// The samples of one channel, widened for computation.
#[derive(Debug, Clone)]
enum Samples {
    Float(Vec<f32>),
    Uint(Vec<u32>),
}

/// All channels of the first layer of an EXR file, by name.
#[derive(Debug)]
pub struct ExrChannels {
    path: PathBuf,
    width: usize,
    height: usize,
    channels: BTreeMap<String, Samples>,
}

impl ExrChannels {
    /// Reads every channel of the first valid layer of `path`.
    pub fn read(path: &Path) -> Result<Self> {
        check_header(path)?;
        let decode = || {
            read()
                .no_deep_data()
                .largest_resolution_level()
                .all_channels()
                .first_valid_layer()
                .all_attributes()
                .from_file(path)
        };
        // The decoder asserts on some malformed files (a tile of a resolution level that the
        // header does not have); that is one more unreadable file, not a crash.
        let image = std::panic::catch_unwind(std::panic::AssertUnwindSafe(decode))
            .map_err(|panic| {
                let message = panic
                    .downcast_ref::<String>()
                    .cloned()
                    .or_else(|| panic.downcast_ref::<&str>().map(|s| s.to_string()))
                    .unwrap_or_default();
                anyhow::anyhow!("the EXR decoder failed on a malformed file: {message}")
            })
            .and_then(|result| result.map_err(anyhow::Error::from))
            .with_context(|| format!("cannot read EXR file {}", path.display()))?;
        let layer = image.layer_data;
        let size = layer.size;
        let channels = layer
            .channel_data
            .list
            .into_iter()
            .map(|channel| {
                let samples = match channel.sample_data {
                    FlatSamples::F16(v) => Samples::Float(v.into_iter().map(f16::to_f32).collect()),
                    FlatSamples::F32(v) => Samples::Float(v),
                    FlatSamples::U32(v) => Samples::Uint(v),
                };
                (channel.name.to_string(), samples)
            })
            .collect();
        Ok(Self { path: path.to_path_buf(), width: size.width(), height: size.height(), channels })
    }

    /// Width of the data window.
    pub fn width(&self) -> usize {
        self.width
    }

    /// Height of the data window.
    pub fn height(&self) -> usize {
        self.height
    }

    /// True when the file has a channel of this name.
    pub fn has(&self, name: &str) -> bool {
        self.channels.contains_key(name)
    }

    /// A half or float channel as `f32`.
    pub fn float(&self, name: &str) -> Result<&[f32]> {
        match self.channel(name)? {
            Samples::Float(v) => Ok(v),
            Samples::Uint(_) => bail!("{}: channel `{name}` is uint, expected half or float", self.path.display()),
        }
    }

    /// A uint channel.
    pub fn uint(&self, name: &str) -> Result<&[u32]> {
        match self.channel(name)? {
            Samples::Uint(v) => Ok(v),
            Samples::Float(_) => bail!("{}: channel `{name}` is half/float, expected uint", self.path.display()),
        }
    }

    fn channel(&self, name: &str) -> Result<&Samples> {
        self.channels.get(name).with_context(|| {
            let present: Vec<&str> = self.channels.keys().map(String::as_str).collect();
            format!(
                "{}: missing channel `{name}` (the file has: {}); \
                 see the frame data contract for the expected channels",
                self.path.display(),
                present.join(", ")
            )
        })
    }
}

/// No EXR compression packs more than about 1032 bytes of pixels into one byte of file
/// (deflate's limit; RLE, PIZ and B44 pack less), so a header that promises more decoded
/// samples than this many bytes per byte of file, beyond a fixed allowance, is refused before
/// the decoder allocates them.
const DECODED_BYTES_PER_FILE_BYTE: u128 = 2048;
const DECODED_BYTES_ALLOWANCE: u128 = 64 << 20;

/// Refuses deep data and headers whose data windows are larger than the file could hold: the
/// decoder allocates every channel of the data window before it reads a pixel, so a 100-byte
/// file claiming 10⁹ pixels would otherwise allocate gigabytes.
fn check_header(path: &Path) -> Result<()> {
    let context = || format!("cannot read EXR file {}", path.display());
    let file_bytes = std::fs::metadata(path).with_context(context)?.len();
    let meta = exr::meta::MetaData::read_from_file(path, false).with_context(context)?;
    let mut decoded: u128 = 0;
    for header in meta.headers.iter() {
        if header.deep {
            bail!("cannot read EXR file {}: it holds deep data, which quintet does not read", path.display());
        }
        let (width, height) = (header.layer_size.width() as u128, header.layer_size.height() as u128);
        // Every sample is widened to four bytes when read.
        decoded += width * height * 4 * header.channels.list.len() as u128;
    }
    let limit = DECODED_BYTES_ALLOWANCE + DECODED_BYTES_PER_FILE_BYTE * file_bytes as u128;
    if decoded > limit {
        let sizes: Vec<String> = meta
            .headers
            .iter()
            .map(|h| {
                format!(
                    "{} × {} pixels of {} channels",
                    h.layer_size.width(),
                    h.layer_size.height(),
                    h.channels.list.len()
                )
            })
            .collect();
        bail!(
            "cannot read EXR file {}: its header promises {} ({decoded} bytes decoded), more than a file of {file_bytes} \
             bytes can hold",
            path.display(),
            sizes.join(", ")
        );
    }
    Ok(())
}
