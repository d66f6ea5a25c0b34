//! The worker processes of `leeway eval`: `leeway-sitl batch` children, each fed one job at a
//! time over its stdin and answering on its stdout ([`crate::eval::job`]). One thread per
//! child pulls jobs from a shared queue, so fast and slow flights balance by themselves.

use super::job::{Job, JobError, JobFailed, Reply};
use std::collections::VecDeque;
use std::io::{BufRead, BufReader, Write};
use std::path::{Path, PathBuf};
use std::process::{Child, ChildStdin, ChildStdout, Command, Stdio};
use std::sync::atomic::{AtomicBool, Ordering};
use std::sync::{mpsc, Arc, Mutex};

/// Why the workers could not be used.
#[derive(Debug, thiserror::Error)]
pub enum PoolError {
    #[error("cannot start the flight worker `{path} batch`: {source} (build it with `cargo build --release -p leeway-sitl`, or pass --sitl PATH)")]
    Spawn {
        path: PathBuf,
        source: std::io::Error,
    },
}

struct Proc {
    child: Child,
    stdin: ChildStdin,
    stdout: BufReader<ChildStdout>,
}

impl Proc {
    /// One job out, one reply back (with its line as the worker wrote it, empty when there
    /// was none), and whether the worker can take another. A worker that dies or answers
    /// garbage gives an error reply for the job (the evaluation stops on it).
    fn ask(&mut self, job: &Job) -> (Answer, bool) {
        let id = match job {
            Job::Fly(j) => j.id,
            Job::Sample(j) => j.id,
        };
        let fail = |message: String| Answer {
            reply: Reply::Error(JobFailed::new(Some(id), JobError::Other(message))),
            line: String::new(),
        };
        let line = match serde_json::to_string(job) {
            Ok(l) => l,
            Err(e) => return (fail(format!("cannot encode the job: {e}")), true),
        };
        if let Err(e) = writeln!(self.stdin, "{line}").and_then(|()| self.stdin.flush()) {
            return (
                fail(format!("the flight worker stopped reading: {e}")),
                false,
            );
        }
        let mut answer = String::new();
        match self.stdout.read_line(&mut answer) {
            Ok(0) => (
                fail("the flight worker exited without answering".into()),
                false,
            ),
            Ok(_) => match serde_json::from_str(&answer) {
                Ok(reply) => (
                    Answer {
                        reply,
                        line: answer.trim_end().to_string(),
                    },
                    true,
                ),
                Err(e) => (
                    fail(format!(
                        "the flight worker's reply is not a reply ({e}): {}",
                        answer.trim()
                    )),
                    false,
                ),
            },
            Err(e) => (fail(format!("cannot read the flight worker: {e}")), false),
        }
    }
}

impl Drop for Proc {
    fn drop(&mut self) {
        // Closing stdin ends a healthy worker; kill covers a stuck one.
        let _ = self.child.kill();
        let _ = self.child.wait();
    }
}

/// A worker's reply, and the line it came in: a shard keeps the line itself, so that a merge
/// reads the very numbers the one-machine run reads (the line parsed by the same parser, not
/// the parsed numbers written out again).
#[derive(Debug, Clone)]
pub struct Answer {
    pub reply: Reply,
    pub line: String,
}

/// A set of started workers.
pub struct Pool {
    procs: Vec<Proc>,
}

impl Pool {
    /// Start `n` (at least 1) `sitl batch` children in the current directory.
    pub fn start(sitl: &Path, n: usize) -> Result<Pool, PoolError> {
        let mut procs = Vec::new();
        for _ in 0..n.max(1) {
            let mut child = Command::new(sitl)
                .arg("batch")
                .stdin(Stdio::piped())
                .stdout(Stdio::piped())
                .stderr(Stdio::inherit())
                .spawn()
                .map_err(|source| PoolError::Spawn {
                    path: sitl.to_path_buf(),
                    source,
                })?;
            let (Some(stdin), Some(stdout)) = (child.stdin.take(), child.stdout.take()) else {
                let _ = child.kill();
                return Err(PoolError::Spawn {
                    path: sitl.to_path_buf(),
                    source: std::io::Error::other("no pipes to the child"),
                });
            };
            procs.push(Proc {
                child,
                stdin,
                stdout: BufReader::new(stdout),
            });
        }
        Ok(Pool { procs })
    }

    pub fn len(&self) -> usize {
        self.procs.len()
    }

    pub fn is_empty(&self) -> bool {
        self.procs.is_empty()
    }

    /// Run `jobs` on the workers; `on_reply` sees each reply as it arrives (in completion
    /// order) and returns `false` to stop handing out further jobs (the replies of jobs
    /// already running still arrive). Returns every answer received.
    pub fn run(&mut self, jobs: Vec<Job>, mut on_reply: impl FnMut(&Reply) -> bool) -> Vec<Answer> {
        let queue = Arc::new(Mutex::new(VecDeque::from(jobs)));
        let stop = Arc::new(AtomicBool::new(false));
        let (tx, rx) = mpsc::channel::<Answer>();
        let mut out = Vec::new();
        std::thread::scope(|scope| {
            for p in self.procs.iter_mut() {
                let (queue, stop, tx) = (queue.clone(), stop.clone(), tx.clone());
                scope.spawn(move || loop {
                    if stop.load(Ordering::Relaxed) {
                        break;
                    }
                    let next = queue.lock().map(|mut q| q.pop_front()).unwrap_or(None);
                    let Some(job) = next else { break };
                    let (reply, alive) = p.ask(&job);
                    if tx.send(reply).is_err() || !alive {
                        break;
                    }
                });
            }
            drop(tx);
            for reply in rx {
                if !on_reply(&reply.reply) {
                    stop.store(true, Ordering::Relaxed);
                }
                out.push(reply);
            }
        });
        out
    }
}
