//! Optional real-time settings for the loop thread: SCHED_FIFO priority, CPU affinity,
//! mlockall. Each is attempted on its own; a refusal (no CAP_SYS_NICE, a container, an
//! RLIMIT_MEMLOCK too small, a CPU that does not exist) is logged as a clear warning and
//! the loop runs on without it.

use crate::config::RealtimeConfig;

/// What was applied, for the banner and the log.
#[derive(Debug, Clone, Default, PartialEq, Eq)]
pub struct RealtimeOutcome {
    /// SCHED_FIFO priority in force.
    pub fifo_priority: Option<i32>,
    /// CPUs pinned to.
    pub cpus: Vec<usize>,
    /// Memory locked.
    pub mlocked: bool,
    /// One line per refusal.
    pub refused: Vec<String>,
}

/// Applies `cfg` to the calling thread (call it from the loop thread).
pub fn apply(cfg: &RealtimeConfig) -> RealtimeOutcome {
    let mut out = RealtimeOutcome::default();
    if cfg.mlockall {
        // SAFETY: mlockall takes only flags and affects this process's memory locking.
        let rc = unsafe { libc::mlockall(libc::MCL_CURRENT | libc::MCL_FUTURE) };
        if rc == 0 {
            out.mlocked = true;
        } else {
            out.refused.push(format!(
                "mlockall refused ({}): memory not locked; raise RLIMIT_MEMLOCK (ulimit -l) or grant CAP_IPC_LOCK",
                std::io::Error::last_os_error()
            ));
        }
    }
    if !cfg.cpu_affinity.is_empty() {
        // SAFETY: cpu_set_t is plain data; CPU_ZERO/CPU_SET write within it.
        let mut set: libc::cpu_set_t = unsafe { std::mem::zeroed() };
        let mut ok = true;
        for &cpu in &cfg.cpu_affinity {
            if cpu >= libc::CPU_SETSIZE as usize {
                ok = false;
                continue;
            }
            // SAFETY: cpu is below CPU_SETSIZE (checked above).
            unsafe { libc::CPU_SET(cpu, &mut set) };
        }
        // SAFETY: `set` is a valid cpu_set_t of the size passed; pid 0 = this thread.
        let rc =
            unsafe { libc::sched_setaffinity(0, std::mem::size_of::<libc::cpu_set_t>(), &set) };
        if rc == 0 && ok {
            out.cpus.clone_from(&cfg.cpu_affinity);
        } else {
            out.refused.push(format!(
                "CPU affinity {:?} refused ({}): loop thread not pinned",
                cfg.cpu_affinity,
                std::io::Error::last_os_error()
            ));
        }
    }
    if let Some(prio) = cfg.sched_fifo_priority {
        let param = libc::sched_param {
            sched_priority: prio,
        };
        // SAFETY: `param` is a valid sched_param; pid 0 = this thread.
        let rc = unsafe { libc::sched_setscheduler(0, libc::SCHED_FIFO, &param) };
        if rc == 0 {
            out.fifo_priority = Some(prio);
        } else {
            out.refused.push(format!(
                "SCHED_FIFO priority {prio} refused ({}): running with normal scheduling; needs CAP_SYS_NICE or an rtprio limit (ulimit -r)",
                std::io::Error::last_os_error()
            ));
        }
    }
    for r in &out.refused {
        tracing::warn!("{r}");
    }
    out
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn nothing_requested_nothing_done() {
        let o = apply(&RealtimeConfig {
            sched_fifo_priority: None,
            cpu_affinity: vec![],
            mlockall: false,
        });
        assert_eq!(o, RealtimeOutcome::default());
    }

    #[test]
    fn impossible_cpu_is_refused_with_a_warning() {
        let o = apply(&RealtimeConfig {
            sched_fifo_priority: None,
            cpu_affinity: vec![1000],
            mlockall: false,
        });
        assert!(o.cpus.is_empty());
        assert_eq!(o.refused.len(), 1);
        assert!(o.refused[0].contains("not pinned"));
    }
}
