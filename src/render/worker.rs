//! A long-lived renderer worker process: started once (imports and kernel compilation paid
//! once), then given one JSON job per line on stdin and answering one JSON line per job.

use std::io::{BufRead, BufReader, Write};
use std::process::{Child, ChildStdin, Command, Stdio};
use std::sync::mpsc::{self, Receiver, RecvTimeoutError};
use std::time::Duration;

use anyhow::{anyhow, bail, Context, Result};
use serde_json::Value;

/// A running worker.
pub struct Worker {
    child: Child,
    stdin: ChildStdin,
    replies: Receiver<String>,
    /// The worker's start-up message (`{"ready": true, …}`).
    pub hello: Value,
    what: String,
}

impl Worker {
    /// Starts `command` and waits up to `startup` for its `{"ready": true}` line.
    pub fn start(mut command: Command, what: &str, startup: Duration) -> Result<Worker> {
        let mut child = command
            .stdin(Stdio::piped())
            .stdout(Stdio::piped())
            .stderr(Stdio::inherit())
            .spawn()
            .with_context(|| format!("cannot start the {what} worker ({:?})", command.get_program()))?;
        let stdin = child.stdin.take().expect("piped");
        let stdout = child.stdout.take().expect("piped");
        let (sender, replies) = mpsc::channel();
        std::thread::spawn(move || {
            for line in BufReader::new(stdout).lines() {
                let Ok(line) = line else { break };
                if sender.send(line).is_err() {
                    break;
                }
            }
        });
        let mut worker = Worker { child, stdin, replies, hello: Value::Null, what: what.to_string() };
        let hello = worker.receive(startup).context("the worker did not start")?;
        if hello.get("ready") != Some(&Value::Bool(true)) {
            bail!("the {what} worker said {hello} instead of being ready");
        }
        worker.hello = hello;
        Ok(worker)
    }

    /// Sends one job and waits up to `timeout` for its reply. A worker that dies or times out
    /// is unusable afterwards (the caller starts a new one).
    pub fn request(&mut self, job: &Value, timeout: Duration) -> Result<Value> {
        let line = serde_json::to_string(job)?;
        if let Err(error) = writeln!(self.stdin, "{line}").and_then(|_| self.stdin.flush()) {
            let note = self.exit_note();
            return Err(anyhow!("the {} worker is gone ({error}){note}", self.what));
        }
        let reply = self.receive(timeout)?;
        if reply.get("ok") != Some(&Value::Bool(true)) {
            let error = reply.get("error").and_then(Value::as_str).unwrap_or("no reason given");
            bail!("the {} worker failed: {error}", self.what);
        }
        Ok(reply)
    }

    fn receive(&mut self, timeout: Duration) -> Result<Value> {
        match self.replies.recv_timeout(timeout) {
            Ok(line) => serde_json::from_str(&line)
                .with_context(|| format!("the {} worker sent something that is not JSON: {line:?}", self.what)),
            Err(RecvTimeoutError::Timeout) => {
                let _ = self.child.kill();
                bail!("the {} worker did not answer within {:.0} s and was stopped", self.what, timeout.as_secs_f64())
            }
            Err(RecvTimeoutError::Disconnected) => {
                let note = self.exit_note();
                bail!("the {} worker exited{note}", self.what)
            }
        }
    }

    fn exit_note(&mut self) -> String {
        // Stdout closed or stdin broken: the process is ending; make sure, then report how.
        let _ = self.child.kill();
        match self.child.wait() {
            Ok(status) => format!(" ({status}; its messages are above)"),
            Err(_) => String::new(),
        }
    }
}

impl Drop for Worker {
    fn drop(&mut self) {
        let _ = self.child.kill();
        let _ = self.child.wait();
    }
}
