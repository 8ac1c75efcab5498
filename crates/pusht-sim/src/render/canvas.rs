//! gym-pusht's 512 × 512 pygame canvas, drawn as its observation path draws it
//! (`docs/reference/gym-pusht.md` §8), into palette indices and only on the rows a resize reads.
//!
//! Draw order: white, the goal T (two pygame polygons), then pymunk's `debug_draw`: the dynamic
//! shapes (the bar, the stem — each a filled polygon plus four fat-segment outlines — and the
//! agent's two disks), the static walls (fat segments, drawn over everything else), and finally
//! the collision marks of the last substep (antialiased lines, [`super::contacts`]). The goal and
//! the walls never move: they are rasterised once into per-row runs.

use std::sync::OnceLock;

use super::contacts;
use super::pygame::{self, SIDE, Target, py_round};
use super::{
    AGENT, AGENT_INNER, AGENT_INNER_RADIUS, BACKGROUND, BLOCK_EDGE, BLOCK_FILL, GOAL, PALETTE,
    Scene, WALL,
};
use crate::geometry::{AGENT_RADIUS, GOAL_POSE, Pose, WALLS, vertices};

const W: usize = SIDE as usize;
/// Row slot of a row the canvas does not keep.
const NO_SLOT: u16 = u16::MAX;
/// pymunk's default collision-point colour.
pub(crate) const CONTACT_RGB: [u8; 3] = [231, 76, 60];
/// Colours a canvas can hold: the palette, then antialiased blends.
const MAX_COLOURS: usize = 256;

/// One frame's canvas: palette indices of the kept rows and the colour of each index.
#[derive(Clone, Debug)]
pub(crate) struct Canvas {
    slot: Vec<u16>,
    kept: Vec<u16>,
    px: Vec<u8>,
    colours: Vec<[u8; 3]>,
}

impl Canvas {
    /// A canvas keeping the rows where `keep` is true (512 entries).
    pub(crate) fn new(keep: &[bool]) -> Self {
        let mut slot = vec![NO_SLOT; W];
        let mut kept = Vec::new();
        for (y, &k) in keep.iter().enumerate().take(W) {
            if k {
                slot[y] = kept.len() as u16;
                kept.push(y as u16);
            }
        }
        let mut colours = Vec::with_capacity(MAX_COLOURS);
        colours.extend_from_slice(&PALETTE);
        Self {
            slot,
            px: vec![BACKGROUND; kept.len() * W],
            kept,
            colours,
        }
    }

    /// The palette indices of row `y`, if kept.
    #[inline]
    pub(crate) fn row(&self, y: usize) -> Option<&[u8]> {
        let s = self.slot[y];
        (s != NO_SLOT).then(|| &self.px[s as usize * W..(s as usize + 1) * W])
    }

    /// The colour of each palette index used.
    #[inline]
    pub(crate) fn colours(&self) -> &[[u8; 3]] {
        &self.colours
    }

    /// Draws `scene` (its action marker is not part of the canvas; a far object is not drawn).
    pub(crate) fn draw(&mut self, scene: &Scene) {
        let layers = Layers::get();
        self.colours.truncate(PALETTE.len());
        for (s, &y) in self.kept.iter().enumerate() {
            let row = &mut self.px[s * W..(s + 1) * W];
            for &(x0, x1, c) in layers.base.row(y as usize) {
                row[x0 as usize..=x1 as usize].fill(c);
            }
        }
        if scene.block_near() {
            draw_block(self, &scene.block);
        }
        if scene.agent_near() {
            let a = [py_round(scene.agent[0]), py_round(scene.agent[1])];
            pygame::fill_circle(self, a[0], a[1], py_round(AGENT_RADIUS), AGENT);
            pygame::fill_circle(self, a[0], a[1], AGENT_INNER_RADIUS, AGENT_INNER);
        }
        for (s, &y) in self.kept.iter().enumerate() {
            let row = &mut self.px[s * W..(s + 1) * W];
            for &(x0, x1, c) in layers.walls.row(y as usize) {
                row[x0 as usize..=x1 as usize].fill(c);
            }
        }
        if !scene.block_near() {
            return; // No contacts far away.
        }
        let marks = contacts::marks(scene.agent, &scene.block, scene.agent_near());
        for &(a, b) in &marks.segs[..marks.len] {
            // pymunk_override's `draw_segment`: `aalines` between the pygame-rounded ends.
            let p = |v: [f64; 2]| [py_round(v[0]) as f32, py_round(v[1]) as f32];
            pygame::aaline(self, p(a), p(b), CONTACT_RGB);
        }
    }

