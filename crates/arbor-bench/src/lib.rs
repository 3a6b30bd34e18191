//! # arbor-bench
//!
//! The benchmark: the ray sets of `shared/bench/WORKLOADS.md` generated bit-exactly
//! ([`workloads`]), the trace loop with its answers, dump format and agreement rule
//! ([`trace`]), the contenders by typed id ([`contender`]), the peer libraries
//! (`peers`, with the cargo feature of that name), the run itself ([`run`]) and what it writes
//! ([`results`], [`report`], [`charts`]; the peak memory of each scene by [`memory`]). The `arbor trace` and `arbor bench` commands are thin
//! layers over this crate; the tests that check arbor against the reference answers use it too.

pub mod charts;
pub mod contender;
pub mod memory;
pub mod motion;
#[cfg(feature = "peers")]
pub mod peers;
pub mod report;
pub mod results;
pub mod run;
pub mod trace;
pub mod workloads;

/// The median of some measurements (the upper of the two middle ones for an even count), or
/// `None` for none. The one median every table and summary of the bench uses.
pub fn median(values: &[f64]) -> Option<f64> {
    let mut v = values.to_vec();
    v.sort_by(f64::total_cmp);
    v.get(v.len() / 2).copied()
}
