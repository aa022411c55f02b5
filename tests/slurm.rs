//! `quintet slurm` on a real Slurm: a single-node cluster (Debian's `slurm-wlm` and `munge`)
//! configured in a temporary directory, `slurmctld` and `slurmd` on 127.0.0.1. A 4-task array
//! makes the same dataset as a local `generate`; a task cancelled midway (`scancel`) loses
//! nothing, and a resubmission of only the incomplete shards completes the dataset. Skipped,
//! with the reason printed, where the Slurm or munge binaries are missing or not running as
//! root (`.ci/run` installs them).

mod common;

use std::collections::{BTreeMap, BTreeSet};
use std::path::{Path, PathBuf};
use std::process::{Child, Command, Stdio};
use std::time::{Duration, Instant, SystemTime};

use common::{fingerprint, json, lines, sample_dirs};
use quintet::cluster::{Layout, VariantState};

const TASKS: u32 = 4;
/// 2 scenes × 4 variants: two variants per shard, so that a task can be cancelled between
/// its first and its second.
const VARIANTS: u32 = 4;

fn quintet() -> Command {
    Command::new(env!("CARGO_BIN_EXE_quintet"))
}

fn which(program: &str) -> bool {
    std::env::var_os("PATH").is_some_and(|paths| std::env::split_paths(&paths).any(|dir| dir.join(program).is_file()))
}

/// A single-node Slurm cluster under a temporary directory. Dropping it cancels what is left
/// in its queue and stops the daemons it started, by their process ids.
struct Cluster {
    dir: tempfile::TempDir,
    conf: PathBuf,
    daemons: Vec<(&'static str, Child)>,
}

fn free_port() -> u16 {
    std::net::TcpListener::bind("127.0.0.1:0").unwrap().local_addr().unwrap().port()
}

fn wait_for(what: &str, timeout: Duration, mut ready: impl FnMut() -> bool) {
    let start = Instant::now();
    while !ready() {
        assert!(start.elapsed() < timeout, "timed out after {timeout:?} waiting for {what}");
        std::thread::sleep(Duration::from_millis(100));
    }
}

impl Cluster {
    fn start() -> Cluster {
        let dir = tempfile::tempdir().unwrap();
        let root = &dir.path().to_path_buf();
        for sub in ["munge", "state", "spool", "log"] {
            std::fs::create_dir_all(root.join(sub)).unwrap();
        }
        let key: Vec<u8> = (0..1024u32).map(|i| (i.wrapping_mul(2_654_435_761) >> 13) as u8).collect();
        let key_file = root.join("munge/munge.key");
        std::fs::write(&key_file, key).unwrap();
        use std::os::unix::fs::PermissionsExt;
        std::fs::set_permissions(&key_file, std::fs::Permissions::from_mode(0o600)).unwrap();
        std::fs::set_permissions(root.join("munge"), std::fs::Permissions::from_mode(0o700)).unwrap();
        let socket = root.join("munge/munge.socket");
        let log = |name: &str| std::fs::File::create(root.join("log").join(name)).unwrap();
        let mut cluster = Cluster { conf: root.join("slurm.conf"), daemons: Vec::new(), dir };
        let munged = Command::new("munged")
            .arg("--foreground")
            .arg("--force")
            .arg(format!("--key-file={}", key_file.display()))
            .arg(format!("--socket={}", socket.display()))
            .arg(format!("--pid-file={}", root.join("munge/munged.pid").display()))
            .arg(format!("--log-file={}", root.join("log/munged.log").display()))
            .arg(format!("--seed-file={}", root.join("munge/munged.seed").display()))
            .stdout(log("munged.out"))
            .stderr(log("munged.err"))
            .spawn()
            .expect("munged starts");
        cluster.daemons.push(("munged", munged));
        wait_for("munged's socket", Duration::from_secs(10), || socket.exists());

        let r = root.display();
        let conf = format!(
            "ClusterName=quintet-test\n\
             SlurmctldHost=localhost(127.0.0.1)\n\
             SlurmctldPort={ctld}\n\
             SlurmdPort={slurmd}\n\
             SlurmUser=root\n\
             SlurmdUser=root\n\
             AuthType=auth/munge\n\
             CredType=cred/munge\n\
             AuthInfo=socket={socket}\n\
             StateSaveLocation={r}/state\n\
             SlurmdSpoolDir={r}/spool\n\
             SlurmctldPidFile={r}/slurmctld.pid\n\
             SlurmdPidFile={r}/slurmd.pid\n\
             SlurmctldLogFile={r}/log/slurmctld.log\n\
             SlurmdLogFile={r}/log/slurmd.log\n\
             ProctrackType=proctrack/linuxproc\n\
             TaskPlugin=task/none\n\
             JobAcctGatherType=jobacct_gather/none\n\
             AccountingStorageType=accounting_storage/none\n\
             SelectType=select/cons_tres\n\
             SelectTypeParameters=CR_CPU\n\
             MpiDefault=none\n\
             MailProg=/bin/true\n\
             ReturnToService=2\n\
             KillWait=5\n\
             MinJobAge=600\n\
             NodeName=localhost NodeAddr=127.0.0.1 CPUs=2 State=UNKNOWN\n\
             PartitionName=debug Nodes=localhost Default=YES MaxTime=INFINITE State=UP\n",
            ctld = free_port(),
            slurmd = free_port(),
            socket = socket.display(),
        );
        std::fs::write(&cluster.conf, conf).unwrap();
        for (name, args) in [("slurmctld", &["-D", "-i"][..]), ("slurmd", &["-D", "-N", "localhost"][..])] {
            let child = Command::new(name)
                .args(args)
                .env("SLURM_CONF", &cluster.conf)
                .stdout(log(&format!("{name}.out")))
                .stderr(log(&format!("{name}.err")))
                .spawn()
                .unwrap_or_else(|e| panic!("{name} starts: {e}"));
            cluster.daemons.push((name, child));
        }
        let start = Instant::now();
        wait_for("the node to be idle in sinfo", Duration::from_secs(60), || {
            let state = cluster.run("sinfo", &["-h", "-n", "localhost", "-o", "%t"]);
            state.trim() == "idle"
        });
        eprintln!("slurm: cluster up in {:.1} s under {}", start.elapsed().as_secs_f64(), r);
        cluster
    }

