//! params/sac.yaml: the shipped file loads, carries the paper's values per arm, and the loader
//! rejects what it should, naming the key.

use nalgebra::{SMatrix, Vector2};
use pneumarm_description::Side;
use pneumarm_model::{ArmModel, JointVector};
use pneumarm_sac::params::DEFAULT_YAML;
use pneumarm_sac::params::{CheckError, Condition, NodeParams, ParamError};
use pneumarm_sac::{ArmSac, Hold, LeakTarget, SacConfig, SacParams};

const PLANT_YAML: &str = include_str!("../../../params/plant.yaml");

fn err(yaml: &str) -> String {
    SacConfig::from_yaml(yaml).unwrap_err().to_string()
}

/// The shipped file loads and builds both arms' controllers; the values are the paper's
/// Section 5 b, c, and the arms differ where the paper's do, but for H's lead, which is ours
/// (60 ms, params/sac.yaml) and the paper's under `with_paper_lead`.
#[test]
fn shipped_parameters_are_the_papers() {
    let ours = SacConfig::shipped();
    for arm in Side::BOTH {
        ArmSac::new(ours.arm(arm)).unwrap();
        assert_eq!(ours.arm(arm).s1.compensator.d_s[(0, 0)], 0.06);
        for s in &ours.arm(arm).s2_to_s4 {
            assert_eq!(s.compensator.d_s.as_slice(), &[-0.06, 0.06, 0.06, 0.06]);
        }
    }
    let cfg = SacConfig::shipped().with_paper_lead();
    for arm in Side::BOTH {
        ArmSac::new(cfg.arm(arm)).unwrap();
        let a = cfg.arm(arm);
        assert_eq!(a.s1.control_period_s, 0.01);
        assert_eq!(a.s1.reference.a_r_per_s, -2.0);
        assert_eq!(a.s1.reference.b_r, 1.0);
        assert_eq!(a.s1.reference.hold, Hold::FirstOrder);
        assert_eq!(a.s1.adaptation.leak_target, LeakTarget::Zero);
        assert_eq!(a.s1.compensator.k[(0, 0)], 1.0);
        assert_eq!(a.s1.compensator.d_s[(0, 0)], 0.001);
        assert_eq!(a.s1.initial_gain.as_slice(), &[-8.0, 0.0, 0.0]);
        assert_eq!(a.s1.adaptation.gamma_i.as_slice(), &[1500.0, 0.1, 0.1]);
        assert_eq!(a.s1.adaptation.integrator_gain[0], 3.0);
        let sigmas: Vec<f64> = a
            .s2_to_s4
            .iter()
            .map(|p| p.adaptation.sigma_per_s)
            .collect();
        assert_eq!(sigmas, [0.1, 0.2, 0.2]);
        assert_eq!(a.s1.adaptation.sigma_per_s, 0.01);
        for p in &a.s2_to_s4 {
            assert_eq!(
                p.compensator.k,
                SMatrix::<f64, 2, 2>::new(-1.0, 1.0, 1.0, 1.0)
            );
            assert_eq!(
                p.compensator.d_s,
                SMatrix::<f64, 2, 2>::new(-0.01, 0.01, 0.01, 0.01)
            );
            assert!(p.adaptation.gamma_p.iter().all(|&g| g == 0.1));
        }
    }
    let (l, r) = (&cfg.left, &cfg.right);
    let gi = |p: &pneumarm_sac::SubsystemParams<2, 6>| {
        [p.adaptation.gamma_i[0], p.adaptation.gamma_i[1]]
    };
    let ig = |p: &pneumarm_sac::SubsystemParams<2, 6>| {
        [
            p.adaptation.integrator_gain[0],
            p.adaptation.integrator_gain[1],
        ]
    };
    let k0 =
        |p: &pneumarm_sac::SubsystemParams<2, 6>| [p.initial_gain[(0, 0)], p.initial_gain[(1, 1)]];
    assert_eq!(
        l.s2_to_s4.map(|p| gi(&p)),
        [[1500.0, 1500.0], [1500.0, 800.0], [1000.0, 800.0]]
    );
    assert_eq!(
        r.s2_to_s4.map(|p| gi(&p)),
        [[1000.0, 1000.0], [500.0, 300.0], [300.0, 300.0]]
    );
    assert_eq!(
        l.s2_to_s4.map(|p| ig(&p)),
        [[5.0, 5.0], [4.0, 4.0], [2.0, 1.0]]
    );
    assert_eq!(
        r.s2_to_s4.map(|p| ig(&p)),
        [[5.0, 5.0], [2.0, 2.0], [2.0, 2.0]]
    );
    assert_eq!(
        l.s2_to_s4.map(|p| k0(&p)),
        [[-8.0, -8.0], [-5.0, -7.0], [-3.0, -3.0]]
    );
    assert_eq!(
        r.s2_to_s4.map(|p| k0(&p)),
        [[-6.0, -8.0], [-6.0, -5.0], [-5.0, -5.0]]
    );
    // K(0) acts on e only.
    for p in l.s2_to_s4.iter().chain(&r.s2_to_s4) {
        assert_eq!(p.initial_gain.columns(2, 4).amax(), 0.0);
        assert_eq!(p.initial_gain[(0, 1)], 0.0);
        assert_eq!(p.initial_gain[(1, 0)], 0.0);
    }
}

