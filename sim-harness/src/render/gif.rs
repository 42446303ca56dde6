//! A small GIF89a encoder for animations, with no dependency: a global colour table, one
//! Graphic Control Extension (the frame's delay) and one full-size image per frame, the
//! NETSCAPE2.0 extension for looping, and LZW-compressed pixel data.
//!
//! File layout: `GIF89a`, the logical screen descriptor (the frames' size, a global colour
//! table of 2..=256 entries, padded with black to a power of two), the table, the NETSCAPE2.0
//! application extension (`loops`: 0 plays forever), then per frame a Graphic Control Extension
//! (delay in hundredths of a second, no transparency, disposal "leave in place") and an image
//! descriptor covering the whole screen (no local table, not interlaced) with its LZW data in
//! sub-blocks of at most 255 bytes, and the trailer `;` (0x3B).
//!
//! LZW as GIF has it: codes least significant bit first, the code width starting at the
//! minimum code size + 1 (minimum code size: the colour table's bits, at least 2), growing by
//! one bit when the table reaches the next power of two, at most 12 bits; a clear code first
//! and again whenever the table holds 4096 codes (then the table and the width start over),
//! the end-of-information code last. The decoder adds each table entry one code after the
//! encoder does; the encoder accounts for that lag when it widens the code, including for the
//! end code.
//!
//! Frames are RGB [`Image`]s mapped to the palette's nearest colour (squared distance in RGB,
//! ties to the lower index), or already-indexed pixels. [`Palette::web`] is a general fixed
//! palette; [`super::gif_palette`] builds one for a drawing that holds the renderer's colours
//! exactly (background, grid, text, outlines, markers, and each solid's shades). Output depends
//! only on the frames, the palette and the settings: same input, same bytes.

use std::collections::HashMap;
use std::io::{self, Write};

use super::{Image, Rgb};

/// Most colours a GIF colour table holds.
pub const MAX_COLORS: usize = 256;
/// Most codes in the LZW table (12-bit codes).
const MAX_CODES: u16 = 4096;
/// Widest code, bits.
const MAX_CODE_BITS: u8 = 12;

/// A GIF colour table: 1 ..= [`MAX_COLORS`] distinct colours, in index order.
#[derive(Clone, Debug, PartialEq, Eq)]
pub struct Palette {
    colors: Vec<Rgb>,
}

impl Palette {
    /// The distinct colours of `colors` in their first-appearance order, at most
    /// [`MAX_COLORS`] of them (later ones are dropped); an empty list gives black alone.
    pub fn new(colors: &[Rgb]) -> Self {
        let mut out: Vec<Rgb> = Vec::with_capacity(colors.len().min(MAX_COLORS));
        for &c in colors {
            if out.len() == MAX_COLORS {
                break;
            }
            if !out.contains(&c) {
                out.push(c);
            }
        }
        if out.is_empty() {
            out.push(Rgb(0, 0, 0));
        }
        Self { colors: out }
    }

    /// A fixed general palette: the 6 × 6 × 6 colour cube (levels 0, 51, ..., 255) and 40 greys
    /// between its levels (256 colours).
    pub fn web() -> Self {
        let levels = [0u8, 51, 102, 153, 204, 255];
        let mut colors = Vec::with_capacity(MAX_COLORS);
        for r in levels {
            for g in levels {
                for b in levels {
                    colors.push(Rgb(r, g, b));
                }
            }
        }
        // 40 greys, 8 in each gap between the cube's grey levels.
        for gap in 0..5u16 {
            for k in 1..=8u16 {
                let v = (51 * gap + (51 * k).div_ceil(9)) as u8;
                colors.push(Rgb(v, v, v));
            }
        }
        Self::new(&colors)
    }

    /// The colours, in index order.
    pub fn colors(&self) -> &[Rgb] {
        &self.colors
    }

    /// The index of the colour nearest `c` (squared RGB distance; ties to the lower index).
    pub fn nearest(&self, c: Rgb) -> u8 {
        let d = |p: &Rgb| {
            let dr = i32::from(p.0) - i32::from(c.0);
            let dg = i32::from(p.1) - i32::from(c.1);
            let db = i32::from(p.2) - i32::from(c.2);
            dr * dr + dg * dg + db * db
        };
        let mut best = (0usize, i32::MAX);
        for (k, p) in self.colors.iter().enumerate() {
            let dk = d(p);
            if dk < best.1 {
                best = (k, dk);
            }
        }
        best.0 as u8
    }