    fn command(&self, program: &str) -> Command {
        let mut command = Command::new(program);
        command.env("SLURM_CONF", &self.conf);
        command
    }

    /// Stdout of a Slurm client command ("" when it fails).
    fn run(&self, program: &str, args: &[&str]) -> String {
        match self.command(program).args(args).stderr(Stdio::null()).output() {
            Ok(output) if output.status.success() => String::from_utf8_lossy(&output.stdout).into_owned(),
            _ => String::new(),
        }
    }

    /// `quintet` with this cluster's configuration.
    fn quintet(&self) -> Command {
        let mut command = quintet();
        command.env("SLURM_CONF", &self.conf);
        command
    }

    /// Waits until none of `jobs` is in the queue.
    fn wait_gone(&self, jobs: &[&str], timeout: Duration) {
        wait_for(&format!("jobs {jobs:?} to leave the queue"), timeout, || {
            self.run("squeue", &["-h", "-j", &jobs.join(","), "-o", "%i"]).trim().is_empty()
        });
    }

    /// The state of `job` (e.g. `12_1`) from `scontrol`, which keeps finished jobs for MinJobAge.
    fn state(&self, array: &str, task: u32) -> String {
        let text = self.run("scontrol", &["show", "job", "-o", array]);
        text.lines()
            .find(|l| l.split_whitespace().any(|f| f == format!("ArrayTaskId={task}")))
            .and_then(|l| l.split_whitespace().find_map(|f| f.strip_prefix("JobState=")))
            .unwrap_or("")
            .to_string()
    }

