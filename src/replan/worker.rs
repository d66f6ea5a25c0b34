//! The replan worker: one OS thread with a rayon pool of its own that runs
//! [`super::replan`] for the daemon, so a solve (milliseconds on the paper grid, seconds on
//! a million states) never runs on the control loop's threads. It keeps the last replan's
//! model, so that a new destination over the same wind reuses its moves
//! ([`super::replan_reusing`]): the same policy as a fresh plan, most of the build saved.
//!
//! The daemon hands a [`Job`] over with [`Worker::submit`] (never blocks: a job already in
//! hand is [`Busy`]) and either polls [`Worker::try_take`] or awaits [`Worker::finished`]
//! in its `select!` (cancel-safe); meanwhile it keeps flying the policy it has. Its pool has
//! [`Worker::spawn`]'s `threads` threads (the daemon uses [`DAEMON_THREADS`] = 1: on a
//! 2-core companion computer the other core stays the control loop's).

use super::{replan_reusing, ReplanError, ReplanRequest, Replanned};
use crate::mdp::Model;
use crate::mission::Mission;
use crate::policy::Policy;
use std::sync::Arc;

/// Solver threads of the daemon's replan worker.
pub const DAEMON_THREADS: usize = 1;

/// What to do with a new policy on the worker's thread before it is handed back (the
/// daemon writes it to disk there, so its control loop never waits on a disk): `Ok` with a
/// word for the log (e.g. the path written), `Err` with the reason.
pub type Persist = Box<dyn FnOnce(&Replanned) -> Result<String, String> + Send>;

/// The caller's judgement of a new plan on the worker's thread, before it is persisted
/// (the daemon's [`super::reach`]): `Err` refuses it (with the reason; nothing is
/// persisted), `Ok` carries warnings for the operator.
pub type Check = Box<dyn FnOnce(&Replanned) -> Result<Vec<String>, String> + Send>;

/// One replan to run: the plan flown now and what to change.
pub struct Job {
    /// The caller's tag for this job, handed back in [`Done::tag`].
    pub tag: u64,
    pub mission: Arc<Mission>,
    pub policy: Arc<Policy>,
    pub request: ReplanRequest,
    /// Run on a successful replan, on the worker's thread, first.
    pub check: Option<Check>,
    /// Run on a successful replan that passed its check, on the worker's thread.
    pub persist: Option<Persist>,
}

/// A finished job.
#[derive(Debug)]
pub struct Done {
    pub tag: u64,
    pub request: ReplanRequest,
    pub result: Result<Box<Replanned>, ReplanError>,
    /// What [`Job::persist`] said (`None` without one, or when the replan failed).
    pub persisted: Option<Result<String, String>>,
    /// The warnings of [`Job::check`] on a plan it passed.
    pub warnings: Vec<String>,
}

/// A job was refused: one is still in hand.
#[derive(Debug, Clone, Copy, PartialEq, Eq, thiserror::Error)]
#[error("a replan is already running")]
pub struct Busy;

/// The worker thread's handle. Dropping it lets the thread finish its job and exit.
pub struct Worker {
    jobs: Option<std::sync::mpsc::Sender<Job>>,
    done: tokio::sync::mpsc::UnboundedReceiver<Done>,
    busy: bool,
    thread: Option<std::thread::JoinHandle<()>>,
}

impl Worker {
    /// Start the thread and its pool of `threads` (at least 1) solver threads.
    pub fn spawn(threads: usize) -> std::io::Result<Worker> {
        let pool = rayon::ThreadPoolBuilder::new()
            .num_threads(threads.max(1))
            .thread_name(|i| format!("leeway-replan-{i}"))
            .build()
            .map_err(std::io::Error::other)?;
        let (jobs, rx) = std::sync::mpsc::channel::<Job>();
        let (tx, done) = tokio::sync::mpsc::unbounded_channel();
        let thread = std::thread::Builder::new()
            .name("leeway-replan".into())
            .spawn(move || {
                // The last replan's model: the next one where only the goal moves reuses
                // its moves ([`replan_reusing`]). Lost if a solve panics.
                let mut model: Option<Model> = None;
                while let Ok(job) = rx.recv() {
                    let run =
                        || replan_reusing(&job.mission, &job.policy, &job.request, &mut model);
                    let result = std::panic::catch_unwind(std::panic::AssertUnwindSafe(|| {
                        pool.install(run)
                    }))
                    .unwrap_or_else(|_| Err(ReplanError::Failed("the solver panicked".into())))
                    .map(Box::new);
                    let (result, warnings) = match (result, job.check) {
                        (Ok(r), Some(check)) => {
                            match std::panic::catch_unwind(std::panic::AssertUnwindSafe(|| {
                                check(&r)
                            })) {
                                Ok(Ok(w)) => (Ok(r), w),
                                Ok(Err(why)) => (Err(ReplanError::Judged(why)), vec![]),
                                Err(_) => (
                                    Err(ReplanError::Failed("the check panicked".into())),
                                    vec![],
                                ),
                            }
                        }
                        (r, _) => (r, vec![]),
                    };
                    let persisted = match (&result, job.persist) {
                        (Ok(r), Some(p)) => Some(
                            std::panic::catch_unwind(std::panic::AssertUnwindSafe(|| p(r)))
                                .unwrap_or_else(|_| Err("persisting panicked".into())),
                        ),
                        _ => None,
                    };
                    let d = Done {
                        tag: job.tag,
                        request: job.request,
                        result,
                        persisted,
                        warnings,
                    };
                    if tx.send(d).is_err() {
                        break;
                    }
                }
            })?;
        Ok(Worker {
            jobs: Some(jobs),
            done,
            busy: false,
            thread: Some(thread),
        })
    }

    /// Hand a job over; never blocks. While one is in hand the new one is dropped and
    /// [`Busy`] returned (the caller says so, or asks again later).
    pub fn submit(&mut self, job: Job) -> Result<(), Busy> {
        if self.busy {
            return Err(Busy);
        }
        let sent = self.jobs.as_ref().is_some_and(|j| j.send(job).is_ok());
        self.busy = sent;
        // A worker whose thread is gone answers nothing: say busy rather than hang.
        if sent {
            Ok(())
        } else {
            Err(Busy)
        }
    }

    /// Whether a job is in hand.
    pub fn busy(&self) -> bool {
        self.busy
    }

    /// The finished job, if there is one; never blocks.
    pub fn try_take(&mut self) -> Option<Done> {
        let d = self.done.try_recv().ok();
        if d.is_some() {
            self.busy = false;
        }
        d
    }

    /// Wait for the job in hand to finish (pending forever when there is none, so a
    /// `select!` branch on it is simply never taken). Cancel-safe.
    pub async fn finished(&mut self) -> Done {
        if !self.busy {
            return std::future::pending().await;
        }
        match self.done.recv().await {
            Some(d) => {
                self.busy = false;
                d
            }
            None => std::future::pending().await,
        }
    }
}

impl Drop for Worker {
    fn drop(&mut self) {
        // Closing the job channel ends the thread's loop after its current job; it is not
        // joined (a million-state solve may take seconds, and nobody waits for its answer).
        self.jobs = None;
        drop(self.thread.take());
    }
}
