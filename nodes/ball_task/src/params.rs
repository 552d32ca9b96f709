//! The task's parameters, read from `params/ball_task.yaml` and checked when loaded.
//!
//! The ball and its stand are not here: they are the plant's (`params/plant.yaml`), read
//! with [`crate::BallOnStand::from_plant_yaml`].

use serde::Deserialize;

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
    Yaml(#[from] serde_yaml::Error),
    /// A value is out of range.
    #[error("ball_task parameter `{key}` = {value}: {reason}")]
    Invalid {
        /// The dotted key.
        key: String,
        /// The value, printed.
        value: String,
        /// Why it is refused.
        reason: &'static str,
    },
}

/// APPROACH: from the start poses to the pre-grasp poses.
#[derive(Debug, Clone, PartialEq, Deserialize)]
#[serde(deny_unknown_fields)]
pub struct Approach {
    /// Hold at the start pose first, s.
    pub hold_s: f64,
    /// The move to the pre-grasp pose, s.
    pub move_s: f64,
}

/// GRASP: close in to the ball's surface, then ramp the grip force up.
#[derive(Debug, Clone, PartialEq, Deserialize)]
#[serde(deny_unknown_fields)]
pub struct Grasp {
    /// From the pre-grasp pose to the ball's surface, s.
    pub close_s: f64,
    /// The grip force from 0 to `grip_force_n`, s.
    pub force_ramp_s: f64,
    /// Hold with the full grip before lifting, s.
    pub hold_s: f64,
}

/// LIFT: the ball carried up and down through heights above its stand, each reached by a
/// move and then held.
#[derive(Debug, Clone, PartialEq, Deserialize)]
#[serde(deny_unknown_fields)]
pub struct Lift {
    /// Heights of the hands above their grasp poses, m, in order.
    pub heights_m: Vec<f64>,
    /// Duration of the move to each height, s.
    pub move_s: Vec<f64>,
    /// Hold at each height, s.
    pub hold_s: Vec<f64>,
}

/// LOWER: back down onto the stand.
#[derive(Debug, Clone, PartialEq, Deserialize)]
#[serde(deny_unknown_fields)]
pub struct Lower {
    /// The move down to the grasp poses, s.
    pub move_s: f64,
    /// Hold with the ball back on its stand, still gripped, s.
    pub hold_s: f64,
    /// How far below the grasp height the hands go down, m: the stand stops the ball, so the
    /// hands' z impedance unloads the weight they carried onto the pins before the release.
    pub set_down_m: f64,
}

/// RELEASE: the grip force ramped to zero, then the hands opened to the pre-grasp poses.
#[derive(Debug, Clone, PartialEq, Deserialize)]
#[serde(deny_unknown_fields)]
pub struct Release {
    /// The grip force from `grip_force_n` to 0, s.
    pub force_ramp_s: f64,
    /// From the ball's surface to the pre-grasp poses, s.
    pub open_s: f64,
}

/// RETRACT: back to where the hands started (or stay at the pre-grasp poses).
#[derive(Debug, Clone, PartialEq, Deserialize)]
#[serde(deny_unknown_fields)]
pub struct Retract {
    /// The move, s.
    pub move_s: f64,
    /// true: back to the measured start poses; false: stay at the pre-grasp poses.
    pub to_start: bool,
}

/// The ball's weight fed forward to the joints while it is carried (not in the paper).
#[derive(Debug, Clone, PartialEq, Deserialize)]
#[serde(deny_unknown_fields)]
pub struct LoadFeedforward {
    /// The share of the ball's weight each hand is expected to carry, 0..=1 (0: none; 0.5:
    /// half each).
    pub share: f64,
    /// Taking the load on in GRASP's hold (ending `settle_s` before the lift starts) and
    /// giving it off once the ball is back on its stand, s.
    pub ramp_s: f64,
    /// The load is fully taken on this long before the lift starts, s: the joints break
    /// loose from their seals' static friction, and settle, before the lift adds its own
    /// motion. `ramp_s + settle_s` is at most `grasp.hold_s`.
    pub settle_s: f64,
}

