//! Parameter files and overrides: layering, node matching and error messages.

use std::path::PathBuf;

use pneumarm_node::args::RosArgs;
use pneumarm_node::names::NodeIdentity;
use pneumarm_node::params::Parameters;
use serde::Deserialize;

#[derive(Debug, Deserialize, PartialEq)]
#[serde(deny_unknown_fields)]
struct Pressure {
    tau_s: f64,
    supply_pa: f64,
}

#[derive(Debug, Deserialize, PartialEq)]
#[serde(deny_unknown_fields)]
struct PlantNode {
    pressure: Pressure,
    #[serde(default)]
    stepped: bool,
    gains: Vec<f64>,
}

/// A scratch directory with files, removed at the end.
struct Dir(PathBuf);

impl Dir {
    fn new(tag: &str) -> Dir {
        let d = std::env::temp_dir().join(format!("pneumarm_params_{tag}_{}", std::process::id()));
        std::fs::create_dir_all(&d).unwrap();
        Dir(d)
    }
    fn file(&self, name: &str, text: &str) -> String {
        let p = self.0.join(name);
        std::fs::write(&p, text).unwrap();
        p.display().to_string()
    }
}

impl Drop for Dir {
    fn drop(&mut self) {
        let _ = std::fs::remove_dir_all(&self.0);
    }
}

const BASE: &str = "
/**:
  ros__parameters:
    use_sim_time: false
    pressure: {tau_s: 0.05, supply_pa: 6.0e5}
    gains: [1, 2.5]
/other:
  ros__parameters:
    pressure: {tau_s: 99.0}
";

fn load(node: &NodeIdentity, cmd: &str) -> Result<Parameters, pneumarm_node::ParamError> {
    let args = RosArgs::parse(cmd.split_whitespace()).unwrap();
    Parameters::load(node, &args)
}

#[test]
fn layering_and_matching() {
    let d = Dir::new("layering");
    let base = d.file("base.yaml", BASE);
    let over = d.file(
        "over.yaml",
        "
plant:
  ros__parameters:
    pressure.tau_s: 0.07
/sim:
  plant:
    ros__parameters:
      stepped: true
/**/plant:
  ros__parameters:
    use_sim_time: true
",
    );
    let plant = NodeIdentity::new("plant", "/").unwrap();
    let p = load(
        &plant,
        &format!("--ros-args --params-file {base} --params-file {over}"),
    )
    .unwrap();
    let t: PlantNode = p.typed().unwrap();
    assert_eq!(
        t,
        PlantNode {
            pressure: Pressure {
                tau_s: 0.07,
                supply_pa: 6.0e5
            },
            stepped: false,
            gains: vec![1.0, 2.5],
        }
    );
    assert!(p.use_sim_time().unwrap());
    let origins: Vec<(&str, &str)> = p.sources().collect();
    assert!(
        origins.contains(&("pressure.tau_s", over.as_str())),
        "{origins:?}"
    );
    assert!(
        origins.contains(&("pressure.supply_pa", base.as_str())),
        "{origins:?}"
    );

    // The same files for /sim/plant: the nested namespace section applies too.
    let sim = NodeIdentity::new("plant", "/sim").unwrap();
    let p = load(
        &sim,
        &format!("--ros-args --params-file {base} --params-file {over} -p gains:=[3]"),
    )
    .unwrap();
    let t: PlantNode = p.typed().unwrap();
    assert!(t.stepped);
    // "plant:" is "/plant", not "/sim/plant".
    assert_eq!(t.pressure.tau_s, 0.05);
    assert_eq!(t.gains, [3.0]);

    // -p overrides every file; a node-prefixed -p applies to its node only.
    let p = load(
        &plant,
        &format!(
            "--ros-args --params-file {base} -p pressure.tau_s:=0.2 -p other:pressure.tau_s:=7"
        ),
    )
    .unwrap();
    assert_eq!(p.typed::<PlantNode>().unwrap().pressure.tau_s, 0.2);
    assert!(!p.use_sim_time().unwrap());
    assert_eq!(
        p.get("pressure.tau_s"),
        Some(&serde_norway::Value::from(0.2))
    );

    // Built-in defaults sit under everything.
    let args = RosArgs::parse(["--ros-args", "-p", "stepped:=true"]).unwrap();
    let p = Parameters::load_with_defaults(&plant, &args, "built-in defaults", BASE).unwrap();
    let t: PlantNode = p.typed().unwrap();
    assert!(t.stepped);
    assert_eq!(t.pressure.tau_s, 0.05);
}