    /// Bits of the colour table: the smallest `b ≥ 1` with `2^b ≥` the number of colours.
    fn table_bits(&self) -> u8 {
        let mut bits = 1u8;
        while (1usize << bits) < self.colors.len() {
            bits += 1;
        }
        bits
    }
}

fn invalid(message: String) -> io::Error {
    io::Error::new(io::ErrorKind::InvalidInput, message)
}

/// Writes a GIF89a animation frame by frame (see the module docs for the layout).
#[derive(Debug)]
pub struct GifWriter<W: Write> {
    out: W,
    width: u16,
    height: u16,
    palette: Palette,
    /// Nearest palette index of every colour seen so far.
    cache: HashMap<Rgb, u8>,
    lzw: Lzw,
    frames: u32,
}

impl<W: Write> GifWriter<W> {
    /// Starts an animation of `width` × `height` px frames (1 ..= 65535 each) with `palette`
    /// as its global colour table, played `loops` times (0: forever); writes the header, the
    /// colour table and the looping extension.
    pub fn new(mut out: W, width: u32, height: u32, palette: Palette, loops: u16) -> io::Result<Self> {
        let side = |v: u32, name: &str| {
            u16::try_from(v)
                .ok()
                .filter(|&s| s > 0)
                .ok_or_else(|| invalid(format!("GIF {name} must be 1..=65535 px (got {v})")))
        };
        let (w, h) = (side(width, "width")?, side(height, "height")?);
        let bits = palette.table_bits();
        let mut head = Vec::with_capacity(13 + 3 * MAX_COLORS + 19);
        head.extend_from_slice(b"GIF89a");
        head.extend_from_slice(&w.to_le_bytes());
        head.extend_from_slice(&h.to_le_bytes());
        // Global table present, 8 bits per primary, unsorted, 2^bits entries.
        head.push(0x80 | (7 << 4) | (bits - 1));
        head.push(0); // background colour index
        head.push(0); // no pixel aspect ratio
        for k in 0..1usize << bits {
            let c = palette.colors.get(k).copied().unwrap_or(Rgb(0, 0, 0));
            head.extend_from_slice(&[c.0, c.1, c.2]);
        }
        // NETSCAPE2.0: sub-block 1 is the loop count.
        head.extend_from_slice(&[0x21, 0xFF, 0x0B]);
        head.extend_from_slice(b"NETSCAPE2.0");
        head.extend_from_slice(&[0x03, 0x01]);
        head.extend_from_slice(&loops.to_le_bytes());
        head.push(0x00);
        out.write_all(&head)?;
        Ok(Self { out, width: w, height: h, palette, cache: HashMap::new(), lzw: Lzw::new(), frames: 0 })
    }

    /// The palette.
    pub fn palette(&self) -> &Palette {
        &self.palette
    }

    /// Frames written so far.
    pub fn frames(&self) -> u32 {
        self.frames
    }

    /// The palette indices of `image`'s pixels (row-major, top row first).
    pub fn quantise(&mut self, image: &Image) -> Vec<u8> {
        let (palette, cache) = (&self.palette, &mut self.cache);
        image
            .rgb
            .chunks_exact(3)
            .map(|p| {
                let c = Rgb(p[0], p[1], p[2]);
                *cache.entry(c).or_insert_with(|| palette.nearest(c))
            })
            .collect()
    }

    /// Adds `image` (the animation's size) as a frame shown for `delay_cs` hundredths of a
    /// second.
    pub fn write_frame(&mut self, image: &Image, delay_cs: u16) -> io::Result<()> {
        if (image.width, image.height) != (u32::from(self.width), u32::from(self.height)) {
            return Err(invalid(format!(
                "frame is {} x {} px, the animation {} x {}",
                image.width, image.height, self.width, self.height
            )));
        }
        let indices = self.quantise(image);
        self.write_indexed(&indices, delay_cs)
    }

