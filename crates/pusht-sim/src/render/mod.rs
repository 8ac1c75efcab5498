//! RGB frames, PNG images and animated GIFs of Push-T states, in gym-pusht's colours
//! (feature `render`).
//!
//! gym-pusht draws with pygame on a 512 × 512 canvas whose pixels are world coordinates (y down):
//! a white background, the goal T filled light green (144, 238, 144), the walls as light-grey fat
//! segments (211, 211, 211), each block rectangle filled (143, 163, 184) and outlined by 2-px fat
//! segments (119, 136, 153), the agent as a royal-blue disk of radius 15 (65, 105, 225) with an
//! inner disk of radius 11 (78, 126, 255), and, when rendering with an action, a red cross at the
//! target (`docs/reference/gym-pusht.md` §8). Observation images are that canvas resized to 96 × 96
//! with OpenCV's bilinear `cv2.resize`.
//!
//! [`render`] rasterises at any size directly (one sample at each pixel centre, colours exactly
//! from the palette: crisp frames for viewing and GIFs); [`render_observation`] mimics the
//! reference observation (512 canvas, then bilinear resize).
//!
//! ```
//! use pusht_sim::render::{render, Scene};
//! use pusht_sim::{Pose, GOAL_POSE};
//! let f = render(&Scene { agent: [256.0, 400.0], block: GOAL_POSE, action: None }, 96);
//! assert_eq!((f.width, f.height, f.rgb.len()), (96, 96, 96 * 96 * 3));
//! // The goal is fully covered by the block: no light green left.
//! assert!(f.rgb.chunks(3).all(|p| p != [144, 238, 144]));
//! ```

mod encode;

pub use encode::{encode_gif, encode_png};

use crate::geometry::{AGENT_RADIUS, GOAL_POSE, Pose, WALL_RADIUS, WALLS, WORLD_SIZE};

/// Palette index of each layer (also the GIF palette order).
pub const PALETTE: [[u8; 3]; 8] = [
    [255, 255, 255], // background
    [144, 238, 144], // goal T (LightGreen)
    [211, 211, 211], // walls (LightGray)
    [143, 163, 184], // block fill (1.2 × LightSlateGray)
    [119, 136, 153], // block outline (LightSlateGray)
    [65, 105, 225],  // agent (RoyalBlue)
    [78, 126, 255],  // agent inner disk (1.2 × RoyalBlue)
    [255, 0, 0],     // action marker
];

const BACKGROUND: u8 = 0;
const GOAL: u8 = 1;
const WALL: u8 = 2;
const BLOCK_FILL: u8 = 3;
const BLOCK_EDGE: u8 = 4;
const AGENT: u8 = 5;
const AGENT_INNER: u8 = 6;
const MARKER: u8 = 7;

/// Half-width of the block outline in world pixels (pymunk_override's `radius = 2`).
const OUTLINE: f64 = 2.0;
/// Radius of the agent's inner disk (`round(radius − 4)`).
const AGENT_INNER_RADIUS: f64 = 11.0;

/// What to draw: agent position, block pose and, optionally, the action (target) marker.
#[derive(Clone, Copy, Debug, PartialEq)]
pub struct Scene {
    /// Agent position (world pixels).
    pub agent: [f64; 2],
    /// Block pose (body origin, angle).
    pub block: Pose,
    /// Target of the last action, drawn as a red cross.
    pub action: Option<[f64; 2]>,
}

impl Scene {
    /// The scene of a state vector `[agent_x, agent_y, block_x, block_y, angle]`.
    pub fn from_state(state: &[f64; 5], action: Option<[f64; 2]>) -> Self {
        Self {
            agent: [state[0], state[1]],
            block: Pose::new(state[2], state[3], state[4]),
            action,
        }
    }
}

/// An RGB image, rows top to bottom, 3 bytes per pixel.
#[derive(Clone, Debug, PartialEq, Eq)]
pub struct Frame {
    /// Width in pixels.
    pub width: u32,
    /// Height in pixels.
    pub height: u32,
    /// `height × width × 3` bytes (HWC, like the reference observation).
    pub rgb: Vec<u8>,
}

/// Local rectangles `[x0, x1, y0, y1]` of the T (bar, stem) and their vertices.
const RECTS: [[f64; 4]; 2] = [[-60.0, 60.0, 0.0, 30.0], [-15.0, 15.0, 30.0, 120.0]];

fn dist_to_segment(p: [f64; 2], a: [f64; 2], b: [f64; 2]) -> f64 {
    let (dx, dy) = (b[0] - a[0], b[1] - a[1]);
    let len2 = dx * dx + dy * dy;
    let t = if len2 > 0.0 {
        (((p[0] - a[0]) * dx + (p[1] - a[1]) * dy) / len2).clamp(0.0, 1.0)
    } else {
        0.0
    };
    let (ex, ey) = (a[0] + t * dx - p[0], a[1] + t * dy - p[1]);
    (ex * ex + ey * ey).sqrt()
}

