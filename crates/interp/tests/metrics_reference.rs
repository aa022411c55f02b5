//! quintet's metrics against scikit-image and flip-evaluator on the fixtures written by
//! `python/reference/make_metric_fixtures.py`.

use std::path::{Path, PathBuf};

use quintet_interp::display::load_display_image;
use quintet_interp::metrics::{Metrics, SMAPE_EPSILON};
use serde_json::Value;

fn fixtures() -> PathBuf {
    Path::new(env!("CARGO_MANIFEST_DIR")).join("tests/fixtures")
}

fn number(entry: &Value, key: &str) -> f64 {
    match &entry[key] {
        Value::String(s) if s == "inf" => f64::INFINITY,
        value => value.as_f64().unwrap_or_else(|| panic!("{key} in {entry}")),
    }
}

#[test]
fn metrics_match_reference_implementations() {
    let document: Value =
        serde_json::from_str(&std::fs::read_to_string(fixtures().join("metrics.json")).unwrap()).unwrap();
    assert_eq!(document["smape_epsilon"].as_f64(), Some(SMAPE_EPSILON));
    let pairs = document["pairs"].as_array().unwrap();
    assert!(pairs.len() >= 5);
    for entry in pairs {
        let load = |key: &str| load_display_image(&fixtures().join(entry[key].as_str().unwrap()));
        let got = Metrics::compute(&load("reference").unwrap(), &load("test").unwrap()).unwrap();
        let name = &entry["name"];
        let expected_psnr = number(entry, "psnr");
        if expected_psnr.is_infinite() {
            assert_eq!(got.psnr, f64::INFINITY, "{name}");
        } else {
            assert!((got.psnr - expected_psnr).abs() < 1e-6, "{name}: psnr {got:?}");
        }
        for (key, value, tolerance) in [("ssim", got.ssim, 1e-4), ("smape", got.smape, 1e-6), ("flip", got.flip, 1e-3)]
        {
            let expected = number(entry, key);
            println!("{name} {key}: quintet {value:.7} reference {expected:.7} diff {:.2e}", (value - expected).abs());
            assert!((value - expected).abs() < tolerance, "{name}: {key} {value} vs {expected}");
        }
    }
}
