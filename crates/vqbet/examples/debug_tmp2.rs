//! temp
use std::time::Instant;
use vqbet::tensor::{matmul, matmul_nt, Accum};
fn best<F: FnMut()>(mut f: F, iters: usize) -> f64 {
    let mut b = 1e9f64;
    for _ in 0..7 { let t0 = Instant::now(); for _ in 0..iters { f(); } b = b.min(t0.elapsed().as_secs_f64() / iters as f64); }
    b * 1e6
}
fn main() {
    for &(k, n) in &[(1024usize, 1024usize), (256, 1024), (1024, 320), (120, 360)] {
        let a = vec![0.5f32; k];
        let w: Vec<f32> = (0..k * n).map(|i| (i % 7) as f32 * 0.1).collect(); // [k, n]
        let wt: Vec<f32> = (0..k * n).map(|i| (i % 5) as f32 * 0.1).collect(); // [n, k]
        let mut c = vec![0.0f32; n];
        let iters = 200;
        let t1 = best(|| matmul(&mut c, &a, &w, 1, k, n, Accum::Replace), iters);
        let t2 = best(|| matmul_nt(&mut c, &a, &wt, 1, k, n, Accum::Replace), iters);
        let t3 = best(|| { for (j, o) in c.iter_mut().enumerate() { let r = &wt[j*k..(j+1)*k]; let mut s = [0.0f32; 8]; for (ch, ac) in r.chunks_exact(8).zip(a.chunks_exact(8)) { for q in 0..8 { s[q] += ch[q]*ac[q]; } } *o = s.iter().sum(); } }, iters);
        println!("1x{k}x{n}: xW {t1:.1} us ({:.1} GB/s)  xWt(nt) {t2:.1} us ({:.1} GB/s)  dot-loop {t3:.1} us", (k*n*4) as f64 / t1 / 1e3, (k*n*4) as f64 / t2 / 1e3);
    }
    // memory bandwidth: sum a 64 MB array
    let big = vec![1.0f32; 16 << 20];
    let t = best(|| { let s: f32 = big.chunks_exact(16).map(|c| c.iter().sum::<f32>()).sum(); std::hint::black_box(s); }, 3);
    println!("stream 64MB: {:.1} GB/s", (64 << 20) as f64 / t / 1e3);
    let mid = vec![1.0f32; 4 << 20];
    let t = best(|| { let s: f32 = mid.chunks_exact(16).map(|c| c.iter().sum::<f32>()).sum(); std::hint::black_box(s); }, 10);
    println!("stream 16MB: {:.1} GB/s", (16 << 20) as f64 / t / 1e3);
}
