//! A small PNG encoder for 8-bit RGB images, with no dependency: one IHDR, one IDAT holding a
//! zlib stream, IEND.
//!
//! The deflate stream is a single fixed-Huffman block whose only back-references are to the
//! previous pixel (distance 3) and to the pixel above (distance one row). Rendered scenes are
//! mostly flat colour, so those two cover nearly everything and the file is a few per cent of
//! the raw size. Where that would come out larger than the raw data (noise), the stream falls
//! back to stored (uncompressed) blocks, so the output is never much bigger than the pixels.
//! Every row uses PNG filter 0 (none). Output depends only on the image: same pixels, same bytes.

use std::path::Path;

use marc_controller::bundle::crc32::crc32;

use super::{Image, MAX_SIDE_PX};

/// The eight bytes every PNG file starts with.
pub(crate) const PNG_SIGNATURE: [u8; 8] = [0x89, b'P', b'N', b'G', b'\r', b'\n', 0x1a, b'\n'];

/// Encodes `image` as a PNG file (8-bit RGB, no interlace).
///
/// Never panics: a side of 0 is encoded as 1 (PNG has no empty images), sides over
/// [`MAX_SIDE_PX`] are cropped to it, and pixels that `image.rgb` is too short to hold are black.
pub fn encode_png(image: &Image) -> Vec<u8> {
    let width = image.width.clamp(1, MAX_SIDE_PX);
    let height = image.height.clamp(1, MAX_SIDE_PX);
    let raw = filtered_rows(image, width, height);

    let mut out = Vec::with_capacity(raw.len() / 8 + 64);
    out.extend_from_slice(&PNG_SIGNATURE);

    let mut ihdr = [0u8; 13];
    ihdr[0..4].copy_from_slice(&width.to_be_bytes());
    ihdr[4..8].copy_from_slice(&height.to_be_bytes());
    // Bit depth 8, colour type 2 (RGB), compression 0, filter method 0, no interlace.
    ihdr[8..13].copy_from_slice(&[8, 2, 0, 0, 0]);
    write_chunk(&mut out, *b"IHDR", &ihdr);
    write_chunk(&mut out, *b"IDAT", &zlib(&raw, width_to_stride(width)));
    write_chunk(&mut out, *b"IEND", &[]);
    out
}

/// Encodes `image` with [`encode_png`] and writes it to `path`, replacing any file there.
///
/// # Errors
///
/// Whatever [`std::fs::write`] returns (missing folder, no permission, disk full).
pub fn write_png(image: &Image, path: &Path) -> std::io::Result<()> {
    std::fs::write(path, encode_png(image))
}

/// Bytes per PNG scanline: the filter-type byte and three bytes a pixel.
fn width_to_stride(width: u32) -> usize {
    1 + 3 * width as usize
}

/// The scanlines PNG compresses: each row prefixed with filter type 0. Reads `image.rgb` with its
/// own `width` as the row length, so a cropped image keeps its rows aligned.
fn filtered_rows(image: &Image, width: u32, height: u32) -> Vec<u8> {
    let stride = width_to_stride(width);
    let source_row = 3 * image.width as usize;
    let mut raw = vec![0u8; stride * height as usize];
    for (y, row) in raw.chunks_exact_mut(stride).enumerate() {
        let start = y.saturating_mul(source_row);
        let available = image.rgb.get(start..).unwrap_or(&[]);
        let n = available.len().min(stride - 1).min(source_row);
        row[1..1 + n].copy_from_slice(&available[..n]);
    }
    raw
}

/// Appends one chunk: length, type, data, CRC-32 of type and data.
fn write_chunk(out: &mut Vec<u8>, kind: [u8; 4], data: &[u8]) {
    // IDAT is at most 3 × 4096 × 4096 + a little < 2^31, the PNG chunk length limit.
    let len = u32::try_from(data.len()).unwrap_or(u32::MAX);
    out.extend_from_slice(&len.to_be_bytes());
    let start = out.len();
    out.extend_from_slice(&kind);
    out.extend_from_slice(data);
    // The project's one CRC-32 (the bundle's; it is the zlib / PNG polynomial too).
    let crc = crc32(out.get(start..).unwrap_or(&[]));
    out.extend_from_slice(&crc.to_be_bytes());
}

