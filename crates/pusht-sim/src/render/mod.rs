//! RGB frames, PNG images and animated GIFs of Push-T states, in gym-pusht's colours
//! (feature `render`).
//!
//! gym-pusht draws with pygame on a 512 × 512 canvas whose pixels are world coordinates (y down):
//! a white background, the goal T filled light green (144, 238, 144), then pymunk's debug drawing —
//! each block rectangle filled (143, 163, 184) and outlined by 2-px fat segments (119, 136, 153),
//! the agent as a royal-blue disk of radius 15 (65, 105, 225) with an inner disk of radius 11
//! (78, 126, 255), the walls as light-grey fat segments (211, 211, 211) over all of that, and short
//! antialiased red marks (231, 76, 60) at the contacts of the last substep. Its images are that
//! canvas resized with OpenCV's `cv2.resize(INTER_LINEAR)`: 96 × 96 observations
//! (`obs_type="pixels"`), 680 × 680 `render()` frames with a red cross at the last action
//! (`docs/reference/gym-pusht.md` §8).
//!
//! Two renderers:
//!
//! * [`Renderer`] (and [`render_observation`]) reproduces gym-pusht's images: pygame's
//!   rasterisation rules on the 512 canvas, the contact marks, OpenCV's fixed-point bilinear resize
//!   and `drawMarker` cross — identical frames for identical states (the Python suite and
//!   `tests/render_reference.rs` measure it). It draws only the canvas rows the resize reads and
//!   reuses its buffers: a 96 × 96 frame costs ≈ 40 µs, a 680 × 680 one ≈ 0.5 ms (the crate README
//!   has the figures; gym-pusht: 2 ms and 5 ms).
//! * [`render`] rasterises at any size directly (one sample at each pixel centre, colours exactly
//!   from the palette, no contact marks): crisp frames for viewing and GIFs ([`encode_gif`]).
//!
//! ```
//! use pusht_sim::render::{Renderer, Scene, render};
//! use pusht_sim::{Pose, GOAL_POSE};
//! let scene = Scene { agent: [256.0, 400.0], block: GOAL_POSE, action: None };
//! // gym-pusht's 96 × 96 observation, into a caller-owned buffer (no allocation per frame).
//! let mut obs = Renderer::new(96, 96)?;
//! let mut pixels = vec![0u8; obs.frame_len()];
//! obs.render_into(&scene, &mut pixels)?;
//! assert_eq!(&pixels[..3], &[255, 255, 255]); // the corner is white
//! // The goal is fully covered by the block: no light green left in the crisp frame.
//! let f = render(&scene, 96);
//! assert!(f.rgb.chunks(3).all(|p| p != [144, 238, 144]));
//! # Ok::<(), pusht_sim::SimError>(())
//! ```

mod canvas;
mod contacts;
mod crisp;
mod encode;
mod marker;
mod pygame;
mod resize;

pub use crisp::render;
pub use encode::{encode_gif, encode_png};

use crate::error::{Result, SimError};
use crate::geometry::Pose;
use canvas::Canvas;
use resize::Resize;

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

