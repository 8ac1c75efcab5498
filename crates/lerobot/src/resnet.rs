//! torchvision's ResNet18 without its pooling and classifier (`children()[:-2]`), as LeRobot's
//! `VQBeTRgbEncoder` builds it: `0` conv 7x7/2, `1` norm, ReLU, max pool 3x3/2, then `4`..`7` =
//! `layer1`..`layer4`, two `BasicBlock`s each (64, 128, 256, 512 channels; the first block of
//! layers 2-4 strides 2 with a 1x1 `downsample`). With `use_group_norm` every `BatchNorm2d` is a
//! `GroupNorm(C / 16, C)`; otherwise the BatchNorms (eval mode) are folded into their convolutions.
//!
//! An 84 x 84 crop gives a 3 x 3 x 512 map (42, 21, 21, 11, 6, 3 pixels per side along the way).

use crate::conv::{Conv2d, max_pool_3x3_s2};
use crate::error::Result;
use crate::norm::{fold_batch_norm, group_norm};
use crate::weights::Tensors;

/// A convolution followed by its normalisation.
#[derive(Clone, Debug)]
struct ConvNorm {
    conv: Conv2d,
    /// GroupNorm `(groups, gamma, beta)`; `None` when a BatchNorm was folded into `conv`.
    group: Option<(usize, Vec<f32>, Vec<f32>)>,
}

impl ConvNorm {
    fn load(
        t: &mut Tensors,
        conv: &str,
        norm: &str,
        (cin, cout, k, stride, pad): (usize, usize, usize, usize, usize),
        use_group_norm: bool,
    ) -> Result<ConvNorm> {
        let w = t.take(&format!("{conv}.weight"), &[cout, cin, k, k])?;
        let gamma = t.take(&format!("{norm}.weight"), &[cout])?;
        let beta = t.take(&format!("{norm}.bias"), &[cout])?;
        if use_group_norm {
            Ok(ConvNorm {
                conv: Conv2d::from_torch(&w, None, cin, cout, k, stride, pad),
                group: Some((cout / 16, gamma, beta)),
            })
        } else {
            let mean = t.take(&format!("{norm}.running_mean"), &[cout])?;
            let var = t.take(&format!("{norm}.running_var"), &[cout])?;
            t.skip(&format!("{norm}.num_batches_tracked"), &[])?;
            let (w, b) = fold_batch_norm(&w, cout, &gamma, &beta, &mean, &var);
            Ok(ConvNorm {
                conv: Conv2d::from_torch(&w, Some(&b), cin, cout, k, stride, pad),
                group: None,
            })
        }
    }

    /// `norm(conv(x))` into `y`; returns the output side lengths.
    fn forward(
        &self,
        x: &[f32],
        h: usize,
        w: usize,
        cols: &mut Vec<f32>,
        y: &mut Vec<f32>,
    ) -> (usize, usize) {
        let (ho, wo) = self.conv.forward(x, h, w, cols, y);
        if let Some((groups, gamma, beta)) = &self.group {
            group_norm(y, ho * wo, self.conv.cout, *groups, gamma, beta);
        }
        (ho, wo)
    }
}

/// torchvision's `BasicBlock`.
#[derive(Clone, Debug)]
struct BasicBlock {
    a: ConvNorm,
    b: ConvNorm,
    downsample: Option<ConvNorm>,
}

/// The backbone.
#[derive(Clone, Debug)]
pub struct ResNet18 {
    stem: ConvNorm,
    blocks: Vec<BasicBlock>,
}

/// Output channels of the backbone.
pub const CHANNELS: usize = 512;

fn relu(x: &mut [f32]) {
    for v in x {
        // `max` would turn NaN into 0; torch's ReLU keeps it.
        if *v < 0.0 {
            *v = 0.0;
        }
    }
}

impl ResNet18 {
    /// Takes the backbone's tensors under `prefix` (e.g. `vqbet.rgb_encoder.backbone`).
    pub fn load(t: &mut Tensors, prefix: &str, use_group_norm: bool) -> Result<ResNet18> {
        let stem = ConvNorm::load(
            t,
            &format!("{prefix}.0"),
            &format!("{prefix}.1"),
            (3, 64, 7, 2, 3),
            use_group_norm,
        )?;
        let mut blocks = Vec::new();
        let mut cin = 64;
        for (layer, cout) in [64usize, 128, 256, 512].into_iter().enumerate() {
            for j in 0..2 {
                let p = format!("{prefix}.{}.{j}", layer + 4);
                let stride = if j == 0 && layer > 0 { 2 } else { 1 };
                let a = ConvNorm::load(
                    t,
                    &format!("{p}.conv1"),
                    &format!("{p}.bn1"),
                    (cin, cout, 3, stride, 1),
                    use_group_norm,
                )?;
                let b = ConvNorm::load(
                    t,
                    &format!("{p}.conv2"),
                    &format!("{p}.bn2"),
                    (cout, cout, 3, 1, 1),
                    use_group_norm,
                )?;
                let downsample = if j == 0 && layer > 0 {
                    Some(ConvNorm::load(
                        t,
                        &format!("{p}.downsample.0"),
                        &format!("{p}.downsample.1"),
                        (cin, cout, 1, 2, 0),
                        use_group_norm,
                    )?)
                } else {
                    None
                };
                blocks.push(BasicBlock { a, b, downsample });
                cin = cout;
            }
        }
        Ok(ResNet18 { stem, blocks })
    }

    /// Output side for an input side `n`.
    pub fn out_size(n: usize) -> usize {
        let mut n = (n + 6 - 7) / 2 + 1; // stem
        n = (n + 2 - 3) / 2 + 1; // max pool
        for _ in 0..3 {
            n = (n + 2 - 3) / 2 + 1; // stride-2 blocks
        }
        n
    }

    /// The feature map (`ho x wo x 512`, channels last) of one `h x w x 3` image.
    pub fn forward(&self, x: &[f32], h: usize, w: usize) -> (Vec<f32>, usize, usize) {
        let (mut cols, mut a, mut b, mut c) = (Vec::new(), Vec::new(), Vec::new(), Vec::new());
        let (h1, w1) = self.stem.forward(x, h, w, &mut cols, &mut a);
        relu(&mut a);
        let (mut h, mut w) = max_pool_3x3_s2(&a, h1, w1, 64, &mut b);
        let mut x = b;
        for blk in &self.blocks {
            let (ho, wo) = blk.a.forward(&x, h, w, &mut cols, &mut a);
            relu(&mut a);
            blk.b.forward(&a, ho, wo, &mut cols, &mut c);
            let identity = match &blk.downsample {
                Some(d) => {
                    d.forward(&x, h, w, &mut cols, &mut a);
                    &a
                }
                None => &x,
            };
            for (o, &i) in c.iter_mut().zip(identity.iter()) {
                *o += i;
            }
            relu(&mut c);
            std::mem::swap(&mut x, &mut c);
            (h, w) = (ho, wo);
        }
        (x, h, w)
    }
}
