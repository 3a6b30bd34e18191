//! Run one input through a target's check: `cargo run --example replay_one TARGET FILE`.
fn main() {
    let args: Vec<String> = std::env::args().collect();
    let (Some(target), Some(file)) = (args.get(1), args.get(2)) else {
        eprintln!("usage: replay_one TARGET FILE");
        std::process::exit(2);
    };
    let Some((_, check)) = arbor_fuzz::TARGETS.iter().find(|(n, _)| n == target) else {
        eprintln!("unknown target `{target}`");
        std::process::exit(2);
    };
    check(&std::fs::read(file).expect("a readable file"));
    println!("{target} {file}: passes");
}
