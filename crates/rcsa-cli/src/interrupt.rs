//! Ctrl-C and SIGTERM. While a run writes its results (temporary files open), a signal asks the
//! sweep to stop at its next pose, so that every temporary file is removed on the way out and
//! the program ends with exit code 130 and a message; at any other time, when nothing is half
//! written, or at a second signal, it ends at once with 130.

use std::sync::atomic::{AtomicU8, Ordering};

const IDLE: u8 = 0;
const WRITING: u8 = 1;
const STOPPING: u8 = 2;

static STATE: AtomicU8 = AtomicU8::new(IDLE);

/// The exit code of a run ended by a signal (128 + SIGINT, as shells report it).
pub const EXIT_CODE: u8 = 130;

/// Installs the handler (once, at start). A failure to install leaves the default behaviour.
pub fn install() {
    let _ = ctrlc::set_handler(|| {
        if STATE
            .compare_exchange(WRITING, STOPPING, Ordering::SeqCst, Ordering::SeqCst)
            .is_err()
        {
            eprintln!("interrupted");
            std::process::exit(i32::from(EXIT_CODE));
        }
        eprintln!(
            "interrupted: stopping at the next pose and removing the temporary files (press again to stop at once)"
        );
    });
}

/// Marks the span in which a signal must not end the program at once: until the guard drops.
pub fn writing() -> Writing {
    STATE.store(WRITING, Ordering::SeqCst);
    Writing
}

/// Whether a signal asked to stop.
pub fn requested() -> bool {
    STATE.load(Ordering::SeqCst) == STOPPING
}

/// See [`writing`].
pub struct Writing;

impl Drop for Writing {
    fn drop(&mut self) {
        let _ = STATE.compare_exchange(WRITING, IDLE, Ordering::SeqCst, Ordering::SeqCst);
    }
}

/// The error a run returns when a signal stopped it.
#[derive(Debug)]
pub struct Interrupted {
    /// Poses done when it stopped.
    pub done: usize,
    /// Poses of the sweep.
    pub total: usize,
}

impl std::fmt::Display for Interrupted {
    fn fmt(&self, f: &mut std::fmt::Formatter<'_>) -> std::fmt::Result {
        write!(
            f,
            "interrupted after {} of {} poses; no result file was written (temporary files removed)",
            self.done, self.total
        )
    }
}

impl std::error::Error for Interrupted {}
