//! A shard's status file, `shards/<I>-of-<N>.json`: what one `generate --shard I/N` run
//! records about itself (host, pid, Slurm job, start and end, how it ended) as it goes. It is
//! informational — the samples and rejection records decide completeness — and is read back
//! by `quintet cluster` (slurm status, progress) to tell a running shard from a dead one.

use std::path::{Path, PathBuf};
use std::sync::{Arc, Mutex};

use anyhow::Result;
use serde::{Deserialize, Serialize};

use crate::package;

/// `shards/` under the output folder.
pub fn shards_dir(out: &Path) -> PathBuf {
    out.join("shards")
}

/// `shards/<I>-of-<N>.json`: the state of one `generate --shard I/N` run.
pub fn shard_status_file(out: &Path, (index, count): (u32, u32)) -> PathBuf {
    shards_dir(out).join(format!("{index}-of-{count}.json"))
}

/// What `generate` records about its shard: when and where it ran, and how it ended. It is
/// informational (the samples and rejection records decide completeness) and not part of the
/// data contract.
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize)]
pub struct ShardStatus {
    pub shard: u32,
    pub count: u32,
    /// `running`, `complete`, `failed` (with `error`) or `terminated` (SIGTERM: scancel, a
    /// time limit, preemption). A run killed outright (SIGKILL, node failure) stays `running`.
    pub state: String,
    pub host: String,
    pub pid: u32,
    /// `<array job>_<task>` (or the job id) when run by Slurm.
    pub slurm_job: Option<String>,
    /// Unix seconds.
    pub started: u64,
    pub ended: Option<u64>,
    /// Variants in this shard, and how many of them were still to make when it started.
    pub planned: u64,
    pub todo_at_start: u64,
    pub error: Option<String>,
}

fn unix_now() -> u64 {
    std::time::SystemTime::now().duration_since(std::time::UNIX_EPOCH).map_or(0, |d| d.as_secs())
}

fn hostname() -> String {
    std::fs::read_to_string("/proc/sys/kernel/hostname")
        .map(|h| h.trim().to_string())
        .or_else(|_| std::env::var("HOSTNAME"))
        .unwrap_or_else(|_| "unknown".into())
}

/// Writes a shard's [`ShardStatus`] as `generate` goes; writing it never fails the run (a
/// warning is printed instead).
#[derive(Debug, Clone)]
pub struct ShardStatusWriter {
    path: PathBuf,
    record: Arc<Mutex<ShardStatus>>,
}

impl ShardStatusWriter {
    /// Records the shard as `running` on this host.
    pub fn start(out: &Path, shard: (u32, u32)) -> ShardStatusWriter {
        let slurm_job = match (std::env::var("SLURM_ARRAY_JOB_ID"), std::env::var("SLURM_ARRAY_TASK_ID")) {
            (Ok(job), Ok(task)) => Some(format!("{job}_{task}")),
            _ => std::env::var("SLURM_JOB_ID").ok(),
        };
        let record = ShardStatus {
            shard: shard.0,
            count: shard.1,
            state: "running".into(),
            host: hostname(),
            pid: std::process::id(),
            slurm_job,
            started: unix_now(),
            ended: None,
            planned: 0,
            todo_at_start: 0,
            error: None,
        };
        let writer = ShardStatusWriter { path: shard_status_file(out, shard), record: Arc::new(Mutex::new(record)) };
        writer.write();
        writer
    }

    fn update(&self, change: impl FnOnce(&mut ShardStatus)) {
        change(&mut self.record.lock().unwrap_or_else(|p| p.into_inner()));
        self.write();
    }

    fn write(&self) {
        let record = self.record.lock().unwrap_or_else(|p| p.into_inner()).clone();
        let written = serde_json::to_vec_pretty(&record)
            .map_err(anyhow::Error::from)
            .and_then(|bytes| package::write_atomic(&self.path, &bytes));
        if let Err(error) = written {
            eprintln!("warning: cannot write {}: {error:#}", self.path.display());
        }
    }

    /// The shard's size once planned.
    pub fn planned(&self, planned: u64, todo: u64) {
        self.update(|r| {
            r.planned = planned;
            r.todo_at_start = todo;
        });
    }

    /// `complete`, or `failed` with the error.
    pub fn finish<T>(&self, result: &Result<T>) {
        self.update(|r| {
            r.ended = Some(unix_now());
            match result {
                Ok(_) => r.state = "complete".into(),
                Err(error) => {
                    r.state = "failed".into();
                    r.error = Some(format!("{error:#}"));
                }
            }
        });
    }

    /// `terminated` by a signal.
    pub fn terminated(&self, why: &str) {
        self.update(|r| {
            r.ended = Some(unix_now());
            r.state = "terminated".into();
            r.error = Some(why.to_string());
        });
    }
}

/// Reads a shard's status file, if there is one.
pub fn read_shard_status(out: &Path, shard: (u32, u32)) -> Option<ShardStatus> {
    serde_json::from_slice(&std::fs::read(shard_status_file(out, shard)).ok()?).ok()
}
