//! The robot's frames as TF wants them, the way robot_state_publisher publishes a URDF: one
//! transform per joint, parent link → child link. Fixed joints never move, so they go out
//! once on `/tf_static` (latched); the moving joints go on `/tf` at every state.
//!
//! Built from the URDF alone (not from the arm model), so that what RViz and tf2 see follows
//! the same description every ROS tool reads from `/robot_description`; a test checks that
//! the chains it gives end where the arm model's forward kinematics puts every frame.

use nalgebra::{IsometryMatrix3, Rotation3, Translation3, Unit, Vector3};

use crate::PlantError;

/// One joint's transform, parent link → child link.
#[derive(Debug, Clone, PartialEq)]
pub struct JointTransform<'a> {
    /// The parent link (TF's `header.frame_id`).
    pub parent: &'a str,
    /// The child link (TF's `child_frame_id`).
    pub child: &'a str,
    /// The child's pose in the parent.
    pub pose: IsometryMatrix3<f64>,
}

#[derive(Debug, Clone)]
enum Motion {
    Fixed,
    /// Rotation about the unit axis (child frame) by the position of joint `index`.
    Revolute {
        axis: Unit<Vector3<f64>>,
        index: usize,
    },
    /// Translation along the unit axis by the position of joint `index`.
    Prismatic {
        axis: Unit<Vector3<f64>>,
        index: usize,
    },
}

#[derive(Debug, Clone)]
struct Joint {
    parent: String,
    child: String,
    origin: IsometryMatrix3<f64>,
    motion: Motion,
}

/// The URDF's joints, split into fixed and moving.
#[derive(Debug, Clone)]
pub struct TfTree {
    joints: Vec<Joint>,
}

impl TfTree {
    /// From URDF text; `joint_names` are the names of the positions that
    /// [`moving_transforms`](Self::moving_transforms) will be given, in their order (the
    /// plant's 14). Every non-fixed joint of the URDF must be one of them; floating, planar
    /// and spherical joints are refused (robot_state_publisher cannot place them either).
    pub fn from_urdf(urdf: &str, joint_names: &[&str]) -> Result<TfTree, PlantError> {
        let robot = urdf_rs::read_from_string(urdf)
            .map_err(|e| PlantError::Setup(format!("TF frames: the URDF does not parse: {e}")))?;
        let mut joints = Vec::with_capacity(robot.joints.len());
        for j in &robot.joints {
            let o = &j.origin;
            let origin = IsometryMatrix3::from_parts(
                Translation3::new(o.xyz[0], o.xyz[1], o.xyz[2]),
                Rotation3::from_euler_angles(o.rpy[0], o.rpy[1], o.rpy[2]),
            );
            let index = || {
                joint_names
                    .iter()
                    .position(|n| *n == j.name)
                    .ok_or_else(|| {
                        PlantError::Setup(format!(
                            "TF frames: URDF joint {:?} moves but has no position among {:?}",
                            j.name, joint_names
                        ))
                    })
            };
            let axis = || {
                let a = Vector3::new(j.axis.xyz[0], j.axis.xyz[1], j.axis.xyz[2]);
                Unit::try_new(a, 1e-12).ok_or_else(|| {
                    PlantError::Setup(format!(
                        "TF frames: URDF joint {:?} has a zero axis",
                        j.name
                    ))
                })
            };
            let motion = match j.joint_type {
                urdf_rs::JointType::Fixed => Motion::Fixed,
                urdf_rs::JointType::Revolute | urdf_rs::JointType::Continuous => Motion::Revolute {
                    axis: axis()?,
                    index: index()?,
                },
                urdf_rs::JointType::Prismatic => Motion::Prismatic {
                    axis: axis()?,
                    index: index()?,
                },
                ref other => {
                    return Err(PlantError::Setup(format!(
                        "TF frames: URDF joint {:?} is {other:?}, which TF cannot place",
                        j.name
                    )))
                }
            };
            joints.push(Joint {
                parent: j.parent.link.clone(),
                child: j.child.link.clone(),
                origin,
                motion,
            });
        }
        Ok(TfTree { joints })
    }