/// A pose's inverse transform, to test world points against local rectangles.
struct Local {
    x: f64,
    y: f64,
    c: f64,
    s: f64,
}

impl Local {
    fn new(p: &Pose) -> Self {
        let (s, c) = p.angle.sin_cos();
        Self {
            x: p.x,
            y: p.y,
            c,
            s,
        }
    }
    #[inline]
    fn of(&self, w: [f64; 2]) -> [f64; 2] {
        let (dx, dy) = (w[0] - self.x, w[1] - self.y);
        [self.c * dx + self.s * dy, -self.s * dx + self.c * dy]
    }
}

/// Distance from local point `l` to rectangle `r` (0 inside) and whether it is inside.
#[inline]
fn rect_dist(l: [f64; 2], r: &[f64; 4]) -> (f64, bool) {
    let ex = (r[0] - l[0]).max(l[0] - r[1]);
    let ey = (r[2] - l[1]).max(l[1] - r[3]);
    if ex <= 0.0 && ey <= 0.0 {
        // Inside: distance to the nearest edge (negative depth), reported as a positive number.
        (-(ex.max(ey)), true)
    } else {
        let (ex, ey) = (ex.max(0.0), ey.max(0.0));
        ((ex * ex + ey * ey).sqrt(), false)
    }
}

/// The palette index of world point `w`.
fn shade(w: [f64; 2], goal: &Local, block: &Local, agent: [f64; 2]) -> u8 {
    let mut px = BACKGROUND;
    let gl = goal.of(w);
    if RECTS.iter().any(|r| rect_dist(gl, r).1) {
        px = GOAL;
    }
    if WALLS
        .iter()
        .any(|&(a, b)| dist_to_segment(w, a, b) <= WALL_RADIUS)
    {
        px = WALL;
    }
    let bl = block.of(w);
    for r in &RECTS {
        let (d, inside) = rect_dist(bl, r);
        if inside && d > OUTLINE {
            px = BLOCK_FILL;
        } else if d <= OUTLINE {
            px = BLOCK_EDGE;
        }
    }
    let (dx, dy) = (w[0] - agent[0], w[1] - agent[1]);
    let d2 = dx * dx + dy * dy;
    if d2 <= AGENT_INNER_RADIUS * AGENT_INNER_RADIUS {
        px = AGENT_INNER;
    } else if d2 <= AGENT_RADIUS * AGENT_RADIUS {
        px = AGENT;
    }
    px
}

/// Palette indices of `scene` at `size × size` (marker included).
pub(crate) fn raster_indexed(scene: &Scene, size: u32) -> Vec<u8> {
    let n = size as usize;
    let k = WORLD_SIZE / f64::from(size);
    let goal = Local::new(&GOAL_POSE);
    let block = Local::new(&scene.block);
    let mut out = vec![BACKGROUND; n * n];
    for row in 0..n {
        let y = (row as f64 + 0.5) * k;
        for col in 0..n {
            let x = (col as f64 + 0.5) * k;
            out[row * n + col] = shade([x, y], &goal, &block, scene.agent);
        }
    }
    if let Some(a) = scene.action {
        draw_marker(&mut out, n, a, |buf, i| buf[i] = MARKER);
    }
    out
}

/// OpenCV's `drawMarker(MARKER_CROSS)` as gym-pusht sizes it: arms of `int(8/96·size)` px in
/// total, thickness `int(1/96·size)` (at least 1), centred at the target scaled to the image.
fn draw_marker<T>(buf: &mut T, n: usize, action: [f64; 2], mut put: impl FnMut(&mut T, usize)) {
    if !(action[0].is_finite() && action[1].is_finite()) {
        return;
    }
    let scale = n as f64 / WORLD_SIZE;
    let (cx, cy) = (
        (action[0] * scale).round() as i64,
        (action[1] * scale).round() as i64,
    );
    let half = ((8.0 / 96.0 * n as f64) as i64 / 2).max(1);
    let thick = ((1.0 / 96.0 * n as f64) as i64).max(1);
    let lo = -(thick / 2);
    let hi = lo + thick;
    let mut plot = |x: i64, y: i64| {
        if (0..n as i64).contains(&x) && (0..n as i64).contains(&y) {
            put(buf, y as usize * n + x as usize);
        }
    };
    for d in -half..=half {
        for t in lo..hi {
            plot(cx + d, cy + t);
            plot(cx + t, cy + d);
        }
    }
}

