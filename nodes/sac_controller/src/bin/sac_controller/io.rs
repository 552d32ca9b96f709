//! The sac_controller node's topics, the checks on what it receives and the messages it
//! builds from the core.

use pneumarm_description::Side;
use pneumarm_interfaces::builtin_interfaces::Time;
use pneumarm_interfaces::pneumarm_msgs::{
    ChamberPressures, ImpedanceState, PressureCommand, SacState, SacSubsystemState,
};
use pneumarm_interfaces::sensor_msgs::JointState;
use pneumarm_interfaces::std_msgs::Header;
use pneumarm_model::plausible::Plausibility;
use pneumarm_node::{qos, Node, NodeError, Publisher, Subscription};
use pneumarm_sac::{SacOutput, SacSubsystem, KGF_PER_CM2_PA};

/// Topic names as the node asks for them; relative ones follow the node's namespace.
pub mod topics {
    /// sensor_msgs/JointState (subscribed; both arms, picked by name).
    pub const JOINT_STATES: &str = "/joint_states";
    /// pneumarm_msgs/ImpedanceState of this arm (subscribed).
    pub const IMPEDANCE_STATE: &str = "impedance_state";
    /// pneumarm_msgs/ChamberPressures, measured (subscribed; the first one presets).
    pub const CHAMBER_PRESSURES: &str = "/chamber_pressures";
    /// pneumarm_msgs/PressureCommand (published).
    pub const PRESSURE_COMMAND: &str = "pressure_command";
    /// pneumarm_msgs/SacState (published).
    pub const SAC_STATE: &str = "sac_state";
}

/// The node's endpoints, all reliable, keep last 10 (docs/TOPICS.md "default").
pub struct Io<'n> {
    /// `/joint_states`.
    pub joint_states: Subscription<'n, JointState>,
    /// `impedance_state`.
    pub impedance: Subscription<'n, ImpedanceState>,
    /// `/chamber_pressures`.
    pub pressures: Subscription<'n, ChamberPressures>,
    command: Publisher<'n, PressureCommand>,
    state: Publisher<'n, SacState>,
}

