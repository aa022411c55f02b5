//! The split by region as `report.json` and `report.md` show it.

use std::fmt::Write as _;

use serde_json::{json, Value};

use super::{Region, RegionErrors};
use crate::metrics::{psnr_json, psnr_text};

/// A method's (or one frame's) `regions`: `{"all": {"pixels", "psnr", "mae"}, "<region>":
/// {…}}` for every region with pixels; a region without any is left out, never NaN.
pub fn summary_json(errors: &RegionErrors) -> Value {
    let entry = |pixels: u64, psnr: Option<f64>, mae: Option<f64>| json!({"pixels": pixels, "psnr": psnr.map(psnr_json), "mae": mae});
    let mut map = serde_json::Map::new();
    if errors.total_pixels() > 0 {
        map.insert("all".into(), entry(errors.total_pixels(), errors.total_psnr(), errors.total_mae()));
    }
    for region in Region::ALL.into_iter().filter(|&r| errors.pixels(r) > 0) {
        map.insert(region.name().into(), entry(errors.pixels(region), errors.psnr(region), errors.mae(region)));
    }
    Value::Object(map)
}

/// `report.json`'s `regions`: how the split is made and over how many frames.
pub fn regions_json(split_frames: usize, sources: [usize; 2]) -> Value {
    json!({
        "about": "error on the scored frame's pixels split by region: reliable where its flow_to_J.reliable is 1 \
                  for both J in reliable_to (the frames the methods read), else unreliable; and by its \
                  surface_class. psnr of the squared error pooled over a region's pixels of every split frame (a \
                  region weighs by its pixels); mae the mean absolute error per channel value; all: every pixel, \
                  pooled the same way. Regions without pixels are left out; SSIM, FLIP, SMAPE, LPIPS and VMAF \
                  stay whole-image. Frames without the surface_class and flow_to_J.reliable channels (datasets \
                  written before them) are not split; split_frames counts those that are",
        "reliable_to": sources,
        "split_frames": split_frames,
    })
}

/// `report.md`'s section on the split: the table of PSNR by region (heads with each region's
/// share of the pixels) and where the error is; or one sentence saying there is no split.
pub fn markdown(
    methods: &[(&str, RegionErrors)],
    split_frames: usize,
    scored_frames: usize,
    sources: [usize; 2],
) -> String {
    let [a, b] = sources;
    let Some((_, first)) = methods.first().filter(|_| split_frames > 0) else {
        return format!(
            "No split by surface class and reliability: no scored frame has the `surface_class` and \
             `flow_to_{a}.reliable`, `flow_to_{b}.reliable` channels (datasets written before them).\n"
        );
    };
    let mut text = String::from("## Error by region\n\n");
    let left_out = scored_frames - split_frames;
    let over = if left_out == 0 {
        format!("{split_frames} scored frame{}", plural(split_frames))
    } else {
        format!(
            "the {split_frames} of {scored_frames} scored frames that have the channels (the other {left_out}, \
             written before them, are left out)"
        )
    };
    let _ = writeln!(
        text,
        "On {over}: a pixel is reliable where `flow_to_J.reliable` is 1 for J = {a} and {b} (the frames the \
         methods read), else unreliable; the classes are its `surface_class`. PSNR (dB) of the squared error \
         pooled over a region's pixels of every frame, so a region weighs by its pixels (all pixels too, hence \
         not the mean PSNR above); heads give each region's share of the pixels, and regions without pixels are \
         left out. SSIM, ꟻLIP, SMAPE, LPIPS and VMAF stay whole-image (windowed, or of the whole frame); \
         `report.json` has each region's mean absolute error too.\n"
    );
    let total = first.total_pixels();
    let regions: Vec<Region> = Region::ALL.into_iter().filter(|&r| first.pixels(r) > 0).collect();
    text.push_str("| method | all pixels |");
    for &region in &regions {
        let _ = write!(text, " {} ({}) |", region.name(), percent(first.pixels(region), total));
    }
    text.push_str("\n| --- | ---: |");
    text.push_str(&" ---: |".repeat(regions.len()));
    text.push('\n');
    let psnr = |value: Option<f64>| value.map_or("–".to_owned(), |p| psnr_text(p, 2));
    for (name, errors) in methods {
        let _ = write!(text, "| {name} | {} |", psnr(errors.total_psnr()));
        for &region in &regions {
            let _ = write!(text, " {} |", psnr(errors.psnr(region)));
        }
        text.push('\n');
    }
    text.push('\n');
    text.push_str(&where_sentence(methods, first.pixels(Region::Unreliable), total));
    text.push('\n');
    text
}

