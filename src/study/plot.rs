//! The study's plots: panels of curves and markers on linear or logarithmic axes, drawn with
//! `plotters` into a bitmap and saved as PNG.
//!
//! A logarithmic axis is drawn as a linear axis over log10 of the values, labelled with the
//! values themselves; values a panel cannot place (NaN, ±inf, and zero or negatives on a log
//! axis) are left out of it rather than failing the plot.

use std::path::Path;
use std::sync::Once;

use anyhow::{anyhow, Context, Result};
use plotters::prelude::*;
use plotters::style::{FontStyle, RGBColor};

/// DejaVu Sans cut down to Basic Latin and a few symbols (see `assets/fonts/README.md`).
const FONT: &[u8] = include_bytes!("../../assets/fonts/DejaVuSans-subset.ttf");
/// The family name the embedded font is registered under.
const FAMILY: &str = "sans-serif";

/// One curve: points in data units, each optionally labelled (e.g. by its spp).
#[derive(Debug, Clone, PartialEq)]
pub struct Curve {
    pub label: String,
    pub points: Vec<(f64, f64)>,
    /// Empty, or one label per point.
    pub point_labels: Vec<String>,
}

/// A single labelled point with a horizontal line through it across the whole panel: a
/// reference level (e.g. an interpolation method's error at its cost).
#[derive(Debug, Clone, PartialEq)]
pub struct Marker {
    pub label: String,
    pub x: f64,
    pub y: f64,
}

/// One axis: its title and whether it is logarithmic.
#[derive(Debug, Clone, PartialEq)]
pub struct Axis {
    pub title: String,
    pub log: bool,
}

/// One chart.
#[derive(Debug, Clone, PartialEq)]
pub struct Panel {
    pub title: String,
    pub x: Axis,
    pub y: Axis,
    pub curves: Vec<Curve>,
    pub markers: Vec<Marker>,
    /// Where the legend goes (a corner the data leaves empty).
    pub legend: SeriesLabelPosition,
}

/// The value as placed on an axis: log10 on a log axis; `None` where it cannot be placed.
pub fn axis_value(value: f64, log: bool) -> Option<f64> {
    if !value.is_finite() || (log && value <= 0.0) {
        return None;
    }
    Some(if log { value.log10() } else { value })
}

/// Whether the placeable positive values span at least a decade (then a log axis reads best).
pub fn spans_decades(values: impl IntoIterator<Item = f64>) -> bool {
    let placed: Vec<f64> = values.into_iter().filter(|v| v.is_finite() && *v > 0.0).collect();
    let lo = placed.iter().copied().fold(f64::INFINITY, f64::min);
    let hi = placed.iter().copied().fold(0.0, f64::max);
    !placed.is_empty() && hi / lo >= 10.0
}

/// The range of an axis holding every placeable value (see [`axis_value`]), in data units,
/// padded by 6% of the span on each side (in axis units, so a log axis pads by a factor); a
/// single value (or none) gets a range around it, so that any data makes a drawable chart.
pub fn axis_range(values: impl IntoIterator<Item = f64>, log: bool) -> (f64, f64) {
    let placed: Vec<f64> = values.into_iter().filter_map(|v| axis_value(v, log)).collect();
    let lo = placed.iter().copied().fold(f64::INFINITY, f64::min);
    let hi = placed.iter().copied().fold(f64::NEG_INFINITY, f64::max);
    let (lo, hi) = if placed.is_empty() {
        (0.0, 1.0)
    } else if hi - lo <= f64::EPSILON * lo.abs().max(1.0) {
        let pad = if log { 0.5 } else { (lo.abs() * 0.1).max(0.5) };
        (lo - pad, hi + pad)
    } else {
        // More room above: point labels sit over their points.
        (lo - 0.06 * (hi - lo), hi + 0.1 * (hi - lo))
    };
    if log {
        (10f64.powf(lo), 10f64.powf(hi))
    } else {
        (lo, hi)
    }
}