/// The nominal plant in params/sac.yaml is the shipped robot's: M̃ = diag of the URDF's M(θ₀)
/// at the plant's initial pose plus the sprockets (2 I_s, or I_s at the shoulder), V = c1 + c2 +
/// c_out, A·r = 2·A1·r, from params/plant.yaml, to 0.1 %. Also prints the range of M's
/// diagonal over random poses within the limits (the inertia the adaptation has to cope with).
#[test]
fn nominal_plant_matches_the_urdf_and_the_plant_parameters() {
    let plant: serde_norway::Value = serde_norway::from_str(PLANT_YAML).unwrap();
    let pp = &plant["/**"]["ros__parameters"];
    let q0: Vec<f64> = pp["initial_joint_positions_rad"]
        .as_sequence()
        .unwrap()
        .iter()
        .map(|v| v.as_f64().unwrap())
        .collect();
    let q0 = JointVector::from_column_slice(&q0);
    let f = |a: &serde_norway::Value, k: &str| a[k].as_f64().unwrap();
    let cfg = SacConfig::shipped();
    for side in Side::BOTH {
        let model = ArmModel::from_description(side).unwrap();
        let m = model.mass_matrix(&q0);
        let a = cfg.arm(side);
        for j in 1..=4 {
            let act = &pp["actuators"][format!("s{j}").as_str()];
            let r = f(act, "sprocket_radius_m");
            let bore = f(act, "bore_m");
            let rod = f(act, "rod_m");
            let i_s = f(act, "wheel_inertia_kg_m2") + f(act, "rod_chain_mass_kg") * r * r;
            // A line is a cap-side and a rod-side chamber: A1 = 2 A_cap − A_rod.
            let cap = std::f64::consts::PI * bore * bore / 4.0;
            let a1 = 2.0 * cap - std::f64::consts::PI * rod * rod / 4.0;
            let ar = 2.0 * a1 * r;
            // The two cylinders' seals at the sprocket: viscous 2 c_seal r², Coulomb
            // 2 p_coulomb A_cap r.
            let sprocket_viscous = 2.0 * f(act, "seal_viscous_n_s_per_m") * r * r;
            let sprocket_coulomb = 2.0 * f(act, "seal_coulomb_pa") * cap * r;
            let c = 2.0 * sprocket_viscous + f(act, "output_viscous_nm_s_per_rad");
            println!(
                "s{j}: inertia {:?}, viscous {:.4} (s1 {:.4}), A r {ar:.5e}, sprocket Coulomb \
                 {sprocket_coulomb:.3}",
                if j == 1 {
                    vec![m[(0, 0)] + i_s]
                } else {
                    vec![
                        m[(2 * j - 3, 2 * j - 3)] + 2.0 * i_s,
                        m[(2 * j - 2, 2 * j - 2)] + 2.0 * i_s,
                    ]
                },
                c,
                sprocket_viscous
            );
            let close = |x: f64, y: f64| (x - y).abs() <= 1e-3 * y.abs();
            if j == 1 {
                let n = &a.s1.nominal;
                let want = m[(0, 0)] + i_s;
                assert!(
                    close(n.inertia_kg_m2[0], want),
                    "s1 {} vs {want}",
                    n.inertia_kg_m2[0]
                );
                assert!(close(n.twin_cylinder_torque_per_pa_nm_per_pa, ar));
                assert!(close(n.viscous_nm_s_per_rad[0], sprocket_viscous));
            } else {
                let n = &a.s2_to_s4[j - 2].nominal;
                let (b, rr) = (2 * j - 3, 2 * j - 2);
                let want = Vector2::new(m[(b, b)] + 2.0 * i_s, m[(rr, rr)] + 2.0 * i_s);
                for k in 0..2 {
                    assert!(
                        close(n.inertia_kg_m2[k], want[k]),
                        "s{j}[{k}] {} vs {}",
                        n.inertia_kg_m2[k],
                        want[k]
                    );
                    assert!(close(n.viscous_nm_s_per_rad[k], c), "s{j} viscous");
                }
                assert!(
                    close(n.twin_cylinder_torque_per_pa_nm_per_pa, ar),
                    "s{j} A r"
                );
            }
            let n = if j == 1 {
                a.s1.nominal.sprocket_coulomb_nm
            } else {
                a.s2_to_s4[j - 2].nominal.sprocket_coulomb_nm
            };
            let out = if j == 1 {
                a.s1.nominal.output_coulomb_nm
            } else {
                a.s2_to_s4[j - 2].nominal.output_coulomb_nm
            };
            assert!(close(n, sprocket_coulomb), "s{j} sprocket Coulomb {n}");
            assert_eq!(out, f(act, "output_coulomb_nm"), "s{j} output Coulomb");
        }
        if side == Side::Left {
            let lim = *model.limits();
            let (mut lo, mut hi) = ([f64::INFINITY; 7], [0.0f64; 7]);
            let mut s: u64 = 7;
            for _ in 0..5000 {
                let q = JointVector::from_fn(|i, _| {
                    s = s
                        .wrapping_mul(6_364_136_223_846_793_005)
                        .wrapping_add(1_442_695_040_888_963_407);
                    let u = (s >> 11) as f64 / (1u64 << 53) as f64;
                    lim[i].lower + u * (lim[i].upper - lim[i].lower)
                });
                let m = model.mass_matrix(&q);
                for i in 0..7 {
                    lo[i] = lo[i].min(m[(i, i)]);
                    hi[i] = hi[i].max(m[(i, i)]);
                }
            }
            println!(
                "diag M over random poses: min {lo:.4?}\n                          max {hi:.4?}"
            );
        }
    }
}

