//! A deterministic mutation fuzzer for every reader of user files: the lenient scene JSON,
//! OBJ, `.wo3`, `.fiber`, the whole Tungsten scene loader, and the EXR and PNG readers of
//! `quintet metrics`/`eval`. See `docs/fuzzing.md`.
//!
//! Each reader starts from a seed corpus (the shipped scenes, `../shared/scenes` when present,
//! and small files written here), mutates it (bytes, numbers, JSON structure, binary header
//! counts and lengths) and runs every input under `catch_unwind` on a worker thread with a
//! hang watchdog, inside a counting allocator that aborts on any single allocation over
//! [`SINGLE_CAP`] or a live total over [`LIVE_CAP`]. Inputs that reach a new kind of error
//! join the corpus, a cheap stand-in for coverage feedback.
//!
//! By default each reader runs a fixed number of inputs with a fixed seed (a few seconds in
//! all). `QUINTET_FUZZ_SECONDS=N` runs them by time instead, N seconds over all readers,
//! shared by weight; `QUINTET_FUZZ_SEED` changes the seed. Findings are saved under
//! `target/fuzz-findings/`.

use std::alloc::{GlobalAlloc, Layout, System};
use std::cell::Cell;
use std::collections::HashSet;
use std::io::Write;
use std::panic::{catch_unwind, AssertUnwindSafe};
use std::path::{Path, PathBuf};
use std::sync::atomic::{AtomicU64, AtomicUsize, Ordering};
use std::sync::{Arc, Mutex};
use std::time::{Duration, Instant};

use quintet::scene::json::{self, Value};
use quintet::scene::{fiber, mesh, tungsten};
use rand::{RngExt, SeedableRng};
use rand_chacha::ChaCha8Rng;

// ---------------------------------------------------------------------------------------------
// The memory cap.

/// No single allocation of a reader may be larger than this.
const SINGLE_CAP: usize = 512 << 20;
/// Nor may the process hold more than this at once while a reader runs.
const LIVE_CAP: usize = 2 << 30;
/// An input that runs longer than this is a hang.
const HANG: Duration = Duration::from_secs(10);

/// The largest single allocation an input of `len` bytes may cause: 64 MiB, plus what the
/// densest format could expand to (deflate packs at most about 1032 bytes into one, eight
/// 1-bit PNG pixels fit a byte, and each widens to 12 bytes of `f32` RGB).
fn proportionate(len: usize) -> usize {
    (64 << 20) + len.saturating_mul(128 << 10)
}

struct Capped;

static LIVE: AtomicUsize = AtomicUsize::new(0);
static PEAK: AtomicUsize = AtomicUsize::new(0);

thread_local! {
    /// The reader this thread fuzzes (an index into [`CURRENT`]), or `usize::MAX`.
    static SLOT: Cell<usize> = const { Cell::new(usize::MAX) };
    /// The largest single allocation on this thread since the last reset.
    static LARGEST: Cell<usize> = const { Cell::new(0) };
    /// Set while a cap hit is being reported, so that reporting may allocate.
    static REPORTING: Cell<bool> = const { Cell::new(false) };
}

/// The input each reader is running now, saved when the allocator has to abort.
static CURRENT: [Mutex<(&str, Vec<u8>)>; 8] = [const { Mutex::new(("", Vec::new())) }; 8];

/// Enforces the caps on every thread (the EXR decoder, for one, decompresses on rayon's), and
/// records the largest allocation of a fuzzing thread.
fn check(size: usize) {
    if REPORTING.try_with(Cell::get).unwrap_or(true) {
        return;
    }
    let slot = SLOT.try_with(Cell::get).unwrap_or(usize::MAX);
    if slot != usize::MAX {
        let _ = LARGEST.try_with(|l| l.set(l.get().max(size)));
    }
    let live = LIVE.load(Ordering::Relaxed);
    if size > SINGLE_CAP || live + size > LIVE_CAP {
        REPORTING.with(|r| r.set(true));
        // The input of this thread's reader, or, on a helper thread, of every running reader.
        let slots = if slot == usize::MAX { 0..CURRENT.len() } else { slot..slot + 1 };
        let mut saved = Vec::new();
        for s in slots {
            if let Ok(current) = CURRENT[s].try_lock() {
                if !current.0.is_empty() {
                    saved.push(save_finding(current.0, "alloc", &current.1).display().to_string());
                }
            }
        }
        // Straight to the file descriptor: a test's captured output would be lost with the abort.
        let _ = writeln!(
            std::io::stderr(),
            "fuzz_readers: an allocation of {size} bytes with {live} bytes live exceeds the cap \
             ({SINGLE_CAP} single, {LIVE_CAP} live); input saved to {}",
            saved.join(", ")
        );
        std::process::abort();
    }
}

fn grew(size: usize) {
    let live = LIVE.fetch_add(size, Ordering::Relaxed) + size;
    PEAK.fetch_max(live, Ordering::Relaxed);
}

unsafe impl GlobalAlloc for Capped {
    unsafe fn alloc(&self, layout: Layout) -> *mut u8 {
        check(layout.size());
        let p = unsafe { System.alloc(layout) };
        if !p.is_null() {
            grew(layout.size());
        }
        p
    }

    unsafe fn alloc_zeroed(&self, layout: Layout) -> *mut u8 {
        check(layout.size());
        let p = unsafe { System.alloc_zeroed(layout) };
        if !p.is_null() {
            grew(layout.size());
        }
        p
    }

    unsafe fn dealloc(&self, ptr: *mut u8, layout: Layout) {
        unsafe { System.dealloc(ptr, layout) };
        LIVE.fetch_sub(layout.size(), Ordering::Relaxed);
    }

    unsafe fn realloc(&self, ptr: *mut u8, layout: Layout, new_size: usize) -> *mut u8 {
        check(new_size);
        let p = unsafe { System.realloc(ptr, layout, new_size) };
        if !p.is_null() {
            LIVE.fetch_sub(layout.size(), Ordering::Relaxed);
            grew(new_size);
        }
        p
    }
}

#[global_allocator]
static ALLOCATOR: Capped = Capped;

// ---------------------------------------------------------------------------------------------
// Findings.

fn findings_dir() -> PathBuf {
    Path::new(env!("CARGO_MANIFEST_DIR")).join("target/fuzz-findings")
}

static FINDING_NUMBER: AtomicU64 = AtomicU64::new(0);

/// Saves an input that failed, returning its path.
fn save_finding(reader: &str, kind: &str, input: &[u8]) -> PathBuf {
    let dir = findings_dir();
    let _ = std::fs::create_dir_all(&dir);
    let n = FINDING_NUMBER.fetch_add(1, Ordering::Relaxed);
    let path = dir.join(format!("{reader}-{kind}-{}-{n}.bin", std::process::id()));
    let _ = std::fs::write(&path, input);
    path
}

// ---------------------------------------------------------------------------------------------
// The runner.

/// What one input did.
enum Outcome {
    /// Read successfully.
    Accepted,
    /// Rejected with this error (expected for most mutations).
    Rejected(String),
    /// A broken promise: a read that violates the result's invariants, or an error that does
    /// not name its file or line.
    Bad(String),
}

type Mutator = fn(&mut ChaCha8Rng, &[u8], &[Vec<u8>]) -> Vec<u8>;
type Runner = Box<dyn Fn(&[u8]) -> Outcome + Send + Sync>;

struct Target {
    name: &'static str,
    slot: usize,
    seeds: Vec<Vec<u8>>,
    mutate: Mutator,
    run: Runner,
    /// Inputs in the default (CI) run, seeds included.
    default_inputs: usize,
    /// The share of `QUINTET_FUZZ_SECONDS` this reader gets.
    weight: f64,
}

const WEIGHTS_TOTAL: f64 = 1.0;

#[derive(Default, Debug)]
struct Stats {
    inputs: u64,
    accepted: u64,
    rejected: u64,
    panics: u64,
    bad: u64,
    kinds: usize,
    corpus: usize,
    largest_allocation: usize,
    findings: Vec<String>,
}

/// The kind of an error: its letters, with numbers, quoted values and other bytes dropped,
/// to tell new behaviour from old. (Bytes of the input that reach a message, such as a
/// `.fiber` attribute's name with a stray quote in it, must not make every error new.)
fn error_kind(message: &str) -> String {
    let mut out = String::new();
    let mut quoted = false;
    for c in message.chars() {
        match c {
            '`' | '"' => quoted = !quoted,
            _ if quoted => {}
            '0'..='9' if !out.ends_with('#') => out.push('#'),
            'a'..='z' | 'A'..='Z' | ' ' | ':' | '#' => out.push(c),
            _ => {}
        }
        if out.len() >= 100 {
            break;
        }
    }
    out
}

/// At most this many kinds of error are told apart (each may add an input to the corpus).
const MAX_KINDS: usize = 20_000;

