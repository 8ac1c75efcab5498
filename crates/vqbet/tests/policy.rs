//! Inference contracts: chunks are `decode(sum of code vectors) + offsets` of the sampled codes,
//! codes follow `softmax(logits / T)`, batching does not change results, and bad arguments are errors.

use rand::SeedableRng;
use rand_chacha::ChaCha8Rng;
use vqbet::bench::{obs_windows, pusht_stats};
use vqbet::model::VqBet;
use vqbet::{Error, Params, Policy, Samples};

fn policy(seed: u64) -> Policy {
    let cfg = Params::tiny().check().unwrap();
    let mut m = VqBet::<f32>::random(&cfg, pusht_stats(), seed);
    // Spread the logits so that the distribution is far from uniform.
    for v in m.prior_params.iter_mut() {
        *v *= 3.0;
    }
    Policy::new(m)
}

#[test]
fn chunks_are_decoded_codes_plus_offsets_and_latents_are_code_sums() {
    let mut p = policy(1);
    let obs = obs_windows(3);
    let mut s = Samples::default();
    p.sample(&obs, 6, 1.0, &mut ChaCha8Rng::seed_from_u64(2), &mut s)
        .unwrap();
    let m = p.model().clone();
    let (g_n, c_n, d, l) = (
        m.cfg.vqvae.layers,
        m.cfg.vqvae.codes,
        m.cfg.vqvae.latent_dim,
        m.cfg.data.chunk_len,
    );
    let cd = 2 * l;
    // Offsets recomputed through the training path (all tokens), read at the last token.
    let arch = &m.prior;
    let mut gc = arch.gpt.cache::<f32>(3, 5);
    let mut x = vec![0.0f32; 3 * 5 * 20];
    for (b, w) in obs.iter().enumerate() {
        for (t, o) in w.iter().enumerate() {
            m.stats
                .normalize(o, &mut x[(b * 5 + t) * 20..(b * 5 + t + 1) * 20]);
        }
    }
    arch.gpt
        .forward::<f32, ChaCha8Rng>(&m.prior_params, &x, &mut gc, None);
    let mut oc = arch.heads.offset.cache::<f32>(15);
    arch.heads
        .offset
        .forward(&m.prior_params, &gc.out, &mut oc, 15);
    let mut dc = m.vqvae.cache(1);
    for b in 0..3 {
        for i in 0..6 {
            let codes = s.codes_of(b, i);
            let mut lat = vec![0.0f32; d];
            m.vqvae.rvq.decode_codes(codes, &mut lat);
            assert_eq!(s.latent(b, i), &lat[..]);
            let mut dec = vec![0.0f32; cd];
            m.vqvae.decode_latents(&lat, 1, &mut dc, &mut dec);
            let row = b * 5 + 4;
            for k in 0..cd {
                let mut want = dec[k];
                for g in 0..g_n {
                    want += oc.out[((row * g_n + g) * c_n + codes[g] as usize) * cd + k];
                }
                let got = s.chunk(b, i)[k / 2][k % 2];
                assert!(
                    (got - want).abs() <= 1e-3 * want.abs().max(1.0),
                    "{got} vs {want}"
                );
            }
        }
    }
}

#[test]
fn sampling_is_deterministic_and_batching_does_not_change_results() {
    let mut p = policy(3);
    let obs = obs_windows(4);
    let (mut a, mut b) = (Samples::default(), Samples::default());
    p.sample(&obs, 5, 0.7, &mut ChaCha8Rng::seed_from_u64(4), &mut a)
        .unwrap();
    p.sample(&obs, 5, 0.7, &mut ChaCha8Rng::seed_from_u64(4), &mut b)
        .unwrap();
    assert_eq!(a, b);
    p.sample(&obs, 5, 0.7, &mut ChaCha8Rng::seed_from_u64(5), &mut b)
        .unwrap();
    assert_ne!(a.codes, b.codes);
    // Window 2 alone, with the generator advanced past the draws of windows 0 and 1 (5 samples x 2 layers each).
    let mut rng = ChaCha8Rng::seed_from_u64(4);
    for _ in 0..2 * 5 * 2 {
        let _: f64 = rand::RngExt::random(&mut rng);
    }
    let mut one = Samples::default();
    p.sample(&obs[2..3], 5, 0.7, &mut rng, &mut one).unwrap();
    assert_eq!(one.codes_of(0, 3), a.codes_of(2, 3));
    for i in 0..5 {
        for (x, y) in one.chunk(0, i).iter().zip(a.chunk(2, i)) {
            assert!((x[0] - y[0]).abs() < 1e-3 && (x[1] - y[1]).abs() < 1e-3);
        }
    }
}