/// Adler-32, the checksum that ends a zlib stream.
pub(crate) fn adler32(data: &[u8]) -> u32 {
    const MOD: u32 = 65_521;
    // 5552 bytes is the longest run whose sums cannot overflow u32 before the reduction.
    let (mut a, mut b) = (1u32, 0u32);
    for block in data.chunks(5552) {
        for &byte in block {
            a += u32::from(byte);
            b += a;
        }
        a %= MOD;
        b %= MOD;
    }
    (b << 16) | a
}

/// A zlib stream (RFC 1950) of `data`: header, deflate, Adler-32. `row` is the scanline length,
/// the distance of the "pixel above" back-reference.
pub(crate) fn zlib(data: &[u8], row: usize) -> Vec<u8> {
    let compressed = deflate_fixed(data, row);
    let body = if compressed.len() < stored_len(data.len()) { compressed } else { deflate_stored(data) };
    // CMF 0x78: deflate, 32 KiB window; FLG 0x01 makes CMF·256 + FLG a multiple of 31.
    let mut out = Vec::with_capacity(body.len() + 6);
    out.extend_from_slice(&[0x78, 0x01]);
    out.extend_from_slice(&body);
    out.extend_from_slice(&adler32(data).to_be_bytes());
    out
}

/// Largest payload of one stored deflate block, bytes.
const STORED_BLOCK_MAX: usize = 65_535;

/// Size of [`deflate_stored`]'s output for `n` bytes of data.
fn stored_len(n: usize) -> usize {
    n + 5 * n.div_ceil(STORED_BLOCK_MAX).max(1)
}

/// Deflate (RFC 1951) with stored blocks only: each block is a header byte, LEN, NLEN, data.
pub(crate) fn deflate_stored(data: &[u8]) -> Vec<u8> {
    let mut out = Vec::with_capacity(stored_len(data.len()));
    let mut blocks = data.chunks(STORED_BLOCK_MAX).peekable();
    if blocks.peek().is_none() {
        // An empty stream still needs one final block.
        out.extend_from_slice(&[0x01, 0x00, 0x00, 0xff, 0xff]);
    }
    while let Some(block) = blocks.next() {
        // BFINAL in bit 0, BTYPE 00 in bits 1-2; the rest of the byte is padding.
        out.push(u8::from(blocks.peek().is_none()));
        let len = block.len() as u16; // at most STORED_BLOCK_MAX
        out.extend_from_slice(&len.to_le_bytes());
        out.extend_from_slice(&(!len).to_le_bytes());
        out.extend_from_slice(block);
    }
    out
}

/// Deflate bits, least significant bit first, as RFC 1951 packs them.
struct BitWriter {
    out: Vec<u8>,
    acc: u64,
    bits: u32,
}

impl BitWriter {
    fn new(capacity: usize) -> Self {
        Self { out: Vec::with_capacity(capacity), acc: 0, bits: 0 }
    }

    /// Appends the low `n` (≤ 32) bits of `value`, least significant first.
    fn bits(&mut self, value: u32, n: u32) {
        self.acc |= u64::from(value & ((1u64 << n) - 1) as u32) << self.bits;
        self.bits += n;
        while self.bits >= 8 {
            self.out.push(self.acc as u8);
            self.acc >>= 8;
            self.bits -= 8;
        }
    }

    /// Appends a Huffman code of `n` bits: codes go most significant bit first.
    fn code(&mut self, code: u32, n: u32) {
        self.bits(code.reverse_bits() >> (32 - n), n);
    }

    fn finish(mut self) -> Vec<u8> {
        if self.bits > 0 {
            self.out.push(self.acc as u8);
        }
        self.out
    }
}

