//! Files from [`Image`]s: PNG through the `png` crate and animated GIF through the `gif` crate
//! (both image-rs, pure Rust). Both encoders are deterministic: the same images give the same
//! bytes (fixed compression settings; GIF colour reduction is NeuQuant, a fixed computation).

use std::io::{self, Write};
use std::path::Path;

use super::Image;

/// NeuQuant's sampling factor for GIF frames, 1 (every pixel, slow) ..= 30: 10 is the usual
/// trade-off, about 0.1 s for a 1448 × 536 frame.
const GIF_QUANT_SPEED: i32 = 10;

fn invalid(message: String) -> io::Error {
    io::Error::new(io::ErrorKind::InvalidInput, message)
}

/// `image` as the bytes of an 8-bit RGB PNG. An image with no pixels is refused (PNG has no
/// empty images).
pub fn encode_png(image: &Image) -> io::Result<Vec<u8>> {
    let mut bytes = Vec::new();
    let mut encoder = png::Encoder::new(&mut bytes, image.width, image.height);
    encoder.set_color(png::ColorType::Rgb);
    encoder.set_depth(png::BitDepth::Eight);
    encoder.set_compression(png::Compression::Balanced);
    let mut writer = encoder.write_header()?;
    writer.write_image_data(&image.rgb)?;
    writer.finish()?;
    Ok(bytes)
}

/// Writes `image` to `path` as a PNG.
pub fn write_png(image: &Image, path: &Path) -> io::Result<()> {
    std::fs::write(path, encode_png(image)?)
}

/// An animated GIF being written: every frame the same size, each with its own 256-colour
/// palette (NeuQuant), looping forever.
pub struct GifWriter<W: Write> {
    encoder: gif::Encoder<W>,
    width: u16,
    height: u16,
    frames: u32,
}

impl<W: Write> GifWriter<W> {
    /// Starts a GIF of `width` × `height` px on `out` (header and loop extension written).
    pub fn new(out: W, width: u32, height: u32) -> io::Result<Self> {
        let side = |v: u32| u16::try_from(v).ok().filter(|&v| v > 0);
        let (Some(w), Some(h)) = (side(width), side(height)) else {
            return Err(invalid(format!("a GIF of {width} x {height} px")));
        };
        let mut encoder = gif::Encoder::new(out, w, h, &[]).map_err(io::Error::other)?;
        encoder.set_repeat(gif::Repeat::Infinite).map_err(io::Error::other)?;
        Ok(Self { encoder, width: w, height: h, frames: 0 })
    }

    /// Frames written so far.
    pub fn frames(&self) -> u32 {
        self.frames
    }

    /// Adds `image`, shown for `delay_cs` hundredths of a second. It must have the GIF's size.
    pub fn write_frame(&mut self, image: &Image, delay_cs: u16) -> io::Result<()> {
        if (image.width, image.height) != (u32::from(self.width), u32::from(self.height)) {
            return Err(invalid(format!(
                "a {} x {} px frame in a {} x {} px GIF",
                image.width, image.height, self.width, self.height
            )));
        }
        let mut frame = gif::Frame::from_rgb_speed(self.width, self.height, &image.rgb, GIF_QUANT_SPEED);
        frame.delay = delay_cs;
        self.encoder.write_frame(&frame).map_err(io::Error::other)?;
        self.frames += 1;
        Ok(())
    }

    /// Writes the trailer and hands back the output.
    pub fn finish(self) -> io::Result<W> {
        self.encoder.into_inner().map_err(io::Error::other)
    }
}

#[cfg(test)]
mod tests {
    use super::*;
    use crate::render::Rgb;

    fn gradient(width: u32, height: u32) -> Image {
        let mut image = Image::new(width, height, Rgb(0, 0, 0));
        for y in 0..height {
            for x in 0..width {
                image.set(i64::from(x), i64::from(y), Rgb((x * 6) as u8, (y * 8) as u8, ((x + y) * 3) as u8));
            }
        }
        image
    }

    #[test]
    fn png_round_trips_through_the_decoder_and_is_repeatable() {
        let image = gradient(37, 23);
        let bytes = encode_png(&image).expect("encoded");
        assert_eq!(bytes, encode_png(&image).expect("encoded"), "same image, same bytes");
        let mut reader = png::Decoder::new(std::io::Cursor::new(&bytes)).read_info().expect("header");
        let mut buf = vec![0; reader.output_buffer_size().expect("size")];
        let info = reader.next_frame(&mut buf).expect("pixels");
        assert_eq!((info.width, info.height, info.color_type), (37, 23, png::ColorType::Rgb));
        assert_eq!(&buf[..info.buffer_size()], &image.rgb[..]);
        assert!(encode_png(&Image::new(0, 5, Rgb(0, 0, 0))).is_err());
    }

    #[test]
    fn gif_frames_decode_with_their_delays_and_close_colours() {
        let mut a = Image::new(200, 100, Rgb(0, 0, 0));
        for y in 0..100 {
            for x in 0..200 {
                a.set(i64::from(x), i64::from(y), Rgb(x as u8, (2 * y) as u8, 128));
            }
        }
        let b = Image::new(200, 100, Rgb(200, 30, 30));
        let mut gif = GifWriter::new(Vec::new(), 200, 100).expect("header");
        gif.write_frame(&a, 10).expect("frame");
        gif.write_frame(&b, 250).expect("frame");
        assert_eq!(gif.frames(), 2);
        assert!(gif.write_frame(&gradient(41, 30), 10).is_err(), "a frame of another size");
        let bytes = gif.finish().expect("trailer");
        let mut options = gif::DecodeOptions::new();
        options.set_color_output(gif::ColorOutput::RGBA);
        let mut decoder = options.read_info(std::io::Cursor::new(&bytes)).expect("header");
        assert_eq!(decoder.repeat(), gif::Repeat::Infinite);
        let mut decoded = Vec::new();
        while let Some(frame) = decoder.read_next_frame().expect("frame") {
            decoded.push((frame.delay, frame.buffer.to_vec()));
        }
        assert_eq!(decoded.iter().map(|f| f.0).collect::<Vec<_>>(), [10, 250]);
        // The gradient has 20,000 colours: quantised to 256, the channels stay close on average.
        let errors: Vec<u8> = decoded[0]
            .1
            .chunks(4)
            .zip(a.rgb.chunks(3))
            .flat_map(|(g, o)| (0..3).map(move |c| g[c].abs_diff(o[c])))
            .collect();
        let mean = errors.iter().map(|&e| f64::from(e)).sum::<f64>() / errors.len() as f64;
        assert!(mean < 6.0, "mean error {mean}");
        // One colour: exact.
        assert!(decoded[1].1.chunks(4).all(|p| p[..3] == [200, 30, 30]));
        assert!(GifWriter::new(Vec::new(), 0, 10).is_err());
        assert!(GifWriter::new(Vec::new(), 70_000, 10).is_err());
    }
}
