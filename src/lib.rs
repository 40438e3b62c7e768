//! The `wbhold` application: the commands behind the CLI (`main.rs`) — the seed sweeps of
//! `wbhold run --seeds`, `wbhold serve`, `wbhold ik` and the paper's experiments — kept in a
//! library so tests can call them. Running a task is `wbhold-runtime`'s; what the robot does,
//! `wbhold-behavior`'s.
pub mod experiments;
pub mod ik;
pub mod seeds;
pub mod serve;
