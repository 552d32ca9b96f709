//! The sac_controller node's checks on what it receives and the messages it builds from the
//! core.

use pneumarm_description::{arm_delta_p, pick_by_name, subsystem_indices, Column, PickError};
use pneumarm_interfaces::builtin_interfaces::Time;
use pneumarm_interfaces::pneumarm_msgs::{ChamberPressures, ImpedanceState, SacSubsystemState};
use pneumarm_interfaces::sensor_msgs::JointState;
use pneumarm_interfaces::std_msgs::Header;
use pneumarm_model::plausible::Plausibility;
use pneumarm_sac::{SacOutput, SacSubsystem, KGF_PER_CM2_PA};

/// Why a message was rejected: its kind (counted by the node, e.g. `not finite`) and the
/// detail (logged).
pub type Rejected = (&'static str, String);

/// A refusal of the picker as this node counts and logs it: the kind, and the detail
/// prefixed with `what` (`joint state`, `impedance state`).
fn rejected(what: &str, e: PickError) -> Rejected {
    let detail = match &e {
        PickError::WrongLength {
            column,
            names,
            values,
        } => format!("{what}: {names} names but {values} {column}"),
        PickError::Missing(n) => format!("{what}: no joint {n}"),
        PickError::Duplicate(n) => format!("{what}: joint {n} twice"),
        PickError::NotFinite {
            name,
            column,
            value,
        } => format!("{what}: {column} of {name} is {value}"),
    };
    (e.kind(), detail)
}

/// θ and θ̇ of the arm's joints (chain order) from a joint-state message, within the arm's
/// plausibility limits.
pub fn pick_joints(
    names: &[String; 7],
    limits: &Plausibility,
    js: &JointState,
) -> Result<([f64; 7], [f64; 7]), Rejected> {
    let v = pick_by_name(
        names,
        &js.name,
        [
            Column::required("positions", &js.position),
            Column::required("velocities", &js.velocity),
        ],
    )
    .map_err(|e| rejected("joint state", e))?;
    let implausible = |e| ("implausible", format!("joint state: {e}"));
    limits.joint_angles(&v[0]).map_err(implausible)?;
    limits.joint_rates(&v[1]).map_err(implausible)?;
    Ok((v[0], v[1]))
}

/// Per joint of one arm, chain order.
pub type PerJoint = [f64; 7];

/// θ_m, θ̇_m and the joint torque feedforward of the arm's joints (chain order) from an
/// impedance state. An empty `joint_torque_feedforward` is none (zeros), e.g. a state
/// published by hand without it.
pub fn pick_targets(
    names: &[String; 7],
    limits: &Plausibility,
    s: &ImpedanceState,
) -> Result<(PerJoint, PerJoint, PerJoint), Rejected> {
    let theta_m = Column::required("theta_m", &s.theta_m);
    let theta_m_dot = Column::required("theta_m_dot", &s.theta_m_dot);
    let picked = if s.joint_torque_feedforward.is_empty() {
        pick_by_name(names, &s.joint_names, [theta_m, theta_m_dot]).map(|[a, b]| [a, b, [0.0; 7]])
    } else {
        let tau = Column::required("joint_torque_feedforward", &s.joint_torque_feedforward);
        pick_by_name(names, &s.joint_names, [theta_m, theta_m_dot, tau])
    };
    let v = picked.map_err(|e| rejected("impedance state", e))?;
    let tau = v[2];
    let implausible = |e| ("implausible", format!("impedance state: {e}"));
    limits.joint_angles(&v[0]).map_err(implausible)?;
    limits.joint_rates(&v[1]).map_err(implausible)?;
    limits.joint_torques(&tau).map_err(implausible)?;
    Ok((v[0], v[1], tau))
}

/// ΔPc = (P2 − P1)/2 per twin cylinder (eq. 13), plant order, from measured pressures.
pub fn delta_p_from_pressures(
    chambers: &[String; 14],
    msg: &ChamberPressures,
) -> Result<[f64; 7], String> {
    let [p] = pick_by_name(
        chambers,
        &msg.name,
        [Column::required("pressures", &msg.pressure_pa)],
    )
    .map_err(|e| e.chamber_pressures_detail())?;
    Ok(arm_delta_p(&p))
}

/// The header of everything published for stamp t.
pub fn header(stamp: &Time) -> Header {
    Header {
        stamp: stamp.clone(),
        frame_id: String::new(),
    }
}

/// One subsystem's report as the message. The SAC's own signals are in its channel
/// coordinates; here they are given in the message's: y, y_r, e, x_r, u_r back in joint order
/// (θ = T_yᵀ y, T_y a signed permutation), in rad (rad/s for u_r); u_sac and u_integral in
/// cylinder order (T_u ·) and in Pa (× 98 066.5), before H(s); u the ΔPc sent. The gains stay
/// in channel coordinates, row-major M × 3M, as in params/sac.yaml.
pub fn subsystem_state<const M: usize, const Z: usize>(
    j: usize,
    joint_names: &[String; 7],
    sac: &SacSubsystem<M, Z>,
    o: &SacOutput<M, Z>,
) -> SacSubsystemState {
    let map = sac.params().map;
    let (t_y, t_u) = (map.output.transpose(), map.input);
    let joints = |v: &nalgebra::SVector<f64, M>| (t_y * v).iter().copied().collect::<Vec<_>>();
    let cyl = |v: &nalgebra::SVector<f64, M>| {
        (t_u * v * KGF_PER_CM2_PA)
            .iter()
            .copied()
            .collect::<Vec<_>>()
    };
    let y = o.e + o.y_r;
    let row_major =
        |m: &nalgebra::SMatrix<f64, M, Z>| -> Vec<f64> { m.transpose().iter().copied().collect() };
    SacSubsystemState {
        subsystem: j as u8,
        joint_names: subsystem_indices(j)
            .map(|i| joint_names[i].clone())
            .collect(),
        y: joints(&y),
        y_r: joints(&o.y_r),
        e: joints(&o.e),
        x_r: joints(&o.x_r),
        u_r: joints(&o.u_r),
        u_sac: cyl(&o.u_sac),
        u_integral: cyl(&o.u_integral),
        u: o.delta_p_pa.iter().copied().collect(),
        gain_rows: M as u32,
        gain_cols: Z as u32,
        gain_p: row_major(&o.gain_p),
        gain_i: row_major(&o.gain_i),
    }
}
