//! The task sequencer: runs `[[steps]]` in order, one at a time, each a small stage machine that
//! starts, is checked before every tick, and ends done or failed with a reason.
use crate::holds::{HoldKind, Holds};
use crate::primitive::{self, GraspParams, PlaceParams, Primitive, Progress};
use crate::run::{RunError, World};
use crate::summary::StepResult;
use wbhold_log::{Event, EventSink, Level};
use wbhold_task::{GripperGrasp, PolicyName, Step, WaitUntil, Walk, WalkUntil};

fn grasp_params(g: &GripperGrasp) -> GraspParams {
    let mut p = GraspParams::new(&g.object, g.arm.index(), g.strategy);
    p.grip_force = g.grip_force;
    p.pre_pre_grasp = g.pre_pre_grasp;
    p
}

/// Heading hold of straight walks: yaw-rate command per radian of heading error (1/s), its
/// bound (rad/s) and how often it is updated (s; the policy runs at 50 Hz).
pub const HEADING_GAIN: f64 = 1.5;
pub const MAX_STEER: f64 = 0.4;
pub const STEER_PERIOD_S: f64 = 0.02;
/// A turn ends this close to its angle (rad; the policy keeps turning a little).
pub const TURN_TOLERANCE: f64 = 0.03;
/// An object has settled when it moves slower than this (m/s), sampled every
/// [`SETTLE_SAMPLE_S`], for [`SETTLED_FOR_S`].
pub const SETTLED_SPEED: f64 = 0.02;
pub const SETTLE_SAMPLE_S: f64 = 0.05;
pub const SETTLED_FOR_S: f64 = 0.3;

/// An angle in (−π, π].
pub fn wrap_angle(a: f64) -> f64 {
    let t = std::f64::consts::TAU;
    let r = a.rem_euclid(t);
    if r > std::f64::consts::PI { r - t } else { r }
}

/// Where the sequence stands after an update.
#[derive(Debug, Clone, PartialEq)]
pub enum SeqState {
    Running,
    /// Every step succeeded.
    Finished,
    /// A step failed (its result carries the reason); later steps do not run.
    Failed,
}

