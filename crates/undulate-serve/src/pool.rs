//! The bounded pool that solves run on, and cancellation.
//!
//! Solves are CPU work: each runs on tokio's blocking threads ([`tokio::task::spawn_blocking`])
//! behind a semaphore with one permit per worker, so at most `workers` run at once however many
//! requests arrive; beyond `max_queued` waiting requests the server answers 503 at once instead
//! of queueing without bound.
//!
//! Every job has a cancel flag. It is raised when a newer request of the same page arrives (the
//! page's `session`: the pool keeps the newest ticket of each, and a new one cancels the older),
//! and when the request's handler is dropped, which is what hyper does when the client
//! disconnects. A cancelled job that is still waiting never starts; one that runs stops at its
//! next stage (the stages check [`Ticket::check`]) and its permit goes to the next job.

use crate::error::ApiError;
use std::collections::HashMap;
use std::sync::atomic::{AtomicBool, AtomicUsize, Ordering};
use std::sync::{Arc, Mutex};
use tokio::sync::Semaphore;

/// One job's cancel flag, and its place among its page's requests.
#[derive(Debug, Clone)]
pub struct Ticket {
    cancel: Arc<AtomicBool>,
    session: Option<(String, u64)>,
}

impl Ticket {
    /// A ticket of no page (never superseded; still cancelled by a disconnect).
    pub fn standalone() -> Ticket {
        Ticket {
            cancel: Arc::new(AtomicBool::new(false)),
            session: None,
        }
    }

    /// Whether the job should stop.
    pub fn cancelled(&self) -> bool {
        self.cancel.load(Ordering::Relaxed)
    }

    /// Raises the cancel flag.
    pub fn cancel(&self) {
        self.cancel.store(true, Ordering::Relaxed);
    }

    /// The flag itself (for the sweep runner's `Options::cancel`).
    pub fn flag(&self) -> Arc<AtomicBool> {
        self.cancel.clone()
    }

    /// `Err(409 cancelled)` once the flag is up: call between the stages of a job.
    pub fn check(&self) -> Result<(), ApiError> {
        if self.cancelled() {
            Err(ApiError::cancelled())
        } else {
            Ok(())
        }
    }

    /// A guard that cancels the job when dropped (hold it in the handler: a client that
    /// disconnects drops the handler, and the job stops).
    pub fn cancel_on_drop(&self) -> CancelOnDrop {
        CancelOnDrop(self.cancel.clone())
    }
}

/// Raises a cancel flag when dropped.
pub struct CancelOnDrop(Arc<AtomicBool>);

impl Drop for CancelOnDrop {
    fn drop(&mut self) {
        self.0.store(true, Ordering::Relaxed);
    }
}

/// The pool and the newest ticket of each page.
pub struct Pool {
    permits: Arc<Semaphore>,
    workers: usize,
    waiting: AtomicUsize,
    max_queued: usize,
    sessions: Mutex<HashMap<String, (u64, Arc<AtomicBool>)>>,
    generation: AtomicUsize,
    /// Jobs that ran to the end (a result or an error of their own), since start.
    pub finished: Arc<AtomicUsize>,
    /// Jobs stopped by their cancel flag (superseded or disconnected), since start: counted
    /// where the job stops, so also when nobody awaits it any more.
    pub cancelled: Arc<AtomicUsize>,
}

impl Pool {
    /// `workers` jobs at once, `max_queued` more waiting.
    pub fn new(workers: usize, max_queued: usize) -> Pool {
        Pool {
            permits: Arc::new(Semaphore::new(workers.max(1))),
            workers: workers.max(1),
            waiting: AtomicUsize::new(0),
            max_queued,
            sessions: Mutex::new(HashMap::new()),
            generation: AtomicUsize::new(0),
            finished: Arc::new(AtomicUsize::new(0)),
            cancelled: Arc::new(AtomicUsize::new(0)),
        }
    }

    /// Jobs that may run at once.
    pub fn workers(&self) -> usize {
        self.workers
    }

