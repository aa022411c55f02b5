//! `quintet flowgen`: the command-line surface of the flow-set generator.

use crate::card::Card;
use crate::channels::{channels, layout, Channel};
use crate::coco::Coco;
use crate::exr_write::ExrEncoder;
use crate::files::{sample_path, WriteBehind};
use crate::generator::{Generator, Outlines, StepTimes, Textures};
use crate::grid::Size;
use crate::recipe::Recipe;
use crate::source::Dataset;
use crate::stream;
use anyhow::{bail, Context};
use indicatif::{ProgressBar, ProgressStyle};
use std::cell::RefCell;
use std::io::Write;
use std::path::{Path, PathBuf};
use std::sync::Mutex;
use std::time::{Duration, Instant};

/// Options of `quintet flowgen`: generate the layered synthetic optical-flow data set
/// (supplementary Algorithm 1) as EXR files, or stream it to stdout for live training.
#[derive(Debug, clap::Args)]
pub struct FlowgenArgs {
    /// Output directory: gets `flowset.json` and `samples/<index, 6 digits>.exr`. Rerunning with
    /// the same options resumes (complete samples are skipped). Not used with --stream.
    #[arg(long, required_unless_present = "stream", conflicts_with = "stream")]
    pub out: Option<PathBuf>,
    /// Number of samples (indices --start .. --start + count).
    #[arg(long)]
    pub count: u64,
    /// First sample index; any index range can be generated anywhere and merged later.
    #[arg(long, default_value_t = 0)]
    pub start: u64,
    /// Data set seed; a sample is a pure function of (recipe, seed, index).
    #[arg(long, default_value_t = 0)]
    pub seed: u64,
    /// Static images from a data set written by `quintet generate`
    /// (DIR/samples/<id>/frame_K.exr); procedural textures when absent.
    #[arg(long, value_name = "DATASET")]
    pub source: Option<PathBuf>,
    /// Object outlines from an MS-COCO instances JSON (e.g. annotations/instances_train2017.json);
    /// procedural star and blob outlines when absent.
    #[arg(long, value_name = "FILE")]
    pub coco: Option<PathBuf>,
    /// Sample resolution, WIDTHxHEIGHT.
    #[arg(long, default_value = "512x384", value_parser = parse_resolution)]
    pub resolution: Size,
    /// Worker threads (default: all cores). Outputs do not depend on it.
    #[arg(long)]
    pub jobs: Option<usize>,
    /// Recipe JSON overriding the algorithm's parameters (fields as in flowset.json's "recipe";
    /// missing ones take the paper's values).
    #[arg(long, value_name = "FILE")]
    pub recipe: Option<PathBuf>,
    /// Write samples to stdout in the stream framing of docs/flowgen.md instead of files.
    #[arg(long)]
    pub stream: bool,
    /// Print where the time went (per step, per sample) to stderr at the end.
    #[arg(long)]
    pub timings: bool,
}

/// Parses `WIDTHxHEIGHT`.
fn parse_resolution(s: &str) -> Result<Size, String> {
    let (w, h) = crate::grid::parse_resolution(s, "512x384")?;
    Ok(Size { w: w as usize, h: h as usize })
}

/// Runs `quintet flowgen`.
pub fn run(args: &FlowgenArgs) -> anyhow::Result<()> {
    let generator = generator(args)?;
    let end = args.start.checked_add(args.count).context("--start + --count overflows")?;
    let jobs = match args.jobs {
        Some(0) => bail!("--jobs 0: give at least 1 worker thread"),
        Some(n) => n,
        None => std::thread::available_parallelism().map_or(1, |n| n.get()),
    };
    let totals = Mutex::new(Totals::default());
    let clock = Instant::now();
    match &args.out {
        Some(out) => write_files(&generator, out, args.start, end, jobs, &totals)?,
        None => write_stream(&generator, args.start, end, jobs, &totals, std::io::stdout().lock())?,
    }
    if args.timings {
        totals.into_inner().expect("no panic while holding the lock").print(clock.elapsed(), jobs);
    }
    Ok(())
}

/// The generator the options describe.
fn generator(args: &FlowgenArgs) -> anyhow::Result<Generator> {
    let recipe = match &args.recipe {
        Some(path) => Recipe::from_file(path)?,
        None => Recipe::default(),
    };
    let textures = match &args.source {
        Some(dir) => Textures::Dataset(Dataset::open(dir)?),
        None => Textures::Procedural,
    };
    let outlines = match &args.coco {
        Some(path) => Outlines::Coco { path: path.clone(), coco: Coco::open(path)? },
        None => Outlines::Procedural,
    };
    Ok(Generator { recipe, seed: args.seed, size: args.resolution, textures, outlines })
}