fn to_rgb(indexed: &[u8], size: u32) -> Frame {
    let mut rgb = Vec::with_capacity(indexed.len() * 3);
    for &i in indexed {
        rgb.extend_from_slice(&PALETTE[i as usize]);
    }
    Frame {
        width: size,
        height: size,
        rgb,
    }
}

/// Renders `scene` at `size × size` pixels (any size ≥ 1): one sample at each pixel centre, exact
/// palette colours.
pub fn render(scene: &Scene, size: u32) -> Frame {
    to_rgb(&raster_indexed(scene, size.max(1)), size.max(1))
}

/// Renders like the reference observation: the 512 × 512 canvas resized to `size × size` with
/// bilinear interpolation (OpenCV `INTER_LINEAR` sampling: source coordinate
/// `(i + 0.5)·512/size − 0.5`). The action marker, if any, is drawn after the resize as in
/// gym-pusht's `render()`.
pub fn render_observation(scene: &Scene, size: u32) -> Frame {
    let size = size.max(1);
    let canvas = to_rgb(
        &raster_indexed(
            &Scene {
                action: None,
                ..*scene
            },
            512,
        ),
        512,
    );
    let n = size as usize;
    let src = 512usize;
    let scale = src as f64 / n as f64;
    // Per output coordinate: the two source indices and the weight of the second.
    let taps: Vec<(usize, usize, f64)> = (0..n)
        .map(|i| {
            let f = ((i as f64 + 0.5) * scale - 0.5).max(0.0);
            let i0 = (f.floor() as usize).min(src - 1);
            let i1 = (i0 + 1).min(src - 1);
            (i0, i1, f - i0 as f64)
        })
        .collect();
    let mut rgb = vec![0u8; n * n * 3];
    for (r, &(r0, r1, wr)) in taps.iter().enumerate() {
        for (c, &(c0, c1, wc)) in taps.iter().enumerate() {
            for ch in 0..3 {
                let p = |y: usize, x: usize| f64::from(canvas.rgb[(y * src + x) * 3 + ch]);
                let top = p(r0, c0) * (1.0 - wc) + p(r0, c1) * wc;
                let bot = p(r1, c0) * (1.0 - wc) + p(r1, c1) * wc;
                rgb[(r * n + c) * 3 + ch] = (top * (1.0 - wr) + bot * wr).round() as u8;
            }
        }
    }
    if let Some(a) = scene.action {
        draw_marker(&mut rgb, n, a, |buf, i| {
            buf[i * 3..i * 3 + 3].copy_from_slice(&PALETTE[MARKER as usize])
        });
    }
    Frame {
        width: size,
        height: size,
        rgb,
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    fn at(f: &Frame, x: f64, y: f64) -> [u8; 3] {
        let k = f64::from(f.width) / WORLD_SIZE;
        let (c, r) = ((x * k) as usize, (y * k) as usize);
        let i = (r * f.width as usize + c) * 3;
        [f.rgb[i], f.rgb[i + 1], f.rgb[i + 2]]
    }

    #[test]
    fn colours_where_the_shapes_are() {
        let scene = Scene {
            agent: [100.0, 400.0],
            block: Pose::new(380.0, 100.0, 0.0),
            action: Some([450.0, 450.0]),
        };
        let f = render(&scene, 512);
        assert_eq!(at(&f, 256.0, 256.0), PALETTE[GOAL as usize]); // goal centre, no block there
        assert_eq!(at(&f, 100.0, 400.0), PALETTE[AGENT_INNER as usize]);
        assert_eq!(at(&f, 113.5, 400.0), PALETTE[AGENT as usize]);
        assert_eq!(at(&f, 380.0, 115.0), PALETTE[BLOCK_FILL as usize]); // inside the bar
        assert_eq!(at(&f, 380.0, 100.5), PALETTE[BLOCK_EDGE as usize]); // on the bar's top edge
        assert_eq!(at(&f, 5.0, 200.0), PALETTE[WALL as usize]);
        assert_eq!(at(&f, 450.0, 450.0), PALETTE[MARKER as usize]);
        assert_eq!(at(&f, 30.0, 30.0), PALETTE[BACKGROUND as usize]);
    }

    #[test]
    fn any_size_and_observation_resize() {
        let scene = Scene {
            agent: [256.0, 400.0],
            block: Pose::new(256.0, 300.0, 0.3),
            action: None,
        };
        for size in [1, 17, 96, 700] {
            let f = render(&scene, size);
            assert_eq!(f.rgb.len(), (size * size * 3) as usize);
        }
        let obs = render_observation(&scene, 96);
        assert_eq!(obs.rgb.len(), 96 * 96 * 3);
        // The agent's centre is blue in the resized observation too.
        let p = at(&obs, 256.0, 400.0);
        assert!(p[2] > 200 && p[0] < 120, "{p:?}");
    }
}
