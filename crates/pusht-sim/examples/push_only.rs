//! temp: shortcut vs always-solve divergence probe.
use pusht_sim::*;
fn main() {
    for engine in [Engine::Chipmunk, Engine::Rapier] {
    for sd in [30.0, 20.0] {
    let mut a = PushTEnv::new(EnvParams { engine, ..Default::default() }).unwrap();
    let mut b = PushTEnv::new(EnvParams { engine, shortcut: false, ..Default::default() }).unwrap();
    let mut rng = LegacyRng::new(0);
    let mut ok = true;
    'outer: for seed in 0..20 {
        a.reset(seed); b.reset(seed);
        for k in 0..300 {
            let s = a.state();
            let base = if sd == 30.0 { [s[2], s[3]] } else { [s[0], s[1]] };
            let act = [base[0] + sd * rng.randn(), base[1] + sd * rng.randn()];
            let ra = a.step(act).unwrap(); let rb = b.step(act).unwrap();
            if ra != rb { println!("{engine:?} seed {seed} step {k}: {:?} vs {:?}", ra.obs.state, rb.obs.state); ok = false; break 'outer; }
        }
    }
    println!("{engine:?} sd {sd} identical: {ok}");
    }}
}
