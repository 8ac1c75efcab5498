//! temp
fn main() {
    let preset = std::env::args().nth(1).unwrap_or("official".into());
    let threads: usize = std::env::args().nth(2).map(|s| s.parse().unwrap()).unwrap_or(1);
    let n: usize = std::env::args().nth(3).map(|s| s.parse().unwrap()).unwrap_or(6);
    let cfg = vqbet::Params::preset(&preset).unwrap().check().unwrap();
    let mut tb = vqbet::bench::TrainStepBench::new(&cfg, threads).unwrap();
    let t = tb.times(1, n).unwrap();
    println!("{preset} threads {threads}: median {:.1} min {:.1}", vqbet::bench::median(&t), t.iter().cloned().fold(1e9, f64::min));
}
