//! temp profiling
use pusht_sim::workload::{Kind, Workload};
fn main() {
    let mut w = Workload::new(Kind::Push, Default::default()).unwrap();
    let t = std::time::Instant::now();
    for _ in 0..300_000 { w.step(); }
    println!("{:.0}/s {}", 300_000.0 / t.elapsed().as_secs_f64(), w.coverage_sum);
}
