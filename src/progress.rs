//! Progress of a long run, for a person at a terminal and for a cluster's log alike.
//!
//! On a terminal, indicatif's bar. Anywhere else (Slurm writes stderr to a file, where the bar
//! hides itself) plain lines: one at each finished sample and one at least every 30 s, each
//! with done/total, accepted/rejected, samples per hour and an `ETA`, so a log read long after
//! still tells how far the run got and when it will end.

use std::io::IsTerminal;
use std::sync::atomic::{AtomicBool, Ordering};
use std::sync::{Arc, Mutex, Weak};
use std::time::{Duration, Instant};

/// How often a plain line is printed when nothing finishes.
const PLAIN_EVERY: Duration = Duration::from_secs(30);

/// Counts of a run so far.
#[derive(Debug, Clone, Copy, Default, PartialEq, Eq)]
pub struct Counts {
    pub accepted: u64,
    pub rejected: u64,
}

/// The progress of one run over `total` samples; clones share it.
#[derive(Clone)]
pub struct Progress {
    inner: Arc<Inner>,
}

struct Inner {
    total: u64,
    start: Instant,
    counts: Mutex<Counts>,
    bar: Option<indicatif::ProgressBar>,
    finished: AtomicBool,
}

impl Progress {
    /// A bar when stderr is a terminal, plain lines otherwise.
    pub fn start(total: u64) -> Progress {
        Progress::with_terminal(total, std::io::stderr().is_terminal())
    }

    fn with_terminal(total: u64, terminal: bool) -> Progress {
        let bar = terminal.then(|| {
            indicatif::ProgressBar::new(total).with_style(
                indicatif::ProgressStyle::with_template(
                    "{elapsed_precise} [{bar:30}] {pos}/{len} variants, {per_sec}, ETA {eta} {msg}",
                )
                .expect("valid template"),
            )
        });
        let progress = Progress {
            inner: Arc::new(Inner {
                total,
                start: Instant::now(),
                counts: Mutex::default(),
                bar,
                finished: AtomicBool::new(false),
            }),
        };
        if !terminal {
            // A weak handle: the lines stop when the run ends, finished or not.
            let ticker = Arc::downgrade(&progress.inner);
            std::thread::spawn(move || tick_plain(ticker));
        }
        progress
    }

    /// Counts one finished sample: kept, or rejected with `reason`.
    pub fn finished(&self, id: &str, rejection: Option<&str>) {
        let counts = {
            let mut counts = self.inner.counts.lock().expect("progress lock");
            match rejection {
                None => counts.accepted += 1,
                Some(_) => counts.rejected += 1,
            }
            *counts
        };
        let what = match rejection {
            None => format!("{id} kept"),
            Some(reason) => format!("{id} rejected: {reason}"),
        };
        match &self.inner.bar {
            Some(bar) => {
                bar.set_message(what);
                bar.inc(1);
            }
            None => eprintln!("{}", self.inner.line(counts, self.inner.start.elapsed(), &what)),
        }
    }

    /// Ends the bar or the plain lines.
    pub fn finish(&self) {
        self.inner.finished.store(true, Ordering::SeqCst);
        if let Some(bar) = &self.inner.bar {
            bar.finish();
        }
    }
}

/// Prints a plain line every [`PLAIN_EVERY`] until the run finishes or its progress is gone.
fn tick_plain(inner: Weak<Inner>) {
    let mut last = Instant::now();
    loop {
        std::thread::sleep(Duration::from_millis(250));
        let Some(inner) = inner.upgrade() else { return };
        if inner.finished.load(Ordering::SeqCst) {
            return;
        }
        if last.elapsed() >= PLAIN_EVERY {
            let counts = *inner.counts.lock().expect("progress lock");
            eprintln!("{}", inner.line(counts, inner.start.elapsed(), "working"));
            last = Instant::now();
        }
    }
}

impl Inner {
    /// `quintet: 3/9 done (2 accepted, 1 rejected), 41.2 samples/h, ETA 0:12:31, 0:05:00 elapsed; <what>`.
    fn line(&self, counts: Counts, elapsed: Duration, what: &str) -> String {
        let done = counts.accepted + counts.rejected;
        let hours = elapsed.as_secs_f64() / 3600.0;
        let rate = if hours > 0.0 { done as f64 / hours } else { 0.0 };
        let eta = match (done, rate > 0.0) {
            (d, _) if d >= self.total => "0:00:00".to_string(),
            (_, true) => clock((self.total - done) as f64 / rate * 3600.0),
            (_, false) => "unknown".to_string(),
        };
        format!(
            "quintet: {done}/{} done ({} accepted, {} rejected), {rate:.1} samples/h, ETA {eta}, {} elapsed; {what}",
            self.total,
            counts.accepted,
            counts.rejected,
            clock(elapsed.as_secs_f64()),
        )
    }
}

/// Seconds as `H:MM:SS`.
fn clock(seconds: f64) -> String {
    let s = seconds.max(0.0).round() as u64;
    format!("{}:{:02}:{:02}", s / 3600, s / 60 % 60, s % 60)
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn a_plain_line_has_counts_rate_and_eta() {
        let progress = Progress::with_terminal(10, false);
        let line = progress.inner.line(Counts { accepted: 2, rejected: 1 }, Duration::from_secs(360), "x kept");
        progress.finish();
        assert_eq!(
            line,
            "quintet: 3/10 done (2 accepted, 1 rejected), 30.0 samples/h, ETA 0:14:00, 0:06:00 elapsed; x kept"
        );
    }

    #[test]
    fn eta_before_anything_finished_and_after_everything() {
        let progress = Progress::with_terminal(2, false);
        assert!(progress.inner.line(Counts::default(), Duration::ZERO, "working").contains("ETA unknown"));
        assert!(progress
            .inner
            .line(Counts { accepted: 2, rejected: 0 }, Duration::from_secs(1), "")
            .contains("ETA 0:00:00"));
        progress.finish();
    }
}