    /// The index of colour `rgb`, added if new; when the table is full, the nearest colour.
    fn index_of(&mut self, rgb: [u8; 3]) -> u8 {
        if let Some(i) = self.colours.iter().position(|&c| c == rgb) {
            return i as u8;
        }
        if self.colours.len() < MAX_COLOURS {
            self.colours.push(rgb);
            return (self.colours.len() - 1) as u8;
        }
        // Not reached by Push-T scenes (at most 18 short marks); a bounded fallback.
        let dist = |c: &[u8; 3]| -> u32 {
            (0..3)
                .map(|k| u32::from(c[k].abs_diff(rgb[k])))
                .sum::<u32>()
        };
        let mut best = 0;
        for (i, c) in self.colours.iter().enumerate() {
            if dist(c) < dist(&self.colours[best]) {
                best = i;
            }
        }
        best as u8
    }
}

impl Target for Canvas {
    #[inline]
    fn span(&mut self, y: i32, x0: i32, x1: i32, colour: u8) {
        let s = self.slot[y as usize];
        if s != NO_SLOT {
            let base = s as usize * W;
            self.px[base + x0 as usize..=base + x1 as usize].fill(colour);
        }
    }

    fn blend(&mut self, x: i32, y: i32, rgb: [u8; 3], brightness: f32) {
        let s = self.slot[y as usize];
        if s == NO_SLOT {
            return;
        }
        let i = s as usize * W + x as usize;
        let bg = self.colours[self.px[i] as usize];
        // `get_antialiased_color`: `(Uint8)(b·colour + (1 − b)·background)` in `float`.
        let mix = |k: usize| {
            (brightness * f32::from(rgb[k]) + (1.0 - brightness) * f32::from(bg[k])) as u8
        };
        let c = [mix(0), mix(1), mix(2)];
        self.px[i] = self.index_of(c);
    }

    #[inline]
    fn wants_row(&self, y: i32) -> bool {
        (0..SIDE).contains(&y) && self.slot[y as usize] != NO_SLOT
    }
}

/// The T at `pose`: bar then stem (pymunk's shape order), each filled with the light colour and
/// outlined by fat segments (`DrawOptions.draw_polygon`).
fn draw_block<T: Target>(t: &mut T, pose: &Pose) {
    let v = vertices(pose);
    for poly in [&v[..4], &v[4..]] {
        let mut pts = [[0i32; 2]; 5];
        for (p, w) in pts.iter_mut().zip(poly) {
            *p = [py_round(w[0]), py_round(w[1])];
        }
        pts[4] = pts[0];
        pygame::fill_polygon(t, &pts, BLOCK_FILL);
        for i in 0..4 {
            pygame::fat_segment(t, poly[i], poly[(i + 1) % 4], BLOCK_EDGE);
        }
    }
}

/// Runs `(x0, x1, colour)` of each row of a static layer.
#[derive(Debug)]
struct Runs {
    start: Vec<u32>,
    runs: Vec<(u16, u16, u8)>,
}

impl Runs {
    /// The runs of a full canvas, leaving out pixels equal to `skip`.
    fn of(px: &[u8], skip: Option<u8>) -> Self {
        let mut start = Vec::with_capacity(W + 1);
        let mut runs = Vec::new();
        for row in px.chunks_exact(W) {
            start.push(runs.len() as u32);
            let mut x = 0;
            while x < W {
                let c = row[x];
                let mut e = x;
                while e + 1 < W && row[e + 1] == c {
                    e += 1;
                }
                if Some(c) != skip {
                    runs.push((x as u16, e as u16, c));
                }
                x = e + 1;
            }
        }
        start.push(runs.len() as u32);
        Self { start, runs }
    }

