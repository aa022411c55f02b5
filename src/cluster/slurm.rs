//! `quintet slurm submit` and `quintet slurm status`: the shards of a recipe as a Slurm array
//! job (task I runs `quintet generate --shard I/N`) with a finalize job after it, and their
//! progress read back from the output folder and from `squeue`/`sacct`/`scontrol`.
//!
//! What a submission leaves in `DIR/slurm/`: `shards.sbatch` and `finalize.sbatch` (the
//! scripts, self-describing, as last submitted), `submit.json` (recipe, task count, binary),
//! `jobs.jsonl` (one line per submission: job ids and shards) and `logs/`.

use std::collections::{BTreeMap, BTreeSet};
use std::fmt::Write as _;
use std::path::{Path, PathBuf};
use std::process::Command;

use anyhow::{bail, Context, Result};
use serde::{Deserialize, Serialize};
use serde_json::json;

use super::{index_list, parse_index_list, progress, shell_quote, Layout, ShardProgress};
use crate::package;
use crate::recipe::LoadedRecipe;

/// `DIR/slurm/`.
pub fn slurm_dir(out: &Path) -> PathBuf {
    out.join("slurm")
}

/// Options of `quintet slurm submit`.
#[derive(Debug, Clone, Default)]
pub struct SubmitOptions {
    pub recipe: PathBuf,
    pub out: PathBuf,
    pub tasks: u32,
    /// Renderer workers inside each task (`generate --jobs`).
    pub jobs: usize,
    pub partition: Option<String>,
    pub time: Option<String>,
    pub cpus_per_task: Option<u32>,
    pub mem: Option<String>,
    /// More `#SBATCH` options, verbatim (e.g. `--account=A`, `--qos=Q`).
    pub sbatch_args: Vec<String>,
    /// The quintet binary the tasks run [default: this one].
    pub quintet: Option<PathBuf>,
    /// Write the scripts, submit nothing.
    pub dry_run: bool,
    /// Check accepted samples' checksums when deciding what is complete.
    pub verify: bool,
}

/// `DIR/slurm/submit.json`: what the folder was submitted with.
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize)]
pub struct SubmitRecord {
    pub recipe: PathBuf,
    pub out: PathBuf,
    pub layout: Layout,
    pub quintet: PathBuf,
    pub quintet_version: String,
}

/// One line of `DIR/slurm/jobs.jsonl`.
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize)]
pub struct JobRecord {
    pub submitted: u64,
    pub array_job: String,
    pub finalize_job: Option<String>,
    pub shards: Vec<u32>,
}

/// What `submit` did.
#[derive(Debug, Clone)]
pub struct Submission {
    pub script: PathBuf,
    pub finalize_script: PathBuf,
    pub tasks: u32,
    /// Shards complete on disk (not submitted).
    pub complete: Vec<u32>,
    /// Incomplete shards whose task from an earlier submission is still queued or running
    /// (not submitted again, so that no two processes make the same variants).
    pub live: Vec<(u32, String)>,
    /// The shards in this submission's `--array`.
    pub shards: Vec<u32>,
    pub array_job: Option<String>,
    pub finalize_job: Option<String>,
    pub dry_run: bool,
}

impl Submission {
    /// The lines `quintet slurm submit` prints.
    pub fn report(&self) -> String {
        let mut text = String::new();
        let _ = writeln!(text, "script      {}", self.script.display());
        let _ = writeln!(text, "finalize    {}", self.finalize_script.display());
        let _ = writeln!(
            text,
            "shards      {} of {} complete, {} still queued or running, {} to submit: [{}]",
            self.complete.len(),
            self.tasks,
            self.live.len(),
            self.shards.len(),
            index_list(&self.shards)
        );
        for (shard, job) in &self.live {
            let _ = writeln!(text, "live        shard {shard} is job {job}; not submitted again");
        }
        match (&self.array_job, self.dry_run) {
            (_, true) => {
                let _ = writeln!(text, "dry run     nothing submitted; `sbatch {}` would", self.script.display());
            }
            (Some(array), false) => {
                let _ = writeln!(text, "array job   {array} (--array={})", index_list(&self.shards));
                if let Some(finalize) = &self.finalize_job {
                    let _ = writeln!(text, "finalize job {finalize} (--dependency=afterany:{array})");
                }
            }
            (None, false) if self.shards.is_empty() && self.live.is_empty() => {
                let _ = writeln!(text, "nothing to submit: every shard is complete (`quintet finalize` joins them)");
            }
            (None, false) => {
                let _ = writeln!(text, "nothing to submit now: the incomplete shards are still in Slurm");
            }
        }
        text
    }
}