#[test]
fn errors_name_file_node_and_key() {
    let d = Dir::new("errors");
    let base = d.file("base.yaml", BASE);
    let plant = NodeIdentity::new("plant", "/").unwrap();

    let bad = d.file(
        "bad_type.yaml",
        "/plant:\n  ros__parameters:\n    pressure:\n      tau_s: x\n",
    );
    let e = load(
        &plant,
        &format!("--ros-args --params-file {base} --params-file {bad}"),
    )
    .unwrap()
    .typed::<PlantNode>()
    .unwrap_err();
    assert_eq!(
        e.to_string(),
        format!("{bad}: node plant: key pressure.tau_s: expected a number, got \"x\"")
    );

    let unknown = d.file(
        "unknown.yaml",
        "/**:\n  ros__parameters:\n    pressure:\n      tau: 1.0\n",
    );
    let e = load(
        &plant,
        &format!("--ros-args --params-file {base} --params-file {unknown}"),
    )
    .unwrap()
    .typed::<PlantNode>()
    .unwrap_err();
    let s = e.to_string();
    assert!(
        s.starts_with(&format!(
            "{unknown}: node plant: key pressure.tau: unknown key"
        )),
        "{s}"
    );

    let e = load(
        &plant,
        &format!("--ros-args --params-file {base} -p typo:=1"),
    )
    .unwrap()
    .typed::<PlantNode>()
    .unwrap_err();
    let s = e.to_string();
    assert!(
        s.starts_with("command line (-p typo:=1): node plant: key typo: unknown key"),
        "{s}"
    );

    let e = load(
        &plant,
        &format!("--ros-args --params-file {base} -p gains:=[1,x]"),
    )
    .unwrap()
    .typed::<PlantNode>()
    .unwrap_err();
    let s = e.to_string();
    assert!(
        s.starts_with(
            "command line (-p gains:=[1,x]): node plant: key gains[1]: expected a number"
        ),
        "{s}"
    );

    let missing = d.file(
        "missing.yaml",
        "/plant:\n  ros__parameters:\n    gains: []\n    pressure: {tau_s: 1.0}\n",
    );
    let e = load(&plant, &format!("--ros-args --params-file {missing}"))
        .unwrap()
        .typed::<PlantNode>()
        .unwrap_err();
    let s = e.to_string();
    assert!(
        s.starts_with(&format!("{missing}: node plant: key pressure")) && s.contains("supply_pa"),
        "{s}"
    );

    let e = load(&plant, "--ros-args -p use_sim_time:=1")
        .unwrap()
        .use_sim_time()
        .unwrap_err();
    assert_eq!(e.to_string(), "command line (-p use_sim_time:=1): node plant: key use_sim_time: expected true or false, got 1");

    // A range check after typing names the right origin too.
    let p = load(&plant, &format!("--ros-args --params-file {base}")).unwrap();
    let e = p.error_at("pressure.supply_pa", "must exceed the atmosphere");
    assert_eq!(
        e.to_string(),
        format!("{base}: node plant: key pressure.supply_pa: must exceed the atmosphere")
    );
}

#[test]
fn file_errors() {
    let d = Dir::new("files");
    let plant = NodeIdentity::new("plant", "/").unwrap();
    let nofile = d.0.join("nope.yaml").display().to_string();
    let e = load(&plant, &format!("--ros-args --params-file {nofile}")).unwrap_err();
    assert!(
        e.to_string()
            .starts_with(&format!("{nofile}: cannot read:")),
        "{e}"
    );

    let yaml = d.file("yaml.yaml", "/**:\n  ros__parameters: [\n");
    let e = load(&plant, &format!("--ros-args --params-file {yaml}")).unwrap_err();
    assert!(
        e.to_string()
            .starts_with(&format!("{yaml}: not valid YAML:")),
        "{e}"
    );

    let shape = d.file("shape.yaml", "/**:\n  not_params: 3\n");
    let e = load(&plant, &format!("--ros-args --params-file {shape}")).unwrap_err();
    assert!(
        e.to_string()
            .starts_with(&format!("{shape}: key /**/not_params:")),
        "{e}"
    );

    let top = d.file("top.yaml", "ros__parameters: {a: 1}\n");
    assert!(load(&plant, &format!("--ros-args --params-file {top}")).is_err());

    let list = d.file("list.yaml", "- 1\n- 2\n");
    assert!(load(&plant, &format!("--ros-args --params-file {list}")).is_err());

    let section = d.file("section.yaml", "/plant:\n  ros__parameters: 5\n");
    let e = load(&plant, &format!("--ros-args --params-file {section}")).unwrap_err();
    assert!(
        e.to_string()
            .starts_with(&format!("{section}: node plant:")),
        "{e}"
    );

    // An empty file, and a file for other nodes only, give nothing.
    let empty = d.file("empty.yaml", "");
    let p = load(&plant, &format!("--ros-args --params-file {empty}")).unwrap();
    assert!(p.values().is_empty());
}

#[test]
fn split_structs() {
    #[derive(Debug, Deserialize)]
    #[serde(deny_unknown_fields)]
    struct Shell {
        #[serde(default)]
        stepped: bool,
    }
    #[derive(Debug, Deserialize)]
    #[serde(deny_unknown_fields)]
    struct Core {
        pressure: Pressure,
        gains: Vec<f64>,
    }
    let plant = NodeIdentity::new("plant", "/").unwrap();
    let args = RosArgs::parse(["--ros-args", "-p", "stepped:=true"]).unwrap();
    let p = Parameters::load_with_defaults(&plant, &args, "defaults", BASE).unwrap();
    let shell: Shell = p.typed_only(&["stepped"]).unwrap();
    let core: Core = p.typed_except(&["stepped"]).unwrap();
    assert!(shell.stepped);
    assert_eq!(core.gains, [1.0, 2.5]);
    assert_eq!(core.pressure.tau_s, 0.05);
}
