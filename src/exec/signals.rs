//! The signals that stop a sweep in order: SIGINT (Ctrl-C), SIGTERM (what
//! `kill`, `timeout` and a batch system's preemption or time limit send) and
//! SIGUSR1 (a batch system's "checkpoint and stop" warning, Slurm's
//! `--signal=USR1@120`). The first one sets the sweep's cancel flag: each
//! run stops at its next cancel check (an iteration boundary, or between
//! two codes' forward solves), keeps its last checkpoint and is marked
//! `interrupted`; finished runs stay. A second one ends the process at
//! once (its running rows become `interrupted` at the next `run`). The exit
//! code is 128 + the signal's number: 130, 143, 138.

use nix::sys::signal::{self, SaFlags, SigAction, SigHandler, SigSet, Signal};
use std::sync::atomic::{AtomicBool, AtomicI32, Ordering};
use std::sync::Arc;
use std::time::Duration;

/// The first stop signal received (0: none).
static RECEIVED: AtomicI32 = AtomicI32::new(0);

/// The signals that stop a sweep in order.
pub const STOP_SIGNALS: [Signal; 3] = [Signal::SIGINT, Signal::SIGTERM, Signal::SIGUSR1];

extern "C" fn on_signal(sig: nix::libc::c_int) {
    if RECEIVED
        .compare_exchange(0, sig, Ordering::SeqCst, Ordering::SeqCst)
        .is_err()
    {
        // A second signal: stop now. Only async-signal-safe calls here.
        let msg = b"\nsecond stop signal: stopping now (running runs will be rerun next time)\n";
        // SAFETY: write(2) and _exit(2) are async-signal-safe; the buffer is static.
        unsafe {
            nix::libc::write(2, msg.as_ptr().cast(), msg.len());
            nix::libc::_exit(128 + sig);
        }
    }
}

/// Installs the handler for [`STOP_SIGNALS`] and a watcher thread that sets
/// `cancel` (and says so on stderr) when the first one arrives.
pub fn install(cancel: Arc<AtomicBool>) -> Result<(), nix::Error> {
    let action = SigAction::new(
        SigHandler::Handler(on_signal),
        SaFlags::SA_RESTART,
        SigSet::empty(),
    );
    for s in STOP_SIGNALS {
        // SAFETY: the handler only touches an atomic and async-signal-safe calls.
        unsafe { signal::sigaction(s, &action)? };
    }
    std::thread::Builder::new()
        .name("stop-signals".into())
        .spawn(move || loop {
            if let Some(s) = received() {
                cancel.store(true, Ordering::SeqCst);
                eprintln!(
                    "\n{}: finishing or checkpointing the current iterations, keeping finished runs, then exiting {} (send it again to stop at once)",
                    s.as_str(),
                    exit_code(s)
                );
                return;
            }
            std::thread::sleep(Duration::from_millis(25));
        })
        .map_err(|_| nix::Error::EAGAIN)?;
    Ok(())
}

/// The first stop signal received since [`install`], if any.
pub fn received() -> Option<Signal> {
    match RECEIVED.load(Ordering::SeqCst) {
        0 => None,
        n => Signal::try_from(n).ok(),
    }
}

/// The exit code of a sweep stopped by `s`, as shells report it: 128 + its number.
pub fn exit_code(s: Signal) -> i32 {
    128 + s as i32
}

/// The exit code of a stopped sweep: that of the signal received, or
/// SIGINT's (130) when the runs were interrupted otherwise.
pub fn stop_exit_code() -> i32 {
    exit_code(received().unwrap_or(Signal::SIGINT))
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn exit_codes_are_the_shells() {
        assert_eq!(exit_code(Signal::SIGINT), 130);
        assert_eq!(exit_code(Signal::SIGTERM), 143);
        assert_eq!(exit_code(Signal::SIGUSR1), 138);
    }
}
