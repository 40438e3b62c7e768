//! Pacing the simulation to the wall clock: simulated time since the anchor runs `rate` times
//! the wall time since it; re-anchored after pauses, resets and commands, and when far behind
//! (a slow machine does not race to catch up).
use std::time::{Duration, Instant};

/// How far behind (wall s) the simulation may fall before the pacer gives up catching up.
const MAX_LAG_S: f64 = 0.25;
/// Sleep only when the simulation is this far ahead (s): shorter sleeps cost more than they
/// keep.
const MIN_SLEEP_S: f64 = 0.002;
/// The longest single sleep (s): the loop checks for a stop request and commands in between.
const MAX_SLEEP_S: f64 = 0.02;

#[derive(Debug, Clone)]
pub(crate) struct Pacer {
    rate: f64,
    wall: Instant,
    sim: f64,
}

impl Pacer {
    /// Paces `rate` simulated seconds per wall second from simulated time `sim` now.
    pub(crate) fn new(rate: f64, sim: f64) -> Pacer {
        Pacer {
            rate,
            wall: Instant::now(),
            sim,
        }
    }

    /// Starts counting again from now, at simulated time `sim`.
    pub(crate) fn reanchor(&mut self, sim: f64) {
        self.wall = Instant::now();
        self.sim = sim;
    }

    /// Before a tick, at simulated time `sim`: `true` when the simulation is ahead of the wall
    /// clock — it has slept a slice (at most [`MAX_SLEEP_S`]) and the caller comes back before
    /// ticking, so that a slow rate never sleeps through a stop request or a command; `false`
    /// when it is time to tick (re-anchored first when far behind).
    pub(crate) fn wait(&mut self, sim: f64) -> bool {
        let sim_ahead = (sim - self.sim) / self.rate;
        let wall_s = self.wall.elapsed().as_secs_f64();
        if sim_ahead > wall_s + MIN_SLEEP_S {
            let slice = (sim_ahead - wall_s).min(MAX_SLEEP_S);
            std::thread::sleep(Duration::from_secs_f64(slice));
            return true;
        }
        if wall_s - sim_ahead > MAX_LAG_S {
            self.reanchor(sim);
        }
        false
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn a_slow_rate_sleeps_in_short_slices() {
        // 1 ms of simulation at 1e-6 × real time is 1000 s of wall time: each wait returns
        // after one slice, still ahead.
        let mut p = Pacer::new(1e-6, 0.0);
        let t = Instant::now();
        assert!(p.wait(0.001));
        assert!(p.wait(0.001));
        assert!(t.elapsed().as_secs_f64() < 10.0 * MAX_SLEEP_S);
        // A rate so small that the wait overflows a Duration: still one slice.
        let mut p = Pacer::new(1e-308, 0.0);
        assert!(p.wait(1.0));
        // At the anchor there is nothing to wait for.
        let mut p = Pacer::new(1.0, 5.0);
        assert!(!p.wait(5.0));
    }
}
