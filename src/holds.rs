//! What the robot holds, and a monitor that notices when a hold breaks.
//!
//! A primitive that ends holding an object (a grasp, a body hold) registers the hold; the hold
//! persists across later steps (the arm keeps pressing, the gripper keeps its grip) until a step
//! releases the object. Between ticks the sequencer asks the monitor whether every held object
//! is still where its hold keeps it: an object that stays away from its holding point for
//! [`BREAK_AFTER_S`], or reaches the floor, has dropped, and the running step fails naming it.
use crate::manip::ArmFrame;
use crate::run::World;
use serde::Serialize;

/// How far (m) an object's centre may be from its holding point (pinch point, wrist or forearm
/// touch zone) while held. Objects held against the torso sit up to ≈ 10 cm from the zone's site.
pub const MAX_HOLD_DISTANCE: f64 = 0.15;
/// How long (s) an object must be out of its hold before it counts as dropped (contacts chatter,
/// objects shift in a hold while walking).
pub const BREAK_AFTER_S: f64 = 0.2;
/// An object whose centre is this low (m) lies on the floor, whoever holds it.
pub const FLOOR_HEIGHT: f64 = 0.15;

/// The kinds of hold.
#[derive(Debug, Clone, Copy, PartialEq, Eq, Serialize)]
#[serde(rename_all = "snake_case")]
pub enum HoldKind {
    Gripper,
    WristTorso,
    UnderArm,
}

impl HoldKind {
    /// The arm frame whose point the object stays near.
    pub fn frame(self) -> ArmFrame {
        match self {
            HoldKind::Gripper => ArmFrame::Pinch,
            HoldKind::WristTorso => ArmFrame::Wrist,
            HoldKind::UnderArm => ArmFrame::Forearm,
        }
    }

    pub fn label(self) -> &'static str {
        match self {
            HoldKind::Gripper => "gripper",
            HoldKind::WristTorso => "wrist–torso",
            HoldKind::UnderArm => "under-arm",
        }
    }
}

/// One object held.
#[derive(Debug, Clone, PartialEq, Serialize)]
pub struct Held {
    pub object: String,
    #[serde(skip)]
    pub body: usize,
    /// 0 left, 1 right.
    pub side: usize,
    pub kind: HoldKind,
    /// Simulation time the hold began (s).
    pub since: f64,
    /// Since when the object has been out of its hold (s), if it is.
    #[serde(skip)]
    away_since: Option<f64>,
}

impl Held {
    pub fn describe(&self) -> String {
        format!(
            "`{}` in the {} {} hold",
            self.object,
            wbhold_control::SIDES[self.side.min(1)],
            self.kind.label()
        )
    }
}

/// A hold that broke.
#[derive(Debug, Clone, PartialEq)]
pub struct Broken {
    pub held: Held,
    pub why: String,
}

/// The objects held now.
#[derive(Debug, Clone, Default)]
pub struct Holds {
    list: Vec<Held>,
}

impl Holds {
    pub fn new() -> Holds {
        Holds {
            list: Vec::with_capacity(8),
        }
    }

    /// Registers a hold (replacing any earlier hold of the same object).
    pub fn add(&mut self, object: &str, body: usize, side: usize, kind: HoldKind, time: f64) {
        self.remove(object);
        self.list.push(Held {
            object: object.to_string(),
            body,
            side: side.min(1),
            kind,
            since: time,
            away_since: None,
        });
    }

    /// Ends the hold of an object (released on purpose).
    pub fn remove(&mut self, object: &str) -> Option<Held> {
        let i = self.list.iter().position(|h| h.object == object)?;
        Some(self.list.remove(i))
    }

    pub fn get(&self, object: &str) -> Option<&Held> {
        self.list.iter().find(|h| h.object == object)
    }

    pub fn list(&self) -> &[Held] {
        &self.list
    }

    pub fn is_empty(&self) -> bool {
        self.list.is_empty()
    }

    /// Checks every hold except those of `busy` objects (the running step handles them).
    /// Returns the first hold that broke and forgets it. Allocates only on a break.
    pub fn check(&mut self, w: &World, busy: Option<&str>) -> Option<Broken> {
        let t = w.sim.time();
        let mut broken = None;
        for (i, h) in self.list.iter_mut().enumerate() {
            if busy == Some(h.object.as_str()) {
                h.away_since = None;
                continue;
            }
            let c = w.sim.xpos(h.body);
            if c[2] < FLOOR_HEIGHT {
                broken = Some((i, format!("it lies on the floor ({:.2} m high)", c[2])));
                break;
            }
            let z = w.sim.site_xpos(w.zone_site(h.side, h.kind.frame()));
            let d = (0..3).map(|k| (c[k] - z[k]).powi(2)).sum::<f64>().sqrt();
            if d <= MAX_HOLD_DISTANCE {
                h.away_since = None;
                continue;
            }
            let since = *h.away_since.get_or_insert(t);
            if t - since >= BREAK_AFTER_S {
                broken = Some((
                    i,
                    format!(
                        "it is {:.0} mm from its holding point (more than {:.0} mm for {:.1} s)",
                        d * 1e3,
                        MAX_HOLD_DISTANCE * 1e3,
                        t - since
                    ),
                ));
                break;
            }
        }
        let (i, why) = broken?;
        Some(Broken {
            held: self.list.remove(i),
            why,
        })
    }
}