fn unix_now() -> u64 {
    std::time::SystemTime::now().duration_since(std::time::UNIX_EPOCH).map_or(0, |d| d.as_secs())
}

fn absolute(path: &Path) -> Result<PathBuf> {
    std::path::absolute(path).with_context(|| format!("cannot make {} absolute", path.display()))
}

/// Reads `DIR/slurm/submit.json`.
pub fn read_submit_record(out: &Path) -> Option<SubmitRecord> {
    serde_json::from_slice(&std::fs::read(slurm_dir(out).join("submit.json")).ok()?).ok()
}

/// Reads `DIR/slurm/jobs.jsonl`, oldest first.
pub fn read_job_records(out: &Path) -> Vec<JobRecord> {
    std::fs::read_to_string(slurm_dir(out).join("jobs.jsonl"))
        .unwrap_or_default()
        .lines()
        .filter_map(|l| serde_json::from_str(l).ok())
        .collect()
}

/// Writes the scripts and submits the incomplete shards (see the module documentation).
pub fn submit(options: &SubmitOptions) -> Result<Submission> {
    if options.tasks == 0 {
        bail!("--tasks must be at least 1");
    }
    let recipe_path = absolute(&options.recipe)?;
    let recipe = LoadedRecipe::load(Some(&recipe_path))?;
    std::fs::create_dir_all(&options.out).with_context(|| format!("cannot create {}", options.out.display()))?;
    let out = absolute(&options.out)?;
    let layout = Layout::from_recipe(&recipe, options.tasks)?;
    let quintet = match &options.quintet {
        Some(path) => absolute(path)?,
        None => std::env::current_exe().context("cannot find this quintet binary's path")?,
    };

    // The folder must hold this recipe's dataset, split the same way.
    if let Ok(bytes) = std::fs::read(package::plan_file(&out)) {
        let plan: serde_json::Value = serde_json::from_slice(&bytes).context("plan.json is not valid JSON")?;
        if plan["recipe"] != serde_json::to_value(&recipe.recipe)? {
            bail!(
                "{} holds a dataset of a different recipe (its plan.json differs from {}): use another --out",
                out.display(),
                recipe_path.display()
            );
        }
    }
    if let Some(previous) = read_submit_record(&out) {
        if previous.layout.tasks != options.tasks {
            bail!(
                "{} was submitted with --tasks {}; resubmit with the same count (shard I of N is a fixed set \
                 of variants), or remove {} once none of its jobs is left in Slurm",
                out.display(),
                previous.layout.tasks,
                slurm_dir(&out).join("submit.json").display()
            );
        }
    }

    let shards = progress(&out, &layout, options.verify);
    let complete: Vec<u32> = shards.iter().filter(|p| p.complete()).map(|p| p.shard).collect();
    let mut live = Vec::new();
    let mut live_shards = BTreeSet::new();
    for record in read_job_records(&out) {
        let view = task_states(&record.array_job);
        for (shard, task) in view.tasks {
            if task.is_live() && live_shards.insert(shard) {
                live.push((shard, task.job));
            }
        }
    }
    let to_submit: Vec<u32> =
        shards.iter().filter(|p| !p.complete() && !live_shards.contains(&p.shard)).map(|p| p.shard).collect();
    live.retain(|(shard, _)| !complete.contains(shard));

    let dir = slurm_dir(&out);
    std::fs::create_dir_all(dir.join("logs"))?;
    let script = dir.join("shards.sbatch");
    let finalize_script = dir.join("finalize.sbatch");
    let record = SubmitRecord {
        recipe: recipe_path.clone(),
        out: out.clone(),
        layout: layout.clone(),
        quintet: quintet.clone(),
        quintet_version: env!("CARGO_PKG_VERSION").into(),
    };
    let text = array_script(options, &record, &recipe.recipe.name, &to_submit, &complete);
    package::write_atomic(&script, text.as_bytes())?;
    package::write_atomic(&finalize_script, finalize_script_text(options, &record).as_bytes())?;
    package::write_atomic(&dir.join("submit.json"), &serde_json::to_vec_pretty(&record)?)?;

    let mut submission = Submission {
        script: script.clone(),
        finalize_script: finalize_script.clone(),
        tasks: options.tasks,
        complete,
        live,
        shards: to_submit,
        array_job: None,
        finalize_job: None,
        dry_run: options.dry_run,
    };
    if options.dry_run || submission.shards.is_empty() {
        return Ok(submission);
    }
    // The array job is recorded before anything else can fail, so that a rerun knows its
    // tasks are in the queue and does not submit them twice.
    let array_job = sbatch(&[script.as_os_str().to_owned()])?;
    let jobs_file = dir.join("jobs.jsonl");
    let earlier = std::fs::read_to_string(&jobs_file).unwrap_or_default();
    let mut line = JobRecord {
        submitted: unix_now(),
        array_job: array_job.clone(),
        finalize_job: None,
        shards: submission.shards.clone(),
    };
    let record_line = |line: &JobRecord| -> Result<()> {
        let text = format!("{earlier}{}\n", serde_json::to_string(line)?);
        package::write_atomic(&jobs_file, text.as_bytes())
    };
    record_line(&line)?;
    let finalize_job =
        sbatch(&[format!("--dependency=afterany:{array_job}").into(), finalize_script.as_os_str().to_owned()])
            .with_context(|| format!("array job {array_job} is submitted, its finalize job is not"))?;
    line.finalize_job = Some(finalize_job.clone());
    record_line(&line)?;
    submission.array_job = Some(array_job);
    submission.finalize_job = Some(finalize_job);
    Ok(submission)
}

