//! The plant node's messages, built from the core.

use nalgebra::{Isometry3, IsometryMatrix3, UnitQuaternion, Vector3 as NVector3};
use pneumarm_interfaces::builtin_interfaces::Time;
use pneumarm_interfaces::geometry_msgs::{
    Point, Pose, Quaternion, Transform, TransformStamped, Vector3, Wrench, WrenchStamped,
};
use pneumarm_interfaces::pneumarm_msgs::{AirSupply, ChamberPressures};
use pneumarm_interfaces::sensor_msgs::JointState;
use pneumarm_interfaces::std_msgs::Header;
use pneumarm_interfaces::tf2_msgs::TFMessage;
use pneumarm_plant::tf_tree::{JointTransform, TfTree};
use pneumarm_plant::{Plant, Side};

/// The frame of everything the plant reports that is not in a sensor's frame.
pub const BASE_FRAME: &str = "base_link";

/// A header stamped `stamp` in `frame`.
pub fn header(stamp: &Time, frame: &str) -> Header {
    Header {
        stamp: stamp.clone(),
        frame_id: frame.to_string(),
    }
}

/// A vector as the message's.
pub fn vector3(v: &NVector3<f64>) -> Vector3 {
    Vector3 {
        x: v.x,
        y: v.y,
        z: v.z,
    }
}

/// A rotation as the message's quaternion.
pub fn quaternion(q: &UnitQuaternion<f64>) -> Quaternion {
    Quaternion {
        x: q.i,
        y: q.j,
        z: q.k,
        w: q.w,
    }
}

/// A pose as the message's.
pub fn pose(p: &Isometry3<f64>) -> Pose {
    let t = &p.translation.vector;
    Pose {
        position: Point {
            x: t.x,
            y: t.y,
            z: t.z,
        },
        orientation: quaternion(&p.rotation),
    }
}

/// All 14 joints: position, velocity, effort.
pub fn joint_state(plant: &Plant, stamp: &Time) -> JointState {
    JointState {
        header: header(stamp, ""),
        name: plant.joint_names().iter().map(|s| s.to_string()).collect(),
        position: plant.joint_positions().to_vec(),
        velocity: plant.joint_velocities().to_vec(),
        effort: plant.joint_efforts().to_vec(),
    }
}

/// One wrist's sensed wrench, in the sensor frame.
pub fn wrench(plant: &Plant, side: Side, stamp: &Time) -> WrenchStamped {
    let w = plant.wrist_wrench(side);
    WrenchStamped {
        header: header(stamp, &plant.sensor_frame(side)),
        wrench: Wrench {
            force: vector3(&w.force),
            torque: vector3(&w.torque),
        },
    }
}

/// The measured chamber pressures, in the plant's chamber order.
pub fn chamber_pressures(plant: &Plant, stamp: &Time) -> ChamberPressures {
    ChamberPressures {
        header: header(stamp, BASE_FRAME),
        name: plant.chamber_names().to_vec(),
        pressure_pa: plant.chamber_pressures_pa().to_vec(),
    }
}

/// The supply pressure and the air drawn since the start, with the mean flow since `last`:
/// (time s, normal litres, flow Nl/min) of the previous publication; a repeat of the same
/// state (no time passed) repeats its flow.
pub fn air_supply(plant: &Plant, stamp: &Time, last: (f64, f64, f64)) -> AirSupply {
    let (t0, litres0, flow0) = last;
    let (t, litres) = (plant.time_s(), plant.supply_air_normal_litres());
    AirSupply {
        header: header(stamp, ""),
        supply_pressure_pa: plant.params().pneumatics.supply_pa,
        consumed_normal_litres: litres,
        flow_normal_litres_per_min: if t > t0 {
            (litres - litres0) / (t - t0) * 60.0
        } else {
            flow0
        },
    }
}

pub fn joint_transform(t: &JointTransform<'_>, stamp: &Time) -> TransformStamped {
    let p: &IsometryMatrix3<f64> = &t.pose;
    let q = UnitQuaternion::from_rotation_matrix(&p.rotation);
    TransformStamped {
        header: header(stamp, t.parent),
        child_frame_id: t.child.to_string(),
        transform: Transform {
            translation: vector3(&p.translation.vector),
            rotation: quaternion(&q),
        },
    }
}

/// The moving joints' transforms, parent link → child link as robot_state_publisher sends
/// them (the fixed ones are on `/tf_static`), and the ball from base_link.
pub fn tf(tree: &TfTree, plant: &Plant, stamp: &Time) -> TFMessage {
    let mut transforms: Vec<TransformStamped> = tree
        .moving_transforms(&plant.joint_positions())
        .iter()
        .map(|t| joint_transform(t, stamp))
        .collect();
    let ball = plant.ball_pose();
    transforms.push(TransformStamped {
        header: header(stamp, BASE_FRAME),
        child_frame_id: "ball".to_string(),
        transform: Transform {
            translation: vector3(&ball.translation.vector),
            rotation: quaternion(&ball.rotation),
        },
    });
    TFMessage { transforms }
}