    /// Adds a frame of palette indices (`width × height` of them, row-major, top row first),
    /// shown for `delay_cs` hundredths of a second.
    pub fn write_indexed(&mut self, indices: &[u8], delay_cs: u16) -> io::Result<()> {
        let n = usize::from(self.width) * usize::from(self.height);
        if indices.len() != n {
            return Err(invalid(format!("frame has {} pixels, the animation {n}", indices.len())));
        }
        if let Some(bad) = indices.iter().find(|&&k| usize::from(k) >= self.palette.colors.len()) {
            return Err(invalid(format!("index {bad} beyond the {} colours", self.palette.colors.len())));
        }
        let mut block = Vec::with_capacity(n / 4 + 64);
        // Graphic Control Extension: disposal 1 (leave in place), no transparency.
        block.extend_from_slice(&[0x21, 0xF9, 0x04, 0x04]);
        block.extend_from_slice(&delay_cs.to_le_bytes());
        block.extend_from_slice(&[0x00, 0x00]);
        // Image descriptor: the whole screen, no local table, not interlaced.
        block.push(0x2C);
        block.extend_from_slice(&[0, 0, 0, 0]);
        block.extend_from_slice(&self.width.to_le_bytes());
        block.extend_from_slice(&self.height.to_le_bytes());
        block.push(0x00);
        let min_code_size = self.palette.table_bits().max(2);
        block.push(min_code_size);
        let data = self.lzw.encode(indices, min_code_size);
        for chunk in data.chunks(255) {
            block.push(chunk.len() as u8);
            block.extend_from_slice(chunk);
        }
        block.push(0x00);
        self.out.write_all(&block)?;
        self.frames += 1;
        Ok(())
    }

    /// Writes the trailer and returns the output.
    pub fn finish(mut self) -> io::Result<W> {
        self.out.write_all(&[0x3B])?;
        self.out.flush()?;
        Ok(self.out)
    }
}

/// An animation in memory: `frames` (all of the first one's size) mapped to `palette`, each
/// shown `delay_cs` hundredths of a second, looping forever.
pub fn encode_gif(frames: &[Image], palette: Palette, delay_cs: u16) -> io::Result<Vec<u8>> {
    let (w, h) = frames.first().map_or((1, 1), |f| (f.width, f.height));
    let mut gif = GifWriter::new(Vec::new(), w, h, palette, 0)?;
    for f in frames {
        gif.write_frame(f, delay_cs)?;
    }
    gif.finish()
}

/// Codes, least significant bit first, into bytes.
#[derive(Debug, Default)]
struct BitWriter {
    bytes: Vec<u8>,
    acc: u32,
    bits: u8,
}

impl BitWriter {
    fn put(&mut self, code: u16, width: u8) {
        self.acc |= u32::from(code) << self.bits;
        self.bits += width;
        while self.bits >= 8 {
            self.bytes.push(self.acc as u8);
            self.acc >>= 8;
            self.bits -= 8;
        }
    }

    fn finish(mut self) -> Vec<u8> {
        if self.bits > 0 {
            self.bytes.push(self.acc as u8);
        }
        self.bytes
    }
}

/// Slots of the string table's hash (a power of two, over twice the most entries).
const HASH_SLOTS: usize = 8192;

/// The LZW string table: `(prefix code, next index) → code`, open addressing.
#[derive(Debug)]
struct Lzw {
    /// `prefix << 8 | index`, plus one (0: empty slot).
    keys: Vec<u32>,
    codes: Vec<u16>,
}

impl Lzw {
    fn new() -> Self {
        Self { keys: vec![0; HASH_SLOTS], codes: vec![0; HASH_SLOTS] }
    }

    fn clear(&mut self) {
        self.keys.iter_mut().for_each(|k| *k = 0);
    }

    /// The slot of `key`: where it is, or the empty slot where it would go.
    fn slot(&self, key: u32) -> usize {
        let mut s = (key.wrapping_mul(0x9E37_79B1) >> 19) as usize & (HASH_SLOTS - 1);
        while self.keys[s] != 0 && self.keys[s] != key {
            s = (s + 1) & (HASH_SLOTS - 1);
        }
        s
    }

