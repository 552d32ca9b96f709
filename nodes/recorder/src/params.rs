//! The recorder node's parameters, declared once (`pneumarm_param`): their ranges, the
//! `--help` text's defaults and docs/PARAMETERS.md follow from these declarations.

use pneumarm_param::{declare, Range};
use serde::Deserialize;

pub use pneumarm_param::CheckError;

declare! {
    /// The recorder's parameters (it has no parameter file: a missing one takes its
    /// declared default).
    #[derive(Debug, Clone, PartialEq, Deserialize)]
    #[serde(deny_unknown_fields, default)]
    pub struct RecorderParams {
        /// The uncompressed size at which an MCAP chunk is closed and written out.
        chunk_size_kib: u64 = 64, "KiB", Range::integers(1, 64 * 1024), read_only;
        /// An open chunk is written out when it is this old, so that a killed recorder
        /// loses at most this much.
        flush_period_s: f64 = 0.5, "s", Range::open_closed(0.0, 60.0), read_only;
        /// The keep-last depth of every subscription.
        queue_depth: usize = 1000, "", Range::integers(1, 1_000_000), read_only;
    }
}

impl Default for RecorderParams {
    fn default() -> Self {
        Self::declared_defaults()
    }
}

impl RecorderParams {
    /// Checks every value against its declared range.
    pub fn validated(self) -> Result<Self, CheckError> {
        self.check_ranges()?;
        Ok(self)
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn declared_defaults_and_refusals() {
        let d = RecorderParams::default();
        assert_eq!(
            (d.chunk_size_kib, d.flush_period_s, d.queue_depth),
            (64, 0.5, 1000)
        );
        assert!(d.clone().validated().is_ok());
        let names: Vec<&str> = RecorderParams::PARAMS.iter().map(|p| p.name).collect();
        assert_eq!(names, ["chunk_size_kib", "flush_period_s", "queue_depth"]);
        let mut p = d.clone();
        p.chunk_size_kib = 0;
        assert_eq!(
            p.validated().unwrap_err(),
            CheckError::OutOfRange {
                name: "chunk_size_kib".into(),
                value: 0.0,
                range: Range::integers(1, 65536),
                unit: "KiB",
            }
        );
        let mut p = d.clone();
        p.flush_period_s = 0.0;
        assert_eq!(p.validated().unwrap_err().name(), "flush_period_s");
        let mut p = d;
        p.queue_depth = 1_000_001;
        assert_eq!(
            p.validated().unwrap_err().reason(),
            "1000001: must be in 1..=1000000"
        );
    }
}
