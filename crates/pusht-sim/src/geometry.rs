//! The Push-T world's fixed geometry: the T block, the goal, the walls and the keypoints.
//!
//! Coordinates are pixels of the 512 × 512 world, x to the right and **y down** (pymunk coordinates
//! are used directly as image rows and columns in gym-pusht). A block pose is the position of the
//! body origin (the top-centre of the T's bar) and the angle; rotating by `angle` maps a local point
//! `(x, y)` to `(x cos − y sin, x sin + y cos)` + origin, exactly as pymunk's `Vec2d.rotated`.
//!
//! ```
//! use pusht_sim::{Pose, GOAL_POSE, vertices};
//! let v = vertices(&Pose::new(256.0, 300.0, 0.0));
//! assert_eq!(v[0], [196.0, 300.0]); // bar, top-left
//! assert!((vertices(&GOAL_POSE)[2][1] - 319.640).abs() < 1e-3);
//! ```

/// Side of the square world in pixels.
pub const WORLD_SIZE: f64 = 512.0;
/// Radius of the agent disk (pixels).
pub const AGENT_RADIUS: f64 = 15.0;
/// Radius of the wall segments (pixels).
pub const WALL_RADIUS: f64 = 2.0;
/// Wall segments `(a, b)` (pymunk static segments of radius 2; inner faces at 7 and 504).
pub const WALLS: [([f64; 2], [f64; 2]); 4] = [
    ([5.0, 506.0], [5.0, 5.0]),
    ([5.0, 5.0], [506.0, 5.0]),
    ([506.0, 5.0], [506.0, 506.0]),
    ([5.0, 506.0], [506.0, 506.0]),
];

/// Block mass (the reference's `mass = 1`).
pub const BLOCK_MASS: f64 = 1.0;
/// Block angular inertia about its centre of gravity: 3000, the reference's value
/// (`moment_for_poly(1, bar)` added twice, a copy-paste in `add_tee`; a uniform T would have ~1932).
pub const BLOCK_INERTIA: f64 = 3000.0;
/// Block centre of gravity in local coordinates: the plain mean of the two rectangle centroids
/// (the reference's value, not the area-weighted (0, 40.71)).
pub const BLOCK_COG: [f64; 2] = [0.0, 45.0];
/// Area of the T (bar 120 × 30 + stem 30 × 90), the coverage denominator.
pub const T_AREA: f64 = 6300.0;

/// The 8 outline vertices of the T in local coordinates, in pymunk's stored order:
/// bar top-left, top-right, bottom-right, bottom-left, then stem top-left, top-right, bottom-right,
/// bottom-left (y down). This is gym-pusht's `environment_state` order.
pub const LOCAL_VERTICES: [[f64; 2]; 8] = [
    [-60.0, 0.0],
    [60.0, 0.0],
    [60.0, 30.0],
    [-60.0, 30.0],
    [-15.0, 30.0],
    [15.0, 30.0],
    [15.0, 120.0],
    [-15.0, 120.0],
];

/// diffusion_policy's 9 block keypoints in local coordinates (`PymunkKeypointManager` farthest-point
/// sampling of the rendered T with `seed=0`; values from `docs/reference/gym-pusht.md` §9, reproduced with
/// pygame 2.6.1 and by an independent regeneration to 6 decimals).
pub const DP_KEYPOINTS_LOCAL: [[f64; 2]; 9] = [
    [9.269_786_713_8, 90.040_973_523_9],
    [-60.983_472_364_5, -1.186_729_760_8],
    [60.912_755_577_3, -1.393_364_224_2],
    [-0.270_503_439_0, 25.543_624_991_5],
    [-14.064_927_576_2, 122.815_854_154_1],
    [39.002_738_500_2, 32.857_404_276_6],
    [-39.966_414_424_7, 32.729_655_446_4],
    [-16.824_344_379_4, 62.863_178_922_3],
    [23.541_461_220_2, -1.700_288_109_5],
];

/// The goal pose `[256, 256, π/4]` of both gym-pusht and diffusion_policy.
pub const GOAL_POSE: Pose = Pose {
    x: 256.0,
    y: 256.0,
    angle: std::f64::consts::FRAC_PI_4,
};

/// A block pose: body-origin position (pixels) and angle (radians, not wrapped).
#[derive(Clone, Copy, Debug, PartialEq, Default, serde::Serialize, serde::Deserialize)]
pub struct Pose {
    /// Body origin x (pixels).
    pub x: f64,
    /// Body origin y (pixels, down).
    pub y: f64,
    /// Angle (radians), as stored: not wrapped to `[0, 2π)`.
    pub angle: f64,
}

impl Pose {
    /// A pose from its three numbers.
    pub const fn new(x: f64, y: f64, angle: f64) -> Self {
        Self { x, y, angle }
    }

    /// Maps a local point to world coordinates (pymunk's `v.rotated(angle) + position`).
    #[inline]
    pub fn to_world(&self, local: [f64; 2]) -> [f64; 2] {
        let (s, c) = self.angle.sin_cos();
        to_world_sc(self, s, c, local)
    }
}

