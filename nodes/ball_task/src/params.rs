//! The task's parameters, read from `params/ball_task.yaml` and checked when loaded.
//!
//! The ball and its stand are not here: they are the plant's (`params/plant.yaml`), read
//! with [`crate::BallOnStand::from_plant_yaml`].

use pneumarm_param::{declare, Range};
use serde::Deserialize;

pub use pneumarm_param::CheckError;

/// The parameter file shipped with pneumarm, `params/ball_task.yaml`.
pub const DEFAULT_YAML: &str = include_str!("../../../params/ball_task.yaml");

/// The paper's structure as overrides of the `ball_task` node's parameters
/// (`--ros-args -p NAME:=VALUE`, the value as YAML): the task's one addition to the paper
/// switched off. `pneumarm_launch --paper-structure` passes exactly these;
/// [`TaskParams::paper_structure`] does the same to loaded parameters (a test checks that the
/// two agree).
///
/// - `load_feedforward.share` 0: no carried-load announcement. `ImpedanceReference.load_wrench`
///   stays zero throughout, so there is no load take-on in GRASP's hold before the lift and no
///   give-off after LOWER (DERIVATION.md 9.5); `ramp_s` then has no effect.
///
/// The trajectory itself (minimum-jerk moves, the timeline, the 90 N grip ramps, the set-down
/// onto the pins) is the task, not an addition: the paper's Fig. 8 is lost and its text gives
/// only the shape and the times.
pub const PAPER_STRUCTURE_OVERRIDES: &[(&str, &str)] = &[("load_feedforward.share", "0.0")];

/// The top-level keys of the file that belong to the node, not to the task core.
pub const SHELL_KEYS: &[&str] = &["control_period_s", "done_hold_s", "plant_params_file"];

