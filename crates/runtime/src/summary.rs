//! The run summary (`wbhold run --summary FILE.json`); its schema is documented in the README.
use serde::Serialize;
pub use wbhold_behavior::StepResult;

/// Final pose of a task object (world frame; quaternion w, x, y, z).
#[derive(Debug, Clone, PartialEq, Serialize)]
pub struct ObjectPose {
    pub name: String,
    pub pos: [f64; 3],
    pub quat: [f64; 4],
}

/// Everything `wbhold run` reports.
#[derive(Debug, Clone, PartialEq, Serialize)]
pub struct Summary {
    pub task: String,
    pub task_file: String,
    pub seed: u64,
    pub sim_time_s: f64,
    pub wall_time_s: f64,
    pub real_time_factor: f64,
    /// Wall-clock seconds of `wall_time_s` spent inside MuJoCo's step (the physics).
    pub physics_wall_s: f64,
    /// Wall-clock seconds of `wall_time_s` before the first tick: the scene built (or its
    /// compiled model loaded from the cache), the policies loaded, the log opened.
    pub startup_wall_s: f64,
    /// `compiled`, `cache` (the compiled model loaded from wbhold's cache) or
    /// `compiled, not cached: <why>`.
    pub model: String,
    /// Pelvis below 0.5 m or tilted over 45°.
    pub fell: bool,
    pub success: bool,
    /// `completed`, `step failed`, `fell`, `interrupted`, `unstable: <why>` or `log failed`.
    pub stop_reason: String,
    pub steps: Vec<StepResult>,
    /// The task's `[[success]]` criteria on the final state (all must hold for `success`).
    pub criteria: Vec<wbhold_behavior::CriterionResult>,
    /// Objects the robot holds at the end.
    pub held: Vec<wbhold_behavior::Held>,
    pub objects: Vec<ObjectPose>,
    pub pelvis_start: [f64; 3],
    pub pelvis_end: [f64; 3],
    /// Largest horizontal pelvis displacement from where it was at t = 1 s.
    pub max_pelvis_drift_m: f64,
    pub mcap: String,
    pub mcap_messages: u64,
    /// Why the log could not be written, when it could not (the run stopped there).
    #[serde(skip_serializing_if = "Option::is_none")]
    pub log_error: Option<String>,
}

impl Summary {
    /// The fields that differ between two runs of the same task and seed.
    /// (`model` differs when one of them found the compiled model in the cache.)
    pub const WALL_CLOCK_FIELDS: [&str; 6] = [
        "wall_time_s",
        "real_time_factor",
        "physics_wall_s",
        "startup_wall_s",
        "model",
        "mcap",
    ];

    /// The summary without wall-clock fields, for comparing two runs.
    pub fn simulated(&self) -> serde_json::Value {
        let mut v = serde_json::to_value(self).unwrap_or_default();
        if let Some(o) = v.as_object_mut() {
            for k in Summary::WALL_CLOCK_FIELDS {
                o.remove(k);
            }
        }
        v
    }

    /// One screen of text for the terminal.
    pub fn render(&self) -> String {
        let mut s = String::new();
        let verdict = if self.success { "SUCCESS" } else { "FAILED" };
        s += &format!(
            "{verdict}: task `{}` (seed {}) — {}\n",
            self.task, self.seed, self.stop_reason
        );
        s += &format!(
            "  sim {:.2} s in {:.2} s wall: {:.1}× real time (MuJoCo's step: {:.2} s of it, {:.0} %)\n",
            self.sim_time_s,
            self.wall_time_s,
            self.real_time_factor,
            self.physics_wall_s,
            100.0 * self.physics_wall_s / self.wall_time_s.max(1e-9)
        );
        s += &format!(
            "  start-up {:.2} s (model: {})\n",
            self.startup_wall_s, self.model
        );
        s += &format!(
            "  fell: {}   pelvis: up to {:.3} m from where it stood at 1 s, ends at z {:.3} m\n",
            self.fell, self.max_pelvis_drift_m, self.pelvis_end[2]
        );
        for st in &self.steps {
            let end = st
                .end_s
                .map(|e| format!("{e:.2}"))
                .unwrap_or_else(|| "-".into());
            let mark = if st.ok { "ok " } else { "ERR" };
            s += &format!(
                "  [{mark}] step {} {:<10} {:.2} → {} s {}\n",
                st.index, st.kind, st.start_s, end, st.message
            );
        }
        for c in &self.criteria {
            let mark = if c.ok { "ok " } else { "ERR" };
            s += &format!(
                "  [{mark}] success: {} `{}` — {}\n",
                c.kind, c.object, c.detail
            );
        }
        for h in &self.held {
            s += &format!("  holding {}\n", h.describe());
        }
        for o in &self.objects {
            s += &format!(
                "  object {:<12} at ({:.3}, {:.3}, {:.3})\n",
                o.name, o.pos[0], o.pos[1], o.pos[2]
            );
        }
        match &self.log_error {
            None => s += &format!("  log: {} ({} messages)\n", self.mcap, self.mcap_messages),
            Some(why) => {
                s += &format!(
                    "  log: {} stopped: {why}\n  log: `wbhold log recover {} OUT.mcap` keeps \
                     what was written before the failure\n",
                    self.mcap, self.mcap
                )
            }
        }
        s
    }
}
