//! The random draws match the distributions of Algorithm 1.

use quintet_flowgen::dist::sample_rng;
use quintet_flowgen::flow;
use quintet_flowgen::generator::{Generator, Outlines, Textures};
use quintet_flowgen::grid::Size;
use quintet_flowgen::recipe::Recipe;

/// ln Γ(x) by the Lanczos approximation (g = 7, n = 9).
fn ln_gamma(x: f64) -> f64 {
    const C: [f64; 9] = [
        0.999_999_999_999_809_9,
        676.5203681218851,
        -1259.1392167224028,
        771.323_428_777_653_1,
        -176.615_029_162_140_6,
        12.507343278686905,
        -0.13857109526572012,
        9.984_369_578_019_572e-6,
        1.5056327351493116e-7,
    ];
    let x = x - 1.0;
    let t = x + 7.5;
    let s: f64 = C[0] + C[1..].iter().enumerate().map(|(i, c)| c / (x + i as f64 + 1.0)).sum::<f64>();
    0.5 * (2.0 * std::f64::consts::PI).ln() + (x + 0.5) * t.ln() - t + s.ln()
}

/// CDF of Gamma(shape, scale): the regularized lower incomplete gamma function, by its series.
fn gamma_cdf(x: f64, shape: f64, scale: f64) -> f64 {
    let z = x / scale;
    if z <= 0.0 {
        return 0.0;
    }
    let (mut term, mut sum) = (1.0 / shape, 1.0 / shape);
    for n in 1..2000 {
        term *= z / (shape + n as f64);
        sum += term;
        if term < sum * 1e-15 {
            break;
        }
    }
    (sum.ln() + shape * z.ln() - z - ln_gamma(shape)).exp().min(1.0)
}

/// Kolmogorov–Smirnov statistic of `values` against `cdf`.
fn ks_statistic(mut values: Vec<f64>, cdf: impl Fn(f64) -> f64) -> f64 {
    values.sort_by(f64::total_cmp);
    let n = values.len() as f64;
    values.iter().enumerate().fold(0.0f64, |d, (i, &v)| {
        let f = cdf(v);
        d.max((f - i as f64 / n).abs()).max(((i + 1) as f64 / n - f).abs())
    })
}

/// Asserts a frequency is within 4 binomial standard deviations of `p`.
fn assert_frequency(name: &str, hits: usize, n: usize, p: f64) {
    let f = hits as f64 / n as f64;
    let sd = (p * (1.0 - p) / n as f64).sqrt();
    println!("{name}: {hits}/{n} = {f:.4} (expected {p:.4} ± {sd:.4})");
    assert!((f - p).abs() < 4.0 * sd, "{name}: frequency {f} vs {p}");
}

/// Chi-square statistic of integer draws against the uniform distribution on `lo..=hi`.
fn chi_square_uniform(draws: &[u32], lo: u32, hi: u32) -> f64 {
    let k = (hi - lo + 1) as usize;
    let mut counts = vec![0usize; k];
    for &d in draws {
        assert!((lo..=hi).contains(&d), "draw {d} outside {lo}..={hi}");
        counts[(d - lo) as usize] += 1;
    }
    let expected = draws.len() as f64 / k as f64;
    counts.iter().map(|&c| (c as f64 - expected).powi(2) / expected).sum()
}

#[test]
fn flow_draws_match_the_recipe() {
    let recipe = Recipe::default();
    let size = Size { w: 512, h: 384 };
    let n = 20_000;
    let draws: Vec<_> = (0..n).map(|i| flow::draw(&mut sample_rng(7, i), &recipe, size)).collect();

    let magnitudes: Vec<f64> = draws.iter().map(|d| d.uniform[0].hypot(d.uniform[1])).collect();
    let mean = magnitudes.iter().sum::<f64>() / n as f64;
    let sd = 1.2f64.sqrt() * 25.0 / (n as f64).sqrt();
    println!("uniform magnitude mean {mean:.3} (expected 30 ± {sd:.3})");
    assert!((mean - 30.0).abs() < 4.0 * sd);
    let d = ks_statistic(magnitudes, |x| gamma_cdf(x, 1.2, 25.0));
    let critical = 1.63 / (n as f64).sqrt(); // α = 0.01
    println!("KS statistic vs Gamma(1.2, 25): {d:.5} (critical at 1%: {critical:.5})");
    assert!(d < critical);

    assert_frequency("zoom", draws.iter().filter(|d| d.zoom.is_some()).count(), n as usize, 0.25);
    assert_frequency("rotation", draws.iter().filter(|d| d.rotation.is_some()).count(), n as usize, 0.125);
    assert_frequency("local", draws.iter().filter(|d| d.local.is_some()).count(), n as usize, 0.5);

    let zoom: Vec<f64> = draws.iter().filter_map(|d| d.zoom.map(|z| z.factor)).collect();
    let zoom_sd = (zoom.iter().map(|f| f * f).sum::<f64>() / zoom.len() as f64).sqrt();
    println!("zoom factor sd {zoom_sd:.4} (expected 0.2)");
    assert!((zoom_sd - 0.2).abs() < 0.01);
    let grids: Vec<u32> = draws.iter().filter_map(|d| d.local.as_ref().map(|g| g.k as u32)).collect();
    let chi = chi_square_uniform(&grids, 2, 5);
    println!("local grid k: chi-square {chi:.2} with 3 dof (1% critical 11.34)");
    assert!(chi < 11.34);
    let local: Vec<f64> = draws
        .iter()
        .filter_map(|d| d.local.as_ref())
        .flat_map(|g| g.vectors.iter().map(|v| v[0].hypot(v[1])))
        .collect();
    let d = ks_statistic(local.clone(), |x| gamma_cdf(x, 1.1, 15.0));
    println!("KS statistic of local magnitudes vs Gamma(1.1, 15): {d:.5} over {}", local.len());
    assert!(d < 1.63 / (local.len() as f64).sqrt());
}

#[test]
fn gamma_cdf_is_right() {
    // Exponential special case and a tabulated value.
    assert!((gamma_cdf(25.0, 1.0, 25.0) - (1.0 - (-1.0f64).exp())).abs() < 1e-12);
    assert!((gamma_cdf(2.0, 2.0, 1.0) - (1.0 - 3.0 * (-2.0f64).exp())).abs() < 1e-12);
}

#[test]
fn layer_counts_and_depth_offsets_are_uniform() {
    let generator = Generator {
        recipe: Recipe::default(),
        seed: 3,
        size: Size { w: 8, h: 6 },
        textures: Textures::Procedural,
        outlines: Outlines::Procedural,
    };
    let reports: Vec<_> = (0..2200).map(|i| generator.sample(i).unwrap().report).collect();
    let layers: Vec<u32> = reports.iter().map(|r| r.added_layers).collect();
    let chi = chi_square_uniform(&layers, 5, 15);
    println!(
        "added layers: chi-square {chi:.2} with 10 dof (1% critical 23.21), mean {:.3} (expected 10)",
        layers.iter().sum::<u32>() as f64 / layers.len() as f64
    );
    assert!(chi < 23.21);
    for r in &reports {
        assert_eq!(r.depth_offsets.len() as u32, r.added_layers);
        assert_eq!(r.flows.len() as u32, r.added_layers + 1);
    }
    let offsets: Vec<u32> = reports.iter().flat_map(|r| r.depth_offsets.iter().copied()).collect();
    let chi = chi_square_uniform(&offsets, 0, 20);
    println!("depth offsets: {} draws, chi-square {chi:.2} with 20 dof (1% critical 37.57)", offsets.len());
    assert!(chi < 37.57);
}
