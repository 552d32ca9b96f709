//! The robot's vocabulary, the one place every crate takes it from: which arm ([`Side`]),
//! the names and counts of the joints, twin cylinders and chambers, the order they come in,
//! the joint subsystems of the paper, eq. (13)'s mapping between a cylinder's ΔPc and its two
//! chamber pressures, and the one picker of values by name from a message's parallel arrays
//! (`sensor_msgs/JointState`, `pneumarm_msgs/ChamberPressures`, `ImpedanceState`'s joints).
//!
//! Orders ("plant order"): the left arm, then the right; per arm the joints in chain order
//! ([`JOINT_SUFFIXES`]), the twin cylinders `c1..c7` (the shoulder's, then c1 and c2 of each
//! 2-DOF actuator) and the chambers `s{j}_p{k}`, cylinder c owning chambers 2c (P1) and
//! 2c + 1 (P2).

use serde::{Deserialize, Serialize};

/// The revolute joints of one arm, in chain order, without the `left_`/`right_` prefix.
/// Subsystem j of the paper: j=1 `shoulder_rot`; j=2..4 the (bend, roll) pairs.
pub const JOINT_SUFFIXES: [&str; 7] = [
    "shoulder_rot",
    "shoulder_bend",
    "shoulder_roll",
    "elbow_bend",
    "elbow_roll",
    "wrist_bend",
    "wrist_roll",
];

/// Joints of one arm.
pub const ARM_JOINTS: usize = 7;
/// Joints of both arms.
pub const JOINTS: usize = 2 * ARM_JOINTS;
/// Twin cylinders of one arm: one at the shoulder, two in each 2-DOF actuator.
pub const ARM_CYLINDERS: usize = 7;
/// Twin cylinders of both arms.
pub const CYLINDERS: usize = 2 * ARM_CYLINDERS;
/// Chambers of one arm (two per twin cylinder: P1, P2).
pub const ARM_CHAMBERS: usize = 2 * ARM_CYLINDERS;
/// Chambers of both arms.
pub const CHAMBERS: usize = 2 * ARM_CHAMBERS;
/// Joint subsystems of one arm (the paper's j = 1..4).
pub const SUBSYSTEMS: usize = 4;
/// Subsystem j (0-based) of each cylinder of an arm, plant order.
pub const CYLINDER_SUBSYSTEM: [usize; ARM_CYLINDERS] = [0, 1, 1, 2, 2, 3, 3];
/// Subsystem j (0-based) of each joint of an arm, chain order.
pub const JOINT_SUBSYSTEM: [usize; ARM_JOINTS] = [0, 1, 1, 2, 2, 3, 3];
/// Chamber lines of each subsystem (j = 1..4): the shoulder's twin cylinder has two, each
/// 2-DOF actuator's pair of twin cylinders four.
pub const SUBSYSTEM_CHAMBERS: [usize; SUBSYSTEMS] = [2, 4, 4, 4];

/// Which arm. In parameter files `left` or `right`.
#[derive(Debug, Clone, Copy, PartialEq, Eq, Hash, PartialOrd, Ord, Serialize, Deserialize)]
#[serde(rename_all = "lowercase")]
pub enum Side {
    /// The left arm, on +y.
    Left,
    /// The right arm, on −y: the mirror of the left in the XZ plane.
    Right,
}

/// `left` and `right` as a parameter's text value (the controllers' `arm`).
impl pneumarm_param::TextValue for Side {
    fn from_text(text: &str) -> Option<Self> {
        Side::from_name(text)
    }

    fn text(&self) -> &'static str {
        self.name()
    }
}

impl Side {
    /// Both arms, left first (the order of every `[left, right]` array).
    pub const BOTH: [Side; 2] = [Side::Left, Side::Right];