/// Tick positions: multiples of 1, 2 or 5 × 10^k on a linear axis; on a log axis the powers of
/// ten, or 1-2-5 (then every integer multiple) in each decade when there are fewer than three;
/// at most `max` where the axis allows.
pub fn ticks(lo: f64, hi: f64, log: bool, max: usize) -> Vec<f64> {
    let max = max.max(2);
    if !(lo.is_finite() && hi.is_finite() && lo < hi) || (log && lo <= 0.0) {
        return Vec::new();
    }
    if !log {
        let k = ((hi - lo) / max as f64).log10().floor() as i32;
        let m = [1.0, 2.0, 5.0, 10.0].into_iter().find(|&m| (hi - lo) / scaled(m, k) <= max as f64).unwrap_or(10.0);
        let step = scaled(m, k);
        let (first, last) = ((lo / step).ceil() as i64, (hi / step).floor() as i64);
        return (first..=last).map(|i| scaled(i as f64 * m, k)).collect();
    }
    let (first, last) = (lo.log10().floor() as i32, hi.log10().ceil() as i32);
    for mantissas in [&[1.0][..], &[1.0, 2.0, 5.0], &[1.0, 2.0, 3.0, 4.0, 5.0, 6.0, 7.0, 8.0, 9.0]] {
        let values: Vec<f64> = (first..=last)
            .flat_map(|k| mantissas.iter().map(move |&m| scaled(m, k)))
            .filter(|v| *v >= lo * (1.0 - 1e-9) && *v <= hi * (1.0 + 1e-9))
            .collect();
        if values.len() >= 3 || mantissas.len() == 9 {
            let every = values.len().div_ceil(max).max(1);
            return values.into_iter().step_by(every).collect();
        }
    }
    unreachable!("the last mantissa set returns")
}

/// `m × 10^k`, dividing for negative `k` so that e.g. 3 × 10^-1 is exactly the double 0.3.
fn scaled(m: f64, k: i32) -> f64 {
    if k >= 0 {
        m * 10f64.powi(k)
    } else {
        m / 10f64.powi(-k)
    }
}

/// A tick label: the value in at most three significant digits without needless zeros.
pub fn tick_label(value: f64) -> String {
    if value == 0.0 || !value.is_finite() {
        return format!("{value}");
    }
    let magnitude = value.abs().log10().floor() as i32;
    if !(-4..6).contains(&magnitude) {
        return format!("{value:.0e}");
    }
    let decimals = (2 - magnitude).max(0) as usize;
    let text = format!("{value:.decimals$}");
    if text.contains('.') {
        text.trim_end_matches('0').trim_end_matches('.').to_string()
    } else {
        text
    }
}

/// A linear or logarithmic axis as a `plotters` coordinate, with the ticks of [`ticks`].
#[derive(Debug, Clone, Copy)]
struct Scale {
    lo: f64,
    hi: f64,
    log: bool,
}

impl Scale {
    fn position(&self, value: f64) -> f64 {
        if self.log {
            (value.max(f64::MIN_POSITIVE).log10() - self.lo.log10()) / (self.hi.log10() - self.lo.log10())
        } else {
            (value - self.lo) / (self.hi - self.lo)
        }
    }
}

impl Ranged for Scale {
    type FormatOption = plotters::coord::ranged1d::NoDefaultFormatting;
    type ValueType = f64;

    fn map(&self, value: &f64, (a, b): (i32, i32)) -> i32 {
        let t = self.position(*value).clamp(-10.0, 10.0);
        (f64::from(a) + t * f64::from(b - a)).round() as i32
    }

    fn key_points<Hint: plotters::coord::ranged1d::KeyPointHint>(&self, hint: Hint) -> Vec<f64> {
        ticks(self.lo, self.hi, self.log, hint.max_num_points())
    }

    fn range(&self) -> std::ops::Range<f64> {
        self.lo..self.hi
    }
}

impl plotters::coord::ranged1d::ValueFormatter<f64> for Scale {
    fn format(value: &f64) -> String {
        tick_label(*value)
    }
}

/// The curve colours, in order, then the marker colours.
const CURVE_COLOURS: [RGBColor; 4] =
    [RGBColor(214, 39, 40), RGBColor(31, 119, 180), RGBColor(44, 160, 44), RGBColor(148, 103, 189)];
const MARKER_COLOURS: [RGBColor; 6] = [
    RGBColor(127, 127, 127),
    RGBColor(255, 127, 14),
    RGBColor(140, 86, 75),
    RGBColor(23, 190, 207),
    RGBColor(188, 189, 34),
    RGBColor(227, 119, 194),
];

fn register_font() {
    static ONCE: Once = Once::new();
    ONCE.call_once(|| {
        // The bytes are a valid TrueType font (checked by the unit tests); a failure would only
        // leave the plots without text.
        let _ = plotters::style::register_font(FAMILY, FontStyle::Normal, FONT);
    });
}

/// Draws `panels` side by side under `title` into a `width` × `height` PNG at `path`.
pub fn write_png(path: &Path, title: &str, panels: &[Panel], (width, height): (u32, u32)) -> Result<()> {
    register_font();
    let mut buffer = vec![255u8; width as usize * height as usize * 3];
    {
        let root = BitMapBackend::with_buffer(&mut buffer, (width, height)).into_drawing_area();
        root.fill(&WHITE).map_err(plot_error)?;
        let root = root.titled(title, (FAMILY, 22)).map_err(plot_error)?;
        let areas = root.split_evenly((1, panels.len().max(1)));
        for (panel, area) in panels.iter().zip(&areas) {
            draw_panel(area, panel)?;
        }
        root.present().map_err(plot_error)?;
    }
    let image = image::RgbImage::from_raw(width, height, buffer).context("plot buffer has the wrong size")?;
    image.save(path).with_context(|| format!("cannot write {}", path.display()))
}