fn fuzz(target: Target) {
    let seconds: Option<f64> = std::env::var("QUINTET_FUZZ_SECONDS").ok().map(|s| s.parse().expect("seconds"));
    let seed: u64 = std::env::var("QUINTET_FUZZ_SEED").ok().map_or(1, |s| s.parse().expect("a whole number"));
    let deadline = seconds.map(|s| Instant::now() + Duration::from_secs_f64(s * target.weight / WEIGHTS_TOTAL));
    let started = Arc::new(AtomicU64::new(0));
    let epoch = Instant::now();
    let name = target.name;
    let slot = target.slot;
    let worker_started = started.clone();
    let worker = std::thread::Builder::new()
        .name(format!("fuzz-{name}"))
        .stack_size(8 << 20) // a main thread's stack, where quintet's commands read scenes
        .spawn(move || run_worker(target, seed ^ slot as u64, deadline, &worker_started, epoch))
        .unwrap();
    let clock = Instant::now();
    while !worker.is_finished() {
        std::thread::sleep(Duration::from_millis(20));
        let since = started.load(Ordering::Relaxed);
        if since != 0 && epoch.elapsed().as_millis() as u64 - since > HANG.as_millis() as u64 {
            let input = CURRENT[slot].lock().unwrap().1.clone();
            let path = save_finding(name, "hang", &input);
            panic!("{name}: an input ran over {HANG:?}; saved to {}", path.display());
        }
    }
    let stats = worker.join().expect("the worker catches every panic");
    let elapsed = clock.elapsed().as_secs_f64();
    eprintln!(
        "fuzz {name}: {} inputs in {elapsed:.1} s ({:.0}/s): {} accepted, {} rejected ({} kinds of error), corpus {}, \
         panics {}, bad {}, hangs 0, cap hits 0, largest allocation {:.1} MiB, peak live (all threads) {:.1} MiB",
        stats.inputs,
        stats.inputs as f64 / elapsed,
        stats.accepted,
        stats.rejected,
        stats.kinds,
        stats.corpus,
        stats.panics,
        stats.bad,
        stats.largest_allocation as f64 / (1 << 20) as f64,
        PEAK.load(Ordering::Relaxed) as f64 / (1 << 20) as f64,
    );
    assert!(stats.findings.is_empty(), "{name}: {} finding(s):\n{}", stats.findings.len(), stats.findings.join("\n"));
}

fn run_worker(target: Target, seed: u64, deadline: Option<Instant>, started: &AtomicU64, epoch: Instant) -> Stats {
    SLOT.with(|s| s.set(target.slot));
    let mut rng = ChaCha8Rng::seed_from_u64(seed);
    let mut stats = Stats::default();
    let mut kinds: HashSet<String> = HashSet::new();
    let mut corpus = target.seeds.clone();
    let seed_count = corpus.len();
    let mut i = 0usize;
    loop {
        let done = match deadline {
            Some(deadline) => i >= seed_count && Instant::now() >= deadline,
            None => i >= target.default_inputs.max(seed_count),
        };
        if done || stats.findings.len() >= 20 {
            break;
        }
        let input = if i < seed_count {
            corpus[i].clone()
        } else {
            let base = &corpus[rng.random_range(0..corpus.len())];
            (target.mutate)(&mut rng, base, &corpus)
        };
        {
            let mut current = CURRENT[target.slot].lock().unwrap();
            current.0 = target.name;
            current.1.clear();
            current.1.extend_from_slice(&input);
        }
        LARGEST.with(|l| l.set(0));
        started.store(epoch.elapsed().as_millis().max(1) as u64, Ordering::Relaxed);
        let mut outcome = catch_unwind(AssertUnwindSafe(|| (target.run)(&input)));
        started.store(0, Ordering::Relaxed);
        let largest = LARGEST.with(Cell::get);
        stats.largest_allocation = stats.largest_allocation.max(largest);
        if outcome.is_ok() && largest > proportionate(input.len()) {
            outcome = Ok(Outcome::Bad(format!(
                "an allocation of {largest} bytes for an input of {} bytes (at most {} allowed)",
                input.len(),
                proportionate(input.len())
            )));
        }
        stats.inputs += 1;
        let kind = match outcome {
            Err(panic) => {
                let message = panic
                    .downcast_ref::<String>()
                    .cloned()
                    .or_else(|| panic.downcast_ref::<&str>().map(|s| s.to_string()))
                    .unwrap_or_default();
                stats.panics += 1;
                let path = save_finding(target.name, "panic", &input);
                stats.findings.push(format!("panic: {message} (input {})", path.display()));
                None
            }
            Ok(Outcome::Bad(message)) => {
                stats.bad += 1;
                let path = save_finding(target.name, "bad", &input);
                stats.findings.push(format!("{message} (input {})", path.display()));
                None
            }
            Ok(Outcome::Rejected(message)) => {
                if i < seed_count {
                    stats.findings.push(format!("seed {i} is rejected: {message}"));
                }
                stats.rejected += 1;
                Some(error_kind(&message))
            }
            Ok(Outcome::Accepted) => {
                stats.accepted += 1;
                Some("accepted".to_string())
            }
        };
        if let Some(kind) = kind {
            if i >= seed_count && kinds.len() < MAX_KINDS && kinds.insert(kind) && input.len() < 4 << 20 {
                if corpus.len() < 2048 {
                    corpus.push(input);
                } else {
                    let victim = rng.random_range(seed_count..corpus.len());
                    corpus[victim] = input;
                }
            }
        }
        i += 1;
    }
    *CURRENT[target.slot].lock().unwrap() = ("", Vec::new());
    stats.kinds = kinds.len();
    stats.corpus = corpus.len();
    stats
}

// ---------------------------------------------------------------------------------------------
// Mutations.

/// Numbers that break readers: zero, signs, overflows, precision edges, NaN and infinities.
const NUMBERS: &[&str] = &[
    "0",
    "-0",
    "-1",
    "1",
    "2",
    "3",
    "16",
    "1e9",
    "1000000000",
    "4294967295",
    "4294967296",
    "2147483648",
    "-2147483649",
    "9223372036854775807",
    "-9223372036854775808",
    "18446744073709551616",
    "9007199254740993",
    "1e308",
    "-1e308",
    "1e-320",
    "NaN",
    "Infinity",
    "-Inf",
    "0.5",
    "65536",
    "65537",
    "180",
    "1e400",
];

const INTEGERS: &[u64] = &[
    0,
    1,
    2,
    3,
    4,
    7,
    8,
    16,
    255,
    256,
    65535,
    65536,
    1_000_000_000,
    0x7fff_ffff,
    0x8000_0000,
    0xffff_ffff,
    0x1_0000_0000,
    1 << 59,
    1 << 60,
    1 << 61,
    1 << 62,
    1 << 63,
    u64::MAX,
    u64::MAX - 1,
    u64::MAX - 15,
];

/// JSON keys and strings of Tungsten scenes, for inserting and replacing.
const WORDS: &[&str] = &[
    "type",
    "name",
    "file",
    "transform",
    "position",
    "scale",
    "rotation",
    "look_at",
    "up",
    "x_axis",
    "y_axis",
    "z_axis",
    "bsdf",
    "bsdfs",
    "primitives",
    "media",
    "camera",
    "renderer",
    "integrator",
    "spp",
    "max_bounces",
    "resolution",
    "fov",
    "emission",
    "power",
    "albedo",
    "roughness",
    "ior",
    "distribution",
    "material",
    "eta",
    "k",
    "base",
    "alpha",
    "bsdf0",
    "bsdf1",
    "ratio",
    "substrate",
    "thickness",
    "sigma_a",
    "sigma_s",
    "density",
    "phase_function",
    "g",
    "bump",
    "int_medium",
    "ext_medium",
    "cap_angle",
    "smooth",
    "recompute_normals",
    "mode",
    "subsample",
    "curve_thickness",
    "curve_taper",
    "on_color",
    "off_color",
    "res_u",
    "res_v",
    "value",
    "clamp",
    "gamma_correct",
    "interpolate",
    "focus_distance",
    "aperture_size",
    "enable_refraction",
    "exponent",
    "diffuse_ratio",
    "cone_angle",
    "turbidity",
    "intensity",
    "temperature",
    "gamma_scale",
    "enable_interference",
    "lambert",
    "oren_nayar",
    "plastic",
    "rough_plastic",
    "conductor",
    "rough_conductor",
    "dielectric",
    "rough_dielectric",
    "mirror",
    "null",
    "transparency",
    "mixed",
    "thinsheet",
    "smooth_coat",
    "rough_coat",
    "phong",
    "mesh",
    "quad",
    "cube",
    "sphere",
    "disk",
    "curves",
    "infinite_sphere",
    "infinite_sphere_cap",
    "skydome",
    "point",
    "constant",
    "checker",
    "bitmap",
    "homogeneous",
    "isotropic",
    "henyey_greenstein",
    "pinhole",
    "thinlens",
    "ggx",
    "beckmann",
    "path_tracer",
    "Cu",
    "Au",
    "Ni_palik",
    "cylinder",
    "instances",
    "masters",
    "lambertian_fiber",
    "rough_wire",
    "hair",
    "diffuse_transmission",
    "rayleigh",
    "",
    "..",
    "scene.json",
    "nothing.obj",
    "x.fiber",
];

fn pick<'a, T>(rng: &mut ChaCha8Rng, items: &'a [T]) -> &'a T {
    &items[rng.random_range(0..items.len())]
}