/// The PSNR gap (reliable − unreliable) from which a method's error counts as gathered on the
/// unreliable pixels: 1 dB is 26 % more squared error per pixel there; below it, the difference is
/// within what the mix of scenes in a region moves it by.
const CONCENTRATED_DB: f64 = 1.0;

/// Whether the unreliable pixels are where each method's error is: their share of its squared
/// error against their share of the pixels, and its PSNR there against on the reliable ones.
fn where_sentence(methods: &[(&str, RegionErrors)], unreliable: u64, total: u64) -> String {
    if unreliable == 0 {
        return "Every scored pixel is reliable, so the split cannot say whether the error gathers where motion \
                does not carry the colour."
            .to_owned();
    }
    if unreliable == total {
        return "No scored pixel is reliable, so the split cannot tell the unreliable pixels' error from the rest."
            .to_owned();
    }
    let shares: Vec<String> = methods
        .iter()
        .map(|(name, e)| match e.squared_share(Region::Unreliable) {
            Some(share) => format!("{:.1} % of {name}'s", 100.0 * share),
            None => format!("none of {name}'s (it is exact)"),
        })
        .collect();
    let mut text = format!(
        "The unreliable pixels, {} of those scored, hold {} squared error: ",
        percent(unreliable, total),
        shares.join(", ")
    );
    // Reliable minus unreliable PSNR: positive where the error gathers on the unreliable pixels.
    let margins: Vec<(&str, f64)> = methods
        .iter()
        .filter_map(|(name, e)| Some((*name, e.psnr(Region::Reliable)? - e.psnr(Region::Unreliable)?)))
        .collect();
    let list = |pairs: &[(&str, f64)]| {
        pairs.iter().map(|(name, m)| format!("{name} {}", margin(*m))).collect::<Vec<_>>().join(", ")
    };
    let (more, not): (Vec<_>, Vec<_>) = margins.into_iter().partition(|&(_, m)| m >= CONCENTRATED_DB);
    if not.is_empty() {
        let _ =
            write!(text, "every method's error is concentrated there (PSNR reliable − unreliable: {}).", list(&more));
    } else {
        let _ = write!(
            text,
            "the error is NOT concentrated there (a gap under {CONCENTRATED_DB} dB) for {} (PSNR reliable − unreliable: {})",
            not.iter().map(|(name, _)| *name).collect::<Vec<_>>().join(", "),
            list(&not)
        );
        if !more.is_empty() {
            let _ = write!(text, "; it is for {}", list(&more));
        }
        text.push('.');
    }
    text
}

/// A PSNR difference in dB, `inf` where one side is exact.
fn margin(difference: f64) -> String {
    if difference.is_nan() {
        "undefined".to_owned()
    } else if difference.is_infinite() {
        format!("{}inf dB", if difference < 0.0 { "−" } else { "" })
    } else {
        format!("{difference:.2} dB")
    }
}

/// `part` of `total` as a percentage, `<0.1 %` rather than a 0 for a few pixels.
fn percent(part: u64, total: u64) -> String {
    let value = 100.0 * part as f64 / total.max(1) as f64;
    if part > 0 && value < 0.05 {
        "<0.1 %".to_owned()
    } else {
        format!("{value:.1} %")
    }
}

fn plural(n: usize) -> &'static str {
    if n == 1 {
        ""
    } else {
        "s"
    }
}
