//! The conversions between the impedance_controller node's messages and the core's types,
//! with the checks that keep bad input away from the core.

use nalgebra::{Quaternion as NaQuaternion, Translation3, UnitQuaternion, Vector3};
use pneumarm_description::{pick_by_name, Column};
use pneumarm_impedance::{ImpedanceOutput, Reference, SensorWrench, TaskVector};
use pneumarm_interfaces::builtin_interfaces::Time;
use pneumarm_interfaces::geometry_msgs::WrenchStamped;
use pneumarm_interfaces::pneumarm_msgs::{ImpedanceReference, ImpedanceState};
use pneumarm_interfaces::sensor_msgs::JointState;
use pneumarm_interfaces::std_msgs::Header;
use pneumarm_model::plausible::{self, Plausibility};
use pneumarm_model::{JointVector, Pose, Side};

/// The frame of the state and of the references.
pub const BASE_FRAME: &str = "base_link";

/// Why a message was rejected: its kind (counted, e.g. `not finite`) and the detail (logged).
pub type Rejected = (&'static str, String);

/// Picks one arm's seven joint angles out of a joint-state message by name.
#[derive(Debug, Clone)]
pub struct JointPicker {
    names: [String; 7],
    limits: Plausibility,
}

impl JointPicker {
    /// For the joints of `side`, within `limits`.
    pub fn new(side: Side, limits: Plausibility) -> JointPicker {
        JointPicker {
            names: side.joint_names(),
            limits,
        }
    }

    /// The arm's plausibility limits.
    pub fn limits(&self) -> &Plausibility {
        &self.limits
    }

    /// The arm's joint names, in chain order.
    pub fn names(&self) -> &[String; 7] {
        &self.names
    }

    /// The arm's angles, or why not: every joint must be there once, with a finite position
    /// within the arm's limits (plausibility).
    pub fn pick(&self, msg: &JointState) -> Result<JointVector, Rejected> {
        // Rates are not used here, but a message with non-finite ones is not a reading.
        let [q, _] = pick_by_name(
            &self.names,
            &msg.name,
            [
                Column::required("positions", &msg.position),
                Column::optional("velocities", &msg.velocity),
            ],
        )
        .map_err(|e| (e.kind(), e.joint_states_detail()))?;
        self.limits
            .joint_angles(&q)
            .map_err(|e| ("implausible", e))?;
        Ok(JointVector::from(q))
    }
}

fn finite(v: &[f64]) -> bool {
    v.iter().all(|x| x.is_finite())
}

/// The sensor's reading, or why not: finite, and in `frame` (an empty frame_id is taken as
/// that frame).
pub fn sensor_wrench(msg: &WrenchStamped, frame: &str) -> Result<SensorWrench, Rejected> {
    if !msg.header.frame_id.is_empty() && msg.header.frame_id != frame {
        return Err((
            "wrong frame",
            format!(
                "wrench in frame {:?}, expected {frame:?}",
                msg.header.frame_id
            ),
        ));
    }
    let (f, t) = (&msg.wrench.force, &msg.wrench.torque);
    let force = Vector3::new(f.x, f.y, f.z);
    let torque = Vector3::new(t.x, t.y, t.z);
    if !(finite(force.as_slice()) && finite(torque.as_slice())) {
        return Err((
            "not finite",
            format!("wrench not finite: {force:?}, {torque:?}"),
        ));
    }
    plausible::bounded("force", &force, plausible::MAX_FORCE_N, "N")
        .and_then(|()| plausible::bounded("torque", &torque, plausible::MAX_TORQUE_NM, "N m"))
        .map_err(|e| ("implausible", format!("wrench: {e}")))?;
    Ok(SensorWrench { force, torque })
}

/// The reference as the core's, F* from the message (never the `force_ref` parameter), or
/// why not: in the base frame (an empty frame_id is taken as it), finite, with a quaternion
/// of norm within 1 ± 1e-3 (normalised here).
pub fn reference(msg: &ImpedanceReference, limits: &Plausibility) -> Result<Reference, Rejected> {
    if !msg.header.frame_id.is_empty() && msg.header.frame_id != BASE_FRAME {
        return Err((
            "wrong frame",
            format!(
                "reference in frame {:?}, expected {BASE_FRAME:?}",
                msg.header.frame_id
            ),
        ));
    }
    if msg.accel.len() != 6 {
        return Err((
            "wrong length",
            format!("reference accel of {} values, not 6", msg.accel.len()),
        ));
    }
    let p = &msg.pose.position;
    let o = &msg.pose.orientation;
    let (v, w) = (&msg.twist.linear, &msg.twist.angular);
    let (f, m) = (&msg.force_ref.force, &msg.force_ref.torque);
    let twist = TaskVector::new(v.x, v.y, v.z, w.x, w.y, w.z);
    let force_ref = TaskVector::new(f.x, f.y, f.z, m.x, m.y, m.z);
    let (lf, lm) = (&msg.load_wrench.force, &msg.load_wrench.torque);
    let load_wrench = TaskVector::new(lf.x, lf.y, lf.z, lm.x, lm.y, lm.z);
    let accel = TaskVector::from_column_slice(&msg.accel);
    let position = [p.x, p.y, p.z];
    let quat = NaQuaternion::new(o.w, o.x, o.y, o.z);
    if !(finite(&position)
        && finite(quat.coords.as_slice())
        && finite(twist.as_slice())
        && finite(force_ref.as_slice())
        && finite(load_wrench.as_slice())
        && finite(accel.as_slice()))
    {
        return Err(("not finite", "reference not finite".to_string()));
    }
    plausible::unit_quaternion([o.x, o.y, o.z, o.w])
        .map_err(|e| ("not a rotation", format!("reference orientation: {e}")))?;
    let v3 = |t: &TaskVector, k: usize| Vector3::new(t[k], t[k + 1], t[k + 2]);
    limits
        .hand_position(&Vector3::new(p.x, p.y, p.z))
        .and_then(|()| {
            plausible::bounded("speed", &v3(&twist, 0), plausible::MAX_SPEED_M_PER_S, "m/s")
        })
        .and_then(|()| {
            plausible::bounded(
                "rate",
                &v3(&twist, 3),
                plausible::MAX_RATE_RAD_PER_S,
                "rad/s",
            )
        })
        .and_then(|()| {
            plausible::bounded(
                "acceleration",
                &v3(&accel, 0),
                plausible::MAX_ACCELERATION,
                "m/s^2",
            )
        })
        .and_then(|()| {
            plausible::bounded(
                "angular acceleration",
                &v3(&accel, 3),
                plausible::MAX_ACCELERATION,
                "rad/s^2",
            )
        })
        .and_then(|()| {
            plausible::bounded(
                "force_ref force",
                &v3(&force_ref, 0),
                plausible::MAX_FORCE_N,
                "N",
            )
        })
        .and_then(|()| {
            plausible::bounded(
                "force_ref torque",
                &v3(&force_ref, 3),
                plausible::MAX_TORQUE_NM,
                "N m",
            )
        })
        .and_then(|()| {
            plausible::bounded(
                "load force",
                &v3(&load_wrench, 0),
                plausible::MAX_FORCE_N,
                "N",
            )
        })
        .and_then(|()| {
            plausible::bounded(
                "load torque",
                &v3(&load_wrench, 3),
                plausible::MAX_TORQUE_NM,
                "N m",
            )
        })
        .map_err(|e| ("implausible", format!("reference: {e}")))?;
    let rotation = UnitQuaternion::from_quaternion(quat).to_rotation_matrix();
    Ok(Reference {
        pose: Pose::from_parts(Translation3::new(p.x, p.y, p.z), rotation),
        twist,
        accel,
        force_ref: Some(force_ref),
        load_wrench,
    })
}

/// The core's output as the message.
pub fn state(
    out: &ImpedanceOutput,
    impedance_axis: [bool; 6],
    joint_names: &[String; 7],
    stamp: &Time,
) -> ImpedanceState {
    let six = |v: &TaskVector| -> [f64; 6] { std::array::from_fn(|i| v[i]) };
    ImpedanceState {
        header: Header {
            stamp: stamp.clone(),
            frame_id: BASE_FRAME.to_string(),
        },
        y_d: six(&out.y_d),
        y_m: six(&out.y_m),
        y_e: six(&out.y_e),
        y: six(&out.y),
        force: six(&out.force),
        force_ref: six(&out.force_ref),
        impedance_axis,
        joint_names: joint_names.to_vec(),
        theta_m: out.theta_m.iter().copied().collect(),
        theta_m_dot: out.theta_m_dot.iter().copied().collect(),
        pinv_damping: out.pinv_damping,
        joint_torque_feedforward: out.joint_torque_feedforward.iter().copied().collect(),
    }
}