    fn logs(&self) -> String {
        let mut text = String::new();
        for entry in std::fs::read_dir(self.dir.path().join("log")).unwrap().flatten() {
            let body = std::fs::read_to_string(entry.path()).unwrap_or_default();
            let tail: Vec<&str> = body.lines().rev().take(15).collect();
            text.push_str(&format!("== {}\n", entry.path().display()));
            for line in tail.into_iter().rev() {
                text.push_str(line);
                text.push('\n');
            }
        }
        text
    }
}

impl Drop for Cluster {
    fn drop(&mut self) {
        // Whatever is still queued (a failed assertion midway) is cancelled first, so that no
        // job's processes outlive the daemons.
        let jobs = self.run("squeue", &["-h", "-o", "%A"]);
        let jobs: BTreeSet<&str> = jobs.split_whitespace().collect();
        if !jobs.is_empty() {
            let _ = self.command("scancel").args(&jobs).status();
            let deadline = Instant::now() + Duration::from_secs(20);
            while Instant::now() < deadline && !self.run("squeue", &["-h", "-o", "%A"]).trim().is_empty() {
                std::thread::sleep(Duration::from_millis(200));
            }
        }
        for (name, child) in self.daemons.iter_mut().rev() {
            let pid = child.id().to_string();
            let _ = Command::new("kill").args(["-TERM", &pid]).status();
            let deadline = Instant::now() + Duration::from_secs(10);
            while Instant::now() < deadline && child.try_wait().ok().flatten().is_none() {
                std::thread::sleep(Duration::from_millis(50));
            }
            if child.try_wait().ok().flatten().is_none() {
                eprintln!("slurm: {name} (pid {pid}) ignored SIGTERM; killing it");
                let _ = child.kill();
                let _ = child.wait();
            }
        }
    }
}

/// Runs `quintet slurm submit`, returning (array job, finalize job, the shards submitted).
fn submit(cluster: &Cluster, recipe: &Path, out: &Path) -> (String, String, Vec<u32>) {
    let output = cluster
        .quintet()
        .args(["slurm", "submit", "--recipe"])
        .arg(recipe)
        .arg("--out")
        .arg(out)
        .args(["--tasks", &TASKS.to_string(), "--cpus-per-task", "1"])
        .output()
        .unwrap();
    let stdout = String::from_utf8_lossy(&output.stdout).into_owned();
    assert!(output.status.success(), "submit failed:\n{stdout}\n{}", String::from_utf8_lossy(&output.stderr));
    eprint!("{stdout}");
    let field = |prefix: &str| {
        stdout
            .lines()
            .find_map(|l| l.strip_prefix(prefix))
            .and_then(|rest| rest.split_whitespace().next())
            .unwrap_or_else(|| panic!("no {prefix:?} line in\n{stdout}"))
            .to_string()
    };
    let (array, finalize) = (field("array job"), field("finalize job"));
    let jobs = common::lines(&out.join("slurm/jobs.jsonl"));
    let last = jobs.last().unwrap();
    assert_eq!(last["array_job"], array.as_str());
    let shards = last["shards"].as_array().unwrap().iter().map(|s| s.as_u64().unwrap() as u32).collect();
    (array, finalize, shards)
}

/// Shards with a variant that has neither `samples/<id>/sample.json` nor `rejected/<id>.json`,
/// decided here from the files (not through quintet's own progress code).
fn incomplete_shards(out: &Path, layout: &Layout) -> Vec<u32> {
    (0..TASKS)
        .filter(|&shard| {
            layout.shard_ids(shard).iter().any(|id| {
                !out.join("samples").join(id).join("sample.json").is_file()
                    && !out.join("rejected").join(format!("{id}.json")).is_file()
            })
        })
        .collect()
}

/// The dataset in `out` is the reference: same samples (sample.json but its timings, every
/// auxiliary channel), same rejections, one manifest line per sample, nothing left over.
fn assert_same_dataset(out: &Path, reference: &Path, what: &str) {
    assert_eq!(fingerprint(out), fingerprint(reference), "{what}: the samples are the local generate's");
    assert_eq!(lines(&out.join("rejected.jsonl")), lines(&reference.join("rejected.jsonl")), "{what}: rejections");
    let manifest = lines(&out.join("manifest.jsonl"));
    let ids: BTreeSet<&str> = manifest.iter().map(|l| l["id"].as_str().unwrap()).collect();
    assert_eq!(ids.len(), manifest.len(), "{what}: no sample is listed twice");
    assert_eq!(manifest, lines(&reference.join("manifest.jsonl")), "{what}: manifest");
    assert_eq!(json(&out.join("dataset.json"))["counts"], json(&reference.join("dataset.json"))["counts"]);
    let leftovers: Vec<PathBuf> =
        sample_dirs(out).into_iter().filter(|d| d.file_name().unwrap().to_string_lossy().starts_with('.')).collect();
    assert!(leftovers.is_empty(), "{what}: temporary folders left: {leftovers:?}");
}

fn status_json(cluster: &Cluster, out: &Path) -> serde_json::Value {
    let output = cluster.quintet().args(["slurm", "status", "--json"]).arg(out).output().unwrap();
    assert!(output.status.success(), "{}", String::from_utf8_lossy(&output.stderr));
    serde_json::from_slice(&output.stdout).unwrap()
}

fn status_text(cluster: &Cluster, out: &Path) -> String {
    let output = cluster.quintet().args(["slurm", "status"]).arg(out).output().unwrap();
    assert!(output.status.success(), "{}", String::from_utf8_lossy(&output.stderr));
    String::from_utf8_lossy(&output.stdout).into_owned()
}

#[test]
fn an_array_job_makes_the_local_dataset_and_survives_scancel() {
    let missing: Vec<&str> = ["munged", "slurmctld", "slurmd", "sbatch", "squeue", "scancel", "sinfo", "scontrol"]
        .into_iter()
        .filter(|p| !which(p))
        .collect();
    if !missing.is_empty() {
        eprintln!("SKIPPED: no Slurm here ({} not on PATH); `apt-get install slurm-wlm munge`", missing.join(", "));
        return;
    }
    let uid = Command::new("id").arg("-u").output().map(|o| String::from_utf8_lossy(&o.stdout).trim().to_string());
    if uid.as_deref().ok() != Some("0") {
        eprintln!("SKIPPED: the test cluster's slurmd must run as root (uid {uid:?})");
        return;
    }
    let total = Instant::now();
    let dir = tempfile::tempdir().unwrap();
    let recipe = common::recipe_file(dir.path(), VARIANTS, (32, 20), 4, r#", "filters": {"min_motion_px": 0.1}"#);
    let cluster = Cluster::start();
    let result = std::panic::catch_unwind(std::panic::AssertUnwindSafe(|| scenario(&cluster, dir.path(), &recipe)));
    if result.is_err() {
        eprintln!("slurm logs:\n{}", cluster.logs());
        for entry in walkdir::WalkDir::new(dir.path()).into_iter().flatten() {
            if entry.path().extension().is_some_and(|e| e == "out") {
                eprintln!(
                    "== {}\n{}",
                    entry.path().display(),
                    std::fs::read_to_string(entry.path()).unwrap_or_default()
                );
            }
        }
    }
    drop(cluster);
    eprintln!("slurm: the whole test took {:.1} s", total.elapsed().as_secs_f64());
    if let Err(panic) = result {
        std::panic::resume_unwind(panic);
    }
}

fn scenario(cluster: &Cluster, dir: &Path, recipe: &Path) {
    let loaded = quintet::recipe::LoadedRecipe::load(Some(recipe)).unwrap();
    let layout = Layout::from_recipe(&loaded, TASKS).unwrap();

    // The reference: one local generate.
    let start = Instant::now();
    let reference = dir.join("local");
    let output = quintet().args(["generate", "--recipe"]).arg(recipe).arg("--out").arg(&reference).output().unwrap();
    assert!(output.status.success(), "local generate: {}", String::from_utf8_lossy(&output.stderr));
    let accepted = sample_dirs(&reference).len();
    eprintln!("slurm: local generate in {:.1} s: {accepted} samples", start.elapsed().as_secs_f64());
    assert!(accepted >= 2, "the test recipe keeps samples to compare");

    // A 4-task array and its finalize job.
    let start = Instant::now();
    let out = dir.join("array");
    let (array, finalize, shards) = submit(cluster, recipe, &out);
    assert_eq!(shards, [0, 1, 2, 3]);
    let script = std::fs::read_to_string(out.join("slurm/shards.sbatch")).unwrap();
    for expected in ["#SBATCH --array=0-3", "--shard \"${SLURM_ARRAY_TASK_ID}/4\"", env!("CARGO_BIN_EXE_quintet")] {
        assert!(script.contains(expected), "{expected:?} in\n{script}");
    }
    cluster.wait_gone(&[&array, &finalize], Duration::from_secs(240));
    eprintln!("slurm: array {array} and finalize {finalize} done in {:.1} s", start.elapsed().as_secs_f64());
    for task in 0..TASKS {
        assert_eq!(cluster.state(&array, task), "COMPLETED", "task {task}\n{}", cluster.logs());
    }
    assert_same_dataset(&out, &reference, "array job");
    let status = status_json(cluster, &out);
    assert_eq!(status["remaining"], 0);
    for shard in status["shards"].as_array().unwrap() {
        assert_eq!(shard["remaining"], 0);
        assert_eq!(shard["status"]["state"], "complete", "{shard}");
        assert_eq!(shard["slurm"]["state"], "COMPLETED", "{shard}");
    }
    eprint!("{}", status_text(cluster, &out));

    // Again, cancelling one task between its first and second variant.
    let start = Instant::now();
    let out = dir.join("cancelled");
    let (array, finalize, _) = submit(cluster, recipe, &out);
    let mut victim = None;
    wait_for("a task with one variant done and one to go", Duration::from_secs(240), || {
        for shard in 0..TASKS {
            let states: Vec<VariantState> =
                layout.shard_ids(shard).iter().map(|id| quintet::cluster::variant_state(&out, id, false)).collect();
            let done = states.iter().filter(|s| **s != VariantState::Remaining).count();
            if done >= 1 && done < states.len() && cluster.state(&array, shard) == "RUNNING" {
                let task = format!("{array}_{shard}");
                let status = cluster.command("scancel").arg(&task).status().unwrap();
                assert!(status.success());
                victim = Some(shard);
                return true;
            }
        }
        false
    });
    let victim = victim.unwrap();
    eprintln!("slurm: cancelled {array}_{victim} after {:.1} s", start.elapsed().as_secs_f64());
    cluster.wait_gone(&[&array, &finalize], Duration::from_secs(240));
    assert_eq!(cluster.state(&array, victim), "CANCELLED");
    let incomplete = incomplete_shards(&out, &layout);
    assert!(incomplete.contains(&victim), "the cancelled shard {victim} is incomplete: {incomplete:?}");
    let status = status_json(cluster, &out);
    let shard = &status["shards"][victim as usize];
    assert!(shard["remaining"].as_u64().unwrap() >= 1);
    assert_eq!(shard["slurm"]["state"], "CANCELLED", "{shard}");
    assert!(shard["failure"].as_str().unwrap().contains("CANCELLED"), "{shard}");
    eprint!("{}", status_text(cluster, &out));
    // What was complete stays untouched by the resubmission.
    let kept: BTreeMap<String, SystemTime> = sample_dirs(&out)
        .iter()
        .map(|d| {
            let modified = std::fs::metadata(d.join("sample.json")).unwrap().modified().unwrap();
            (d.file_name().unwrap().to_string_lossy().into_owned(), modified)
        })
        .collect();

    let (array, finalize, shards) = submit(cluster, recipe, &out);
    assert_eq!(shards, incomplete, "only the incomplete shards are resubmitted");
    let script = std::fs::read_to_string(out.join("slurm/shards.sbatch")).unwrap();
    assert!(script.contains(&format!("#SBATCH --array={}", quintet::cluster::index_list(&incomplete))), "{script}");
    cluster.wait_gone(&[&array, &finalize], Duration::from_secs(240));
    eprintln!("slurm: resubmitted {array} (shards {shards:?}) done after {:.1} s", start.elapsed().as_secs_f64());
    for (id, modified) in &kept {
        let now = std::fs::metadata(out.join("samples").join(id).join("sample.json")).unwrap().modified().unwrap();
        assert_eq!(&now, modified, "{id} was not made again");
    }
    assert_same_dataset(&out, &reference, "cancelled and resubmitted");
    assert_eq!(status_json(cluster, &out)["remaining"], 0);

    // Nothing is left to submit.
    let output = cluster
        .quintet()
        .args(["slurm", "submit", "--recipe"])
        .arg(recipe)
        .arg("--out")
        .arg(&out)
        .args(["--tasks", "4"])
        .output()
        .unwrap();
    let stdout = String::from_utf8_lossy(&output.stdout);
    assert!(output.status.success() && stdout.contains("nothing to submit"), "{stdout}");
}
