//! temp
use vqbet::train::*;
struct P(std::time::Instant);
impl TrainObserver for P {
    fn on_event(&mut self, e: &TrainEvent<'_>) {
        match e {
            TrainEvent::Step { row, steps_per_sec } if row.step % 500 == 0 => println!("{:.1}s phase {} step {} loss {:.4} px {:?} val {:?} {:.1} steps/s load {}", self.0.elapsed().as_secs_f64(), row.phase, row.step, row.loss, row.recon_px.or(row.offset_l1_px), row.val_l1_px, steps_per_sec, std::fs::read_to_string("/proc/loadavg").unwrap_or_default().split(' ').next().unwrap_or("")),
            TrainEvent::CodebookUsage { codes_used, tuples_used } => println!("codes {codes_used:?} tuples {tuples_used}"),
            _ => {}
        }
    }
}
fn main() {
    let cfg = vqbet::Params::cpu().check().unwrap();
    let demos = vqbet::synthetic::toy_demonstrations(200, 93, 1);
    let d = std::path::PathBuf::from("/tmp/vqbet-cpu-full");
    let _ = std::fs::remove_dir_all(&d);
    let t0 = std::time::Instant::now();
    let out = train(&cfg, &demos, &d, &TrainOptions { threads: 2, resume: false }, &mut P(t0)).unwrap();
    println!("{:?} in {:.1} s", out, t0.elapsed().as_secs_f64());
}
