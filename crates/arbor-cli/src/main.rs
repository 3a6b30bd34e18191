//! `arbor`: render scenes, trace the benchmark workloads, describe trees.

mod commands;

use clap::{Parser, Subcommand};

#[derive(Parser)]
#[command(
    name = "arbor",
    version,
    about = "A BVH ray tracer: render, trace, info"
)]
struct Cli {
    #[command(subcommand)]
    command: Command,
}

#[derive(Subcommand)]
enum Command {
    /// Render a scene to a PNG.
    Render(commands::render::Args),
    /// Trace a benchmark workload (shared/bench/WORKLOADS.md) and report answers and speed.
    Trace(commands::trace::Args),
    /// Describe a scene and the tree built over it.
    Info(commands::info::Args),
    /// Benchmark brute force, the builders and (with --peers) other libraries.
    Bench(commands::bench::Args),
    /// Benchmark scenes that move: update strategies per frame, instanced against flattened.
    BenchUpdates(commands::bench_updates::Args),
}

fn main() {
    let cli = Cli::parse();
    let result = match cli.command {
        Command::Render(a) => commands::render::run(a),
        Command::Trace(a) => commands::trace::run(a),
        Command::Info(a) => commands::info::run(a),
        Command::Bench(a) => commands::bench::run_cmd(a),
        Command::BenchUpdates(a) => commands::bench_updates::run(a),
    };
    if let Err(e) = result {
        eprintln!("error: {e:#}");
        std::process::exit(1);
    }
}