    /// The LZW data of `indices` (each below `2^min_code_size`), before sub-blocking.
    fn encode(&mut self, indices: &[u8], min_code_size: u8) -> Vec<u8> {
        let clear = 1u16 << min_code_size;
        let end = clear + 1;
        let mut out = BitWriter::default();
        let mut width = min_code_size + 1;
        let mut next = end + 1;
        self.clear();
        out.put(clear, width);
        let Some((&first, rest)) = indices.split_first() else {
            out.put(end, width);
            return out.finish();
        };
        let mut prefix = u16::from(first);
        for &k in rest {
            let key = ((u32::from(prefix) << 8) | u32::from(k)) + 1;
            let s = self.slot(key);
            if self.keys[s] == key {
                prefix = self.codes[s];
                continue;
            }
            out.put(prefix, width);
            self.keys[s] = key;
            self.codes[s] = next;
            next += 1;
            // Code `next - 1` now exists and may be sent next: widen when it needs another bit.
            if next > (1 << width) && width < MAX_CODE_BITS {
                width += 1;
            }
            if next == MAX_CODES {
                out.put(clear, width);
                self.clear();
                width = min_code_size + 1;
                next = end + 1;
            }
            prefix = u16::from(k);
        }
        out.put(prefix, width);
        // The decoder adds its entry for that last code now, one behind us: when that fills
        // the width, it reads the end code one bit wider.
        if next == (1 << width) && width < MAX_CODE_BITS {
            width += 1;
        }
        out.put(end, width);
        out.finish()
    }
}

#[cfg(test)]
mod tests {
    use super::*;
    use crate::rng::Rng;

    /// What the test decoder reads back.
    #[derive(Debug, Default)]
    struct Decoded {
        width: u16,
        height: u16,
        table: Vec<Rgb>,
        loops: Option<u16>,
        /// Per frame: delay (cs), indices, clear codes met.
        frames: Vec<(u16, Vec<u8>, u32)>,
    }

    /// Sub-blocks from `at` up to the terminator; returns the data and the position after it.
    fn sub_blocks(b: &[u8], mut at: usize) -> (Vec<u8>, usize) {
        let mut data = Vec::new();
        loop {
            let n = usize::from(b[at]);
            at += 1;
            if n == 0 {
                return (data, at);
            }
            data.extend_from_slice(&b[at..at + n]);
            at += n;
        }
    }

    /// An LZW decoder written from the GIF89a specification (independent of the encoder):
    /// returns the indices and the number of clear codes; panics on a malformed stream, on
    /// data after the end code, or on a pixel count other than `pixels`.
    fn lzw_decode(data: &[u8], min_code_size: u8, pixels: usize) -> (Vec<u8>, u32) {
        let clear = 1usize << min_code_size;
        let end = clear + 1;
        let mut pos = 0usize; // bit position
        let read = |pos: &mut usize, width: u8| -> usize {
            let mut v = 0usize;
            for k in 0..usize::from(width) {
                let bit = *pos + k;
                let byte = data.get(bit / 8).copied().expect("stream ends before the end code");
                v |= usize::from((byte >> (bit % 8)) & 1) << k;
            }
            *pos += usize::from(width);
            v
        };
        let mut table: Vec<Vec<u8>> = Vec::new();
        let reset = |table: &mut Vec<Vec<u8>>| {
            table.clear();
            table.extend((0..clear).map(|k| vec![k as u8]));
            table.push(Vec::new()); // clear
            table.push(Vec::new()); // end
        };
        reset(&mut table);
        let mut width = min_code_size + 1;
        let mut prev: Option<usize> = None;
        let (mut out, mut clears) = (Vec::new(), 0u32);
        loop {
            let code = read(&mut pos, width);
            if code == clear {
                reset(&mut table);
                width = min_code_size + 1;
                prev = None;
                clears += 1;
                continue;
            }
            if code == end {
                break;
            }
            let entry = match prev {
                None => table.get(code).cloned().expect("first code after a clear is a literal"),
                Some(p) => {
                    let entry = if code < table.len() {
                        table[code].clone()
                    } else if code == table.len() {
                        let mut e = table[p].clone();
                        e.push(table[p][0]);
                        e
                    } else {
                        panic!("code {code} beyond the table ({})", table.len());
                    };
                    if table.len() < usize::from(MAX_CODES) {
                        let mut added = table[p].clone();
                        added.push(entry[0]);
                        table.push(added);
                    }
                    entry
                }
            };
            out.extend_from_slice(&entry);
            prev = Some(code);
            if table.len() == 1 << width && width < MAX_CODE_BITS {
                width += 1;
            }
        }
        assert_eq!(out.len(), pixels, "pixel count");
        // Nothing but zero padding after the end code.
        let used = pos.div_ceil(8);
        assert_eq!(used, data.len(), "data after the end code");
        (out, clears)
    }