    /// `"left"` or `"right"`: the arm's key in parameter files, and in reports.
    pub fn name(self) -> &'static str {
        match self {
            Side::Left => "left",
            Side::Right => "right",
        }
    }

    /// The arm of a name as [`Side::name`] writes it.
    pub fn from_name(name: &str) -> Option<Side> {
        match name {
            "left" => Some(Side::Left),
            "right" => Some(Side::Right),
            _ => None,
        }
    }

    /// Index in `[left, right]` arrays: 0 or 1.
    pub fn index(self) -> usize {
        self as usize
    }

    /// The other arm.
    pub fn other(self) -> Side {
        match self {
            Side::Left => Side::Right,
            Side::Right => Side::Left,
        }
    }

    /// The name prefix of this arm's links, joints, cylinders and chambers: `left_` or
    /// `right_`.
    pub fn prefix(self) -> &'static str {
        match self {
            Side::Left => "left_",
            Side::Right => "right_",
        }
    }

    /// The ROS namespace of this arm's controllers and topics, without the leading slash:
    /// `left_arm` or `right_arm`.
    pub fn namespace(self) -> &'static str {
        match self {
            Side::Left => "left_arm",
            Side::Right => "right_arm",
        }
    }

    /// The arm's seven revolute joint names, in chain order.
    pub fn joint_names(self) -> [String; ARM_JOINTS] {
        JOINT_SUFFIXES.map(|s| format!("{}{s}", self.prefix()))
    }

    /// The arm's twin cylinder names in plant order, `{side}_c{n}`, n = 1..7.
    pub fn cylinder_names(self) -> [String; ARM_CYLINDERS] {
        std::array::from_fn(|c| format!("{}c{}", self.prefix(), c + 1))
    }

    /// The arm's chamber names in plant order, `{side}_s{j}_p{k}` (j the subsystem, k = 1, 2
    /// for j = 1, else 1..4): twin cylinder c owns chambers 2c (P1) and 2c + 1 (P2).
    pub fn chamber_names(self) -> [String; ARM_CHAMBERS] {
        let mut out = Vec::with_capacity(ARM_CHAMBERS);
        for (j, lines) in SUBSYSTEM_CHAMBERS.iter().enumerate() {
            for k in 1..=*lines {
                out.push(format!("{}s{}_p{k}", self.prefix(), j + 1));
            }
        }
        out.try_into().expect("14 chambers per arm")
    }

    /// The tool-centre frame (centre of the pad surface, z along the pad's outward normal).
    pub fn tool_frame(self) -> String {
        format!("{}tool", self.prefix())
    }

    /// The wrist force/torque sensor frame.
    pub fn sensor_frame(self) -> String {
        format!("{}ft_sensor", self.prefix())
    }

    /// The hand link (the last moving body of the arm).
    pub fn hand_link(self) -> String {
        format!("{}hand", self.prefix())
    }

    /// The contact pad's link.
    pub fn pad_link(self) -> String {
        format!("{}pad", self.prefix())
    }
}

impl std::fmt::Display for Side {
    fn fmt(&self, f: &mut std::fmt::Formatter<'_>) -> std::fmt::Result {
        f.write_str(self.name())
    }
}

/// Both arms' joint names, plant order (left then right).
pub fn joint_names() -> [String; JOINTS] {
    let [l, r] = Side::BOTH.map(Side::joint_names);
    std::array::from_fn(|i| {
        if i < ARM_JOINTS {
            &l[i]
        } else {
            &r[i - ARM_JOINTS]
        }
        .clone()
    })
}

/// Both arms' twin cylinder names, plant order: `left_c1..7`, then `right_c1..7`.
pub fn cylinder_names() -> [String; CYLINDERS] {
    let [l, r] = Side::BOTH.map(Side::cylinder_names);
    std::array::from_fn(|i| {
        if i < ARM_CYLINDERS {
            &l[i]
        } else {
            &r[i - ARM_CYLINDERS]
        }
        .clone()
    })
}

