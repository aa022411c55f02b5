//! The gallery's HTML building blocks: escaping, numbers (never NaN: a value that is not a
//! finite number prints as "–"), tables, the page shell with its stylesheet link and the small
//! self-check every page carries (after loading, it counts the pictures that failed to load,
//! shows a banner if any did, and records the count in `<body data-broken-images>` (and of
//! those not loaded yet, lazy thumbnails out of view, in `data-pending-images`), with the
//! page's element count and milliseconds from navigation to `load` in `data-elements` and
//! `data-load-ms`, which `tests/view.rs` reads back from a headless browser), and the shared
//! stylesheet. No external resources: everything a page needs is in the gallery folder.

use serde_json::Value;

/// `text` with `& < > " '` escaped, for element content and quoted attributes.
pub fn escape(text: &str) -> String {
    let mut out = String::with_capacity(text.len());
    for c in text.chars() {
        match c {
            '&' => out.push_str("&amp;"),
            '<' => out.push_str("&lt;"),
            '>' => out.push_str("&gt;"),
            '"' => out.push_str("&quot;"),
            '\'' => out.push_str("&#39;"),
            c => out.push(c),
        }
    }
    out
}

/// A path segment (a sample id) as it goes into a relative URL: everything but unreserved
/// characters percent-encoded.
pub fn url_segment(segment: &str) -> String {
    let mut out = String::new();
    for b in segment.bytes() {
        if b.is_ascii_alphanumeric() || b"-._~".contains(&b) {
            out.push(b as char);
        } else {
            out.push_str(&format!("%{b:02X}"));
        }
    }
    out
}

/// JSON for a `<script type="application/json">` block: `</` written `<\/` so no string in
/// it can close the element.
pub fn script_json(value: &Value) -> String {
    serde_json::to_string(value).expect("a Value serializes").replace("</", "<\\/")
}

/// A number with `decimals` places, or "–" when it is not finite.
pub fn number(value: f64, decimals: usize) -> String {
    if value.is_finite() {
        format!("{value:.decimals$}")
    } else {
        "–".to_owned()
    }
}

/// A JSON value as a table cell: numbers with up to 4 significant decimals, strings as they
/// are (e.g. eval's "inf"), null as "–", anything else as compact JSON; escaped.
pub fn cell(value: &Value) -> String {
    match value {
        Value::Null => "–".to_owned(),
        Value::Number(n) if n.is_u64() || n.is_i64() => n.to_string(),
        Value::Number(n) => n.as_f64().map_or_else(|| "–".to_owned(), |v| number(v, 4)),
        Value::String(s) => escape(s),
        Value::Bool(b) => b.to_string(),
        other => escape(&other.to_string()),
    }
}

/// A typed record (or part of one) as JSON, for [`json_details`].
pub fn to_json(value: &impl serde::Serialize) -> Value {
    serde_json::to_value(value).expect("a record serializes")
}

/// A table: a header row and rows of cells that are already HTML.
pub fn table(header: &[&str], rows: &[Vec<String>]) -> String {
    let mut html = String::from("<table>");
    if header.iter().any(|h| !h.is_empty()) {
        html.push_str("<thead><tr>");
        for h in header {
            html.push_str(&format!("<th>{}</th>", escape(h)));
        }
        html.push_str("</tr></thead>");
    }
    html.push_str("<tbody>");
    for row in rows {
        html.push_str("<tr>");
        for c in row {
            html.push_str(&format!("<td>{c}</td>"));
        }
        html.push_str("</tr>");
    }
    html.push_str("</tbody></table>\n");
    html
}

/// An eval report's `methods` object (method name → its mean scores) as a table: every
/// metric some method has (PSNR always), the report's units, and the PSNR on the reliable
/// and unreliable pixels where the report splits by region (`crates/interp/src/regions`).
pub fn methods_table(methods: &Value) -> String {
    let columns: [(&str, &[&str]); 9] = [
        ("psnr", &["psnr"]),
        ("ssim", &["ssim"]),
        ("flip", &["flip"]),
        ("smape", &["smape"]),
        ("seconds", &["seconds_per_frame"]),
        ("lpips", &["lpips"]),
        ("vmaf", &["vmaf"]),
        ("psnr reliable", &["regions", "reliable", "psnr"]),
        ("psnr unreliable", &["regions", "unreliable", "psnr"]),
    ];
    fn at<'a>(value: &'a Value, path: &[&str]) -> &'a Value {
        path.iter().fold(value, |v, key| &v[*key])
    }
    let methods = methods.as_object().cloned().unwrap_or_default();
    let present: Vec<(&str, &[&str])> = columns
        .into_iter()
        .filter(|(header, path)| *header == "psnr" || methods.values().any(|v| !at(v, path).is_null()))
        .collect();
    let mut header = vec!["method"];
    header.extend(present.iter().map(|(h, _)| *h));
    let rows: Vec<Vec<String>> = methods
        .iter()
        .map(|(name, v)| std::iter::once(escape(name)).chain(present.iter().map(|(_, p)| cell(at(v, p)))).collect())
        .collect();
    table(&header, &rows)
}

