//! `--realtime`: real-time scheduling (SCHED_FIFO) and locked memory for the control loop.
//! The only unsafe code of the binary lives here.
#![allow(unsafe_code)]

use thiserror::Error;

/// The SCHED_FIFO priority requested (mid-range, below the kernel's own threads at 99).
pub const FIFO_PRIORITY: i32 = 80;

/// The system refused a real-time request.
#[derive(Debug, Error)]
pub enum RealtimeError {
    /// `sched_setscheduler` failed.
    #[error("SCHED_FIFO priority {priority} not permitted ({source}); allow it with `ulimit -r {priority}` (RLIMIT_RTPRIO, e.g. in /etc/security/limits.conf) or CAP_SYS_NICE — root is not required")]
    Scheduler {
        /// The priority asked for.
        priority: i32,
        /// The OS error.
        source: std::io::Error,
    },
    /// `mlockall` failed.
    #[error("locking memory (mlockall) not permitted ({0}); raise `ulimit -l` (RLIMIT_MEMLOCK) or grant CAP_IPC_LOCK")]
    Lock(std::io::Error),
    /// Not available on this platform.
    #[cfg(not(target_os = "linux"))]
    #[error("real-time scheduling is only supported on Linux")]
    Unsupported,
}

/// Proof that the process runs SCHED_FIFO with its memory locked.
#[derive(Debug)]
pub struct Realtime(());

/// Switches the process to SCHED_FIFO at [`FIFO_PRIORITY`] and locks its memory.
#[cfg(target_os = "linux")]
pub fn request() -> Result<Realtime, RealtimeError> {
    let param = libc::sched_param {
        sched_priority: FIFO_PRIORITY,
    };
    // SAFETY: `param` is a valid, initialized sched_param living across the call; pid 0 is
    // the calling process. The call only reads `param`.
    let rc = unsafe { libc::sched_setscheduler(0, libc::SCHED_FIFO, &param) };
    if rc != 0 {
        return Err(RealtimeError::Scheduler {
            priority: FIFO_PRIORITY,
            source: std::io::Error::last_os_error(),
        });
    }
    // SAFETY: mlockall takes flags only and touches no memory of ours.
    let rc = unsafe { libc::mlockall(libc::MCL_CURRENT | libc::MCL_FUTURE) };
    if rc != 0 {
        return Err(RealtimeError::Lock(std::io::Error::last_os_error()));
    }
    Ok(Realtime(()))
}

/// Real-time scheduling is Linux-only.
#[cfg(not(target_os = "linux"))]
pub fn request() -> Result<Realtime, RealtimeError> {
    Err(RealtimeError::Unsupported)
}
