//! Any bytes into the wire decoder, whole and split at a fuzzed point: never a panic, the same
//! results either way, the stats add up, and every decoded frame encodes back to bytes that
//! decode to the same bytes again.
#![no_main]

use libfuzzer_sys::fuzz_target;
use marc_controller::wire::{DropReason, Frame, MAX_ENCODED_LEN, decode::Decoder, encode};

/// A frame as its encoding (floats compare by bits, NaN included).
fn encoded(frame: &Frame) -> Vec<u8> {
    let mut buf = [0u8; MAX_ENCODED_LEN];
    let n = encode(frame.sequence, &frame.message, &mut buf).expect("a decoded frame fits");
    buf[..n].to_vec()
}

fn decode(decoder: &mut Decoder, bytes: &[u8], out: &mut Vec<Result<Vec<u8>, DropReason>>) {
    decoder.push_bytes(bytes, |r| out.push(r.as_ref().map(encoded).map_err(|e| *e)));
}

fuzz_target!(|data: &[u8]| {
    let Some((&split, bytes)) = data.split_first() else { return };
    let split = usize::from(split).min(bytes.len());

    let mut whole = Decoder::new();
    let mut results = Vec::new();
    decode(&mut whole, bytes, &mut results);

    let mut parts = Decoder::new();
    let mut again = Vec::new();
    decode(&mut parts, &bytes[..split], &mut again);
    decode(&mut parts, &bytes[split..], &mut again);
    assert_eq!(results, again);
    assert_eq!(whole.stats(), parts.stats());

    let stats = whole.stats();
    assert_eq!(stats.decoded as usize, results.iter().filter(|r| r.is_ok()).count());
    assert_eq!(stats.total_dropped() as usize, results.iter().filter(|r| r.is_err()).count());

    for frame in results.iter().flatten() {
        let mut round = Vec::new();
        decode(&mut Decoder::new(), frame, &mut round);
        assert_eq!(round, vec![Ok(frame.clone())]);
    }
});