    /// The fixed joints' transforms (for `/tf_static`), in URDF order.
    pub fn static_transforms(&self) -> Vec<JointTransform<'_>> {
        self.joints
            .iter()
            .filter(|j| matches!(j.motion, Motion::Fixed))
            .map(|j| JointTransform {
                parent: &j.parent,
                child: &j.child,
                pose: j.origin,
            })
            .collect()
    }

    /// The moving joints' transforms at joint positions `q` (in the order of the names given
    /// to [`from_urdf`](Self::from_urdf)), for `/tf`, in URDF order.
    ///
    /// # Panics
    /// If `q` is shorter than those names.
    pub fn moving_transforms(&self, q: &[f64]) -> Vec<JointTransform<'_>> {
        self.joints
            .iter()
            .filter_map(|j| {
                let motion = match &j.motion {
                    Motion::Fixed => return None,
                    Motion::Revolute { axis, index } => IsometryMatrix3::from_parts(
                        Translation3::identity(),
                        Rotation3::from_axis_angle(axis, q[*index]),
                    ),
                    Motion::Prismatic { axis, index } => IsometryMatrix3::from_parts(
                        Translation3::from(axis.into_inner() * q[*index]),
                        Rotation3::identity(),
                    ),
                };
                Some(JointTransform {
                    parent: &j.parent,
                    child: &j.child,
                    pose: j.origin * motion,
                })
            })
            .collect()
    }
}

#[cfg(test)]
mod tests {
    use super::*;
    use crate::{Plant, PlantParams};
    use std::collections::HashMap;

    fn plant_tree() -> (Plant, TfTree) {
        let plant = Plant::new(PlantParams::shipped()).unwrap();
        let tree = TfTree::from_urdf(pneumarm_description::URDF, &plant.joint_names()).unwrap();
        (plant, tree)
    }

    /// The fixed joints of the shipped URDF: sensor, tool and pad of each hand.
    #[test]
    fn fixed_frames_are_the_hand_mounted_ones() {
        let (_, tree) = plant_tree();
        let fixed: Vec<(&str, &str)> = tree
            .static_transforms()
            .iter()
            .map(|t| (t.parent, t.child))
            .collect();
        assert_eq!(
            fixed,
            vec![
                ("left_hand", "left_ft_sensor"),
                ("left_ft_sensor", "left_tool"),
                ("left_tool", "left_pad"),
                ("right_hand", "right_ft_sensor"),
                ("right_ft_sensor", "right_tool"),
                ("right_tool", "right_pad"),
            ]
        );
        assert_eq!(tree.moving_transforms(&[0.0; 14]).len(), 14);
    }

    /// Chaining /tf_static and /tf from base_link reaches every frame of the arm model at the
    /// pose its forward kinematics gives, at a pose away from zero.
    #[test]
    fn chains_agree_with_the_arm_model() {
        let (mut plant, tree) = plant_tree();
        for side in [crate::Side::Left, crate::Side::Right] {
            let q = pneumarm_model::JointVector::from_fn(|i, _| {
                0.3 * (i as f64 + 1.0) * if side == crate::Side::Left { 1.0 } else { -0.7 }
            });
            let q = plant.arm_model(side).clamp_to_limits(&q);
            plant.set_arm_state(side, &q, &pneumarm_model::JointVector::zeros());
        }
        let q = plant.joint_positions();
        let mut parent: HashMap<&str, (&str, IsometryMatrix3<f64>)> = HashMap::new();
        for t in tree
            .static_transforms()
            .into_iter()
            .chain(tree.moving_transforms(&q))
        {
            assert!(
                parent.insert(t.child, (t.parent, t.pose)).is_none(),
                "{} has two parents",
                t.child
            );
        }
        let mut checked = 0;
        for (frame, expected) in plant.link_poses() {
            let mut pose = IsometryMatrix3::identity();
            let mut at = frame;
            while at != "base_link" {
                let (p, t) = parent
                    .get(at)
                    .unwrap_or_else(|| panic!("{frame}: no TF parent of {at}"));
                pose = t * pose;
                at = p;
            }
            let d = (pose.to_homogeneous() - expected.to_homogeneous())
                .abs()
                .max();
            assert!(d < 1e-12, "{frame}: TF chain differs from the model by {d}");
            checked += 1;
        }
        assert!(checked >= 20, "only {checked} frames");
    }

    /// A moving joint without a position, and a floating joint, are refused by name.
    #[test]
    fn bad_joints_are_refused() {
        let e = TfTree::from_urdf(pneumarm_description::URDF, &["left_shoulder_rot"])
            .unwrap_err()
            .to_string();
        assert!(e.contains("left_shoulder_bend"), "{e}");
        let floating = r#"<robot name="r"><link name="a"/><link name="b"/>
            <joint name="j" type="floating"><parent link="a"/><child link="b"/></joint></robot>"#;
        let e = TfTree::from_urdf(floating, &[]).unwrap_err().to_string();
        assert!(e.contains("\"j\"") && e.contains("Floating"), "{e}");
    }
}
