//! The DDS participant of the node and of replay: loopback only when the environment says so,
//! and its threads shielded from the signals the process handles.
//!
//! rustdds 0.15 ends its event-loop and discovery threads when their poll returns an error,
//! EINTR included. A signal with a handler (SIGINT, SIGTERM, SIGTSTP, SIGCONT: tokio's) is
//! delivered to any one thread that does not block it, and interrupts that thread's poll, so
//! the participant is built with those signals blocked: the threads it starts inherit the mask
//! and are never the one interrupted. A stop (SIGSTOP, a debugger, a suspend) still makes every
//! thread's poll return EINTR once the process continues, whatever the mask (Linux, signal(7));
//! the node stops then (`StopReason::Resumed`).

use rustdds::{DomainParticipant, DomainParticipantBuilder};

use crate::ros::args::{DiscoveryRange, RosEnv};

/// The error of a node or replay that was stopped and continued: `consequence` says what that
/// cost (e.g. "the replay stopped after 40 messages").
pub fn stopped_and_continued(consequence: &str) -> String {
    format!(
        "the process was stopped and continued (SIGSTOP, a debugger or a suspend, then \
         SIGCONT): the DDS library's event loop (rustdds 0.15) ends on the interrupted poll a \
         stop causes, so {consequence}. Start it again"
    )
}

/// The signals the node and replay handle, blocked in the DDS threads.
const HANDLED: [libc::c_int; 4] = [libc::SIGINT, libc::SIGTERM, libc::SIGTSTP, libc::SIGCONT];

/// A participant on `env`'s domain (loopback only for `DiscoveryRange::Localhost`), its
/// threads started with HANDLED blocked.
pub fn participant(env: &RosEnv) -> Result<DomainParticipant, String> {
    let mut builder = DomainParticipantBuilder::new(env.domain_id);
    if env.range == DiscoveryRange::Localhost {
        builder = builder.with_only_networks([std::net::IpAddr::from([127, 0, 0, 1])]);
    }
    with_handled_signals_blocked(|| builder.build()).map_err(|e| format!("{e:?}"))
}

/// Runs `f` with HANDLED blocked in this thread (so the threads `f` starts inherit the mask),
/// then restores this thread's mask.
pub fn with_handled_signals_blocked<T>(f: impl FnOnce() -> T) -> T {
    // SAFETY: sigset_t is plain data that sigemptyset initialises; pthread_sigmask changes only
    // this thread's mask, and the old mask is restored below.
    unsafe {
        let mut set: libc::sigset_t = std::mem::zeroed();
        libc::sigemptyset(&mut set);
        for s in HANDLED {
            libc::sigaddset(&mut set, s);
        }
        let mut old: libc::sigset_t = std::mem::zeroed();
        libc::pthread_sigmask(libc::SIG_BLOCK, &set, &mut old);
        let out = f();
        libc::pthread_sigmask(libc::SIG_SETMASK, &old, std::ptr::null_mut());
        out
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    /// The mask of the calling thread, as /proc reports it (SigBlk, a hex bit set).
    fn blocked_mask(task: &str) -> u64 {
        let status = std::fs::read_to_string(format!("/proc/self/task/{task}/status")).unwrap();
        let line = status.lines().find(|l| l.starts_with("SigBlk:")).unwrap();
        u64::from_str_radix(line["SigBlk:".len()..].trim(), 16).unwrap()
    }

    fn tid() -> String {
        // SAFETY: gettid has no arguments and touches no memory.
        (unsafe { libc::syscall(libc::SYS_gettid) }).to_string()
    }

    /// A thread started inside blocks every handled signal; the caller's mask is back after.
    #[test]
    fn threads_started_inside_block_the_handled_signals_and_the_caller_is_restored() {
        let before = blocked_mask(&tid());
        let inner = with_handled_signals_blocked(|| {
            std::thread::spawn(|| blocked_mask(&tid())).join().unwrap()
        });
        for s in HANDLED {
            assert_ne!(
                inner & (1 << (s - 1)),
                0,
                "signal {s} not blocked: {inner:x}"
            );
        }
        assert_eq!(blocked_mask(&tid()), before);
    }
}
