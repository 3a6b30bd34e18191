use arbor_cli::workloads::*;
fn main() {
    let p = std::env::args().nth(1).unwrap();
    let s = arbor_render::Scene::load(&p).unwrap();
    let f = Frame::of(&s.geometry);
    for w in Workload::ALL { println!("{w} {:016x}", ray_hash(&generate(w, &f))); }
}