/// Radius of the agent's inner disk (`round(radius − 4)`).
const AGENT_INNER_RADIUS: i32 = 11;
/// Largest side of a [`Renderer`] frame.
pub const MAX_SIZE: u32 = 4096;
/// Objects farther than this from the origin (world pixels; the canvas is 512 wide) are off the
/// canvas and not drawn, which keeps pygame's integer arithmetic in range.
pub const FAR: f64 = 1.0e5;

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

    /// Checks that every number is finite.
    pub fn check(&self) -> Result<()> {
        let a = self.action.unwrap_or([0.0; 2]);
        let b = &self.block;
        let named = [
            ("agent", 0, self.agent[0]),
            ("agent", 1, self.agent[1]),
            ("block", 0, b.x),
            ("block", 1, b.y),
            ("block", 2, b.angle),
            ("action", 0, a[0]),
            ("action", 1, a[1]),
        ];
        for (what, index, value) in named {
            if !value.is_finite() {
                return Err(SimError::NonFinite { what, index, value });
            }
        }
        Ok(())
    }

    /// Whether the agent is near enough to the canvas to be drawn (see [`FAR`]).
    pub(crate) fn agent_near(&self) -> bool {
        self.agent.iter().all(|v| v.abs() <= FAR)
    }

    /// Whether the block is near enough to the canvas to be drawn (see [`FAR`]).
    pub(crate) fn block_near(&self) -> bool {
        self.block.x.abs() <= FAR && self.block.y.abs() <= FAR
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

/// gym-pusht's images at one size: the 512 × 512 pygame canvas resized to `width × height` with
/// OpenCV's bilinear resize, plus the action cross when the scene has an action (gym-pusht draws
/// it in `render()`, not in observations). Holds its resize tables and canvas rows, so rendering
/// allocates nothing; one renderer per thread.
#[derive(Clone, Debug)]
pub struct Renderer {
    resize: Resize,
    canvas: Canvas,
}

impl Renderer {
    /// A renderer of `width × height` frames (each side in `1..=`[`MAX_SIZE`]).
    pub fn new(width: u32, height: u32) -> Result<Self> {
        for (name, v) in [("width", width), ("height", height)] {
            if !(1..=MAX_SIZE).contains(&v) {
                return Err(SimError::InvalidParam {
                    name,
                    value: v.to_string(),
                    reason: "must be in 1..=4096",
                });
            }
        }
        let resize = Resize::new(width as usize, height as usize);
        let canvas = Canvas::new(&resize.rows_read());
        Ok(Self { resize, canvas })
    }

    /// Frame width.
    pub fn width(&self) -> u32 {
        self.resize.width as u32
    }

    /// Frame height.
    pub fn height(&self) -> u32 {
        self.resize.height as u32
    }

    /// Bytes of one frame (`height × width × 3`).
    pub fn frame_len(&self) -> usize {
        self.resize.width * self.resize.height * 3
    }

    /// Renders `scene` into `out` (`height × width × 3` bytes, RGB, rows top to bottom).
    pub fn render_into(&mut self, scene: &Scene, out: &mut [u8]) -> Result<()> {
        if out.len() != self.frame_len() {
            return Err(SimError::WrongLength {
                what: "frame buffer (bytes)",
                expected: self.frame_len(),
                got: out.len(),
            });
        }
        scene.check()?;
        self.canvas.draw(scene);
        self.resize.run(&self.canvas, out);
        if let Some(a) = scene.action {
            marker::draw(out, self.resize.width, self.resize.height, a);
        }
        Ok(())
    }

    /// Renders `scene` into a new [`Frame`].
    pub fn render(&mut self, scene: &Scene) -> Result<Frame> {
        let mut rgb = vec![0; self.frame_len()];
        self.render_into(scene, &mut rgb)?;
        Ok(Frame {
            width: self.width(),
            height: self.height(),
            rgb,
        })
    }
}

/// gym-pusht's image of `scene` at `size × size` (see [`Renderer`]; `size` is clamped to
/// `1..=`[`MAX_SIZE`]). A non-finite scene ([`Scene::check`]) gives a white frame. For repeated frames,
/// keep a [`Renderer`].
pub fn render_observation(scene: &Scene, size: u32) -> Frame {
    let size = size.clamp(1, MAX_SIZE);
    let mut r = Renderer::new(size, size).expect("size clamped to the valid range");
    r.render(scene).unwrap_or_else(|_| Frame {
        width: size,
        height: size,
        rgb: vec![255; (size * size * 3) as usize],
    })
}

#[cfg(test)]
mod tests {
    use super::*;
    use crate::geometry::WORLD_SIZE;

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
        for f in [render(&scene, 512), render_observation(&scene, 512)] {
            assert_eq!(at(&f, 256.0, 256.0), PALETTE[GOAL as usize]); // goal centre, no block there
            assert_eq!(at(&f, 100.0, 400.0), PALETTE[AGENT_INNER as usize]);
            assert_eq!(at(&f, 113.5, 400.0), PALETTE[AGENT as usize]);
            assert_eq!(at(&f, 380.0, 115.0), PALETTE[BLOCK_FILL as usize]); // inside the bar
            assert_eq!(at(&f, 380.0, 100.5), PALETTE[BLOCK_EDGE as usize]); // on the bar's top edge
            assert_eq!(at(&f, 5.0, 200.0), PALETTE[WALL as usize]);
            assert_eq!(at(&f, 450.0, 450.0), PALETTE[MARKER as usize]);
            assert_eq!(at(&f, 30.0, 30.0), PALETTE[BACKGROUND as usize]);
        }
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
            let g = render_observation(&scene, size);
            assert_eq!(g.rgb.len(), (size * size * 3) as usize);
        }
        let obs = render_observation(&scene, 96);
        // The agent's centre is blue in the resized observation too.
        let p = at(&obs, 256.0, 400.0);
        assert!(p[2] > 200 && p[0] < 120, "{p:?}");
    }

    #[test]
    fn renderer_reuses_buffers_and_rejects_bad_input() {
        let scene = Scene {
            agent: [200.0, 380.0],
            block: Pose::new(250.0, 290.0, 1.1),
            action: None,
        };
        let mut r = Renderer::new(84, 60).unwrap();
        assert_eq!(r.frame_len(), 84 * 60 * 3);
        let first = r.render(&scene).unwrap();
        let mut again = vec![7u8; r.frame_len()];
        r.render_into(&scene, &mut again).unwrap();
        assert_eq!(first.rgb, again);
        assert!(r.render_into(&scene, &mut again[1..]).is_err());
        let bad = Scene {
            agent: [f64::NAN, 0.0],
            ..scene
        };
        assert!(matches!(r.render(&bad), Err(SimError::NonFinite { .. })));
        // Far-away objects are off the canvas: only the goal and the walls remain.
        let far = Scene {
            agent: [-3e9, 1e300],
            block: Pose::new(1e9, 0.0, 0.0),
            action: Some([1e12, -1e12]),
        };
        let empty = Scene {
            agent: [-100.0, -100.0],
            block: Pose::new(-500.0, -500.0, 0.0),
            action: None,
        };
        assert_eq!(r.render(&far).unwrap(), r.render(&empty).unwrap());
        assert!(Renderer::new(0, 96).is_err() && Renderer::new(96, 5000).is_err());
        assert_eq!(render_observation(&bad, 8).rgb, vec![255; 8 * 8 * 3]);
    }
}