thread_local! {
    /// A worker thread's EXR encoder, kept from one sample to the next so that its block
    /// buffers are faulted in once per thread.
    static ENCODER: RefCell<ExrEncoder> = RefCell::default();
}

/// Generates the missing samples of `[start, end)` into `out`, each written atomically, with
/// [`generate_in_order`]: the workers encode the samples and this thread writes the files, so
/// that a write that waits for the disk holds up no worker (in runs of 720 samples a write
/// took 5.0–6.9 ms, of which about 3 ms are CPU time, the copy into the page cache).
fn write_files(
    generator: &Generator,
    out: &Path,
    start: u64,
    end: u64,
    jobs: usize,
    totals: &Mutex<Totals>,
) -> anyhow::Result<()> {
    let samples = out.join("samples");
    std::fs::create_dir_all(&samples).with_context(|| format!("cannot create {}", samples.display()))?;
    Card::new(generator, start, end).write_merged(out)?;
    let pending: Vec<u64> = (start..end).filter(|&i| !sample_path(out, i).exists()).collect();
    let bar = progress(end - start);
    bar.inc(end - start - pending.len() as u64);
    let files = WriteBehind::default();
    generate_in_order(
        generator,
        pending.len() as u64,
        |k| pending[k as usize],
        jobs,
        totals,
        &bar,
        // The buffer only grows (see `ExrEncoder::encode`): the file is its first `length` bytes.
        |_, channels, file| ENCODER.with_borrow_mut(|encoder| encoder.encode(generator.size, channels, file)),
        |index, file| files.write(&sample_path(out, index), file),
    )?;
    bar.finish();
    Ok(())
}

/// Streams `[start, end)` to `out` (stdout) in index order with [`generate_in_order`]. A
/// closed pipe (the consumer stopped reading) ends the stream quietly.
fn write_stream(
    generator: &Generator,
    start: u64,
    end: u64,
    jobs: usize,
    totals: &Mutex<Totals>,
    out: impl Write,
) -> anyhow::Result<()> {
    let mut out = std::io::BufWriter::with_capacity(1 << 20, out);
    let bar = progress(end - start);
    let result = (|| -> anyhow::Result<()> {
        stream::write_header(&mut out, generator.size, &layout(generator.has_normals()))?;
        generate_in_order(
            generator,
            end - start,
            |k| start + k,
            jobs,
            totals,
            &bar,
            |index, channels, frame| {
                stream::encode_sample(index, channels, frame);
                frame.len()
            },
            |_, frame| Ok(out.write_all(frame)?),
        )?;
        out.flush()?;
        Ok(())
    })();
    bar.finish();
    match result {
        Err(e) if e.downcast_ref::<std::io::Error>().is_some_and(|e| e.kind() == std::io::ErrorKind::BrokenPipe) => {
            Ok(())
        }
        other => other,
    }
}

/// Generates the samples `index(0) .. index(count − 1)` on `jobs` worker threads and hands
/// them to `write` on this thread in that order. A worker encodes its sample's channels
/// with `encode` into a buffer (the bytes to write are its first `encode` returns), and
/// takes the next sample as soon as it is done with one, at most `2 × jobs` ahead of the
/// writing, so no worker waits for the others (a batch at a time left cores idle until its
/// slowest sample was done) nor for the writing, unless it falls that far behind. The first
/// error, a sample's or the writer's, stops the workers (they finish the sample in hand) and
/// is returned.
#[allow(clippy::too_many_arguments)]
fn generate_in_order(
    generator: &Generator,
    count: u64,
    index: impl Fn(u64) -> u64 + Sync,
    jobs: usize,
    totals: &Mutex<Totals>,
    bar: &ProgressBar,
    encode: impl Fn(u64, &[Channel], &mut Vec<u8>) -> usize + Sync,
    mut write: impl FnMut(u64, &[u8]) -> anyhow::Result<()>,
) -> anyhow::Result<()> {
    let queue = HandOver::new(2 * jobs as u64);
    std::thread::scope(|scope| {
        for _ in 0..jobs {
            scope.spawn(|| {
                while let Some((k, mut buffer)) = queue.claim(count) {
                    let make = || {
                        let index = index(k);
                        let sample = generator.sample(index)?;
                        let clock = Instant::now();
                        let length = encode(index, &channels(&sample.composite), &mut buffer);
                        let mut totals = totals.lock().expect("no panic while holding the lock");
                        totals.add(&sample.report.times, clock.elapsed(), Duration::ZERO);
                        Ok((buffer, length))
                    };
                    // A panic becomes the sample's error, so that the writer does not wait for it forever.
                    let made = std::panic::catch_unwind(std::panic::AssertUnwindSafe(make))
                        .unwrap_or_else(|_| Err(anyhow::anyhow!("generating sample {} panicked", index(k))));
                    queue.finish(k, made);
                }
            });
        }
        let written = (0..count).try_for_each(|k| {
            let (buffer, length) = queue.take(k)?;
            let clock = Instant::now();
            write(index(k), &buffer[..length])?;
            totals.lock().expect("no panic while holding the lock").write += clock.elapsed();
            queue.recycle(buffer);
            bar.inc(1);
            anyhow::Ok(())
        });
        // Stops the workers after an error, too.
        queue.close();
        written
    })
}