    /// A GIF89a reader for what the encoder writes (and the spec allows around it).
    fn decode(b: &[u8]) -> Decoded {
        assert_eq!(&b[..6], b"GIF89a");
        let mut d = Decoded {
            width: u16::from_le_bytes([b[6], b[7]]),
            height: u16::from_le_bytes([b[8], b[9]]),
            ..Default::default()
        };
        let packed = b[10];
        assert!(packed & 0x80 != 0, "global colour table");
        let entries = 2usize << (packed & 7);
        let mut at = 13;
        d.table = b[at..at + 3 * entries].chunks(3).map(|c| Rgb(c[0], c[1], c[2])).collect();
        at += 3 * entries;
        let mut delay = 0u16;
        loop {
            match b[at] {
                0x21 => {
                    let label = b[at + 1];
                    let (data, next) = sub_blocks(b, at + 2);
                    match label {
                        0xF9 => delay = u16::from_le_bytes([data[1], data[2]]),
                        0xFF if data.starts_with(b"NETSCAPE2.0") => {
                            assert_eq!(data[11], 1);
                            d.loops = Some(u16::from_le_bytes([data[12], data[13]]));
                        }
                        _ => {}
                    }
                    at = next;
                }
                0x2C => {
                    let w = u16::from_le_bytes([b[at + 5], b[at + 6]]);
                    let h = u16::from_le_bytes([b[at + 7], b[at + 8]]);
                    assert_eq!((w, h), (d.width, d.height), "full-screen frames");
                    assert_eq!(b[at + 9], 0, "no local table, not interlaced");
                    let min_code_size = b[at + 10];
                    let (data, next) = sub_blocks(b, at + 11);
                    let (pixels, clears) = lzw_decode(&data, min_code_size, usize::from(w) * usize::from(h));
                    d.frames.push((delay, pixels, clears));
                    at = next;
                }
                0x3B => {
                    assert_eq!(at + 1, b.len(), "the trailer is the last byte");
                    return d;
                }
                other => panic!("unexpected block 0x{other:02x} at {at}"),
            }
        }
    }

    fn round_trip(width: u32, height: u32, frames: &[Vec<u8>], palette: &Palette, delays: &[u16]) -> Decoded {
        let mut gif = GifWriter::new(Vec::new(), width, height, palette.clone(), 0).unwrap();
        for (f, &d) in frames.iter().zip(delays) {
            gif.write_indexed(f, d).unwrap();
        }
        let bytes = gif.finish().unwrap();
        let decoded = decode(&bytes);
        assert_eq!(decoded.frames.len(), frames.len());
        for (k, (f, (delay, pixels, _))) in frames.iter().zip(&decoded.frames).enumerate() {
            assert_eq!(pixels, f, "frame {k}");
            assert_eq!(*delay, delays[k]);
        }
        decoded
    }

    fn greys(n: usize) -> Palette {
        Palette::new(&(0..n).map(|k| Rgb(k as u8, k as u8, k as u8)).collect::<Vec<_>>())
    }

    #[test]
    fn header_colour_table_loop_extension_and_trailer_bytes() {
        let palette = Palette::new(&[Rgb(1, 2, 3), Rgb(4, 5, 6), Rgb(7, 8, 9)]);
        let mut gif = GifWriter::new(Vec::new(), 300, 2, palette, 3).unwrap();
        gif.write_indexed(&[0; 600], 7).unwrap();
        let b = gif.finish().unwrap();
        assert_eq!(&b[..6], b"GIF89a");
        assert_eq!(&b[6..10], &[44, 1, 2, 0], "300 x 2, little-endian");
        // Three colours: a 4-entry table (size field 1), 8-bit colour resolution.
        assert_eq!(&b[10..13], &[0x80 | 0x70 | 1, 0, 0]);
        assert_eq!(&b[13..25], &[1, 2, 3, 4, 5, 6, 7, 8, 9, 0, 0, 0]);
        let mut netscape = vec![0x21, 0xFF, 0x0B];
        netscape.extend_from_slice(b"NETSCAPE2.0");
        netscape.extend_from_slice(&[3, 1, 3, 0, 0]);
        assert_eq!(&b[25..44], &netscape[..]);
        // Graphic Control Extension with the delay, then the image descriptor.
        assert_eq!(&b[44..52], &[0x21, 0xF9, 4, 0x04, 7, 0, 0, 0]);
        assert_eq!(&b[52..62], &[0x2C, 0, 0, 0, 0, 44, 1, 2, 0, 0]);
        assert_eq!(b[62], 2, "minimum code size 2 for a 4-entry table");
        assert_eq!(b.last(), Some(&0x3B));
        assert_eq!(b[b.len() - 2], 0, "block terminator before the trailer");
        assert_eq!(decode(&b).loops, Some(3));
    }

