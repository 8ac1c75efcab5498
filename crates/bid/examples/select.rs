//! The seven selectors on a toy bimodal chunked policy: the strong policy proposes pushes either to
//! the right or upwards (two modes, like a multimodal BC policy), the weak policy is noisier. An
//! episode of 40 decisions follows the chosen chunks; the table shows how often each selector switches
//! mode (consistency), how far it drifts from the mode the strong samples favour, and its mean σ / TVD.
//!
//! Run: `cargo run --release -p bid --example select`

use bid::{Input, Losses, Params, SelectorKind};
use rand::{RngExt, SeedableRng};
use rand_chacha::ChaCha8Rng;
use rand_distr::{Distribution, Normal};
use tvd::Chunks;

const N: usize = 20;
const PH: usize = 5;
const AH: usize = 1;
const DECISIONS: usize = 40;

/// N chunks from `pos`: 70 % move right, 30 % move up, per-step noise `spread`.
fn sample(rng: &mut ChaCha8Rng, pos: [f32; 2], spread: f32, modes: &mut Vec<u8>) -> Vec<[f32; 2]> {
    let noise = Normal::new(0.0f32, spread).unwrap();
    modes.clear();
    let mut out = Vec::with_capacity(N * PH);
    for _ in 0..N {
        let up = rng.random_bool(0.3);
        modes.push(u8::from(up));
        let dir = if up { [0.0, 10.0] } else { [10.0, 0.0] };
        for t in 1..=PH {
            let t = t as f32;
            out.push([
                pos[0] + dir[0] * t + noise.sample(rng),
                pos[1] + dir[1] * t + noise.sample(rng),
            ]);
        }
    }
    out
}

fn main() {
    let params = Params {
        s: 1.0,
        bins: 12,
        ..Params::default()
    }
    .check()
    .unwrap();
    println!(
        "{:>14} {:>9} {:>10} {:>8} {:>8}",
        "selector", "switches", "up-chosen", "mean σ", "mean TVD"
    );
    for kind in SelectorKind::ALL {
        let mut sel = kind.build(&params, AH).unwrap();
        let mut rng = ChaCha8Rng::seed_from_u64(3);
        let mut losses = Losses::with_capacity(N);
        let (mut modes, mut weak_modes) = (Vec::new(), Vec::new());
        let mut pos = [100.0f32, 100.0];
        let mut prior: Option<Vec<[f32; 2]>> = None;
        let (mut switches, mut ups, mut last_mode) = (0, 0, None);
        let (mut sigma_sum, mut tvd_sum, mut tvd_n) = (0.0, 0.0, 0);
        sel.reset();
        for _ in 0..DECISIONS {
            let cands = sample(&mut rng, pos, 2.0, &mut modes);
            let weak = sample(&mut rng, pos, 12.0, &mut weak_modes);
            let input = Input::new(
                Chunks::new(&cands, N, PH).unwrap(),
                Chunks::new(&weak, N, PH).unwrap(),
                prior.as_deref(),
            );
            let d = sel.decide(&input, &mut losses).unwrap();
            let mode = modes[d.chosen];
            ups += usize::from(mode);
            if last_mode.is_some_and(|m| m != mode) {
                switches += 1;
            }
            last_mode = Some(mode);
            sigma_sum += d.sigma;
            if let Some(t) = d.tvd {
                tvd_sum += t;
                tvd_n += 1;
            }
            // Execute AH actions; the prior is the rest of the chosen chunk.
            let chunk = &cands[d.chosen * PH..(d.chosen + 1) * PH];
            pos = chunk[AH - 1];
            prior = Some(chunk[AH..].to_vec());
        }
        let tvd = if tvd_n > 0 {
            format!("{:.3}", tvd_sum / tvd_n as f64)
        } else {
            "-".into()
        };
        println!(
            "{:>14} {switches:>9} {ups:>10} {:>8.3} {tvd:>8}",
            kind.name(),
            sigma_sum / DECISIONS as f64
        );
    }
}
