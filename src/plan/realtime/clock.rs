//! [`Clock`]: the one place the real-time planner reads the time.
//!
//! A clock without a deadline never runs out, so a run bounded only by counts (iterations, node
//! budgets) never looks at the time and is deterministic.

use std::time::{Duration, Instant};

/// When the planner must stop improving and answer.
#[derive(Clone, Copy, Debug)]
pub(super) struct Clock {
    started: Instant,
    stop_at: Option<Instant>,
}

impl Clock {
    /// A clock that runs out `budget` after `started` (never when `None`).
    pub(super) fn new(started: Instant, budget: Option<Duration>) -> Clock {
        Clock {
            started,
            stop_at: budget.and_then(|b| started.checked_add(b)),
        }
    }

    /// A clock that never runs out.
    #[cfg(test)]
    pub(super) fn unlimited() -> Clock {
        Clock::new(Instant::now(), None)
    }

    /// True when the time is up.
    pub(super) fn out(&self) -> bool {
        self.stop_at.is_some_and(|s| Instant::now() >= s)
    }

    /// The instant `fraction` of the way from the start to the stop, if there is a stop.
    pub(super) fn share(&self, fraction: f64) -> Option<Instant> {
        self.stop_at
            .map(|s| self.started + (s - self.started).mul_f64(fraction.clamp(0.0, 1.0)))
    }

    /// A clock with the same start that runs out `fraction` of the way to this one's stop.
    pub(super) fn part(&self, fraction: f64) -> Clock {
        Clock {
            started: self.started,
            stop_at: self.share(fraction),
        }
    }

    /// Seconds since the start.
    pub(super) fn elapsed_s(&self) -> f64 {
        self.started.elapsed().as_secs_f64()
    }
}
