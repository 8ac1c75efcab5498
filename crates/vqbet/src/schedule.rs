//! Learning-rate schedules: linear warm-up, then constant or cosine decay to a floor.
//!
//! ```
//! use vqbet::schedule::lr_at;
//! use vqbet::ScheduleKind;
//! assert_eq!(lr_at(ScheduleKind::Constant, 1e-3, 0, 0.0, 0, 100), 1e-3);
//! let end = lr_at(ScheduleKind::Cosine, 1e-3, 10, 0.05, 99, 100);
//! assert!((end - 5e-5).abs() < 1e-6);
//! ```

use crate::config::ScheduleKind;

/// Learning rate of step `step` (0-based) of `total`.
pub fn lr_at(
    kind: ScheduleKind,
    base: f64,
    warmup: usize,
    min_fraction: f64,
    step: usize,
    total: usize,
) -> f64 {
    if step < warmup {
        return base * (step + 1) as f64 / warmup as f64;
    }
    match kind {
        ScheduleKind::Constant => base,
        ScheduleKind::Cosine => {
            let span = (total.saturating_sub(warmup + 1)).max(1) as f64;
            let progress = ((step - warmup) as f64 / span).min(1.0);
            let cos = 0.5 * (1.0 + (std::f64::consts::PI * progress).cos());
            base * (min_fraction + (1.0 - min_fraction) * cos)
        }
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn warmup_is_linear_and_cosine_is_monotone() {
        let lr = |s| lr_at(ScheduleKind::Cosine, 1.0, 4, 0.1, s, 20);
        assert_eq!(lr(0), 0.25);
        assert_eq!(lr(3), 1.0);
        assert_eq!(lr(4), 1.0);
        for s in 5..20 {
            assert!(lr(s) < lr(s - 1));
        }
        assert!((lr(19) - 0.1).abs() < 1e-12);
    }
}
