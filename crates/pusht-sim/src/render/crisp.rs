//! The crisp renderer behind [`super::render`] and the GIFs: one sample at each pixel centre,
//! colours exactly from the palette, any size.
//!
//! Each shape is tested only inside its bounding box (plus a pixel), which gives the same pixels
//! as testing everywhere and skips most of the work on the mostly white frame.

use super::{
    AGENT, AGENT_INNER, AGENT_INNER_RADIUS, BACKGROUND, BLOCK_EDGE, BLOCK_FILL, Frame, GOAL,
    MARKER, PALETTE, Scene, WALL,
};
use crate::geometry::{AGENT_RADIUS, GOAL_POSE, Pose, WALL_RADIUS, WALLS, WORLD_SIZE, vertices};

/// Half-width of the block outline in world pixels (pymunk_override's `radius = 2`).
const OUTLINE: f64 = 2.0;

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

/// An axis-aligned box `[x0, x1, y0, y1]` outside which a shape's test is false.
#[derive(Clone, Copy)]
struct Bounds([f64; 4]);

impl Bounds {
    /// The box of `points` grown by `margin`.
    fn of(points: &[[f64; 2]], margin: f64) -> Self {
        let mut b = [
            f64::INFINITY,
            f64::NEG_INFINITY,
            f64::INFINITY,
            f64::NEG_INFINITY,
        ];
        for p in points {
            b = [
                b[0].min(p[0]),
                b[1].max(p[0]),
                b[2].min(p[1]),
                b[3].max(p[1]),
            ];
        }
        Self([b[0] - margin, b[1] + margin, b[2] - margin, b[3] + margin])
    }
    #[inline]
    fn contains(&self, w: [f64; 2]) -> bool {
        w[0] >= self.0[0] && w[0] <= self.0[1] && w[1] >= self.0[2] && w[1] <= self.0[3]
    }
}

/// The frames of reference and bounding boxes of one scene.
struct Shapes {
    goal: Local,
    block: Local,
    agent: [f64; 2],
    goal_box: Bounds,
    block_box: Bounds,
    agent_box: Bounds,
    wall_boxes: [Bounds; 4],
}

impl Shapes {
    fn new(scene: &Scene) -> Self {
        let r = AGENT_RADIUS + 1.0;
        let a = scene.agent;
        Self {
            goal: Local::new(&GOAL_POSE),
            block: Local::new(&scene.block),
            agent: a,
            goal_box: Bounds::of(&vertices(&GOAL_POSE), 1.0),
            block_box: Bounds::of(&vertices(&scene.block), OUTLINE + 1.0),
            agent_box: Bounds::of(&[[a[0] - r, a[1] - r], [a[0] + r, a[1] + r]], 0.0),
            wall_boxes: WALLS.map(|(p, q)| Bounds::of(&[p, q], WALL_RADIUS + 1.0)),
        }
    }

    /// The palette index of world point `w` (each test skipped outside its box).
    fn shade(&self, w: [f64; 2]) -> u8 {
        let mut px = BACKGROUND;
        if self.goal_box.contains(w) {
            let gl = self.goal.of(w);
            if RECTS.iter().any(|r| rect_dist(gl, r).1) {
                px = GOAL;
            }
        }
        if WALLS
            .iter()
            .zip(&self.wall_boxes)
            .any(|(&(a, b), bx)| bx.contains(w) && dist_to_segment(w, a, b) <= WALL_RADIUS)
        {
            px = WALL;
        }
        if self.block_box.contains(w) {
            let bl = self.block.of(w);
            for r in &RECTS {
                let (d, inside) = rect_dist(bl, r);
                if inside && d > OUTLINE {
                    px = BLOCK_FILL;
                } else if d <= OUTLINE {
                    px = BLOCK_EDGE;
                }
            }
        }
        if self.agent_box.contains(w) {
            let (dx, dy) = (w[0] - self.agent[0], w[1] - self.agent[1]);
            let d2 = dx * dx + dy * dy;
            if d2 <= AGENT_INNER_RADIUS_F * AGENT_INNER_RADIUS_F {
                px = AGENT_INNER;
            } else if d2 <= AGENT_RADIUS * AGENT_RADIUS {
                px = AGENT;
            }
        }
        px
    }
}

/// The inner disk's radius as a float.
const AGENT_INNER_RADIUS_F: f64 = AGENT_INNER_RADIUS as f64;

/// Palette indices of `scene` at `size × size` (marker included).
pub(crate) fn raster_indexed(scene: &Scene, size: u32) -> Vec<u8> {
    let n = size as usize;
    let k = WORLD_SIZE / f64::from(size);
    let shapes = Shapes::new(scene);
    let mut out = vec![BACKGROUND; n * n];
    for row in 0..n {
        let y = (row as f64 + 0.5) * k;
        for col in 0..n {
            let x = (col as f64 + 0.5) * k;
            out[row * n + col] = shapes.shade([x, y]);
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