    #[test]
    fn random_frames_round_trip_through_table_resets() {
        let mut rng = Rng::new(7);
        // 256 colours of noise: the table fills every ~3,800 codes, so this frame of 90,000
        // pixels passes through many clear codes; the second frame has long runs.
        let (w, h) = (300u32, 300u32);
        let noise: Vec<u8> = (0..w * h).map(|_| (rng.next_u64() % 256) as u8).collect();
        let runs: Vec<u8> = (0..w * h).map(|k| ((k / 1000) % 256) as u8).collect();
        let d = round_trip(w, h, &[noise, runs], &greys(256), &[10, 65535]);
        assert!(d.frames[0].2 > 10, "clear codes in the noise frame: {}", d.frames[0].2);
        assert_eq!(d.loops, Some(0));
        // A large frame of a few colours: long strings, resets at 12 bits too.
        let (w, h) = (1500u32, 1000u32);
        let few: Vec<u8> = (0..w * h).map(|_| (rng.next_u64() % 3) as u8).collect();
        let d = round_trip(w, h, &[few], &greys(3), &[1]);
        assert!(d.frames[0].2 > 1, "clear codes: {}", d.frames[0].2);
    }

    /// Every length from 1 to 3,000 pixels (4,500 for 256 colours), for 2-, 4-, 16- and
    /// 256-colour tables: the stream ends at every position relative to a width change (where
    /// the end code is one bit wider) and to a table reset.
    #[test]
    fn every_length_and_table_size_round_trips() {
        let mut rng = Rng::new(3);
        for colours in [2usize, 4, 16, 256] {
            let palette = greys(colours);
            // 256 colours: long enough to end on either side of the first table reset too.
            let longest = if colours == 256 { 4500 } else { 3000 };
            let data: Vec<u8> = (0..longest).map(|_| (rng.next_u64() % colours as u64) as u8).collect();
            for n in 1..=longest {
                round_trip(n as u32, 1, &[data[..n].to_vec()], &palette, &[0]);
            }
        }
        // One colour: a table of two entries, all pixels index 0 (the KwKwK case throughout).
        round_trip(4096, 3, &[vec![0; 3 * 4096]], &Palette::new(&[Rgb(9, 9, 9)]), &[5]);
    }

    #[test]
    fn quantising_maps_to_the_nearest_colour_with_ties_to_the_lower_index() {
        let palette = Palette::new(&[Rgb(0, 0, 0), Rgb(10, 0, 0), Rgb(0, 10, 0), Rgb(255, 255, 255)]);
        assert_eq!(palette.nearest(Rgb(0, 0, 0)), 0);
        assert_eq!(palette.nearest(Rgb(9, 1, 0)), 1);
        assert_eq!(palette.nearest(Rgb(8, 8, 0)), 1, "equidistant from 1 and 2: the lower");
        assert_eq!(palette.nearest(Rgb(200, 220, 250)), 3);
        let web = Palette::web();
        assert_eq!(web.colors().len(), 256);
        assert_eq!(Palette::new(&[Rgb(1, 1, 1), Rgb(1, 1, 1)]).colors(), &[Rgb(1, 1, 1)]);
        assert_eq!(Palette::new(&[]).colors(), &[Rgb(0, 0, 0)]);
        // Every colour in the palette maps to itself.
        for (k, &c) in web.colors().iter().enumerate() {
            assert_eq!(usize::from(web.nearest(c)), k);
        }
    }

    #[test]
    fn rgb_frames_round_trip_as_their_quantised_indices() {
        let mut rng = Rng::new(9);
        let frames: Vec<Image> = (0..3)
            .map(|_| {
                let mut im = Image::new(64, 40, Rgb(246, 246, 242));
                for v in im.rgb.iter_mut().skip(600).take(1500) {
                    *v = (rng.next_u64() % 256) as u8;
                }
                im
            })
            .collect();
        let bytes = encode_gif(&frames, Palette::web(), 50).unwrap();
        let d = decode(&bytes);
        let mut gif = GifWriter::new(Vec::new(), 64, 40, Palette::web(), 0).unwrap();
        for (f, (delay, pixels, _)) in frames.iter().zip(&d.frames) {
            assert_eq!(pixels, &gif.quantise(f));
            assert_eq!(*delay, 50);
            // Each decoded colour is the palette's nearest to the original.
            for (p, &k) in f.rgb.chunks(3).zip(pixels) {
                let c = Rgb(p[0], p[1], p[2]);
                assert_eq!(
                    d.table[usize::from(k)],
                    Palette::web().colors()[usize::from(Palette::web().nearest(c))]
                );
            }
        }
        assert_eq!(encode_gif(&frames, Palette::web(), 50).unwrap(), bytes, "same input, same bytes");
    }

