//! The recorder's command line and parameters.

use std::path::PathBuf;

use pneumarm_node::{ParamError, Parameters};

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

/// The node's parameters, declared in the library (`pneumarm_recorder::RecorderParams`).
pub use pneumarm_recorder::RecorderParams as Params;

/// The parameters, checked against their declarations.
pub fn load(p: &Parameters) -> Result<Params, ParamError> {
    let params: Params = p.typed()?;
    params
        .validated()
        .map_err(|e| p.error_at(e.parameter(), e.element_reason()))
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
