//! The ball_task node's checks of the joint states and the messages it builds from the core.

use nalgebra::UnitQuaternion;
use pneumarm_description::{pick_by_name, Column, ARM_JOINTS, JOINTS};
use pneumarm_interfaces::builtin_interfaces::Time;
use pneumarm_interfaces::geometry_msgs::{Point, Pose, Quaternion, Twist, Vector3, Wrench};
use pneumarm_interfaces::pneumarm_msgs::{ImpedanceReference, TaskPhase};
use pneumarm_interfaces::sensor_msgs::JointState;
use pneumarm_interfaces::std_msgs::Header;
use pneumarm_model::JointVector;
use pneumarm_task::{HandReference, Side, TaskSample};

/// The frame of the references.
pub const BASE_FRAME: &str = "base_link";

fn header(stamp: &Time) -> Header {
    Header {
        stamp: stamp.clone(),
        frame_id: BASE_FRAME.to_string(),
    }
}

/// The phase message of `sample`, stamped `stamp`; its phase began `sample.phase_start_s`
/// after `t0_s`.
pub fn phase(sample: &TaskSample, stamp: &Time, t0_s: f64) -> TaskPhase {
    TaskPhase {
        header: header(stamp),
        phase: sample.phase.code(),
        label: sample.phase.label().to_string(),
        phase_start: pneumarm_node::time::time_from_secs(t0_s + sample.phase_start_s),
        progress: sample.progress,
    }
}

fn vector3(x: f64, y: f64, z: f64) -> Vector3 {
    Vector3 { x, y, z }
}

/// One hand's reference as the message.
pub fn reference(h: &HandReference, stamp: &Time) -> ImpedanceReference {
    let p = h.pose.translation.vector;
    let q = UnitQuaternion::from_rotation_matrix(&h.pose.rotation);
    let (v, f, l) = (&h.twist, &h.force_ref, &h.load_wrench);
    ImpedanceReference {
        header: header(stamp),
        pose: Pose {
            position: Point {
                x: p.x,
                y: p.y,
                z: p.z,
            },
            orientation: Quaternion {
                x: q.i,
                y: q.j,
                z: q.k,
                w: q.w,
            },
        },
        twist: Twist {
            linear: vector3(v[0], v[1], v[2]),
            angular: vector3(v[3], v[4], v[5]),
        },
        force_ref: Wrench {
            force: vector3(f[0], f[1], f[2]),
            torque: vector3(f[3], f[4], f[5]),
        },
        accel: h.accel.into(),
        load_wrench: Wrench {
            force: vector3(l[0], l[1], l[2]),
            torque: vector3(l[3], l[4], l[5]),
        },
    }
}

/// Picks both arms' joint angles out of a joint-state message by name.
#[derive(Debug, Clone)]
pub struct JointPicker {
    names: [String; JOINTS],
}

impl Default for JointPicker {
    fn default() -> JointPicker {
        JointPicker::new()
    }
}

impl JointPicker {
    /// For both arms' joints.
    pub fn new() -> JointPicker {
        JointPicker {
            names: pneumarm_description::joint_names(),
        }
    }

    /// Both arms' angles (left, right), or why not: every joint must be there once, with a
    /// finite position.
    pub fn pick(&self, msg: &JointState) -> Result<[JointVector; 2], String> {
        let [q] = pick_by_name(
            &self.names,
            &msg.name,
            [Column::required("positions", &msg.position)],
        )
        .map_err(|e| e.joint_states_detail())?;
        Ok(Side::BOTH.map(|s| {
            let base = s.index() * ARM_JOINTS;
            JointVector::from_column_slice(&q[base..base + ARM_JOINTS])
        }))
    }
}
