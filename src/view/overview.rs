//! The overview, `GALLERY/index.html`: the dataset card (recipe, counts, rejection reasons as
//! an inline SVG bar chart, render time per frame, splits, eval summary) and the grid of
//! samples. The grid is one page of [`PER_PAGE`] thumbnails at a time, drawn by a small inline
//! script from the manifest's ids, scenes and splits (embedded as JSON), filterable by scene
//! and split; the filters and page live in the URL's `#` so they survive reloads and links.
//! So the page holds a few hundred elements however large the dataset is, and thumbnails load
//! lazily as they scroll into view, so that the page's `load` does not wait for 200 pictures
//! (10,000 samples: figures in `tests/view.rs`).

use std::collections::BTreeMap;

use quintet_contract::DatasetCard;
use serde_json::{json, Value};

use super::html::{self, cell, escape, number};
use super::input::Dataset;
use super::state::SampleSummary;

/// Thumbnails on one page of the grid.
pub const PER_PAGE: usize = 200;

/// Fields of the card laid out by this page; any other (of the card as [`DatasetCard`] writes
/// it back) is shown as JSON.
const LAID_OUT: [&str; 10] = [
    "format",
    "generator",
    "recipe",
    "seed",
    "renderer",
    "split",
    "scene_warnings",
    "counts",
    "renderer_messages",
    "conventions",
];

/// Horizontal bars as an inline SVG: a label, a bar proportional to the value, the value.
pub fn bars(items: &[(String, f64)], decimals: usize, unit: &str) -> String {
    let largest = items.iter().map(|(_, v)| *v).filter(|v| v.is_finite()).fold(0.0f64, f64::max);
    let (label_w, bar_w, row_h) = (220.0, 300.0, 22.0);
    let height = row_h * items.len() as f64 + 4.0;
    let mut svg = format!(
        "<svg xmlns=\"http://www.w3.org/2000/svg\" width=\"{}\" height=\"{height}\" role=\"img\" \
         font-family=\"system-ui,sans-serif\" font-size=\"13\">",
        label_w + bar_w + 90.0
    );
    for (i, (label, value)) in items.iter().enumerate() {
        let y = 2.0 + row_h * i as f64;
        let w = if largest > 0.0 && value.is_finite() { (value / largest * bar_w).max(1.0) } else { 0.0 };
        svg.push_str(&format!(
            "<text x=\"{}\" y=\"{}\" text-anchor=\"end\">{}</text>\
             <rect x=\"{label_w}\" y=\"{}\" width=\"{w:.1}\" height=\"{}\" fill=\"#4a78b5\"/>\
             <text x=\"{:.1}\" y=\"{}\">{}{}</text>",
            label_w - 6.0,
            y + 15.0,
            escape(label),
            y + 3.0,
            row_h - 6.0,
            label_w + w + 5.0,
            y + 15.0,
            number(*value, decimals),
            escape(unit)
        ));
    }
    svg.push_str("</svg>\n");
    svg
}

fn header(card: &DatasetCard) -> String {
    let recipe = &card.recipe;
    let renderer = &card.renderer;
    format!(
        "<h1>Dataset {}</h1>\n<p>{} · generator {} {} · renderer {} {} ({}) · seed {} · {} × {} px, {} spp</p>\n",
        cell(&recipe["name"]),
        escape(&card.format),
        escape(&card.generator.name),
        escape(&card.generator.version),
        escape(&renderer.backend),
        escape(&renderer.backend_version),
        escape(&renderer.variant),
        card.seed,
        cell(&recipe["resolution"][0]),
        cell(&recipe["resolution"][1]),
        cell(&recipe["spp"]),
    )
}

fn counts(card: &DatasetCard) -> String {
    let counts = &card.counts;
    let mut html = String::from("<h2>Counts</h2>\n");
    html.push_str(&html::table(
        &["planned", "accepted", "rejected"],
        &[vec![counts.planned.to_string(), counts.accepted.to_string(), counts.rejected.to_string()]],
    ));
    html.push_str("<h2>Rejection reasons</h2>\n");
    let mut reasons: Vec<(String, f64)> =
        counts.rejected_by_reason.iter().map(|(reason, &n)| (reason.clone(), n as f64)).collect();
    reasons.sort_by(|a, b| b.1.total_cmp(&a.1).then_with(|| a.0.cmp(&b.0)));
    if reasons.is_empty() {
        html.push_str("<p>No variant was rejected.</p>\n");
    } else {
        html.push_str(&bars(&reasons, 0, ""));
        html.push_str("<p class=\"muted\">Each rejected variant is a line of rejected.jsonl with its details.</p>\n");
    }
    html
}

