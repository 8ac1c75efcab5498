//! LeRobot's `VQBeTRgbEncoder` at evaluation: an `H x W x 3` frame (`u8`, as gym-pusht's
//! `pixels` observation, or `f32` in `[0, 1]`) is scaled to `[0, 1]`, normalised per channel with the
//! checkpoint's image statistics, centre-cropped (torchvision's `CenterCrop`: offsets
//! `round((H - h) / 2)`, ties to even), passed through the [`ResNet18`], the spatial softmax
//! (`pool.nets`, a 1x1 convolution to `K` keypoint maps, a softmax over each map's pixels and the
//! expected `(x, y)` on numpy's `linspace(-1, 1)` grid), flattened to `2K` and through
//! `out` + ReLU.

use crate::dense::Dense;
use crate::error::{Error, Result};
use crate::resnet::{CHANNELS, ResNet18};
use crate::stats::FeatureStats;
use crate::weights::Tensors;

/// The encoder.
#[derive(Clone, Debug)]
pub struct RgbEncoder {
    /// Frame height and width.
    pub image_hw: (usize, usize),
    /// Crop height and width (the frame's when there is no crop).
    pub crop_hw: (usize, usize),
    /// Keypoints.
    pub keypoints: usize,
    backbone: ResNet18,
    nets: Dense,
    /// `(x, y)` of each feature-map pixel, row-major (LeRobot's `pos_grid` buffer).
    pos_grid: Vec<f32>,
    out: Dense,
    norm: FeatureStats,
}

/// The intermediate outputs of one frame (for parity checks).
#[derive(Clone, Debug, Default)]
pub struct EncoderTrace {
    /// Backbone feature map, channels last (`ho x wo x 512`).
    pub backbone: Vec<f32>,
    /// Feature-map side lengths.
    pub map_hw: (usize, usize),
    /// Keypoints `(x, y)` per keypoint (`K x 2`).
    pub keypoints: Vec<f32>,
    /// Encoder output (`2K`).
    pub feature: Vec<f32>,
}

impl RgbEncoder {
    /// Takes the encoder's tensors under `prefix` (`vqbet.rgb_encoder`).
    pub fn load(
        t: &mut Tensors,
        prefix: &str,
        image_hw: (usize, usize),
        crop: Option<(usize, usize)>,
        keypoints: usize,
        use_group_norm: bool,
        norm: FeatureStats,
    ) -> Result<RgbEncoder> {
        let crop_hw = crop.unwrap_or(image_hw);
        let backbone = ResNet18::load(t, &format!("{prefix}.backbone"), use_group_norm)?;
        let (mh, mw) = (ResNet18::out_size(crop_hw.0), ResNet18::out_size(crop_hw.1));
        let k = keypoints;
        let nw = t.take(&format!("{prefix}.pool.nets.weight"), &[k, CHANNELS, 1, 1])?;
        let nb = t.take(&format!("{prefix}.pool.nets.bias"), &[k])?;
        let pos_grid = t.take(&format!("{prefix}.pool.pos_grid"), &[mh * mw, 2])?;
        let ow = t.take(&format!("{prefix}.out.weight"), &[2 * k, 2 * k])?;
        let ob = t.take(&format!("{prefix}.out.bias"), &[2 * k])?;
        Ok(RgbEncoder {
            image_hw,
            crop_hw,
            keypoints,
            backbone,
            nets: Dense::from_torch(&nw, Some(&nb), CHANNELS, k),
            pos_grid,
            out: Dense::from_torch(&ow, Some(&ob), 2 * k, 2 * k),
            norm,
        })
    }

    /// Feature width (`2K`).
    pub fn feature_dim(&self) -> usize {
        2 * self.keypoints
    }

    /// The cropped, normalised `crop_h x crop_w x 3` input of the backbone; `frame` is
    /// `H x W x 3` with values in `[0, 1]` (`get` reads element `i` of the frame).
    fn preprocess(&self, get: impl Fn(usize) -> f32) -> Vec<f32> {
        let (h, w) = self.image_hw;
        let (ch, cw) = self.crop_hw;
        let top = ((h - ch) as f64 / 2.0).round_ties_even() as usize;
        let left = ((w - cw) as f64 / 2.0).round_ties_even() as usize;
        let mut x = Vec::with_capacity(ch * cw * 3);
        for y in top..top + ch {
            for i in (y * w + left) * 3..(y * w + left + cw) * 3 {
                x.push(get(i));
            }
        }
        self.norm.normalize(&mut x);
        x
    }

    fn check_len(&self, len: usize) -> Result<()> {
        let (h, w) = self.image_hw;
        if len != h * w * 3 {
            return Err(Error::argument(
                "frame",
                format!("{len} values, expected {h} x {w} x 3 = {}", h * w * 3),
            ));
        }
        Ok(())
    }

    /// Encodes a `u8` frame (`H x W x 3`, row-major RGB).
    pub fn encode_u8(&self, frame: &[u8], trace: Option<&mut EncoderTrace>) -> Result<Vec<f32>> {
        self.check_len(frame.len())?;
        let x = self.preprocess(|i| frame[i] as f32 / 255.0);
        Ok(self.encode_input(&x, trace))
    }

    /// Encodes an `f32` frame with values in `[0, 1]`.
    pub fn encode_f32(&self, frame: &[f32], trace: Option<&mut EncoderTrace>) -> Result<Vec<f32>> {
        self.check_len(frame.len())?;
        let x = self.preprocess(|i| frame[i]);
        Ok(self.encode_input(&x, trace))
    }

    fn encode_input(&self, x: &[f32], trace: Option<&mut EncoderTrace>) -> Vec<f32> {
        let (map, mh, mw) = self.backbone.forward(x, self.crop_hw.0, self.crop_hw.1);
        let (k, px) = (self.keypoints, mh * mw);
        let mut logits = vec![0.0; px * k];
        self.nets.forward(&map, px, &mut logits);
        let mut kp = vec![0.0f32; 2 * k];
        for j in 0..k {
            let m = (0..px)
                .map(|p| logits[p * k + j])
                .fold(f32::NEG_INFINITY, f32::max);
            let mut sum = 0.0f64;
            let (mut ex, mut ey) = (0.0f64, 0.0f64);
            for p in 0..px {
                let e = ((logits[p * k + j] - m) as f64).exp();
                sum += e;
                ex += e * self.pos_grid[2 * p] as f64;
                ey += e * self.pos_grid[2 * p + 1] as f64;
            }
            kp[2 * j] = (ex / sum) as f32;
            kp[2 * j + 1] = (ey / sum) as f32;
        }
        let mut feature = vec![0.0; 2 * k];
        self.out.forward(&kp, 1, &mut feature);
        for v in &mut feature {
            if *v < 0.0 {
                *v = 0.0;
            }
        }
        if let Some(t) = trace {
            t.backbone = map;
            t.map_hw = (mh, mw);
            t.keypoints = kp;
            t.feature = feature.clone();
        }
        feature
    }
}
