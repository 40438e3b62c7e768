//! Pacing the simulation to the wall clock: simulated time since the anchor runs `rate` times
//! the wall time since it; re-anchored after pauses, resets and commands, and when far behind
//! (a slow machine does not race to catch up).
use std::time::{Duration, Instant};

/// How far behind (wall s) the simulation may fall before the pacer gives up catching up.
const MAX_LAG_S: f64 = 0.25;
/// Sleep only when the simulation is this far ahead (s): shorter sleeps cost more than they
/// keep.
const MIN_SLEEP_S: f64 = 0.002;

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

    /// After a tick at simulated time `sim`: sleeps while the simulation is ahead of the wall
    /// clock, re-anchors when it is far behind.
    pub(crate) fn pace(&mut self, sim: f64) {
        let sim_ahead = (sim - self.sim) / self.rate;
        let wall_s = self.wall.elapsed().as_secs_f64();
        if sim_ahead > wall_s + MIN_SLEEP_S {
            std::thread::sleep(Duration::from_secs_f64(sim_ahead - wall_s));
        } else if wall_s - sim_ahead > MAX_LAG_S {
            self.reanchor(sim);
        }
    }
}
