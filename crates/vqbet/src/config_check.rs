//! Validation of [`Params`]: one error per field, naming it (linfa's `Params -> check() -> ValidParams`).

use crate::config::{OffsetCodes, Params, ScheduleKind, ValidConfig};
use crate::error::{Error, Result};
use crate::layers::attention::MAX_TOKENS;

fn positive(field: &str, v: usize) -> Result<()> {
    if v == 0 {
        Err(Error::config(field, "must be > 0"))
    } else {
        Ok(())
    }
}

fn finite_in(field: &str, v: f64, lo: f64, hi: f64, lo_open: bool, hi_open: bool) -> Result<()> {
    let ok = v.is_finite()
        && if lo_open { v > lo } else { v >= lo }
        && if hi_open { v < hi } else { v <= hi };
    if ok {
        Ok(())
    } else {
        let (l, r) = (
            if lo_open { "(" } else { "[" },
            if hi_open { ")" } else { "]" },
        );
        Err(Error::config(
            field,
            format!("must be in {l}{lo}, {hi}{r}, got {v}"),
        ))
    }
}

fn widths(field: &str, v: &[usize]) -> Result<()> {
    if let Some(i) = v.iter().position(|&w| w == 0) {
        return Err(Error::config(
            format!("{field}[{i}]"),
            "layer widths must be > 0",
        ));
    }
    Ok(())
}

fn optimiser(prefix: &str, lr: f64, betas: [f64; 2], eps: f64, wd: f64) -> Result<()> {
    finite_in(&format!("{prefix}.lr"), lr, 0.0, 1.0, true, false)?;
    finite_in(
        &format!("{prefix}.betas[0]"),
        betas[0],
        0.0,
        1.0,
        false,
        true,
    )?;
    finite_in(
        &format!("{prefix}.betas[1]"),
        betas[1],
        0.0,
        1.0,
        false,
        true,
    )?;
    finite_in(&format!("{prefix}.eps"), eps, 0.0, 1.0, true, false)?;
    finite_in(
        &format!("{prefix}.weight_decay"),
        wd,
        0.0,
        1.0,
        false,
        false,
    )
}

impl Params {
    /// Validates every field (each error names its field, e.g. `phase2.lr`).
    pub fn check(self) -> Result<ValidConfig> {
        check_fields(&self)?;
        Ok(ValidConfig(self))
    }
}

