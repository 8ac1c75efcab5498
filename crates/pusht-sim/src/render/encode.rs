//! PNG and animated-GIF encoding of rendered frames.

use super::crisp::raster_indexed;
use super::{Frame, PALETTE, Scene};
use crate::error::{Result, SimError};

/// Encodes a frame as PNG bytes (RGB, 8 bits per channel).
pub fn encode_png(frame: &Frame) -> Result<Vec<u8>> {
    use image::ImageEncoder;
    let mut out = Vec::new();
    image::codecs::png::PngEncoder::new(&mut out)
        .write_image(
            &frame.rgb,
            frame.width,
            frame.height,
            image::ExtendedColorType::Rgb8,
        )
        .map_err(|e| SimError::Encode {
            what: "PNG",
            reason: e.to_string(),
        })?;
    Ok(out)
}

/// Encodes `scenes` as an animated GIF of `size × size` frames at `fps` frames per second, looping.
///
/// Frames are rasterised straight into the 8-colour palette (no quantisation), so encoding is fast
/// and colours are exact.
pub fn encode_gif(scenes: &[Scene], size: u32, fps: u32) -> Result<Vec<u8>> {
    let err = |e: gif::EncodingError| SimError::Encode {
        what: "GIF",
        reason: e.to_string(),
    };
    if !(1..=u32::from(u16::MAX)).contains(&size) {
        return Err(SimError::InvalidParam {
            name: "size",
            value: size.to_string(),
            reason: "must be in 1..=65535",
        });
    }
    if !(1..=100).contains(&fps) {
        return Err(SimError::InvalidParam {
            name: "fps",
            value: fps.to_string(),
            reason: "must be in 1..=100",
        });
    }
    let palette: Vec<u8> = PALETTE.iter().flatten().copied().collect();
    let mut out = Vec::new();
    {
        let mut enc =
            gif::Encoder::new(&mut out, size as u16, size as u16, &palette).map_err(err)?;
        enc.set_repeat(gif::Repeat::Infinite).map_err(err)?;
        let delay = (100 / fps) as u16; // hundredths of a second
        for scene in scenes {
            let mut frame = gif::Frame::from_indexed_pixels(
                size as u16,
                size as u16,
                raster_indexed(scene, size),
                None,
            );
            frame.delay = delay;
            enc.write_frame(&frame).map_err(err)?;
        }
    }
    Ok(out)
}

#[cfg(test)]
mod tests {
    use super::*;
    use crate::Pose;

    #[test]
    fn png_and_gif_have_their_signatures() {
        let scene = Scene {
            agent: [256.0, 400.0],
            block: Pose::new(256.0, 300.0, 0.0),
            action: Some([200.0, 200.0]),
        };
        let png = encode_png(&super::super::render(&scene, 32)).unwrap();
        assert_eq!(&png[..8], b"\x89PNG\r\n\x1a\n");
        let gif = encode_gif(&[scene, scene], 32, 10).unwrap();
        assert_eq!(&gif[..6], b"GIF89a");
        assert!(encode_gif(&[scene], 0, 10).is_err());
        assert!(encode_gif(&[scene], 32, 0).is_err());
    }
}
