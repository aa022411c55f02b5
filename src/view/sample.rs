//! One sample's page, `GALLERY/samples/<id>/index.html`, and its pictures beside it: the five
//! frames' colour, albedo, normal, depth and id; every flow `flow_to_J` of every frame as a
//! 5 × 5 matrix (row: from frame K, column: to frame J) with the colour wheel and magnitude
//! scale of the sample's largest flow; the same matrix of visibility masks; and, when an eval
//! report covers the sample, its scores and picture. Also the grid's thumbnail (`thumb.png`).

use std::path::Path;

use anyhow::{Context, Result};
use serde_json::Value;

use quintet_contract::channels::quintuplet as channels;
use quintet_contract::{ManifestEntry, SampleRecord, FRAME_COUNT};

use super::html::{self, cell, escape, number};
use super::images::{self, Frames, Kind};
use super::state::SampleSummary;

/// What a sample page is made of.
pub struct SampleInput<'a> {
    pub entry: &'a ManifestEntry,
    /// Its `sample.json`.
    pub meta: &'a SampleRecord,
    /// `DATASET/samples/<id>`.
    pub dir: &'a Path,
    /// Its entry of the eval report's `per_sample`, and the report's picture of it.
    pub eval: Option<(&'a Value, Option<&'a Path>)>,
}

/// The overview's summary of a sample, from its `sample.json`.
pub fn summary(meta: &SampleRecord) -> SampleSummary {
    let finite = |v: &f64| v.is_finite();
    SampleSummary {
        seconds_per_frame: meta.render.seconds_per_frame.iter().copied().filter(finite).collect(),
        resolution: meta.resolution,
        max_flow_px: Some(meta.stats.max_flow_px).filter(finite).unwrap_or(0.0),
    }
}

/// A picture written into the page's folder, or none where the frame lacks the channel.
struct Picture {
    file: String,
    width: u32,
    height: u32,
}

fn put(out: &Path, file: String, image: Option<image::RgbImage>, kind: Kind) -> Result<Option<Picture>> {
    let Some(image) = image else { return Ok(None) };
    let image = images::shrink(image, images::MAX_WIDTH, kind);
    images::save(&image, &out.join(&file))?;
    Ok(Some(Picture { file, width: image.width(), height: image.height() }))
}

fn img(picture: &Option<Picture>, alt: &str) -> String {
    match picture {
        Some(p) => format!(
            "<a href=\"{}\"><img src=\"{}\" width=\"{}\" height=\"{}\" alt=\"{}\" title=\"{}\"></a>",
            p.file,
            p.file,
            p.width,
            p.height,
            escape(alt),
            escape(alt)
        ),
        None => "<span class=\"muted\">not in the file</span>".to_owned(),
    }
}

/// Writes the sample's page, pictures and thumbnail into `out` (created if needed).
pub fn write(input: &SampleInput, out: &Path) -> Result<()> {
    std::fs::create_dir_all(out).with_context(|| format!("cannot create {}", out.display()))?;
    let id = &input.entry.id;
    let frames = Frames::read(input.dir, FRAME_COUNT).with_context(|| format!("sample {id}"))?;
    let n = frames.frames.len();
    let largest = frames.largest_flow();
    let range = frames.depth_range();

    let mut rows: Vec<(&str, Vec<Option<Picture>>)> = Vec::new();
    let mut colour = Vec::new();
    let (mut albedo, mut normal, mut depth, mut ids) = (Vec::new(), Vec::new(), Vec::new(), Vec::new());
    for (k, frame) in frames.frames.iter().enumerate() {
        colour.push(put(out, format!("colour_{k}.png"), images::colour(frame, channels::COLOR.names), Kind::Colour)?);
        albedo.push(put(out, format!("albedo_{k}.png"), images::colour(frame, channels::ALBEDO.names), Kind::Colour)?);
        normal.push(put(out, format!("normal_{k}.png"), images::normal(frame), Kind::Buffer)?);
        depth.push(put(out, format!("depth_{k}.png"), images::depth(frame, range), Kind::Buffer)?);
        ids.push(put(out, format!("id_{k}.png"), images::ids(frame), Kind::Buffer)?);
    }
    let middle = &frames.frames[n / 2];
    if let Some(thumb) = images::colour(middle, channels::COLOR.names) {
        images::save(&images::shrink(thumb, images::THUMB_WIDTH, Kind::Colour), &out.join("thumb.png"))?;
    }
    rows.push(("colour", colour));
    rows.push(("albedo", albedo));
    rows.push(("normal", normal));
    rows.push(("depth", depth));
    rows.push(("id", ids));

    let mut flows: Vec<Vec<Option<Picture>>> = Vec::new();
    let mut visible: Vec<Vec<Option<Picture>>> = Vec::new();
    for (k, frame) in frames.frames.iter().enumerate() {
        let (mut flow_row, mut visible_row) = (Vec::new(), Vec::new());
        for j in 0..n {
            if j == k {
                flow_row.push(None);
                visible_row.push(None);
                continue;
            }
            flow_row.push(put(out, format!("flow_{k}_to_{j}.png"), images::flow(frame, j, largest), Kind::Buffer)?);
            visible_row.push(put(out, format!("visible_{k}_to_{j}.png"), images::visibility(frame, j), Kind::Buffer)?);
        }
        flows.push(flow_row);
        visible.push(visible_row);
    }
    // The eval picture, copied, and the width it is shown at (small pictures doubled).
    let eval_picture = match input.eval {
        Some((_, Some(picture))) => {
            let target = out.join("eval.png");
            let bytes = std::fs::read(picture).with_context(|| format!("cannot read {}", picture.display()))?;
            crate::package::write_atomic(&target, &bytes)?;
            let (width, _) =
                image::image_dimensions(&target).with_context(|| format!("{} is not a picture", picture.display()))?;
            Some((width * 2).min(1200))
        }
        _ => None,
    };

    let body = page_body(input, &rows, &flows, &visible, largest, range, eval_picture);
    crate::package::write_atomic(&out.join("index.html"), html::page(id, "../../", &body).as_bytes())
}