/// Both arms' chamber names, plant order: `left_s1_p1 … left_s4_p4`, then the right arm's.
pub fn chamber_names() -> [String; CHAMBERS] {
    let [l, r] = Side::BOTH.map(Side::chamber_names);
    std::array::from_fn(|i| {
        if i < ARM_CHAMBERS {
            &l[i]
        } else {
            &r[i - ARM_CHAMBERS]
        }
        .clone()
    })
}

/// Subsystem j's (1..=4) joints, chain-order indices, which are also its cylinders' indices
/// in plant order: j = 1 the first, j = 2..4 the pair 2j − 3, 2j − 2.
pub fn subsystem_indices(j: usize) -> std::ops::RangeInclusive<usize> {
    assert!((1..=SUBSYSTEMS).contains(&j), "subsystem {j} is not 1..=4");
    if j == 1 {
        0..=0
    } else {
        2 * j - 3..=2 * j - 2
    }
}

/// Eq. (13): the chamber pressures (P1, P2) of a twin cylinder for the command ΔPc about the
/// balanced pressure P0: P1 = P0 − ΔPc, P2 = P0 + ΔPc (Pa; before any limits).
pub fn chamber_pressures_of(p0_pa: f64, delta_p_pa: f64) -> (f64, f64) {
    (p0_pa - delta_p_pa, p0_pa + delta_p_pa)
}

/// Eq. (13) the other way: the ΔPc = (P2 − P1)/2 of a twin cylinder whose chambers are at
/// P1, P2 (Pa).
pub fn delta_p_of(p1_pa: f64, p2_pa: f64) -> f64 {
    (p2_pa - p1_pa) / 2.0
}

/// ΔPc of one arm's seven twin cylinders from its fourteen chamber pressures (plant order).
pub fn arm_delta_p(chambers: &[f64; ARM_CHAMBERS]) -> [f64; ARM_CYLINDERS] {
    std::array::from_fn(|c| delta_p_of(chambers[2 * c], chambers[2 * c + 1]))
}

/// One array of a message's parallel arrays, for [`pick_by_name`].
#[derive(Debug, Clone, Copy)]
pub struct Column<'a> {
    /// What the values are, for errors: `positions`, `velocities`, `pressures`, …
    pub label: &'static str,
    /// The values, one per name of the message.
    pub values: &'a [f64],
    /// Required: as long as the names. Optional: may be shorter (ROS allows an empty
    /// `velocity`); a value that is there must still be finite, one that is not reads 0.
    pub required: bool,
}

impl<'a> Column<'a> {
    /// A column that must hold one value per name.
    pub fn required(label: &'static str, values: &'a [f64]) -> Column<'a> {
        Column {
            label,
            values,
            required: true,
        }
    }

    /// A column that may be shorter than the names (values not there read 0).
    pub fn optional(label: &'static str, values: &'a [f64]) -> Column<'a> {
        Column {
            label,
            values,
            required: false,
        }
    }
}

/// Why [`pick_by_name`] refused a message. [`PickError::kind`] is what nodes count.
#[derive(Debug, Clone, PartialEq)]
pub enum PickError {
    /// A required column's length differs from the names'.
    WrongLength {
        /// The column's label.
        column: &'static str,
        /// Names in the message.
        names: usize,
        /// Values in the column.
        values: usize,
    },
    /// A wanted name is not in the message.
    Missing(String),
    /// A wanted name is in the message more than once.
    Duplicate(String),
    /// A wanted name's value is NaN or infinite.
    NotFinite {
        /// The name.
        name: String,
        /// The column's label.
        column: &'static str,
        /// The value.
        value: f64,
    },
}

