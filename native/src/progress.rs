//! Progress and cancel of a render: counters shared between the render's workers and
//! whoever watches it, and the watcher's side, which polls the fraction done while the
//! render runs on a thread of its own.

use std::sync::atomic::{AtomicBool, AtomicUsize, Ordering};
use std::sync::mpsc;
use std::time::{Duration, Instant};

/// Shared between the render and whoever watches it.
#[derive(Default)]
pub struct Progress {
    pub tiles_done: AtomicUsize,
    pub tiles_total: AtomicUsize,
    /// A render of several passes (`sampling`): the passes finished, and how many there are
    /// (0 for one pass).
    pub passes_done: AtomicUsize,
    pub passes_total: AtomicUsize,
    pub cancel: AtomicBool,
}

impl Progress {
    pub fn fraction(&self) -> f64 {
        let total = self.tiles_total.load(Ordering::Relaxed);
        let pass = if total == 0 {
            0.0
        } else {
            self.tiles_done.load(Ordering::Relaxed) as f64 / total as f64
        };
        let passes = self.passes_total.load(Ordering::Relaxed).max(1);
        (self.passes_done.load(Ordering::Relaxed) as f64 + pass.min(1.0)) / passes as f64
    }

    pub fn cancelled(&self) -> bool {
        self.cancel.load(Ordering::Relaxed)
    }
}

/// How often a watcher is offered the fraction done.
const PROGRESS_INTERVAL: Duration = Duration::from_millis(50);

/// Runs `render` on a thread of its own while this thread offers `report` the fraction
/// done, every `PROGRESS_INTERVAL` at most; `report` returning false cancels the render
/// through `progress`. Once cancelled, the watcher has had its say: no more calls.
/// Returns what `render` returned, or the payload of its panic.
pub fn watch<T: Send>(
    progress: &Progress,
    render: impl FnOnce() -> T + Send,
    mut report: impl FnMut(f64) -> bool,
) -> std::thread::Result<T> {
    std::thread::scope(|scope| {
        let (tx, rx) = mpsc::channel();
        let worker = scope.spawn(move || {
            let out = render();
            let _ = tx.send(());
            out
        });
        let mut last_report = Instant::now();
        loop {
            match rx.recv_timeout(PROGRESS_INTERVAL) {
                Ok(()) | Err(mpsc::RecvTimeoutError::Disconnected) => break,
                Err(mpsc::RecvTimeoutError::Timeout) => {}
            }
            if last_report.elapsed() >= PROGRESS_INTERVAL && !progress.cancelled() {
                last_report = Instant::now();
                if !report(progress.fraction()) {
                    progress.cancel.store(true, Ordering::Relaxed);
                }
            }
        }
        worker.join()
    })
}