fn frame_header(meta: &SampleRecord, n: usize) -> Vec<String> {
    (0..n)
        .map(|k| match meta.frames.get(k).map(|f| f.time) {
            Some(t) => format!("frame {k} (t = {})", number(t, 3)),
            None => format!("frame {k}"),
        })
        .collect()
}

fn matrix(kind: &str, pictures: &[Vec<Option<Picture>>]) -> String {
    let n = pictures.len();
    let mut html = String::from("<table class=\"pix\"><tr><th></th>");
    for j in 0..n {
        html.push_str(&format!("<th>to frame {j}</th>"));
    }
    html.push_str("</tr>");
    for (k, row) in pictures.iter().enumerate() {
        html.push_str(&format!("<tr><th>from frame {k}</th>"));
        for (j, picture) in row.iter().enumerate() {
            if j == k {
                html.push_str("<td></td>");
            } else {
                html.push_str(&format!("<td>{}</td>", img(picture, &format!("{kind} from frame {k} to frame {j}"))));
            }
        }
        html.push_str("</tr>");
    }
    html.push_str("</table>\n");
    html
}

fn info(meta: &SampleRecord, entry: &ManifestEntry) -> String {
    let render = &meta.render;
    let stats = &meta.stats;
    let objects = &meta.objects;
    let moving: Vec<String> = objects.iter().filter(|o| o.moving).map(|o| escape(&o.name)).collect();
    let seconds: Vec<String> = render.seconds_per_frame.iter().map(|&s| number(s, 2)).collect();
    let row = |name: &str, value: String| vec![escape(name), value];
    let rows = vec![
        row("scene", escape(&entry.scene)),
        row("split", escape(&entry.split)),
        row("variant", entry.variant.to_string()),
        row("camera path", escape(&entry.camera_path)),
        row("seed", meta.seed.to_string()),
        row("resolution", format!("{} × {}", meta.resolution[0], meta.resolution[1])),
        row(
            "renderer",
            format!("{} {} ({})", escape(&render.backend), escape(&render.backend_version), escape(&render.variant)),
        ),
        row("spp", render.spp.to_string()),
        row("denoiser", render.denoiser.as_deref().map_or_else(|| "–".to_owned(), escape)),
        row("seconds per frame", seconds.join(", ")),
        row("clamped pixels", stats.clamped_pixels.to_string()),
        row("environment fraction", number(stats.environment_fraction, 4)),
        row("largest flow (px)", number(stats.max_flow_px, 4)),
        row("objects", format!("{} ({} moving: {})", objects.len(), moving.len(), moving.join(", "))),
    ];
    html::table(&["", ""], &rows)
}

