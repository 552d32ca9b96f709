//! `report BAG_DIR [--out DIR] [--control-period S] [--ball-radius M] [--drop-margin M]`:
//! plots and the run summary of a recorded bag (see the crate docs for the definitions).

use std::path::PathBuf;
use std::process::ExitCode;

use pneumarm_report::{default_out_dir, run, Options};

const USAGE: &str = "usage: report BAG_DIR [--out DIR] [--control-period S] [--ball-radius M] \
                     [--drop-margin M]\n\
  BAG_DIR           rosbag2 directory (metadata.yaml + .mcap) or one .mcap file\n\
  --out DIR         output folder (default: the bag's parent folder)\n\
  --control-period  control period in s (default 0.01)\n\
  --ball-radius     ball radius in m (default 0.11)\n\
  --drop-margin     drop below the start height that counts as fallen, m (default 0.05)";

fn parse() -> Result<(PathBuf, Option<PathBuf>, Options), String> {
    let mut args = std::env::args().skip(1);
    let mut bag = None;
    let mut out = None;
    let mut opt = Options::default();
    while let Some(a) = args.next() {
        let mut value = |name: &str| args.next().ok_or(format!("{name} needs a value"));
        let mut number = |name: &str| -> Result<f64, String> {
            let v = value(name)?;
            let x: f64 = v
                .parse()
                .map_err(|_| format!("{name}: not a number: {v}"))?;
            if x.is_finite() && x > 0.0 {
                Ok(x)
            } else {
                Err(format!("{name}: must be positive: {v}"))
            }
        };
        match a.as_str() {
            "-h" | "--help" => return Err(String::new()),
            "--out" => out = Some(PathBuf::from(value("--out")?)),
            "--control-period" => opt.control_period_s = number("--control-period")?,
            "--ball-radius" => opt.ball_radius_m = number("--ball-radius")?,
            "--drop-margin" => opt.drop_margin_m = number("--drop-margin")?,
            s if s.starts_with('-') => return Err(format!("unknown option {s}")),
            s if bag.is_none() => bag = Some(PathBuf::from(s)),
            s => return Err(format!("unexpected argument {s}")),
        }
    }
    let bag = bag.ok_or("missing BAG_DIR")?;
    Ok((bag, out, opt))
}

fn main() -> ExitCode {
    let (bag, out, opt) = match parse() {
        Ok(x) => x,
        Err(e) => {
            if e.is_empty() {
                println!("{USAGE}");
                return ExitCode::SUCCESS;
            }
            eprintln!("report: {e}\n{USAGE}");
            return ExitCode::from(2);
        }
    };
    let out = out.unwrap_or_else(|| default_out_dir(&bag));
    match run(&bag, &out, &opt) {
        Ok(report) => {
            print!("{}", report.summary.to_text());
            for f in &report.files {
                println!("wrote {}", f.display());
            }
            ExitCode::SUCCESS
        }
        Err(e) => {
            eprintln!("report: {e}");
            ExitCode::FAILURE
        }
    }
}
