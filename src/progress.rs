//! Progress of the long loops inside a stage — GA generations, calibration iterations — for
//! whoever listens. The library draws nothing: the binary installs one listener per process
//! ([`set_listener`]; `poecal run` on a terminal turns it into its progress bar's message,
//! and installs none under `-q` or when stderr is not a terminal). Reporting never changes
//! what is computed.

use std::sync::OnceLock;

/// `(what, done, total)`, e.g. `("generation", 120, 200)`.
pub type Listener = fn(&'static str, u64, u64);

static LISTENER: OnceLock<Listener> = OnceLock::new();

/// Installs the listener (once; later calls are ignored).
pub fn set_listener(f: Listener) {
    let _ = LISTENER.set(f);
}

/// Reports `done` of `total` steps of `what` to the listener, if any.
#[inline]
pub fn report(what: &'static str, done: u64, total: u64) {
    if let Some(f) = LISTENER.get() {
        f(what, done, total);
    }
}