impl PickError {
    /// The refusal of a `ChamberPressures` message, as the nodes that read one log it.
    pub fn chamber_pressures_detail(&self) -> String {
        match self {
            PickError::WrongLength {
                column,
                names,
                values,
            } => format!("chamber pressures: {names} names but {values} {column}"),
            PickError::Missing(n) => format!("chamber pressures: no chamber {n}"),
            PickError::Duplicate(n) => format!("chamber pressures: chamber {n} twice"),
            PickError::NotFinite { name, value, .. } => {
                format!("chamber pressures: {name} at {value}")
            }
        }
    }

    /// The refusal of a `JointState` message, as the nodes that pick joints from one log it.
    pub fn joint_states_detail(&self) -> String {
        match self {
            PickError::WrongLength {
                column,
                names,
                values,
            } => format!("{names} names but {values} {column}"),
            PickError::Missing(n) => format!("no joint {n}"),
            PickError::Duplicate(n) => format!("joint {n} twice"),
            PickError::NotFinite {
                name,
                column: "velocities",
                value,
            } => format!("joint {name} moving at {value}"),
            PickError::NotFinite { name, value, .. } => format!("joint {name} at {value}"),
        }
    }

    /// The kind, as nodes count refused input: `wrong length`, `missing name`,
    /// `duplicate name`, `not finite`.
    pub fn kind(&self) -> &'static str {
        match self {
            PickError::WrongLength { .. } => "wrong length",
            PickError::Missing(_) => "missing name",
            PickError::Duplicate(_) => "duplicate name",
            PickError::NotFinite { .. } => "not finite",
        }
    }
}

