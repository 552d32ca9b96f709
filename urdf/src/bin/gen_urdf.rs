//! Writes the pneumarm URDF from the arm description parameters.
//!
//! Usage: `gen_urdf [PARAMS_YAML] [OUT_URDF]` — defaults: the parameters built into the crate
//! (`params/arm_description.yaml`) and standard output.

use std::process::ExitCode;

fn main() -> ExitCode {
    let args: Vec<String> = std::env::args().skip(1).collect();
    if args.iter().any(|a| a == "-h" || a == "--help") || args.len() > 2 {
        eprintln!("usage: gen_urdf [PARAMS_YAML] [OUT_URDF]");
        return ExitCode::from(2);
    }
    let (yaml, source) = match args.first() {
        Some(path) => match std::fs::read_to_string(path) {
            Ok(t) => (t, path.clone()),
            Err(e) => {
                eprintln!("gen_urdf: cannot read {path}: {e}");
                return ExitCode::FAILURE;
            }
        },
        None => (
            pneumarm_description::PARAMS_YAML.to_string(),
            "built-in parameters".to_string(),
        ),
    };
    let desc = match pneumarm_description::Description::from_yaml(&yaml) {
        Ok(d) => d,
        Err(e) => {
            eprintln!("gen_urdf: {source}: {e}");
            return ExitCode::FAILURE;
        }
    };
    let urdf = desc.to_urdf();
    match args.get(1) {
        Some(out) => {
            if let Err(e) = std::fs::write(out, urdf) {
                eprintln!("gen_urdf: cannot write {out}: {e}");
                return ExitCode::FAILURE;
            }
        }
        None => print!("{urdf}"),
    }
    ExitCode::SUCCESS
}