/// Unknown keys, at the top, in a shared block and in an arm's block, are rejected naming
/// the key.
#[test]
fn unknown_keys_are_rejected() {
    let e = err(&DEFAULT_YAML.replace(
        "    control_period_s: 0.01",
        "    control_period_s: 0.01\n    control_perod_s: 0.02",
    ));
    assert!(e.contains("control_perod_s"), "{e}");
    let e = err(&DEFAULT_YAML.replace("      b_r: 1.0", "      b_r: 1.0\n      c_r: 1.0"));
    assert!(e.contains("reference_model") && e.contains("c_r"), "{e}");
    let e = err(&DEFAULT_YAML.replacen(
        "        sigma_per_s: 0.2\n",
        "        sigma_per_s: 0.2\n        gamma_x: [1.0]\n",
        1,
    ));
    assert!(e.contains("left.s3") && e.contains("gamma_x"), "{e}");
}

/// Missing keys and wrong types name the key path.
#[test]
fn missing_keys_and_wrong_types_name_the_key() {
    let e = err(&DEFAULT_YAML.replace("    delta_p_max_pa: 392000.0\n", ""));
    assert!(e.contains("delta_p_max_pa"), "{e}");
    let e = err(&DEFAULT_YAML.replace("      hold: first_order", "      hold: third_order"));
    assert!(e.contains("hold") && e.contains("third_order"), "{e}");
    let e = err(&DEFAULT_YAML.replacen("        sigma_per_s: 0.1", "        sigma_per_s: fast", 1));
    assert!(e.contains("left.s2.sigma_per_s"), "{e}");
}

