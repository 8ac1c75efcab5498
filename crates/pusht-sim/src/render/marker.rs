//! gym-pusht's action marker: `cv2.drawMarker(img, coord, (255, 0, 0), MARKER_CROSS, size, thickness)`
//! on the resized frame, as OpenCV 4 rasterises it (`docs/reference/gym-pusht.md` §8).
//!
//! gym-pusht places it at `(action / 512 · [height, width]).astype(int32)` (x scaled by the height,
//! y by the width, truncated), with `size = int(8/96 · min(w, h))` and
//! `thickness = int(1/96 · min(w, h))`. A cross is two axis-aligned `cv2.line`s of half-length
//! `size / 2`: at thickness 1 the pixels between the ends; thicker, OpenCV's `ThickLine` — a
//! rectangle `(thickness + 1) / 2` pixels to each side of the line (its `FillConvexPoly` of
//! vertices that land on pixel centres) and a filled `Circle` of radius `(thickness + 1) / 2` at
//! each end.

use crate::geometry::WORLD_SIZE;

/// The marker's red.
const RED: [u8; 3] = [255, 0, 0];

/// An RGB image being marked.
struct Image<'a> {
    rgb: &'a mut [u8],
    w: i64,
    h: i64,
}

impl Image<'_> {
    /// Paints `x0..=x1` of row `y`, clipped.
    fn span(&mut self, y: i64, x0: i64, x1: i64) {
        if !(0..self.h).contains(&y) {
            return;
        }
        let (x0, x1) = (x0.max(0), x1.min(self.w - 1));
        for x in x0..=x1 {
            let i = ((y * self.w + x) * 3) as usize;
            self.rgb[i..i + 3].copy_from_slice(&RED);
        }
    }

    /// OpenCV's filled `Circle` (its integer midpoint walk; spans clipped like its slow path).
    fn disk(&mut self, cx: i64, cy: i64, radius: i64) {
        let (mut err, mut dx, mut dy, mut plus, mut minus) =
            (0i64, radius, 0i64, 1i64, 2 * radius - 1);
        while dx >= dy {
            self.span(cy - dy, cx - dx, cx + dx);
            self.span(cy + dy, cx - dx, cx + dx);
            self.span(cy - dx, cx - dy, cx + dy);
            self.span(cy + dx, cx - dy, cx + dy);
            dy += 1;
            err += plus;
            plus += 2;
            let mask = if err <= 0 { 0 } else { -1 };
            err -= minus & mask;
            dx += mask;
            minus -= mask & 2;
        }
    }
}

/// Draws gym-pusht's red cross for `action` (world pixels) into `rgb` (`height × width × 3`).
pub(crate) fn draw(rgb: &mut [u8], width: usize, height: usize, action: [f64; 2]) {
    if !(action[0].is_finite() && action[1].is_finite()) {
        return;
    }
    let size = width.min(height) as f64;
    // gym-pusht's `int(8 / 96 * s)` and `int(1 / 96 * s)`; OpenCV rejects thickness 0, so small
    // frames get 1.
    let marker = (8.0 / 96.0 * size) as i64;
    let thickness = ((1.0 / 96.0 * size) as i64).max(1);
    let cx = (action[0] / WORLD_SIZE * height as f64) as i32 as i64;
    let cy = (action[1] / WORLD_SIZE * width as f64) as i32 as i64;
    let half = marker / 2;
    let mut img = Image {
        rgb,
        w: width as i64,
        h: height as i64,
    };
    if thickness == 1 {
        img.span(cy, cx - half, cx + half);
        for y in cy - half..=cy + half {
            img.span(y, cx, cx);
        }
        return;
    }
    let hw = (thickness + 1) / 2;
    for y in cy - hw..=cy + hw {
        img.span(y, cx - half, cx + half);
    }
    for y in cy - half..=cy + half {
        img.span(y, cx - hw, cx + hw);
    }
    for (x, y) in [
        (cx - half, cy),
        (cx + half, cy),
        (cx, cy - half),
        (cx, cy + half),
    ] {
        img.disk(x, y, hw);
    }
}