/// Match lengths: base of each length code 257 ..= 285 and its extra bits (RFC 1951 3.2.5).
const LENGTH_BASE: [u16; 29] = [
    3, 4, 5, 6, 7, 8, 9, 10, 11, 13, 15, 17, 19, 23, 27, 31, 35, 43, 51, 59, 67, 83, 99, 115, 131, 163, 195,
    227, 258,
];
const LENGTH_EXTRA: [u8; 29] =
    [0, 0, 0, 0, 0, 0, 0, 0, 1, 1, 1, 1, 2, 2, 2, 2, 3, 3, 3, 3, 4, 4, 4, 4, 5, 5, 5, 5, 0];
/// Match distances: base of each distance code 0 ..= 29 and its extra bits.
const DIST_BASE: [u16; 30] = [
    1, 2, 3, 4, 5, 7, 9, 13, 17, 25, 33, 49, 65, 97, 129, 193, 257, 385, 513, 769, 1025, 1537, 2049, 3073,
    4097, 6145, 8193, 12289, 16385, 24577,
];
const DIST_EXTRA: [u8; 30] =
    [0, 0, 0, 0, 1, 1, 2, 2, 3, 3, 4, 4, 5, 5, 6, 6, 7, 7, 8, 8, 9, 9, 10, 10, 11, 11, 12, 12, 13, 13];
/// Longest match deflate can express, bytes.
const MAX_MATCH: usize = 258;
/// Shortest match deflate can express, bytes.
const MIN_MATCH: usize = 3;
/// Farthest back a match may reach, bytes (the 32 KiB window).
const MAX_DISTANCE: usize = 32_768;

/// Writes literal/length symbol `symbol` (0 ..= 287) with the fixed Huffman code.
fn fixed_symbol(w: &mut BitWriter, symbol: u32) {
    match symbol {
        0..=143 => w.code(0x30 + symbol, 8),
        144..=255 => w.code(0x190 + symbol - 144, 9),
        256..=279 => w.code(symbol - 256, 7),
        _ => w.code(0xc0 + symbol - 280, 8),
    }
}

/// Index of the last entry of `bases` not above `value` (tables are ascending, `value` ≥ first).
fn code_index(bases: &[u16], value: usize) -> usize {
    bases.iter().rposition(|&b| usize::from(b) <= value).unwrap_or(0)
}

/// Length of the common run of `data[at..]` and `data[at - distance..]`, capped at MAX_MATCH.
fn match_len(data: &[u8], at: usize, distance: usize) -> usize {
    if distance == 0 || distance > at || distance > MAX_DISTANCE {
        return 0;
    }
    let limit = (data.len() - at).min(MAX_MATCH);
    (0..limit).take_while(|&i| data[at + i] == data[at - distance + i]).count()
}

/// Deflate as one fixed-Huffman block, greedy matches at distance 3 (previous RGB pixel) and
/// `row` (pixel above). Deterministic: the longer match wins, the shorter distance on a tie.
pub(crate) fn deflate_fixed(data: &[u8], row: usize) -> Vec<u8> {
    let mut w = BitWriter::new(data.len() / 16 + 16);
    w.bits(1, 1); // BFINAL
    w.bits(1, 2); // BTYPE 01: fixed Huffman codes
    let mut at = 0;
    while at < data.len() {
        let mut best = (0, 0);
        for distance in [3, row] {
            let len = match_len(data, at, distance);
            if len > best.0 {
                best = (len, distance);
            }
        }
        let (len, distance) = best;
        if len >= MIN_MATCH {
            let li = code_index(&LENGTH_BASE, len);
            fixed_symbol(&mut w, 257 + li as u32);
            w.bits((len - usize::from(LENGTH_BASE[li])) as u32, u32::from(LENGTH_EXTRA[li]));
            let di = code_index(&DIST_BASE, distance);
            w.code(di as u32, 5);
            w.bits((distance - usize::from(DIST_BASE[di])) as u32, u32::from(DIST_EXTRA[di]));
            at += len;
        } else {
            fixed_symbol(&mut w, u32::from(data[at]));
            at += 1;
        }
    }
    fixed_symbol(&mut w, 256); // end of block
    w.finish()
}

#[cfg(test)]
mod tests {
    use super::*;