    /// A ticket for a new request of `session` (a page's id): the page's older request, if one
    /// is still waiting or running, is cancelled.
    pub fn ticket(&self, session: Option<&str>) -> Ticket {
        let Some(s) = session.filter(|s| !s.is_empty()) else {
            return Ticket::standalone();
        };
        let generation = self.generation.fetch_add(1, Ordering::Relaxed) as u64;
        let flag = Arc::new(AtomicBool::new(false));
        let mut map = self.sessions.lock().unwrap_or_else(|p| p.into_inner());
        if let Some((_, old)) = map.insert(s.to_string(), (generation, flag.clone())) {
            old.store(true, Ordering::Relaxed);
        }
        Ticket {
            cancel: flag,
            session: Some((s.to_string(), generation)),
        }
    }

    /// Forgets the page's entry if `ticket` is still its newest (so the map holds only pages
    /// with a request in flight).
    pub fn release(&self, ticket: &Ticket) {
        if let Some((s, generation)) = &ticket.session {
            let mut map = self.sessions.lock().unwrap_or_else(|p| p.into_inner());
            if map.get(s).is_some_and(|(g, _)| g == generation) {
                map.remove(s);
            }
        }
    }

    /// Pages with a request in flight.
    pub fn sessions_in_flight(&self) -> usize {
        self.sessions.lock().map_or(0, |m| m.len())
    }

    /// Runs `job` on the pool once a worker is free, unless cancelled first. The job gets the
    /// ticket to check between its stages.
    pub async fn run<T: Send + 'static>(
        &self,
        ticket: &Ticket,
        job: impl FnOnce(&Ticket) -> Result<T, ApiError> + Send + 'static,
    ) -> Result<T, ApiError> {
        struct Release<'a>(&'a Pool, &'a Ticket);
        impl Drop for Release<'_> {
            fn drop(&mut self) {
                self.0.release(self.1);
            }
        }
        // Released however the future ends, dropped by a disconnect included.
        let _release = Release(self, ticket);
        self.run_inner(ticket, job).await
    }

    async fn run_inner<T: Send + 'static>(
        &self,
        ticket: &Ticket,
        job: impl FnOnce(&Ticket) -> Result<T, ApiError> + Send + 'static,
    ) -> Result<T, ApiError> {
        let early = |r: Result<(), ApiError>| {
            if r.is_err() {
                self.cancelled.fetch_add(1, Ordering::Relaxed);
            }
            r
        };
        early(ticket.check())?;
        // Counted while waiting, however the wait ends (a dropped request included).
        struct Waiting<'a>(&'a AtomicUsize);
        impl Drop for Waiting<'_> {
            fn drop(&mut self) {
                self.0.fetch_sub(1, Ordering::SeqCst);
            }
        }
        let waiting = Waiting(&self.waiting);
        if self.waiting.fetch_add(1, Ordering::SeqCst) >= self.max_queued {
            return Err(ApiError::busy(self.max_queued));
        }
        let permit = self.permits.clone().acquire_owned().await;
        drop(waiting);
        let permit = permit.map_err(|_| ApiError::internal("the pool is closed"))?;
        early(ticket.check())?;
        let t = ticket.clone();
        let (finished, cancelled) = (self.finished.clone(), self.cancelled.clone());
        let handle = tokio::task::spawn_blocking(move || {
            let _permit = permit;
            let r = t.check().and_then(|()| job(&t));
            match &r {
                Err(e) if e.is_cancelled() => cancelled.fetch_add(1, Ordering::Relaxed),
                _ => finished.fetch_add(1, Ordering::Relaxed),
            };
            r
        });
        match handle.await {
            Ok(r) => r,
            Err(e) => Err(ApiError::internal(&format!("a solve failed: {e}"))),
        }
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn a_newer_ticket_cancels_the_older_of_the_same_page_only() {
        let pool = Pool::new(1, 8);
        let a = pool.ticket(Some("page-1"));
        let other = pool.ticket(Some("page-2"));
        assert!(!a.cancelled());
        let b = pool.ticket(Some("page-1"));
        assert!(a.cancelled());
        assert!(!b.cancelled());
        assert!(!other.cancelled());
        assert!(!Ticket::standalone().cancelled());
    }

    #[test]
    fn released_pages_are_forgotten() {
        let pool = Pool::new(1, 8);
        let a = pool.ticket(Some("p"));
        assert_eq!(pool.sessions_in_flight(), 1);
        pool.release(&a);
        assert_eq!(pool.sessions_in_flight(), 0);
    }
}