fn plot_error<E: std::error::Error + Send + Sync + 'static>(error: DrawingAreaErrorKind<E>) -> anyhow::Error {
    anyhow!("plotting failed: {error}")
}

/// The point if both axes can place it, in data units.
fn place(point: (f64, f64), x: &Axis, y: &Axis) -> Option<(f64, f64)> {
    axis_value(point.0, x.log)?;
    axis_value(point.1, y.log)?;
    Some(point)
}

fn draw_panel<DB: DrawingBackend>(area: &DrawingArea<DB, plotters::coord::Shift>, panel: &Panel) -> Result<()>
where
    DB::ErrorType: 'static,
{
    let all_points = panel.curves.iter().flat_map(|c| c.points.iter().copied());
    let all_points: Vec<(f64, f64)> = all_points.chain(panel.markers.iter().map(|m| (m.x, m.y))).collect();
    let x_range = axis_range(all_points.iter().map(|p| p.0), panel.x.log);
    let y_range = axis_range(all_points.iter().map(|p| p.1), panel.y.log);
    let x_scale = Scale { lo: x_range.0, hi: x_range.1, log: panel.x.log };
    let y_scale = Scale { lo: y_range.0, hi: y_range.1, log: panel.y.log };
    let mut chart = ChartBuilder::on(area)
        .caption(&panel.title, (FAMILY, 18))
        .margin(14)
        .x_label_area_size(44)
        .y_label_area_size(64)
        .build_cartesian_2d(x_scale, y_scale)
        .map_err(plot_error)?;
    chart
        .configure_mesh()
        .x_desc(panel.x.title.as_str())
        .y_desc(panel.y.title.as_str())
        .x_labels(8)
        .y_labels(8)
        .max_light_lines(0)
        .label_style((FAMILY, 13))
        .axis_desc_style((FAMILY, 15))
        .bold_line_style(RGBColor(225, 225, 225))
        .draw()
        .map_err(plot_error)?;

    for (marker, colour) in panel.markers.iter().zip(MARKER_COLOURS.iter().cycle()) {
        let Some((mx, my)) = place((marker.x, marker.y), &panel.x, &panel.y) else { continue };
        let style = colour.stroke_width(1);
        chart
            .draw_series(DashedLineSeries::new([(x_range.0, my), (x_range.1, my)], 6, 4, style))
            .map_err(plot_error)?
            .label(marker.label.as_str())
            .legend(move |(x, y)| PathElement::new([(x, y), (x + 16, y)], style));
        chart.draw_series([Cross::new((mx, my), 6, colour.stroke_width(2))]).map_err(plot_error)?;
    }
    for (curve, colour) in panel.curves.iter().zip(CURVE_COLOURS.iter().cycle()) {
        let placed: Vec<((f64, f64), &str)> = curve
            .points
            .iter()
            .enumerate()
            .filter_map(|(i, &p)| {
                Some((place(p, &panel.x, &panel.y)?, curve.point_labels.get(i).map_or("", String::as_str)))
            })
            .collect();
        let style = colour.stroke_width(2);
        chart
            .draw_series(LineSeries::new(placed.iter().map(|(p, _)| *p), style))
            .map_err(plot_error)?
            .label(curve.label.as_str())
            .legend(move |(x, y)| PathElement::new([(x, y), (x + 16, y)], style));
        chart.draw_series(placed.iter().map(|(p, _)| Circle::new(*p, 4, colour.filled()))).map_err(plot_error)?;
        let text = (FAMILY, 12).into_font().color(colour);
        chart
            .draw_series(
                placed
                    .iter()
                    .filter(|(_, l)| !l.is_empty())
                    .map(|(p, l)| EmptyElement::at(*p) + Text::new(l.to_string(), (5, -14), text.clone())),
            )
            .map_err(plot_error)?;
    }
    chart
        .configure_series_labels()
        .position(panel.legend.clone())
        .background_style(WHITE.mix(0.85))
        .border_style(RGBColor(180, 180, 180))
        .label_font((FAMILY, 13))
        .draw()
        .map_err(plot_error)?;
    Ok(())
}

#[cfg(test)]
mod tests {
    use super::*;

    fn panel(curves: Vec<Curve>, markers: Vec<Marker>, log_y: bool) -> Panel {
        Panel {
            title: "test".into(),
            x: Axis { title: "seconds".into(), log: true },
            y: Axis { title: "PSNR".into(), log: log_y },
            curves,
            markers,
            legend: SeriesLabelPosition::UpperRight,
        }
    }