/// Checks every field of `p`.
fn check_fields(p: &Params) -> Result<()> {
    let d = &p.data;
    positive("data.obs_window", d.obs_window)?;
    positive("data.chunk_len", d.chunk_len)?;
    finite_in("data.val_fraction", d.val_fraction, 0.0, 0.5, false, false)?;
    finite_in("data.act_scale", d.act_scale, 0.0, 1e6, true, false)?;
    finite_in(
        "data.obs_shift_px",
        d.obs_shift_px,
        0.0,
        100.0,
        false,
        false,
    )?;
    finite_in(
        "data.obs_jitter_px",
        d.obs_jitter_px,
        0.0,
        50.0,
        false,
        false,
    )?;

    let v = &p.vqvae;
    positive("vqvae.latent_dim", v.latent_dim)?;
    widths("vqvae.encoder_hidden", &v.encoder_hidden)?;
    widths("vqvae.decoder_hidden", &v.decoder_hidden)?;
    positive("vqvae.layers", v.layers)?;
    if v.codes < 2 {
        return Err(Error::config(
            "vqvae.codes",
            format!("must be >= 2, got {}", v.codes),
        ));
    }
    let tuples = (v.codes as f64).powi(v.layers as i32);
    if tuples > 65536.0 {
        return Err(Error::config(
            "vqvae.layers",
            format!(
                "codes^layers = {}^{} exceeds 65536 (the decoded-chunk table would be too large)",
                v.codes, v.layers
            ),
        ));
    }
    finite_in("vqvae.ema_decay", v.ema_decay, 0.0, 1.0, true, true)?;
    finite_in("vqvae.ema_eps", v.ema_eps, 0.0, 1.0, true, false)?;
    finite_in(
        "vqvae.commitment_weight",
        v.commitment_weight,
        0.0,
        1e6,
        false,
        false,
    )?;
    finite_in("vqvae.recon_weight", v.recon_weight, 0.0, 1e6, false, false)?;

    let p1 = &p.phase1;
    positive("phase1.steps", p1.steps)?;
    positive("phase1.batch_size", p1.batch_size)?;
    positive("phase1.shard_size", p1.shard_size)?;
    positive("phase1.checkpoint_every", p1.checkpoint_every)?;
    optimiser("phase1", p1.lr, p1.betas, p1.eps, p1.weight_decay)?;

    let g = &p.gpt;
    positive("gpt.n_layer", g.n_layer)?;
    positive("gpt.n_head", g.n_head)?;
    positive("gpt.n_embd", g.n_embd)?;
    positive("gpt.output_dim", g.output_dim)?;
    if !g.n_embd.is_multiple_of(g.n_head) {
        return Err(Error::config(
            "gpt.n_head",
            format!(
                "gpt.n_embd ({}) must be divisible by gpt.n_head ({})",
                g.n_embd, g.n_head
            ),
        ));
    }
    if g.block_size < d.obs_window || g.block_size > MAX_TOKENS {
        return Err(Error::config(
            "gpt.block_size",
            format!(
                "must be in [data.obs_window = {}, {MAX_TOKENS}], got {}",
                d.obs_window, g.block_size
            ),
        ));
    }
    finite_in("gpt.dropout", g.dropout, 0.0, 1.0, false, true)?;
    widths("heads.hidden", &p.heads.hidden)?;

    let l = &p.loss;
    finite_in(
        "loss.primary_weight",
        l.primary_weight,
        0.0,
        1e6,
        false,
        false,
    )?;
    finite_in(
        "loss.secondary_weight",
        l.secondary_weight,
        0.0,
        1e6,
        false,
        false,
    )?;
    finite_in(
        "loss.offset_weight",
        l.offset_weight,
        0.0,
        1e6,
        false,
        false,
    )?;
    finite_in("loss.focal_gamma", l.focal_gamma, 0.0, 100.0, false, false)?;
    finite_in(
        "loss.sample_temperature",
        l.sample_temperature,
        0.0,
        1e3,
        true,
        false,
    )?;
    finite_in("loss.gt_fraction", l.gt_fraction, 0.0, 1.0, false, false)?;
    if (l.offset_codes == OffsetCodes::Mixed) != (l.gt_fraction > 0.0 && l.gt_fraction < 1.0) {
        return Err(Error::config(
            "loss.gt_fraction",
            format!(
                "{} with offset_codes = {:?}: a share in (0, 1) goes with \"mixed\" and only with it",
                l.gt_fraction, l.offset_codes
            ),
        ));
    }
    finite_in(
        "loss.label_smoothing",
        l.label_smoothing,
        0.0,
        1.0,
        false,
        true,
    )?;

    let p2 = &p.phase2;
    positive("phase2.steps", p2.steps)?;
    positive("phase2.batch_size", p2.batch_size)?;
    positive("phase2.shard_size", p2.shard_size)?;
    positive("phase2.checkpoint_every", p2.checkpoint_every)?;
    positive("phase2.val_every", p2.val_every)?;
    positive("phase2.val_windows", p2.val_windows)?;
    positive("phase2.keep_checkpoints", p2.keep_checkpoints)?;
    optimiser("phase2", p2.lr, p2.betas, p2.eps, p2.weight_decay)?;
    finite_in("phase2.grad_clip", p2.grad_clip, 0.0, 1e12, false, false)?;
    if p2.warmup_steps >= p2.steps {
        return Err(Error::config(
            "phase2.warmup_steps",
            format!(
                "must be < phase2.steps ({}), got {}",
                p2.steps, p2.warmup_steps
            ),
        ));
    }
    finite_in(
        "phase2.min_lr_fraction",
        p2.min_lr_fraction,
        0.0,
        1.0,
        false,
        false,
    )?;
    if p2.schedule == ScheduleKind::Constant && p2.min_lr_fraction != 1.0 {
        return Err(Error::config(
            "phase2.min_lr_fraction",
            "only used by the cosine schedule: set it to 1.0",
        ));
    }
    finite_in(
        "phase2.weak_fraction",
        p2.weak_fraction,
        0.0,
        1.0,
        true,
        true,
    )?;
    Ok(())
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn presets_are_valid() {
        for p in [Params::official(), Params::cpu(), Params::tiny()] {
            p.check().unwrap();
        }
    }

    fn err_field(p: Params) -> String {
        match p.check() {
            Err(Error::Config { field, .. }) => field,
            other => panic!("expected a config error, got {other:?}"),
        }
    }

    #[test]
    fn errors_name_the_field() {
        let mut p = Params::cpu();
        p.gpt.n_head = 5;
        assert_eq!(err_field(p), "gpt.n_head");
        let mut p = Params::cpu();
        p.phase2.lr = -1.0;
        assert_eq!(err_field(p), "phase2.lr");
        let mut p = Params::cpu();
        p.phase1.betas[1] = 1.0;
        assert_eq!(err_field(p), "phase1.betas[1]");
        let mut p = Params::cpu();
        p.heads.hidden = vec![256, 0];
        assert_eq!(err_field(p), "heads.hidden[1]");
        let mut p = Params::cpu();
        p.gpt.block_size = 3;
        assert_eq!(err_field(p), "gpt.block_size");
        let mut p = Params::cpu();
        p.data.val_fraction = f64::NAN;
        assert_eq!(err_field(p), "data.val_fraction");
        let mut p = Params::cpu();
        p.phase2.warmup_steps = p.phase2.steps;
        assert_eq!(err_field(p), "phase2.warmup_steps");
        let mut p = Params::cpu();
        p.vqvae.codes = 300;
        assert_eq!(err_field(p), "vqvae.layers");
    }
}