fn eval_section(entry: &Value, picture: Option<u32>) -> String {
    let mut html = String::from("<h2 id=\"eval\">Eval</h2>\n");
    html.push_str("<p>Means over the evaluated frames:</p>\n");
    html.push_str(&html::methods_table(&entry["methods"]));
    let mut frame_rows = Vec::new();
    for frame in entry["frames"].as_array().into_iter().flatten() {
        for (name, v) in frame["methods"].as_object().into_iter().flatten() {
            let mut row = vec![cell(&frame["frame"]), escape(name)];
            row.extend(["psnr", "ssim", "flip", "smape"].iter().map(|m| cell(&v[m])));
            frame_rows.push(row);
        }
    }
    if !frame_rows.is_empty() {
        html.push_str(&html::table(&["frame", "method", "psnr", "ssim", "flip", "smape"], &frame_rows));
    }
    if let Some(width) = picture {
        html.push_str(&format!(
            "<p>The eval picture: the key frames on top; then for each interpolated frame the rendered reference, \
             and for each method (in the table's order) its result and its error (|difference| × 4).</p>\n\
             <a href=\"eval.png\"><img src=\"eval.png\" alt=\"eval picture\" \
             style=\"width:{width}px;max-width:100%;image-rendering:pixelated\"></a>\n"
        ));
    }
    html
}

#[allow(clippy::too_many_arguments)]
fn page_body(
    input: &SampleInput,
    rows: &[(&str, Vec<Option<Picture>>)],
    flows: &[Vec<Option<Picture>>],
    visible: &[Vec<Option<Picture>>],
    largest: f32,
    range: Option<images::DepthRange>,
    eval_picture: Option<u32>,
) -> String {
    let meta = input.meta;
    let entry = input.entry;
    let n = flows.len();
    let mut body = format!(
        "<p><a href=\"../../index.html\">← overview</a></p>\n<h1>{}</h1>\n{}",
        escape(&entry.id),
        info(meta, entry)
    );
    body.push_str("<h2 id=\"frames\">Frames</h2>\n<table class=\"pix\"><tr><th></th>");
    for h in frame_header(meta, n) {
        body.push_str(&format!("<th>{}</th>", escape(&h)));
    }
    body.push_str("</tr>");
    for (name, pictures) in rows {
        body.push_str(&format!("<tr><th>{name}</th>"));
        for (k, picture) in pictures.iter().enumerate() {
            body.push_str(&format!("<td>{}</td>", img(picture, &format!("{name}, frame {k}"))));
        }
        body.push_str("</tr>");
    }
    body.push_str("</table>\n");
    let depth_note = match range {
        Some(r) => format!(
            "bright = near (z = {}), dark = far (z = {}), blue = no surface",
            number(r.near as f64, 3),
            number(r.far as f64, 3)
        ),
        None => "no pixel sees a surface".to_owned(),
    };
    body.push_str(&format!(
        "<p class=\"muted\">Colour and albedo: linear, clamped to [0, 1], sRGB curve (the preview's). \
         Normal: world space, (n + 1) / 2 as RGB. Depth: {depth_note}. Id: a fixed colour per primitive, black = none. \
         Pictures wider than {} px are shrunk (colour filtered, buffers nearest pixel).</p>\n",
        images::MAX_WIDTH
    ));
    body.push_str(&format!(
        "<h2 id=\"flow\">Flow</h2>\n<div class=\"legend\"><div><img src=\"../../flow-wheel.png\" width=\"{w}\" height=\"{w}\" \
         alt=\"flow colour wheel\"><br>direction and length (x right, y down);<br>the edge is {l} px</div>\
         <div><img src=\"../../flow-scale.png\" width=\"{sw}\" height=\"{sh}\" alt=\"flow magnitude scale\"><br>\
         <span style=\"float:left\">0 px</span><span style=\"float:right\">{l} px</span><br>\
         flow pointing right, by length</div></div>\n\
         <p class=\"muted\">flow_to_J of frame K: where each pixel's surface point moves from frame K to frame J, \
         coloured by <code>quintet::package::flow_colour</code> with the sample's largest flow ({l} px).</p>\n{}",
        matrix("flow", flows),
        w = images::WHEEL_SIZE,
        sw = images::SCALE_SIZE.0,
        sh = images::SCALE_SIZE.1,
        l = number(largest as f64, 2),
    ));
    body.push_str(&format!(
        "<h2 id=\"visibility\">Visibility</h2>\n<p class=\"muted\">flow_to_J.V of frame K: white where the point is inside frame J and \
         not occluded there, dark red where not.</p>\n{}",
        matrix("visibility", visible)
    ));
    if let Some((entry, _)) = input.eval {
        body.push_str(&eval_section(entry, eval_picture));
    }
    let messages = &meta.render.renderer_messages;
    if !messages.is_empty() {
        body.push_str("<h2>Renderer messages</h2>\n");
        body.push_str(&html::json_details("messages", &html::to_json(messages)));
    }
    body.push_str("<h2>Randomization</h2>\n");
    body.push_str(&html::json_details("every value drawn for this variant", &meta.randomization));
    body
}