/// `sbatch --parsable ARGS`, returning the job id.
fn sbatch(args: &[std::ffi::OsString]) -> Result<String> {
    let output = Command::new("sbatch")
        .arg("--parsable")
        .args(args)
        .output()
        .context("cannot run sbatch (is Slurm installed here, and this a submit host?)")?;
    if !output.status.success() {
        bail!("sbatch failed: {}", String::from_utf8_lossy(&output.stderr).trim());
    }
    let stdout = String::from_utf8_lossy(&output.stdout);
    // `--parsable` prints `jobid` or `jobid;cluster`.
    let id = stdout.trim().split(';').next().unwrap_or_default().to_string();
    if id.is_empty() || !id.chars().all(|c| c.is_ascii_digit()) {
        bail!("sbatch printed {:?}, not a job id", stdout.trim());
    }
    Ok(id)
}

fn sbatch_lines(options: &SubmitOptions, cpus: bool) -> String {
    let mut lines = String::new();
    if let Some(partition) = &options.partition {
        let _ = writeln!(lines, "#SBATCH --partition={partition}");
    }
    if let Some(time) = &options.time {
        let _ = writeln!(lines, "#SBATCH --time={time}");
    }
    if cpus {
        if let Some(cpus) = options.cpus_per_task {
            let _ = writeln!(lines, "#SBATCH --cpus-per-task={cpus}");
        }
        if let Some(mem) = &options.mem {
            let _ = writeln!(lines, "#SBATCH --mem={mem}");
        }
    }
    for arg in &options.sbatch_args {
        let _ = writeln!(lines, "#SBATCH {arg}");
    }
    lines
}