/// 1 to 4 byte-level edits: flips, sets, inserts, deletes, copies, truncation, splices with
/// another corpus entry, interesting integers and tokens.
fn mutate_bytes(rng: &mut ChaCha8Rng, data: &mut Vec<u8>, corpus: &[Vec<u8>], tokens: &[&str]) {
    for _ in 0..rng.random_range(1..=4) {
        let len = data.len();
        let at = if len == 0 { 0 } else { rng.random_range(0..len) };
        match rng.random_range(0..11) {
            0 if len > 0 => data[at] ^= 1 << rng.random_range(0..8),
            1 if len > 0 => data[at] = rng.random(),
            2 => {
                let n = rng.random_range(1..=8);
                let bytes: Vec<u8> = (0..n).map(|_| rng.random()).collect();
                data.splice(at..at, bytes);
            }
            3 if len > 0 => {
                let end = (at + rng.random_range(1..=64)).min(len);
                data.drain(at..end);
            }
            4 if len > 0 => {
                let end = (at + rng.random_range(1..=256)).min(len);
                let copy = data[at..end].to_vec();
                let to = rng.random_range(0..=len);
                data.splice(to..to, copy);
            }
            5 => data.truncate(at),
            6 => {
                let other = pick(rng, corpus);
                let from = if other.is_empty() { 0 } else { rng.random_range(0..other.len()) };
                data.truncate(at);
                data.extend_from_slice(&other[from..]);
            }
            7 | 8 if len > 0 => {
                let width = *pick(rng, &[1usize, 2, 4, 8]);
                let value = *pick(rng, INTEGERS);
                let bytes =
                    if rng.random_bool(0.5) { value.to_le_bytes() } else { (value << (64 - 8 * width)).to_be_bytes() };
                let slice = if rng.random_bool(0.5) { &bytes[..width] } else { &bytes[8 - width..] };
                let end = (at + width).min(len);
                data.splice(at..end, slice.iter().copied());
            }
            9 if !tokens.is_empty() => {
                let token = pick(rng, tokens);
                data.splice(at..at, token.bytes());
            }
            _ if len > 0 => data[at] = *pick(rng, &[0u8, 0xff, 0x7f, 0x80, b'"', b'{', b'[', b'/', b'\\', b'\n']),
            _ => {}
        }
    }
}

/// Replaces one number in the text with an extreme one.
fn mutate_text_number(rng: &mut ChaCha8Rng, text: &mut Vec<u8>) -> bool {
    let spans: Vec<(usize, usize)> = {
        let mut spans = Vec::new();
        let mut i = 0;
        while i < text.len() {
            if text[i].is_ascii_digit() {
                let start = if i > 0 && text[i - 1] == b'-' { i - 1 } else { i };
                while i < text.len() && matches!(text[i], b'0'..=b'9' | b'.' | b'e' | b'E' | b'+' | b'-') {
                    i += 1;
                }
                spans.push((start, i));
            }
            i += 1;
        }
        spans
    };
    if spans.is_empty() {
        return false;
    }
    let (start, end) = *pick(rng, &spans);
    text.splice(start..end, pick(rng, NUMBERS).bytes());
    true
}

fn mutate_obj(rng: &mut ChaCha8Rng, data: &[u8], corpus: &[Vec<u8>]) -> Vec<u8> {
    let mut out = data.to_vec();
    match rng.random_range(0..6) {
        0 | 1 => {
            for _ in 0..rng.random_range(1..=3) {
                mutate_text_number(rng, &mut out);
            }
        }
        2 => {
            // Line edits: duplicate, delete, swap, or a face with extreme indices.
            let text = String::from_utf8_lossy(&out).into_owned();
            let mut lines: Vec<String> = text.lines().map(str::to_owned).collect();
            if lines.is_empty() {
                lines.push(String::new());
            }
            let a = rng.random_range(0..lines.len());
            let b = rng.random_range(0..lines.len());
            match rng.random_range(0..5) {
                0 => {
                    let line = lines[a].clone();
                    lines.insert(b, line);
                }
                1 => {
                    lines.remove(a);
                }
                2 => lines.swap(a, b),
                3 => {
                    let corners: Vec<String> = (0..rng.random_range(0..6))
                        .map(|_| {
                            let index =
                                pick(rng, &["1", "-1", "0", "2", "-9223372036854775808", "9223372036854775807"]);
                            match rng.random_range(0..4) {
                                0 => index.to_string(),
                                1 => format!("{index}/{index}"),
                                2 => format!("{index}//{index}"),
                                _ => format!("{index}/{index}/{index}"),
                            }
                        })
                        .collect();
                    lines.insert(b, format!("f {}", corners.join(" ")));
                }
                _ => {
                    let keyword = pick(rng, &["v", "vt", "vn", "f", "o", "g", "#"]);
                    let rest = lines[a].split_once(' ').map_or("", |(_, r)| r).to_string();
                    lines[a] = format!("{keyword} {rest}");
                }
            }
            out = lines.join("\n").into_bytes();
        }
        _ => mutate_bytes(rng, &mut out, corpus, &["v ", "vt ", "vn ", "f ", "/", "//", "-", "\n", "nan", "inf"]),
    }
    out
}

/// Byte offsets and widths of the header counts and lengths of a binary seed.
type Fields = Vec<(usize, usize)>;

fn wo3_fields(data: &[u8]) -> Fields {
    let mut fields = vec![(0, 8)];
    if data.len() >= 8 {
        let vertices = u64::from_le_bytes(data[..8].try_into().unwrap());
        if let Some(at) = vertices.checked_mul(32).and_then(|b| b.checked_add(8)) {
            if at + 8 <= data.len() as u64 {
                fields.push((at as usize, 8));
                // A few triangle indices.
                for k in 0..4 {
                    let index = at as usize + 8 + 4 * k;
                    if index + 4 <= data.len() {
                        fields.push((index, 4));
                    }
                }
            }
        }
    }
    fields
}

fn fiber_fields(data: &[u8]) -> Fields {
    let mut fields = vec![(8, 2), (10, 2), (12, 4), (16, 8), (24, 8), (32, 8)];
    let mut at = data.get(16..24).map_or(40, |b| u64::from_le_bytes(b.try_into().unwrap()) as usize);
    for _ in 0..16 {
        let Some(descriptor) = data.get(at..at + 8) else { break };
        let descriptor = u64::from_le_bytes(descriptor.try_into().unwrap()) as usize;
        fields.push((at, 8));
        if descriptor == 0 {
            break;
        }
        let Some(length) = data.get(at + 8..at + 16) else { break };
        let length = u64::from_le_bytes(length.try_into().unwrap()) as usize;
        fields.extend([(at + 8, 8), (at + 16, 2), (at + 18, 1), (at + 19, 1)]);
        at = match at.checked_add(descriptor).and_then(|a| a.checked_add(length)) {
            Some(next) => next,
            None => break,
        };
    }
    fields
}

/// An EXR header: the version flags, each attribute's size, the integers of `box2i`, `int`,
/// `tiledesc` and `chlist` values, and the first offsets of the offset table.
fn exr_fields(data: &[u8]) -> Fields {
    let mut fields = vec![(4, 4), (5, 1)];
    let mut at = 8;
    let string = |at: usize| data.get(at..).and_then(|rest| rest.iter().position(|&b| b == 0)).map(|n| at + n);
    while let Some(name_end) = string(at) {
        if name_end == at {
            // The end of the header: the offset table follows.
            for k in 0..4 {
                if name_end + 1 + 8 * (k + 1) <= data.len() {
                    fields.push((name_end + 1 + 8 * k, 8));
                }
            }
            break;
        }
        let Some(type_end) = string(name_end + 1) else { break };
        let kind = &data[name_end + 1..type_end];
        let size_at = type_end + 1;
        let Some(size) = data.get(size_at..size_at + 4) else { break };
        let size = i32::from_le_bytes(size.try_into().unwrap()).max(0) as usize;
        fields.push((size_at, 4));
        let value = size_at + 4;
        match kind {
            b"box2i" | b"int" | b"tiledesc" | b"v2i" => {
                for k in 0..size / 4 {
                    fields.push((value + 4 * k, 4));
                }
            }
            b"chlist" => {
                let mut c = value;
                while let Some(end) = string(c) {
                    if end == c || end >= value + size {
                        break;
                    }
                    fields.extend([(end + 1, 4), (end + 5, 1), (end + 9, 4), (end + 13, 4)]);
                    c = end + 17;
                }
            }
            b"compression" | b"lineOrder" => fields.push((value, 1)),
            _ => {}
        }
        at = value + size;
    }
    fields.retain(|&(at, width)| at + width <= data.len());
    fields
}

fn png_fields(data: &[u8]) -> Fields {
    let mut fields = Vec::new();
    let mut at = 8;
    while at + 8 <= data.len() {
        let length = u32::from_be_bytes(data[at..at + 4].try_into().unwrap()) as usize;
        fields.push((at, 4));
        if &data[at + 4..at + 8] == b"IHDR" {
            fields.extend([(at + 8, 4), (at + 12, 4), (at + 16, 1), (at + 17, 1), (at + 20, 1)]);
        }
        at += 12 + length;
    }
    fields.retain(|&(at, width)| at + width <= data.len());
    fields
}

/// Writes an interesting integer (or the field's own value nudged) into one header field.
fn mutate_field(rng: &mut ChaCha8Rng, data: &mut [u8], (at, width): (usize, usize), big_endian: bool) {
    let read = |d: &[u8]| -> u64 {
        let mut b = [0u8; 8];
        if big_endian {
            b[8 - width..].copy_from_slice(&d[at..at + width]);
            u64::from_be_bytes(b)
        } else {
            b[..width].copy_from_slice(&d[at..at + width]);
            u64::from_le_bytes(b)
        }
    };
    let old = read(data);
    let value = match rng.random_range(0..4) {
        0 => old.wrapping_add(1),
        1 => old.wrapping_sub(1),
        2 => old.wrapping_mul(2).wrapping_add(rng.random_range(0..3)),
        _ => *pick(rng, INTEGERS),
    };
    if big_endian {
        data[at..at + width].copy_from_slice(&value.to_be_bytes()[8 - width..]);
    } else {
        data[at..at + width].copy_from_slice(&value.to_le_bytes()[..width]);
    }
}

