//! temp
use vqbet::train::*;
fn main() {
    let mut p = vqbet::Params::tiny();
    p.phase1.steps = 60; p.phase1.checkpoint_every = 20; p.phase2.steps = 60; p.phase2.checkpoint_every = 20; p.phase2.val_every = 20; p.phase2.warmup_steps = 5;
    let cfg = p.check().unwrap();
    let demos = vqbet::synthetic::toy_demonstrations(12, 30, 5);
    for th in [1, 2, 2] {
        let d = std::path::PathBuf::from(format!("/tmp/dbg-th{th}-{}", std::time::SystemTime::now().duration_since(std::time::UNIX_EPOCH).unwrap().as_nanos()));
        train(&cfg, &demos, &d, &TrainOptions { threads: th, resume: false }, &mut Silent).unwrap();
        println!("{}", d.display());
    }
}
