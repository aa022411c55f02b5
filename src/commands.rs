//! The work behind each CLI command, as library functions the binary calls and prints.

use std::path::{Path, PathBuf};

use anyhow::{bail, Context, Result};

use crate::frame::WriteStats;
use crate::render::{Backend, ColorPass, PassSeconds, Request};
use crate::scene::{self, Scene};

/// A `WxH` resolution argument, through the one parser every command shares
/// ([`quintet_flowgen::grid::parse_resolution`]).
pub fn parse_resolution(text: &str) -> Result<(u32, u32), String> {
    quintet_flowgen::grid::parse_resolution(text, "320x195")
}

/// Options of `quintet render`.
#[derive(Debug, Clone)]
pub struct RenderOptions {
    pub scene: PathBuf,
    pub out: PathBuf,
    pub resolution: Option<(u32, u32)>,
    pub spp: Option<u32>,
    pub seed: u32,
    pub backend: Backend,
}

/// What `quintet render` did.
#[derive(Debug, Clone)]
pub struct RenderReport {
    pub scene: Scene,
    /// How the renderer ran: Mitsuba's variant or Cycles' device, and why.
    pub configuration: String,
    pub configuration_note: String,
    pub approximations: Vec<String>,
    pub spp: u32,
    pub color_seconds: PassSeconds,
    pub auxiliary_seconds: PassSeconds,
    pub stats: WriteStats,
    pub exr: PathBuf,
    pub png: PathBuf,
}

/// Loads a scene and applies the command line's resolution.
pub fn load_scene(path: &Path, resolution: Option<(u32, u32)>) -> Result<Scene> {
    let mut scene = scene::load(path)?;
    if let Some(resolution) = resolution {
        scene.camera.resolution = resolution;
    }
    Ok(scene)
}

/// Renders a scene's own camera into `out/frame.exr` (contract channels, no flows) and
/// `out/frame.png`, colour and auxiliary buffers as separate passes so each is timed.
pub fn render(options: &RenderOptions, progress: impl Fn(&str)) -> Result<RenderReport> {
    let scene = load_scene(&options.scene, options.resolution)?;
    let spp = options.spp.unwrap_or(scene.render.spp);
    if spp == 0 {
        bail!("--spp must be at least 1");
    }
    progress(&format!("starting the {} worker", options.backend.name()));
    let mut renderer = options.backend.start()?;
    let approximations = options.backend.approximations(&scene);
    let (configuration, configuration_note) = renderer.configuration();
    let (w, h) = scene.camera.resolution;
    progress(&format!("rendering colour, {w}×{h} at {spp} spp ({configuration})"));
    let color = renderer.render(
        &scene,
        Request { color: Some(ColorPass { spp, seed: options.seed }), auxiliary: false, ..Request::default() },
    )?;
    progress("computing the auxiliary buffers");
    let auxiliary = renderer.render(&scene, Request { color: None, auxiliary: true, ..Request::default() })?;
    let mut frame = auxiliary.buffers;
    frame.color = color.buffers.color;
    std::fs::create_dir_all(&options.out).with_context(|| format!("cannot create {}", options.out.display()))?;
    let exr = options.out.join("frame.exr");
    let png = options.out.join("frame.png");
    let stats = frame.write_exr(&exr)?;
    frame.write_png(&png)?;
    Ok(RenderReport {
        configuration,
        configuration_note,
        scene,
        approximations,
        spp,
        color_seconds: color.seconds,
        auxiliary_seconds: auxiliary.seconds,
        stats,
        exr,
        png,
    })
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn resolutions_parse_or_explain() {
        assert_eq!(parse_resolution("320x195"), Ok((320, 195)));
        assert_eq!(parse_resolution("1×1"), Ok((1, 1)));
        assert!(parse_resolution("320").unwrap_err().contains("WIDTHxHEIGHT"));
        assert!(parse_resolution("0x5").is_err());
    }
}