fn array_script(
    options: &SubmitOptions,
    record: &SubmitRecord,
    name: &str,
    shards: &[u32],
    complete: &[u32],
) -> String {
    let (out, recipe, quintet) = (record.out.display(), record.recipe.display(), record.quintet.display());
    let n = record.layout.tasks;
    let planned = record.layout.scenes.len() as u64 * u64::from(record.layout.variants_per_scene);
    let array =
        if shards.is_empty() { "none (every shard is complete or still in Slurm)".into() } else { index_list(shards) };
    let command = [
        shell_quote(&record.quintet.to_string_lossy()),
        "generate".into(),
        "--recipe".into(),
        shell_quote(&record.recipe.to_string_lossy()),
        "--out".into(),
        shell_quote(&record.out.to_string_lossy()),
        "--shard".into(),
        format!("\"${{SLURM_ARRAY_TASK_ID}}/{n}\""),
        "--jobs".into(),
        options.jobs.max(1).to_string(),
        "--no-finalize".into(),
    ]
    .join(" ");
    format!(
        r#"#!/bin/bash
# quintet {version}: shards of a dataset as a Slurm array job, written by `quintet slurm submit`.
#
#   recipe    {recipe} ({name}: {planned} variants planned)
#   output    {out}
#   tasks     {n}: array task I runs `quintet generate --shard I/{n}`, the variants whose global
#             index is I mod {n}; every task writes into the output above (shared storage)
#   this run  shards {array}; complete before it: [{complete}]
#   binary    {quintet}
#
# Resubmit (after a failure, a time limit or scancel) with the same command:
#   {resubmit}
# It submits only the shards that are not complete; what a killed task had completed is kept.
# Progress: {quintet} slurm status {out}
# After the array, finalize.sbatch (submitted with --dependency=afterany on this job) writes
# manifest.jsonl, rejected.jsonl and dataset.json.
#SBATCH --job-name=quintet-{job_name}
#SBATCH --array={array_line}
#SBATCH --output={out}/slurm/logs/shard-%a.%A.out
{sbatch}
set -eu
exec {command}
"#,
        version = record.quintet_version,
        resubmit = resubmit_command(options, record),
        complete = index_list(complete),
        job_name = job_name(name),
        // With nothing to submit, `sbatch` by hand reruns every shard (complete variants are skipped).
        array_line = if shards.is_empty() { format!("0-{}", n - 1) } else { index_list(shards) },
        sbatch = sbatch_lines(options, true).trim_end(),
    )
}

/// The `quintet slurm submit` command line that made this submission (absolute paths).
fn resubmit_command(options: &SubmitOptions, record: &SubmitRecord) -> String {
    let path = |p: &Path| shell_quote(&p.to_string_lossy());
    let mut words = vec![
        path(&record.quintet),
        "slurm submit --recipe".into(),
        path(&record.recipe),
        "--out".into(),
        path(&record.out),
        format!("--tasks {}", record.layout.tasks),
    ];
    let mut flag = |name: &str, value: Option<String>| {
        if let Some(value) = value {
            words.push(format!("--{name} {}", shell_quote(&value)));
        }
    };
    flag("partition", options.partition.clone());
    flag("time", options.time.clone());
    flag("cpus-per-task", options.cpus_per_task.map(|c| c.to_string()));
    flag("mem", options.mem.clone());
    flag("jobs", (options.jobs > 1).then(|| options.jobs.to_string()));
    flag("quintet", options.quintet.as_ref().map(|_| record.quintet.to_string_lossy().into_owned()));
    for arg in &options.sbatch_args {
        words.push(format!("--sbatch-arg={}", shell_quote(arg)));
    }
    words.join(" ")
}

fn finalize_script_text(options: &SubmitOptions, record: &SubmitRecord) -> String {
    let quintet = shell_quote(&record.quintet.to_string_lossy());
    let out = shell_quote(&record.out.to_string_lossy());
    format!(
        r#"#!/bin/bash
# quintet {version}: joins the shards in {out_text} into one dataset (manifest.jsonl,
# rejected.jsonl, dataset.json), written by `quintet slurm submit`. It is submitted with
# --dependency=afterany:<array job>: it runs when every task has ended, however it ended, so
# that a failed or cancelled task does not leave it pending for ever; the dataset card then
# counts what is complete, and `quintet slurm status` says what is missing.
#SBATCH --job-name=quintet-finalize
#SBATCH --output={out_text}/slurm/logs/finalize.%j.out
{sbatch}
set -eu
{quintet} finalize {out}
exec {quintet} slurm status {out}
"#,
        version = record.quintet_version,
        out_text = record.out.display(),
        sbatch = sbatch_lines(options, false).trim_end(),
    )
}

fn job_name(name: &str) -> String {
    let name: String = name.chars().map(|c| if c.is_ascii_alphanumeric() || c == '-' { c } else { '_' }).collect();
    if name.is_empty() {
        "dataset".into()
    } else {
        name
    }
}

