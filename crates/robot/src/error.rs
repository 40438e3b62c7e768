//! Errors of building and ticking the robot.
use wbhold_control::ControlError;
use wbhold_kin::IkError;
use wbhold_policy::PolicyError;
use wbhold_sim::SimError;

#[derive(Debug, thiserror::Error)]
pub enum RobotError {
    #[error(transparent)]
    Sim(#[from] SimError),
    #[error(transparent)]
    Control(#[from] ControlError),
    #[error(transparent)]
    Policy(#[from] PolicyError),
    /// An IK problem could not be set up (a joint or site the model lacks).
    #[error("{what}: {source}")]
    Ik {
        what: String,
        #[source]
        source: IkError,
    },
    /// A joint a driver moves is not one of the upper-body controller's.
    #[error("{joint} is not an upper-body controller joint")]
    NotControlled { joint: String },
}

impl RobotError {
    pub(crate) fn ik(what: &str, source: IkError) -> RobotError {
        RobotError::Ik {
            what: what.into(),
            source,
        }
    }
}
