//! The loss log of a run: one row per optimiser step, written as `loss.csv` and drawn as `loss.svg`.
//!
//! Values are printed with Rust's shortest round-trip formatting, so a log re-read after an
//! interruption and extended by the resumed run is byte-identical to the log of an uninterrupted run.
//! Wall-clock figures are deliberately not logged (they are reported to the observer only).

use crate::error::{Error, Result};
use std::fmt::Write as _;
use std::path::Path;

/// One logged step (`None` = not applicable to the phase, or no validation at this step).
#[derive(Clone, Debug, Default, PartialEq)]
pub struct LogRow {
    /// 1 (RVQ) or 2 (GPT + heads).
    pub phase: u8,
    /// Completed steps of the phase after this one (1-based).
    pub step: usize,
    /// Learning rate used.
    pub lr: f64,
    /// Training loss of the batch.
    pub loss: f64,
    /// Phase 1: mean reconstruction error of the batch, pixels.
    pub recon_px: Option<f64>,
    /// Phase 1: commitment loss (summed over layers).
    pub commitment: Option<f64>,
    /// Phase 2: focal loss of residual layer 0.
    pub focal_primary: Option<f64>,
    /// Phase 2: focal loss of the further layers.
    pub focal_secondary: Option<f64>,
    /// Phase 2: mean absolute action error of the batch, pixels.
    pub offset_l1_px: Option<f64>,
    /// Phase 2: gradient norm before clipping.
    pub grad_norm: Option<f64>,
    /// Validation loss (held-out episodes), when computed at this step.
    pub val_loss: Option<f64>,
    /// Validation action error in pixels (phase 1: reconstruction, phase 2: offsets).
    pub val_l1_px: Option<f64>,
}

const HEADER: &str = "phase,step,lr,loss,recon_px,commitment,focal_primary,focal_secondary,offset_l1_px,grad_norm,val_loss,val_l1_px";

fn opt(v: Option<f64>) -> String {
    v.map(|x| x.to_string()).unwrap_or_default()
}

impl LogRow {
    fn to_csv(&self) -> String {
        format!(
            "{},{},{},{},{},{},{},{},{},{},{},{}",
            self.phase,
            self.step,
            self.lr,
            self.loss,
            opt(self.recon_px),
            opt(self.commitment),
            opt(self.focal_primary),
            opt(self.focal_secondary),
            opt(self.offset_l1_px),
            opt(self.grad_norm),
            opt(self.val_loss),
            opt(self.val_l1_px)
        )
    }

    fn parse(line: &str) -> Option<LogRow> {
        let f: Vec<&str> = line.split(',').collect();
        if f.len() != 12 {
            return None;
        }
        let o = |s: &str| -> Option<Option<f64>> {
            if s.is_empty() {
                Some(None)
            } else {
                s.parse().ok().map(Some)
            }
        };
        Some(LogRow {
            phase: f[0].parse().ok()?,
            step: f[1].parse().ok()?,
            lr: f[2].parse().ok()?,
            loss: f[3].parse().ok()?,
            recon_px: o(f[4])?,
            commitment: o(f[5])?,
            focal_primary: o(f[6])?,
            focal_secondary: o(f[7])?,
            offset_l1_px: o(f[8])?,
            grad_norm: o(f[9])?,
            val_loss: o(f[10])?,
            val_l1_px: o(f[11])?,
        })
    }
}

/// CSV text of `rows`.
pub fn to_csv(rows: &[LogRow]) -> String {
    let mut s = String::with_capacity(64 * rows.len() + 128);
    s.push_str(HEADER);
    s.push('\n');
    for r in rows {
        s.push_str(&r.to_csv());
        s.push('\n');
    }
    s
}

/// Reads a `loss.csv` written by [`to_csv`].
pub fn read_csv(path: &Path) -> Result<Vec<LogRow>> {
    let text = std::fs::read_to_string(path).map_err(|e| Error::io("reading", path, e))?;
    let mut lines = text.lines();
    if lines.next() != Some(HEADER) {
        return Err(Error::Resume {
            path: path.to_path_buf(),
            message: "loss.csv has an unexpected header".into(),
        });
    }
    lines
        .enumerate()
        .map(|(i, l)| {
            LogRow::parse(l).ok_or_else(|| Error::Resume {
                path: path.to_path_buf(),
                message: format!("loss.csv line {} does not parse", i + 2),
            })
        })
        .collect()
}