impl<'n> Io<'n> {
    /// Creates every endpoint; the subscriptions' QoS follow the mode
    /// ([`qos::control_input`]).
    pub fn new(node: &'n Node, lock_step: bool) -> Result<Io<'n>, NodeError> {
        Ok(Io {
            joint_states: node.subscription(topics::JOINT_STATES, qos::control_input(lock_step))?,
            impedance: node.subscription(topics::IMPEDANCE_STATE, qos::control_input(lock_step))?,
            pressures: node
                .subscription(topics::CHAMBER_PRESSURES, qos::control_input(lock_step))?,
            command: node.publisher(topics::PRESSURE_COMMAND, qos::ros_default())?,
            state: node.publisher(topics::SAC_STATE, qos::ros_default())?,
        })
    }

    /// The resolved names, published then subscribed, for the start-up log.
    pub fn topics(&self) -> (Vec<&str>, Vec<&str>) {
        (
            vec![self.command.topic(), self.state.topic()],
            vec![
                self.joint_states.topic(),
                self.impedance.topic(),
                self.pressures.topic(),
            ],
        )
    }

    /// Publishes one step's command and state.
    pub fn publish(&self, command: PressureCommand, state: SacState) {
        let _ = self.command.publish(command);
        let _ = self.state.publish(state);
    }

    /// Messages not published so far.
    pub fn publish_failures(&self) -> u64 {
        self.command.failures() + self.state.failures()
    }

    /// Undecodable samples dropped so far.
    pub fn decode_errors(&self) -> u64 {
        self.joint_states.decode_errors()
            + self.impedance.decode_errors()
            + self.pressures.decode_errors()
    }
}

/// Why a message was rejected: its kind (counted by the node, e.g. `not finite`) and the
/// detail (logged).
pub type Rejected = (&'static str, String);

/// Seven values of `names` from the parallel arrays of a message: every name once, every value
/// finite.
fn pick7(
    what: &str,
    names: &[String; 7],
    msg_names: &[String],
    columns: &[(&str, &[f64])],
) -> Result<Vec<[f64; 7]>, Rejected> {
    for (c, v) in columns {
        if v.len() != msg_names.len() {
            return Err((
                "wrong length",
                format!("{what}: {} names but {} {c}", msg_names.len(), v.len()),
            ));
        }
    }
    let mut out = vec![[0.0; 7]; columns.len()];
    for (i, n) in names.iter().enumerate() {
        let mut found = msg_names.iter().enumerate().filter(|(_, m)| *m == n);
        let Some((j, _)) = found.next() else {
            return Err(("missing name", format!("{what}: no joint {n}")));
        };
        if found.next().is_some() {
            return Err(("duplicate name", format!("{what}: joint {n} twice")));
        }
        for (k, (c, v)) in columns.iter().enumerate() {
            if !v[j].is_finite() {
                return Err(("not finite", format!("{what}: {c} of {n} is {}", v[j])));
            }
            out[k][i] = v[j];
        }
    }
    Ok(out)
}

/// θ and θ̇ of the arm's joints (chain order) from a joint-state message, within the arm's
/// plausibility limits.
pub fn pick_joints(
    names: &[String; 7],
    limits: &Plausibility,
    js: &JointState,
) -> Result<([f64; 7], [f64; 7]), Rejected> {
    let v = pick7(
        "joint state",
        names,
        &js.name,
        &[
            ("positions", js.position.as_slice()),
            ("velocities", js.velocity.as_slice()),
        ],
    )?;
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
    let mut fields = vec![
        ("theta_m", s.theta_m.as_slice()),
        ("theta_m_dot", s.theta_m_dot.as_slice()),
    ];
    if !s.joint_torque_feedforward.is_empty() {
        fields.push((
            "joint_torque_feedforward",
            s.joint_torque_feedforward.as_slice(),
        ));
    }
    let v = pick7("impedance state", names, &s.joint_names, &fields)?;
    let tau = v.get(2).copied().unwrap_or([0.0; 7]);
    let implausible = |e| ("implausible", format!("impedance state: {e}"));
    limits.joint_angles(&v[0]).map_err(implausible)?;
    limits.joint_rates(&v[1]).map_err(implausible)?;
    limits.joint_torques(&tau).map_err(implausible)?;
    Ok((v[0], v[1], tau))
}

/// The arm's chamber names in plant order (`{side}_s{j}_p{k}`): twin cylinder c owns chambers
/// 2c (P1) and 2c + 1 (P2).
pub fn chamber_names(side: Side) -> [String; 14] {
    let mut out = Vec::with_capacity(14);
    for (j, lines) in [(1, 2), (2, 4), (3, 4), (4, 4)] {
        for k in 1..=lines {
            out.push(format!("{}s{j}_p{k}", side.prefix()));
        }
    }
    out.try_into().expect("14 chambers")
}

/// The arm's cylinder names in plant order, `{side}_c{n}`, n = 1..7.
pub fn cylinder_names(side: Side) -> [String; 7] {
    std::array::from_fn(|c| format!("{}c{}", side.prefix(), c + 1))
}

/// ΔPc = (P2 − P1)/2 per twin cylinder (eq. 13), plant order, from measured pressures.
pub fn delta_p_from_pressures(
    chambers: &[String; 14],
    msg: &ChamberPressures,
) -> Result<[f64; 7], String> {
    if msg.pressure_pa.len() != msg.name.len() {
        return Err(format!(
            "chamber pressures: {} names but {} pressures",
            msg.name.len(),
            msg.pressure_pa.len()
        ));
    }
    let mut p = [0.0; 14];
    for (i, n) in chambers.iter().enumerate() {
        let mut found = msg.name.iter().enumerate().filter(|(_, m)| *m == n);
        let Some((j, _)) = found.next() else {
            return Err(format!("chamber pressures: no chamber {n}"));
        };
        if found.next().is_some() {
            return Err(format!("chamber pressures: chamber {n} twice"));
        }
        let v = msg.pressure_pa[j];
        if !v.is_finite() {
            return Err(format!("chamber pressures: {n} at {v}"));
        }
        p[i] = v;
    }
    Ok(std::array::from_fn(|c| (p[2 * c + 1] - p[2 * c]) / 2.0))
}

/// Subsystem j's joints (chain order indices) and cylinders (plant order indices): j = 1 the
/// first, j = 2..4 the pair 2j − 3, 2j − 2.
pub fn indices(j: usize) -> Vec<usize> {
    if j == 1 {
        vec![0]
    } else {
        vec![2 * j - 3, 2 * j - 2]
    }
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
        joint_names: indices(j).iter().map(|&i| joint_names[i].clone()).collect(),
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

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn names_and_indices() {
        let c = chamber_names(Side::Left);
        assert_eq!(c[0], "left_s1_p1");
        assert_eq!(c[3], "left_s2_p2");
        assert_eq!(c[13], "left_s4_p4");
        assert_eq!(cylinder_names(Side::Right)[6], "right_c7");
        assert_eq!(indices(1), vec![0]);
        assert_eq!(indices(2), vec![1, 2]);
        assert_eq!(indices(4), vec![5, 6]);
    }
}