/// A Slurm job or array task's state.
#[derive(Debug, Clone, PartialEq, Serialize)]
pub struct TaskState {
    /// `<array job>_<task>` or the job id.
    pub job: String,
    /// `PENDING`, `RUNNING`, `COMPLETED`, `FAILED`, `CANCELLED`, `TIMEOUT`, `NODE_FAIL`, …
    pub state: String,
    pub reason: Option<String>,
    pub exit_code: Option<String>,
}

impl TaskState {
    /// Still queued or running.
    pub fn is_live(&self) -> bool {
        [
            "PENDING",
            "RUNNING",
            "CONFIGURING",
            "COMPLETING",
            "SUSPENDED",
            "REQUEUED",
            "REQUEUE_HOLD",
            "REQUEUE_FED",
            "RESIZING",
            "SIGNALING",
            "STAGE_OUT",
            "STOPPED",
        ]
        .contains(&self.state.as_str())
    }
}

/// What Slurm says about a job's tasks, and what could not be asked.
#[derive(Debug, Clone, Default, Serialize)]
pub struct SlurmView {
    pub tasks: BTreeMap<u32, TaskState>,
    pub notes: Vec<String>,
}

fn run(program: &str, args: &[&str]) -> std::result::Result<String, String> {
    match Command::new(program).args(args).output() {
        Ok(output) if output.status.success() => Ok(String::from_utf8_lossy(&output.stdout).into_owned()),
        Ok(output) => Err(format!("{program}: {}", String::from_utf8_lossy(&output.stderr).trim())),
        Err(error) => Err(format!("{program}: {error}")),
    }
}

/// The state of every task of array job `array_job`: finished ones from `sacct` (or, where
/// accounting is off, `scontrol show job`, which remembers jobs for `MinJobAge`), live ones
/// from `squeue`.
pub fn task_states(array_job: &str) -> SlurmView {
    let mut view = SlurmView::default();
    let put = |view: &mut SlurmView, job: &str, state: &str, reason: Option<&str>, exit: Option<&str>| {
        let Some((_, tasks)) = job.split_once('_') else { return };
        let Some(indices) = parse_index_list(tasks) else { return };
        let state = state.split_whitespace().next().unwrap_or(state).to_string(); // "CANCELLED by 0"
        for index in indices {
            view.tasks.insert(
                index,
                TaskState {
                    job: format!("{array_job}_{index}"),
                    state: state.clone(),
                    reason: reason.filter(|r| !r.is_empty() && *r != "None").map(String::from),
                    exit_code: exit.map(String::from),
                },
            );
        }
    };
    match run("sacct", &["-n", "-P", "-X", "-j", array_job, "-o", "JobID,State,ExitCode"]) {
        Ok(text) => {
            for line in text.lines() {
                let fields: Vec<&str> = line.split('|').collect();
                if let [job, state, exit] = fields[..] {
                    put(&mut view, job, state, None, Some(exit));
                }
            }
        }
        Err(sacct) => match run("scontrol", &["show", "job", "-o", array_job]) {
            Ok(text) => {
                for line in text.lines() {
                    let field = |key: &str| {
                        line.split_whitespace().find_map(|f| f.strip_prefix(key).and_then(|v| v.strip_prefix('=')))
                    };
                    if let (Some(task), Some(state)) = (field("ArrayTaskId"), field("JobState")) {
                        put(&mut view, &format!("{array_job}_{task}"), state, field("Reason"), field("ExitCode"));
                    }
                }
                view.notes.push(format!("{sacct}; finished tasks from scontrol (kept for MinJobAge only)"));
            }
            Err(scontrol) => view.notes.push(format!("{sacct}; {scontrol}")),
        },
    }
    match run("squeue", &["-h", "-r", "-j", array_job, "-o", "%i|%T|%r"]) {
        Ok(text) => {
            for line in text.lines() {
                let fields: Vec<&str> = line.split('|').collect();
                if let [job, state, reason] = fields[..] {
                    put(&mut view, job, state, Some(reason), None);
                }
            }
        }
        // squeue rejects the id of a job that has left the queue: nothing is live.
        Err(error) if error.contains("Invalid job id") => {}
        Err(error) => view.notes.push(error),
    }
    view
}