    /// Pictures of an actual episode (the scripted expert on the kinematic world, every 0.4 s)
    /// as a GIF with the scene's palette: every frame decodes to its quantised indices, the
    /// flat colours come back exactly and the shaded ones within a few levels.
    #[test]
    fn an_actual_render_round_trips() {
        use crate::env::TaskEnv;
        use crate::expert::Expert;
        use crate::picture::world_drawing;
        use crate::render::{RenderOptions, gif_palette, render};
        use crate::world::{CONTROL_DT_S, Fidelity};
        use marc_controller::task::TaskId;

        let mut env = TaskEnv::shipped(TaskId::BoltPickPlace, Fidelity::Kinematic).unwrap();
        env.reset(4);
        let world = env.world_mut();
        let mut expert = Expert::new(world);
        let options = RenderOptions::default();
        let palette = gif_palette(&world_drawing(world, ""), &options);
        let mut frames = Vec::new();
        for step in 0..=120 {
            if step % 40 == 0 {
                frames.push(render(&world_drawing(world, &format!("t = {}", world.time_s())), &options));
            }
            let command = expert.control(world);
            world.set_command(command);
            world.advance(CONTROL_DT_S);
        }
        assert_ne!(frames[0], frames[3], "the arms moved");
        let (w, h) = (frames[0].width, frames[0].height);
        let mut gif = GifWriter::new(Vec::new(), w, h, palette.clone(), 0).unwrap();
        let indexed: Vec<Vec<u8>> = frames.iter().map(|f| gif.quantise(f)).collect();
        for f in &frames {
            gif.write_frame(f, 40).unwrap();
        }
        let bytes = gif.finish().unwrap();
        let d = decode(&bytes);
        assert_eq!((u32::from(d.width), u32::from(d.height)), (w, h));
        assert_eq!(d.frames.len(), frames.len());
        let (mut worst, mut exact, mut total) = (0u8, 0usize, 0usize);
        for ((frame, want), (_, got, _)) in frames.iter().zip(&indexed).zip(&d.frames) {
            assert_eq!(got, want);
            for (p, &k) in frame.rgb.chunks(3).zip(got) {
                let c = d.table[usize::from(k)];
                let err = p[0].abs_diff(c.0).max(p[1].abs_diff(c.1)).max(p[2].abs_diff(c.2));
                worst = worst.max(err);
                exact += usize::from(err == 0);
                total += 1;
            }
        }
        // The background, grid, text and square faces are exact (97 % of the pixels when this
        // was written); curved solids' shades land on their ramp, a few levels off.
        assert_eq!(d.table[usize::from(got_first(&d))], options.background);
        assert!(exact * 100 > total * 95, "{exact} of {total} pixels exact");
        assert!(worst <= 16, "worst channel error {worst}");
        // Flat scenes compress: well under a tenth of the raw indices.
        assert!(bytes.len() * 10 < frames.len() * (w * h) as usize, "{} bytes", bytes.len());
    }

    /// The index of the first frame's top-left pixel (the background).
    fn got_first(d: &Decoded) -> u8 {
        d.frames[0].1[0]
    }

    #[test]
    fn bad_sizes_and_indices_are_refused() {
        assert!(GifWriter::new(Vec::new(), 0, 5, Palette::web(), 0).is_err());
        assert!(GifWriter::new(Vec::new(), 70_000, 5, Palette::web(), 0).is_err());
        let mut gif = GifWriter::new(Vec::new(), 4, 4, greys(3), 0).unwrap();
        assert!(gif.write_indexed(&[0; 15], 1).is_err(), "wrong pixel count");
        assert!(gif.write_indexed(&[3; 16], 1).is_err(), "index past the colours");
        assert!(gif.write_frame(&Image::new(5, 4, Rgb(0, 0, 0)), 1).is_err(), "wrong size");
        assert_eq!(gif.frames(), 0);
    }
}