/// Errors from reading the parameters.
#[derive(Debug, thiserror::Error)]
pub enum ParamError {
    /// The YAML did not parse into the expected keys and types.
    #[error("ball_task parameters: {0}")]
    Yaml(#[from] serde_norway::Error),
    /// A value out of its declared range, or inconsistent with others: the parameter's name
    /// and the values involved.
    #[error("ball_task parameter {0}")]
    Invalid(#[from] CheckError),
}

/// A duration that may be zero (a hold that can be left out), s.
const HOLD: Range = Range::closed(0.0, 600.0);
/// A duration of a move or ramp: positive, so that the min-jerk segment has finite rates, s.
const MOVE: Range = Range::open_closed(0.0, 600.0);

declare! {
    /// APPROACH: from the start poses to the pre-grasp poses.
    #[derive(Debug, Clone, PartialEq, Deserialize)]
    #[serde(deny_unknown_fields)]
    pub struct Approach in "approach" {
        /// Hold at the start pose first, while the controllers settle.
        hold_s: f64 = 2.0, "s", HOLD, read_only;
        /// The move from the start pose to the pre-grasp pose (orientation slerped to the
        /// task's).
        move_s: f64 = 8.0, "s", MOVE, read_only;
    }
}

declare! {
    /// GRASP: close in to the ball's surface, then ramp the grip force up.
    #[derive(Debug, Clone, PartialEq, Deserialize)]
    #[serde(deny_unknown_fields)]
    pub struct Grasp in "grasp" {
        /// From the pre-grasp pose to the ball's surface.
        close_s: f64 = 6.0, "s", MOVE, read_only;
        /// The grip force from 0 to `grip_force_n`.
        force_ramp_s: f64 = 5.0, "s", MOVE, read_only;
        /// Hold with the full grip before lifting (the load feedforward is taken on in it).
        hold_s: f64 = 3.0, "s", HOLD, read_only;
    }
}

declare! {
    /// LIFT: the ball carried up and down through heights above its stand, each reached by a
    /// move and then held.
    #[derive(Debug, Clone, PartialEq, Deserialize)]
    #[serde(deny_unknown_fields)]
    pub struct Lift in "lift" {
        /// Heights of the hands above their grasp poses, in order (1 to 20).
        heights_m: [f64] = [0.12, 0.04, 0.12], "m", Range::open_closed(0.0, 0.4), read_only;
        /// Duration of the move to each height (one per height).
        move_s: [f64] = [10.0, 8.0, 8.0], "s", MOVE, read_only;
        /// Hold at each height (one per height).
        hold_s: [f64] = [4.0, 3.0, 5.0], "s", HOLD, read_only;
    }
}

declare! {
    /// LOWER: back down onto the stand.
    #[derive(Debug, Clone, PartialEq, Deserialize)]
    #[serde(deny_unknown_fields)]
    pub struct Lower in "lower" {
        /// The move down to the grasp poses.
        move_s: f64 = 12.0, "s", MOVE, read_only;
        /// Hold with the ball back on its stand, still gripped.
        hold_s: f64 = 6.0, "s", HOLD, read_only;
        /// How far below the grasp height the hands go down: the stand stops the ball, so the
        /// hands' z impedance unloads the weight they carried onto the pins before the
        /// release.
        set_down_m: f64 = 0.003, "m", Range::closed(0.0, 0.02), read_only;
    }
}

declare! {
    /// RELEASE: the grip force ramped to zero, then the hands opened to the pre-grasp poses.
    #[derive(Debug, Clone, PartialEq, Deserialize)]
    #[serde(deny_unknown_fields)]
    pub struct Release in "release" {
        /// The grip force from `grip_force_n` to 0.
        force_ramp_s: f64 = 5.0, "s", MOVE, read_only;
        /// From the ball's surface to the pre-grasp poses.
        open_s: f64 = 3.0, "s", MOVE, read_only;
    }
}

declare! {
    /// RETRACT: back to where the hands started (or stay at the pre-grasp poses).
    #[derive(Debug, Clone, PartialEq, Deserialize)]
    #[serde(deny_unknown_fields)]
    pub struct Retract in "retract" {
        /// The move.
        move_s: f64 = 4.0, "s", MOVE, read_only;
        /// true: back to the measured start poses; false: stay at the pre-grasp poses.
        to_start: bool = true, "", Range::Any, read_only;
    }
}

declare! {
    /// The ball's weight fed forward to the joints while it is carried (not in the paper).
    #[derive(Debug, Clone, PartialEq, Deserialize)]
    #[serde(deny_unknown_fields)]
    pub struct LoadFeedforward in "load_feedforward" {
        /// The share of the ball's weight each hand is expected to carry (0: none; 0.5: half
        /// each).
        share: f64 = 0.5, "", Range::closed(0.0, 1.0), read_only;
        /// Taking the load on in GRASP's hold (ending `settle_s` before the lift starts) and
        /// giving it off once the ball is back on its stand. `ramp_s + settle_s` is at most
        /// `grasp.hold_s`.
        ramp_s: f64 = 2.0, "s", MOVE, read_only;
        /// The load is fully taken on this long before the lift starts: the joints break
        /// loose from their seals' static friction, and settle, before the lift adds its own
        /// motion.
        settle_s: f64 = 1.0, "s", Range::at_least(0.0), read_only;
    }
}

declare! {
    /// Every parameter of the task core, declared once: ranges, descriptions and read-only
    /// flags (the node changes nothing online) are those the node's `describe_parameters`
    /// gives and docs/PARAMETERS.md lists; the defaults are those of `params/ball_task.yaml`
    /// (a test checks the two agree).
    #[derive(Debug, Clone, PartialEq, Deserialize)]
    #[serde(deny_unknown_fields)]
    pub struct TaskParams {
        /// Gap between each pad and the ball's surface at the pre-grasp poses.
        pre_grasp_clearance_m: f64 = 0.05, "m", Range::open_closed(0.005, 0.3), read_only;
        /// How far inside the ball's surface each pad's reference goes at grasp (0: the pad
        /// reference on the surface; the grip comes from the reference force).
        grasp_squeeze_m: f64 = 0.0, "m", Range::closed(0.0, 0.02), read_only;
        /// |F*_y| of each hand while it holds the ball (the paper's 90 N).
        grip_force_n: f64 = 90.0, "N", Range::closed(0.0, 300.0), read_only;
        /// The left hand's tool x axis in base_link (any vector not (nearly) along y; its
        /// part normal to y is used). The tool z axis is −y (the pad faces the ball); the
        /// right hand is the mirror image in the XZ plane.
        left_tool_x_axis: [f64; 3] = [1.0, 0.0, 0.0], "", Range::finite(), read_only;
        /// APPROACH.
        approach: Approach, section;
        /// GRASP.
        grasp: Grasp, section;
        /// LIFT.
        lift: Lift, section;
        /// LOWER.
        lower: Lower, section;
        /// RELEASE.
        release: Release, section;
        /// RETRACT.
        retract: Retract, section;
        /// The load feedforward.
        load_feedforward: LoadFeedforward, section;
    }
}

declare! {
    /// The `ball_task` node's own parameters (the node's, not the task core's), declared as
    /// the core's are; their names are [`SHELL_KEYS`]. A missing one takes its declared
    /// default.
    #[derive(Debug, Clone, PartialEq, Deserialize)]
    #[serde(deny_unknown_fields, default)]
    pub struct NodeParams {
        /// Real time: the timer's period (the paper's 10 ms).
        control_period_s: f64 = 0.01, "s", Range::open_closed(0.0, 1.0), read_only;
        /// After DONE, keep publishing the final reference this long, then exit.
        done_hold_s: f64 = 1.0, "s", HOLD, read_only;
        /// The plant's parameter file with the ball and its stand ("": the built-in copy of
        /// params/plant.yaml).
        plant_params_file: String = "", "", Range::Any, read_only;
    }
}

impl Default for NodeParams {
    fn default() -> Self {
        Self::declared_defaults()
    }
}

#[derive(Deserialize)]
struct File {
    #[serde(rename = "/**")]
    all: Section,
}

#[derive(Deserialize)]
struct Section {
    #[serde(rename = "ros__parameters")]
    params: serde_norway::Mapping,
}

impl TaskParams {
    /// The task's parameters of a whole ROS 2 parameter file (`/**: ros__parameters: ...`);
    /// the node's own keys ([`SHELL_KEYS`]) are skipped.
    pub fn from_yaml(yaml: &str) -> Result<Self, ParamError> {
        let file: File = serde_norway::from_str(yaml)?;
        let mut m = file.all.params;
        m.retain(|k, _| k.as_str().is_none_or(|k| !SHELL_KEYS.contains(&k)));
        let p: TaskParams = serde_norway::from_value(serde_norway::Value::Mapping(m))?;
        Ok(p.validated()?)
    }

    /// The shipped `params/ball_task.yaml`.
    pub fn shipped() -> Self {
        Self::from_yaml(DEFAULT_YAML).expect("params/ball_task.yaml is valid (a test checks it)")
    }

    /// The same task with the addition of ours off, the paper's structure
    /// ([`PAPER_STRUCTURE_OVERRIDES`]): no load feedforward, `load_wrench` zero throughout.
    /// E.g. `TaskParams::shipped().paper_structure()`.
    pub fn paper_structure(mut self) -> Self {
        self.load_feedforward.share = 0.0;
        self
    }

    /// Whether the addition of ours is off (see [`TaskParams::paper_structure`]).
    pub fn is_paper_structure(&self) -> bool {
        self.load_feedforward.share == 0.0
    }

    /// Checks every value against its declared range, then the rules across values: the
    /// tool axis not (nearly) along y, 1 to 20 lift heights with one move and one hold each,
    /// the load taken on within GRASP's hold.
    pub fn validated(self) -> Result<Self, CheckError> {
        self.check_ranges()?;
        let x = self.left_tool_x_axis;
        let normal = (x[0] * x[0] + x[2] * x[2]).sqrt();
        let norm = (x[0] * x[0] + x[1] * x[1] + x[2] * x[2]).sqrt();
        if !(normal > 0.1 * norm && normal > 1e-6) {
            return Err(CheckError::Inconsistent {
                name: "left_tool_x_axis".to_string(),
                values: x.to_vec(),
                rule: "must not be (nearly) along y",
            });
        }
        let l = &self.lift;
        let count = |name: &str, got: usize, min: usize, max: usize| {
            if (min..=max).contains(&got) {
                Ok(())
            } else {
                Err(CheckError::WrongCount {
                    name: name.to_string(),
                    count: got,
                    min,
                    max,
                })
            }
        };
        let n = l.heights_m.len();
        count("lift.heights_m", n, 1, 20)?;
        count("lift.move_s", l.move_s.len(), n, n)?;
        count("lift.hold_s", l.hold_s.len(), n, n)?;
        let f = &self.load_feedforward;
        if f.ramp_s + f.settle_s > self.grasp.hold_s {
            return Err(CheckError::Inconsistent {
                name: "load_feedforward.ramp_s".to_string(),
                values: vec![f.ramp_s, f.settle_s, self.grasp.hold_s],
                rule: "ramp_s + settle_s must not be longer than grasp.hold_s (the load is \
                       taken on in GRASP's hold, before the lift)",
            });
        }
        Ok(self)
    }
}

#[cfg(test)]
mod paper_structure_tests {
    use super::*;
    use pneumarm_node::{NodeIdentity, Parameters, RosArgs};
    use serde_norway::{Mapping, Value};

    /// The shipped file, then `files`, then `overrides` as the node applies
    /// `-p NAME:=VALUE`, read back as the node reads it.
    fn shipped_with(files: &[&str], overrides: &[(&str, &str)]) -> TaskParams {
        let mut args = vec!["--ros-args".to_string()];
        for f in files {
            args.push("--params-file".into());
            args.push(f.to_string());
        }
        for (name, value) in overrides {
            args.push("-p".into());
            args.push(format!("{name}:={value}"));
        }
        let args = RosArgs::parse(args).unwrap();
        let node = NodeIdentity::new("ball_task", "/").unwrap();
        let p = Parameters::load_with_defaults(&node, &args, "built-in", DEFAULT_YAML).unwrap();
        let mut section = Mapping::new();
        section.insert("ros__parameters".into(), Value::Mapping(p.values().clone()));
        let mut file = Mapping::new();
        file.insert("/**".into(), Value::Mapping(section));
        TaskParams::from_yaml(&serde_norway::to_string(&file).unwrap()).unwrap()
    }

    #[test]
    fn paper_structure_turns_the_load_feedforward_off_and_matches_the_launchers_overrides() {
        let shipped = TaskParams::shipped();
        assert!(shipped.load_feedforward.share > 0.0);
        assert!(!shipped.is_paper_structure());
        let paper = shipped.clone().paper_structure();
        assert_eq!(paper.load_feedforward.share, 0.0);
        assert!(paper.is_paper_structure());
        // Only the load feedforward changes: the timeline and the grip are the task's.
        let mut back = paper.clone();
        back.load_feedforward = shipped.load_feedforward.clone();
        assert_eq!(back, shipped);
        // The node given the launcher's overrides runs the same task, also on top of the
        // shortened task's file, which sets the share again.
        assert_eq!(shipped_with(&[], PAPER_STRUCTURE_OVERRIDES), paper);
        let short = concat!(
            env!("CARGO_MANIFEST_DIR"),
            "/../../params/ball_task_short.yaml"
        );
        let short_ours = shipped_with(&[short], &[]);
        assert!(short_ours.load_feedforward.share > 0.0);
        assert_eq!(
            shipped_with(&[short], PAPER_STRUCTURE_OVERRIDES),
            short_ours.paper_structure()
        );
    }
}
