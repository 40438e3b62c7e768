//! The regularised IK every caller in wbhold solves: one task (a frame to reach) plus a posture
//! task (stay near a reference posture) and a damping task (small steps), under limits.
use crate::{
    Configuration, ConvergeOptions, ConvergeReport, DampingTask, IkError, IkSolver, Limit,
    PostureTask, Task,
};

/// The fixed parts of a regularised IK problem: the solver and the two regularising tasks.
#[derive(Debug, Clone)]
pub struct IkStack {
    pub solver: IkSolver,
    pub posture: PostureTask,
    pub damping: DampingTask,
}

impl IkStack {
    /// A stack for `cfg`'s IK joints: the posture task with `posture_cost` (its target starts
    /// at `cfg`'s posture), the damping task with weight `damping`.
    pub fn new(cfg: &Configuration, posture_cost: f64, damping: f64) -> Result<IkStack, IkError> {
        Ok(IkStack {
            solver: IkSolver::new(cfg),
            posture: PostureTask::new(cfg).with_cost(posture_cost)?,
            damping: DampingTask::new(cfg, damping)?,
        })
    }

    /// Converges `task` regularised by the posture and damping tasks.
    pub fn converge(
        &mut self,
        cfg: &mut Configuration,
        task: &mut dyn Task,
        limits: &[&dyn Limit],
        opts: &ConvergeOptions,
    ) -> Result<ConvergeReport, IkError> {
        self.solver.converge(
            cfg,
            &mut [task, &mut self.posture, &mut self.damping],
            limits,
            opts,
        )
    }

    /// Converges `task` regularised by the posture task alone.
    pub fn converge_undamped(
        &mut self,
        cfg: &mut Configuration,
        task: &mut dyn Task,
        limits: &[&dyn Limit],
        opts: &ConvergeOptions,
    ) -> Result<ConvergeReport, IkError> {
        self.solver
            .converge(cfg, &mut [task, &mut self.posture], limits, opts)
    }
}
