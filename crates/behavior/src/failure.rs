//! Why a step or a stage failed: a typed kind (what the experiments count), the stage it
//! happened in, and the measured detail. `Display` prints the one-line reason the summary and
//! the `/events` log carry: `[stage: ]kind: detail`.
use wbhold_robot::PlanError;

/// What went wrong.
#[derive(Debug, Clone, Copy, PartialEq, Eq, Hash)]
pub enum FailureKind {
    /// The IK cannot reach a keypoint, or a joint target is out of its range.
    Unreachable,
    /// The arm ended far from its reference (a collision).
    Blocked,
    /// The hand closed without both sides on the object.
    Missed,
    /// The object moved in or out of the hand or hold.
    Slipped,
    /// The object fell (a hold broke, or it was knocked off).
    Dropped,
    /// A contact the step needs was not (or no longer) felt.
    ContactLost,
    /// A placement felt no support.
    NoSupport,
    NotUpright,
    OffTarget,
    NotOnSurface,
    NotReleased,
    /// A wait or walk did not reach its condition in time.
    Timeout,
    /// The arm is busy with a body hold.
    Busy,
    /// The object is in no grasp or hold.
    NotHeld,
    /// The arm has no hand.
    NoHand,
    /// A name the scene lacks (object, prop).
    UnknownName,
    /// The IK could not be set up or solved.
    Ik,
    /// A walking command could not be sent while steering.
    Steering,
    /// The walking policy rejected a command.
    Policy,
    /// The robot fell.
    Fell,
    /// The simulation went unstable.
    Unstable,
    /// The run ended the step from outside (a fall, a stop request, an unstable simulation).
    Aborted,
}

impl FailureKind {
    /// The word that leads the reason (and names the kind in experiment reports), if the reason
    /// has one.
    pub fn label(self) -> Option<&'static str> {
        Some(match self {
            FailureKind::Unreachable => "unreachable",
            FailureKind::Blocked => "blocked",
            FailureKind::Missed => "missed",
            FailureKind::Slipped => "slipped",
            FailureKind::Dropped => "dropped",
            FailureKind::ContactLost => "contact lost",
            FailureKind::NoSupport => "no support",
            FailureKind::NotUpright => "not upright",
            FailureKind::OffTarget => "off target",
            FailureKind::NotOnSurface => "not on the surface",
            FailureKind::NotReleased => "not released",
            FailureKind::Timeout => "timeout",
            FailureKind::Busy => "busy",
            FailureKind::NotHeld => "not held",
            FailureKind::NoHand => "no hand",
            FailureKind::Ik => "IK",
            FailureKind::Steering => "steering",
            FailureKind::Fell => "fell",
            FailureKind::Unstable => "unstable",
            FailureKind::UnknownName | FailureKind::Policy | FailureKind::Aborted => return None,
        })
    }

    /// A short class for reports: the label, or `other`.
    pub fn class(self) -> &'static str {
        self.label().unwrap_or("other")
    }
}

/// A step's or a stage's failure.
#[derive(Debug, Clone, PartialEq)]
pub struct Failure {
    pub kind: FailureKind,
    /// The named stage of a primitive it failed in, if the reason names it.
    pub stage: Option<&'static str>,
    /// The index of the primitive's stage it failed in (reports; not printed).
    pub stage_index: Option<usize>,
    /// The reason as printed after the stage: the kind's word and what was measured
    /// (`slipped: a pad reads 0.12 N`).
    pub detail: String,
}

impl Failure {
    /// A failure of `kind`: its reason is the kind's word, a colon and `detail`.
    pub fn new(kind: FailureKind, detail: impl Into<String>) -> Failure {
        let detail = detail.into();
        Failure::worded(
            kind,
            match kind.label() {
                Some(l) => format!("{l}: {detail}"),
                None => detail,
            },
        )
    }

    /// A failure of `kind` whose reason reads `text` as it is (it words the kind itself, as
    /// in `no support felt below the placement`).
    pub fn worded(kind: FailureKind, text: impl Into<String>) -> Failure {
        Failure {
            kind,
            stage: None,
            stage_index: None,
            detail: text.into(),
        }
    }

    /// The same failure, in the named stage.
    pub fn in_stage(mut self, stage: &'static str) -> Failure {
        self.stage = Some(stage);
        self
    }

    /// The same failure, at stage `index` of its primitive.
    pub fn at_stage_index(mut self, index: usize) -> Failure {
        self.stage_index = Some(index);
        self
    }

    /// A name the scene lacks: the detail is the whole reason.
    pub fn unknown(detail: impl Into<String>) -> Failure {
        Failure::new(FailureKind::UnknownName, detail)
    }

    /// The unknown-object reason.
    pub fn unknown_object(name: &str) -> Failure {
        Failure::unknown(format!("unknown object `{name}`"))
    }

    /// A step ended from outside the step (`why` is the whole reason).
    pub fn aborted(why: impl Into<String>) -> Failure {
        Failure::new(FailureKind::Aborted, why)
    }
}

impl From<PlanError> for Failure {
    fn from(e: PlanError) -> Failure {
        match e {
            // PlanError's text leads with its own kind word.
            PlanError::Unreachable { .. } => {
                Failure::worded(FailureKind::Unreachable, e.to_string())
            }
            PlanError::Ik(detail) => Failure::new(FailureKind::Ik, detail),
        }
    }
}

impl std::fmt::Display for Failure {
    fn fmt(&self, f: &mut std::fmt::Formatter<'_>) -> std::fmt::Result {
        if let Some(s) = self.stage {
            write!(f, "{s}: ")?;
        }
        f.write_str(&self.detail)
    }
}

impl std::error::Error for Failure {}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn reasons_read_as_before() {
        let f = Failure::new(
            FailureKind::Blocked,
            "the gripper is 35 mm from its reference",
        )
        .in_stage("pre-grasp");
        assert_eq!(
            f.to_string(),
            "pre-grasp: blocked: the gripper is 35 mm from its reference"
        );
        assert_eq!(
            Failure::unknown_object("box").to_string(),
            "unknown object `box`"
        );
        let plan = PlanError::Unreachable {
            position: 0.01,
            orientation: 0.0,
        };
        let f = Failure::from(plan.clone()).in_stage("grasp");
        assert_eq!(f.kind, FailureKind::Unreachable);
        assert_eq!(f.to_string(), format!("grasp: {plan}"));
        let ik = Failure::from(PlanError::Ik("singular".into()));
        assert_eq!(ik.to_string(), "IK: singular");
        assert_eq!(FailureKind::Aborted.class(), "other");
    }
}