/// The state of one plain job (the finalize job).
pub fn job_state(job: &str) -> Option<TaskState> {
    let from_squeue = run("squeue", &["-h", "-j", job, "-o", "%T|%r"]).ok().and_then(|text| {
        let line = text.lines().next()?.to_string();
        let (state, reason) = line.split_once('|')?;
        Some(TaskState {
            job: job.into(),
            state: state.into(),
            reason: Some(reason.to_string()).filter(|r| r != "None"),
            exit_code: None,
        })
    });
    from_squeue.or_else(|| {
        let text = run("sacct", &["-n", "-P", "-X", "-j", job, "-o", "State,ExitCode"])
            .ok()
            .filter(|t| !t.trim().is_empty())
            .map(|t| t.replace('|', " ExitCode="))
            .map(|t| format!("JobState={t}"))
            .or_else(|| run("scontrol", &["show", "job", "-o", job]).ok())?;
        let field = |key: &str| {
            text.split_whitespace()
                .find_map(|f| f.strip_prefix(key).and_then(|v| v.strip_prefix('=')))
                .map(String::from)
        };
        Some(TaskState {
            job: job.into(),
            state: field("JobState")?,
            reason: field("Reason").filter(|r| r != "None"),
            exit_code: field("ExitCode"),
        })
    })
}

/// What `quintet slurm status` reports.
#[derive(Debug, Clone, Serialize)]
pub struct StatusReport {
    pub out: PathBuf,
    pub tasks: u32,
    pub planned: u64,
    pub accepted: u64,
    pub rejected: u64,
    pub remaining: u64,
    pub rejected_by_reason: BTreeMap<String, u64>,
    pub shards: Vec<ShardReport>,
    pub finalize_job: Option<TaskState>,
    /// `dataset.json`'s counts, if finalized.
    pub finalized: Option<serde_json::Value>,
    pub notes: Vec<String>,
}

/// One shard in [`StatusReport`].
#[derive(Debug, Clone, Serialize)]
pub struct ShardReport {
    #[serde(flatten)]
    pub progress: ShardProgress,
    /// The shard's task in the latest submission that ran it.
    pub slurm: Option<TaskState>,
    /// Why it is not complete, when something says so.
    pub failure: Option<String>,
}

/// Reads a dataset folder's progress per shard, and Slurm's view of its jobs. `tasks`
/// defaults to the count in `DIR/slurm/submit.json`.
pub fn status(out: &Path, tasks: Option<u32>, verify: bool) -> Result<StatusReport> {
    let record = read_submit_record(out);
    let layout = match (&record, tasks) {
        (Some(record), None) => record.layout.clone(),
        (Some(record), Some(n)) if n == record.layout.tasks => record.layout.clone(),
        (_, Some(n)) => Layout::from_plan(out, n)?,
        (None, None) => bail!(
            "{} has no slurm/submit.json (it was not submitted by `quintet slurm submit`): give --tasks N",
            out.display()
        ),
    };
    let mut notes = Vec::new();
    let mut slurm: BTreeMap<u32, TaskState> = BTreeMap::new();
    let jobs = read_job_records(out);
    for job in &jobs {
        let view = task_states(&job.array_job);
        for note in view.notes {
            if !notes.contains(&note) {
                notes.push(note);
            }
        }
        for (shard, task) in view.tasks {
            if job.shards.contains(&shard) {
                slurm.insert(shard, task); // later submissions win
            }
        }
    }
    let finalize_job = jobs.last().and_then(|j| j.finalize_job.as_deref()).and_then(job_state);
    let shards: Vec<ShardReport> = progress(out, &layout, verify)
        .into_iter()
        .map(|progress| {
            let task = slurm.remove(&progress.shard);
            let failure = if progress.complete() {
                None
            } else {
                let recorded = progress.status.as_ref().and_then(|s| match s.state.as_str() {
                    "failed" | "terminated" => Some(format!("{}: {}", s.state, s.error.clone().unwrap_or_default())),
                    _ => None,
                });
                let from_slurm = task
                    .as_ref()
                    .filter(|t| !t.is_live() && t.state != "COMPLETED")
                    .map(|t| format!("Slurm {} {}", t.job, t.state));
                let vanished = progress
                    .status
                    .as_ref()
                    .filter(|s| s.state == "running")
                    .and(task.as_ref())
                    .filter(|t| !t.is_live())
                    .map(|_| "its last run stopped without a word (killed, or its node failed)".to_string());
                let parts: Vec<String> = [recorded, from_slurm, vanished].into_iter().flatten().collect();
                (!parts.is_empty()).then(|| parts.join("; "))
            };
            ShardReport { progress, slurm: task, failure }
        })
        .collect();
    let sum = |f: fn(&ShardProgress) -> u64| shards.iter().map(|s| f(&s.progress)).sum::<u64>();
    let mut rejected_by_reason = BTreeMap::new();
    for shard in &shards {
        for (reason, n) in &shard.progress.rejected_by_reason {
            *rejected_by_reason.entry(reason.clone()).or_default() += n;
        }
    }
    let finalized = std::fs::read(out.join("dataset.json"))
        .ok()
        .and_then(|b| serde_json::from_slice::<serde_json::Value>(&b).ok())
        .map(|card| card["counts"].clone());
    Ok(StatusReport {
        out: out.to_path_buf(),
        tasks: layout.tasks,
        planned: sum(|p| p.planned),
        accepted: sum(|p| p.accepted),
        rejected: sum(|p| p.rejected),
        remaining: sum(|p| p.remaining),
        rejected_by_reason,
        shards,
        finalize_job,
        finalized,
        notes,
    })
}