fn timings(summaries: &BTreeMap<String, SampleSummary>) -> String {
    let mut html = String::from("<h2>Render time per frame</h2>\n");
    let mut by_frame: Vec<Vec<f64>> = Vec::new();
    for summary in summaries.values() {
        for (k, &s) in summary.seconds_per_frame.iter().enumerate() {
            if by_frame.len() <= k {
                by_frame.resize(k + 1, Vec::new());
            }
            by_frame[k].push(s);
        }
    }
    if by_frame.is_empty() {
        html.push_str("<p>The samples record no render times.</p>\n");
        return html;
    }
    let mean = |v: &[f64]| v.iter().sum::<f64>() / v.len().max(1) as f64;
    let all: Vec<f64> = by_frame.iter().flatten().copied().collect();
    let rows: Vec<Vec<String>> = by_frame
        .iter()
        .enumerate()
        .map(|(k, v)| {
            let min = v.iter().copied().fold(f64::INFINITY, f64::min);
            let max = v.iter().copied().fold(f64::NEG_INFINITY, f64::max);
            vec![format!("frame {k}"), v.len().to_string(), number(mean(v), 2), number(min, 2), number(max, 2)]
        })
        .collect();
    let items: Vec<(String, f64)> = by_frame.iter().enumerate().map(|(k, v)| (format!("frame {k}"), mean(v))).collect();
    html.push_str(&bars(&items, 2, " s"));
    html.push_str(&html::table(&["frame", "samples", "mean s", "min s", "max s"], &rows));
    html.push_str(&format!(
        "<p>Mean over every frame of every sample: {} s (render.seconds_per_frame of each sample.json; frame 0 \
         includes the renderer's scene load).</p>\n",
        number(mean(&all), 2)
    ));
    html
}

fn splits(dataset: &Dataset) -> String {
    let mut html = String::from("<h2>Splits</h2>\n");
    let mut per_split: BTreeMap<&str, BTreeMap<&str, usize>> = BTreeMap::new();
    for entry in &dataset.manifest {
        *per_split.entry(&entry.split).or_default().entry(&entry.scene).or_default() += 1;
    }
    let card_split = &dataset.card.split;
    let card_split: BTreeMap<&str, &[String]> =
        BTreeMap::from([("eval", card_split.eval.as_slice()), ("train", card_split.train.as_slice())]);
    let names: std::collections::BTreeSet<String> =
        card_split.keys().map(|s| s.to_string()).chain(per_split.keys().map(|s| s.to_string())).collect();
    let rows: Vec<Vec<String>> = names
        .iter()
        .map(|split| {
            let scenes: Vec<String> =
                card_split.get(split.as_str()).copied().unwrap_or_default().iter().map(|s| escape(s)).collect();
            let accepted = per_split.get(split.as_str());
            let per_scene: Vec<String> =
                accepted.into_iter().flatten().map(|(scene, n)| format!("{} {n}", escape(scene))).collect();
            vec![
                escape(split),
                scenes.join(", "),
                accepted.map_or(0, |m| m.values().sum::<usize>()).to_string(),
                per_scene.join(", "),
            ]
        })
        .collect();
    html.push_str(&html::table(&["split", "scenes (card)", "samples", "samples per scene"], &rows));
    html
}

fn recipe(card: &DatasetCard) -> String {
    let recipe = &card.recipe;
    let keys = ["frames", "variants_per_scene", "resolution", "spp", "denoise", "denoise_quality", "keep_noisy"];
    let rows: Vec<Vec<String>> = keys.iter().map(|k| vec![escape(k), cell(&recipe[k])]).collect();
    let mut html = String::from("<h2>Recipe</h2>\n");
    html.push_str(&html::table(&["field", "value"], &rows));
    html.push_str(&html::json_details("the whole recipe, as resolved", recipe));
    html
}

fn eval(dataset: &Dataset) -> String {
    let Some(eval) = &dataset.eval else {
        return "<h2>Eval</h2>\n<p>No eval report: run <code>quintet eval DATASET --out DATASET/eval</code>, then \
                <code>quintet view</code> again (or pass <code>--eval DIR</code>).</p>\n"
            .to_owned();
    };
    let report = &eval.report;
    format!(
        "<h2>Eval</h2>\n<p>Split {}, {} samples, frames {} from key frames {} (tonemap: {}); each sample's page has \
         its scores and picture.</p>\n{}",
        cell(&report["split"]),
        cell(&report["samples"]),
        cell(&report["frames"]),
        cell(&report["keys"]),
        cell(&report["tonemap"]),
        html::methods_table(&report["methods"])
    )
}

fn other_fields(card: &DatasetCard) -> String {
    let mut html = String::new();
    if !card.scene_warnings.is_empty() {
        html.push_str(&html::json_details("scene warnings", &html::to_json(&card.scene_warnings)));
    }
    if !card.renderer_messages.is_empty() {
        html.push_str(&html::json_details("renderer messages", &html::to_json(&card.renderer_messages)));
    }
    html.push_str(&html::json_details("conventions", &html::to_json(&card.conventions)));
    // The fields not laid out above (today `contract_version`), as the card writes them back;
    // but version 0, a card written before the field, shows none, as its file has none.
    let unversioned = card.contract_version == 0;
    let card = html::to_json(card);
    let hidden = |key: &str| LAID_OUT.contains(&key) || (unversioned && key == "contract_version");
    for (key, value) in card.as_object().into_iter().flatten() {
        if !hidden(key) {
            html.push_str(&html::json_details(key, value));
        }
    }
    if html.is_empty() {
        html
    } else {
        format!("<h2>More of the card</h2>\n{html}")
    }
}

