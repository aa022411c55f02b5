//! A long-lived renderer worker process: started once (imports and kernel compilation paid
//! once), then given one JSON job per line on stdin and answering one JSON line per job.
//!
//! Replies come on the worker's stdout, which the worker keeps for them alone; everything the
//! renderer prints (its native code's too) comes on its stderr. Those messages are echoed to
//! quintet's stderr as they arrive, each with the label of the job in flight (a sample id and
//! frame), and returned with the job's reply, so that a warning is never lost and never
//! breaks the protocol. The worker closes each job's messages with a marker line
//! (`python/quintet_worker/job_loop.py`).

use std::io::{BufRead, BufReader, Read, Write};
use std::process::{Child, ChildStdin, Command, Stdio};
use std::sync::mpsc::{self, Receiver, RecvTimeoutError};
use std::sync::{Arc, Mutex};
use std::time::Duration;

use anyhow::{anyhow, bail, Context, Result};
use serde_json::Value;

/// Marks the worker's line that closes a job's messages, followed by the job's number (after
/// whatever the renderer left unfinished on its last line, and its colour codes).
const JOB_END: &str = "\u{1e}quintet-job-end ";

/// How long to wait, once a reply is in, for the rest of its job's messages (they are written
/// before the reply, so this is a bound that is never reached while the worker is alive).
const MESSAGES_GRACE: Duration = Duration::from_secs(10);

/// The most messages kept per job; a renderer that prints more has the rest counted.
const MESSAGES_PER_JOB: usize = 200;

/// A line the worker wrote on its stderr.
enum Message {
    Text(String),
    JobEnd(u64),
}

/// A reply and the renderer's messages while it worked on the job.
pub struct Reply {
    pub body: Value,
    pub messages: Vec<String>,
}

/// A running worker.
pub struct Worker {
    child: Child,
    stdin: ChildStdin,
    replies: Receiver<String>,
    messages: Receiver<Message>,
    /// What the messages of the job in flight are labelled with on quintet's stderr.
    label: Arc<Mutex<String>>,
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
            .stderr(Stdio::piped())
            .spawn()
            .with_context(|| format!("cannot start the {what} worker ({:?})", command.get_program()))?;
        let stdin = child.stdin.take().expect("piped");
        let replies = read_lines(child.stdout.take().expect("piped"), Some);
        let label = Arc::new(Mutex::new("start-up".to_string()));
        let messages = {
            let (label, what) = (label.clone(), what.to_string());
            read_lines(child.stderr.take().expect("piped"), move |line: String| {
                let line = without_time_stamp(&without_terminal_colours(&line)).to_string();
                if let Some((_, number)) = line.split_once(JOB_END) {
                    return number.trim().parse().ok().map(Message::JobEnd);
                }
                if line.trim().is_empty() {
                    return None;
                }
                eprintln!("quintet: {}: {what}: {line}", label.lock().expect("label lock"));
                Some(Message::Text(line))
            })
        };
        let mut worker = Worker { child, stdin, replies, messages, label, hello: Value::Null, what: what.to_string() };
        let hello = worker.receive(startup).context("the worker did not start")?;
        if hello.get("ready") != Some(&Value::Bool(true)) {
            bail!("the {what} worker said {hello} instead of being ready");
        }
        worker.messages_until(0);
        worker.hello = hello;
        Ok(worker)
    }

    /// Sends one job (its number under `"job"`) and waits up to `timeout` for its reply; the
    /// renderer's messages meanwhile are echoed with `label`. A worker that dies or times out
    /// is unusable afterwards (the caller starts a new one).
    pub fn request(&mut self, job: &Value, timeout: Duration, label: &str) -> Result<Reply> {
        *self.label.lock().expect("label lock") = label.to_string();
        let line = serde_json::to_string(job)?;
        if let Err(error) = writeln!(self.stdin, "{line}").and_then(|_| self.stdin.flush()) {
            let note = self.exit_note();
            return Err(anyhow!("the {} worker is gone ({error}){note}", self.what));
        }
        let body = self.receive(timeout)?;
        let messages = self.messages_until(job["job"].as_u64().unwrap_or(0));
        if body.get("ok") != Some(&Value::Bool(true)) {
            let error = body.get("error").and_then(Value::as_str).unwrap_or("no reason given");
            bail!("the {} worker failed: {error}", self.what);
        }
        Ok(Reply { body, messages })
    }

    /// The messages up to the marker that closes job `number`.
    fn messages_until(&mut self, number: u64) -> Vec<String> {
        let mut kept = Vec::new();
        let mut dropped = 0usize;
        while let Ok(message) = self.messages.recv_timeout(MESSAGES_GRACE) {
            match message {
                Message::JobEnd(end) if end == number => break,
                Message::JobEnd(_) => {}
                Message::Text(text) if kept.len() < MESSAGES_PER_JOB => kept.push(text),
                Message::Text(_) => dropped += 1,
            }
        }
        if dropped > 0 {
            kept.push(format!("({dropped} more lines)"));
        }
        kept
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
        let Ok(status) = self.child.wait() else { return String::new() };
        let last: Vec<String> = std::iter::from_fn(|| self.messages.recv_timeout(Duration::from_secs(1)).ok())
            .filter_map(|m| match m {
                Message::Text(text) => Some(text),
                Message::JobEnd(_) => None,
            })
            .collect();
        match last.len() {
            0 => format!(" ({status})"),
            n => format!(" ({status}); its last messages:\n{}", last[n.saturating_sub(20)..].join("\n")),
        }
    }
}

