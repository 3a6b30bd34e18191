//! The library behind the `arbor` command: the benchmark workloads and the trace loop, shared
//! by the commands and by the tests that check them against the reference answers.

pub mod bench;
#[cfg(feature = "peers")]
pub mod peers;
pub mod trace;
pub mod workloads;