    fn decode(path: &Path) -> image::RgbImage {
        image::open(path).unwrap().to_rgb8()
    }

    #[test]
    fn ranges_cover_the_data_and_survive_edge_cases() {
        let (lo, hi) = axis_range([1.0, 10.0, 100.0], true);
        assert!(lo < 1.0 && hi > 100.0 && lo > 0.0, "{lo} {hi}");
        assert_eq!(axis_range([], false), (0.0, 1.0));
        let (lo, hi) = axis_range([f64::INFINITY, f64::NAN, 30.0], false);
        assert!(lo < 30.0 && hi > 30.0, "a single finite value gets a range around it: {lo} {hi}");
        let (lo, hi) = axis_range([0.0, -1.0, 0.5], true);
        assert!(lo < 0.5 && hi > 0.5 && lo > 0.0, "only the positive value is placed on a log axis");
        assert_eq!(axis_value(f64::INFINITY, false), None);
        assert_eq!(axis_value(0.0, true), None);
        assert!(spans_decades([0.01, 0.5, f64::INFINITY]));
        assert!(!spans_decades([0.2, 0.5, 0.0]));
        assert!(!spans_decades([]));
    }

    #[test]
    fn ticks_are_round_numbers_inside_the_range() {
        assert_eq!(ticks(0.0, 10.0, false, 6), vec![0.0, 2.0, 4.0, 6.0, 8.0, 10.0]);
        assert_eq!(ticks(0.001, 100.0, true, 10), vec![0.001, 0.01, 0.1, 1.0, 10.0, 100.0]);
        assert_eq!(ticks(0.15, 0.6, true, 10), vec![0.2, 0.3, 0.4, 0.5, 0.6]);
        assert_eq!(ticks(3.0, 60.0, true, 10), vec![5.0, 10.0, 20.0, 50.0]);
        assert!(ticks(1e-7, 1e3, true, 4).len() <= 4);
        assert!(ticks(1.0, 1.0, false, 5).is_empty());
        assert!(ticks(0.0, 1.0, true, 5).is_empty());
    }

    #[test]
    fn tick_labels_read_as_values() {
        assert_eq!(tick_label(1.0), "1");
        assert_eq!(tick_label(100.0), "100");
        assert_eq!(tick_label(0.1), "0.1");
        assert_eq!(tick_label(3.16227), "3.16");
        assert_eq!(tick_label(32.5), "32.5");
        assert_eq!(tick_label(0.0), "0");
        assert_eq!(tick_label(1e7), "1e7");
        assert_eq!(tick_label(1e-6), "1e-6");
    }

    #[test]
    fn the_embedded_font_parses() {
        assert!(plotters::style::register_font("study-test", FontStyle::Normal, FONT).is_ok());
    }

    #[test]
    fn a_single_point_and_infinite_psnr_still_plot() {
        let dir = tempfile::tempdir().unwrap();
        let single = panel(
            vec![Curve { label: "noisy".into(), points: vec![(0.5, 30.0)], point_labels: vec!["1".into()] }],
            vec![],
            false,
        );
        let infinite = panel(
            vec![Curve {
                label: "denoised".into(),
                points: vec![(0.1, f64::INFINITY), (1.0, 40.0), (f64::NAN, 3.0)],
                point_labels: vec![],
            }],
            vec![Marker { label: "blend".into(), x: 0.001, y: f64::INFINITY }],
            false,
        );
        let empty = panel(vec![], vec![Marker { label: "only".into(), x: 2.0, y: 0.1 }], true);
        let path = dir.path().join("edge.png");
        write_png(&path, "edge cases", &[single, infinite, empty], (900, 300)).unwrap();
        let image = decode(&path);
        assert_eq!(image.dimensions(), (900, 300));
        assert!(image.pixels().any(|p| p.0 != [255, 255, 255]), "something was drawn");
    }

    #[test]
    fn curves_and_markers_are_drawn_in_their_colours() {
        let dir = tempfile::tempdir().unwrap();
        let curve = Curve {
            label: "noisy".into(),
            points: vec![(0.01, 20.0), (0.1, 25.0), (1.0, 30.0)],
            point_labels: vec!["1".into(), "4".into(), "16".into()],
        };
        let marker = Marker { label: "aux-mv".into(), x: 0.05, y: 27.0 };
        let path = dir.path().join("plot.png");
        write_png(&path, "study", &[panel(vec![curve], vec![marker], false)], (500, 400)).unwrap();
        let image = decode(&path);
        let has = |c: RGBColor| image.pixels().any(|p| p.0 == [c.0, c.1, c.2]);
        assert!(has(CURVE_COLOURS[0]), "the curve's colour is there");
        assert!(has(MARKER_COLOURS[0]), "the marker's colour is there");
    }
}
