//! temp
fn main() {
    let preset = std::env::args().nth(1).unwrap_or("official".into());
    let threads: usize = std::env::args().nth(2).map(|s| s.parse().unwrap()).unwrap_or(1);
    let n: usize = std::env::args().nth(3).map(|s| s.parse().unwrap()).unwrap_or(6);
    let mut p = vqbet::Params::preset(&preset).unwrap();
    if let Some(s) = std::env::args().nth(4) { p.phase2.shard_size = s.parse().unwrap(); }
    let cfg = p.check().unwrap();
    let mut tb = vqbet::bench::TrainStepBench::new(&cfg, threads).unwrap();
    let t = tb.times(1, n).unwrap();
    println!("{preset} threads {threads} shard {}: median {:.1} min {:.1}", cfg.phase2.shard_size, vqbet::bench::median(&t), t.iter().cloned().fold(1e9, f64::min));
}
