//! Time for the real-time loop: an injectable [`Clock`], the `CLOCK_MONOTONIC` one with
//! absolute-deadline sleeps, and the [`Pacer`] that turns a period into deadlines.

use nix::errno::Errno;
use nix::sys::time::TimeSpec;
use nix::time::{ClockId, ClockNanosleepFlags, clock_gettime, clock_nanosleep};

/// A source of time that the loop can sleep on. Tests inject their own.
pub trait Clock: Send {
    /// Nanoseconds since the clock's origin.
    fn now_ns(&self) -> u64;
    /// Sleeps until `deadline_ns`; returns at once if it has passed.
    fn sleep_until_ns(&mut self, deadline_ns: u64);
}

/// `CLOCK_MONOTONIC`, counted from the moment the clock was made. Sleeps use
/// `clock_nanosleep(TIMER_ABSTIME)`, repeated on `EINTR`, so a signal never shortens a period
/// and sleeps never accumulate drift.
#[derive(Clone, Copy, Debug)]
pub struct MonotonicClock {
    origin_ns: u64,
}

fn monotonic_ns() -> u64 {
    // CLOCK_MONOTONIC always exists on Linux and the output pointer is valid, so this cannot fail.
    let ts = clock_gettime(ClockId::CLOCK_MONOTONIC).expect("CLOCK_MONOTONIC is always available");
    ts.tv_sec() as u64 * 1_000_000_000 + ts.tv_nsec() as u64
}

impl MonotonicClock {
    /// A clock whose origin is now.
    pub fn new() -> Self {
        MonotonicClock { origin_ns: monotonic_ns() }
    }
}

impl Default for MonotonicClock {
    fn default() -> Self {
        Self::new()
    }
}

impl Clock for MonotonicClock {
    fn now_ns(&self) -> u64 {
        monotonic_ns().saturating_sub(self.origin_ns)
    }

    fn sleep_until_ns(&mut self, deadline_ns: u64) {
        let abs = self.origin_ns + deadline_ns;
        let ts = TimeSpec::new((abs / 1_000_000_000) as _, (abs % 1_000_000_000) as _);
        loop {
            match clock_nanosleep(ClockId::CLOCK_MONOTONIC, ClockNanosleepFlags::TIMER_ABSTIME, &ts) {
                Err(Errno::EINTR) => continue,
                // Other errors (EINVAL) cannot happen with a valid absolute time; do not spin.
                _ => return,
            }
        }
    }
}

/// Deadlines one period apart. After an overrun it skips whole periods, so that cycles are
/// never bunched to catch up.
#[derive(Clone, Copy, Debug)]
pub struct Pacer {
    period_ns: u64,
    deadline_ns: u64,
    overruns: u64,
}

impl Pacer {
    /// The first deadline is one period after `start_ns`.
    pub fn new(start_ns: u64, period_ns: u64) -> Self {
        Pacer { period_ns, deadline_ns: start_ns + period_ns, overruns: 0 }
    }

    /// When the next cycle should start.
    pub fn deadline_ns(&self) -> u64 {
        self.deadline_ns
    }

    /// Periods skipped so far.
    pub fn overruns(&self) -> u64 {
        self.overruns
    }

    /// Moves on after a cycle that ended at `now_ns`. The next deadline is the first period
    /// boundary after `now_ns`; every boundary passed on the way is an overrun. Returns how many
    /// periods the next cycle stands for: 1, or more after an overrun.
    pub fn advance(&mut self, now_ns: u64) -> u64 {
        let mut periods = 1;
        self.deadline_ns += self.period_ns;
        if now_ns >= self.deadline_ns {
            let skipped = (now_ns - self.deadline_ns) / self.period_ns + 1;
            self.deadline_ns += skipped * self.period_ns;
            self.overruns += skipped;
            periods += skipped;
        }
        periods
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn on_time_cycles_advance_one_period() {
        let mut p = Pacer::new(0, 1000);
        assert_eq!(p.deadline_ns(), 1000);
        assert_eq!(p.advance(1200), 1);
        assert_eq!(p.deadline_ns(), 2000);
        assert_eq!(p.overruns(), 0);
    }

    #[test]
    fn overruns_skip_whole_periods() {
        let mut p = Pacer::new(0, 1000);
        // The cycle due at 1000 ends at 3500: the boundaries at 2000 and 3000 are lost.
        assert_eq!(p.advance(3500), 3);
        assert_eq!(p.deadline_ns(), 4000);
        assert_eq!(p.overruns(), 2);
        // Ending exactly on a boundary loses that boundary too.
        assert_eq!(p.advance(5000), 2);
        assert_eq!(p.deadline_ns(), 6000);
        assert_eq!(p.overruns(), 3);
    }

    #[test]
    fn monotonic_sleep_reaches_its_deadline() {
        let mut c = MonotonicClock::new();
        let deadline = c.now_ns() + 2_000_000;
        c.sleep_until_ns(deadline);
        assert!(c.now_ns() >= deadline);
        // A deadline in the past returns at once.
        c.sleep_until_ns(0);
    }
}