impl StatusReport {
    /// The table `quintet slurm status` prints.
    pub fn report(&self) -> String {
        let mut text = String::new();
        let complete = self.shards.iter().filter(|s| s.progress.complete()).count();
        let _ = writeln!(
            text,
            "dataset     {}: {} planned, {} accepted, {} rejected, {} remaining; {complete} of {} shards complete",
            self.out.display(),
            self.planned,
            self.accepted,
            self.rejected,
            self.remaining,
            self.tasks
        );
        if !self.rejected_by_reason.is_empty() {
            let reasons: Vec<String> = self.rejected_by_reason.iter().map(|(r, n)| format!("{n} {r}")).collect();
            let _ = writeln!(text, "rejected    {}", reasons.join(", "));
        }
        match &self.finalized {
            Some(counts) => {
                let _ = writeln!(
                    text,
                    "finalized   dataset.json counts {} accepted, {} rejected of {} planned",
                    counts["accepted"], counts["rejected"], counts["planned"]
                );
            }
            None => {
                let _ = writeln!(text, "finalized   not yet (no dataset.json)");
            }
        }
        if let Some(job) = &self.finalize_job {
            let _ = writeln!(
                text,
                "finalize    job {} {}{}",
                job.job,
                job.state,
                job.reason.as_ref().map(|r| format!(" ({r})")).unwrap_or_default()
            );
        }
        let _ = writeln!(text, "shard  planned  accepted  rejected  remaining  run         slurm");
        for shard in &self.shards {
            let p = &shard.progress;
            let run = p.status.as_ref().map_or("-".to_string(), |s| s.state.clone());
            let slurm = shard.slurm.as_ref().map_or("-".to_string(), |t| {
                let reason = t.reason.as_ref().map(|r| format!(" ({r})")).unwrap_or_default();
                format!("{} {}{reason}", t.job, t.state)
            });
            let writing = if p.writing > 0 { format!(" ({} writing)", p.writing) } else { String::new() };
            let _ = writeln!(
                text,
                "{:<5}  {:<7}  {:<8}  {:<8}  {:<9}  {:<10}  {slurm}",
                p.shard,
                p.planned,
                p.accepted,
                p.rejected,
                format!("{}{writing}", p.remaining),
                run
            );
        }
        let failures: Vec<&ShardReport> = self.shards.iter().filter(|s| s.failure.is_some()).collect();
        if !failures.is_empty() {
            let _ = writeln!(text, "failures");
            for shard in failures {
                let _ = writeln!(
                    text,
                    "  shard {}: {}; remaining {}{}",
                    shard.progress.shard,
                    shard.failure.as_deref().unwrap_or_default(),
                    shard.progress.remaining_ids.join(", "),
                    if shard.progress.remaining as usize > shard.progress.remaining_ids.len() { ", …" } else { "" }
                );
            }
        }
        for note in &self.notes {
            let _ = writeln!(text, "note        {note}");
        }
        text
    }
}

/// The JSON form of [`StatusReport`] (`--json`).
pub fn status_json(report: &StatusReport) -> serde_json::Value {
    json!(report)
}
