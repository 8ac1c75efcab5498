//! The reference environment's fixed physics (gym-pusht's `PushTEnv`, `docs/reference/gym-pusht.md`
//! §2): the substep, the substeps per action and the gains of the agent's PD controller, shared by the
//! environment and both contact engines.

/// Physics substep (s): 100 Hz, as `sim_hz = 100` in the reference.
pub const DT: f64 = 0.01;
/// Substeps per action (10 Hz control).
pub const SUBSTEPS: usize = 10;
/// Position gain of the agent's PD controller (`k_p`).
pub const KP: f64 = 100.0;
/// Velocity gain of the agent's PD controller (`k_v`).
pub const KV: f64 = 20.0;
