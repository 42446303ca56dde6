//! Any bytes as a postcard sensor frame, stepped through a controller loaded from the
//! committed golden bundle: never a panic, never a non-finite command.
#![no_main]

use libfuzzer_sys::fuzz_target;
use marc_controller::{Controller, SensorFrame};

const BUNDLE: &[u8] = include_bytes!("../../tests/data/golden-bolt-pick-place.bundle");

fuzz_target!(|data: &[u8]| {
    let Ok(mut controller) = Controller::from_bytes(BUNDLE) else { return };
    let mut rest = data;
    while let Ok((frame, tail)) = postcard::take_from_bytes::<SensorFrame>(rest) {
        let command = controller.step(&frame);
        assert!(
            command
                .arm_q_target
                .iter()
                .flatten()
                .chain(command.arm_qdot.iter().flatten())
                .all(|x| x.is_finite())
        );
        if tail.len() == rest.len() {
            break;
        }
        rest = tail;
    }
});
