//! The plant's parameters are their declarations: params/plant.yaml holds exactly the
//! declared defaults, every parameter is declared once, and a refusal holds the values
//! involved.

use pneumarm_plant::params::{CheckError, NodeParams, DEFAULT_YAML};
use pneumarm_plant::PlantParams;

#[test]
fn the_shipped_file_holds_the_declared_defaults() {
    let declared = PlantParams::declared_defaults();
    assert_eq!(PlantParams::shipped(), declared);
    assert_eq!(declared.clone().validated(), Ok(declared));
    // The four actuators are one shape with defaults each.
    let shipped = PlantParams::shipped();
    assert_eq!(
        shipped.actuators.all().map(|a| a.bore_m),
        [0.050, 0.063, 0.032, 0.020]
    );
    let params: Vec<_> = PlantParams::tables()
        .iter()
        .flat_map(|t| t.iter())
        .copied()
        .collect();
    let names: Vec<&str> = params.iter().map(|p| p.name).collect();
    assert_eq!(names.len(), 67, "{names:?}");
    let mut unique = names.clone();
    unique.sort_unstable();
    unique.dedup();
    assert_eq!(unique.len(), names.len(), "declared once: {names:?}");
    for name in [
        "dt_s",
        "pneumatics.model",
        "pneumatics.gas.polytropic_exponent",
        "pneumatics.board.adc_bits",
        "actuators.*.valve_sonic_conductance_dm3_per_s_bar",
        "ball.stand_pins.circle_centre_m",
        "sensor.noise_seed",
    ] {
        assert!(names.contains(&name), "{name}");
    }
    assert!(params
        .iter()
        .all(|p| p.read_only && !p.doc.trim().is_empty()));
    // Every key of the shipped file has a declaration (actuators' through `*`).
    let node = pneumarm_node::NodeIdentity::new("plant", "/").unwrap();
    let mut file = pneumarm_node::Parameters::new(&node);
    file.add_file_text("params/plant.yaml", DEFAULT_YAML)
        .unwrap();
    let mut flat = pneumarm_node::param_service::flatten(&file);
    flat.remove("use_sim_time");
    assert_eq!(flat.len(), 3 * 15 + names.len(), "{:?}", flat.keys());
    for key in flat.keys() {
        assert!(
            pneumarm_param::find(&params, key).is_some(),
            "{key} is not declared"
        );
    }
    let own = NodeParams::declared_defaults();
    assert_eq!(own, NodeParams::default());
    assert_eq!(own.steps_per_publish(shipped.dt_s), Ok(10));
}

#[test]
fn refused_parameters_hold_the_offending_values() {
    let mut p = PlantParams::shipped();
    p.actuators.s3.bore_m = 0.25;
    let e = p.validated().unwrap_err();
    assert!(
        matches!(&e, CheckError::OutOfRange { name, value, .. }
            if name == "actuators.s3.bore_m" && *value == 0.25),
        "{e:?}"
    );
    assert_eq!(
        e.to_string(),
        "actuators.s3.bore_m: 0.25: must be in (0, 0.2) m"
    );

    let mut p = PlantParams::shipped();
    p.actuators.s4.rod_m = 0.03;
    assert_eq!(
        p.validated().unwrap_err(),
        CheckError::NotBelow {
            name: "actuators.s4.rod_m".into(),
            value: 0.03,
            bound_name: "actuators.s4.bore_m".into(),
            bound: 0.020,
        }
    );

    let mut p = PlantParams::shipped();
    p.pneumatics.p0_pa = 900_000.0;
    assert_eq!(
        p.validated().unwrap_err().to_string(),
        "pneumatics.p0_pa: 900000: must be below pneumatics.supply_pa = 801325"
    );

    let mut p = PlantParams::shipped();
    p.pneumatics.board.period_s = 0.0025;
    assert_eq!(
        p.validated().unwrap_err(),
        CheckError::Inconsistent {
            name: "pneumatics.board.period_s".into(),
            values: vec![0.0025, 0.001],
            rule: "must be a whole number of plant steps (dt_s)",
        }
    );

    let mut p = PlantParams::shipped();
    p.sensor.torque_bias_nm[1] = f64::NAN;
    assert_eq!(
        p.validated().unwrap_err().name(),
        "sensor.torque_bias_nm[1]"
    );

    let mut p = PlantParams::shipped();
    p.pneumatics.board.adc_bits = 20;
    assert_eq!(
        p.validated().unwrap_err().to_string(),
        "pneumatics.board.adc_bits: 20: must be in 6..=16"
    );

    // From a file: the same refusal, through the file's error.
    let text = DEFAULT_YAML.replace("polytropic_exponent: 1.2", "polytropic_exponent: 1.6");
    let e = PlantParams::from_yaml(&text).unwrap_err();
    assert_eq!(
        e.to_string(),
        "plant parameter pneumatics.gas.polytropic_exponent: 1.6: must be in [1, 1.4]"
    );

    let mut own = NodeParams::declared_defaults();
    own.publish_period_s = 0.0105;
    assert_eq!(
        own.steps_per_publish(0.001),
        Err(CheckError::Inconsistent {
            name: "publish_period_s".into(),
            values: vec![0.0105, 0.001],
            rule: "must be a positive whole multiple of dt_s",
        })
    );
}
