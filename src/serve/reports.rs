//! Reports to stderr and `/events`, rate-limited: a hostile client (garbage at full speed) or
//! dying ones (the SDK logs one send error per queued message of a client whose socket went
//! away) would otherwise flood both, and fill the simulation's command queue with notes.
//! Everything is still counted; what is not printed is counted as suppressed.
use std::collections::VecDeque;
use std::sync::Mutex;
use std::time::{Duration, Instant};

/// Reports let through per [`WINDOW`].
pub(crate) const REPORTS_PER_WINDOW: u32 = 20;
const WINDOW: Duration = Duration::from_secs(1);
/// Client addresses remembered for "first connection error per client".
const ADDRESSES: usize = 256;

#[derive(Debug, Default)]
struct State {
    window: Option<Instant>,
    in_window: u32,
    /// Suppressed since the last report that went out.
    pending: u64,
    suppressed: u64,
    /// Clients whose connection error was reported already.
    reported: VecDeque<String>,
}

/// What a report may do now.
#[derive(Debug, Clone, Copy, PartialEq, Eq)]
pub(crate) enum Admit {
    /// Go out; `after` reports were suppressed since the last one that did.
    Report { after: u64 },
    /// Counted, not printed.
    Suppress,
}

/// The shared rate limiter.
#[derive(Debug, Default)]
pub(crate) struct Reports {
    state: Mutex<State>,
}

impl Reports {
    /// Whether a report may go out at `now`.
    pub(crate) fn admit(&self, now: Instant) -> Admit {
        let Ok(mut s) = self.state.lock() else {
            return Admit::Suppress;
        };
        if s.window.is_none_or(|w| now.duration_since(w) >= WINDOW) {
            s.window = Some(now);
            s.in_window = 0;
        }
        if s.in_window < REPORTS_PER_WINDOW {
            s.in_window += 1;
            Admit::Report {
                after: std::mem::take(&mut s.pending),
            }
        } else {
            s.pending += 1;
            s.suppressed += 1;
            Admit::Suppress
        }
    }

    /// Whether this is the first connection error heard of for `client` (remembered for the
    /// last [`ADDRESSES`] clients).
    pub(crate) fn first_for(&self, client: &str) -> bool {
        let Ok(mut s) = self.state.lock() else {
            return false;
        };
        if s.reported.iter().any(|c| c == client) {
            return false;
        }
        if s.reported.len() == ADDRESSES {
            s.reported.pop_front();
        }
        s.reported.push_back(client.to_string());
        true
    }

    /// Reports suppressed in all.
    pub(crate) fn suppressed(&self) -> u64 {
        self.state.lock().map_or(0, |s| s.suppressed)
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn twenty_a_second_then_counted_and_told_with_the_next() {
        let r = Reports::default();
        let t0 = Instant::now();
        let admitted: Vec<Admit> = (0..1000).map(|_| r.admit(t0)).collect();
        let out = admitted.iter().filter(|a| **a != Admit::Suppress).count();
        assert_eq!(out, REPORTS_PER_WINDOW as usize);
        assert_eq!(r.suppressed(), 1000 - u64::from(REPORTS_PER_WINDOW));
        // The next window lets reports through again and says how many were not printed.
        assert_eq!(
            r.admit(t0 + WINDOW),
            Admit::Report {
                after: 1000 - u64::from(REPORTS_PER_WINDOW)
            }
        );
        assert_eq!(r.admit(t0 + WINDOW), Admit::Report { after: 0 });
    }

    #[test]
    fn a_client_is_reported_once() {
        let r = Reports::default();
        assert!(r.first_for("127.0.0.1:5000"));
        assert!(!r.first_for("127.0.0.1:5000"));
        assert!(r.first_for("127.0.0.1:5001"));
        for i in 0..ADDRESSES {
            r.first_for(&format!("10.0.0.1:{i}"));
        }
        // Long forgotten: heard of again.
        assert!(r.first_for("127.0.0.1:5000"));
    }
}
