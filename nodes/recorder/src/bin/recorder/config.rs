//! The recorder's command line and parameters.

use std::path::PathBuf;

use pneumarm_node::{ParamError, Parameters};
use serde::Deserialize;

/// The usage text for `--help`.
pub const USAGE: &str = "\
usage: recorder --output DIR [--topics TOPIC,TOPIC,...] [--ros-args ...]

Records the pneumarm topics (docs/TOPICS.md) into a rosbag2 bag: DIR/metadata.yaml and
DIR/<name>_0.mcap (zstd chunks), and DIR/recorder_report.json with what was received and lost.
Stops on SIGINT or SIGTERM and finishes the file.

  --output DIR         the bag directory to create (must not exist, or be empty)
  --topics LIST        record only these topics (names as in docs/TOPICS.md; default: all)
  --ros-args ...       -r __node:=, -r FROM:=TO, -p NAME:=VALUE, --params-file FILE,
                       --log-level LEVEL

With use_sim_time the log time of a message is simulated time: its own stamp (header stamp,
/clock value, first /tf stamp), or for unstamped messages the latest /clock; two lock-step
runs then give the same recording per topic. Otherwise it is the wall-clock receive time.
The publish time is the message's stamp where it has one, else its log time.

Parameters:
  chunk_size_kib       uncompressed MCAP chunk size, KiB (default 64)
  flush_period_s       an open chunk is written out when this old, s (default 0.5)
  queue_depth          keep-last depth of every subscription (default 1000)
  use_sim_time         standard (default false)
";

/// The node's own command-line arguments (before `--ros-args`) past `--help`.
#[derive(Debug, Clone, PartialEq)]
pub struct OwnArgs {
    /// `--output DIR`.
    pub output: PathBuf,
    /// `--topics a,b`.
    pub topics: Option<Vec<String>>,
}

impl OwnArgs {
    /// Parses the node's own arguments.
    pub fn parse(args: &[String]) -> Result<OwnArgs, String> {
        let (mut output, mut topics) = (None, None);
        let mut it = args.iter();
        while let Some(a) = it.next() {
            match a.as_str() {
                "--output" | "-o" => {
                    let v = it.next().ok_or("--output needs a directory")?;
                    output = Some(PathBuf::from(v));
                }
                "--topics" => {
                    let v = it.next().ok_or("--topics needs a comma-separated list")?;
                    let list: Vec<String> = v
                        .split(',')
                        .map(str::trim)
                        .filter(|s| !s.is_empty())
                        .map(String::from)
                        .collect();
                    if list.is_empty() {
                        return Err("--topics: empty list".to_string());
                    }
                    topics = Some(list);
                }
                other => return Err(format!("unknown argument {other:?} (see --help)")),
            }
        }
        let output = output.ok_or("--output DIR is required (see --help)")?;
        Ok(OwnArgs { output, topics })
    }
}

/// The node's parameters.
#[derive(Debug, Clone, Deserialize)]
#[serde(deny_unknown_fields)]
pub struct Params {
    /// Uncompressed chunk size, KiB.
    #[serde(default = "default_chunk_size_kib")]
    pub chunk_size_kib: u64,
    /// Flush period, s.
    #[serde(default = "default_flush_period_s")]
    pub flush_period_s: f64,
    /// Keep-last depth of the subscriptions.
    #[serde(default = "default_queue_depth")]
    pub queue_depth: usize,
}

fn default_chunk_size_kib() -> u64 {
    64
}

fn default_flush_period_s() -> f64 {
    0.5
}

fn default_queue_depth() -> usize {
    1000
}

/// The parameters, checked.
pub fn load(p: &Parameters) -> Result<Params, ParamError> {
    let params: Params = p.typed()?;
    if !(1..=64 * 1024).contains(&params.chunk_size_kib) {
        return Err(p.error_at(
            "chunk_size_kib",
            format!("{}: must be 1 to 65536", params.chunk_size_kib),
        ));
    }
    let f = params.flush_period_s;
    if !(f.is_finite() && f > 0.0 && f <= 60.0) {
        return Err(p.error_at("flush_period_s", format!("{f}: must be in (0, 60]")));
    }
    if !(1..=1_000_000).contains(&params.queue_depth) {
        return Err(p.error_at(
            "queue_depth",
            format!("{}: must be 1 to 1000000", params.queue_depth),
        ));
    }
    Ok(params)
}

#[cfg(test)]
mod tests {
    use super::*;

    fn own(s: &str) -> Result<OwnArgs, String> {
        OwnArgs::parse(&s.split_whitespace().map(String::from).collect::<Vec<_>>())
    }

    #[test]
    fn own_arguments() {
        let a = own("--output bag --topics /clock,/tf").unwrap();
        assert_eq!(a.output, PathBuf::from("bag"));
        assert_eq!(
            a.topics,
            Some(vec!["/clock".to_string(), "/tf".to_string()])
        );
        assert!(own("").is_err());
        assert!(own("--output").is_err());
        assert!(own("--output x --topics ,").is_err());
        assert!(own("--output x --fast").is_err());
    }
}