/// Pretty JSON in a collapsed block (for what the page does not lay out field by field).
pub fn json_details(summary: &str, value: &Value) -> String {
    let text = serde_json::to_string_pretty(value).expect("a Value serializes");
    format!("<details><summary>{}</summary><pre>{}</pre></details>\n", escape(summary), escape(&text))
}

/// The self-check of [`page`]: after `load`, the pictures with no pixels.
const SELF_CHECK: &str = "<script>window.addEventListener('load',function(){\
var n=0,p=0;for(var i of document.images){if(!i.complete)p++;else if(i.naturalWidth===0)n++;}\
document.body.dataset.brokenImages=String(n);document.body.dataset.pendingImages=String(p);\
document.body.dataset.elements=String(document.getElementsByTagName('*').length);\
document.body.dataset.loadMs=String(Math.round(performance.now()));\
if(n>0){var b=document.createElement('p');b.className='broken';\
b.textContent=n+' picture(s) failed to load: run `quintet view` again to rewrite them.';\
document.body.prepend(b);}});</script>\n";

/// A whole page: `root` is the relative path to the gallery's folder ("" or "../../").
pub fn page(title: &str, root: &str, body: &str) -> String {
    format!(
        "<!DOCTYPE html>\n<html lang=\"en\"><head><meta charset=\"utf-8\">\
         <meta name=\"viewport\" content=\"width=device-width, initial-scale=1\">\
         <title>{}</title><link rel=\"stylesheet\" href=\"{root}style.css\"></head>\n\
         <body data-broken-images=\"\">\n{body}{SELF_CHECK}</body></html>\n",
        escape(title)
    )
}

/// `style.css`, shared by every page.
pub const STYLE: &str = "\
body{font:14px/1.4 system-ui,sans-serif;margin:0 auto;padding:12px 20px;max-width:1400px;background:#fafafa;color:#222}
h1{font-size:22px;margin:8px 0}h2{font-size:17px;margin:22px 0 8px;border-bottom:1px solid #ddd}
a{color:#0645ad}table{border-collapse:collapse;margin:6px 0}
th,td{border:1px solid #ccc;padding:3px 7px;text-align:left;vertical-align:top}th{background:#eee}
td.num{text-align:right}pre{background:#f0f0f0;padding:8px;overflow:auto;max-height:400px}
.broken{background:#c00;color:#fff;padding:6px}
.controls{margin:8px 0}.controls select,.controls button{margin-right:8px}
#grid{display:flex;flex-wrap:wrap;gap:8px}
.tile{display:block;width:192px;text-decoration:none;color:#222;font-size:12px}
.tile img{display:block;max-width:192px;background:#ddd}
.pix td{padding:2px;text-align:center;font-size:12px}
.pix img{display:block;width:160px;height:auto;image-rendering:pixelated}
.legend{display:flex;gap:24px;align-items:center;margin:8px 0}
.legend img{image-rendering:auto}.muted{color:#777}
";

#[cfg(test)]
mod tests {
    use super::*;
    use serde_json::json;

    #[test]
    fn escapes_and_never_prints_nan() {
        assert_eq!(escape("<a href=\"x\">&'"), "&lt;a href=&quot;x&quot;&gt;&amp;&#39;");
        assert_eq!(url_segment("kitchen v2/1"), "kitchen%20v2%2F1");
        assert_eq!(number(f64::NAN, 2), "–");
        assert_eq!(number(1.234_56, 2), "1.23");
        assert_eq!(cell(&json!("inf")), "inf");
        assert_eq!(cell(&json!(null)), "–");
        assert_eq!(cell(&json!(3)), "3");
        assert_eq!(script_json(&json!({"id": "</script><b>"})), r#"{"id":"<\/script><b>"}"#);
    }

    #[test]
    fn the_methods_table_shows_the_reliability_split_only_where_the_report_has_it() {
        let plain = json!({"blend": {"psnr": 30.0, "seconds_per_frame": 0.1}});
        assert!(!methods_table(&plain).contains("reliable"));
        let split =
            json!({"blend": {"psnr": 30.0, "regions": {"reliable": {"psnr": 31.5}, "unreliable": {"psnr": "inf"}}}});
        let html = methods_table(&split);
        assert!(html.contains("<th>psnr reliable</th><th>psnr unreliable</th>"), "{html}");
        assert!(html.contains("<td>31.5000</td><td>inf</td>"), "{html}");
    }
}