fn mutate_binary(rng: &mut ChaCha8Rng, data: &[u8], corpus: &[Vec<u8>], fields: fn(&[u8]) -> Fields) -> Vec<u8> {
    let mut out = data.to_vec();
    let mut fields = fields(&out);
    fields.retain(|&(at, width)| at + width <= out.len());
    if !fields.is_empty() && rng.random_bool(0.6) {
        for _ in 0..rng.random_range(1..=2) {
            let field = *pick(rng, &fields);
            mutate_field(rng, &mut out, field, false);
        }
        if rng.random_bool(0.2) {
            mutate_bytes(rng, &mut out, corpus, &[]);
        }
    } else {
        mutate_bytes(rng, &mut out, corpus, &[]);
    }
    out
}

fn mutate_wo3(rng: &mut ChaCha8Rng, data: &[u8], corpus: &[Vec<u8>]) -> Vec<u8> {
    mutate_binary(rng, data, corpus, wo3_fields)
}

fn mutate_fiber(rng: &mut ChaCha8Rng, data: &[u8], corpus: &[Vec<u8>]) -> Vec<u8> {
    mutate_binary(rng, data, corpus, fiber_fields)
}

fn mutate_exr(rng: &mut ChaCha8Rng, data: &[u8], corpus: &[Vec<u8>]) -> Vec<u8> {
    mutate_binary(rng, data, corpus, exr_fields)
}

fn crc32(bytes: &[u8]) -> u32 {
    let mut crc = 0xffff_ffffu32;
    for &b in bytes {
        crc ^= u32::from(b);
        for _ in 0..8 {
            crc = if crc & 1 == 1 { (crc >> 1) ^ 0xedb8_8320 } else { crc >> 1 };
        }
    }
    !crc
}

/// Recomputes every chunk's CRC, so that a mutation reaches the decoder behind the check.
fn fix_png_crcs(data: &mut [u8]) {
    let mut at = 8;
    while at + 12 <= data.len() {
        let length = u32::from_be_bytes(data[at..at + 4].try_into().unwrap()) as usize;
        let Some(end) = (at + 8).checked_add(length).filter(|&e| e + 4 <= data.len()) else { break };
        let crc = crc32(&data[at + 4..end]);
        data[end..end + 4].copy_from_slice(&crc.to_be_bytes());
        at = end + 4;
    }
}

fn mutate_png(rng: &mut ChaCha8Rng, data: &[u8], corpus: &[Vec<u8>]) -> Vec<u8> {
    let mut out = data.to_vec();
    let fields = png_fields(&out);
    if !fields.is_empty() && rng.random_bool(0.6) {
        for _ in 0..rng.random_range(1..=2) {
            let field = *pick(rng, &fields);
            mutate_field(rng, &mut out, field, true);
        }
    } else {
        mutate_bytes(rng, &mut out, corpus, &[]);
    }
    if rng.random_bool(0.8) {
        fix_png_crcs(&mut out);
    }
    out
}

// JSON structure.

/// Writes a value back as (Tungsten-lenient) JSON text.
fn write_json(value: &Value, out: &mut String) {
    match value {
        Value::Null => out.push_str("null"),
        Value::Bool(b) => out.push_str(if *b { "true" } else { "false" }),
        Value::Number(n) if n.is_nan() => out.push_str("NaN"),
        Value::Number(n) if n.is_infinite() => out.push_str(if *n > 0.0 { "Infinity" } else { "-Infinity" }),
        Value::Number(n) => out.push_str(&format!("{n:?}")),
        Value::String(s) => write_string(s, out),
        Value::Array(items) => {
            out.push('[');
            for (i, item) in items.iter().enumerate() {
                if i > 0 {
                    out.push(',');
                }
                write_json(item, out);
            }
            out.push(']');
        }
        Value::Object(members) => {
            out.push('{');
            for (i, (key, item)) in members.iter().enumerate() {
                if i > 0 {
                    out.push(',');
                }
                write_string(key, out);
                out.push(':');
                write_json(item, out);
            }
            out.push('}');
        }
    }
}

fn write_string(s: &str, out: &mut String) {
    out.push('"');
    for c in s.chars() {
        match c {
            '"' => out.push_str("\\\""),
            '\\' => out.push_str("\\\\"),
            c if (c as u32) < 0x20 => out.push_str(&format!("\\u{:04x}", c as u32)),
            c => out.push(c),
        }
    }
    out.push('"');
}

/// The paths (child indices from the root) of every value in the document.
fn value_paths(value: &Value, path: &mut Vec<usize>, out: &mut Vec<Vec<usize>>) {
    out.push(path.clone());
    let children: Vec<&Value> = match value {
        Value::Array(items) => items.iter().collect(),
        Value::Object(members) => members.iter().map(|(_, v)| v).collect(),
        _ => return,
    };
    for (i, child) in children.into_iter().enumerate() {
        path.push(i);
        value_paths(child, path, out);
        path.pop();
    }
}

fn at_path<'a>(value: &'a mut Value, path: &[usize]) -> &'a mut Value {
    let Some((&first, rest)) = path.split_first() else { return value };
    let child = match value {
        Value::Array(items) => &mut items[first],
        Value::Object(members) => &mut members[first].1,
        _ => unreachable!("paths lead through containers"),
    };
    at_path(child, rest)
}

fn get_path<'a>(value: &'a Value, path: &[usize]) -> &'a Value {
    let Some((&first, rest)) = path.split_first() else { return value };
    match value {
        Value::Array(items) => get_path(&items[first], rest),
        Value::Object(members) => get_path(&members[first].1, rest),
        _ => unreachable!("paths lead through containers"),
    }
}

fn random_value(rng: &mut ChaCha8Rng, strings: &[String]) -> Value {
    let n = |rng: &mut ChaCha8Rng| Value::Number(pick(rng, NUMBERS).parse::<f64>().unwrap_or(f64::NAN));
    match rng.random_range(0..9) {
        0 => n(rng),
        1 => Value::String(pick(rng, WORDS).to_string()),
        2 if !strings.is_empty() => Value::String(pick(rng, strings).clone()),
        3 => Value::Array((0..3).map(|_| n(rng)).collect()),
        4 => Value::Array((0..16).map(|_| n(rng)).collect()),
        5 => Value::Object(vec![("type".into(), Value::String(pick(rng, WORDS).to_string()))]),
        6 => Value::Bool(rng.random_bool(0.5)),
        7 => Value::Null,
        _ => Value::Array(Vec::new()),
    }
}

fn strings_of(value: &Value, out: &mut Vec<String>) {
    match value {
        Value::String(s) => out.push(s.clone()),
        Value::Array(items) => items.iter().for_each(|v| strings_of(v, out)),
        Value::Object(members) => members.iter().for_each(|(k, v)| {
            out.push(k.clone());
            strings_of(v, out)
        }),
        _ => {}
    }
}

/// One to three structural edits of a JSON document: extreme numbers, type changes,
/// deletions, duplicated keys and array items, swapped values, inserted keys, wrapping.
fn mutate_json_value(rng: &mut ChaCha8Rng, doc: &mut Value) {
    let mut strings = Vec::new();
    strings_of(doc, &mut strings);
    for _ in 0..rng.random_range(1..=3) {
        let mut paths = Vec::new();
        value_paths(doc, &mut Vec::new(), &mut paths);
        let path = pick(rng, &paths).clone();
        match rng.random_range(0..10) {
            0 | 1 => {
                // An extreme number where there is a number (else anywhere).
                let numbers: Vec<&Vec<usize>> =
                    paths.iter().filter(|p| matches!(get_path(doc, p), Value::Number(_))).collect();
                let target = if numbers.is_empty() { path.clone() } else { (*pick(rng, &numbers)).clone() };
                *at_path(doc, &target) = Value::Number(pick(rng, NUMBERS).parse::<f64>().unwrap_or(f64::NAN));
            }
            2 => *at_path(doc, &path) = random_value(rng, &strings),
            3 => {
                // Delete from the parent.
                if let Some((&last, parent)) = path.split_last() {
                    match at_path(doc, parent) {
                        Value::Array(items) => {
                            items.remove(last);
                        }
                        Value::Object(members) => {
                            members.remove(last);
                        }
                        _ => {}
                    }
                }
            }
            4 => {
                // Duplicate a key or an array item (sometimes many times).
                if let Some((&last, parent)) = path.split_last() {
                    let copies = if rng.random_bool(0.8) { 1 } else { rng.random_range(2..200) };
                    match at_path(doc, parent) {
                        Value::Array(items) => {
                            let item = items[last].clone();
                            items.splice(last..last, std::iter::repeat_n(item, copies));
                        }
                        Value::Object(members) => {
                            let member = members[last].clone();
                            members.push(member);
                        }
                        _ => {}
                    }
                }
            }
            5 => {
                // Swap two values.
                let other = pick(rng, &paths).clone();
                let is_prefix = |a: &[usize], b: &[usize]| a.len() <= b.len() && b[..a.len()] == *a;
                if !is_prefix(&path, &other) && !is_prefix(&other, &path) {
                    let a = at_path(doc, &path).clone();
                    let b = std::mem::replace(at_path(doc, &other), a);
                    *at_path(doc, &path) = b;
                }
            }
            6 | 7 => {
                // Insert a known key into an object.
                if let Value::Object(members) = at_path(doc, &path) {
                    let key = pick(rng, WORDS).to_string();
                    let value = random_value(rng, &strings);
                    members.push((key, value));
                } else if let Value::Array(items) = at_path(doc, &path) {
                    let value = random_value(rng, &strings);
                    let at = rng.random_range(0..=items.len());
                    items.insert(at, value);
                }
            }
            8 => {
                // Replace a string with another one of the document or a known word.
                let target = at_path(doc, &path);
                if let Value::String(s) = target {
                    *s = if rng.random_bool(0.5) && !strings.is_empty() {
                        pick(rng, &strings).clone()
                    } else {
                        pick(rng, WORDS).to_string()
                    };
                } else {
                    *target = Value::String(pick(rng, WORDS).to_string());
                }
            }
            _ => {
                // Wrap in an array or an object.
                let target = at_path(doc, &path);
                let inner = std::mem::replace(target, Value::Null);
                *target = if rng.random_bool(0.5) {
                    Value::Array(vec![inner])
                } else {
                    Value::Object(vec![(pick(rng, WORDS).to_string(), inner)])
                };
            }
        }
    }
}