    /// Bit-at-a-time CRC-32, written independently of the table so the two check each other.
    fn crc32_bitwise(data: &[u8]) -> u32 {
        let mut crc = 0xffff_ffffu32;
        for &byte in data {
            crc ^= u32::from(byte);
            for _ in 0..8 {
                let mask = 0u32.wrapping_sub(crc & 1);
                crc = (crc >> 1) ^ (0xEDB8_8320 & mask);
            }
        }
        !crc
    }

    /// A minimal inflater (stored and fixed-Huffman blocks: all this encoder emits) for checking
    /// the encoder's output. Panics on anything else, which fails the test.
    fn inflate(data: &[u8]) -> Vec<u8> {
        struct Bits<'a> {
            data: &'a [u8],
            pos: usize,
        }
        impl Bits<'_> {
            fn bit(&mut self) -> u32 {
                let b = (self.data[self.pos / 8] >> (self.pos % 8)) & 1;
                self.pos += 1;
                u32::from(b)
            }
            fn bits(&mut self, n: u32) -> u32 {
                (0..n).fold(0, |v, i| v | (self.bit() << i))
            }
            fn code(&mut self, n: u32) -> u32 {
                (0..n).fold(0, |v, _| (v << 1) | self.bit())
            }
        }
        let mut r = Bits { data, pos: 0 };
        let mut out: Vec<u8> = Vec::new();
        loop {
            let last = r.bit();
            match r.bits(2) {
                0 => {
                    r.pos = r.pos.div_ceil(8) * 8;
                    let at = r.pos / 8;
                    let len = u16::from_le_bytes([data[at], data[at + 1]]);
                    let nlen = u16::from_le_bytes([data[at + 2], data[at + 3]]);
                    assert_eq!(len, !nlen, "stored block LEN/NLEN");
                    out.extend_from_slice(&data[at + 4..at + 4 + usize::from(len)]);
                    r.pos = (at + 4 + usize::from(len)) * 8;
                }
                1 => loop {
                    let mut code = r.code(7);
                    let symbol = if code <= 0b001_0111 {
                        256 + code
                    } else {
                        code = (code << 1) | r.bit();
                        if (0x30..=0xbf).contains(&code) {
                            code - 0x30
                        } else if (0xc0..=0xc7).contains(&code) {
                            280 + code - 0xc0
                        } else {
                            code = (code << 1) | r.bit();
                            144 + code - 0x190
                        }
                    };
                    match symbol {
                        0..=255 => out.push(symbol as u8),
                        256 => break,
                        _ => {
                            let li = (symbol - 257) as usize;
                            let len =
                                usize::from(LENGTH_BASE[li]) + r.bits(u32::from(LENGTH_EXTRA[li])) as usize;
                            let di = r.code(5) as usize;
                            let dist =
                                usize::from(DIST_BASE[di]) + r.bits(u32::from(DIST_EXTRA[di])) as usize;
                            for _ in 0..len {
                                out.push(out[out.len() - dist]);
                            }
                        }
                    }
                },
                other => panic!("unexpected block type {other}"),
            }
            if last == 1 {
                return out;
            }
        }
    }

    /// Checks a zlib stream's header and Adler-32 and returns the inflated data.
    fn unzlib(stream: &[u8]) -> Vec<u8> {
        assert_eq!((u32::from(stream[0]) * 256 + u32::from(stream[1])) % 31, 0, "FCHECK");
        assert_eq!(stream[0] & 0x0f, 8, "CM = deflate");
        let body = &stream[2..stream.len() - 4];
        let data = inflate(body);
        let adler = u32::from_be_bytes(stream[stream.len() - 4..].try_into().unwrap());
        assert_eq!(adler, adler32(&data));
        data
    }

    /// Splits a PNG into (type, data) chunks, checking every length and CRC on the way.
    fn chunks(png: &[u8]) -> Vec<([u8; 4], Vec<u8>)> {
        assert_eq!(png[..8], PNG_SIGNATURE);
        let mut at = 8;
        let mut out = Vec::new();
        while at < png.len() {
            let len = u32::from_be_bytes(png[at..at + 4].try_into().unwrap()) as usize;
            let kind: [u8; 4] = png[at + 4..at + 8].try_into().unwrap();
            let data = png[at + 8..at + 8 + len].to_vec();
            let crc = u32::from_be_bytes(png[at + 8 + len..at + 12 + len].try_into().unwrap());
            assert_eq!(crc, crc32_bitwise(&png[at + 4..at + 8 + len]), "CRC of {kind:?}");
            out.push((kind, data));
            at += 12 + len;
        }
        assert_eq!(at, png.len());
        out
    }

    /// Decodes a PNG this encoder wrote back to an image.
    fn decode(png: &[u8]) -> Image {
        let chunks = chunks(png);
        let (kind, ihdr) = &chunks[0];
        assert_eq!(kind, b"IHDR");
        let width = u32::from_be_bytes(ihdr[0..4].try_into().unwrap());
        let height = u32::from_be_bytes(ihdr[4..8].try_into().unwrap());
        assert_eq!(ihdr[8..], [8, 2, 0, 0, 0]);
        let idat: Vec<u8> =
            chunks.iter().filter(|(k, _)| k == b"IDAT").flat_map(|(_, d)| d.clone()).collect();
        let raw = unzlib(&idat);
        let stride = width_to_stride(width);
        assert_eq!(raw.len(), stride * height as usize);
        let mut rgb = Vec::new();
        for row in raw.chunks_exact(stride) {
            assert_eq!(row[0], 0, "filter type");
            rgb.extend_from_slice(&row[1..]);
        }
        assert_eq!(chunks.last().unwrap().0, *b"IEND");
        Image { width, height, rgb }
    }

    /// Deterministic pseudo-random bytes (a 64-bit LCG, top byte).
    fn noise(n: usize, seed: u64) -> Vec<u8> {
        let mut s = seed;
        (0..n)
            .map(|_| {
                s = s.wrapping_mul(6_364_136_223_846_793_005).wrapping_add(1_442_695_040_888_963_407);
                (s >> 56) as u8
            })
            .collect()
    }

    fn gradient(width: u32, height: u32) -> Image {
        let mut rgb = Vec::new();
        for y in 0..height {
            for x in 0..width {
                // Flat blocks with a few edges, like a rendered scene.
                let block = ((x / 7) + (y / 5)) as u8;
                rgb.extend_from_slice(&[block.wrapping_mul(40), 200, if x > y { 30 } else { 220 }]);
            }
        }
        Image { width, height, rgb }
    }

    #[test]
    fn crc32_matches_known_values_and_the_bitwise_reference() {
        assert_eq!(crc32(b"IEND"), 0xAE42_6082);
        assert_eq!(crc32(b"123456789"), 0xCBF4_3926);
        assert_eq!(crc32(b""), 0);
        let data = noise(1000, 7);
        assert_eq!(crc32(&data), crc32_bitwise(&data));
    }

    #[test]
    fn adler32_matches_known_values() {
        assert_eq!(adler32(b"Wikipedia"), 0x11E6_0398);
        assert_eq!(adler32(b""), 1);
        // Long enough to need the modular reduction many times over.
        let ones = vec![0xffu8; 100_000];
        let (mut a, mut b) = (1u64, 0u64);
        for &x in &ones {
            a = (a + u64::from(x)) % 65_521;
            b = (b + a) % 65_521;
        }
        assert_eq!(adler32(&ones), ((b << 16) | a) as u32);
    }

    #[test]
    fn png_starts_with_signature_and_has_ihdr_idat_iend_with_correct_crcs() {
        let png = encode_png(&gradient(9, 4));
        assert_eq!(png[..8], [0x89, 0x50, 0x4E, 0x47, 0x0D, 0x0A, 0x1A, 0x0A]);
        let kinds: Vec<[u8; 4]> = chunks(&png).iter().map(|(k, _)| *k).collect();
        assert_eq!(kinds, [*b"IHDR", *b"IDAT", *b"IEND"]);
        // The file ends with IEND's empty chunk and its well-known CRC.
        assert_eq!(png[png.len() - 12..], [0, 0, 0, 0, b'I', b'E', b'N', b'D', 0xAE, 0x42, 0x60, 0x82]);
    }

    #[test]
    fn stored_deflate_round_trips() {
        for n in [0, 1, 100, STORED_BLOCK_MAX, STORED_BLOCK_MAX + 1, 3 * STORED_BLOCK_MAX + 17] {
            let data = noise(n, n as u64);
            let stored = deflate_stored(&data);
            assert_eq!(stored.len(), stored_len(n));
            assert_eq!(inflate(&stored), data, "n = {n}");
        }
    }

    #[test]
    fn fixed_huffman_deflate_round_trips() {
        let flat = vec![7u8; 10_000];
        let mut mixed = noise(3000, 1);
        mixed.extend_from_slice(&flat);
        mixed.extend(noise(500, 2).iter().flat_map(|&b| [b, b, b, b]));
        for data in [Vec::new(), vec![1, 2], flat.clone(), mixed] {
            for row in [1, 3, 7, 301, 40_000] {
                assert_eq!(inflate(&deflate_fixed(&data, row)), data, "len {} row {row}", data.len());
            }
        }
        assert!(deflate_fixed(&flat, 3).len() < 200, "flat data compresses");
    }

    #[test]
    fn zlib_stream_has_valid_header_and_adler32() {
        for data in [Vec::new(), b"Wikipedia".to_vec(), noise(70_000, 3), vec![0; 70_000]] {
            assert_eq!(unzlib(&zlib(&data, 100)), data);
        }
        // Noise does not compress: the stream falls back to stored blocks, barely larger than raw.
        let noisy = noise(70_000, 4);
        let stream = zlib(&noisy, 100);
        assert_eq!(stream.len(), 2 + stored_len(noisy.len()) + 4);
    }

    #[test]
    fn encoded_png_decodes_to_the_same_pixels() {
        for image in [gradient(1, 1), gradient(37, 23), gradient(300, 2)] {
            assert_eq!(decode(&encode_png(&image)), image);
        }
        let noisy = Image { width: 50, height: 40, rgb: noise(50 * 40 * 3, 9) };
        assert_eq!(decode(&encode_png(&noisy)), noisy);
    }

    #[test]
    fn encoding_is_deterministic_and_compact_for_flat_images() {
        let image = Image { width: 720, height: 480, rgb: vec![240; 720 * 480 * 3] };
        let png = encode_png(&image);
        assert_eq!(png, encode_png(&image));
        assert!(png.len() < 20_000, "{} bytes", png.len());
    }

    #[test]
    fn malformed_images_encode_without_panicking() {
        // Short buffer: the missing pixels are black.
        let short = Image { width: 4, height: 3, rgb: vec![255; 10] };
        let decoded = decode(&encode_png(&short));
        assert_eq!((decoded.width, decoded.height), (4, 3));
        assert_eq!(decoded.rgb[..10], [255; 10]);
        assert!(decoded.rgb[10..].iter().all(|&b| b == 0));
        // Zero sides become 1 × 1.
        let empty = Image { width: 0, height: 0, rgb: Vec::new() };
        let decoded = decode(&encode_png(&empty));
        assert_eq!((decoded.width, decoded.height, decoded.rgb), (1, 1, vec![0, 0, 0]));
        // An oversized side is cropped, keeping the rows that are there aligned.
        let wide = Image { width: MAX_SIDE_PX + 5, height: 2, rgb: vec![9; (MAX_SIDE_PX as usize + 5) * 3] };
        let decoded = decode(&encode_png(&wide));
        assert_eq!((decoded.width, decoded.height), (MAX_SIDE_PX, 2));
        assert!(decoded.rgb[..3 * MAX_SIDE_PX as usize].iter().all(|&b| b == 9));
        assert!(decoded.rgb[3 * MAX_SIDE_PX as usize..].iter().all(|&b| b == 0));
    }

    #[test]
    fn write_png_writes_the_encoded_bytes() {
        let image = gradient(8, 8);
        let path = std::env::temp_dir().join(format!("marc_render_png_test_{}.png", std::process::id()));
        write_png(&image, &path).unwrap();
        let bytes = std::fs::read(&path).unwrap();
        let _ = std::fs::remove_file(&path);
        assert_eq!(bytes, encode_png(&image));
    }
}
