//! The paper's reported numbers (Tables 1 and 2), printed beside ours.
//!
//! Transcribed from the paper's §5.1 (Table 1: success %, mean ± std over 3 seeds) and §5.3 (Table 2:
//! average TVD, σ = tanh(TVD) and latent difference); both are reproduced in `docs/reference/paper.md`
//! §5.1 and §5.3. The noise columns are η = 0, 1.0, 1.5.

/// Noise levels of the paper's columns.
pub const NOISE_LEVELS: [f64; 3] = [0.0, 1.0, 1.5];

/// One row of Table 1: policy name, action horizon, and (mean, std) per noise level.
#[derive(Clone, Copy, Debug)]
pub struct Table1Row {
    /// Action horizon (1 = closed loop, 3 = open loop).
    pub ah: usize,
    /// Policy as the paper names it.
    pub policy: &'static str,
    /// Success % (mean, std) at η = 0, 1.0, 1.5.
    pub success: [(f64, f64); 3],
}

/// Table 1 of the paper.
pub const TABLE1: [Table1Row; 5] = [
    Table1Row {
        ah: 1,
        policy: "BID",
        success: [(66.67, 12.06), (44.67, 13.61), (34.67, 11.02)],
    },
    Table1Row {
        ah: 1,
        policy: "TVD-BID",
        success: [(64.00, 19.00), (50.67, 15.23), (39.33, 6.11)],
    },
    Table1Row {
        ah: 1,
        policy: "Sliding Window-BID",
        success: [(66.0, 8.03), (46.12, 13.07), (38.0, 5.62)],
    },
    Table1Row {
        ah: 3,
        policy: "BID",
        success: [(62.00, 3.46), (42.00, 5.29), (32.67, 3.06)],
    },
    Table1Row {
        ah: 3,
        policy: "TVD-BID",
        success: [(72.00, 10.58), (52.67, 8.08), (36.00, 7.21)],
    },
];

/// One row of Table 2.
#[derive(Clone, Copy, Debug)]
pub struct Table2Row {
    /// Action horizon.
    pub ah: usize,
    /// Noise level η.
    pub noise: f64,
    /// Average TVD̄ over decisions.
    pub tvd: f64,
    /// Average over decisions of σ = tanh(TVD̄) (s = 1).
    pub sigma: f64,
    /// Average latent difference between consecutive decisions.
    pub latent_diff: f64,
}

/// Table 2 of the paper.
pub const TABLE2: [Table2Row; 6] = [
    Table2Row {
        ah: 1,
        noise: 0.0,
        tvd: 0.6306,
        sigma: 0.5585,
        latent_diff: 0.996,
    },
    Table2Row {
        ah: 1,
        noise: 1.0,
        tvd: 0.7022,
        sigma: 0.6057,
        latent_diff: 1.030,
    },
    Table2Row {
        ah: 1,
        noise: 1.5,
        tvd: 0.7431,
        sigma: 0.6310,
        latent_diff: 8.760,
    },
    Table2Row {
        ah: 3,
        noise: 0.0,
        tvd: 0.9038,
        sigma: 0.7177,
        latent_diff: 1.365,
    },
    Table2Row {
        ah: 3,
        noise: 1.0,
        tvd: 0.9510,
        sigma: 0.7393,
        latent_diff: 1.380,
    },
    Table2Row {
        ah: 3,
        noise: 1.5,
        tvd: 0.9674,
        sigma: 0.7473,
        latent_diff: 1.620,
    },
];

/// The paper's Table 1 entry for (`ah`, `policy`, noise column `col`), if it reports one.
pub fn reported_success(ah: usize, policy: &str, col: usize) -> Option<(f64, f64)> {
    TABLE1
        .iter()
        .find(|r| r.ah == ah && r.policy == policy)
        .map(|r| r.success[col])
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn table2_sigma_is_the_mean_of_tanh() {
        // The paper's σ column is the mean over decisions of tanh(TVD̄) (s = 1). tanh is concave on
        // [0, ∞), so by Jensen it sits at or just below tanh(mean TVD̄): a transcription check.
        for r in TABLE2 {
            let gap = r.tvd.tanh() - r.sigma;
            assert!((-1e-4..2e-3).contains(&gap), "{r:?}: gap {gap}");
        }
    }
}