/// The grid's data: scene and split names, and per sample [id, scene index, split index].
pub fn grid_data(dataset: &Dataset) -> Value {
    let scenes: std::collections::BTreeSet<&str> = dataset.manifest.iter().map(|e| e.scene.as_str()).collect();
    let splits: std::collections::BTreeSet<&str> = dataset.manifest.iter().map(|e| e.split.as_str()).collect();
    let scenes: Vec<&str> = scenes.into_iter().collect();
    let splits: Vec<&str> = splits.into_iter().collect();
    let index = |names: &[&str], name: &str| names.binary_search(&name).expect("collected above");
    let samples: Vec<Value> =
        dataset.manifest.iter().map(|e| json!([e.id, index(&scenes, &e.scene), index(&splits, &e.split)])).collect();
    json!({"per_page": PER_PAGE, "scenes": scenes, "splits": splits, "samples": samples})
}

/// The grid's script: filters, pages, tiles.
const GRID_SCRIPT: &str = r#"<script>
(function () {
  var D = JSON.parse(document.getElementById('grid-data').textContent);
  var grid = document.getElementById('grid'), info = document.getElementById('grid-info');
  var scene = document.getElementById('scene'), split = document.getElementById('split');
  function fill(select, names) {
    names.forEach(function (n) { var o = document.createElement('option'); o.value = n; o.textContent = n; select.appendChild(o); });
  }
  fill(scene, D.scenes); fill(split, D.splits);
  function state() {
    var p = new URLSearchParams(location.hash.slice(1));
    return { scene: p.get('scene') || '', split: p.get('split') || '', page: Math.max(1, parseInt(p.get('page') || '1', 10) || 1) };
  }
  function go(s) {
    var p = new URLSearchParams();
    if (s.scene) p.set('scene', s.scene);
    if (s.split) p.set('split', s.split);
    if (s.page > 1) p.set('page', String(s.page));
    location.hash = p.toString();
  }
  function render() {
    var s = state();
    scene.value = s.scene; split.value = s.split;
    var rows = D.samples.filter(function (r) {
      return (!s.scene || D.scenes[r[1]] === s.scene) && (!s.split || D.splits[r[2]] === s.split);
    });
    var pages = Math.max(1, Math.ceil(rows.length / D.per_page)), page = Math.min(s.page, pages);
    var frag = document.createDocumentFragment();
    rows.slice((page - 1) * D.per_page, page * D.per_page).forEach(function (r) {
      var id = encodeURIComponent(r[0]), a = document.createElement('a'), img = document.createElement('img');
      a.className = 'tile'; a.href = 'samples/' + id + '/index.html';
      img.loading = 'lazy'; img.decoding = 'async';
      img.src = 'samples/' + id + '/thumb.png'; img.alt = r[0];
      a.appendChild(img);
      a.appendChild(document.createTextNode(r[0] + ' · ' + D.splits[r[2]]));
      frag.appendChild(a);
    });
    grid.replaceChildren(frag);
    info.textContent = rows.length + ' of ' + D.samples.length + ' samples · page ' + page + ' of ' + pages;
    document.getElementById('prev').disabled = page <= 1;
    document.getElementById('next').disabled = page >= pages;
    render.page = page;
  }
  scene.onchange = function () { var s = state(); s.scene = scene.value; s.page = 1; go(s); };
  split.onchange = function () { var s = state(); s.split = split.value; s.page = 1; go(s); };
  document.getElementById('prev').onclick = function () { var s = state(); s.page = render.page - 1; go(s); };
  document.getElementById('next').onclick = function () { var s = state(); s.page = render.page + 1; go(s); };
  window.addEventListener('hashchange', render);
  render();
})();
</script>
"#;

fn grid(dataset: &Dataset) -> String {
    format!(
        "<h2>Samples</h2>\n<div class=\"controls\"><label>scene <select id=\"scene\"><option value=\"\">all</option>\
         </select></label><label>split <select id=\"split\"><option value=\"\">all</option></select></label>\
         <button id=\"prev\">← previous</button><button id=\"next\">next →</button><span id=\"grid-info\"></span>\
         </div>\n<noscript><p>The grid needs JavaScript; each sample's page is samples/&lt;id&gt;/index.html.</p>\
         </noscript>\n<div id=\"grid\"></div>\n<script type=\"application/json\" id=\"grid-data\">{}</script>\n{GRID_SCRIPT}",
        html::script_json(&grid_data(dataset))
    )
}

/// The overview page.
pub fn page(dataset: &Dataset, summaries: &BTreeMap<String, SampleSummary>) -> String {
    let card = &dataset.card;
    let mut body = header(card);
    body.push_str(&counts(card));
    body.push_str(&timings(summaries));
    body.push_str(&splits(dataset));
    body.push_str(&eval(dataset));
    body.push_str(&recipe(card));
    body.push_str(&other_fields(card));
    body.push_str(&grid(dataset));
    let title = format!("quintet dataset {}", card.recipe["name"].as_str().unwrap_or(""));
    html::page(&title, "", &body)
}
