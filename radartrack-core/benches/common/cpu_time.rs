//! CPU-time readers shared by the benches (Linux `/proc`).

/// On-CPU time of this thread, ns, from `/proc/thread-self/schedstat` (Linux); `None` elsewhere.
///
/// The build machine is shared, so wall-clock figures include time spent waiting for a core; the
/// thread's CPU time is what one frame really costs on one core.
pub(crate) fn thread_cpu_ns() -> Option<u64> {
    std::fs::read_to_string("/proc/thread-self/schedstat")
        .ok()?
        .split_whitespace()
        .next()?
        .parse()
        .ok()
}

/// On-CPU time of the whole process (every thread, finished ones included), ns, from the utime and
/// stime of `/proc/self/stat` (Linux, clock ticks of 10 ms); `None` elsewhere.
pub(crate) fn process_cpu_ns() -> Option<u64> {
    let stat = std::fs::read_to_string("/proc/self/stat").ok()?;
    // Fields after the command name in parentheses: state is field 3, utime 14, stime 15.
    let mut fields = stat.rsplit_once(')')?.1.split_whitespace().skip(11);
    let utime: u64 = fields.next()?.parse().ok()?;
    let stime: u64 = fields.next()?.parse().ok()?;
    Some((utime + stime) * 10_000_000)
}
