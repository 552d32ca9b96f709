//! Building a 7-DOF chain from a URDF: joints found by name, fixed joints folded into the
//! placements, the inertias of rigidly attached links merged into their moving body.

use crate::kinematics::FixedRot;
use crate::{ArmModel, Frame, JointLimit, ModelError, DOF};
use nalgebra::{Matrix3, Rotation3, Vector3};
use std::collections::HashMap;

/// A rigid transform as (rotation, translation): x_parent = R·x_child + p.
#[derive(Debug, Clone, Copy)]
struct Tf {
    r: Matrix3<f64>,
    p: Vector3<f64>,
}

impl Tf {
    const IDENTITY: Tf = Tf {
        r: Matrix3::new(1.0, 0.0, 0.0, 0.0, 1.0, 0.0, 0.0, 0.0, 1.0),
        p: Vector3::new(0.0, 0.0, 0.0),
    };

    fn from_pose(pose: &urdf_rs::Pose) -> Tf {
        let [r, p, y] = pose.rpy.0;
        // URDF rpy: R = Rz(yaw)·Ry(pitch)·Rx(roll), which is nalgebra's from_euler_angles.
        Tf {
            r: *Rotation3::from_euler_angles(r, p, y).matrix(),
            p: Vector3::from(pose.xyz.0),
        }
    }

    fn then(&self, child: &Tf) -> Tf {
        Tf {
            r: self.r * child.r,
            p: self.p + self.r * child.p,
        }
    }

    fn rot(r: Matrix3<f64>) -> Tf {
        Tf {
            r,
            p: Vector3::zeros(),
        }
    }
}

/// A rotation A with A·e_z = a (a unit), exact for axes along ±x, ±y, ±z.
fn align_z_to(a: &Vector3<f64>) -> Matrix3<f64> {
    let z = *a;
    let helper = if z.x.abs() < 0.9 {
        Vector3::x()
    } else {
        Vector3::y()
    };
    let x = (helper - z * z.dot(&helper)).normalize();
    let y = z.cross(&x);
    Matrix3::from_columns(&[x, y, z])
}

/// Mass properties of one body about its own frame: mass, centre of mass, inertia about the
/// centre of mass (all in that frame).
#[derive(Debug, Clone, Copy)]
struct MassProps {
    m: f64,
    c: Vector3<f64>,
    i_com: Matrix3<f64>,
}

impl MassProps {
    const ZERO: MassProps = MassProps {
        m: 0.0,
        c: Vector3::new(0.0, 0.0, 0.0),
        i_com: Matrix3::new(0.0, 0.0, 0.0, 0.0, 0.0, 0.0, 0.0, 0.0, 0.0),
    };

    /// A URDF link's inertial, expressed in a frame in which the link frame sits at `tf`.
    fn of_link(link: &urdf_rs::Link, tf: &Tf) -> MassProps {
        let inertial = &link.inertial;
        let i = &inertial.inertia;
        let i_local = Matrix3::new(
            i.ixx, i.ixy, i.ixz, i.ixy, i.iyy, i.iyz, i.ixz, i.iyz, i.izz,
        );
        let frame = tf.then(&Tf::from_pose(&inertial.origin));
        MassProps {
            m: inertial.mass.value,
            c: frame.p,
            i_com: frame.r * i_local * frame.r.transpose(),
        }
    }

    /// The union of two bodies expressed in the same frame (parallel-axis theorem).
    fn merge(&self, other: &MassProps) -> MassProps {
        let m = self.m + other.m;
        if m <= 0.0 {
            return MassProps::ZERO;
        }
        let c = (self.c * self.m + other.c * other.m) / m;
        let shift = |mp: &MassProps| {
            let d = mp.c - c;
            mp.i_com + (Matrix3::identity() * d.norm_squared() - d * d.transpose()) * mp.m
        };
        MassProps {
            m,
            c,
            i_com: shift(self) + shift(other),
        }
    }
}