/// The hand-over between the workers of [`generate_in_order`] and its writer: which position
/// is generated next, the samples done but not yet written, and buffers to reuse (a fresh
/// file- or frame-sized buffer per sample would be faulted in every time).
struct HandOver {
    state: Mutex<HandOverState>,
    changed: std::sync::Condvar,
    ahead: u64,
}

/// A generated sample's buffer and the length of its bytes, or why it could not be made.
type Made = anyhow::Result<(Vec<u8>, usize)>;

struct HandOverState {
    /// The next position a worker takes.
    next: u64,
    /// The next position the writer takes.
    writing: u64,
    /// The samples made and not yet taken by the writer.
    done: std::collections::BTreeMap<u64, Made>,
    /// Written samples' buffers, for the next samples.
    spare: Vec<Vec<u8>>,
    /// Set when the writer is done or has failed: workers take no more positions.
    closed: bool,
}

impl HandOver {
    fn new(ahead: u64) -> HandOver {
        let state = HandOverState { next: 0, writing: 0, done: Default::default(), spare: Vec::new(), closed: false };
        HandOver { state: Mutex::new(state), changed: Default::default(), ahead }
    }

    fn lock(&self) -> std::sync::MutexGuard<'_, HandOverState> {
        self.state.lock().expect("no panic while holding the lock")
    }

    fn wait<'a>(&self, state: std::sync::MutexGuard<'a, HandOverState>) -> std::sync::MutexGuard<'a, HandOverState> {
        self.changed.wait(state).expect("no panic while holding the lock")
    }

    /// The next position to generate below `count` with a buffer for it, once it is fewer
    /// than `ahead` past the writer; none when all are taken or the hand-over is closed.
    fn claim(&self, count: u64) -> Option<(u64, Vec<u8>)> {
        let mut state = self.lock();
        while !state.closed && state.next < count && state.next >= state.writing + self.ahead {
            state = self.wait(state);
        }
        if state.closed || state.next >= count {
            return None;
        }
        let k = state.next;
        state.next += 1;
        Some((k, state.spare.pop().unwrap_or_default()))
    }

    /// Hands over the sample at position `k` (or why it could not be made).
    fn finish(&self, k: u64, made: Made) {
        self.lock().done.insert(k, made);
        self.changed.notify_all();
    }

    /// The sample at position `k`, the writer's next, once it is done.
    fn take(&self, k: u64) -> Made {
        let mut state = self.lock();
        loop {
            if let Some(made) = state.done.remove(&k) {
                state.writing = k + 1;
                self.changed.notify_all();
                return made;
            }
            state = self.wait(state);
        }
    }

    /// Keeps a written sample's buffer for a later sample.
    fn recycle(&self, buffer: Vec<u8>) {
        self.lock().spare.push(buffer);
    }

    /// Lets every worker stop.
    fn close(&self) {
        self.lock().closed = true;
        self.changed.notify_all();
    }
}

/// A progress bar on stderr (hidden when stderr is not a terminal).
fn progress(len: u64) -> ProgressBar {
    let bar = ProgressBar::new(len);
    bar.set_style(
        ProgressStyle::with_template("{bar:40} {pos}/{len} samples  {per_sec}  eta {eta}").expect("valid template"),
    );
    bar
}

/// Where the time of a run went, summed over samples (CPU time of the workers).
#[derive(Debug, Default)]
struct Totals {
    samples: u64,
    steps: StepTimes,
    encode: Duration,
    write: Duration,
}

impl Totals {
    fn add(&mut self, steps: &StepTimes, encode: Duration, write: Duration) {
        self.samples += 1;
        self.steps.add(steps);
        self.encode += encode;
        self.write += write;
    }