/// Wrong lengths and out-of-range values are refused with the key, the value and why.
#[test]
fn wrong_lengths_and_ranges_name_the_key() {
    let e = err(&DEFAULT_YAML.replacen(
        "gamma_i_kgf_per_cm2_per_rad3_s: [500.0, 300.0, 0.1, 0.1, 0.1, 0.1]",
        "gamma_i_kgf_per_cm2_per_rad3_s: [500.0, 300.0, 0.1, 0.1, 0.1]",
        1,
    ));
    assert!(
        e.contains("right.s3.gamma_i_kgf_per_cm2_per_rad3_s")
            && e.contains("5 values: must have 6"),
        "{e}"
    );
    let e = err(&DEFAULT_YAML.replacen(
        "initial_gain_kgf_per_cm2_per_rad: [-8.0, 0.0, 0.0]",
        "initial_gain_kgf_per_cm2_per_rad: [-8.0, 0.0]",
        1,
    ));
    assert!(
        e.contains("left.s1.initial_gain_kgf_per_cm2_per_rad"),
        "{e}"
    );
    let e = err(&DEFAULT_YAML.replacen("        sigma_per_s: 0.2", "        sigma_per_s: -0.2", 1));
    assert!(
        e.contains("left.s3.sigma_per_s") && e.contains("-0.2"),
        "{e}"
    );
    let e = err(&DEFAULT_YAML.replace("a_r_per_s: -2.0", "a_r_per_s: 2.0"));
    assert!(e.contains("reference_model.a_r_per_s"), "{e}");
    let e = err(&DEFAULT_YAML.replacen(
        "integrator_gain_kgf_per_cm2_per_rad_s: [2.0, 1.0]",
        "integrator_gain_kgf_per_cm2_per_rad_s: [2.0, -1.0]",
        1,
    ));
    assert!(e.contains("left.s4.integrator_gain"), "{e}");
    let e = err(&DEFAULT_YAML.replace(
        "s4: {inertia_kg_m2: [0.023356, 0.001716]",
        "s4: {inertia_kg_m2: [0.023356, 0.0]",
    ));
    assert!(e.contains("nominal_plant.s4.inertia_kg_m2"), "{e}");
    let e = err(&DEFAULT_YAML.replace("delta_p_max_pa: 392000.0", "delta_p_max_pa: .nan"));
    assert!(e.contains("delta_p_max_pa"), "{e}");
    println!("{e}");
}

