//! The CPU stage of a rendered variant: the post-render filters (non-finite colour, black
//! frames, too much environment, too little motion) and the exact flows between every pair of
//! frames ([`crate::motion`]), after which the sample is packaged (or its rejection written).
//! It runs off the renderer workers, overlapped with the next variants' rendering. The
//! filters and flows ([`filter_and_flow`]) are apart from the packaging, in memory, for
//! [`super::make_variant`].

use std::time::Instant;

use anyhow::Result;

use quintet_contract::records::SELF_CHECK_REASON;
use quintet_contract::NO_ID;

use super::packaging::{stage_sample, write_rejection};
use super::pool::Corruption;
use super::render::RenderedVariant;
use super::{self_check, Shared};
use crate::frame::FlowBuffer;
use crate::motion::{self, CameraModel, FrameGeometry};
use crate::recipe::Recipe;
use crate::variant::Rejection;

/// Where a finished variant went.
pub(super) enum Outcome {
    Accepted,
    Rejected(&'static str),
}

/// A variant that passed every filter, ready to package: its frames carry their flows to
/// every other frame and their cameras.
pub struct FilteredVariant {
    pub rendered: RenderedVariant,
    /// Each frame's camera, at the recipe's resolution.
    pub cameras: Vec<CameraModel>,
    /// Each frame's fraction of environment pixels.
    pub environment: Vec<f64>,
    /// The largest finite flow between any two frames, in pixels.
    pub max_flow: f32,
}

/// The CPU side of a rendered variant: the sample on disk (or its rejection), after
/// [`filter_and_flow`] and the [`self_check`] of the files as written, which a sample must
/// pass to be moved into place.
pub(super) fn finish(shared: &Shared, rendered: RenderedVariant) -> Result<Outcome> {
    let planned = rendered.planned.clone();
    let mut filtered = match filter_and_flow(&shared.recipe, rendered)? {
        Ok(filtered) => filtered,
        Err(rejection) => {
            write_rejection(shared, &planned, &rejection)?;
            return Ok(Outcome::Rejected(rejection.reason));
        }
    };
    let corruption = shared.corruptions.iter().find(|(id, _)| *id == planned.id).map(|(_, c)| *c);
    if corruption == Some(Corruption::Depth) {
        let frame = &mut filtered.rendered.frames[CORRUPTED_FRAME];
        frame.depth.iter_mut().flatten().for_each(|z| *z *= 1.01);
    }
    let mut staged = stage_sample(shared, &filtered)?;
    if corruption == Some(Corruption::File) {
        let path = staged.dir.join(quintet_contract::frame_file(CORRUPTED_FRAME));
        let mut bytes = std::fs::read(&path)?;
        let middle = bytes.len() / 2;
        bytes[middle] ^= 0xff;
        std::fs::write(&path, bytes)?;
    }
    let start = Instant::now();
    let check = self_check::check_sample(&staged.dir, &filtered.rendered.variant);
    shared.self_check_time.lock().expect("timing lock").add(start.elapsed().as_secs_f64());
    if check.passed {
        staged.record.self_check = Some(check);
        staged.commit()?;
        return Ok(Outcome::Accepted);
    }
    staged.discard()?;
    let rejection = Rejection { reason: SELF_CHECK_REASON, details: check.failures.join("; ") };
    write_rejection(shared, &planned, &rejection)?;
    Ok(Outcome::Rejected(rejection.reason))
}

/// The frame an injected [`Corruption`] spoils.
const CORRUPTED_FRAME: usize = 2;

/// The post-render filters and the flows between every pair of frames, in memory, with their
/// `reliable` masks ([`fill_reliable`]) once the variant passes. `Ok(Err(_))` is a rejection.
pub fn filter_and_flow(recipe: &Recipe, mut rendered: RenderedVariant) -> Result<Result<FilteredVariant, Rejection>> {
    let reject = |reason: &'static str, details: String| Ok(Err(Rejection { reason, details }));
    if rendered.non_finite_pixels > 0 {
        return reject("non_finite_color", format!("{} pixels had NaN or infinite colour", rendered.non_finite_pixels));
    }
    if let Some((k, luminance)) = rendered
        .frames
        .iter()
        .map(|f| f.color.as_deref().map_or(0.0, mean_luminance))
        .enumerate()
        .find(|(_, l)| *l < recipe.filters.min_mean_luminance)
    {
        return reject(
            "black_frame",
            format!(
                "frame {k} has mean luminance {luminance:.3e} (filters.min_mean_luminance {:e})",
                recipe.filters.min_mean_luminance
            ),
        );
    }
    let (w, h) = (recipe.resolution[0], recipe.resolution[1]);
    let cameras: Vec<CameraModel> = rendered
        .variant
        .frames
        .iter()
        .map(|f| CameraModel::look_at(f.camera.position, f.camera.look_at, f.camera.up, f.camera.fov_x_deg, w, h))
        .collect::<Result<_>>()?;
    let environment: Vec<f64> = rendered
        .frames
        .iter()
        .map(|f| {
            f.id.as_ref().map_or(0.0, |id| id.iter().filter(|&&i| i == NO_ID).count() as f64 / id.len().max(1) as f64)
        })
        .collect();
    if let Some(&worst) = environment.iter().max_by(|a, b| a.total_cmp(b)) {
        if worst > recipe.filters.max_environment_fraction {
            return reject(
                "mostly_environment",
                format!("a frame sees the environment in {:.1}% of its pixels", worst * 100.0),
            );
        }
    }
    let geometry = |i: usize| FrameGeometry {
        camera: cameras[i],
        depth: rendered.frames[i].depth.as_deref().expect("auxiliary buffers were rendered"),
        id: rendered.frames[i].id.as_deref().expect("auxiliary buffers were rendered"),
        object_to_world: &rendered.variant.frames[i].object_to_world,
    };
    let count = rendered.frames.len();
    let mut flows: Vec<Vec<FlowBuffer>> = Vec::with_capacity(count);
    let mut max_flow = 0.0f32;
    for k in 0..count {
        let mut to_others = Vec::with_capacity(count - 1);
        for j in (0..count).filter(|&j| j != k) {
            let flow = motion::flow(&geometry(k), &geometry(j))?;
            max_flow = flow.xy.iter().map(|f| f[0].hypot(f[1])).filter(|m| m.is_finite()).fold(max_flow, f32::max);
            to_others.push(FlowBuffer { to: j as u32, xy: flow.xy, visible: flow.visible, reliable: None });
        }
        flows.push(to_others);
    }
    let last = rendered.frames.len() - 1;
    let end_to_end = flows[0].iter().find(|f| f.to as usize == last).expect("flow to the last frame");
    let motion = end_to_end
        .xy
        .iter()
        .zip(&end_to_end.visible)
        .filter(|(_, &v)| v > 0.5)
        .map(|(f, _)| f[0].hypot(f[1]))
        .fold(0.0f32, f32::max);
    if f64::from(motion) < recipe.filters.min_motion_px {
        return reject(
            "no_motion",
            format!("the largest visible motion from the first to the last frame is {motion:.3} px"),
        );
    }
    fill_reliable(&rendered, &geometry, &mut flows)?;
    for ((frame, flows), camera) in rendered.frames.iter_mut().zip(flows).zip(&cameras) {
        frame.flows = flows;
        frame.camera = Some(camera.frame_camera());
    }
    Ok(Ok(FilteredVariant { rendered, cameras, environment, max_flow }))
}

/// Fills every flow's `reliable` mask ([`motion::VariantLight::reliable`], one variant light
/// over every frame's scene). A frame rendered without the `surface_class` buffer leaves the
/// variant's masks `None` (the channel is not written): without the class nothing can be
/// called reliable, and the contract lets readers do without the channel.
fn fill_reliable<'a>(
    rendered: &'a RenderedVariant,
    geometry: &impl Fn(usize) -> FrameGeometry<'a>,
    flows: &mut [Vec<FlowBuffer>],
) -> Result<()> {
    let (Some(normals), Some(classes)) = (
        rendered.frames.iter().map(|f| f.normal.as_deref()).collect::<Option<Vec<_>>>(),
        rendered.frames.iter().map(|f| f.surface_class.as_deref()).collect::<Option<Vec<_>>>(),
    ) else {
        return Ok(());
    };
    let scenes: Vec<_> = (0..rendered.frames.len()).map(|k| rendered.variant.frame_scene(k)).collect();
    let light = motion::VariantLight::new(&scenes)?;
    for (k, to_others) in flows.iter_mut().enumerate() {
        let frame = motion::ShadedFrame { geometry: geometry(k), normal: normals[k], surface_class: classes[k] };
        let to: Vec<usize> = to_others.iter().map(|f| f.to as usize).collect();
        for (flow, mask) in to_others.iter_mut().zip(light.reliable(k, &frame, &to)?) {
            flow.reliable = Some(mask);
        }
    }
    Ok(())
}

/// Rec. 709 luminance of linear RGB, averaged over the image.
fn mean_luminance(color: &[[f32; 3]]) -> f64 {
    let sum: f64 =
        color.iter().map(|[r, g, b]| 0.2126 * f64::from(*r) + 0.7152 * f64::from(*g) + 0.0722 * f64::from(*b)).sum();
    sum / color.len().max(1) as f64
}
