//! temp probe
use pusht_sim::*;
use serde_json::Value;
fn main() {
    let name = std::env::args().nth(1).unwrap();
    let n: usize = std::env::args().nth(2).map(|s| s.parse().unwrap()).unwrap_or(30);
    let g: Value = serde_json::from_str(&std::fs::read_to_string(concat!(env!("CARGO_MANIFEST_DIR"), "/tests/data/reference_rollouts.json")).unwrap()).unwrap();
    let r = g["rollouts"].as_array().unwrap().iter().find(|r| r["name"] == name.as_str()).unwrap();
    let init: Vec<f64> = serde_json::from_value(r["init"].clone()).unwrap();
    let actions: Vec<[f64; 2]> = serde_json::from_value(r["actions"].clone()).unwrap();
    let mut env = PushTEnv::new(EnvParams::default()).unwrap();
    let order = if r["order"] == "exact" { ResetOrder::Exact } else { ResetOrder::Legacy };
    let o = env.reset_to_state(init.try_into().unwrap(), order).unwrap();
    println!("init ours {:?}\n     ref  {:?}", o.state, r["init_state"]);
    for (k, a) in actions.iter().enumerate().take(n) {
        let st = env.step(*a).unwrap();
        let gs = &r["steps"][k];
        let g: Vec<f64> = serde_json::from_value(gs["state"].clone()).unwrap();
        println!("{k:3} ours [{:.4} {:.4} {:.5}] c={:2} | ref [{:.4} {:.4} {:.5}] c={}", st.obs.state[2], st.obs.state[3], st.obs.state[4], st.n_contacts, g[2], g[3], g[4], gs["n_contacts_raw"]);
    }
}