/// Every parameter of the task core.
#[derive(Debug, Clone, PartialEq, Deserialize)]
#[serde(deny_unknown_fields)]
pub struct TaskParams {
    /// Gap between each pad and the ball's surface at the pre-grasp poses, m.
    pub pre_grasp_clearance_m: f64,
    /// How far inside the ball's surface each pad's reference goes at grasp, m (0: the pad
    /// reference on the surface; the grip comes from the reference force).
    pub grasp_squeeze_m: f64,
    /// |F*_y| of each hand while it holds the ball, N (the paper's 90 N).
    pub grip_force_n: f64,
    /// The left hand's tool x axis in base_link (any vector not along y; its part normal to
    /// y is used). The tool z axis is −y (the pad faces the ball); the right hand is the
    /// mirror image in the XZ plane.
    pub left_tool_x_axis: [f64; 3],
    /// APPROACH.
    pub approach: Approach,
    /// GRASP.
    pub grasp: Grasp,
    /// LIFT.
    pub lift: Lift,
    /// LOWER.
    pub lower: Lower,
    /// RELEASE.
    pub release: Release,
    /// RETRACT.
    pub retract: Retract,
    /// The load feedforward.
    pub load_feedforward: LoadFeedforward,
}

#[derive(Deserialize)]
struct File {
    #[serde(rename = "/**")]
    all: Section,
}

#[derive(Deserialize)]
struct Section {
    #[serde(rename = "ros__parameters")]
    params: serde_yaml::Mapping,
}

fn check(
    ok: bool,
    key: &str,
    value: impl std::fmt::Debug,
    reason: &'static str,
) -> Result<(), ParamError> {
    if ok {
        Ok(())
    } else {
        Err(ParamError::Invalid {
            key: key.to_string(),
            value: format!("{value:?}"),
            reason,
        })
    }
}

/// A duration that may be zero (a hold that can be left out).
fn hold(v: f64) -> bool {
    v.is_finite() && (0.0..=600.0).contains(&v)
}

/// A duration of a move or ramp: positive, so that the min-jerk segment has finite rates.
fn moving(v: f64) -> bool {
    v.is_finite() && v > 0.0 && v <= 600.0
}