fn mutate_json(rng: &mut ChaCha8Rng, data: &[u8], corpus: &[Vec<u8>]) -> Vec<u8> {
    let text = String::from_utf8_lossy(data);
    match (rng.random_range(0..10), json::parse(&text)) {
        (0..=5, Ok(mut doc)) => {
            mutate_json_value(rng, &mut doc);
            let mut out = String::new();
            write_json(&doc, &mut out);
            out.into_bytes()
        }
        (6 | 7, _) => {
            let mut out = data.to_vec();
            if !mutate_text_number(rng, &mut out) {
                mutate_bytes(rng, &mut out, corpus, &[]);
            }
            out
        }
        _ => {
            let mut out = data.to_vec();
            mutate_bytes(
                rng,
                &mut out,
                corpus,
                &["//", "/*", "*/", ",", ":", "NaN", "-Inf", "\\u", "\\ud800", "\"", "[", "]", "{", "}", "1e999"],
            );
            out
        }
    }
}

// ---------------------------------------------------------------------------------------------
// Seeds.

fn root() -> PathBuf {
    PathBuf::from(env!("CARGO_MANIFEST_DIR"))
}

/// The scene files of `scenes/` and, when present, `../shared/scenes/`.
fn scene_files() -> Vec<PathBuf> {
    let mut files = Vec::new();
    for dir in [root().join("scenes"), root().join("../shared/scenes")] {
        let Ok(entries) = std::fs::read_dir(&dir) else {
            eprintln!("note: {} is not here; its scenes are not seeds", dir.display());
            continue;
        };
        let mut scenes: Vec<PathBuf> = entries.flatten().map(|e| e.path()).filter(|p| p.is_dir()).collect();
        scenes.sort();
        for scene in scenes {
            let mut jsons: Vec<PathBuf> = std::fs::read_dir(&scene)
                .into_iter()
                .flatten()
                .flatten()
                .map(|e| e.path())
                .filter(|p| p.extension().is_some_and(|e| e == "json"))
                .collect();
            jsons.sort();
            files.extend(jsons);
        }
    }
    files
}

fn wo3_bytes(positions: &[[f32; 3]], triangles: &[[u32; 3]]) -> Vec<u8> {
    let mut out = (positions.len() as u64).to_le_bytes().to_vec();
    for p in positions {
        for v in [p[0], p[1], p[2], 0.0, 1.0, 0.0, p[0], p[2]] {
            out.extend_from_slice(&v.to_le_bytes());
        }
    }
    out.extend_from_slice(&(triangles.len() as u64).to_le_bytes());
    for (i, t) in triangles.iter().enumerate() {
        for v in [t[0], t[1], t[2], i as u32 % 2] {
            out.extend_from_slice(&v.to_le_bytes());
        }
    }
    out
}

fn cube_wo3() -> Vec<u8> {
    let p: Vec<[f32; 3]> = (0..8).map(|i| [(i & 1) as f32, ((i >> 1) & 1) as f32, ((i >> 2) & 1) as f32]).collect();
    let t = [[0, 1, 3], [0, 3, 2], [4, 6, 7], [4, 7, 5], [0, 4, 5], [0, 5, 1], [2, 3, 7], [2, 7, 6]];
    wo3_bytes(&p, &t)
}

fn fiber_attribute(out: &mut Vec<u8>, name: &str, per_curve: bool, value_type: u8, per_element: u8, data: &[u8]) {
    out.extend_from_slice(&(20 + name.len() as u64 + 1).to_le_bytes());
    out.extend_from_slice(&(data.len() as u64).to_le_bytes());
    out.extend_from_slice(&(per_curve as u16).to_le_bytes());
    out.extend_from_slice(&[value_type, per_element]);
    out.extend_from_slice(name.as_bytes());
    out.push(0);
    out.extend_from_slice(data);
}

/// A `.fiber` file (see `src/scene/fiber.rs`) with curves of the given lengths.
fn fiber_bytes(lengths: &[u16], with_width: bool) -> Vec<u8> {
    let vertices: usize = lengths.iter().map(|&n| n as usize).sum();
    let mut out = vec![0x80, 0xBF, 0x80, b'F', b'I', b'B', b'E', b'R'];
    out.extend_from_slice(&1u16.to_le_bytes());
    out.extend_from_slice(&0u16.to_le_bytes());
    out.extend_from_slice(&0u32.to_le_bytes());
    out.extend_from_slice(&40u64.to_le_bytes());
    out.extend_from_slice(&(vertices as u64).to_le_bytes());
    out.extend_from_slice(&(lengths.len() as u64).to_le_bytes());
    let counts: Vec<u8> = lengths.iter().flat_map(|n| n.to_le_bytes()).collect();
    fiber_attribute(&mut out, "num_vertices", true, 3, 1, &counts);
    fiber_attribute(&mut out, "color", false, 8, 3, &vec![0; 12 * vertices]);
    let positions: Vec<u8> = (0..vertices).flat_map(|i| [0.0f32, i as f32, 0.5]).flat_map(f32::to_le_bytes).collect();
    fiber_attribute(&mut out, "position", false, 8, 3, &positions);
    if with_width {
        let widths: Vec<u8> = (0..vertices).flat_map(|i| (0.01 * (i + 1) as f32).to_le_bytes()).collect();
        fiber_attribute(&mut out, "width", false, 8, 1, &widths);
    }
    out.extend_from_slice(&0u64.to_le_bytes());
    out
}

const SMALL_OBJ: &str = "# a quad and a triangle\nv 0 0 0\nv 1 0 0\nv 1 1 0\nv 0 1 0\nvt 0 0\nvt 1 0\nvt 1 1\n\
                         vn 0 0 1\nf 1/1/1 2/2/1 3/3/1 4/1/1\nf -4//1 -3//1 -2//1\no other\nv 2 2 2\nf 5 1 2\n";

/// A scene that reaches most of the loader: every BSDF, texture, medium and primitive kind,
/// an OBJ, a `.wo3` and a `.fiber` file.
const KITCHEN_SINK: &str = r#"{
  // comments, trailing commas and NaN are Tungsten's
  "media": [{"name": "fog", "type": "homogeneous", "sigma_a": [0.1, 0.2, 0.3], "sigma_s": 0.5, "density": 2,
             "phase_function": {"type": "henyey_greenstein", "g": 0.3}}],
  "bsdfs": [
    {"name": "white", "type": "lambert", "albedo": 0.8},
    {"name": "tex", "type": "oren_nayar", "albedo": {"type": "bitmap", "file": "albedo.png", "gamma_correct": false},
     "roughness": {"type": "checker", "on_color": 1, "off_color": [0, 0, 0], "res_u": 4, "res_v": 4}},
    {"name": "gold", "type": "rough_conductor", "material": "Au", "roughness": 0.2, "distribution": "beckmann"},
    {"name": "copper", "type": "conductor", "eta": [0.2, 0.9, 1.1], "k": 3},
    {"name": "glass", "type": "rough_dielectric", "ior": 1.45, "roughness": "albedo.png", "enable_refraction": true},
    {"name": "mix", "type": "mixed", "bsdf0": "white", "bsdf1": {"type": "mirror"}, "ratio": 0.25},
    {"name": "coat", "type": "rough_coat", "substrate": "gold", "ior": 1.5, "thickness": 0.5, "sigma_a": 0.1},
    {"name": "smooth", "type": "smooth_coat", "substrate": {"type": "plastic", "ior": 1.4}},
    {"name": "leaf", "type": "transparency", "base": "white", "alpha": {"type": "constant", "value": 0.5}},
    {"name": "sheet", "type": "thinsheet", "enable_interference": true},
    {"name": "shiny", "type": "phong", "exponent": 20, "diffuse_ratio": 0.5, "bump": 0.1},
    {"name": "rp", "type": "rough_plastic", "roughness": 0.1},
    {"name": "d", "type": "dielectric"}, {"name": "n", "type": "null"},
  ],
  "primitives": [
    {"type": "mesh", "file": "quad.obj", "bsdf": "tex", "smooth": true, "transform": {"position": [0, 1, 0],
     "rotation": [10, 20, 30], "scale": 2}},
    {"type": "mesh", "file": "cube.wo3", "bsdf": ["white", "gold"], "power": 10, "recompute_normals": true,
     "int_medium": "fog", "transform": [1, 0, 0, 0, 0, 1, 0, 0, 0, 0, 1, 0, 0, 0, 0, 1]},
    {"type": "curves", "file": "hair.fiber", "bsdf": "coat", "mode": "cylinder", "curve_taper": true,
     "curve_thickness": 0.01, "subsample": 0.5},
    {"type": "quad", "bsdf": "mix", "emission": [1, 1, 1], "transform": {"look_at": [0, 0, 1], "up": [0, 1, 0]}},
    {"type": "cube", "bsdf": "glass", "power": [1, 2, 3], "ext_medium": {"type": "homogeneous", "sigma_s": 1}},
    {"type": "sphere", "bsdf": "leaf", "power": 5, "transform": {"x_axis": [1, 0, 0], "z_axis": [0, 0, 2]}},
    {"type": "disk", "bsdf": "sheet", "power": 5, "cone_angle": 45},
    {"type": "infinite_sphere", "emission": "sky.hdr"},
    {"type": "infinite_sphere_cap", "power": 3, "cap_angle": 5},
    {"type": "skydome", "turbidity": 4},
    {"type": "point", "power": 100, "transform": {"position": [0, 3, 0]}},
  ],
  "camera": {"type": "thinlens", "resolution": [64, 36], "fov": 45, "focus_distance": 2, "aperture_size": 0.01,
             "medium": "fog", "transform": {"position": [0, 1, -5], "look_at": [0, 1, 0], "up": [0, 1, 0]}},
  "integrator": {"type": "path_tracer", "max_bounces": 8},
  "renderer": {"spp": 16},
}"#;

