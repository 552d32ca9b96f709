//! The plant node's messages and its checks of the set points, without its transport (the
//! node binary, src/bin/plant.rs, steps the simulated plant and publishes over DDS).

pub mod convert;
pub mod setpoints;