/// The declarations are the parameters: params/sac.yaml holds exactly the declared defaults
/// (the core's and the node's own), each parameter is declared once, and the read-only ones
/// are the declared ones.
#[test]
fn the_shipped_file_holds_the_declared_defaults() {
    let declared = SacParams::declared_defaults();
    assert_eq!(SacParams::from_yaml(DEFAULT_YAML).unwrap(), declared);
    assert_eq!(
        SacConfig::from_params(&declared).unwrap(),
        SacConfig::shipped()
    );
    let node = pneumarm_node::NodeIdentity::new("sac_controller", "/left_arm").unwrap();
    let mut file = pneumarm_node::Parameters::new(&node);
    file.add_file_text("params/sac.yaml", DEFAULT_YAML).unwrap();
    let own: NodeParams = file.typed_only(&NodeParams::keys()).unwrap();
    assert_eq!(own, NodeParams::declared_defaults());
    let params: Vec<_> = SacParams::tables()
        .iter()
        .chain([&NodeParams::PARAMS])
        .flat_map(|t| t.iter())
        .copied()
        .collect();
    let names: Vec<&str> = params.iter().map(|p| p.name).collect();
    let mut unique = names.clone();
    unique.sort_unstable();
    unique.dedup();
    assert_eq!(unique.len(), names.len(), "declared once: {names:?}");
    // Every key of the shipped file has a declaration (per subsystem and arm through `*`).
    let mut flat = pneumarm_node::param_service::flatten(&file);
    flat.remove("use_sim_time");
    for key in flat.keys() {
        assert!(
            pneumarm_param::find(&params, key).is_some(),
            "{key} is not declared"
        );
    }
    assert_eq!(flat.len(), 87, "{:?}", flat.keys());
    let read_only: Vec<&str> = params
        .iter()
        .filter(|p| p.read_only)
        .map(|p| p.name)
        .collect();
    assert_eq!(
        read_only,
        [
            "control_period_s",
            "reference_model.a_r_per_s",
            "reference_model.b_r",
            "reference_model.hold",
            "arm",
            "subsystems",
            "wait_for_bridge"
        ]
    );
    assert!(params.iter().all(|p| !p.doc.trim().is_empty()));
}

/// A refusal holds the parameter's name and the values involved.
#[test]
fn refusals_hold_the_offending_values() {
    let mut p = SacParams::declared_defaults();
    p.right.s2.gamma_i_kgf_per_cm2_per_rad3_s[4] = -1.0;
    let e = SacConfig::from_params(&p).unwrap_err();
    assert!(
        matches!(&e, ParamError::Invalid(CheckError::OutOfRange { name, value, .. })
            if name == "right.s2.gamma_i_kgf_per_cm2_per_rad3_s[4]" && *value == -1.0),
        "{e:?}"
    );
    let mut p = SacParams::declared_defaults();
    p.compensator.s4.d_s = vec![0.06, -0.06, -0.06, -0.06];
    match SacConfig::from_params(&p).unwrap_err() {
        ParamError::Condition(c) => {
            assert_eq!(c.name, "compensator.s4");
            assert_eq!(c.condition, Condition::CbPositive);
            assert_eq!(c.d_s, [0.06, -0.06, -0.06, -0.06]);
            assert_eq!(c.k, [-1.0, 1.0, 1.0, 1.0]);
            assert!(c.cb_sym_eigenvalues.iter().all(|&l| l < 0.0), "{c:?}");
        }
        other => panic!("{other:?}"),
    }
    let mut p = SacParams::declared_defaults();
    p.reference_model.a_r_per_s = -2000.0;
    assert_eq!(
        SacConfig::from_params(&p).unwrap_err().to_string(),
        "sac parameter reference_model.a_r_per_s: [-2000.0, 0.01]: must be above \
         -10/control_period_s"
    );
    let mut own = NodeParams::declared_defaults();
    assert!(own.checked().is_err(), "no arm");
    own.arm = "left".into();
    assert_eq!(own.checked(), Ok((Side::Left, vec![1, 2, 3, 4])));
    own.subsystems = vec![3, 1, 3];
    assert_eq!(
        own.checked().unwrap_err(),
        CheckError::Inconsistent {
            name: "subsystems".into(),
            values: vec![3.0, 1.0, 3.0],
            rule: "each subsystem once",
        }
    );
    own.subsystems = vec![5];
    assert_eq!(
        own.checked().unwrap_err().to_string(),
        "subsystems[0]: 5: must be in 1..=4"
    );
}