fn png_bytes(image: image::DynamicImage) -> Vec<u8> {
    let mut out = std::io::Cursor::new(Vec::new());
    image.write_to(&mut out, image::ImageFormat::Png).unwrap();
    out.into_inner()
}

fn png_seeds() -> Vec<Vec<u8>> {
    let rgb = image::RgbImage::from_fn(5, 4, |x, y| image::Rgb([(x * 50) as u8, (y * 60) as u8, 128]));
    let gray = image::GrayImage::from_fn(3, 7, |x, y| image::Luma([(x * y * 10) as u8]));
    let rgba16 = image::ImageBuffer::<image::Rgba<u16>, Vec<u16>>::from_fn(4, 4, |x, y| {
        image::Rgba([(x * 9000) as u16, (y * 9000) as u16, 100, 65535])
    });
    let gray_alpha =
        image::ImageBuffer::<image::LumaA<u8>, Vec<u8>>::from_fn(2, 9, |x, y| image::LumaA([x as u8, y as u8]));
    let mut seeds =
        vec![png_bytes(rgb.into()), png_bytes(gray.into()), png_bytes(rgba16.into()), png_bytes(gray_alpha.into())];
    // The shipped scenes' small textures.
    for scene in ["kitchen", "living-room", "study"] {
        let dir = root().join("scenes").join(scene).join("textures");
        let mut files: Vec<PathBuf> =
            std::fs::read_dir(dir).into_iter().flatten().flatten().map(|e| e.path()).collect();
        files.sort();
        seeds.extend(
            files
                .iter()
                .filter(|p| p.extension().is_some_and(|e| e == "png"))
                .filter_map(|p| std::fs::read(p).ok())
                .filter(|b| b.len() <= 8 << 10),
        );
    }
    seeds
}

fn exr_seeds() -> Vec<Vec<u8>> {
    use exr::prelude::*;
    let dir = tempfile::tempdir().unwrap();
    let mut seeds = Vec::new();
    let (w, h) = (5usize, 3usize);
    let plane = |c: usize| -> Vec<f32> { (0..w * h).map(|i| (i * (c + 1)) as f32 * 0.1).collect() };
    let encodings = [
        (Compression::Uncompressed, Blocks::ScanLines),
        (Compression::RLE, Blocks::ScanLines),
        (Compression::ZIP1, Blocks::ScanLines),
        (Compression::ZIP16, Blocks::ScanLines),
        (Compression::PIZ, Blocks::ScanLines),
        (Compression::PXR24, Blocks::ScanLines),
        (Compression::B44, Blocks::ScanLines),
        (Compression::Uncompressed, Blocks::Tiles(Vec2(2, 2))),
    ];
    for (i, (compression, blocks)) in encodings.into_iter().enumerate() {
        let half = |c: usize| FlatSamples::F16(plane(c).into_iter().map(half::f16::from_f32).collect());
        let mut channels = vec![
            AnyChannel::new("R", half(0)),
            AnyChannel::new("G", half(1)),
            AnyChannel::new("B", if i % 2 == 0 { half(2) } else { FlatSamples::F32(plane(2)) }),
        ];
        if i % 3 == 0 {
            channels.push(AnyChannel::new("id", FlatSamples::U32((0..(w * h) as u32).collect())));
        }
        let encoding = Encoding { compression, blocks, line_order: LineOrder::Increasing };
        let layer = Layer::new((w, h), LayerAttributes::default(), encoding, AnyChannels::sort(channels.into()));
        let path = dir.path().join(format!("{i}.exr"));
        Image::from_layer(layer).write().to_file(&path).unwrap();
        seeds.push(std::fs::read(&path).unwrap());
    }
    // quintet's own writer.
    let path = dir.path().join("quintet.exr");
    quintet_interp::exr_io::ExrWriter::new(3, 2)
        .half("R", &[0.0, 0.5, 1.0, 2.0, 4.0, 8.0])
        .half("G", &[0.1; 6])
        .half("B", &[0.2; 6])
        .float("depth.Z", &[1.0; 6])
        .write(&path)
        .unwrap();
    seeds.push(std::fs::read(&path).unwrap());
    seeds
}

// ---------------------------------------------------------------------------------------------
// The readers.

fn obj_outcome(result: anyhow::Result<mesh::Mesh>) -> Outcome {
    match result {
        Ok(m) => mesh_invariants(&m),
        Err(e) => {
            let message = format!("{e:#}");
            if message.contains("line ") {
                Outcome::Rejected(message)
            } else {
                Outcome::Bad(format!("an OBJ error that names no line: {message}"))
            }
        }
    }
}

fn mesh_invariants(m: &mesh::Mesh) -> Outcome {
    let n = m.positions.len();
    if let Some(t) = m.triangles.iter().flatten().find(|&&v| v as usize >= n) {
        return Outcome::Bad(format!("a triangle refers to vertex {t} of {n}"));
    }
    for (what, len) in [("normals", m.normals.as_ref().map(Vec::len)), ("uvs", m.uvs.as_ref().map(Vec::len))] {
        if len.is_some_and(|l| l != n) {
            return Outcome::Bad(format!("{len:?} {what} for {n} vertices"));
        }
    }
    if m.materials.as_ref().is_some_and(|list| list.len() != m.triangles.len()) {
        return Outcome::Bad("materials and triangles differ in number".into());
    }
    let _ = m.area(|p| glam::DVec3::new(p[0] as f64, p[1] as f64, p[2] as f64));
    Outcome::Accepted
}

/// Reads `bytes` as an image file named `name` in a fresh folder (errors must name it).
fn image_outcome(bytes: &[u8], name: &str) -> Outcome {
    let dir = tempfile::tempdir().unwrap();
    let path = dir.path().join(name);
    std::fs::write(&path, bytes).unwrap();
    match quintet_interp::display::load_display_image(&path) {
        Ok(image) => {
            if image.width() * image.height() * 3 != image.data().len() {
                return Outcome::Bad("the image's size and data differ".into());
            }
            Outcome::Accepted
        }
        Err(e) => {
            let message = format!("{e:#}");
            if message.contains(&path.display().to_string()) {
                Outcome::Rejected(message.replace(&dir.path().display().to_string(), "DIR"))
            } else {
                Outcome::Bad(format!("an image error that does not name the file: {message}"))
            }
        }
    }
}

/// A scene seed: its JSON text and the folder it was copied to with what it references.
struct SceneSeed {
    dir: PathBuf,
    json: Vec<u8>,
    /// References of the scene (relative paths), to mutate the files behind them.
    files: Vec<String>,
}

/// Copies a scene with every file it references into `dir`, small files as they are and
/// larger ones replaced by a small valid file of the same type (so one load stays fast).
fn copy_scene(file: &Path, dir: &Path) -> SceneSeed {
    let text = std::fs::read(file).unwrap();
    let doc = json::parse(&String::from_utf8_lossy(&text)).unwrap();
    let mut strings = Vec::new();
    strings_of(&doc, &mut strings);
    let from = file.parent().unwrap();
    std::fs::create_dir_all(dir).unwrap();
    let mut files = Vec::new();
    for s in strings {
        let source = from.join(&s);
        if s.is_empty() || !source.is_file() || files.contains(&s) {
            continue;
        }
        let target = dir.join(&s);
        std::fs::create_dir_all(target.parent().unwrap()).unwrap();
        let size = std::fs::metadata(&source).unwrap().len();
        if size <= 64 << 10 {
            std::fs::copy(&source, &target).unwrap();
        } else {
            let small: Vec<u8> = match source.extension().and_then(|e| e.to_str()) {
                Some("obj") => SMALL_OBJ.into(),
                Some("wo3") => cube_wo3(),
                Some("fiber") => fiber_bytes(&[3, 4], true),
                Some("png") => png_seeds().remove(0),
                _ => b"placeholder".to_vec(),
            };
            std::fs::write(&target, small).unwrap();
        }
        files.push(s);
    }
    SceneSeed { dir: dir.to_path_buf(), json: text, files }
}