struct Active {
    index: usize,
    start_time: f64,
    start_xy: [f64; 2],
    /// Pelvis yaw at the start (rad): the heading a straight walk holds.
    heading: f64,
    /// When the heading correction was last sent (s).
    steered_at: f64,
    /// A turn: how far it has turned (rad) and the last yaw seen.
    turned: f64,
    last_yaw: f64,
    /// A wait for an object to settle: its last sampled position and time, and since when it
    /// has been still.
    last_pos: [f64; 3],
    last_t: f64,
    still_since: Option<f64>,
    /// The stage machine of a primitive step.
    primitive: Option<Primitive>,
    /// A `wait` until contact: the object's body and what it must touch.
    contact: Option<(usize, Touch)>,
}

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
    fn resolve(world: &World, with: Option<&str>) -> Result<Touch, String> {
        let Some(w) = with else {
            return Ok(Touch::Anything);
        };
        if let Some(b) = world.object_body(w) {
            return Ok(Touch::Body(b));
        }
        let prefix = format!("{w}_");
        let geoms: Vec<usize> = (0..world.sim.ngeom())
            .filter(|&g| {
                let n = world.sim.geom_name(g);
                n == w || n.starts_with(&prefix)
            })
            .collect();
        if geoms.is_empty() {
            return Err(format!("no prop or object `{w}` in the scene"));
        }
        Ok(Touch::Geoms(geoms))
    }

    /// Whether a contact of `body` with what this names exists now (allocation-free).
    fn touching(&self, world: &World, body: usize) -> bool {
        (0..world.sim.ncon()).any(|i| {
            let g = world.sim.contact_geoms(i);
            let b = [world.sim.geom_body(g[0]), world.sim.geom_body(g[1])];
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

/// Runs the steps of a task.
pub struct Sequencer {
    steps: Vec<Step>,
    next: usize,
    active: Option<Active>,
    pub results: Vec<StepResult>,
    /// The objects held now (holds persist across steps).
    pub holds: Holds,
}

impl Sequencer {
    pub fn new(steps: &[Step]) -> Sequencer {
        Sequencer {
            steps: steps.to_vec(),
            next: 0,
            active: None,
            results: Vec::with_capacity(steps.len()),
            holds: Holds::new(),
        }
    }

    /// Index of the running step.
    pub fn current(&self) -> Option<usize> {
        self.active.as_ref().map(|a| a.index)
    }

    /// Checks the running step and starts the next one; call before every tick.
    pub fn update(
        &mut self,
        world: &mut World,
        log: &mut dyn EventSink,
    ) -> Result<SeqState, RunError> {
        loop {
            if self.active.is_none() {
                if self.next >= self.steps.len() {
                    return Ok(SeqState::Finished);
                }
                if let Err(why) = self.start(world, log)? {
                    self.end(world, log, false, why)?;
                    return Ok(SeqState::Failed);
                }
                continue;
            }
            if let Some(why) = self.check_holds(world, log)? {
                self.end(world, log, false, why)?;
                return Ok(SeqState::Failed);
            }
            match self.check(world) {
                None => return Ok(SeqState::Running),
                Some(Ok(())) => {
                    self.register_holds(world, log)?;
                    self.end(world, log, true, String::new())?;
                }
                Some(Err(why)) => {
                    self.end(world, log, false, why)?;
                    return Ok(SeqState::Failed);
                }
            }
        }
    }

    /// A hold other than the running step's object broke: the reason the step fails.
    fn check_holds(
        &mut self,
        world: &World,
        log: &mut dyn EventSink,
    ) -> Result<Option<String>, RunError> {
        if self.holds.is_empty() {
            return Ok(None);
        }
        let busy = self
            .active
            .as_ref()
            .and_then(|a| self.steps[a.index].object());
        let Some(b) = self.holds.check(world, busy) else {
            return Ok(None);
        };
        let why = format!("dropped: {} broke: {}", b.held.describe(), b.why);
        log.event(Event {
            time: world.sim.time(),
            level: Level::Error,
            name: "hold_broken".into(),
            message: why.clone(),
        })?;
        Ok(Some(why))
    }

    /// After a step succeeded: the holds it began or ended.
    fn register_holds(
        &mut self,
        world: &mut World,
        log: &mut dyn EventSink,
    ) -> Result<(), RunError> {
        let Some(a) = self.active.as_ref() else {
            return Ok(());
        };
        let (object, side, kind) = match &self.steps[a.index] {
            Step::GripperGrasp(g) => (&g.object, g.arm.index(), Some(HoldKind::Gripper)),
            Step::WristTorsoHold(h) => (&h.object, h.arm.index(), Some(HoldKind::WristTorso)),
            Step::GripperPlace(p) => (&p.grasp.object, p.grasp.arm.index(), None),
            Step::Release { object } => (object, 0, None),
            Step::Handover {
                object,
                arm: Some(arm),
                ..
            } => (object, arm.index(), Some(HoldKind::Gripper)),
            Step::Handover { arm: None, .. }
            | Step::Hold { .. }
            | Step::Stand { .. }
            | Step::Walk(_)
            | Step::Torso { .. }
            | Step::Arm { .. }
            | Step::Turn { .. }
            | Step::Wait { .. } => return Ok(()),
        };
        let time = world.sim.time();
        let Some(kind) = kind else {
            if let Some(h) = self.holds.remove(object) {
                log.event(Event {
                    time,
                    level: Level::Info,
                    name: "hold_end".into(),
                    message: format!("{} ended: released", h.describe()),
                })?;
            }
            return Ok(());
        };
        let Some(body) = world.object_body(object) else {
            return Ok(());
        };
        // The robot holds it now: a helper holding it still (`handover`) lets go.
        world.let_go(object);
        self.holds.add(object, body, side, kind, time);
        if let Some(h) = self.holds.get(object) {
            log.event(Event {
                time,
                level: Level::Info,
                name: "hold_start".into(),
                message: format!("{} began", h.describe()),
            })?;
        }
        Ok(())
    }

    /// Ends the running step as failed (e.g. the robot fell, the run was stopped).
    pub fn abort(
        &mut self,
        world: &World,
        log: &mut dyn EventSink,
        why: &str,
    ) -> Result<(), RunError> {
        if self.active.is_some() {
            self.end(world, log, false, why.to_string())?;
        }
        Ok(())
    }

    /// Ends the running step successfully where the run was cut short on purpose (`--duration`).
    pub fn cut(&mut self, world: &World, log: &mut dyn EventSink) -> Result<(), RunError> {
        if self.active.is_some() {
            self.end(world, log, true, "cut by --duration".into())?;
        }
        Ok(())
    }

    /// Starts the next step. The inner `Err` is a step that cannot start (e.g. an unreachable
    /// keypoint): it is logged as started, then failed.
    fn start(
        &mut self,
        world: &mut World,
        log: &mut dyn EventSink,
    ) -> Result<Result<(), String>, RunError> {
        let index = self.next;
        self.next += 1;
        let step = &self.steps[index];
        let time = world.sim.time();
        let p = world.sim.xpos(world.pelvis);
        log.event(Event {
            time,
            level: Level::Info,
            name: "step_start".into(),
            message: format!("step {index} ({}) starts", step.kind_name()),
        })?;
        self.results.push(StepResult::started(index, step, time));
        // A body hold keeps its elbow out while it approaches; one that failed half-way must not
        // bound the next step's IK.
        for arm in world.arms.iter_mut() {
            arm.set_roll_floor(crate::manip::SHOULDER_ROLL_CLEARANCE)
                .map_err(|e| RunError::Io(e.to_string()))?;
        }
        let mut contact = None;
        let primitive = match step {
            Step::Hold { height, .. } => {
                if let Some(h) = height {
                    world.set_height(Some(*h))?;
                    let policy = world.walking().unwrap_or(PolicyName::Homie);
                    world.set_walk_command(policy, 0.0, 0.0, 0.0)?;
                } else {
                    world.hold_still()?;
                }
                None
            }
            Step::Stand { .. } => {
                world.stand();
                None
            }
            Step::Arm {
                arm,
                joints,
                duration,
            } => {
                let side = arm.index();
                if let Some(h) = self
                    .holds
                    .list()
                    .iter()
                    .find(|h| h.side == side && h.kind != HoldKind::Gripper)
                {
                    let why = format!(
                        "busy: the {} arm holds `{}` against the body (release it first)",
                        arm.as_str(),
                        h.object
                    );
                    return self.not_started(index, time, p, why);
                }
                match arm_target(world, side, joints) {
                    Ok(q) => {
                        world.arms[side].move_joints(&world.control.upper, &q, *duration, time);
                        None
                    }
                    Err(why) => return self.not_started(index, time, p, why),
                }
            }
            Step::Torso {
                yaw,
                roll,
                pitch,
                duration,
            } => {
                world
                    .waist
                    .move_to(&world.control.upper, [*yaw, *roll, *pitch], *duration, time);
                None
            }
            Step::Turn {
                angle_deg,
                yaw_rate,
                policy,
                ..
            } => {
                let rate = yaw_rate.abs() * angle_deg.signum();
                world.set_walk_command(*policy, 0.0, 0.0, rate)?;
                None
            }
            Step::Release { object } => match primitive::release(world, object, &self.holds) {
                Ok(stages) => Some(Primitive::new("release", stages)),
                Err(why) => return self.not_started(index, time, p, why),
            },
            Step::Wait {
                until: Some(WaitUntil::Contact { object, with }),
                ..
            } => {
                let Some(body) = world.object_body(object) else {
                    let why = format!("unknown object `{object}`");
                    return self.not_started(index, time, p, why);
                };
                match Touch::resolve(world, with.as_deref()) {
                    Ok(t) => contact = Some((body, t)),
                    Err(why) => return self.not_started(index, time, p, why),
                }
                None
            }
            Step::Wait { .. } => None,
            Step::Handover {
                object,
                arm,
                pos,
                yaw_deg,
            } => match arm {
                Some(arm) => {
                    match primitive::handover_into(world, object, arm.index(), *pos, *yaw_deg) {
                        Ok(stages) => Some(Primitive::new("handover", stages)),
                        Err(why) => return self.not_started(index, time, p, why),
                    }
                }
                None => match primitive::handover_at(world, object, *pos, *yaw_deg) {
                    Ok(()) => None,
                    Err(why) => return self.not_started(index, time, p, why),
                },
            },
            Step::Walk(w) => {
                world.walk(w)?;
                if let WalkUntil::Reach(r) = &w.until {
                    // It steers itself from the first update.
                    world.set_walk_command(w.policy, 0.0, 0.0, 0.0)?;
                    if let Some(o) = r.object()
                        && world.object_body(o).is_none()
                    {
                        let why = format!("unknown object `{o}`");
                        return self.not_started(index, time, p, why);
                    }
                }
                None
            }
            Step::GripperGrasp(g) => {
                let params = grasp_params(g);
                match primitive::gripper_grasp(world, &params) {
                    Ok(stages) => Some(Primitive::new("gripper_grasp", stages)),
                    Err(why) => return self.not_started(index, time, p, why),
                }
            }
            Step::GripperPlace(pl) => {
                let target = world.target_in_world(pl.frame, pl.target);
                let params = PlaceParams {
                    grasp: grasp_params(&pl.grasp),
                    target,
                    tolerance: pl.tolerance,
                };
                match primitive::gripper_place(world, &params) {
                    Ok(stages) => Some(Primitive::new("gripper_place", stages)),
                    Err(why) => return self.not_started(index, time, p, why),
                }
            }
            Step::WristTorsoHold(h) => {
                let mut params = primitive::HoldParams::new(&h.object, h.arm.index(), h.strategy);
                params.admittance.force = h.force;
                [
                    params.admittance.m,
                    params.admittance.b,
                    params.admittance.k,
                ] = h.admittance;
                params.incline = h.incline;
                params.press_above = h.press_above;
                params.at = h.at;
                params.direct = h.approach == wbhold_task::Approach::Direct;
                if let Some(e) = h.elbow_out {
                    params.elbow_out = e;
                } else if h.at == wbhold_task::HoldAt::Side {
                    params.elbow_out = primitive::SIDE_HOLD_ROLL;
                }
                match primitive::wrist_torso_hold(world, &params) {
                    Ok(stages) => Some(Primitive::new("wrist_torso_hold", stages)),
                    Err(why) => return self.not_started(index, time, p, why),
                }
            }
        };
        self.active = Some(Active {
            index,
            start_time: time,
            start_xy: [p[0], p[1]],
            heading: primitive::body_yaw(world.sim.xquat(world.pelvis)),
            steered_at: time,
            turned: 0.0,
            last_yaw: primitive::body_yaw(world.sim.xquat(world.pelvis)),
            last_pos: step
                .object()
                .and_then(|o| world.object_body(o))
                .map_or([0.0; 3], |b| world.sim.xpos(b)),
            last_t: time,
            still_since: None,
            primitive,
            contact,
        });
        Ok(Ok(()))
    }

    fn not_started(
        &mut self,
        index: usize,
        time: f64,
        p: [f64; 3],
        why: String,
    ) -> Result<Result<(), String>, RunError> {
        self.active = Some(Active {
            index,
            start_time: time,
            start_xy: [p[0], p[1]],
            heading: 0.0,
            steered_at: time,
            turned: 0.0,
            last_yaw: 0.0,
            last_pos: [0.0; 3],
            last_t: time,
            still_since: None,
            primitive: None,
            contact: None,
        });
        Ok(Err(why))
    }

    /// `None` while the step runs; `Some(Ok)` when done; `Some(Err(reason))` when it failed.
    fn check(&mut self, world: &mut World) -> Option<Result<(), String>> {
        let a = self.active.as_mut()?;
        let elapsed = world.sim.time() - a.start_time;
        // Half a tick of slack so float time reaches exact durations.
        let half_tick = world.sim.timestep() * 0.5;
        match &self.steps[a.index] {
            Step::Hold { duration, .. } | Step::Stand { duration } => {
                (elapsed + half_tick >= *duration).then_some(Ok(()))
            }
            Step::Walk(Walk {
                until: WalkUntil::Reach(r),
                policy,
                vx,
                timeout,
                ..
            }) => {
                if world.sim.time() - a.steered_at < STEER_PERIOD_S {
                    return None;
                }
                a.steered_at = world.sim.time();
                let time = world.sim.time();
                let (d, yaw) = reach_error(world, r)?;
                let dist = d[0].hypot(d[1]);
                let timeout = timeout.unwrap_or(REACH_TIMEOUT_S);
                let steer = heading_rate(a.heading, yaw);
                let (cx, cy) = if dist <= r.tolerance {
                    let since = *a.still_since.get_or_insert(time);
                    if time - since >= wbhold_task::REACH_SETTLE_S {
                        return Some(
                            world
                                .set_walk_command(*policy, 0.0, 0.0, 0.0)
                                .map_err(|e| e.to_string()),
                        );
                    }
                    (0.0, 0.0)
                } else {
                    a.still_since = None;
                    if elapsed >= timeout {
                        let what = match &r.goal {
                            wbhold_task::ReachGoal::Object(o) => format!("`{o}` is"),
                            wbhold_task::ReachGoal::Point(q) => {
                                format!("the pelvis is, from [{:.2}, {:.2}],", q[0], q[1])
                            }
                        };
                        return Some(Err(format!(
                            "timeout: {what} {:.0} mm from where the walk should bring it \
                             after {elapsed:.1} s",
                            dist * 1e3
                        )));
                    }
                    // Slow down near the goal, but not below what the policy walks at.
                    let v = (REACH_GAIN * dist).clamp(REACH_MIN_SPEED, vx.max(REACH_MIN_SPEED));
                    (d[0] / dist * v, d[1] / dist * v)
                };
                if let Err(e) = world.set_walk_command(*policy, cx, cy, steer) {
                    return Some(Err(format!("steering: {e}")));
                }
                None
            }
            Step::Walk(w) => {
                let p = world.sim.xpos(world.pelvis);
                let walked = (p[0] - a.start_xy[0]).hypot(p[1] - a.start_xy[1]);
                let expected = self.steps[a.index].expected_duration();
                let timeout = w.timeout.unwrap_or(2.0 * expected + 5.0);
                if w.yaw_rate == 0.0 && world.sim.time() - a.steered_at >= STEER_PERIOD_S {
                    // A straight walk holds its heading (a held object's weight makes the
                    // policy curve).
                    a.steered_at = world.sim.time();
                    let yaw = primitive::body_yaw(world.sim.xquat(world.pelvis));
                    let rate = heading_rate(a.heading, yaw);
                    if let Err(e) = world.set_walk_command(w.policy, w.vx, w.vy, rate) {
                        return Some(Err(format!("steering: {e}")));
                    }
                }
                match w.until {
                    WalkUntil::Duration(d) if elapsed + half_tick >= d => Some(Ok(())),
                    WalkUntil::Distance(d) if walked >= d => Some(Ok(())),
                    WalkUntil::Distance(d) if elapsed >= timeout => Some(Err(format!(
                        "timeout: walked {walked:.2} of {d:.2} m in {elapsed:.1} s"
                    ))),
                    _ => None,
                }
            }
            Step::Torso { duration, .. } | Step::Arm { duration, .. } => {
                (elapsed + half_tick >= *duration).then_some(Ok(()))
            }
            Step::Turn {
                angle_deg,
                policy,
                timeout,
                ..
            } => {
                let yaw = primitive::body_yaw(world.sim.xquat(world.pelvis));
                a.turned += wrap_angle(yaw - a.last_yaw);
                a.last_yaw = yaw;
                let goal = angle_deg.to_radians();
                let expected = self.steps[a.index].expected_duration();
                if a.turned.abs() >= goal.abs() - TURN_TOLERANCE {
                    Some(
                        world
                            .set_walk_command(*policy, 0.0, 0.0, 0.0)
                            .map_err(|e| e.to_string()),
                    )
                } else if elapsed >= timeout.unwrap_or(2.0 * expected + 5.0) {
                    Some(Err(format!(
                        "timeout: turned {:.0}° of {angle_deg:.0}° in {elapsed:.1} s",
                        a.turned.to_degrees()
                    )))
                } else {
                    None
                }
            }
            Step::Wait { duration, until } => match until {
                None => (elapsed + half_tick >= *duration).then_some(Ok(())),
                Some(WaitUntil::Settled { object }) => {
                    let Some(body) = world.object_body(object) else {
                        return Some(Err(format!("no object `{object}`")));
                    };
                    let t = world.sim.time();
                    let pos = world.sim.xpos(body);
                    let dt = t - a.last_t;
                    if dt >= SETTLE_SAMPLE_S {
                        let d = (0..3)
                            .map(|k| (pos[k] - a.last_pos[k]).powi(2))
                            .sum::<f64>();
                        let speed = d.sqrt() / dt;
                        a.last_pos = pos;
                        a.last_t = t;
                        if speed < SETTLED_SPEED {
                            let since = *a.still_since.get_or_insert(t - dt);
                            if t - since >= SETTLED_FOR_S {
                                return Some(Ok(()));
                            }
                        } else {
                            a.still_since = None;
                        }
                    }
                    (elapsed >= *duration).then(|| {
                        Err(format!(
                            "timeout: `{object}` did not settle within {duration:.1} s"
                        ))
                    })
                }
                Some(WaitUntil::Contact { object, with }) => {
                    let (body, touch) = a.contact.as_ref()?;
                    if touch.touching(world, *body) {
                        return Some(Ok(()));
                    }
                    (elapsed >= *duration).then(|| {
                        Err(format!(
                            "timeout: `{object}` touched {} within {duration:.1} s",
                            with.as_deref()
                                .map_or("nothing".to_owned(), |w| format!("no `{w}`"))
                        ))
                    })
                }
            },
            Step::Handover { arm: None, .. } => {
                (elapsed + half_tick >= wbhold_task::HANDOVER_S).then_some(Ok(()))
            }
            Step::GripperGrasp(_)
            | Step::GripperPlace(_)
            | Step::WristTorsoHold(_)
            | Step::Handover { .. }
            | Step::Release { .. } => {
                let prim = a.primitive.as_mut()?;
                match prim.update(world) {
                    Progress::Running => None,
                    Progress::Done => Some(Ok(())),
                    Progress::Failed(why) => Some(Err(why)),
                }
            }
        }
    }

    fn end(
        &mut self,
        world: &World,
        log: &mut dyn EventSink,
        ok: bool,
        message: String,
    ) -> Result<(), RunError> {
        let Some(a) = self.active.take() else {
            return Ok(());
        };
        let time = world.sim.time();
        let kind = self.steps[a.index].kind_name();
        log.event(Event {
            time,
            level: if ok { Level::Info } else { Level::Error },
            name: if ok { "step_end" } else { "step_failed" }.into(),
            message: if ok {
                format!("step {} ({kind}) done", a.index)
            } else {
                format!("step {} ({kind}) failed: {message}", a.index)
            },
        })?;
        if let Some(r) = self.results.iter_mut().rev().find(|r| r.index == a.index) {
            r.end_s = Some(time);
            r.ok = ok;
            r.message = message;
        }
        Ok(())
    }
}

/// The joint target of an `arm` step: the arm's reference with the given joints replaced,
/// each checked against the model's range.
fn arm_target(world: &World, side: usize, joints: &[Option<f64>; 7]) -> Result<[f64; 7], String> {
    let mut q = world.arms[side].reference(&world.control.upper);
    let names = crate::manip::arm_joints(side);
    for ((qi, v), (name, key)) in q
        .iter_mut()
        .zip(joints)
        .zip(names.iter().zip(wbhold_task::ARM_JOINT_KEYS))
    {
        let Some(v) = *v else { continue };
        let joint = world.sim.model().joint(name).map_err(|e| e.to_string())?;
        if let Some([lo, hi]) = joint.range
            && !(lo..=hi).contains(&v)
        {
            return Err(format!(
                "unreachable: {key} = {v} rad is outside {name}'s range [{lo:.3}, {hi:.3}]"
            ));
        }
        *qi = v;
    }
    Ok(q)
}

/// Gain of a walk to an object (m/s per m of error).
pub const REACH_GAIN: f64 = 1.5;
/// The slowest command of a walk to an object (m/s): HOMIE does not step below about 0.15.
pub const REACH_MIN_SPEED: f64 = 0.2;
/// Default timeout of a walk to an object (s).
pub const REACH_TIMEOUT_S: f64 = 20.0;

/// The yaw-rate command that holds a walk's `heading` (rad) at pelvis yaw `yaw`.
fn heading_rate(heading: f64, yaw: f64) -> f64 {
    (HEADING_GAIN * wrap_angle(heading - yaw)).clamp(-MAX_STEER, MAX_STEER)
}

/// How far the robot still has to go (m, in its heading frame) for a walk to an object, and its
/// heading (rad).
fn reach_error(world: &World, r: &wbhold_task::WalkTarget) -> Option<([f64; 2], f64)> {
    let goal = match &r.goal {
        wbhold_task::ReachGoal::Object(o) => world.sim.xpos(world.object_body(o)?),
        wbhold_task::ReachGoal::Point(q) => [q[0], q[1], world.sim.xpos(world.pelvis)[2]],
    };
    let rel = world.world_to_pelvis(goal);
    let yaw = primitive::body_yaw(world.sim.xquat(world.pelvis));
    Some(([rel[0] - r.at[0], rel[1] - r.at[1]], yaw))
}
