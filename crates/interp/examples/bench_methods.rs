//! Times every interpolation method on a synthetic 1280 × 780 quintuplet (frame 2 from keys
//! 0 and 4) and prints the median wall time of several runs, the CPU time per run (all
//! threads; on Linux, from /proc, to tell a busy machine from a slow method) and the PSNR.
//!
//! `cargo run --release -p quintet-interp --example bench_methods [RUNS [METHOD...]]`
//! (all methods unless some are named).

use clap::ValueEnum;
use quintet_interp::methods::Method;
use quintet_interp::metrics::psnr;
use quintet_interp::synthetic::Scene;
use quintet_interp::tonemap::aces_srgb;

fn main() -> anyhow::Result<()> {
    let args: Vec<String> = std::env::args().skip(1).collect();
    let runs: usize = match args.first() {
        Some(text) => text.parse().map_err(|_| anyhow::anyhow!("RUNS must be a whole number, got `{text}`"))?,
        None => 7,
    };
    let methods = match args.get(1..).filter(|names| !names.is_empty()) {
        Some(names) => names
            .iter()
            .map(|name| Method::from_str(name, true).map_err(|e| anyhow::anyhow!("{e}")))
            .collect::<anyhow::Result<Vec<_>>>()?,
        None => Method::ALL.to_vec(),
    };
    let (width, height) = (1280, 780);
    let quintuplet = Scene::occluding_planes(width, height, 8.0).quintuplet();
    let truth = aces_srgb(&quintuplet.frame(2).color);
    println!(
        "{width}x{height}, frame 2 from keys 0,4, {} rayon threads, median of {runs} runs after one warm-up",
        rayon::current_num_threads()
    );
    println!("{:<11} {:>10} {:>12} {:>10}", "method", "median ms", "CPU ms/run", "PSNR dB");
    for method in methods {
        let (color, _) = method.run(&quintuplet, [0, 4], 2)?;
        let cpu_before = process_cpu_seconds();
        let mut times = (0..runs)
            .map(|_| method.run(&quintuplet, [0, 4], 2).map(|(_, seconds)| seconds))
            .collect::<anyhow::Result<Vec<f64>>>()?;
        let cpu = match (cpu_before, process_cpu_seconds()) {
            (Some(before), Some(after)) => format!("{:.1}", (after - before) * 1e3 / runs as f64),
            _ => "n/a".to_owned(),
        };
        times.sort_by(f64::total_cmp);
        let median = times[times.len() / 2];
        let quality = psnr(&truth, &aces_srgb(&color));
        println!("{:<11} {:>10.1} {:>12} {:>10.2}", method.name(), median * 1e3, cpu, quality);
    }
    Ok(())
}

/// CPU time of all threads of this process so far, from /proc/self/task/*/schedstat (Linux).
fn process_cpu_seconds() -> Option<f64> {
    let mut nanoseconds = 0u64;
    for task in std::fs::read_dir("/proc/self/task").ok()? {
        let stat = std::fs::read_to_string(task.ok()?.path().join("schedstat")).ok()?;
        nanoseconds += stat.split_whitespace().next()?.parse::<u64>().ok()?;
    }
    Some(nanoseconds as f64 * 1e-9)
}