fn scene_target(slot: usize) -> Target {
    let work = tempfile::Builder::new().prefix("quintet-fuzz-scenes").tempdir().unwrap();
    let mut seeds = Vec::new();
    let mut scenes = Vec::new();
    for (i, file) in scene_files().into_iter().enumerate() {
        scenes.push(copy_scene(&file, &work.path().join(format!("s{i}"))));
    }
    let sink = work.path().join("sink");
    std::fs::create_dir_all(&sink).unwrap();
    std::fs::write(sink.join("scene.json"), KITCHEN_SINK).unwrap();
    std::fs::write(sink.join("quad.obj"), SMALL_OBJ).unwrap();
    std::fs::write(sink.join("cube.wo3"), cube_wo3()).unwrap();
    std::fs::write(sink.join("hair.fiber"), fiber_bytes(&[3, 5, 2], true)).unwrap();
    std::fs::write(sink.join("albedo.png"), png_seeds().remove(0)).unwrap();
    std::fs::write(sink.join("sky.hdr"), b"#?RADIANCE\n").unwrap();
    scenes.push(copy_scene(&sink.join("scene.json"), &work.path().join("sink-copy")));
    // A seed is the scene's number, a NUL, then its JSON: the mutator keeps the number.
    for (i, scene) in scenes.iter().enumerate() {
        let mut seed = vec![i as u8, 0];
        seed.extend_from_slice(&scene.json);
        seeds.push(seed);
    }
    let scenes = Arc::new(scenes);
    let work = Arc::new(work);
    let run_scenes = scenes.clone();
    SCENES.set(scenes.iter().map(|s| s.files.clone()).collect()).ok();
    Target {
        name: "scene",
        slot,
        seeds,
        mutate: mutate_scene,
        run: Box::new(move |input| {
            let _keep = &work;
            run_scene(&run_scenes, input)
        }),
        default_inputs: 1200,
        weight: 0.3,
    }
}

/// The references of each scene seed, for the mutator.
static SCENES: std::sync::OnceLock<Vec<Vec<String>>> = std::sync::OnceLock::new();

/// The marker of a mutated referenced file inside a scene input: after the JSON, this, the
/// reference, a NUL, and the file's new bytes.
const REFERENCED: &[u8] = b"\0\0FUZZ-FILE\0\0";

fn mutate_scene(rng: &mut ChaCha8Rng, data: &[u8], corpus: &[Vec<u8>]) -> Vec<u8> {
    let index = data.first().copied().unwrap_or(0);
    let body = &data[2.min(data.len())..];
    let (json_part, file_part) = match find(body, REFERENCED) {
        Some(at) => (&body[..at], Some(&body[at + REFERENCED.len()..])),
        None => (body, None),
    };
    let jsons: Vec<Vec<u8>> = corpus.iter().map(|c| c.get(2..).unwrap_or_default().to_vec()).collect();
    let mut out = vec![index, 0];
    let references = SCENES.get().and_then(|s| s.get(index as usize)).cloned().unwrap_or_default();
    if file_part.is_none() && !references.is_empty() && rng.random_bool(0.25) {
        // Mutate one referenced file and keep the JSON.
        out.extend_from_slice(json_part);
        out.extend_from_slice(REFERENCED);
        let reference = pick(rng, &references).clone();
        out.extend_from_slice(reference.as_bytes());
        out.push(0);
        out.extend_from_slice(&[0xff]); // mutated at run time from the seed file, see `run_scene`
        out.extend_from_slice(&rng.random::<u64>().to_le_bytes());
        return out;
    }
    out.extend_from_slice(&mutate_json(rng, json_part, &jsons));
    if let Some(file) = file_part {
        out.extend_from_slice(REFERENCED);
        out.extend_from_slice(file);
    }
    out
}

fn find(haystack: &[u8], needle: &[u8]) -> Option<usize> {
    haystack.windows(needle.len()).position(|w| w == needle)
}

fn run_scene(scenes: &[SceneSeed], input: &[u8]) -> Outcome {
    let scene = &scenes[input.first().copied().unwrap_or(0) as usize % scenes.len()];
    let body = &input[2.min(input.len())..];
    let (json_part, file_part) = match find(body, REFERENCED) {
        Some(at) => (&body[..at], Some(&body[at + REFERENCED.len()..])),
        None => (body, None),
    };
    let file = scene.dir.join("fuzz.json");
    std::fs::write(&file, json_part).unwrap();
    let mut restore = None;
    if let Some(part) = file_part {
        // The reference, then the seed of a mutation of that file.
        let mut split = part.splitn(2, |&b| b == 0);
        let reference = String::from_utf8_lossy(split.next().unwrap_or_default()).into_owned();
        let rest = split.next().unwrap_or_default();
        let path = scene.dir.join(&reference);
        if let (Ok(original), Some(seed)) = (std::fs::read(&path), rest.get(1..9)) {
            let mut rng = ChaCha8Rng::seed_from_u64(u64::from_le_bytes(seed.try_into().unwrap()));
            let corpus = [original.clone()];
            let mutated = match path.extension().and_then(|e| e.to_str()) {
                Some("obj") => mutate_obj(&mut rng, &original, &corpus),
                Some("wo3") => mutate_wo3(&mut rng, &original, &corpus),
                Some("fiber") => mutate_fiber(&mut rng, &original, &corpus),
                Some("png") => mutate_png(&mut rng, &original, &corpus),
                _ => {
                    let mut out = original.clone();
                    mutate_bytes(&mut rng, &mut out, &corpus, &[]);
                    out
                }
            };
            std::fs::write(&path, mutated).unwrap();
            restore = Some((path, original));
        }
    }
    let result = tungsten::load(&file);
    if let Some((path, original)) = restore {
        std::fs::write(path, original).unwrap();
    }
    match result {
        Ok(scene) => {
            let _ = quintet::inspect::summary(&scene);
            Outcome::Accepted
        }
        Err(e) => {
            let message = format!("{e:#}");
            let dir = scene.dir.display().to_string();
            if message.contains(&dir) {
                Outcome::Rejected(message.replace(&dir, "DIR"))
            } else {
                Outcome::Bad(format!("a scene error that names no file: {message}"))
            }
        }
    }
}

// ---------------------------------------------------------------------------------------------
// The tests: one per reader.

#[test]
fn fuzz_scene_json() {
    let mut seeds: Vec<Vec<u8>> = scene_files().iter().map(|f| std::fs::read(f).unwrap()).collect();
    seeds.push(KITCHEN_SINK.into());
    seeds.push(
        b"// only a comment\n[1, 2.5e-3, -Inf, NaN, +Infinity, \"\\u00e9\\ud83d\\ude00\", true, null, {},]".to_vec(),
    );
    fuzz(Target {
        name: "json",
        slot: 0,
        seeds,
        mutate: mutate_json,
        run: Box::new(|input| match json::parse(&String::from_utf8_lossy(input)) {
            Ok(_) => Outcome::Accepted,
            Err(e) if e.line >= 1 && e.column >= 1 => Outcome::Rejected(e.message),
            Err(e) => Outcome::Bad(format!("a syntax error without its line: {e}")),
        }),
        default_inputs: 4000,
        weight: 0.15,
    });
}

#[test]
fn fuzz_obj() {
    let mut seeds = vec![SMALL_OBJ.as_bytes().to_vec()];
    for scene in ["kitchen", "living-room", "study"] {
        let dir = root().join("scenes").join(scene).join("models");
        let mut files: Vec<PathBuf> =
            std::fs::read_dir(dir).into_iter().flatten().flatten().map(|e| e.path()).collect();
        files.sort();
        seeds.extend(files.iter().filter_map(|p| std::fs::read(p).ok()).filter(|b| b.len() <= 4 << 10));
    }
    fuzz(Target {
        name: "obj",
        slot: 1,
        seeds,
        mutate: mutate_obj,
        run: Box::new(|input| obj_outcome(mesh::parse_obj(&String::from_utf8_lossy(input)))),
        default_inputs: 3000,
        weight: 0.1,
    });
}

#[test]
fn fuzz_wo3() {
    let mut seeds = vec![cube_wo3(), wo3_bytes(&[[0.0; 3]; 3], &[[0, 1, 2]]), wo3_bytes(&[], &[])];
    for name in ["Ring.wo3", "Stand.wo3", "T-Ball.wo3"] {
        let path = root().join("../shared/scenes/materialtest").join(name);
        if let Ok(bytes) = std::fs::read(&path) {
            if bytes.len() <= 64 << 10 {
                seeds.push(bytes);
            }
        }
    }
    fuzz(Target {
        name: "wo3",
        slot: 2,
        seeds,
        mutate: mutate_wo3,
        run: Box::new(|input| match mesh::parse_wo3(input) {
            Ok(m) => mesh_invariants(&m),
            Err(e) => Outcome::Rejected(format!("{e:#}")),
        }),
        default_inputs: 4000,
        weight: 0.1,
    });
}

#[test]
fn fuzz_fiber() {
    let seeds = vec![fiber_bytes(&[3, 4], true), fiber_bytes(&[2, 2, 5], false), fiber_bytes(&[], true)];
    fuzz(Target {
        name: "fiber",
        slot: 3,
        seeds,
        mutate: mutate_fiber,
        run: Box::new(|input| match fiber::parse(input) {
            Ok(mut curves) => {
                let ends = &curves.curve_ends;
                if ends.windows(2).any(|w| w[0] > w[1])
                    || ends.last().is_some_and(|&e| e as usize > curves.points.len())
                {
                    return Outcome::Bad(format!("curve ends {ends:?} for {} points", curves.points.len()));
                }
                fiber::taper(&mut curves);
                Outcome::Accepted
            }
            Err(e) => Outcome::Rejected(format!("{e:#}")),
        }),
        default_inputs: 4000,
        weight: 0.1,
    });
}