#[inline]
fn to_world_sc(p: &Pose, s: f64, c: f64, v: [f64; 2]) -> [f64; 2] {
    [v[0] * c - v[1] * s + p.x, v[0] * s + v[1] * c + p.y]
}

/// The 8 world-space outline vertices of the T at `pose` (order of [`LOCAL_VERTICES`]).
pub fn vertices(pose: &Pose) -> [[f64; 2]; 8] {
    let (s, c) = pose.angle.sin_cos();
    LOCAL_VERTICES.map(|v| to_world_sc(pose, s, c, v))
}

/// The 9 world-space diffusion_policy keypoints of the T at `pose` (order of [`DP_KEYPOINTS_LOCAL`]).
pub fn keypoints(pose: &Pose) -> [[f64; 2]; 9] {
    let (s, c) = pose.angle.sin_cos();
    DP_KEYPOINTS_LOCAL.map(|v| to_world_sc(pose, s, c, v))
}

/// Python's float `x % m` for `m > 0`: the result lies in `[0, m)` also for negative `x`
/// (CPython `float_rem`: `fmod`, then shift by `m` when the signs differ).
pub fn py_mod(x: f64, m: f64) -> f64 {
    let r = x % m;
    if r != 0.0 {
        if (m < 0.0) != (r < 0.0) { r + m } else { r }
    } else {
        0.0f64.copysign(m)
    }
}

/// The observation angle `angle mod 2π` (Python semantics, see [`py_mod`]).
pub fn wrap_angle(angle: f64) -> f64 {
    py_mod(angle, std::f64::consts::TAU)
}

/// Lower bound on the distance from point `p` (world) to the T at `pose` (0 inside).
///
/// Exact distance to the union of the two rectangles, computed in the block frame.
pub fn distance_to_block(p: [f64; 2], pose: &Pose) -> f64 {
    let (s, c) = pose.angle.sin_cos();
    let (dx, dy) = (p[0] - pose.x, p[1] - pose.y);
    // Inverse rotation into the local frame.
    let lx = c * dx + s * dy;
    let ly = -s * dx + c * dy;
    let rect = |x0: f64, x1: f64, y0: f64, y1: f64| {
        let ex = (x0 - lx).max(lx - x1).max(0.0);
        let ey = (y0 - ly).max(ly - y1).max(0.0);
        (ex * ex + ey * ey).sqrt()
    };
    rect(-60.0, 60.0, 0.0, 30.0).min(rect(-15.0, 15.0, 30.0, 120.0))
}

/// Whether a contact solve may be needed for a substep: the agent (at `agent`, moving by at most
/// `travel` px during the substep) can touch the block, or the block is near a wall.
///
/// `margin` covers an engine's predictive contacts (rapier's prediction distance) plus slack; outside
/// it no engine produces a contact constraint, the block stays exactly at rest and skipping the solve
/// changes nothing (tested bit for bit against the always-solve path).
pub(crate) fn needs_solve(agent: [f64; 2], travel: f64, block: &Pose, margin: f64) -> bool {
    if distance_to_block(agent, block) <= AGENT_RADIUS + travel + margin {
        return true;
    }
    // Walls: inner faces at 5 ± 2 and 506 ∓ 2; the T's outline vertices bound its extent.
    let lo = 5.0 + WALL_RADIUS + margin;
    let hi = 506.0 - WALL_RADIUS - margin;
    let (s, c) = block.angle.sin_cos();
    LOCAL_VERTICES.iter().any(|v| {
        let x = v[0] * c - v[1] * s + block.x;
        let y = v[0] * s + v[1] * c + block.y;
        !(lo..=hi).contains(&x) || !(lo..=hi).contains(&y)
    })
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn goal_vertices_match_reference() {
        // docs/reference/gym-pusht.md §6: goal T world vertices (pymunk, 3 decimals).
        let want = [
            [213.574, 213.574],
            [298.426, 298.426],
            [277.213, 319.640],
            [192.360, 234.787],
            [224.180, 266.607],
            [245.393, 287.820],
            [181.754, 351.459],
            [160.541, 330.246],
        ];
        for (g, w) in vertices(&GOAL_POSE).iter().zip(want) {
            assert!(
                (g[0] - w[0]).abs() < 1e-3 && (g[1] - w[1]).abs() < 1e-3,
                "{g:?} vs {w:?}"
            );
        }
    }

    #[test]
    fn py_mod_follows_python() {
        // Python: -0.9049274284249247 % (2*math.pi) == 5.3782578787546615 (dp_eval_inits seed 100000).
        assert_eq!(wrap_angle(-0.9049274284249247), 5.3782578787546615);
        assert_eq!(wrap_angle(1.0), 1.0);
        assert_eq!(wrap_angle(0.0), 0.0);
        assert_eq!(wrap_angle(-0.0), 0.0);
        // Python: (-1e-20) % (2*math.pi) == 6.283185307179586 (rounds up to 2π, as numpy/CPython do).
        assert_eq!(wrap_angle(-1e-20), std::f64::consts::TAU);
        // Python: 7.0 % (2*math.pi) == 0.7168146928204138
        assert_eq!(wrap_angle(7.0), 0.7168146928204138);
    }
}
