//! wbhold's behaviour layer: what the robot does, step by step.
//!
//! - [`Behavior`]: one per step kind and primitive ([`steps`], one file each), with its own
//!   state: it starts (planning from the current state), is updated before every tick, and
//!   ends done or failed with a typed [`Failure`];
//! - [`stage`]: the stage engine the primitives are made of (grasp, place, wrist–torso hold,
//!   handover into a gripper, release);
//! - [`holds`]: what the robot holds, the one check that a hold holds, and the monitor that
//!   notices a hold breaking;
//! - [`criteria`]: a task's success criteria on the final state;
//! - [`Sequencer`]: runs a task's steps in order, watches the holds, logs events.
//!
//! Behaviours command the robot only through [`wbhold_robot::Robot`]'s methods; the run loop
//! (`wbhold-runtime`) calls the sequencer before every tick.
mod behavior;
pub mod criteria;
mod failure;
pub mod holds;
mod result;
mod sequencer;
pub mod stage;
pub mod steps;

pub use behavior::{Behavior, HoldChange, StartError};
pub use criteria::CriterionResult;
pub use failure::{Failure, FailureKind};
pub use holds::{Held, HoldKind, Holds};
pub use result::StepResult;
pub use sequencer::{SeqError, SeqState, Sequencer};
pub use stage::{Stage, StageMachine, Status};