#[test]
fn fuzz_scene_loader() {
    fuzz(scene_target(4));
}

#[test]
fn fuzz_exr() {
    fuzz(Target {
        name: "exr",
        slot: 5,
        seeds: exr_seeds(),
        mutate: mutate_exr,
        run: Box::new(|input| image_outcome(input, "frame.exr")),
        default_inputs: 1500,
        weight: 0.15,
    });
}

#[test]
fn fuzz_png() {
    fuzz(Target {
        name: "png",
        slot: 6,
        seeds: png_seeds(),
        mutate: mutate_png,
        run: Box::new(|input| image_outcome(input, "frame.png")),
        default_inputs: 1500,
        weight: 0.1,
    });
}

// ---------------------------------------------------------------------------------------------
// Crafted cases: the errors' wording, and the regressions the fuzzer found.

/// Runs `f` on a fresh 8 MiB thread (a main thread's stack) under the allocation cap,
/// returning its result and the largest single allocation it made.
fn capped<T: Send + 'static>(f: impl FnOnce() -> T + Send + 'static) -> (T, usize) {
    std::thread::Builder::new()
        .stack_size(8 << 20)
        .spawn(move || {
            SLOT.with(|s| s.set(7));
            CURRENT[7].lock().unwrap().0 = "crafted";
            LARGEST.with(|l| l.set(0));
            let out = f();
            (out, LARGEST.with(Cell::get))
        })
        .unwrap()
        .join()
        .unwrap()
}

fn write_scene(dir: &Path, json: &str) -> PathBuf {
    let path = dir.join("scene.json");
    std::fs::write(&path, json).unwrap();
    path
}

fn load_error(path: &Path) -> String {
    let path = path.to_path_buf();
    let (result, largest) = capped(move || tungsten::load(&path).map(|_| ()));
    assert!(largest < 16 << 20, "an allocation of {largest} bytes");
    format!("{:#}", result.unwrap_err())
}

#[test]
fn scene_errors_name_the_file_the_json_path_and_the_value() {
    let dir = tempfile::tempdir().unwrap();
    let cases = [
        (r#"{"camera": {"resolution": [1e9, 4294967295]}}"#, "`camera.resolution` = [1000000000, 4294967295]"),
        (
            r#"{"bsdfs": [{"type": "lambert", "albedo": "x"}, {"type": "lambert", "albedo": [1, NaN, 0]}]}"#,
            "`bsdfs[1].albedo[1]` = NaN",
        ),
        (r#"{"renderer": {"spp": -1}}"#, "`renderer.spp` = -1"),
        (r#"{"integrator": {"max_bounces": 4294967296}}"#, "`integrator.max_bounces` = 4294967296"),
        (
            r#"{"primitives": [{"type": "quad", "transform": {"scale": "big"}}]}"#,
            "`primitives[0].transform.scale` = \"big\"",
        ),
        (r#"{"primitives": [{"type": "quad", "bsdf": []}]}"#, "`primitives[0]` = {…}"),
        ("{\n  \"camera\": {\n    \"fov\": 60,,\n  }\n}", "line 3, column 15: expected a quoted key"),
    ];
    for (json, expected) in cases {
        let path = write_scene(dir.path(), json);
        let err = load_error(&path);
        assert!(err.contains(&path.display().to_string()) && err.contains(expected), "{json}\n→ {err}");
    }
}

#[test]
fn a_billion_vertex_mesh_header_is_an_error_without_the_allocation() {
    let dir = tempfile::tempdir().unwrap();
    let mut wo3 = cube_wo3();
    wo3[..8].copy_from_slice(&1_000_000_000u64.to_le_bytes());
    std::fs::write(dir.path().join("big.wo3"), &wo3).unwrap();
    std::fs::write(dir.path().join("bad.obj"), "v 0 0 0\nv 1 0 0\nv 0 1 0\nf 1 2 1e9\n").unwrap();
    for (file, expected) in
        [("big.wo3", "header says 1000000000 vertices"), ("bad.obj", "line 4: `1e9` is not a face corner")]
    {
        let json = format!(r#"{{"primitives": [{{"type": "mesh", "file": "{file}"}}]}}"#);
        let path = write_scene(dir.path(), &json);
        let err = load_error(&path);
        for part in [path.display().to_string(), "`primitives[0].file`".into(), file.into(), expected.into()] {
            assert!(err.contains(&part), "{file}: `{part}` is not in: {err}");
        }
    }
}

#[test]
fn a_fiber_file_of_hostile_counts_is_an_error_in_a_scene() {
    let dir = tempfile::tempdir().unwrap();
    let mut fiber = fiber_bytes(&[3, 4], true);
    fiber[32..40].copy_from_slice(&u64::MAX.to_le_bytes());
    std::fs::write(dir.path().join("hair.fiber"), &fiber).unwrap();
    let path = write_scene(dir.path(), r#"{"primitives": [{"type": "curves", "file": "hair.fiber"}]}"#);
    let err = load_error(&path);
    assert!(err.contains("hair.fiber") && err.contains("curve count is 18446744073709551615"), "{err}");
}

#[test]
fn bsdfs_nested_as_deep_as_the_json_allows_load() {
    let dir = tempfile::tempdir().unwrap();
    let mut bsdf = r#"{"type": "lambert"}"#.to_string();
    for _ in 0..250 {
        bsdf = format!(r#"{{"type": "mixed", "bsdf0": {bsdf}, "bsdf1": "x"}}"#);
    }
    let path = write_scene(dir.path(), &format!(r#"{{"primitives": [{{"type": "quad", "bsdf": {bsdf}}}]}}"#));
    let (result, _) = capped(move || tungsten::load(&path).map(|s| s.materials.len()));
    assert!(result.is_ok(), "{result:?}");
}

/// The first `box2i` value of an EXR header (the data window), as byte offsets.
fn exr_data_window(bytes: &[u8]) -> usize {
    let at = find(bytes, b"dataWindow\0box2i\0").expect("an EXR header has a data window");
    at + b"dataWindow\0box2i\0".len() + 4
}

fn read_image(bytes: Vec<u8>, name: &'static str) -> (String, usize) {
    let (result, largest) = capped(move || {
        let dir = tempfile::tempdir().unwrap();
        let path = dir.path().join(name);
        std::fs::write(&path, bytes).unwrap();
        quintet_interp::display::load_display_image(&path).map(|_| ()).map_err(|e| format!("{e:#}"))
    });
    (result.unwrap_err(), largest)
}

#[test]
fn exr_headers_of_huge_images_are_errors_without_the_allocation() {
    for seed in exr_seeds() {
        let window = exr_data_window(&seed);
        for (field, value) in [(2, 999_999_999i32), (3, 999_999_999), (2, i32::MAX), (0, i32::MIN), (3, 40_000)] {
            let mut bytes = seed.clone();
            bytes[window + 4 * field..window + 4 * field + 4].copy_from_slice(&value.to_le_bytes());
            let (err, largest) = read_image(bytes, "frame.exr");
            assert!(err.contains("frame.exr"), "{err}");
            assert!(largest <= proportionate(seed.len()), "{field} = {value}: an allocation of {largest} bytes");
        }
    }
}

#[test]
fn png_headers_of_huge_images_are_errors_without_the_allocation() {
    for seed in png_seeds().into_iter().take(4) {
        for (w, h) in [(100_000u32, 100_000u32), (30_000, 30_000), (1 << 31, 1), (8_000, 8_000)] {
            let mut bytes = seed.clone();
            bytes[16..20].copy_from_slice(&w.to_be_bytes());
            bytes[20..24].copy_from_slice(&h.to_be_bytes());
            fix_png_crcs(&mut bytes);
            let (err, largest) = read_image(bytes, "frame.png");
            assert!(err.contains("frame.png"), "{err}");
            assert!(largest <= proportionate(seed.len()), "{w}×{h}: an allocation of {largest} bytes");
        }
    }
}

/// Found by the fuzzer (run 2, seed 2): a tile whose chunk names resolution level (1, 0) of a
/// single-level file made the `exr` crate's decoder assert ("line should have been
/// filtered"); it is now an error naming the file.
#[test]
fn an_exr_tile_of_a_missing_level_is_an_error() {
    let seed = exr_seeds().into_iter().nth(7).expect("the tiled seed");
    let fields = exr_fields(&seed);
    // The first offset of the offset table points at the first tile: x, y, level x, level y.
    let (table, _) = *fields.iter().rev().find(|&&(_, width)| width == 8).expect("an offset table");
    let first = fields.iter().filter(|&&(_, width)| width == 8).map(|&(at, _)| at).min().unwrap();
    assert!(first <= table);
    let chunk = u64::from_le_bytes(seed[first..first + 8].try_into().unwrap()) as usize;
    let mut bytes = seed.clone();
    bytes[chunk + 8..chunk + 12].copy_from_slice(&1i32.to_le_bytes());
    let (err, _) = read_image(bytes, "frame.exr");
    assert!(err.contains("frame.exr") && err.contains("the EXR decoder failed"), "{err}");
}