/// A two-panel SVG (phase 1 and phase 2 losses against steps, log scale; validation as dots).
pub fn to_svg(rows: &[LogRow]) -> String {
    let (w, h, pad) = (960.0f64, 360.0f64, 48.0f64);
    let mut s = String::new();
    let _ = write!(
        s,
        r#"<svg xmlns="http://www.w3.org/2000/svg" width="{w}" height="{h}" font-family="sans-serif" font-size="12"><rect width="100%" height="100%" fill="white"/>"#
    );
    for (panel, phase) in [(0.0, 1u8), (1.0, 2u8)] {
        let x0 = panel * w / 2.0 + pad;
        let pw = w / 2.0 - 1.5 * pad;
        let ph = h - 2.0 * pad;
        let pts: Vec<&LogRow> = rows
            .iter()
            .filter(|r| r.phase == phase && r.loss > 0.0)
            .collect();
        let title = if phase == 1 {
            "phase 1: RVQ loss"
        } else {
            "phase 2: GPT loss (train, validation dots)"
        };
        let _ = write!(s, r#"<text x="{x0}" y="{}">{title}</text>"#, pad - 12.0);
        let _ = write!(
            s,
            r##"<rect x="{x0}" y="{pad}" width="{pw}" height="{ph}" fill="none" stroke="#999"/>"##
        );
        if pts.is_empty() {
            continue;
        }
        let max_step = pts.iter().map(|r| r.step).max().unwrap_or(1).max(1) as f64;
        let vals = pts
            .iter()
            .map(|r| r.loss)
            .chain(pts.iter().filter_map(|r| r.val_loss.filter(|v| *v > 0.0)));
        let (lo, hi) = vals.fold((f64::INFINITY, f64::NEG_INFINITY), |(a, b), v| {
            (a.min(v.ln()), b.max(v.ln()))
        });
        let span = (hi - lo).max(1e-9);
        let px = |step: usize| x0 + pw * step as f64 / max_step;
        let py = |v: f64| pad + ph * (1.0 - (v.ln() - lo) / span);
        // At most ~2000 points per polyline: average consecutive rows.
        let stride = pts.len().div_ceil(2000);
        let mut poly = String::new();
        for c in pts.chunks(stride) {
            let mean = c.iter().map(|r| r.loss).sum::<f64>() / c.len() as f64;
            let _ = write!(poly, "{:.1},{:.1} ", px(c[c.len() - 1].step), py(mean));
        }
        let _ = write!(
            s,
            r##"<polyline fill="none" stroke="#1f77b4" stroke-width="1" points="{poly}"/>"##
        );
        for r in pts.iter().filter(|r| r.val_loss.is_some_and(|v| v > 0.0)) {
            let _ = write!(
                s,
                r##"<circle cx="{:.1}" cy="{:.1}" r="3" fill="#d62728"/>"##,
                px(r.step),
                py(r.val_loss.unwrap_or(1.0))
            );
        }
        let _ = write!(
            s,
            r#"<text x="{x0}" y="{}">{:.3e}</text>"#,
            pad + ph + 16.0,
            lo.exp()
        );
        let _ = write!(
            s,
            r#"<text x="{}" y="{}" text-anchor="end">step {}</text>"#,
            x0 + pw,
            pad + ph + 16.0,
            max_step
        );
        let _ = write!(
            s,
            r#"<text x="{}" y="{}">{:.3e}</text>"#,
            x0 + 4.0,
            pad + 14.0,
            hi.exp()
        );
    }
    s.push_str("</svg>\n");
    s
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn csv_round_trips_exactly() {
        let rows = vec![
            LogRow {
                phase: 1,
                step: 1,
                lr: 1e-3,
                loss: 0.123456789012345,
                recon_px: Some(12.5),
                commitment: Some(3e-7),
                ..Default::default()
            },
            LogRow {
                phase: 2,
                step: 7,
                lr: 2.9e-4,
                loss: 1.0 / 3.0,
                focal_primary: Some(0.1),
                grad_norm: Some(4.2),
                val_loss: Some(0.5),
                ..Default::default()
            },
        ];
        let text = to_csv(&rows);
        let parsed: Vec<LogRow> = text
            .lines()
            .skip(1)
            .map(|l| LogRow::parse(l).unwrap())
            .collect();
        assert_eq!(parsed, rows);
        assert_eq!(to_csv(&parsed), text);
        assert!(to_svg(&rows).contains("<polyline"));
    }
}
