//! The pure core of the `pneumarm` command-line tool (the binary in `src/main.rs` is its DDS
//! shell): its command line ([`args`]), messages as YAML both ways ([`yaml`]), the rate
//! statistics of `topic hz` ([`hz`]), and the QoS, order and clock of `bag play`
//! ([`play`]).
//!
//! The tool shares everything else with the nodes: the message types and their by-name
//! dispatch ([`pneumarm_interfaces::visit_type`]), the DDS participant from the environment,
//! the ROS command line, typed publishers and subscriptions and the graph
//! ([`pneumarm_node`]), the parameter client ([`pneumarm_node::ParamClient`]) and the bag
//! reader ([`pneumarm_recorder::bag_info`]).
#![warn(missing_docs)]

pub mod args;
pub mod hz;
pub mod play;
pub mod sweep;
pub mod yaml;

use std::path::PathBuf;

/// The tool's log file, where the DDS layer's log messages go (see
/// [`pneumarm_node::logging`]): `$XDG_STATE_HOME/pneumarm/cli.log`, else
/// `$HOME/.local/state/pneumarm/cli.log` (an `XDG_STATE_HOME` that is empty or relative is
/// ignored, as the XDG base directory specification says); `None` without either, and the
/// messages are dropped. `lookup` reads the environment (`None`: unset).
pub fn log_file_path(lookup: impl Fn(&str) -> Option<String>) -> Option<PathBuf> {
    let absolute = |v: Option<String>| v.map(PathBuf::from).filter(|p| p.is_absolute());
    let state = absolute(lookup("XDG_STATE_HOME"))
        .or_else(|| absolute(lookup("HOME")).map(|h| h.join(".local").join("state")))?;
    Some(state.join("pneumarm").join("cli.log"))
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn the_log_file_is_in_the_state_directory() {
        let env = |pairs: &'static [(&'static str, &'static str)]| {
            move |name: &str| {
                pairs
                    .iter()
                    .find(|(k, _)| *k == name)
                    .map(|(_, v)| v.to_string())
            }
        };
        assert_eq!(
            log_file_path(env(&[("XDG_STATE_HOME", "/s"), ("HOME", "/h")])),
            Some(PathBuf::from("/s/pneumarm/cli.log"))
        );
        assert_eq!(
            log_file_path(env(&[("HOME", "/h")])),
            Some(PathBuf::from("/h/.local/state/pneumarm/cli.log"))
        );
        assert_eq!(
            log_file_path(env(&[("XDG_STATE_HOME", "rel"), ("HOME", "/h")])),
            Some(PathBuf::from("/h/.local/state/pneumarm/cli.log"))
        );
        assert_eq!(
            log_file_path(env(&[("XDG_STATE_HOME", ""), ("HOME", "/h")])),
            Some(PathBuf::from("/h/.local/state/pneumarm/cli.log"))
        );
        assert_eq!(log_file_path(env(&[])), None);
        assert_eq!(log_file_path(env(&[("HOME", "")])), None);
    }
}