    fn print(&self, wall: Duration, jobs: usize) {
        let n = self.samples.max(1) as f64;
        let ms = |d: Duration| d.as_secs_f64() * 1e3 / n;
        eprintln!(
            "timings: {} samples in {:.2} s with {jobs} jobs = {:.2} samples/s; per sample (ms of one worker): \
             textures {:.1}, outlines {:.1}, flows+project {:.1}, warp+merge {:.1}, encode {:.1}, write {:.1}",
            self.samples,
            wall.as_secs_f64(),
            self.samples as f64 / wall.as_secs_f64(),
            ms(self.steps.textures),
            ms(self.steps.outlines),
            ms(self.steps.flows),
            ms(self.steps.merge),
            ms(self.encode),
            ms(self.write),
        );
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    fn generator(size: Size) -> Generator {
        Generator {
            recipe: Recipe::default(),
            seed: 4,
            size,
            textures: Textures::Procedural,
            outlines: Outlines::Procedural,
        }
    }

    const SMALL: Size = Size { w: 24, h: 16 };

    fn stream(size: Size, jobs: usize, out: impl Write) -> anyhow::Result<()> {
        write_stream(&generator(size), 3, 12, jobs, &Mutex::default(), out)
    }

    #[test]
    fn the_stream_holds_every_sample_in_index_order_whatever_the_worker_count() {
        let generator = generator(SMALL);
        let mut expected = Vec::new();
        stream::write_header(&mut expected, generator.size, &layout(false)).unwrap();
        let mut frame = Vec::new();
        for index in 3..12 {
            stream::encode_sample(index, &channels(&generator.sample(index).unwrap().composite), &mut frame);
            expected.extend_from_slice(&frame);
        }
        for jobs in [1, 2, 5] {
            let mut out = Vec::new();
            stream(SMALL, jobs, &mut out).unwrap();
            assert!(out == expected, "{jobs} workers");
        }
    }

    /// The EXR file of sample `index`, encoded on its own.
    fn encoded(generator: &Generator, index: u64) -> Vec<u8> {
        let mut file = Vec::new();
        let length = ExrEncoder::default().encode(
            generator.size,
            &channels(&generator.sample(index).unwrap().composite),
            &mut file,
        );
        file.truncate(length);
        file
    }

    #[test]
    fn the_files_are_the_samples_whatever_the_worker_count_and_a_rerun_redoes_only_missing_ones() {
        let generator = generator(SMALL);
        for jobs in [1, 3] {
            let dir = tempfile::tempdir().unwrap();
            write_files(&generator, dir.path(), 3, 12, jobs, &Mutex::default()).unwrap();
            for index in 3..12 {
                assert!(
                    std::fs::read(sample_path(dir.path(), index)).unwrap() == encoded(&generator, index),
                    "{jobs} workers, sample {index}"
                );
            }
            std::fs::remove_file(sample_path(dir.path(), 7)).unwrap();
            let totals = Mutex::default();
            write_files(&generator, dir.path(), 3, 12, jobs, &totals).unwrap();
            assert_eq!(totals.into_inner().unwrap().samples, 1, "only the missing sample is generated again");
            assert!(std::fs::read(sample_path(dir.path(), 7)).unwrap() == encoded(&generator, 7));
        }
    }

    #[test]
    fn a_failed_write_stops_the_run_with_its_error_and_leaves_only_whole_files() {
        let generator = generator(SMALL);
        for jobs in [1, 3] {
            let dir = tempfile::tempdir().unwrap();
            // A directory where the writer puts sample 5 before renaming it (`files::write_atomic`).
            let blocked = dir.path().join("samples").join(format!(".000005.exr.tmp-{}", std::process::id()));
            std::fs::create_dir_all(&blocked).unwrap();
            let error = write_files(&generator, dir.path(), 3, 40, jobs, &Mutex::default()).unwrap_err();
            assert!(format!("{error:#}").contains(&blocked.display().to_string()), "{error:#}");
            assert!(!sample_path(dir.path(), 5).exists());
            for index in (3..40).filter(|&i| sample_path(dir.path(), i).exists()) {
                assert!(
                    std::fs::read(sample_path(dir.path(), index)).unwrap() == encoded(&generator, index),
                    "sample {index}"
                );
            }
        }
    }

    /// A consumer that takes `left` bytes and then fails with `kind`.
    struct FailingAfter {
        left: usize,
        kind: std::io::ErrorKind,
    }

    impl Write for FailingAfter {
        fn write(&mut self, buf: &[u8]) -> std::io::Result<usize> {
            if self.left == 0 {
                return Err(self.kind.into());
            }
            let n = buf.len().min(self.left);
            self.left -= n;
            Ok(n)
        }

        fn flush(&mut self) -> std::io::Result<()> {
            Ok(())
        }
    }

    #[test]
    fn a_closed_pipe_ends_the_stream_quietly_and_other_write_errors_are_reported() {
        // Frames larger than the stream's 1 MiB buffer go straight to the consumer, which
        // fails inside the third while the workers are still busy.
        let size = Size { w: 128, h: 96 };
        let left = 2 * size.len() * 26 * 4 + 1000;
        for jobs in [1, 3] {
            stream(size, jobs, FailingAfter { left, kind: std::io::ErrorKind::BrokenPipe }).unwrap();
            let error = stream(size, jobs, FailingAfter { left, kind: std::io::ErrorKind::StorageFull }).unwrap_err();
            assert_eq!(error.downcast_ref::<std::io::Error>().map(|e| e.kind()), Some(std::io::ErrorKind::StorageFull));
        }
    }
}
