//! The commands each walking policy was trained on, read from its shipped manifest's
//! `[commands]` table (`policies/<name>.toml`, the file `wbhold-policy` loads): the parser
//! refuses a walk, turn or base height outside them, so a task never asks a policy for what
//! it cannot follow.
use std::collections::BTreeMap;
use std::sync::OnceLock;

use serde::Deserialize;

use crate::PolicyName;

const HOMIE_TOML: &str = include_str!("../../../policies/homie.toml");
const AMO_TOML: &str = include_str!("../../../policies/amo.toml");

/// The trained range of each command a policy takes (`None`: it does not take it).
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct CommandLimits {
    /// Forward velocity (m/s).
    pub vx: [f64; 2],
    /// Lateral velocity (m/s).
    pub vy: [f64; 2],
    /// Yaw rate (rad/s); AMO takes a heading instead.
    pub yaw_rate: Option<[f64; 2]>,
    /// Base height (m).
    pub height: Option<[f64; 2]>,
}

#[derive(Deserialize)]
struct ManifestCommands {
    commands: BTreeMap<String, Range>,
}

#[derive(Deserialize)]
struct Range {
    range: [f64; 2],
}

/// Reads the `[commands]` ranges of a manifest's text; `None` if it has no vx or vy.
fn read(src: &str) -> Option<CommandLimits> {
    let m: ManifestCommands = toml::from_str(src).ok()?;
    let get = |name: &str| m.commands.get(name).map(|c| c.range);
    Some(CommandLimits {
        vx: get("vx")?,
        vy: get("vy")?,
        yaw_rate: get("yaw_rate"),
        height: get("height"),
    })
}

/// No command at all: what a manifest that fails to read allows (its own tests fail first).
const NONE: CommandLimits = CommandLimits {
    vx: [0.0, 0.0],
    vy: [0.0, 0.0],
    yaw_rate: None,
    height: None,
};

impl PolicyName {
    /// The commands this policy was trained on, from its shipped manifest.
    pub fn command_limits(self) -> CommandLimits {
        static HOMIE: OnceLock<CommandLimits> = OnceLock::new();
        static AMO: OnceLock<CommandLimits> = OnceLock::new();
        let (cell, src) = match self {
            PolicyName::Homie => (&HOMIE, HOMIE_TOML),
            PolicyName::Amo => (&AMO, AMO_TOML),
        };
        *cell.get_or_init(|| read(src).unwrap_or(NONE))
    }

    /// Where its trained ranges are written: `policies/<name>.toml [commands]`.
    pub fn commands_table(self) -> String {
        format!("policies/{}.toml [commands]", self.as_str())
    }

    /// The policy's name as users read it.
    pub fn display_name(self) -> &'static str {
        match self {
            PolicyName::Homie => "HOMIE",
            PolicyName::Amo => "AMO",
        }
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn the_shipped_manifests_give_their_ranges() {
        let h = PolicyName::Homie.command_limits();
        assert_eq!(h.vx, [-0.8, 1.2]);
        assert_eq!(h.vy, [-0.5, 0.5]);
        assert_eq!(h.yaw_rate, Some([-0.8, 0.8]));
        assert_eq!(h.height, Some([0.24, 0.74]));
        let a = PolicyName::Amo.command_limits();
        assert_eq!(a.vx, [-0.5, 0.5]);
        assert_eq!(a.yaw_rate, None, "AMO takes a heading");
        assert!(read("[commands]\nvy = { range = [0, 1] }\n").is_none());
    }
}