    #[inline]
    fn row(&self, y: usize) -> &[(u16, u16, u8)] {
        &self.runs[self.start[y] as usize..self.start[y + 1] as usize]
    }
}

/// The static layers: white and the goal (under everything), the walls (over the shapes).
#[derive(Debug)]
struct Layers {
    base: Runs,
    walls: Runs,
}

/// A full canvas of palette indices, for building the layers.
struct Full(Vec<u8>);

impl Target for Full {
    fn span(&mut self, y: i32, x0: i32, x1: i32, colour: u8) {
        let b = y as usize * W;
        self.0[b + x0 as usize..=b + x1 as usize].fill(colour);
    }
    fn blend(&mut self, _: i32, _: i32, _: [u8; 3], _: f32) {
        unreachable!("the static layers have no antialiased lines")
    }
    fn wants_row(&self, y: i32) -> bool {
        (0..SIDE).contains(&y)
    }
}

impl Layers {
    fn get() -> &'static Self {
        static LAYERS: OnceLock<Layers> = OnceLock::new();
        LAYERS.get_or_init(|| {
            let mut base = Full(vec![BACKGROUND; W * W]);
            let v = vertices(&GOAL_POSE);
            for poly in [&v[..4], &v[4..]] {
                let mut pts = [[0i32; 2]; 5];
                for (p, w) in pts.iter_mut().zip(poly) {
                    *p = [py_round(w[0]), py_round(w[1])];
                }
                pts[4] = pts[0];
                pygame::fill_polygon(&mut base, &pts, GOAL);
            }
            let mut walls = Full(vec![BACKGROUND; W * W]);
            for &(a, b) in &WALLS {
                pygame::fat_segment(&mut walls, a, b, WALL);
            }
            Layers {
                base: Runs::of(&base.0, None),
                walls: Runs::of(&walls.0, Some(BACKGROUND)),
            }
        })
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    fn full() -> Canvas {
        Canvas::new(&[true; W])
    }

    #[test]
    fn kept_rows_match_the_full_canvas() {
        let scene = Scene {
            agent: [120.0, 300.0],
            block: Pose::new(140.0, 250.0, 0.4),
            action: None,
        };
        let mut all = full();
        all.draw(&scene);
        let keep: Vec<bool> = (0..W).map(|y| y % 3 == 1).collect();
        let mut some = Canvas::new(&keep);
        some.draw(&scene);
        for y in (1..W).step_by(3) {
            let (a, b) = (all.row(y).unwrap(), some.row(y).unwrap());
            let rgb = |c: &Canvas, r: &[u8]| {
                r.iter()
                    .map(|&i| c.colours()[i as usize])
                    .collect::<Vec<_>>()
            };
            assert_eq!(rgb(&all, a), rgb(&some, b), "row {y}");
        }
        assert!(some.row(0).is_none());
    }

    #[test]
    fn walls_cover_the_agent_and_marks_blend() {
        // The agent over the left wall (kinematic bodies pass through walls), pushing the block.
        let scene = Scene {
            agent: [10.0, 250.0],
            block: Pose::new(256.0, 300.0, 0.0),
            action: None,
        };
        let mut c = full();
        c.draw(&scene);
        assert_eq!(c.row(250).unwrap()[5], WALL);
        assert_eq!(c.row(250).unwrap()[10], AGENT_INNER);
        // A diagonal contact: the agent touches the bar's top-left corner.
        let scene = Scene {
            agent: [196.0 - 10.0, 300.0 - 10.0],
            block: Pose::new(256.0, 300.0, 0.0),
            action: None,
        };
        let mut c = full();
        c.draw(&scene);
        assert!(
            c.colours().len() > PALETTE.len(),
            "antialiased mark colours"
        );
    }
}