impl TaskParams {
    /// The task's parameters of a whole ROS 2 parameter file (`/**: ros__parameters: ...`);
    /// the node's own keys ([`SHELL_KEYS`]) are skipped.
    pub fn from_yaml(yaml: &str) -> Result<Self, ParamError> {
        let file: File = serde_yaml::from_str(yaml)?;
        let mut m = file.all.params;
        m.retain(|k, _| k.as_str().is_none_or(|k| !SHELL_KEYS.contains(&k)));
        let p: TaskParams = serde_yaml::from_value(serde_yaml::Value::Mapping(m))?;
        p.validated()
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

    /// Checks every value's range.
    pub fn validated(self) -> Result<Self, ParamError> {
        let p = &self;
        check(
            p.pre_grasp_clearance_m.is_finite() && p.pre_grasp_clearance_m > 0.005,
            "pre_grasp_clearance_m",
            p.pre_grasp_clearance_m,
            "must be more than 0.005 m",
        )?;
        check(
            p.pre_grasp_clearance_m <= 0.3,
            "pre_grasp_clearance_m",
            p.pre_grasp_clearance_m,
            "must be at most 0.3 m",
        )?;
        check(
            p.grasp_squeeze_m.is_finite() && (0.0..=0.02).contains(&p.grasp_squeeze_m),
            "grasp_squeeze_m",
            p.grasp_squeeze_m,
            "must be in [0, 0.02] m",
        )?;
        check(
            p.grip_force_n.is_finite() && p.grip_force_n >= 0.0 && p.grip_force_n <= 300.0,
            "grip_force_n",
            p.grip_force_n,
            "must be in [0, 300] N",
        )?;
        let x = p.left_tool_x_axis;
        let normal = (x[0] * x[0] + x[2] * x[2]).sqrt();
        let norm = (x[0] * x[0] + x[1] * x[1] + x[2] * x[2]).sqrt();
        check(
            x.iter().all(|v| v.is_finite()) && normal > 0.1 * norm && normal > 1e-6,
            "left_tool_x_axis",
            x,
            "must be finite and not (nearly) along y",
        )?;
        check(
            hold(p.approach.hold_s),
            "approach.hold_s",
            p.approach.hold_s,
            "must be in [0, 600] s",
        )?;
        check(
            moving(p.approach.move_s),
            "approach.move_s",
            p.approach.move_s,
            "must be in (0, 600] s",
        )?;
        check(
            moving(p.grasp.close_s),
            "grasp.close_s",
            p.grasp.close_s,
            "must be in (0, 600] s",
        )?;
        check(
            moving(p.grasp.force_ramp_s),
            "grasp.force_ramp_s",
            p.grasp.force_ramp_s,
            "must be in (0, 600] s",
        )?;
        check(
            hold(p.grasp.hold_s),
            "grasp.hold_s",
            p.grasp.hold_s,
            "must be in [0, 600] s",
        )?;
        check(
            p.load_feedforward.share.is_finite() && (0.0..=1.0).contains(&p.load_feedforward.share),
            "load_feedforward.share",
            p.load_feedforward.share,
            "must be in [0, 1]",
        )?;
        check(
            moving(p.load_feedforward.ramp_s)
                && p.load_feedforward.settle_s.is_finite()
                && p.load_feedforward.settle_s >= 0.0
                && p.load_feedforward.ramp_s + p.load_feedforward.settle_s <= p.grasp.hold_s,
            "load_feedforward.ramp_s",
            p.load_feedforward.ramp_s,
            "must be in (0, 600] s, with settle_s >= 0 and ramp_s + settle_s not longer than \
             grasp.hold_s (the load is taken on in GRASP's hold, before the lift)",
        )?;
        let l = &p.lift;
        check(
            !l.heights_m.is_empty() && l.heights_m.len() <= 20,
            "lift.heights_m",
            &l.heights_m,
            "must list 1 to 20 heights",
        )?;
        check(
            l.heights_m
                .iter()
                .all(|h| h.is_finite() && *h > 0.0 && *h <= 0.4),
            "lift.heights_m",
            &l.heights_m,
            "each must be in (0, 0.4] m",
        )?;
        check(
            l.move_s.len() == l.heights_m.len(),
            "lift.move_s",
            &l.move_s,
            "must have one duration per height",
        )?;
        check(
            l.move_s.iter().all(|v| moving(*v)),
            "lift.move_s",
            &l.move_s,
            "each must be in (0, 600] s",
        )?;
        check(
            l.hold_s.len() == l.heights_m.len(),
            "lift.hold_s",
            &l.hold_s,
            "must have one duration per height",
        )?;
        check(
            l.hold_s.iter().all(|v| hold(*v)),
            "lift.hold_s",
            &l.hold_s,
            "each must be in [0, 600] s",
        )?;
        check(
            moving(p.lower.move_s),
            "lower.move_s",
            p.lower.move_s,
            "must be in (0, 600] s",
        )?;
        check(
            hold(p.lower.hold_s),
            "lower.hold_s",
            p.lower.hold_s,
            "must be in [0, 600] s",
        )?;
        check(
            (0.0..=0.02).contains(&p.lower.set_down_m),
            "lower.set_down_m",
            p.lower.set_down_m,
            "must be in [0, 0.02] m",
        )?;
        check(
            moving(p.release.force_ramp_s),
            "release.force_ramp_s",
            p.release.force_ramp_s,
            "must be in (0, 600] s",
        )?;
        check(
            moving(p.release.open_s),
            "release.open_s",
            p.release.open_s,
            "must be in (0, 600] s",
        )?;
        check(
            moving(p.retract.move_s),
            "retract.move_s",
            p.retract.move_s,
            "must be in (0, 600] s",
        )?;
        Ok(self)
    }
}

#[cfg(test)]
mod paper_structure_tests {
    use super::*;
    use pneumarm_node::{NodeIdentity, Parameters, RosArgs};
    use serde_yaml::{Mapping, Value};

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
        TaskParams::from_yaml(&serde_yaml::to_string(&file).unwrap()).unwrap()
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