pub(crate) fn build(
    urdf_text: &str,
    joint_names: &[&str; DOF],
    base: &str,
    tool: &str,
) -> Result<ArmModel, ModelError> {
    let robot =
        urdf_rs::read_from_string(urdf_text).map_err(|e| ModelError::Urdf(e.to_string()))?;
    let links: HashMap<&str, &urdf_rs::Link> =
        robot.links.iter().map(|l| (l.name.as_str(), l)).collect();
    // Each link's parent joint (a URDF tree gives each link at most one).
    let mut parent_joint: HashMap<&str, &urdf_rs::Joint> = HashMap::new();
    let mut children: HashMap<&str, Vec<&urdf_rs::Joint>> = HashMap::new();
    for j in &robot.joints {
        parent_joint.insert(j.child.link.as_str(), j);
        children.entry(j.parent.link.as_str()).or_default().push(j);
    }
    if !links.contains_key(base) {
        return Err(ModelError::MissingLink(base.to_string()));
    }

    let mut joints = Vec::with_capacity(DOF);
    for name in joint_names {
        let j = robot
            .joints
            .iter()
            .find(|j| j.name == *name)
            .ok_or_else(|| ModelError::MissingJoint(name.to_string()))?;
        match j.joint_type {
            urdf_rs::JointType::Revolute | urdf_rs::JointType::Continuous => {}
            _ => {
                return Err(ModelError::NotRevolute {
                    joint: name.to_string(),
                    kind: format!("{:?}", j.joint_type),
                })
            }
        }
        joints.push(j);
    }

    // The fixed transform from link `from` down to link `to`, following only fixed joints
    // (walking up from `to`). Errors if a moving joint or the root comes first.
    let fixed_path = |from: &str, to: &str| -> Result<Tf, ModelError> {
        let mut tf = Tf::IDENTITY;
        let mut cur = to;
        while cur != from {
            let j = parent_joint.get(cur).ok_or_else(|| ModelError::NotAChain {
                detail: format!("link `{to}` is not below `{from}`"),
            })?;
            if j.joint_type != urdf_rs::JointType::Fixed {
                return Err(ModelError::NotAChain {
                    detail: format!("moving joint `{}` lies between `{from}` and `{to}`", j.name),
                });
            }
            tf = Tf::from_pose(&j.origin).then(&tf);
            cur = j.parent.link.as_str();
        }
        Ok(tf)
    };

    let mut model = ArmModel {
        joint_names: joint_names.map(|s| s.to_string()),
        base: base.to_string(),
        placement_rot: [FixedRot::General(Matrix3::identity()); DOF],
        placement_pos: [Vector3::zeros(); DOF],
        mass: [0.0; DOF],
        com: [Vector3::zeros(); DOF],
        inertia_com: [Matrix3::zeros(); DOF],
        inertia_origin: [Matrix3::zeros(); DOF],
        first_moment: [Vector3::zeros(); DOF],
        link_align: [Matrix3::identity(); DOF],
        limits: [JointLimit {
            lower: 0.0,
            upper: 0.0,
            velocity: 0.0,
            effort: 0.0,
        }; DOF],
        frames: Vec::new(),
        tool: 0,
        gravity: Vector3::new(0.0, 0.0, -9.80665),
    };

    // Align each body frame so that its joint turns about z.
    let mut align = [Matrix3::identity(); DOF];
    for (i, j) in joints.iter().enumerate() {
        let a = Vector3::from(j.axis.xyz.0);
        let n = a.norm();
        if !(n.is_finite() && n > 1e-9) {
            return Err(ModelError::BadAxis(j.name.clone()));
        }
        align[i] = align_z_to(&(a / n));
        model.link_align[i] = align[i];
        let (lower, upper) = if j.joint_type == urdf_rs::JointType::Continuous {
            (f64::NEG_INFINITY, f64::INFINITY)
        } else {
            (j.limit.lower, j.limit.upper)
        };
        model.limits[i] = JointLimit {
            lower,
            upper,
            velocity: j.limit.velocity,
            effort: j.limit.effort,
        };
    }

    for (i, j) in joints.iter().enumerate() {
        // From the previous body's link frame (or the base) to this joint's zero frame.
        let prev_link = if i == 0 {
            base
        } else {
            joints[i - 1].child.link.as_str()
        };
        let to_parent = fixed_path(prev_link, &j.parent.link)?;
        let joint_zero = to_parent.then(&Tf::from_pose(&j.origin));
        let prev_align = if i == 0 {
            Matrix3::identity()
        } else {
            align[i - 1]
        };
        let placement = Tf::rot(prev_align.transpose())
            .then(&joint_zero)
            .then(&Tf::rot(align[i]));
        model.placement_rot[i] = FixedRot::from_matrix(&placement.r);
        model.placement_pos[i] = placement.p;
    }

    // Bodies: every link reached from joint i's child through fixed joints belongs to body i.
    // A moving joint there that is not the chain's next joint would carry mass we ignore.
    for i in 0..DOF {
        let root = joints[i].child.link.as_str();
        let next = joints.get(i + 1).map(|j| j.name.as_str());
        let to_internal = Tf::rot(align[i].transpose());
        let mut props = MassProps::ZERO;
        let mut stack = vec![(root, to_internal)];
        while let Some((link, tf)) = stack.pop() {
            let l = links
                .get(link)
                .ok_or_else(|| ModelError::MissingLink(link.to_string()))?;
            props = props.merge(&MassProps::of_link(l, &tf));
            model.frames.push(Frame {
                name: link.to_string(),
                body: i,
                rot: tf.r,
                pos: tf.p,
            });
            for cj in children.get(link).map(Vec::as_slice).unwrap_or(&[]) {
                if cj.joint_type == urdf_rs::JointType::Fixed {
                    stack.push((cj.child.link.as_str(), tf.then(&Tf::from_pose(&cj.origin))));
                } else if Some(cj.name.as_str()) != next {
                    return Err(ModelError::NotAChain {
                        detail: format!(
                            "moving joint `{}` hangs off link `{link}` of the chain but is not one of its joints",
                            cj.name
                        ),
                    });
                }
            }
        }
        if props.m.is_nan() || props.m <= 0.0 {
            return Err(ModelError::NoMass(root.to_string()));
        }
        model.mass[i] = props.m;
        model.com[i] = props.c;
        model.inertia_com[i] = props.i_com;
        model.inertia_origin[i] = props.i_com
            + (Matrix3::identity() * props.c.norm_squared() - props.c * props.c.transpose())
                * props.m;
        model.first_moment[i] = props.c * props.m;
    }
    model.tool = model
        .frames
        .iter()
        .position(|f| f.name == tool)
        .ok_or_else(|| ModelError::UnknownFrame(tool.to_string()))?;
    Ok(model)
}