/// The values of the `wanted` names, in `wanted`'s order, from a message's `names` and its
/// parallel `columns`: out\[c\]\[i\] is column c's value of `wanted[i]`. The one rule for
/// every message picked by name: the required columns first, each as long as the names (in
/// column order); then per wanted name, in order: it must be there, once, and its value in
/// every column finite (in column order). Names the message has besides are ignored.
pub fn pick_by_name<S: AsRef<str>, const N: usize, const C: usize>(
    wanted: &[S; N],
    names: &[String],
    columns: [Column<'_>; C],
) -> Result<[[f64; N]; C], PickError> {
    for c in &columns {
        if c.required && c.values.len() != names.len() {
            return Err(PickError::WrongLength {
                column: c.label,
                names: names.len(),
                values: c.values.len(),
            });
        }
    }
    let mut out = [[0.0; N]; C];
    for (i, w) in wanted.iter().enumerate() {
        let w = w.as_ref();
        let mut found = names.iter().enumerate().filter(|(_, m)| *m == w);
        let Some((j, _)) = found.next() else {
            return Err(PickError::Missing(w.to_string()));
        };
        if found.next().is_some() {
            return Err(PickError::Duplicate(w.to_string()));
        }
        for (k, c) in columns.iter().enumerate() {
            let Some(&v) = c.values.get(j) else { continue };
            if !v.is_finite() {
                return Err(PickError::NotFinite {
                    name: w.to_string(),
                    column: c.label,
                    value: v,
                });
            }
            out[k][i] = v;
        }
    }
    Ok(out)
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn names_counts_and_orders() {
        let c = chamber_names();
        assert_eq!(c.len(), CHAMBERS);
        assert_eq!(c[0], "left_s1_p1");
        assert_eq!(c[3], "left_s2_p2");
        assert_eq!(c[13], "left_s4_p4");
        assert_eq!(c[14], "right_s1_p1");
        assert_eq!(c[27], "right_s4_p4");
        let n = cylinder_names();
        assert_eq!((n[0].as_str(), n[13].as_str()), ("left_c1", "right_c7"));
        assert_eq!(Side::Right.cylinder_names()[6], "right_c7");
        let j = joint_names();
        assert_eq!(
            (j[0].as_str(), j[13].as_str()),
            ("left_shoulder_rot", "right_wrist_roll")
        );
        // Each cylinder's two chambers belong to its subsystem.
        for side in Side::BOTH {
            let names = side.chamber_names();
            for c in 0..ARM_CYLINDERS {
                let j = CYLINDER_SUBSYSTEM[c] + 1;
                for name in &names[2 * c..2 * c + 2] {
                    assert!(
                        name.starts_with(&format!("{}s{j}_", side.prefix())),
                        "{name}"
                    );
                }
            }
        }
        assert_eq!(SUBSYSTEM_CHAMBERS.iter().sum::<usize>(), ARM_CHAMBERS);
        assert_eq!(subsystem_indices(1), 0..=0);
        assert_eq!(subsystem_indices(2), 1..=2);
        assert_eq!(subsystem_indices(4), 5..=6);
        for j in 1..=SUBSYSTEMS {
            for i in subsystem_indices(j) {
                assert_eq!(JOINT_SUBSYSTEM[i], j - 1);
                assert_eq!(CYLINDER_SUBSYSTEM[i], j - 1);
            }
        }
    }

    #[test]
    fn sides() {
        for s in Side::BOTH {
            assert_eq!(Side::from_name(s.name()), Some(s));
            assert_eq!(Side::BOTH[s.index()], s);
            assert_ne!(s.other(), s);
            assert_eq!(s.namespace(), format!("{}arm", s.prefix()));
        }
        assert_eq!(Side::from_name("Left"), None);
        #[derive(Deserialize)]
        struct P {
            arm: Side,
        }
        let p: P = serde_norway::from_str("arm: right").unwrap();
        assert_eq!(p.arm, Side::Right);
        assert!(serde_norway::from_str::<P>("arm: middle").is_err());
    }

    #[test]
    fn eq_13_both_ways() {
        let (p1, p2) = chamber_pressures_of(400e3, 25e3);
        assert_eq!((p1, p2), (375e3, 425e3));
        assert_eq!(delta_p_of(p1, p2), 25e3);
        let mut ch = [0.0; ARM_CHAMBERS];
        for c in 0..ARM_CYLINDERS {
            (ch[2 * c], ch[2 * c + 1]) = chamber_pressures_of(4e5, 1e3 * c as f64);
        }
        assert_eq!(arm_delta_p(&ch), std::array::from_fn(|c| 1e3 * c as f64));
    }

    #[test]
    fn picks_by_name_or_says_why() {
        let names: Vec<String> = ["b", "x", "a"].map(String::from).to_vec();
        let pos = [2.0, 9.0, 1.0];
        let got = pick_by_name(
            &["a", "b"],
            &names,
            [
                Column::required("positions", &pos),
                Column::optional("velocities", &[]),
            ],
        )
        .unwrap();
        assert_eq!(got, [[1.0, 2.0], [0.0, 0.0]]);
        let pick = |n: &[&str], p: &[f64], v: &[f64]| {
            let names: Vec<String> = n.iter().map(|s| s.to_string()).collect();
            pick_by_name(
                &["a", "b"],
                &names,
                [
                    Column::required("positions", p),
                    Column::optional("velocities", v),
                ],
            )
            .unwrap_err()
        };
        let e = pick(&["a", "b"], &[1.0], &[]);
        assert_eq!(e.kind(), "wrong length");
        assert_eq!(
            e,
            PickError::WrongLength {
                column: "positions",
                names: 2,
                values: 1
            }
        );
        assert_eq!(pick(&["a"], &[1.0], &[]), PickError::Missing("b".into()));
        assert_eq!(
            pick(&["a", "b", "b"], &[1.0; 3], &[]),
            PickError::Duplicate("b".into())
        );
        let e = pick(&["a", "b"], &[1.0, 2.0], &[0.0, f64::INFINITY]);
        assert_eq!(e.kind(), "not finite");
        assert!(
            matches!(e, PickError::NotFinite { column: "velocities", ref name, .. } if name == "b")
        );
        assert_eq!(
            pick(&["b", "a"], &[f64::NAN, 0.0], &[]).kind(),
            "not finite"
        );
    }
}
