//! Interrupting a study without losing it. While a study runs, the first SIGINT (Ctrl-C) or
//! SIGTERM only raises a flag: the solves under way finish, every chunk already finished is in
//! the records file, and the run ends with how to resume, exit status 128 + the signal (130,
//! 143). A second signal, or one that arrives while no study runs, takes the default action
//! (the process ends at once, as any Unix tool does).

use std::sync::atomic::{AtomicBool, AtomicI32, Ordering};

/// Set by the first signal while armed; studies poll it between solves.
static STOP: AtomicBool = AtomicBool::new(false);
/// The signal that set [`STOP`].
static SIGNAL: AtomicI32 = AtomicI32::new(0);
/// Whether a study is running (the first signal is caught only then).
static ARMED: AtomicBool = AtomicBool::new(false);

/// Catches SIGINT and SIGTERM while alive; dropped, they take their default action again.
pub struct Watch(());

/// Starts catching SIGINT and SIGTERM (the handlers are installed once per process).
pub fn watch() -> Watch {
    install();
    STOP.store(false, Ordering::SeqCst);
    SIGNAL.store(0, Ordering::SeqCst);
    ARMED.store(true, Ordering::SeqCst);
    Watch(())
}

impl Watch {
    /// The flag a study polls between solves.
    pub fn flag(&self) -> &'static AtomicBool {
        &STOP
    }
}

impl Drop for Watch {
    fn drop(&mut self) {
        ARMED.store(false, Ordering::SeqCst);
    }
}

/// The signal that interrupted a study, if one did.
pub fn signalled() -> Option<i32> {
    STOP.load(Ordering::SeqCst)
        .then(|| SIGNAL.load(Ordering::SeqCst))
}

/// The signal's name as a shell prints it.
pub fn name(signal: i32) -> &'static str {
    match signal {
        2 => "SIGINT",
        15 => "SIGTERM",
        _ => "a signal",
    }
}

#[cfg(unix)]
fn install() {
    static ONCE: std::sync::Once = std::sync::Once::new();
    ONCE.call_once(|| {
        for sig in [signal_hook::consts::SIGINT, signal_hook::consts::SIGTERM] {
            // SAFETY: the action only reads and writes atomics and calls
            // `emulate_default_handler`, which the crate documents as async-signal-safe.
            let installed = unsafe {
                signal_hook::low_level::register(sig, move || {
                    if !ARMED.load(Ordering::SeqCst) || STOP.load(Ordering::SeqCst) {
                        let _ = signal_hook::low_level::emulate_default_handler(sig);
                        signal_hook::low_level::exit(128 + sig);
                    }
                    SIGNAL.store(sig, Ordering::SeqCst);
                    STOP.store(true, Ordering::SeqCst);
                })
            };
            // Without the handler a signal keeps its default action: the run is not caught,
            // which is what happens everywhere else.
            let _ = installed;
        }
    });
}

#[cfg(not(unix))]
fn install() {}