#[test]
fn code_frequencies_follow_the_tempered_softmax() {
    let mut p = policy(6);
    let obs = obs_windows(1);
    let n = 20_000;
    for temperature in [1.0f32, 0.5] {
        let mut s = Samples::default();
        p.sample(
            &obs,
            n,
            temperature,
            &mut ChaCha8Rng::seed_from_u64(7),
            &mut s,
        )
        .unwrap();
        let probs = p.code_probabilities().to_vec(); // [batch=1, G, C] from the last call
        let (g_n, c_n) = (s.layers, probs.len() / s.layers);
        for g in 0..g_n {
            let mut count = vec![0usize; c_n];
            for i in 0..n {
                count[s.codes_of(0, i)[g] as usize] += 1;
            }
            for c in 0..c_n {
                let f = count[c] as f64 / n as f64;
                let want = probs[g * c_n + c] as f64;
                // 5 standard errors of a binomial proportion.
                let tol = 5.0 * (want * (1.0 - want) / n as f64).sqrt() + 1e-3;
                assert!(
                    (f - want).abs() < tol,
                    "T={temperature} layer {g} code {c}: {f} vs {want}"
                );
            }
        }
    }
}

#[test]
fn bad_arguments_are_errors() {
    let mut p = policy(8);
    let mut s = Samples::default();
    let mut rng = ChaCha8Rng::seed_from_u64(0);
    let obs = obs_windows(1);
    for (n, t) in [(0usize, 1.0f32), (4, 0.0), (4, f32::NAN), (4, -1.0)] {
        assert!(matches!(
            p.sample(&obs, n, t, &mut rng, &mut s),
            Err(Error::Argument { .. })
        ));
    }
    let short = [[[1.0f32; 20]; 3]];
    let e = p.sample(&short, 4, 1.0, &mut rng, &mut s).unwrap_err();
    assert!(e.to_string().contains("expects 5"), "{e}");
    let mut bad = obs.clone();
    bad[0][2][7] = f32::INFINITY;
    assert!(
        p.sample(&bad, 4, 1.0, &mut rng, &mut s)
            .unwrap_err()
            .to_string()
            .contains("non-finite")
    );
    // An empty batch is fine.
    let none: [[[f32; 20]; 5]; 0] = [];
    p.sample(&none, 4, 1.0, &mut rng, &mut s).unwrap();
    assert_eq!(s.chunks.len(), 0);
}

#[test]
fn a_window_draws_the_same_bits_whatever_shares_its_batch() {
    // Bit-identity (not a tolerance): the batched forward uses fixed-order per-row kernels.
    let cfg = Params::cpu().check().unwrap();
    let mut p = Policy::new(VqBet::<f32>::random(&cfg, pusht_stats(), 9));
    let obs = obs_windows(37);
    let draw_all = |p: &mut Policy, windows: &[[[f32; 20]; 5]], ids: &[u64]| {
        p.prepare(windows, 0.8).unwrap();
        ids.iter()
            .enumerate()
            .map(|(b, &id)| {
                let mut s = Samples::default();
                p.draw(b, 7, &mut ChaCha8Rng::seed_from_u64(id), &mut s)
                    .unwrap();
                s
            })
            .collect::<Vec<_>>()
    };
    let ids: Vec<u64> = (0..37).collect();
    let batched = draw_all(&mut p, &obs, &ids);
    for b in [0usize, 5, 6, 36] {
        let one = draw_all(&mut p, &obs[b..b + 1], &ids[b..b + 1]);
        assert_eq!(one[0], batched[b], "window {b}");
        // `sample` on one window with the same generator gives the same bits too.
        let mut s = Samples::default();
        p.sample(
            &obs[b..b + 1],
            7,
            0.8,
            &mut ChaCha8Rng::seed_from_u64(ids[b]),
            &mut s,
        )
        .unwrap();
        assert_eq!(s, batched[b]);
    }
    // Reversed batch order.
    let rev: Vec<_> = obs.iter().rev().copied().collect();
    let rev_ids: Vec<u64> = ids.iter().rev().copied().collect();
    let mut r = draw_all(&mut p, &rev, &rev_ids);
    r.reverse();
    assert_eq!(r, batched);
    // A window out of range of the prepared batch is an error.
    p.prepare(&obs[..1], 0.8).unwrap();
    let mut s = Samples::default();
    assert!(matches!(
        p.draw(1, 3, &mut ChaCha8Rng::seed_from_u64(0), &mut s),
        Err(Error::Argument { .. })
    ));
}
