//! Any bytes as a bundle: `Bundle::parse` and `Controller::from_bytes` must return an error or
//! a usable controller, never panic; a controller that loads must answer a frame.
#![no_main]

use libfuzzer_sys::fuzz_target;
use marc_controller::Controller;
use marc_controller::bundle::Bundle;

fuzz_target!(|data: &[u8]| {
    let _ = Bundle::parse(data);
    if let Ok(mut controller) = Controller::from_bytes(data) {
        let _ = controller.step(&Default::default());
    }
});