/// `line` without the escape sequences that colour a terminal's text (Mitsuba colours its
/// warnings even into a pipe): `ESC [ … final byte`.
fn without_terminal_colours(line: &str) -> String {
    let mut plain = String::with_capacity(line.len());
    let mut chars = line.chars();
    while let Some(c) = chars.next() {
        if c == '\u{1b}' {
            if chars.next() == Some('[') {
                chars.by_ref().find(|c| ('@'..='~').contains(c));
            }
        } else {
            plain.push(c);
        }
    }
    plain
}

/// `line` without Mitsuba's leading `YYYY-MM-DD HH:MM:SS `, so that a sample's messages are the
/// same whenever it is made (a sample is a pure function of its inputs).
fn without_time_stamp(line: &str) -> &str {
    let stamp = line.as_bytes().get(..20).filter(|s| {
        s.iter().enumerate().all(|(i, &c)| match i {
            4 | 7 => c == b'-',
            10 | 19 => c == b' ',
            13 | 16 => c == b':',
            _ => c.is_ascii_digit(),
        })
    });
    match stamp {
        Some(_) => &line[20..],
        None => line,
    }
}

/// Reads `stream` line by line on a thread of its own, sending what `keep` makes of each line.
fn read_lines<T: Send + 'static>(
    stream: impl Read + Send + 'static,
    keep: impl Fn(String) -> Option<T> + Send + 'static,
) -> Receiver<T> {
    let (sender, receiver) = mpsc::channel();
    std::thread::spawn(move || {
        // Bytes, not `lines()`: a renderer's message that is not UTF-8 must not stop the reading
        // (a pipe nobody reads fills up and stalls the worker).
        let mut reader = BufReader::new(stream);
        let mut line = Vec::new();
        while reader.read_until(b'\n', &mut line).is_ok_and(|n| n > 0) {
            let text = String::from_utf8_lossy(&line).trim_end_matches(['\n', '\r']).to_string();
            line.clear();
            if let Some(item) = keep(text) {
                if sender.send(item).is_err() {
                    break;
                }
            }
        }
    });
    receiver
}

impl Drop for Worker {
    fn drop(&mut self) {
        let _ = self.child.kill();
        let _ = self.child.wait();
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn terminal_colours_are_removed() {
        let line = "\u{1b}[0m\u{1b}[31m2026-12-23 WARN  [Mesh] computed vertex normals\u{1b}[0m";
        assert_eq!(without_terminal_colours(line), "2026-12-23 WARN  [Mesh] computed vertex normals");
        assert_eq!(without_terminal_colours("plain"), "plain");
        assert_eq!(without_terminal_colours("cut \u{1b}[3"), "cut ");
    }

    #[test]
    fn time_stamps_are_removed() {
        assert_eq!(without_time_stamp("2026-12-23 20:42:35 WARN  [Mesh] x"), "WARN  [Mesh] x");
        assert_eq!(without_time_stamp("2026-12-23 20:42"), "2026-12-23 20:42");
        assert_eq!(without_time_stamp("WARN 2026-12-23 20:42:35 x"), "WARN 2026-12-23 20:42:35 x");
    }
}
