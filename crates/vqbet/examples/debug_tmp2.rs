//! temp
fn main() {
    let preset = std::env::args().nth(1).unwrap_or("official".into());
    let n: usize = std::env::args().nth(2).map(|s| s.parse().unwrap()).unwrap_or(1000);
    let cfg = vqbet::Params::preset(&preset).unwrap().check().unwrap();
    let mut p = vqbet::bench::random_policy(&cfg, 0);
    let obs = vqbet::bench::obs_windows(1);
    let mut s = vqbet::Samples::default();
    let mut rng = <rand_chacha::ChaCha8Rng as rand::SeedableRng>::seed_from_u64(0);
    let t0 = std::time::Instant::now();
    for _ in 0..n { p.sample(&obs, 16, 1.0, &mut rng, &mut s).unwrap(); }
    println!("{n} decisions wall {:.3} ms each", t0.elapsed().as_secs_f64() * 1e3 / n as f64);
}
