//! Writing a bundle (for policy-export and tests): the payload with postcard, then the header
//! with its length and CRC. No validation here: [`super::Bundle::parse`] is the one judge.

use super::crc32::crc32;
use super::error::WriteError;
use super::format::{BundlePayload, FORMAT_VERSION, HEADER_LEN, MAGIC, SCHEMA_HASH};

/// Writes `payload` as a bundle into `out`; returns the bundle's length in bytes.
pub fn write_bundle(payload: &BundlePayload<'_>, out: &mut [u8]) -> Result<usize, WriteError> {
    let (header, body) = if out.len() >= HEADER_LEN {
        out.split_at_mut(HEADER_LEN)
    } else {
        return Err(WriteError::BufferTooSmall);
    };
    let written = match postcard::to_slice(payload, body) {
        Ok(w) => w.len(),
        Err(postcard::Error::SerializeBufferFull) => return Err(WriteError::BufferTooSmall),
        Err(_) => return Err(WriteError::Serialize),
    };
    let crc = crc32(body.get(..written).unwrap_or(&[]));
    let len = u32::try_from(written).map_err(|_| WriteError::BufferTooSmall)?;
    let fields: [&[u8]; 6] = [
        &MAGIC,
        &FORMAT_VERSION.to_le_bytes(),
        &0u16.to_le_bytes(),
        &SCHEMA_HASH.to_le_bytes(),
        &len.to_le_bytes(),
        &crc.to_le_bytes(),
    ];
    let mut slots = header.iter_mut();
    for &b in fields.iter().flat_map(|f| f.iter()) {
        if let Some(slot) = slots.next() {
            *slot = b;
        }
    }
    Ok(HEADER_LEN + written)
}

/// The bundle's exact length for `payload`, bytes (to size a buffer).
pub fn bundle_len(payload: &BundlePayload<'_>) -> Result<usize, WriteError> {
    let size = postcard::serialize_with_flavor(payload, postcard::ser_flavors::Size::default())
        .map_err(|_| WriteError::Serialize)?;
    Ok(HEADER_LEN + size)
}
