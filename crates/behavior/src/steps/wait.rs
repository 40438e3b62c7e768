//! `wait`: keep everything as it is for a while, or until an object settles or touches
//! something (then the duration is the timeout).
use super::Clock;
use crate::behavior::{Behavior, StartError};
use crate::failure::{Failure, FailureKind};
use crate::holds::Holds;
use crate::stage::Status;
use wbhold_kin::frames::distance;
use wbhold_robot::Robot;
use wbhold_task::WaitUntil;

/// An object has settled when it moves slower than this (m/s), sampled every
/// [`SETTLE_SAMPLE_S`], for [`SETTLED_FOR_S`].
pub const SETTLED_SPEED: f64 = 0.02;
pub const SETTLE_SAMPLE_S: f64 = 0.05;
pub const SETTLED_FOR_S: f64 = 0.3;

/// What a `wait` until contact waits for the object to touch.
enum Touch {
    /// Any geom not of the object's own body.
    Anything,
    /// A geom of this body (another object).
    Body(usize),
    /// One of these geoms (a prop's).
    Geoms(Vec<usize>),
}

impl Touch {
    fn resolve(robot: &Robot, with: Option<&str>) -> Result<Touch, Failure> {
        let Some(w) = with else {
            return Ok(Touch::Anything);
        };
        if let Some(o) = robot.object(w) {
            return Ok(Touch::Body(o.body));
        }
        let sim = robot.sim();
        let prefix = format!("{w}_");
        let geoms: Vec<usize> = (0..sim.ngeom())
            .filter(|&g| {
                let n = sim.geom_name(g);
                n == w || n.starts_with(&prefix)
            })
            .collect();
        if geoms.is_empty() {
            return Err(Failure::unknown(format!(
                "no prop or object `{w}` in the scene"
            )));
        }
        Ok(Touch::Geoms(geoms))
    }

    /// Whether a contact of `body` with what this names exists now (allocation-free).
    fn touching(&self, robot: &Robot, body: usize) -> bool {
        let sim = robot.sim();
        (0..sim.ncon()).any(|i| {
            let g = sim.contact_geoms(i);
            let b = [sim.geom_body(g[0]), sim.geom_body(g[1])];
            (0..2).any(|k| {
                b[k] == body
                    && match self {
                        Touch::Anything => b[1 - k] != body,
                        Touch::Body(o) => b[1 - k] == *o,
                        Touch::Geoms(gs) => gs.contains(&g[1 - k]),
                    }
            })
        })
    }
}

/// Settling: the object's last sampled position and time, and since when it has been still.
struct Settle {
    last_pos: [f64; 3],
    last_t: f64,
    still_since: Option<f64>,
}

pub struct Wait {
    duration: f64,
    until: Option<WaitUntil>,
    clock: Clock,
    settle: Settle,
    /// A wait until contact: the object's body and what it must touch.
    contact: Option<(usize, Touch)>,
}

impl Wait {
    pub fn new(duration: f64, until: Option<WaitUntil>) -> Wait {
        Wait {
            duration,
            until,
            clock: Clock::default(),
            settle: Settle {
                last_pos: [0.0; 3],
                last_t: 0.0,
                still_since: None,
            },
            contact: None,
        }
    }
}

impl Behavior for Wait {
    fn start(&mut self, robot: &mut Robot, _: &Holds) -> Result<(), StartError> {
        self.clock = Clock::start(robot);
        match &self.until {
            None => {}
            Some(WaitUntil::Settled { object }) => {
                self.settle.last_t = robot.time();
                self.settle.last_pos = robot
                    .object(object)
                    .map_or([0.0; 3], |o| robot.sim().xpos(o.body));
            }
            Some(WaitUntil::Contact { object, with }) => {
                let Some(o) = robot.object(object) else {
                    return Err(Failure::unknown_object(object).into());
                };
                let body = o.body;
                self.contact = Some((body, Touch::resolve(robot, with.as_deref())?));
            }
        }
        Ok(())
    }

    fn update(&mut self, robot: &mut Robot) -> Status {
        let duration = self.duration;
        let elapsed = self.clock.elapsed(robot);
        match &self.until {
            None => self.clock.done_after(robot, duration),
            Some(WaitUntil::Settled { object }) => {
                let Some(o) = robot.object(object) else {
                    return Status::Failed(Failure::unknown(format!("no object `{object}`")));
                };
                let s = &mut self.settle;
                let t = robot.time();
                let pos = robot.sim().xpos(o.body);
                let dt = t - s.last_t;
                if dt >= SETTLE_SAMPLE_S {
                    let speed = distance(pos, s.last_pos) / dt;
                    s.last_pos = pos;
                    s.last_t = t;
                    if speed < SETTLED_SPEED {
                        let since = *s.still_since.get_or_insert(t - dt);
                        if t - since >= SETTLED_FOR_S {
                            return Status::Done;
                        }
                    } else {
                        s.still_since = None;
                    }
                }
                if elapsed >= duration {
                    Status::Failed(Failure::new(
                        FailureKind::Timeout,
                        format!("`{object}` did not settle within {duration:.1} s"),
                    ))
                } else {
                    Status::Running
                }
            }
            Some(WaitUntil::Contact { object, with }) => {
                let Some((body, touch)) = self.contact.as_ref() else {
                    return Status::Running;
                };
                if touch.touching(robot, *body) {
                    return Status::Done;
                }
                if elapsed >= duration {
                    Status::Failed(Failure::new(
                        FailureKind::Timeout,
                        format!(
                            "`{object}` touched {} within {duration:.1} s",
                            with.as_deref()
                                .map_or("nothing".to_owned(), |w| format!("no `{w}`"))
                        ),
                    ))
                } else {
                    Status::Running
                }
            }
        }
    }
}
